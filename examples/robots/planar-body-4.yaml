# A rigid body in a vertical plane on 4 cables (3 DOF: x, y, yaw; redundant by one).
# The plane of motion is the x-y plane of F0, gravity along -y. Exit points at the corners
# of a 2 m x 1.6 m frame, anchors at the corners of a 0.2 m x 0.2 m platform, the upper
# cables crossed -- the classic layout of the planar 4-cable, 3-DOF robots studied in the
# CDPR literature (e.g. Gouttefarde & Gosselin, IEEE T-RO 2006). The numbers are
# illustrative, chosen for this example. No loop, no transmission. SI units.
name: planar-body-4
description: Rigid body in a vertical plane on 4 cables (rectangular frame, crossed cables).
gravity: [0.0, -9.81, 0.0]
platform:
  motion: planar
  mass: 1.5
  size: [0.2, 0.2, 0.05]
home:
  position: [0.0, 0.0, 0.0]
  rpy: [0.0, 0.0, 0.0]
cable_defaults:
  tension_limits: [1.0, 150.0]
  stiffness: 5.0e4
  drum_radius: 0.025
cables:
  - {name: "1", exit: [-1.0, 0.8, 0.0], anchor: [0.1, 0.1, 0.0]}
  - {name: "2", exit: [1.0, 0.8, 0.0], anchor: [-0.1, 0.1, 0.0]}
  - {name: "3", exit: [1.0, -0.8, 0.0], anchor: [0.1, -0.1, 0.0]}
  - {name: "4", exit: [-1.0, -0.8, 0.0], anchor: [-0.1, -0.1, 0.0]}
frame: {x: [-1.0, 1.0], y: [-0.8, 0.8], z: [0.0, 0.0]}
workspace: {x: [-0.6, 0.6], y: [-0.5, 0.5], z: [0.0, 0.0]}
