# A spatial 6-DOF platform on 16 cables (redundant by ten): the 8 cables of spatial-8 (from
# the 4 upper and the 4 lower corners of a 4 m x 3 m x 3 m frame to the platform corner on
# the far side in y, the crossed layout of the IPAnema family) and a second layer of 8 from
# the frame's vertical posts at z = 2.25 m and 0.75 m to the middles of the platform's edges.
# The numbers are illustrative, chosen for this example (a large-redundancy case for the
# tension solvers) -- not the dimensions of a built robot. No loop, no transmission: one
# drum and motor per cable. SI units.
name: spatial-16
description: Spatial 6-DOF platform on 16 cables in two crossed layers of eight.
gravity: [0.0, 0.0, -9.81]
platform:
  motion: spatial
  mass: 5.0
  size: [0.4, 0.3, 0.2]
home:
  position: [0.0, 0.0, 1.5]
  rpy: [0.0, 0.0, 0.0]
cable_defaults:
  tension_limits: [5.0, 500.0]
  stiffness: 2.0e5
  drum_radius: 0.04
  max_speed: 3.0
cables:
  - {name: "1", exit: [-2.0, -1.5, 3.0], anchor: [-0.2, 0.15, 0.1]}
  - {name: "2", exit: [2.0, -1.5, 3.0], anchor: [0.2, 0.15, 0.1]}
  - {name: "3", exit: [2.0, 1.5, 3.0], anchor: [0.2, -0.15, 0.1]}
  - {name: "4", exit: [-2.0, 1.5, 3.0], anchor: [-0.2, -0.15, 0.1]}
  - {name: "5", exit: [-2.0, -1.5, 0.0], anchor: [-0.2, 0.15, -0.1]}
  - {name: "6", exit: [2.0, -1.5, 0.0], anchor: [0.2, 0.15, -0.1]}
  - {name: "7", exit: [2.0, 1.5, 0.0], anchor: [0.2, -0.15, -0.1]}
  - {name: "8", exit: [-2.0, 1.5, 0.0], anchor: [-0.2, -0.15, -0.1]}
  - {name: "9", exit: [-2.0, -1.5, 2.25], anchor: [0.00, 0.15, 0.1]}
  - {name: "10", exit: [2.0, -1.5, 2.25], anchor: [0.20, 0.00, 0.1]}
  - {name: "11", exit: [2.0, 1.5, 2.25], anchor: [0.00, -0.15, 0.1]}
  - {name: "12", exit: [-2.0, 1.5, 2.25], anchor: [-0.20, 0.00, 0.1]}
  - {name: "13", exit: [-2.0, -1.5, 0.75], anchor: [0.00, 0.15, -0.1]}
  - {name: "14", exit: [2.0, -1.5, 0.75], anchor: [0.20, 0.00, -0.1]}
  - {name: "15", exit: [2.0, 1.5, 0.75], anchor: [0.00, -0.15, -0.1]}
  - {name: "16", exit: [-2.0, 1.5, 0.75], anchor: [-0.20, 0.00, -0.1]}
frame: {x: [-2.0, 2.0], y: [-1.5, 1.5], z: [0.0, 3.0]}
workspace: {x: [-1.5, 1.5], y: [-1.0, 1.0], z: [0.5, 2.5]}
