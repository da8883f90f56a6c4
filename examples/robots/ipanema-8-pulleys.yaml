# ipanema-8.yaml over swivel exit pulleys: the same IPAnema-size platform on 8 heavy cables
# (0.064 kg/m, EA = 1.0e6 N, the sagging cables of the catenary model), each guided over a
# 0.06 m swivel pulley at its exit, routed as in large-8-pulleys.yaml: the upper cables run
# up the frame's corner posts from winches at their feet (axis +z), the lower ones arrive
# level from winches outside the frame, along x (axis +-x). The numbers are illustrative,
# chosen for this example -- not the dimensions of a built robot. The statics use the
# elastic catenary leaving each wheel tangentially (docs/cable-models.md). SI units.
name: ipanema-8-pulleys
description: IPAnema-size spatial platform on 8 sagging cables over swivel exit pulleys.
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
  exit_pulley: {radius: 0.06, axis: [0.0, 0.0, 1.0]}
cables:
  - {name: "1", exit: [-8.0, -5.5, 5.0], anchor: [-0.5, 0.4, 0.25]}
  - {name: "2", exit: [8.0, -5.5, 5.0], anchor: [0.5, 0.4, 0.25]}
  - {name: "3", exit: [8.0, 5.5, 5.0], anchor: [0.5, -0.4, 0.25]}
  - {name: "4", exit: [-8.0, 5.5, 5.0], anchor: [-0.5, -0.4, 0.25]}
  - {name: "5", exit: [-8.0, -5.5, 0.0], anchor: [-0.5, 0.4, -0.25],
     exit_pulley: {radius: 0.06, axis: [1.0, 0.0, 0.0]}}
  - {name: "6", exit: [8.0, -5.5, 0.0], anchor: [0.5, 0.4, -0.25],
     exit_pulley: {radius: 0.06, axis: [-1.0, 0.0, 0.0]}}
  - {name: "7", exit: [8.0, 5.5, 0.0], anchor: [0.5, -0.4, -0.25],
     exit_pulley: {radius: 0.06, axis: [-1.0, 0.0, 0.0]}}
  - {name: "8", exit: [-8.0, 5.5, 0.0], anchor: [-0.5, -0.4, -0.25],
     exit_pulley: {radius: 0.06, axis: [1.0, 0.0, 0.0]}}
statics: {cable_model: catenary}
frame: {x: [-8.0, 8.0], y: [-5.5, 5.5], z: [0.0, 5.0]}
workspace: {x: [-6.0, 6.0], y: [-4.0, 4.0], z: [1.0, 4.0]}
