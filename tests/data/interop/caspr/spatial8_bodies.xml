<?xml version="1.0" encoding="utf-8"?>
<!DOCTYPE bodies_system SYSTEM "../../../templates/bodies.dtd">
<!-- cablekit's spatial-8 example (5 kg, 0.4 x 0.3 x 0.2 m box) with its centre of mass
     moved to (0.01, -0.02, 0.03) and the inertia given about the joint, in CASPR's
     SPATIAL_EULER_XYZ joint (q = x y z a b c, R = Rx(a) Ry(b) Rz(c)). The joint sits
     0.5 m above the base origin (parent location) and q_initial lifts it 1.0 m more. -->
<bodies_system>
  <links display_range="-2 2 -1.5 1.5 0 3" view_angle="-37 32">
    <link_rigid num="1" name="platform">
      <joint type="SPATIAL_EULER_XYZ" q_initial="0.1 -0.05 1.0 0.1 -0.2 0.3"/>
      <physical>
        <mass>5.0</mass>
        <com_location>0.01 -0.02 0.03</com_location>
        <end_location>0.0 0.0 0.0</end_location>
        <inertia ref="joint">
          <Ixx>0.0583333333333333</Ixx>
          <Iyy>0.0833333333333333</Iyy>
          <Izz>0.1041666666666667</Izz>
          <Ixy>0.0</Ixy>
          <Ixz>0.0</Ixz>
          <Iyz>0.0</Iyz>
        </inertia>
      </physical>
      <parent>
        <num>0</num>
        <location>0.0 0.0 0.5</location>
      </parent>
    </link_rigid>
  </links>
</bodies_system>
