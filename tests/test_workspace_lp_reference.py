"""Workspaces on linspace grids with a wrench box, checked point by point against a linear
program written here (scipy.optimize.linprog) from the geometry alone; the wrench sets of
the command line (--wrench-box, --wrench-offset, --no-gravity) and the components a robot's
model cannot balance.

The reference: a position is wrench-feasible when, for every vertex w of the wrench set
(the weight plus each corner of the box), some tensions lo <= t <= hi balance it,
sum_i t_i [u_i; b_i x u_i] + w = 0, with u_i the unit vector from the platform's anchor
p + b_i to the exit point a_i. The LP is solved with the tension box shrunk and widened by
1 mN: a point is checked where both agree (the kernel's tolerances lie in between).
"""

from __future__ import annotations

import itertools
import json
import re

import numpy as np
import pytest
from scipy.optimize import linprog

import cablekit as ck
from cablekit.cli import main
from cablekit.errors import InputError
from cablekit.workspace import WorkspaceOptions, WrenchSet, evaluate_points, evaluate_workspace
from conftest import EXAMPLES

ROBOTS = EXAMPLES / "robots"
ROWS = {"planar-body-4": [0, 1, 5], "planar-xz-point-3": [0, 2], "spatial-8": list(range(6))}
DELTA = 1e-3  # N


def _wrench_matrix(robot, p):
    """[u_i; b_i x u_i] on the robot's rows, from the geometry (orientation R = I)."""
    a, b = np.asarray(robot.exit_points), np.asarray(robot.anchors)
    d = a - (p + b)
    u = d / np.linalg.norm(d, axis=1, keepdims=True)
    return np.concatenate([u, np.cross(b, u)], axis=1).T[ROWS[robot.name]]


def _vertices(robot, box, gravity=True):
    """The external wrenches [f; m] (6,) at the corners of ``box`` (2, 6) plus the weight."""
    w0 = np.zeros(6)
    if gravity:
        g = robot.mass * np.asarray(robot.gravity)
        w0[:3] = g
        w0[3:] = np.cross(robot.center_of_mass, g)
    return [w0 + np.array(c) for c in itertools.product(*zip(box[0], box[1], strict=True))]


def _feasible(W, w, lo, hi):
    res = linprog(
        np.zeros(W.shape[1]),
        A_eq=W,
        b_eq=-w,
        bounds=list(zip(lo, hi, strict=True)),
        method="highs",
    )
    return res.status == 0


def _reference(robot, P, box, gravity=True):
    """+1 feasible with margin, -1 infeasible with margin, 0 undecided (within 1 mN)."""
    lo, hi = robot.tension_limits[:, 0], robot.tension_limits[:, 1]
    # A zero half-width gives repeated corners: each distinct wrench is solved once.
    verts = np.unique([v[ROWS[robot.name]] for v in _vertices(robot, box, gravity)], axis=0)
    out = []
    for p in P:
        W = _wrench_matrix(robot, p)
        if all(_feasible(W, v, lo + DELTA, hi - DELTA) for v in verts):
            out.append(1)
        else:
            outer = all(_feasible(W, v, lo - DELTA, hi + DELTA) for v in verts)
            out.append(0 if outer else -1)
    return np.array(out)


CASES = [
    # example, points per axis, box half-widths (N, N m), offset
    ("planar-body-4", (9, 7, 1), [2, 3, 0, 0, 0, 0.1], [1, 0, 0, 0, 0, 0]),
    ("planar-xz-point-3", (9, 1, 8), [3, 0, 2, 0, 0, 0], [0, 0, -1, 0, 0, 0]),
    ("spatial-8", (5, 4, 5), [10, 10, 0, 0, 0, 1], [0, 0, 5, 0, 0, 0]),
]


