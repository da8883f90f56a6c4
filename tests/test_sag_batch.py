"""Per-pose tension limits in one batched solve (the catenary statics' exit-end limits):
the compiled kernels with rows of limits against one solve per pose with its own limits."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
from cablekit.kernels.batch import SOLVE, solve_batch
from cablekit.kernels.solve import METHODS
from cablekit.kernels.status import Status
from cablekit.sag import cable_statics, solve_distribution
from cablekit.statics import wrench_matrix
from cablekit.transmission import torque_matrix

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"


@pytest.fixture(scope="module")
def ipanema():
    return ck.load_robot(EXAMPLES / "ipanema-8.yaml")


def _poses(robot, n, seed):
    rng = np.random.default_rng(seed)
    b = robot.workspace_bounds
    return rng.uniform(b[:, 0], b[:, 1], (n, 3))


@pytest.mark.parametrize(
    # The LP kernel typed for rows of limits is compiled here only (a minute on a cold cache).
    "method",
    ["qp", pytest.param("min-1-norm", marks=pytest.mark.slow)],
)
def test_rows_of_limits_equal_one_solve_per_pose(ipanema, method):
    # Random limits per pose (shifted by up to 30 N, some so far that no tension fits):
    # the batch with rows of limits against the same kernels called once per pose with
    # that pose's limits as a shared (m,) array.
    r = ipanema
    P = _poses(r, 96, 1)
    N, m = len(P), r.n_cables
    W = np.ascontiguousarray(wrench_matrix(r, P))
    w = np.broadcast_to(ck.external_wrench(r), (N, W.shape[1])).copy()
    rng = np.random.default_rng(2)
    lo = r.tension_limits[:, 0] + rng.uniform(-30.0, 30.0, (N, m))
    hi = r.tension_limits[:, 1] + rng.uniform(-30.0, 30.0, (N, m))
    lo[::7] += 1500.0  # a high floor: some of these poses cannot be balanced
    G = torque_matrix(r)
    tlim = np.asarray(r.motor_torque_limit, dtype=float)
    tau, code = solve_distribution(W, w, lo, hi, method, G, tlim, compiled=True)
    for k in range(N):
        t1, c1 = solve_distribution(
            W[k : k + 1], w[k : k + 1], lo[k].copy(), hi[k].copy(), method, G, tlim, compiled=True
        )
        assert code[k] == c1[0], k
        np.testing.assert_allclose(tau[k], t1[0], rtol=1e-9, atol=1e-9)
    # The test sees both verdicts, and the limits of each pose are its own.
    assert (code == Status.OK).sum() > N // 2 and (code != Status.OK).any()
    ok = code == Status.OK
    tol = 1e-6
    assert np.all((tau[ok] >= lo[ok] - tol) & (tau[ok] <= hi[ok] + tol))


def test_rows_of_limits_equal_the_numpy_reference(ipanema):
    r = ipanema
    P = _poses(r, 12, 4)
    N, m = len(P), r.n_cables
    W = np.ascontiguousarray(wrench_matrix(r, P))
    w = np.broadcast_to(ck.external_wrench(r), (N, W.shape[1])).copy()
    shift = np.random.default_rng(5).uniform(-2.0, 2.0, (N, m))
    lo, hi = r.tension_limits[:, 0] - shift, r.tension_limits[:, 1] - shift
    G, tlim = np.zeros((0, m)), np.zeros(0)
    fast = solve_distribution(W, w, lo, hi, "qp", G, tlim, compiled=True)
    ref = solve_distribution(W, w, lo, hi, "qp", G, tlim, compiled=False)
    np.testing.assert_array_equal(fast[1], ref[1])
    np.testing.assert_allclose(fast[0], ref[0], rtol=1e-9, atol=1e-8)


def test_catenary_statics_batched_equals_the_per_pose_reference(ipanema):
    # The whole fixed point: compiled (all poses of an iteration in one call, rows of
    # limits) against the NumPy reference (one solve per pose), on grid positions with
    # feasible and infeasible poses.
    b = ipanema.workspace_bounds
    axes = [np.linspace(lo, hi, n) for (lo, hi), n in zip(b, (4, 3, 3), strict=True)]
    P = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    fast = cable_statics(ipanema, P, backend="numba")
    ref = cable_statics(ipanema, P, backend="numpy")
    np.testing.assert_array_equal(fast.status, ref.status)
    assert set(fast.status) >= {"ok"} and (fast.status != "ok").any()
    np.testing.assert_allclose(fast.tensions, ref.tensions, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(fast.exit_tensions, ref.exit_tensions, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(fast.unstretched_lengths, ref.unstretched_lengths, atol=1e-9)
    np.testing.assert_array_equal(fast.iterations, ref.iterations)


def test_limits_of_a_wrong_shape_are_refused():
    N, n, m = 3, 2, 3
    W = np.zeros((N, n, m))
    out = (np.zeros((N, m)), np.zeros(N, np.int8), np.zeros(N), np.zeros(N), np.zeros((N, 0)))
    with pytest.raises(ValueError, match=r"lo of shape \(2, 3\), expected \(3,\) or \(3, 3\)"):
        solve_batch(
            METHODS["qp"],
            W,
            np.zeros((N, n)),
            np.full(N, SOLVE, np.int8),
            np.zeros((2, m)),
            np.ones(m),
            np.zeros((0, m)),
            np.zeros(0),
            64,
            *out,
        )
