"""The 3-D view of a robot with exit pulleys: each cable drawn over its wheel (from the exit
point along the rim to the tangent point, then to the anchor) and the wheels' rims."""

from __future__ import annotations

import numpy as np
import pytest

import cablekit as ck
from cablekit.viewer.scene import WRAP_POINTS, build_scene
from conftest import EXAMPLES

ROBOT = EXAMPLES / "robots" / "large-8-pulleys.yaml"


@pytest.fixture(scope="module")
def robot():
    return ck.load_robot(ROBOT)


def test_cables_wrap_over_the_wheels(robot):
    P = np.array([[0.0, 0.0, 2.5], [3.0, -2.0, 1.5]])
    scene = build_scene(robot, P)
    pts = scene.node("cables").points  # (T, m * (WRAP_POINTS + 3), 3)
    per = WRAP_POINTS + 3
    assert pts.shape == (2, 8 * per, 3)
    for k in range(2):
        g = ck.exit_pulley_geometry(robot, P[k])
        B = P[k] + robot.anchors
        for i in range(8):
            c = pts[k, i * per : (i + 1) * per]
            np.testing.assert_allclose(c[0], robot.exit_points[i], atol=1e-12)
            np.testing.assert_allclose(c[WRAP_POINTS], g.tangent_points[i], atol=1e-12)
            np.testing.assert_allclose(c[WRAP_POINTS + 1], B[i], atol=1e-12)
            assert np.isnan(c[-1]).all()
            arc = c[: WRAP_POINTS + 1]
            r = robot.exit_pulley_radius[i]
            # On the rim, in the wheel's plane, and as long as the wrap r beta.
            np.testing.assert_allclose(np.linalg.norm(arc - g.centers[i], axis=-1), r, atol=1e-12)
            normal = np.cross(robot.exit_pulley_axis[i], g.swivel_direction[i])
            np.testing.assert_allclose((arc - g.centers[i]) @ normal, 0.0, atol=1e-12)
            chord = np.linalg.norm(np.diff(arc, axis=0), axis=-1).sum()
            assert chord == pytest.approx(r * g.wrap[i], rel=2e-3)
    rims = scene.node("exit_pulleys").points
    assert rims.shape == (2, 8 * (4 * WRAP_POINTS + 2), 3)


def test_still_view_and_html(robot, tmp_path):
    pytest.importorskip("plotly")
    from cablekit.viewer import write_html

    scene = build_scene(robot)
    assert scene.n_frames == 1 and scene.node("exit_pulleys").points.ndim == 2
    out = write_html(scene, tmp_path / "view.html")
    assert "exit pulleys" in out.read_text()
