# A spatial 6-DOF platform on 12 cables (redundant by six), after the suspended layout of
# the CoGiRo family (Gouttefarde et al., "Geometry selection of a redundantly actuated
# cable-suspended parallel robot", IEEE Trans. Robotics 31(2), 2015): from the tops of the
# 4 posts of a 6 m x 4 m x 4 m frame, two cables each, crossed so that each ends on a
# platform corner on the far side of the post's neighbour, plus 4 cables from the posts'
# feet to the platform's lower corners, which hold it down (fully constrained). The numbers
# are illustrative, chosen for this example -- not the dimensions of a built robot. No
# loop, no transmission: one drum and motor per cable. SI units.
name: spatial-12
description: Spatial 6-DOF platform on 12 cables, 8 crossed from above and 4 from below.
gravity: [0.0, 0.0, -9.81]
platform:
  motion: spatial
  mass: 20.0
  size: [0.6, 0.6, 0.4]
home:
  position: [0.0, 0.0, 2.0]
  rpy: [0.0, 0.0, 0.0]
cable_defaults:
  tension_limits: [10.0, 1500.0]
  stiffness: 4.0e5
  drum_radius: 0.05
  max_speed: 3.0
cables:
  - {name: "1", exit: [-3.0, -2.0, 4.0], anchor: [0.3, -0.3, 0.2]}
  - {name: "2", exit: [-3.0, -2.0, 4.0], anchor: [-0.3, 0.3, 0.2]}
  - {name: "3", exit: [3.0, -2.0, 4.0], anchor: [0.3, 0.3, 0.2]}
  - {name: "4", exit: [3.0, -2.0, 4.0], anchor: [-0.3, -0.3, 0.2]}
  - {name: "5", exit: [3.0, 2.0, 4.0], anchor: [-0.3, 0.3, 0.2]}
  - {name: "6", exit: [3.0, 2.0, 4.0], anchor: [0.3, -0.3, 0.2]}
  - {name: "7", exit: [-3.0, 2.0, 4.0], anchor: [-0.3, -0.3, 0.2]}
  - {name: "8", exit: [-3.0, 2.0, 4.0], anchor: [0.3, 0.3, 0.2]}
  - {name: "9", exit: [-3.0, -2.0, 0.0], anchor: [-0.3, -0.3, -0.2]}
  - {name: "10", exit: [3.0, -2.0, 0.0], anchor: [0.3, -0.3, -0.2]}
  - {name: "11", exit: [3.0, 2.0, 0.0], anchor: [0.3, 0.3, -0.2]}
  - {name: "12", exit: [-3.0, 2.0, 0.0], anchor: [-0.3, 0.3, -0.2]}
frame: {x: [-3.0, 3.0], y: [-2.0, 2.0], z: [0.0, 4.0]}
workspace: {x: [-2.5, 2.5], y: [-1.5, 1.5], z: [0.5, 3.5]}
