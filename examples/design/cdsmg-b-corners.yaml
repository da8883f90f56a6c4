# A design space for cdsmg-b: the loop and cable 3 (parallelogram 12-3) exit from the front
# third of the ceiling, the pairs 4-5 and 6-7 from the back third, mirrored through x = 0;
# every anchor on the platform's top face, kept 2 cm inside its edges.
# Use:  cablekit design optimize cdsmg-b --space examples/design/cdsmg-b-corners.yaml ...
exits: {x: [-2.0, 2.0], y: [0.6, 1.75], z: [3.0, 3.0]}        # F0 (m): the back third
anchors: {x: [-0.23, 0.23], y: [-0.23, 0.23], z: [0.1, 0.1]}  # F1 (m): the top face
cables:
  # the front third; branch 1's exit stands 4 cm beyond the frame's y face in the base robot
  "1": {exit: {x: [-1.0, 1.0], y: [-1.79, -0.6], z: [3.0, 3.0]}}
  "2": {exit: {x: [-1.0, 1.0], y: [-1.75, -0.6], z: [3.0, 3.0]}}
  "3": {exit: {x: [-1.0, 1.0], y: [-1.75, -0.6], z: [3.0, 3.0]}}
symmetry:
  plane: yz                    # x -> -x
  mirror: {"6": "4", "7": "5"}  # branch: the branch it mirrors
