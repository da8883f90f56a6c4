# A spatial 6-DOF platform on 8 cables in a fully constrained layout (redundant by two):
# cables from the 4 upper and the 4 lower corners of a 4 m x 3 m x 3 m frame to a
# 0.4 m x 0.3 m x 0.2 m platform, each cable attached to the platform corner on the far
# side in y, the crossed layout of the IPAnema family (Pott et al., "IPAnema: a family of
# cable-driven parallel robots for industrial applications", Cable-Driven Parallel Robots,
# Springer 2013). The numbers are illustrative, chosen for this example -- not the
# dimensions of a built robot. No loop, no transmission: one drum and motor per cable.
# SI units.
name: spatial-8
description: Spatial 6-DOF platform on 8 cables, fully constrained crossed layout.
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
frame: {x: [-2.0, 2.0], y: [-1.5, 1.5], z: [0.0, 3.0]}
workspace: {x: [-1.5, 1.5], y: [-1.0, 1.0], z: [0.5, 2.5]}