@pytest.mark.parametrize(("name", "points", "half", "offset"), CASES)
def test_workspace_points_match_an_lp(name, points, half, offset):
    robot = ck.load_robot(ROBOTS / f"{name}.yaml")
    box = np.array([np.subtract(offset, half), np.add(offset, half)], dtype=float)
    ws = evaluate_workspace(robot, points=points, wrench_box=box)
    assert ws.grid.shape == points  # linspace over the robot's workspace box
    P = ws.grid.all_positions()
    ref = _reference(robot, P, box)
    got = ws.mask.ravel()
    decided = ref != 0
    assert decided.mean() > 0.9
    np.testing.assert_array_equal(got[decided], ref[decided] > 0)
    assert (ref > 0).any() and (ref < 0).any()  # both kinds of points are tested
    # The mask-only evaluation (margins=False) gives the same mask and reasons.
    quick = evaluate_workspace(robot, points=points, wrench_box=box, margins=False)
    np.testing.assert_array_equal(quick.reason, ws.reason)


def test_no_gravity_matches_an_lp():
    robot = ck.load_robot(ROBOTS / "planar-xz-point-3.yaml")
    box = np.array([[-30.0, 0, -30, 0, 0, 0], [30.0, 0, 30, 0, 0, 0]])
    ws = evaluate_workspace(robot, points=(7, 1, 7), wrench_box=box, gravity=False)
    ref = _reference(robot, ws.grid.all_positions(), box, gravity=False)
    decided = ref != 0
    np.testing.assert_array_equal(ws.mask.ravel()[decided], ref[decided] > 0)
    with_weight = evaluate_workspace(robot, points=(7, 1, 7), wrench_box=box)
    assert with_weight.settings.get("gravity", True) and ws.settings["gravity"] is False
    assert not np.array_equal(with_weight.mask, ws.mask)


def test_cli_wrench_box_offset_and_no_gravity(capsys):
    robot = ck.load_robot(ROBOTS / "planar-body-4.yaml")
    box = np.array([[-1.0, -3, 0, 0, 0, -0.1], [3.0, 3, 0, 0, 0, 0.1]])
    want = evaluate_workspace(robot, points=(9, 7, 1), wrench_box=box, gravity=False)
    code = main(
        ["workspace", str(ROBOTS / "planar-body-4.yaml"), "--points", "9", "7", "1"]
        + ["--wrench-box", "2", "3", "0", "0", "0", "0.1"]
        + ["--wrench-offset", "1", "0", "0", "0", "0", "0", "--no-gravity", "--json", "-q"]
    )
    out, _ = capsys.readouterr()
    assert code == 0
    d = json.loads(out)
    assert d["feasible_count"] == want.feasible_count
    assert d["settings"]["wrench_box"] == box.tolist() and d["settings"]["gravity"] is False


@pytest.mark.parametrize(
    ("name", "box_row", "match"),
    [
        (
            "planar-xz-point-3",
            [0, 0, 0, 1.0, 0, 0],
            r"mx is outside .*a point mass takes no moment",
        ),
        (
            "planar-xz-point-3",
            [0, 2.0, 0, 0, 0, 0],
            r"fy is outside .* no force out of its xz plane",
        ),
        ("planar-body-4", [0, 0, 5.0, 0, 0, 0], r"fz is outside .* planar robot in the xy plane"),
    ],
)
def test_components_outside_the_model_are_refused(name, box_row, match):
    robot = ck.load_robot(ROBOTS / f"{name}.yaml")
    box = np.array([np.negative(box_row), box_row], dtype=float)
    with pytest.raises(InputError, match="wrench_box: " + match):
        evaluate_workspace(robot, points=(3, 1, 3) if "xz" in name else (3, 3, 1), wrench_box=box)
    with pytest.raises(InputError, match="wrench_vertices: " + match):
        evaluate_points(robot, [[0.0, 0.0, 0.0]], wrenches=WrenchSet(vertices=box))


