<?xml version="1.0" encoding="utf-8"?>
<!DOCTYPE bodies_system SYSTEM "../../../templates/bodies.dtd">
<!-- A point mass in the vertical x-z plane, written after CASPR's point-mass tutorial
     model (one <link_rigid> with a P_XZ joint, gravity along -z of the base). The numbers
     are those of cablekit's examples/robots/planar-xz-point-3.yaml. -->
<bodies_system>
  <links display_range="-1.5 1.5 -0.5 0.5 -1.5 1.5" view_angle="0 0">
    <link_rigid num="1" name="point mass">
      <joint type="P_XZ" q_initial="0.0 0.0" q_min="-1 -1" q_max="1 1"/>
      <physical>
        <mass>2.0</mass>
        <com_location>0.0 0.0 0.0</com_location>
        <end_location>0.0 0.0 0.0</end_location>
        <inertia ref="com">
          <Ixx>0</Ixx><Iyy>0</Iyy><Izz>0</Izz><Ixy>0</Ixy><Ixz>0</Ixz><Iyz>0</Iyz>
        </inertia>
      </physical>
      <parent>
        <num>0</num>
        <location>0.0 0.0 0.0</location>
      </parent>
    </link_rigid>
  </links>
</bodies_system>
