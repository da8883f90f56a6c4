"""Every tension distribution through solve_tensions, the trajectory and the CLI.

The compiled kernel and the NumPy reference agree pose by pose on status and tensions, each
feasible pose satisfies the method's optimality certificate (equilibrium and limits; LP
duality for the LPs), and the QP agrees with quadprog on the 16-cable robot (redundancy 10:
far more active sets than the old enumeration could try).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
from cablekit.cli import main
from cablekit.distributions import lp_certificate, lp_objective
from cablekit.spatial import rotation_from_rpy
from cablekit.statics import TENSION_METHODS, external_wrench
from cablekit.trajectory import joint_space_profile, reference_trajectory

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"
LP_METHODS = ["min-1-norm", "min-inf-norm", "max-margin"]
REDUNDANT = {
    "cdsmg-a": "cdsmg-a",
    "planar-point-3": EXAMPLES / "planar-point-3.yaml",
    "spatial-8": EXAMPLES / "spatial-8.yaml",
    "spatial-16": EXAMPLES / "spatial-16.yaml",
}


def poses(robot, n, seed):
    rng = np.random.default_rng(seed)
    b = robot.workspace_bounds
    p = rng.uniform(b[:, 0], b[:, 1], (n, 3))
    kw = {}
    if robot.motion == "spatial":
        kw["rpy"] = rng.uniform(-0.25, 0.25, (n, 3))
    elif robot.motion == "planar":
        rpy = np.zeros((n, 3))
        rpy[:, 2] = rng.uniform(-0.25, 0.25, n)
        kw["rpy"] = rpy
    if robot.has_loop:
        kw["gamma"] = rng.uniform(-0.5, 0.5, n)
    return p, kw


def problem(robot, p, kw, k):
    """W, w, lo, hi of pose k, by the public functions."""
    R = rotation_from_rpy(kw["rpy"][k]) if "rpy" in kw else None
    W = ck.wrench_matrix(robot, p[k], R)
    g = kw["gamma"][k] if "gamma" in kw else 0.0
    w = external_wrench(robot, R, gamma=g)
    return W, w, robot.tension_limits[:, 0], robot.tension_limits[:, 1]


@pytest.mark.parametrize("name", list(REDUNDANT))
@pytest.mark.parametrize("method", ["qp", *LP_METHODS])
def test_kernel_and_reference_agree_and_are_optimal(name, method):
    robot = ck.load_robot(REDUNDANT[name])
    p, kw = poses(robot, 80, 1)
    a = ck.solve_tensions(robot, p, method=method, backend="numba", **kw)
    b = ck.solve_tensions(robot, p, method=method, backend="numpy", **kw)
    assert a.method == method
    np.testing.assert_array_equal(a.status, b.status)
    hi = robot.tension_limits[:, 1].max()
    # The QP is exact in both; the LP tie-break of the kernel is on a face widened by
    # LP_FACE_RTOL * scale (cablekit.kernels.tolerances).
    tol = 1e-9 if method == "qp" else 1e-7
    np.testing.assert_allclose(a.tensions, b.tensions, rtol=0, atol=tol * hi)
    assert a.feasible.any()
    for k in np.flatnonzero(a.feasible)[:25]:
        W, w, lo, hi_ = problem(robot, p, kw, k)
        t = a.tensions[k]
        assert np.all(t >= lo) and np.all(t <= hi_)
        np.testing.assert_allclose(W @ t, -w, atol=1e-9 * hi)
        if method != "qp":
            assert lp_certificate(method, W, w, lo, hi_, t)["max"] < 1e-9
    if method in LP_METHODS:
        # Each LP method is best on its own criterion among all the methods.
        others = {m: ck.solve_tensions(robot, p, method=m, **kw) for m in ["qp", *LP_METHODS]}
        for k in np.flatnonzero(a.feasible)[:25]:
            lo, hi_ = robot.tension_limits.T
            mine = lp_objective(method, a.tensions[k], lo, hi_)
            for other in others.values():
                theirs = lp_objective(method, other.tensions[k], lo, hi_)
                if method == "max-margin":
                    assert mine >= theirs - 1e-9 * hi
                else:
                    assert mine <= theirs + 1e-9 * hi


def test_qp_on_16_cables_equals_quadprog():
    quadprog = pytest.importorskip("quadprog")
    robot = ck.load_robot(REDUNDANT["spatial-16"])
    p, kw = poses(robot, 200, 2)
    res = ck.solve_tensions(robot, p, method="qp", **kw)
    assert res.feasible.mean() > 0.5
    m = robot.n_cables
    for k in np.flatnonzero(res.feasible)[:60]:
        W, w, lo, hi = problem(robot, p, kw, k)
        C = np.c_[W.T, np.eye(m), -np.eye(m)]
        ref = quadprog.solve_qp(np.eye(m), np.zeros(m), C, np.r_[-w, lo, -hi], W.shape[0])[0]
        np.testing.assert_allclose(res.tensions[k], ref, rtol=0, atol=1e-9 * hi.max())
    # Infeasible poses: the least-norm equilibrium (no SLSQP, no candidate cap).
    for k in np.flatnonzero(res.status == "infeasible")[:10]:
        W, w, *_ = problem(robot, p, kw, k)
        np.testing.assert_allclose(res.tensions[k], -np.linalg.pinv(W) @ w, atol=1e-9)


def test_auto_is_exact_for_square_and_qp_otherwise(cdsmg_b):
    assert ck.solve_tensions(cdsmg_b, [0, 0, 1.2]).method == "exact"
    assert ck.solve_tensions(ck.load_robot("cdsmg-a"), [0, 0, 1.2]).method == "qp"
    with pytest.raises(ck.InputError, match="method: expected one of"):
        ck.solve_tensions(cdsmg_b, [0, 0, 1.2], method="least-squares")
    # Square W: every LP criterion has the one equilibrium as its optimum.
    p, kw = poses(cdsmg_b, 50, 3)
    ex = ck.solve_tensions(cdsmg_b, p, **kw)
    for method in ["qp", *LP_METHODS]:
        res = ck.solve_tensions(cdsmg_b, p, method=method, **kw)
        np.testing.assert_array_equal(res.feasible, ex.feasible)
        f = ex.feasible
        np.testing.assert_allclose(res.tensions[f], ex.tensions[f], rtol=1e-9, atol=1e-9)
        assert set(res.status[~f]) <= {"infeasible", "singular"}


def test_trajectory_solves_every_method_as_solve_tensions_does():
    robot = ck.load_robot("cdsmg-a")
    traj = reference_trajectory()
    for method in ["qp", "closed-form", *LP_METHODS]:
        prof = joint_space_profile(robot, traj, rate=50, method=method, dynamics="static")
        ref = ck.solve_tensions(
            robot,
            prof.sample.position,
            gamma=np.zeros(len(prof.sample.t)),
            method=method,
            backend="numba",
        )
        np.testing.assert_array_equal(prof.tension_status, ref.status)
        np.testing.assert_allclose(prof.tensions, ref.tensions, rtol=0, atol=1e-9)
        if method == "qp":
            # Warm-started along time = the cold NumPy reference, sample by sample.
            cold = ck.solve_tensions(
                robot, prof.sample.position, method="qp", backend="numpy", gamma=0.0
            )
            np.testing.assert_array_equal(prof.tension_status, cold.status)
            np.testing.assert_allclose(prof.tensions, cold.tensions, rtol=0, atol=1e-9)


def test_trajectory_warm_start_gives_the_cold_answer():
    # Along time the QP starts from the previous sample's active set; solve_tensions on the
    # samples in reverse order starts each chunk from different sets: the same tensions.
    robot = ck.load_robot(REDUNDANT["spatial-8"])
    t = np.linspace(0.0, 1.0, 400)
    pos = np.c_[1.2 * np.sin(2 * np.pi * t), 0.8 * np.cos(2 * np.pi * t), 1.5 + 0.6 * t]
    fwd = ck.solve_tensions(robot, pos, method="qp", backend="numba")
    rev = ck.solve_tensions(robot, pos[::-1], method="qp", backend="numba")
    np.testing.assert_array_equal(fwd.status, rev.status[::-1])
    np.testing.assert_allclose(fwd.tensions, rev.tensions[::-1], rtol=0, atol=1e-10)
    # The path crosses several active sets (which tensions sit at the lower limit).
    lo = robot.tension_limits[:, 0]
    assert len({tuple(np.isclose(t, lo, atol=1e-9)) for t in fwd.tensions}) > 3


@pytest.mark.parametrize("method", ["max-margin", "min-1-norm"])
def test_cli_statics_method(method, capsys):
    path = str(REDUNDANT["spatial-8"])
    assert main(["statics", path, "--position", "0", "0", "1.5", "--method", method, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    rec = out[0] if isinstance(out, list) else out
    assert "tensions" in json.dumps(rec) and method in json.dumps(out)
    assert main(["statics", path, "--position", "0", "0", "1.5", "--method", "lsq"]) == 1
    assert "method: expected one of" in capsys.readouterr().err


def test_every_method_is_listed():
    assert set(TENSION_METHODS) == {
        "auto",
        "exact",
        "closed-form",
        "qp",
        "min-1-norm",
        "min-inf-norm",
        "max-margin",
    }
