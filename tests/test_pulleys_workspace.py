"""Workspaces of robots with exit pulleys: the compiled kernels against the NumPy path (the
routed wrench matrices of :func:`cablekit.wrench_matrix`, hyperplane shifting, the vertex
test and linear programming), degenerate positions and wraps beyond the range as reasons,
and interference measured from the tangent points."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import cablekit as ck
from cablekit.kernels.status import Status
from cablekit.model import builtin_text
from cablekit.model.compile import compile_spec
from cablekit.model.io import parse_spec, yaml_load
from cablekit.workspace import (
    build_problem,
    evaluate_positions,
    hyperplane_margins,
    lp_feasible,
    vertex_margins,
)
from cablekit.workspace.conditions import reference_wrench_matrix
from conftest import EXAMPLES

MARGINS = ("margin", "force_margin", "moment_margin", "tension_margin")


def compiled(data):
    return compile_spec(parse_spec(data))


@pytest.fixture(scope="module")
def pulley8():
    data = yaml_load((EXAMPLES / "robots" / "spatial-8.yaml").read_text())
    data["cable_defaults"]["exit_pulley"] = {"radius": 0.05, "axis": [0.0, 0.0, -1.0]}
    for c in data["cables"][4:]:
        c["exit_pulley"] = {"radius": 0.05, "axis": [0.0, 0.0, 1.0]}
    data["cables"][1]["exit_pulley"] = {"radius": 0.08, "axis": [0.3, -0.2, -1.0]}
    return compiled(data)


@pytest.fixture(scope="module")
def cdsmg_pulleys():
    data = yaml_load(builtin_text("cdsmg-b"))
    data["cable_defaults"]["exit_pulley"] = {"radius": 0.03, "axis": [0.0, 0.0, -1.0]}
    return compiled(data)


def _positions(rng, robot, n):
    b = np.asarray(robot.workspace_bounds)
    return rng.uniform(b[:, 0], b[:, 1], size=(n, 3))


def _close(a, b, rtol=1e-7, atol=1e-8):
    a, b = np.asarray(a, float), np.asarray(b, float)
    same_inf = np.isinf(a) & np.isinf(b) & (np.sign(a) == np.sign(b))
    return bool((same_inf | np.isclose(a, b, rtol=rtol, atol=atol)).all())


def _against_numpy(robot, P, rotation=None, **kw):
    """The kernel's mask and margins against the NumPy path's routed W (from the robot, not
    from the problem): hyperplane shifting for every position, LP for the mask, the vertex
    test for a square W."""
    pr = build_problem(robot, rotation=rotation, **kw)
    assert pr.exit_pulleys is not None
    res = evaluate_positions(pr, P)
    W = ck.wrench_matrix(robot, P, rotation, **({"model": kw["model"]} if "model" in kw else {}))
    np.testing.assert_allclose(reference_wrench_matrix(pr, P), W, atol=1e-14)
    hp = [hyperplane_margins(w, pr.lo, pr.hi, pr.required, moment_rows=pr.moment_rows) for w in W]
    np.testing.assert_array_equal(res["mask"], [h["feasible"] for h in hp])
    lp = [lp_feasible(w, pr.lo, pr.hi, pr.required) for w in W]
    np.testing.assert_array_equal(res["mask"], lp)
    for k in MARGINS:
        assert _close(res[k], [h[k] for h in hp], rtol=1e-6, atol=1e-6), k
    if pr.square:
        ref = vertex_margins(W, pr.lo, pr.hi, pr.required, moment_rows=pr.moment_rows)
        np.testing.assert_array_equal(res["mask"], ref["feasible"])
        for k in MARGINS:
            assert _close(res[k], ref[k]), k
    return pr, res


@pytest.mark.parametrize("yaw", [0.0, 0.3])
def test_redundant_robot_against_numpy(pulley8, yaw):
    rng = np.random.default_rng(11)
    P = _positions(rng, pulley8, 150)
    box = np.array([[-5.0, -5, -5, -0.5, -0.5, -0.5], [5.0, 5, 5, 0.5, 0.5, 0.5]])
    R = Rotation.from_euler("z", yaw).as_matrix()
    _, res = _against_numpy(pulley8, P, rotation=R, wrench_box=box)
    assert 10 < res["mask"].sum() < len(P)


def test_square_robot_against_numpy(cdsmg_pulleys):
    rng = np.random.default_rng(12)
    P = _positions(rng, cdsmg_pulleys, 200)
    for model in ("full", "translational"):
        pr, res = _against_numpy(cdsmg_pulleys, P, model=model)
        assert res["mask"].sum() > 20
    assert not pr.square  # translational: 4 x 7, hyperplane shifting


def test_static_and_closure_conditions(pulley8):
    rng = np.random.default_rng(13)
    P = _positions(rng, pulley8, 100)
    for condition in ("static", "closure"):
        pr = build_problem(pulley8, condition=condition)
        res = evaluate_positions(pr, P)
        W = ck.wrench_matrix(pulley8, P)
        hp = [
            hyperplane_margins(w, pr.lo, pr.hi, pr.required, moment_rows=pr.moment_rows) for w in W
        ]
        assert _close(res["tension_margin"], [h["tension_margin"] for h in hp], 1e-6, 1e-6)


def test_pulleys_change_the_workspace(pulley8):
    """The routed directions are not the straight ones: some positions change side."""
    straight = pulley8.replace(exit_pulley_radius=np.zeros(8))
    rng = np.random.default_rng(14)
    P = _positions(rng, pulley8, 3000)
    box = np.array([[-5.0, -5, -5, -0.5, -0.5, -0.5], [5.0, 5, 5, 0.5, 0.5, 0.5]])
    a = evaluate_positions(build_problem(pulley8, wrench_box=box), P)
    b = evaluate_positions(build_problem(straight, wrench_box=box), P)
    assert build_problem(straight).exit_pulleys is None
    changed = a["mask"] != b["mask"]
    assert 0 < changed.sum() < 0.2 * len(P)
    assert np.abs(a["tension_margin"] - b["tension_margin"])[a["mask"] & b["mask"]].max() > 0.01


def test_degenerate_and_wrap_reasons(pulley8):
    robot = pulley8.replace(exit_pulley_max_wrap=np.r_[np.full(4, np.pi), np.full(4, 1.2)])
    on_axis = robot.exit_points[4] - robot.anchors[4] + [0.0, 0.0, 1.0]
    P = np.array([on_axis, [0.0, 0.0, 0.3], [0.0, 0.0, 1.5]])
    g = ck.exit_pulley_geometry(robot, P)
    assert (g.status[0] == Status.DEGENERATE).any()
    assert (g.status[1] == Status.UNREACHABLE).any() and (g.status[2] == Status.OK).all()
    for condition in ("feasible", "closure"):
        res = evaluate_positions(build_problem(robot, condition=condition), P)
        assert res["reason"][0] == Status.SINGULAR and np.isneginf(res["margin"][0])
        assert res["reason"][1] == Status.UNREACHABLE and not res["mask"][1]
        for k in MARGINS:
            assert np.all(np.isfinite(res[k][1:])), k
    full = evaluate_positions(build_problem(pulley8), P[1:])
    assert full["reason"][0] != Status.UNREACHABLE  # pi is enough at z = 0.3 m


def test_evaluate_workspace_with_pulleys(pulley8):
    from cablekit.workspace import evaluate_workspace

    ws = evaluate_workspace(pulley8, step=0.25, check_interference=True)
    straight = evaluate_workspace(pulley8.replace(exit_pulley_radius=np.zeros(8)), step=0.25)
    assert ws.mask.any() and 0 < ws.volume_m3 != straight.volume_m3


def test_interference_from_the_tangent_points(pulley8):
    """Cable-cable: against segment distances from the NumPy geometry's tangent points;
    cable-platform: the free segments' length inside the platform box. Some positions
    change verdict against the straight cables."""
    from cablekit.workspace.interference import INSIDE_TOLERANCE, interference, segment_distance
    from cablekit.workspace.interference import _inside_length as inside_length

    robot = pulley8.replace(cable_diameter=np.full(8, 0.03))
    rng = np.random.default_rng(15)
    P = _positions(rng, robot, 400)
    R = Rotation.from_euler("xyz", [0.5, -0.4, 1.2]).as_matrix()
    it = interference(robot, P, R)
    g = ck.exit_pulley_geometry(robot, P, np.broadcast_to(R, (len(P), 3, 3)))
    T = g.tangent_points
    B = P[:, None, :] + robot.anchors @ R.T
    for p, (i, j) in enumerate(it.pair_index):
        d = segment_distance(T[:, i], B[:, i], T[:, j], B[:, j])
        np.testing.assert_array_equal((it.pairs >> np.uint64(p)) & np.uint64(1), d < 0.03)
    inside = inside_length((T - P[:, None, :]) @ R, robot.anchors, 0.5 * robot.box_size)
    for i in range(8):
        hit = inside[:, i] > INSIDE_TOLERANCE
        np.testing.assert_array_equal((it.platform >> np.uint64(i)) & np.uint64(1), hit)
    straight = interference(robot.replace(exit_pulley_radius=np.zeros(8)), P, R)
    assert it.pair_index.tolist() == straight.pair_index.tolist()
    assert it.cable_cable.sum() > 10 and it.cable_platform.sum() > 10
    assert (it.pairs != straight.pairs).any() and (it.platform != straight.platform).any()
