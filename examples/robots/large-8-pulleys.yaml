# A large spatial 6-DOF platform on 8 cables, each guided over a swivel pulley at its exit:
# the crossed layout of spatial-8.yaml at the size of the large IPAnema robots (Pott et al.,
# "IPAnema: a family of cable-driven parallel robots for industrial applications",
# Cable-Driven Parallel Robots, Springer 2013), in a 15 m x 10 m x 5 m frame, with 0.064
# kg/m cables (the heavy cables whose sag the catenary model is for). The numbers are
# illustrative, chosen for this example -- not the dimensions of a built robot. The upper
# cables run up the frame's corner posts from winches at their feet into 0.06 m pulleys
# (axis +z); the lower ones arrive level from winches outside the frame, along x (axis
# +-x). No loop, no transmission: one drum and motor per cable. SI units.
name: large-8-pulleys
description: Large spatial 6-DOF platform on 8 cables over swivel exit pulleys.
gravity: [0.0, 0.0, -9.81]
platform:
  motion: spatial
  mass: 40.0
  size: [1.0, 0.8, 0.6]
home:
  position: [0.0, 0.0, 2.5]
  rpy: [0.0, 0.0, 0.0]
cable_defaults:
  tension_limits: [50.0, 3000.0]
  stiffness: 1.5e6
  diameter: 0.004
  linear_density: 0.064
  drum_radius: 0.06
  max_speed: 5.0
  exit_pulley: {radius: 0.06, axis: [0.0, 0.0, 1.0]}
cables:
  - {name: "1", exit: [-7.5, -5.0, 5.0], anchor: [-0.5, 0.4, 0.3]}
  - {name: "2", exit: [7.5, -5.0, 5.0], anchor: [0.5, 0.4, 0.3]}
  - {name: "3", exit: [7.5, 5.0, 5.0], anchor: [0.5, -0.4, 0.3]}
  - {name: "4", exit: [-7.5, 5.0, 5.0], anchor: [-0.5, -0.4, 0.3]}
  - {name: "5", exit: [-7.5, -5.0, 0.0], anchor: [-0.5, 0.4, -0.3],
     exit_pulley: {radius: 0.06, axis: [1.0, 0.0, 0.0]}}
  - {name: "6", exit: [7.5, -5.0, 0.0], anchor: [0.5, 0.4, -0.3],
     exit_pulley: {radius: 0.06, axis: [-1.0, 0.0, 0.0]}}
  - {name: "7", exit: [7.5, 5.0, 0.0], anchor: [0.5, -0.4, -0.3],
     exit_pulley: {radius: 0.06, axis: [-1.0, 0.0, 0.0]}}
  - {name: "8", exit: [-7.5, 5.0, 0.0], anchor: [-0.5, -0.4, -0.3],
     exit_pulley: {radius: 0.06, axis: [1.0, 0.0, 0.0]}}
frame: {x: [-7.5, 7.5], y: [-5.0, 5.0], z: [0.0, 5.0]}
workspace: {x: [-6.0, 6.0], y: [-4.0, 4.0], z: [0.8, 4.2]}
