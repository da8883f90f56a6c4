# CDSMG, arrangement c: 6 cables; the loop parallelogram on the top plane, pairs 4-5 and
# 6-7 vertical (one anchor on the top plane, one on the bottom) (paper Fig. 6c).
# Geometry: the assumed reference geometry of the cablekit design reference, section 8
# (the paper gives no coordinates). SI units throughout.
name: cdsmg-c
description: >-
  Cable-Driven Schoenflies-Motion Generator, arrangement c (6 cables, loop parallelogram
  on top, pairs 4-5 and 6-7 vertical), 4 motors driving 7 drums through a differential.
gravity: [0.0, 0.0, -9.81]
platform:
  motion: translational        # the parallelograms hold R = I
  mass: 8.0
  center_of_mass: [0.0, 0.0, 0.0]
  inertia: [0.1933, 0.1933, 0.3333]
  size: [0.5, 0.5, 0.2]
home:
  position: [0.0, 0.0, 1.2]
  alpha: 0.0
cable_defaults:
  tension_limits: [1.0, 150.0]
  stiffness: 1.0e5
  damping: 50.0
  diameter: 0.002
  max_speed: 5.9
cables:
  - {name: "1", exit: [0.000, -1.79, 3.0], anchor: [-0.20, -0.04, 0.10]}
  - {name: "2", exit: [0.000, -1.71, 3.0], anchor: [-0.20, 0.04, 0.10]}
  - {name: "3", exit: [0.400, -1.75, 3.0], anchor: [0.20, 0.00, 0.10]}
  - {name: "4", exit: [1.90, 1.50, 3.0], anchor: [0.15, -0.10, 0.10]}
  - {name: "5", exit: [1.90, 1.50, 2.80], anchor: [0.15, -0.10, -0.10]}
  - {name: "6", exit: [-1.90, 1.50, 3.0], anchor: [-0.15, -0.10, 0.10]}
  - {name: "7", exit: [-1.90, 1.50, 2.80], anchor: [-0.15, -0.10, -0.10]}
loops:
  - name: loop
    branches: ["1", "2"]
    signs: [-1, 1]             # rho1 = l1 - r_p alpha, rho2 = l2 + r_p alpha
    pulley: {center: [0.0, 0.0, 0.10], axis: [0.0, 0.0, 1.0], radius: 0.04, inertia: 2.0e-4}
drums:
  - {name: "1", radius: 0.02}
  - {name: "2", radius: 0.02}
  - {name: "3", radius: 0.02}
  - {name: "4", radius: 0.02}
  - {name: "5", radius: 0.02}
  - {name: "6", radius: 0.02}
  - {name: "7", radius: 0.02}
motors:
  - {name: A}
  - {name: B}
  - {name: C}
  - {name: D}
transmission:                  # composes the corrected J_DD* (design erratum 1)
  - {type: direct, motor: B, drum: "1"}
  - {type: differential, carrier: A, sun: B, output: "2"}
  - {type: direct, motor: A, drum: "3"}
  - {type: shaft, motor: C, drums: ["4", "5"]}
  - {type: shaft, motor: D, drums: ["6", "7"]}
parallelograms:
  - {name: "12-3", sides: [["1", "2"], ["3"]]}
  - {name: "4-5", sides: [["4"], ["5"]]}
  - {name: "6-7", sides: [["6"], ["7"]]}
statics:
  model: full
  pulley_load: platform
frame: {x: [-2.0, 2.0], y: [-1.75, 1.75], z: [0.0, 3.0]}
workspace: {x: [-1.9, 1.9], y: [-1.6, 1.6], z: [0.3, 2.6]}
