# A large spatial 6-DOF platform on 8 heavy cables, at the size of IPAnema 3 (Pott et al.,
# "IPAnema: a family of cable-driven parallel robots for industrial applications",
# Cable-Driven Parallel Robots, Springer 2013): the crossed layout of spatial-8 in a
# 16 m x 11 m x 5 m frame, with cables of 0.064 kg/m (a 4 mm steel wire rope) and
# EA = 1.0e6 N, long enough (up to 17 m) to sag by centimetres. The numbers are
# illustrative, chosen for this example -- not the dimensions of the built robot. The
# robot's statics use the elastic catenary (docs/cable-models.md); the straight and
# elastic models stay available per call (cable_model=, --cable-model). SI units.
name: ipanema-8
description: IPAnema-size spatial platform on 8 sagging cables, crossed layout.
gravity: [0.0, 0.0, -9.81]
platform:
  motion: spatial
  mass: 20.0
  size: [1.0, 0.8, 0.5]
home:
  position: [0.0, 0.0, 2.5]
  rpy: [0.0, 0.0, 0.0]
cable_defaults:
  tension_limits: [50.0, 3000.0]
  stiffness: 1.0e6
  linear_density: 0.064
  drum_radius: 0.1
  max_speed: 5.0
cables:
  - {name: "1", exit: [-8.0, -5.5, 5.0], anchor: [-0.5, 0.4, 0.25]}
  - {name: "2", exit: [8.0, -5.5, 5.0], anchor: [0.5, 0.4, 0.25]}
  - {name: "3", exit: [8.0, 5.5, 5.0], anchor: [0.5, -0.4, 0.25]}
  - {name: "4", exit: [-8.0, 5.5, 5.0], anchor: [-0.5, -0.4, 0.25]}
  - {name: "5", exit: [-8.0, -5.5, 0.0], anchor: [-0.5, 0.4, -0.25]}
  - {name: "6", exit: [8.0, -5.5, 0.0], anchor: [0.5, 0.4, -0.25]}
  - {name: "7", exit: [8.0, 5.5, 0.0], anchor: [0.5, -0.4, -0.25]}
  - {name: "8", exit: [-8.0, 5.5, 0.0], anchor: [-0.5, -0.4, -0.25]}
statics: {cable_model: catenary}
frame: {x: [-8.0, 8.0], y: [-5.5, 5.5], z: [0.0, 5.0]}
workspace: {x: [-6.0, 6.0], y: [-4.0, 4.0], z: [1.0, 4.0]}
