# A point mass in a vertical plane held by 3 cables (2 DOF, redundant by one).
# The plane of motion is the x-y plane of F0, with gravity along -y. The triangle of exit
# points is the textbook layout for a planar point-mass CDPR (e.g. Gosselin, "Cable-driven
# parallel mechanisms: state of the art and perspectives", Mech. Eng. Reviews 2014): the
# numbers are illustrative, chosen for this example, not a measured robot.
# No loop and no transmission: each cable has its own drum and motor. SI units.
name: planar-point-3
description: Point mass in a vertical plane on 3 cables (triangle of exit points).
gravity: [0.0, -9.81, 0.0]
platform:
  motion: planar-point
  mass: 2.0
home:
  position: [0.0, 0.0, 0.0]
cable_defaults:
  tension_limits: [1.0, 200.0]
  stiffness: 5.0e4
  drum_radius: 0.03
  max_speed: 2.0
cables:
  - {name: left, exit: [-1.0, 1.0, 0.0], anchor: [0.0, 0.0, 0.0]}
  - {name: right, exit: [1.0, 1.0, 0.0], anchor: [0.0, 0.0, 0.0]}
  - {name: bottom, exit: [0.0, -1.2, 0.0], anchor: [0.0, 0.0, 0.0]}
frame: {x: [-1.0, 1.0], y: [-1.2, 1.0], z: [0.0, 0.0]}
workspace: {x: [-0.8, 0.8], y: [-1.0, 0.9], z: [0.0, 0.0]}
