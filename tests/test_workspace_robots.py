"""Robots used by the workspace tests, built from robot-file text (independent of the
example files), and checks that they compile as intended."""

from __future__ import annotations

import numpy as np

from cablekit.model.io import parse_spec, yaml_load
from cablekit.model.robot import Robot

SPATIAL_8 = """
name: spatial-8-test
description: 6-DOF platform on 8 cables, crossed layout (as examples/robots/spatial-8.yaml)
gravity: [0.0, 0.0, -9.81]
platform: {motion: spatial, mass: 5.0, size: [0.4, 0.3, 0.2]}
home: {position: [0.0, 0.0, 1.5]}
cable_defaults: {tension_limits: [5.0, 500.0], stiffness: 2.0e5, drum_radius: 0.04}
cables:
  - {name: "1", exit: [-2.0, -1.5, 3.0], anchor: [-0.2, 0.15, 0.1]}
  - {name: "2", exit: [2.0, -1.5, 3.0], anchor: [0.2, 0.15, 0.1]}
  - {name: "3", exit: [2.0, 1.5, 3.0], anchor: [0.2, -0.15, 0.1]}
  - {name: "4", exit: [-2.0, 1.5, 3.0], anchor: [-0.2, -0.15, 0.1]}
  - {name: "5", exit: [-2.0, -1.5, 0.0], anchor: [-0.2, 0.15, -0.1]}
  - {name: "6", exit: [2.0, -1.5, 0.0], anchor: [0.2, 0.15, -0.1]}
  - {name: "7", exit: [2.0, 1.5, 0.0], anchor: [0.2, -0.15, -0.1]}
  - {name: "8", exit: [-2.0, 1.5, 0.0], anchor: [-0.2, -0.15, -0.1]}
workspace: {x: [-1.5, 1.5], y: [-1.0, 1.0], z: [0.5, 2.5]}
"""

SPATIAL_6 = """
name: spatial-6-test
description: >-
  6-DOF platform on 6 cables from 3 exit points to 3 anchors (a suspended inverted
  Stewart platform, as the NIST RoboCrane): square W, relies on gravity
gravity: [0.0, 0.0, -9.81]
platform: {motion: spatial, mass: 5.0, size: [0.4, 0.4, 0.1]}
home: {position: [0.0, 0.0, 1.0]}
cable_defaults: {tension_limits: [1.0, 300.0], stiffness: 2.0e5, drum_radius: 0.04}
cables:
  - {name: "1", exit: [0.0, 2.0, 3.0], anchor: [0.2165, 0.125, 0.05]}
  - {name: "2", exit: [0.0, 2.0, 3.0], anchor: [-0.2165, 0.125, 0.05]}
  - {name: "3", exit: [-1.7321, -1.0, 3.0], anchor: [-0.2165, 0.125, 0.05]}
  - {name: "4", exit: [-1.7321, -1.0, 3.0], anchor: [0.0, -0.25, 0.05]}
  - {name: "5", exit: [1.7321, -1.0, 3.0], anchor: [0.0, -0.25, 0.05]}
  - {name: "6", exit: [1.7321, -1.0, 3.0], anchor: [0.2165, 0.125, 0.05]}
workspace: {x: [-1.0, 1.0], y: [-1.0, 1.0], z: [0.5, 2.0]}
"""

PLANAR_POINT_3 = """
name: planar-point-test
description: point mass in a vertical plane on 3 cables (as examples/robots/planar-point-3.yaml)
gravity: [0.0, -9.81, 0.0]
platform: {motion: planar-point, mass: 2.0}
home: {position: [0.0, 0.0, 0.0]}
cable_defaults: {tension_limits: [1.0, 200.0], stiffness: 5.0e4, drum_radius: 0.03}
cables:
  - {name: left, exit: [-1.0, 1.0, 0.0], anchor: [0.0, 0.0, 0.0]}
  - {name: right, exit: [1.0, 1.0, 0.0], anchor: [0.0, 0.0, 0.0]}
  - {name: bottom, exit: [0.0, -1.2, 0.0], anchor: [0.0, 0.0, 0.0]}
workspace: {x: [-0.8, 0.8], y: [-1.0, 0.9], z: [0.0, 0.0]}
"""


def robot_from_text(text: str) -> Robot:
    return Robot.from_spec(parse_spec(yaml_load(text), source="<test>"))


def spatial8() -> Robot:
    return robot_from_text(SPATIAL_8)


def spatial6() -> Robot:
    return robot_from_text(SPATIAL_6)


def planar_point3() -> Robot:
    return robot_from_text(PLANAR_POINT_3)


def test_test_robots_compile():
    r8, r6, rp = spatial8(), spatial6(), planar_point3()
    assert (r8.n_cables, r8.motion, r8.wrench_rows()) == (8, "spatial", (0, 1, 2, 3, 4, 5))
    assert (r6.n_cables, len(r6.wrench_rows())) == (6, 6)
    assert (rp.n_cables, rp.wrench_rows()) == (3, (0, 1))
    np.testing.assert_allclose(rp.gravity, [0.0, -9.81, 0.0])
