"""The exact minimum-norm QP (compiled dual method and NumPy primal reference).

Independent references written here: the enumeration of active sets with a KKT check
(small m), quadprog (Goldfarb–Idnani in Fortran, for m = 16) and, for infeasible
problems, HiGHS on the feasibility LP.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cablekit.distributions import kkt_residual, min_norm_reference
from cablekit.kernels.qp import (
    QP_INFEASIBLE,
    QP_OK,
    QP_SINGULAR,
    min_norm_batch,
    min_norm_tensions,
    qp_work,
)


def compiled(W, w, lo, hi, warm=None):
    n, m = W.shape
    tau, lam, mu = np.empty(m), np.empty(n), np.empty(m)
    act = np.zeros(m, dtype=np.int8)
    warm = np.zeros(m, dtype=np.int8) if warm is None else np.asarray(warm, dtype=np.int8)
    W, w, lo, hi = (np.ascontiguousarray(a, dtype=float) for a in (W, w, lo, hi))
    st = min_norm_tensions(W, w, lo, hi, warm, tau, lam, mu, act, qp_work(m, n, 0))
    return tau, lam, mu, act, st


def enumerate_qp(W, w, lo, hi):
    """The exact optimum by trying every active set (|fixed| <= m - n, each at lo or hi).

    For a fixed set the optimum of the equality problem is tau_F = W_F^T lam; the set is
    optimal iff tau_F is within its limits and the bound multipliers have the right signs
    (strict convexity: then it is the unique optimum). None when no set passes
    (infeasible).
    """
    n, m = W.shape
    finite = np.r_[lo, hi][np.isfinite(np.r_[lo, hi])]
    scale = max(np.abs(finite).max(), 1e-300)
    for k in range(m - n + 1):
        for idx in itertools.combinations(range(m), k):
            for sides in itertools.product((-1, 1), repeat=k):
                if any(s > 0 and not np.isfinite(hi[i]) for i, s in zip(idx, sides, strict=True)):
                    continue
                fixed = np.zeros(m, dtype=bool)
                t = np.zeros(m)
                for i, s in zip(idx, sides, strict=True):
                    fixed[i] = True
                    t[i] = lo[i] if s < 0 else hi[i]
                WF = W[:, ~fixed]
                if np.linalg.matrix_rank(WF, tol=1e-9 * np.abs(W).max()) < n:
                    continue
                lam = np.linalg.solve(WF @ WF.T, -w - W[:, fixed] @ t[fixed])
                t[~fixed] = WF.T @ lam
                mu = t - W.T @ lam
                tol = 1e-9 * scale
                ok = np.all(t[~fixed] >= lo[~fixed] - tol) and np.all(t[~fixed] <= hi[~fixed] + tol)
                for i, s in zip(idx, sides, strict=True):
                    if lo[i] != hi[i] and s * mu[i] > tol:
                        ok = False
                if ok:
                    return t
    return None


def feasible_problem(rng, n, m, *, scale=1.0, upper=0.0, duplicate=False, equal=False):
    """W (n, m), w, lo, hi with tensions tau0 within the limits balancing w."""
    W = rng.normal(size=(n, m))
    if duplicate and m > n + 1:
        W[:, 1] = W[:, 0]
    lo = rng.uniform(0.0, 1.0, m)
    hi = lo + rng.uniform(0.2, 3.0, m)
    if equal:
        hi[m - 1] = lo[m - 1]
    tau0 = rng.uniform(lo, hi)
    # Some tensions pushed to their upper limit, so that upper bounds end up active.
    push = rng.random(m) < upper
    tau0[push] = hi[push]
    w = -W @ tau0
    return W, w * scale, lo * scale, hi * scale


def infeasible_problem(rng, n, m):
    W = rng.normal(size=(n, m))
    lo = rng.uniform(0.0, 1.0, m)
    hi = lo + rng.uniform(0.2, 1.0, m)
    w = rng.normal(size=n) * 20.0
    return W, w, lo, hi


def highs_infeasible(W, w, lo, hi):
    from scipy.optimize import linprog

    res = linprog(np.zeros(W.shape[1]), A_eq=W, b_eq=-w, bounds=np.c_[lo, hi], method="highs")
    return res.status == 2


def check_solution(W, w, lo, hi, ref):
    tau, lam, mu, _, st = compiled(W, w, lo, hi)
    t2, l2, m2, st2 = min_norm_reference(W, w, lo, hi)
    if ref is None:
        assert st == QP_INFEASIBLE and st2 == QP_INFEASIBLE
        assert highs_infeasible(W, w, lo, hi)
        tls = -np.linalg.pinv(W) @ w
        np.testing.assert_allclose(tau, tls, rtol=1e-10, atol=1e-12 * np.abs(tls).max())
        np.testing.assert_allclose(t2, tls, rtol=1e-10, atol=1e-12 * np.abs(tls).max())
        return st
    assert st == QP_OK and st2 == QP_OK
    scale = np.abs(ref).max()
    np.testing.assert_allclose(tau, ref, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(t2, ref, rtol=0, atol=1e-9 * scale)
    assert kkt_residual(W, w, lo, hi, tau, lam, mu)["max"] < 1e-9
    assert kkt_residual(W, w, lo, hi, t2, l2, m2)["max"] < 1e-9
    return st


@pytest.mark.parametrize("seed", range(4))
def test_qp_equals_enumeration_on_random_problems(seed):
    rng = np.random.default_rng(seed)
    sides = {"lower": 0, "upper": 0, "both": 0, "infeasible": 0}
    for trial in range(60):
        n = int(rng.integers(1, 5))
        m = n + int(rng.integers(0, 5))
        kind = trial % 6
        if kind == 5:
            W, w, lo, hi = infeasible_problem(rng, n, m)
        else:
            W, w, lo, hi = feasible_problem(
                rng, n, m, upper=0.5 if kind >= 2 else 0.0, duplicate=kind == 3, equal=kind == 4
            )
        ref = enumerate_qp(W, w, lo, hi)
        check_solution(W, w, lo, hi, ref)
        if ref is None:
            sides["infeasible"] += 1
        else:
            at_lo = np.isclose(ref, lo, rtol=0, atol=1e-9) & (lo != hi)
            at_hi = np.isclose(ref, hi, rtol=0, atol=1e-9) & (lo != hi)
            sides["lower"] += at_lo.any()
            sides["upper"] += at_hi.any()
            sides["both"] += at_lo.any() and at_hi.any()
    # The problems cover every case: bounds active at either end and both, and infeasible.
    assert min(sides.values()) > 0, sides


def test_qp_degenerate_cases():
    rng = np.random.default_rng(7)
    n, m = 3, 6
    # Duplicate cables: identical columns share their tension (the optimum is unique).
    for _ in range(20):
        W, w, lo, hi = feasible_problem(rng, n, m, duplicate=True, upper=0.3)
        lo[1], hi[1] = lo[0], hi[0]
        w = -W @ rng.uniform(lo, hi)
        ref = enumerate_qp(W, w, lo, hi)
        check_solution(W, w, lo, hi, ref)
        tau = compiled(W, w, lo, hi)[0]
        assert tau[0] == pytest.approx(tau[1], abs=1e-9 * np.abs(tau).max())
    # lo == hi: the cable is held at that tension.
    for _ in range(20):
        W, w, lo, hi = feasible_problem(rng, n, m, equal=True)
        ref = enumerate_qp(W, w, lo, hi)
        check_solution(W, w, lo, hi, ref)
        assert compiled(W, w, lo, hi)[0][m - 1] == lo[m - 1]
    # Every tension fixed (lo == hi everywhere) at a consistent equilibrium.
    W = rng.normal(size=(n, m))
    lo = hi = rng.uniform(1, 2, m)
    tau, lam, mu, _, st = compiled(W, -W @ lo, lo, hi)
    assert st == QP_OK and np.array_equal(tau, lo)
    assert kkt_residual(W, -W @ lo, lo, hi, tau, lam, mu)["max"] < 1e-9


def test_qp_square_and_lower_limits_only():
    rng = np.random.default_rng(3)
    W = rng.normal(size=(4, 4))
    t0 = rng.uniform(1, 2, 4)
    tau, _, _, _, st = compiled(W, -W @ t0, np.zeros(4), np.full(4, 10.0))
    assert st == QP_OK
    np.testing.assert_allclose(tau, t0, rtol=1e-12)
    tau, _, _, _, st = compiled(W, -W @ t0, np.full(4, 1.5), np.full(4, 10.0))
    assert st == (QP_OK if np.all(t0 >= 1.5) else QP_INFEASIBLE)
    # Infinite upper limits are allowed.
    W, w, lo, hi = feasible_problem(rng, 3, 7)
    hi[:] = np.inf
    check_solution(W, w, lo, hi, enumerate_qp(W, w, lo, hi))


@pytest.mark.parametrize("case", ["duplicate-row", "zero-row", "near-dependent", "zero"])
def test_qp_singular_wrench_matrix_has_a_status_and_no_nan(case):
    rng = np.random.default_rng(11)
    W = rng.normal(size=(3, 6))
    if case == "duplicate-row":
        W[2] = 2.0 * W[0]
    elif case == "zero-row":
        W[1] = 0.0
    elif case == "near-dependent":
        W[2] = W[0] + 1e-13 * rng.normal(size=6)
    else:
        W[:] = 0.0
    w = rng.normal(size=3)
    tau, lam, mu, act, st = compiled(W, w, np.zeros(6), np.full(6, 10.0))
    assert st == QP_SINGULAR
    assert np.all(np.isfinite(tau)) and np.all(np.isfinite(lam)) and np.all(np.isfinite(mu))
    assert not tau.any() and not act.any()
    t2, *_, st2 = min_norm_reference(W, w, np.zeros(6), np.full(6, 10.0))
    assert st2 == QP_SINGULAR and not t2.any()


@pytest.mark.parametrize("scale", [1e-7, 1e-3, 1e4, 1e8])
def test_qp_is_scale_invariant(scale):
    # Tensions, wrench and limits scaled together: the solution scales with them; W
    # scaled alone: the same tensions.
    rng = np.random.default_rng(5)
    for _ in range(10):
        W, w, lo, hi = feasible_problem(rng, 3, 7, upper=0.3)
        tau = compiled(W, w, lo, hi)[0]
        ts, lam, mu, _, st = compiled(W, w * scale, lo * scale, hi * scale)
        assert st == QP_OK
        np.testing.assert_allclose(ts, tau * scale, rtol=0, atol=1e-10 * scale * np.abs(tau).max())
        assert kkt_residual(W, w * scale, lo * scale, hi * scale, ts, lam, mu)["max"] < 1e-9
        tw, lam, mu, _, st = compiled(W * scale, w * scale, lo, hi)
        assert st == QP_OK
        np.testing.assert_allclose(tw, tau, rtol=0, atol=1e-10 * np.abs(tau).max())
        assert kkt_residual(W * scale, w * scale, lo, hi, tw, lam, mu)["max"] < 1e-9
        t2, l2, m2, st2 = min_norm_reference(W, w * scale, lo * scale, hi * scale)
        assert st2 == QP_OK
        np.testing.assert_allclose(t2, tau * scale, rtol=0, atol=1e-9 * scale * np.abs(tau).max())


def quadprog_solve(W, w, lo, hi):
    quadprog = pytest.importorskip("quadprog")
    n, m = W.shape
    C = np.c_[W.T, np.eye(m), -np.eye(m)]
    b = np.r_[-w, lo, -hi]
    return quadprog.solve_qp(np.eye(m), np.zeros(m), C, b, n)[0]


def test_qp_equals_quadprog_on_16_cables():
    rng = np.random.default_rng(16)
    n, m = 6, 16
    for trial in range(200):
        W, w, lo, hi = feasible_problem(rng, n, m, upper=0.2 if trial % 2 else 0.0)
        ref = quadprog_solve(W, w, lo, hi)
        tau, lam, mu, act, st = compiled(W, w, lo, hi)
        assert st == QP_OK
        np.testing.assert_allclose(tau, ref, rtol=0, atol=1e-9 * np.abs(ref).max())
        assert kkt_residual(W, w, lo, hi, tau, lam, mu)["max"] < 1e-9
        if trial < 40:
            t2, *_, st2 = min_norm_reference(W, w, lo, hi)
            assert st2 == QP_OK
            np.testing.assert_allclose(t2, ref, rtol=0, atol=1e-9 * np.abs(ref).max())


def test_warm_start_gives_the_cold_start_answer():
    rng = np.random.default_rng(21)
    n, m = 6, 12
    for _ in range(100):
        W, w, lo, hi = feasible_problem(rng, n, m, upper=0.3)
        tau, lam, mu, act, st = compiled(W, w, lo, hi)
        # From the optimal set, from a random set, and from every tension at a limit.
        for warm in (act, rng.integers(-1, 2, m), np.full(m, -1), np.ones(m)):
            t2, l2, m2, a2, s2 = compiled(W, w, lo, hi, warm)
            assert s2 == st
            np.testing.assert_allclose(t2, tau, rtol=0, atol=1e-11 * np.abs(tau).max())
            np.testing.assert_allclose(l2, lam, rtol=0, atol=1e-9 * np.abs(lam).max())
            np.testing.assert_array_equal(a2, act)


def test_batch_equals_the_one_pose_solver_with_and_without_chaining():
    rng = np.random.default_rng(4)
    n, m, N = 4, 9, 300
    probs = [feasible_problem(rng, n, m, upper=0.2) for _ in range(N)]
    probs += [infeasible_problem(rng, n, m) for _ in range(20)]
    W = np.array([p[0] for p in probs])
    w = np.array([p[1] for p in probs])
    lo, hi = np.zeros(m), np.full(m, 2.0)
    # A smooth path (the chained warm start's case) and shuffled poses.
    t = np.linspace(0, 1, len(probs))[:, None, None]
    Wpath = W[0] + 0.3 * np.sin(3 * t) * W[1]
    for Wb in (W, Wpath):
        for chain in (False, True):
            Nb = len(Wb)
            act = np.zeros((Nb, m), dtype=np.int8)
            tau, lam, mu = np.empty((Nb, m)), np.empty((Nb, n)), np.empty((Nb, m))
            status = np.empty(Nb, dtype=np.int8)
            min_norm_batch(Wb, w, lo, hi, act, chain, 37, tau, lam, mu, status)
            for k in range(0, Nb, 7):
                t1, l1, m1, a1, s1 = compiled(Wb[k], w[k], lo, hi)
                assert status[k] == s1
                np.testing.assert_allclose(tau[k], t1, rtol=0, atol=1e-11 * np.abs(t1).max())
                if s1 == QP_OK:
                    np.testing.assert_array_equal(act[k], a1)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    n=st.integers(1, 4),
    extra=st.integers(0, 4),
    seed=st.integers(0, 2**32 - 1),
    upper=st.sampled_from([0.0, 0.5]),
    wscale=st.sampled_from([0.0, 1.0, 30.0]),
)
def test_property_qp_is_optimal_or_proven_infeasible(n, extra, seed, upper, wscale):
    rng = np.random.default_rng(seed)
    m = n + extra
    W, w, lo, hi = feasible_problem(rng, n, m, upper=upper)
    w = w + wscale * rng.normal(size=n)
    tau, lam, mu, act, st = compiled(W, w, lo, hi)
    assert np.all(np.isfinite(tau))
    if st == QP_OK:
        assert kkt_residual(W, w, lo, hi, tau, lam, mu)["max"] < 1e-9
        assert np.all(tau >= lo) and np.all(tau <= hi)
        # Optimality against random feasible directions in the null space of W.
        N = np.linalg.svd(W)[2][np.linalg.matrix_rank(W) :].T
        for _ in range(5):
            d = N @ rng.normal(size=N.shape[1]) if N.size else np.zeros(m)
            for step in (1e-3, 1e-1):
                t = tau + step * d
                if np.all(t >= lo) and np.all(t <= hi):
                    assert t @ t >= tau @ tau - 1e-12 * (tau @ tau)
    else:
        assert st == QP_INFEASIBLE
        assert highs_infeasible(W, w, lo, hi)
    ref = enumerate_qp(W, w, lo, hi)
    assert (ref is None) == (st == QP_INFEASIBLE)
