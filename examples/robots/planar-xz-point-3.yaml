# A point mass in the vertical x-z plane held by 3 cables (2 DOF, redundant by one), written
# as CASPR's planar tutorial models are: the plane of motion is x-z, gravity along -z, and
# every y coordinate is 0. The layout is planar-point-3's triangle turned into the x-z
# plane; the numbers are illustrative, chosen for this example, not a measured robot.
# No loop and no transmission: each cable has its own drum and motor. SI units.
name: planar-xz-point-3
description: Point mass in the vertical x-z plane on 3 cables (triangle of exit points).
gravity: [0.0, 0.0, -9.81]
platform:
  motion: planar-point
  plane: xz
  mass: 2.0
home:
  position: [0.0, 0.0, 0.0]
cable_defaults:
  tension_limits: [1.0, 200.0]
  stiffness: 5.0e4
  drum_radius: 0.03
  max_speed: 2.0
cables:
  - {name: left, exit: [-1.0, 0.0, 1.0], anchor: [0.0, 0.0, 0.0]}
  - {name: right, exit: [1.0, 0.0, 1.0], anchor: [0.0, 0.0, 0.0]}
  - {name: bottom, exit: [0.0, 0.0, -1.2], anchor: [0.0, 0.0, 0.0]}
frame: {x: [-1.0, 1.0], y: [0.0, 0.0], z: [-1.2, 1.0]}
workspace: {x: [-0.8, 0.8], y: [0.0, 0.0], z: [-1.0, 0.9]}
