"""The kinetostatic core: status codes, tolerances, factorisations and the per-pose dispatch."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cablekit as ck
from cablekit.errors import InputError
from cablekit.kernels import reference
from cablekit.kernels.linalg import qr_wt, qr_wt_solve, rcond_r
from cablekit.kernels.solve import (
    CLOSED_FORM,
    EXACT,
    MAX_MARGIN,
    MIN_1_NORM,
    MIN_INF_NORM,
    QP,
    finish_pose,
    iwork_size,
    reset_state,
    singularity,
    solve_one,
    work_size,
)
from cablekit.kernels.status import LABELS, Status, codes, labels
from cablekit.kernels.tolerances import (
    BOUND_ATOL,
    SINGULAR_RCOND,
    bound_tolerance,
    reachability_tolerance,
)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"
ROBOTS = ["cdsmg-a", "cdsmg-b", "planar-point-3", "planar-body-4", "spatial-8"]


@pytest.fixture(params=ROBOTS, scope="module")
def named_robot(request):
    name = request.param
    return ck.load_robot(name if name.startswith("cdsmg") else EXAMPLES / f"{name}.yaml")


# ----------------------------------------------------------------------------- status
def test_status_labels_round_trip_through_json():
    for s in Status:
        text = json.dumps({"status": s.label})
        assert Status.from_label(json.loads(text)["status"]) is s
        assert LABELS[int(s)] == s.label == str(s)
    a = np.array([[0, 1], [5, 7]], dtype=np.int8)
    np.testing.assert_array_equal(codes(labels(a)), a)
    # The labels results and files already used are kept.
    assert [Status(c).label for c in range(8)] == [
        "ok",
        "singular",
        "tension-limits",
        "motor-torque",
        "interference",
        "out-of-bounds",
        "infeasible",
        "non-finite",
    ]


def test_status_bad_values_are_errors():
    with pytest.raises(InputError, match="status: expected one of"):
        Status.from_label("fine")
    with pytest.raises(InputError, match="99 is not a status code"):
        labels(np.array([0, 99]))


def test_tolerances_scale_with_the_numbers():
    # Newton-size limits keep the absolute floor; kilonewton limits add the relative part.
    assert bound_tolerance([1.0, 150.0]) == BOUND_ATOL
    assert bound_tolerance([1e3, 1e6], [np.inf]) == pytest.approx(1e-6)
    np.testing.assert_allclose(reachability_tolerance([[1.0, 2.0], [1e12, 1.0]]), [1e-6, 1.0])


# ----------------------------------------------------------------------------- factorisations
@settings(max_examples=40, deadline=None, derandomize=True)
@given(n=st.integers(1, 7), r=st.integers(0, 4), seed=st.integers(0, 2**31))
def test_qr_of_wt_solves_and_conditions_like_lapack(n, r, seed):
    rng = np.random.default_rng(seed)
    m = n + r
    W = rng.normal(size=(n, m)) * rng.uniform(0.1, 10, size=(n, 1))
    QA, rdiag, beta, Rinv = np.empty((m, n)), np.empty(n), np.empty(n), np.empty((n, n))
    qr_wt(W, n, m, QA, rdiag, beta)
    R = np.triu(QA[:n, :n], 1) + np.diag(rdiag)
    # R equals LAPACK's up to the signs of its rows.
    R_ref = np.linalg.qr(W.T, mode="r")
    np.testing.assert_allclose(np.abs(R), np.abs(R_ref), atol=1e-12 * np.abs(W).max())
    rc = rcond_r(QA, rdiag, n, Rinv)
    np.testing.assert_allclose(rc, reference.reciprocal_condition(W), rtol=1e-9)
    np.testing.assert_allclose(rc, 1.0 / np.linalg.cond(R_ref, 1), rtol=1e-9)
    b = rng.normal(size=n)
    x = np.empty(m)
    qr_wt_solve(QA, rdiag, beta, n, m, b, x)
    np.testing.assert_allclose(x, np.linalg.pinv(W) @ b, atol=1e-9 * (1 + np.abs(x).max()))


def test_rcond_of_a_rank_deficient_w_is_below_the_criterion():
    W = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0]])
    assert reference.reciprocal_condition(W) < SINGULAR_RCOND
    assert singularity(W, np.empty(work_size(2, 3))) < SINGULAR_RCOND
    assert reference.reciprocal_condition(np.full((2, 3), np.nan)) == 0.0


# ----------------------------------------------------------------------------- dispatch
def _buffers(n, m):
    iw = np.empty(iwork_size(n, m), dtype=np.int64)
    reset_state(iw, n, m)
    return np.empty(work_size(n, m)), iw


def test_solve_one_exact_is_the_inverse():
    rng = np.random.default_rng(3)
    W = rng.normal(size=(4, 4))
    w = rng.normal(size=4)
    lo, hi = np.full(4, -100.0), np.full(4, 100.0)
    tau = np.empty(4)
    work, iw = _buffers(4, 4)
    st_ = solve_one(W, w, lo, hi, EXACT, tau, work, iw)
    assert st_ == Status.OK
    np.testing.assert_allclose(W @ tau, -w, atol=1e-12)
    tight = np.full(4, 1e-6)
    st_ = solve_one(W, w, -tight, tight, EXACT, tau, work, iw)
    assert st_ == Status.OUT_OF_BOUNDS


def test_solve_one_qp_is_the_minimum_norm_within_bounds():
    from scipy.optimize import minimize

    rng = np.random.default_rng(5)
    n, m = 3, 5
    for _ in range(20):
        W = rng.normal(size=(n, m))
        w = W @ rng.uniform(2.0, 8.0, m) * -1.0
        lo, hi = np.full(m, 1.0), np.full(m, 10.0)
        tau = np.empty(m)
        work, iw = _buffers(n, m)
        code = solve_one(W, w, lo, hi, QP, tau, work, iw)
        assert code == Status.OK
        ref = minimize(
            lambda t: t @ t,
            np.clip(np.linalg.pinv(W) @ -w, lo, hi),
            jac=lambda t: 2 * t,
            constraints=[
                {"type": "eq", "fun": lambda t, W=W, w=w: W @ t + w, "jac": lambda t, W=W: W}
            ],
            bounds=list(zip(lo, hi, strict=True)),
            method="SLSQP",
            options={"ftol": 1e-15, "maxiter": 500},
        )
        np.testing.assert_allclose(tau, ref.x, atol=1e-6)


def test_solve_one_non_finite_and_singular_inputs():
    n, m = 3, 4
    lo, hi = np.zeros(m), np.full(m, 10.0)
    tau = np.empty(m)
    work, iw = _buffers(n, m)
    W = np.random.default_rng(0).normal(size=(n, m))
    for method in (CLOSED_FORM, QP, MIN_1_NORM, MIN_INF_NORM, MAX_MARGIN):
        w = np.array([1.0, np.inf, 0.0])
        assert solve_one(W, w, lo, hi, method, tau, work, iw) == Status.NON_FINITE
        assert np.all(tau == 0)
        Ws = W.copy()
        Ws[2] = Ws[1]
        assert solve_one(Ws, np.ones(n), lo, hi, method, tau, work, iw) == Status.SINGULAR
        assert np.all(tau == 0)


def test_finish_pose_torques_and_margins():
    W = np.eye(2)
    w = np.array([-3.0, -4.0])
    tau = np.array([3.0, 4.0])
    G = np.array([[1.0, 1.0]])
    torque = np.empty(1)
    lo, hi = np.zeros(2), np.full(2, 10.0)
    code, res, marg = finish_pose(W, w, tau, lo, hi, G, np.array([6.0]), Status.OK, torque)
    assert code == Status.OUT_OF_BOUNDS and res == 0.0 and marg == 3.0 and torque[0] == 7.0
    code, _, _ = finish_pose(W, w, tau, lo, hi, G, np.array([np.inf]), Status.OK, torque)
    assert code == Status.OK


# ----------------------------------------------------------------------------- boundaries
def test_ik_overflow_is_a_status_on_both_backends(cdsmg_b):
    """Batched and single-pose IK of an overflowing pose agree: non-finite, unreachable."""
    P = np.tile([1e200, 0.0, 1.2], (100, 1))
    for backend in ("numpy", "numba"):
        ik = ck.inverse_kinematics(cdsmg_b, P, backend=backend)
        assert not ik.reachable.any() and not ik.degenerate.any()
        assert set(ik.status.tolist()) == {"non-finite"}
    one = ck.inverse_kinematics(cdsmg_b, P[0])
    assert not one.reachable and one.status == "non-finite"


@pytest.mark.parametrize("x", [1e9, 1e12, 1e14])
def test_ik_backends_agree_far_away(cdsmg_b, x):
    """Round-off of the drum angles grows with the lengths; the tolerance with it."""
    P = np.array([[x, 0.0, 1.2], [0.0, x, 1.2], [x, -x, 1.2]])
    P = np.repeat(P, 30, axis=0)
    a = ck.inverse_kinematics(cdsmg_b, P, backend="numpy")
    b = ck.inverse_kinematics(cdsmg_b, P, backend="numba")
    np.testing.assert_array_equal(a.status, b.status)
    np.testing.assert_array_equal(a.reachable, b.reachable)
    # A translation keeps the parallelograms: reachable in exact arithmetic.
    assert a.reachable.all()


def test_ik_flags_agree_on_random_poses(named_robot):
    rng = np.random.default_rng(1)
    robot = named_robot
    b = robot.workspace_bounds
    P = rng.uniform(b[:, 0] - 1, b[:, 1] + 1, (200, 3))
    if robot.is_planar:
        P[:, 2] = 0.0
    # Poses that put an anchor on its exit point: degenerate branches.
    k = min(3, robot.n_cables)
    P[:k] = robot.exit_points[:k] - robot.anchors[:k]
    rpy = None
    if robot.motion == "spatial":
        rpy = rng.uniform(-0.5, 0.5, (200, 3))
    a = ck.inverse_kinematics(robot, P, rpy=rpy, backend="numpy")
    c = ck.inverse_kinematics(robot, P, rpy=rpy, backend="numba")
    for name in ("status", "reachable", "degenerate"):
        np.testing.assert_array_equal(getattr(a, name), getattr(c, name))


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_absurd_mass_is_never_ok(cdsmg_b, backend):
    robot = cdsmg_b.replace(mass=1e308)
    res = ck.solve_tensions(robot, np.tile([0.0, 0.0, 1.2], (70, 1)), gamma=0.5, backend=backend)
    assert set(res.status.tolist()) == {"non-finite"}
    assert not res.feasible.any()
    assert np.all(res.tensions == 0) and np.all(res.margin == -np.inf)


def test_alpha_is_not_a_statics_keyword(cdsmg_b):
    """W does not depend on the pulley angle: an alpha would be ignored, so it is refused."""
    with pytest.raises(TypeError, match="alpha"):
        ck.solve_tensions(cdsmg_b, [0.0, 0.0, 1.2], alpha=0.3)