def test_cli_refuses_a_moment_on_a_point_mass(capsys, tmp_path):
    out_path = tmp_path / "w.nc"
    argv = ["workspace", str(ROBOTS / "planar-xz-point-3.yaml"), "--wrench-box", "1", "0", "1"]
    code = main(argv + ["0", "0", "0.5", "--out", str(out_path)])
    out, err = capsys.readouterr()
    assert code == 1 and out == "" and not out_path.exists()
    assert re.fullmatch(r"error: --wrench-box: mz is outside .*give 0 there\n", err)


def test_bad_wrench_options(capsys):
    for argv, match in (
        (["--wrench-box", "-1", "0", "0", "0", "0", "0"], "--wrench-box: expected half-widths"),
        (["--wrench-offset", "1", "0", "0", "0", "0", "0"], "--wrench-offset: is the centre"),
        (["--no-gravity", "--condition", "static"], "gravity: the static condition"),
    ):
        code = main(["workspace", "cdsmg-b", "--step", "0.5", *argv])
        _, err = capsys.readouterr()
        assert code == 1 and match in err and len(err.strip().splitlines()) == 1


def test_closure_failures_are_not_tension_limits():
    robot = ck.load_robot(ROBOTS / "planar-xz-point-3.yaml")
    # Inside the triangle of exit points the cables span the plane positively; above the
    # two upper exits (z > 1) every cable pulls down: no closure, and no limit is involved.
    res = evaluate_points(
        robot, [[0.0, 0.0, 0.0], [0.0, 0.0, 1.5]], options=WorkspaceOptions(condition="closure")
    )
    assert res.status.tolist() == ["ok", "no-closure"]
    ws = evaluate_workspace(robot, bounds=[-1, 1, 0, 0, -1.2, 1.6], step=0.2, condition="closure")
    assert set(ws.reason_counts()) <= {"ok", "no-closure", "singular"}
    assert ws.reason_counts()["no-closure"] > 0


def test_mask_only_stops_early_but_keeps_the_verdict(rng):
    """margins=False on a redundant robot: the same reasons. Inside, the tension margin is
    either the same or, where the least-norm certificate proved the pose inside, a lower
    bound of it of at least CERT_RTOL times the largest bound (tensions shrunk by it still
    balance every vertex, by LP); outside, the margin of the first facet every pose of a
    block violates (negative, at least the smallest)."""
    from cablekit.workspace import build_problem, evaluate_positions
    from cablekit.workspace.conditions import reference_wrench_matrix
    from cablekit.workspace.hyperplane import lp_feasible
    from cablekit.workspace.kernels import CERT_RTOL

    robot = ck.load_robot(ROBOTS / "spatial-8.yaml")
    box = np.array([[-10.0, -10, -10, -1, -1, -1], [10.0, 10, 10, 1, 1, 1]])
    pr = build_problem(robot, wrench_box=box)
    P = rng.uniform([-1.9, -1.4, 0.1], [1.9, 1.4, 2.9], size=(2000, 3))
    full = evaluate_positions(pr, P)
    quick = evaluate_positions(pr, P, margins=False)
    np.testing.assert_array_equal(quick["reason"], full["reason"])
    inside = full["reason"] == 0
    assert 100 < inside.sum() < 1900
    tq, tf = quick["tension_margin"][inside], full["tension_margin"][inside]
    assert (tq <= tf + 1e-9).all()
    bound = ~np.isclose(tq, tf, rtol=1e-7, atol=1e-9)
    assert 50 < bound.sum() < inside.sum()  # both kinds occur on this box
    tol = CERT_RTOL * max(1.0, np.abs(pr.lo).max(), np.abs(pr.hi).max())
    assert (tq[bound] >= tol).all()
    W = reference_wrench_matrix(pr, P[inside][bound][:20])
    for Wk, d in zip(W, tq[bound][:20], strict=True):
        assert lp_feasible(Wk, pr.lo + 0.999 * d, pr.hi - 0.999 * d, pr.required)
    out = full["reason"] == 2
    assert (quick["tension_margin"][out] < 0).all()
    assert (quick["tension_margin"][out] >= full["tension_margin"][out] - 1e-9).all()
