# A design space for cdsmg-c whose vertical pairs 4-5 and 6-7 are anchored on the
# platform's side faces x1 = +0.25 and x1 = -0.25 instead of its top and bottom faces.
# With the built-in geometry, branches 5 and 7 run from the bottom face up through the
# platform box at every position (cable-platform interference), so every design of the
# default space interferes; on a side face a cable can leave the box outwards.
# Use:  cablekit design optimize cdsmg-c --space examples/design/cdsmg-c-side-anchors.yaml ...
exits: {x: [-2.0, 2.0], y: [-1.75, 1.75], z: [3.0, 3.0]}       # F0 (m): the ceiling
anchors: {x: [-0.25, 0.25], y: [-0.25, 0.25], z: [0.1, 0.1]}   # F1 (m): the top face
cables:
  "1": {exit: {x: [-2.0, 2.0], y: [-1.79, 1.75], z: [3.0, 3.0]}}  # 4 cm beyond the frame
  "4": {anchor: {x: [0.25, 0.25], y: [-0.25, 0.25], z: [0.1, 0.1]}}
  "5": {anchor: {x: [0.25, 0.25], y: [-0.25, 0.25], z: [-0.1, -0.1]},
        exit: {x: [-2.0, 2.0], y: [-1.75, 1.75], z: [2.8, 2.8]}}   # 0.2 m below the ceiling
  "6": {anchor: {x: [-0.25, -0.25], y: [-0.25, 0.25], z: [0.1, 0.1]}}
  "7": {anchor: {x: [-0.25, -0.25], y: [-0.25, 0.25], z: [-0.1, -0.1]},
        exit: {x: [-2.0, 2.0], y: [-1.75, 1.75], z: [2.8, 2.8]}}
symmetry: {plane: yz, mirror: {"6": "4", "7": "5"}}
