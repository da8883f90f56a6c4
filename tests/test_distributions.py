"""LP tension distributions (min 1-norm, min inf-norm, max margin): compiled and reference.

Independent checks: HiGHS (through SciPy) for the LP optimum and an LP-duality certificate
of every solution, hand-derived optima, and the active-set enumeration of test_qp for the
2-norm tie-break on the optimal face.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from cablekit.distributions import lp_certificate, lp_objective, lp_reference
from cablekit.kernels.lp import (
    KIND_CODES,
    LP_INFEASIBLE,
    LP_OK,
    bounded_simplex,
    distribution_work,
    lp_batch,
    lp_tensions,
    lp_work,
)
from cablekit.kernels.qp import QP_INFEASIBLE, QP_OK, QP_SINGULAR
from test_qp import enumerate_qp, feasible_problem, highs_infeasible, infeasible_problem

KINDS = list(KIND_CODES)


def compiled(kind, W, w, lo, hi):
    n, m = W.shape
    code = KIND_CODES[kind]
    W, w, lo, hi = (np.ascontiguousarray(a, dtype=float) for a in (W, w, lo, hi))
    tau = np.empty(m)
    st = lp_tensions(code, W, w, lo, hi, tau, distribution_work(code, n, m, lo, hi))
    return tau, st


def problems(rng, count, *, mixed=False):
    for trial in range(count):
        n = int(rng.integers(1, 5))
        m = n + int(rng.integers(0, 6))
        if trial % 8 == 7:
            yield infeasible_problem(rng, n, m)
            continue
        W, w, lo, hi = feasible_problem(
            rng,
            n,
            m,
            upper=0.3 if trial % 2 else 0.0,
            duplicate=trial % 5 == 0,
            equal=trial % 9 == 0,
        )
        if mixed and trial % 3 == 0:
            lo = lo - 1.0  # ranges that hold negative tensions
            w = -W @ rng.uniform(lo, hi)
        yield W, w, lo, hi


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("seed", range(2))
def test_distribution_is_lp_optimal_and_equals_the_reference(kind, seed):
    rng = np.random.default_rng(100 + seed)
    seen = {QP_OK: 0, QP_INFEASIBLE: 0}
    for W, w, lo, hi in problems(rng, 50, mixed=kind != "max-margin"):
        tau, st = compiled(kind, W, w, lo, hi)
        tr, value, sr = lp_reference(kind, W, w, lo, hi)
        assert st == sr
        seen[st] += 1
        if st == QP_INFEASIBLE:
            assert highs_infeasible(W, w, lo, hi)
            np.testing.assert_allclose(tau, -np.linalg.pinv(W) @ w, rtol=1e-10, atol=1e-12)
            continue
        scale = max(np.abs(lo).max(), np.abs(hi).max())
        assert np.all(tau >= lo) and np.all(tau <= hi)
        np.testing.assert_allclose(W @ tau, -w, rtol=0, atol=1e-10 * scale)
        for t in (tau, tr):
            cert = lp_certificate(kind, W, w, lo, hi, t)
            assert cert["max"] < 1e-9, cert
        assert lp_objective(kind, tau, lo, hi) == pytest.approx(value, abs=1e-9 * scale)
        # The tie-break is the same unique point (the compiled face is widened by
        # FACE_TOL * scale; the conditioning of the face amplifies that by < 10^3).
        np.testing.assert_allclose(tau, tr, rtol=0, atol=1e-8 * scale)
    assert min(seen.values()) > 0


def test_hand_derived_optima():
    # Tolerance 1e-9: the tie-break face is widened by FACE_TOL * 10 N = 1e-11 N.
    lo, hi = np.zeros(2), np.full(2, 10.0)
    # tau1 + tau2 = 3: every split has 1-norm 3; the 2-norm tie-break splits evenly.
    W, w = np.array([[1.0, 1.0]]), np.array([-3.0])
    for kind in KINDS:
        np.testing.assert_allclose(compiled(kind, W, w, lo, hi)[0], [1.5, 1.5], atol=1e-9)
    # tau1 + 2 tau2 = 3: least total tension (0, 1.5); least largest tension and most
    # central (margin 1 to the lower limit) at tau1 = tau2 = 1.
    W = np.array([[1.0, 2.0]])
    np.testing.assert_allclose(compiled("min-1-norm", W, w, lo, hi)[0], [0.0, 1.5], atol=1e-9)
    np.testing.assert_allclose(compiled("min-inf-norm", W, w, lo, hi)[0], [1.0, 1.0], atol=1e-9)
    np.testing.assert_allclose(compiled("max-margin", W, w, lo, hi)[0], [1.0, 1.0], atol=1e-9)
    # The margin criterion also keeps away from the upper limits: with tau1 + 2 tau2 = 5 and
    # hi = (2, 10), tau1 = 5 - 2 tau2 in [s, 2 - s] needs (3 + s)/2 <= tau2 <= (5 - s)/2,
    # so s* = 1 at tau = (1, 2) (margin 1 to lo_1 and to hi_1).
    t = compiled("max-margin", W, np.array([-5.0]), lo, np.array([2.0, 10.0]))[0]
    np.testing.assert_allclose(t, [1.0, 2.0], atol=1e-9)
    # Negative tensions allowed: the 1-norm of (-1, 2) x = ... counts both signs.
    W, w = np.array([[1.0, -1.0]]), np.array([-2.0])
    t = compiled("min-1-norm", W, w, np.full(2, -5.0), np.full(2, 5.0))[0]
    np.testing.assert_allclose(t, [1.0, -1.0], atol=1e-9)  # |t|_1 = 2, least 2-norm


@pytest.mark.parametrize("kind", ["min-inf-norm", "max-margin"])
def test_tie_break_is_the_least_norm_point_of_the_optimal_face(kind):
    # The face from HiGHS's optimum, its least-norm point by active-set enumeration.
    rng = np.random.default_rng(9)
    for W, w, lo, hi in problems(rng, 40):
        tau, st = compiled(kind, W, w, lo, hi)
        if st != QP_OK:
            continue
        n, m = W.shape
        if kind == "min-inf-norm":
            res = linprog(
                np.r_[np.zeros(m), 1.0],
                A_ub=np.c_[np.eye(m), -np.ones(m)],
                b_ub=np.zeros(m),
                A_eq=np.c_[W, np.zeros(n)],
                b_eq=-w,
                bounds=np.r_[np.c_[lo, hi], [[0, None]]],
                method="highs",
            )
            t = res.x[-1] * (1 + 1e-9)
            face = np.maximum(lo, -t), np.minimum(hi, t)
        else:
            res = linprog(
                np.r_[np.zeros(m), -1.0],
                A_ub=np.r_[np.c_[-np.eye(m), np.ones(m)], np.c_[np.eye(m), np.ones(m)]],
                b_ub=np.r_[-lo, hi],
                A_eq=np.c_[W, np.zeros(n)],
                b_eq=-w,
                bounds=[(None, None)] * (m + 1),
                method="highs",
            )
            s = res.x[-1] * (1 - 1e-9)
            face = lo + s, hi - s
        ref = enumerate_qp(W, w, *face)
        assert ref is not None
        np.testing.assert_allclose(tau, ref, rtol=0, atol=1e-7 * np.abs(hi).max())


def test_singular_and_rank_deficient_have_a_status_and_no_nan():
    rng = np.random.default_rng(3)
    W = rng.normal(size=(3, 6))
    W[2] = W[0]
    lo, hi = np.zeros(6), np.full(6, 10.0)
    for kind in KINDS:
        tau, st = compiled(kind, W, -W @ np.full(6, 2.0), lo, hi)
        assert st == QP_SINGULAR and not tau.any() and np.all(np.isfinite(tau))
        assert lp_reference(kind, W, -W @ np.full(6, 2.0), lo, hi)[2] == QP_SINGULAR


@pytest.mark.parametrize("scale", [1e-6, 1e5])
def test_distributions_scale_with_the_problem(scale):
    rng = np.random.default_rng(8)
    for W, w, lo, hi in problems(rng, 20):
        for kind in KINDS:
            tau, st = compiled(kind, W, w, lo, hi)
            ts, st2 = compiled(kind, W, w * scale, lo * scale, hi * scale)
            assert st2 == st
            np.testing.assert_allclose(ts, tau * scale, rtol=0, atol=1e-8 * scale * hi.max())


def test_batch_equals_one_pose():
    rng = np.random.default_rng(12)
    n, m, N = 3, 7, 60
    lo, hi = np.full(m, 0.5), np.full(m, 3.0)
    W = rng.normal(size=(N, n, m))
    w = -np.einsum("nij,nj->ni", W, rng.uniform(0.5, 3.0, (N, m)))
    w[::9] *= 30.0  # some infeasible
    for kind in KINDS:
        tau, status = np.empty((N, m)), np.empty(N, dtype=np.int8)
        lp_batch(KIND_CODES[kind], W, w, lo, hi, 13, tau, status)
        for k in range(N):
            t, s = compiled(kind, W[k], w[k], lo, hi)
            assert status[k] == s
            np.testing.assert_allclose(tau[k], t, rtol=0, atol=1e-12 * hi.max())


def test_bounded_simplex_equals_highs_on_degenerate_lps():
    # Random LPs with many ties: integer data, repeated columns, zero right-hand sides.
    rng = np.random.default_rng(31)
    count = {LP_OK: 0, LP_INFEASIBLE: 0}
    for trial in range(150):
        nr = int(rng.integers(1, 6))
        nc = nr + int(rng.integers(1, 8))
        A = rng.integers(-2, 3, (nr, nc)).astype(float)
        if trial % 3 == 0:
            A[:, 1] = A[:, 0]
        b = rng.integers(-3, 4, nr).astype(float) * (trial % 4 != 0)
        c = rng.integers(-2, 3, nc).astype(float)
        lo = rng.integers(-2, 1, nc).astype(float)
        hi = lo + rng.integers(0, 4, nc)
        x = np.empty(nc)
        st, val = bounded_simplex(A, b, c, lo, hi, np.full(nr, -1), x, lp_work(nr, nc))
        res = linprog(c, A_eq=A, b_eq=b, bounds=np.c_[lo, hi], method="highs")
        count[st] = count.get(st, 0) + 1
        if res.status == 2:
            assert st == LP_INFEASIBLE
        else:
            assert st == LP_OK
            assert val == pytest.approx(res.fun, abs=1e-9)
            np.testing.assert_allclose(A @ x, b, atol=1e-9)
            assert np.all(x >= lo - 1e-12) and np.all(x <= hi + 1e-12)
    assert count[LP_OK] > 50 and count[LP_INFEASIBLE] > 5


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    kind=st.sampled_from(KINDS),
    n=st.integers(1, 4),
    extra=st.integers(0, 6),
    seed=st.integers(0, 2**32 - 1),
    wscale=st.sampled_from([0.0, 1.0, 20.0]),
)
def test_property_distribution_is_certified_or_proven_infeasible(kind, n, extra, seed, wscale):
    rng = np.random.default_rng(seed)
    W, w, lo, hi = feasible_problem(rng, n, n + extra, upper=0.3)
    w = w + wscale * rng.normal(size=n)
    tau, st = compiled(kind, W, w, lo, hi)
    assert np.all(np.isfinite(tau))
    if st == QP_OK:
        assert lp_certificate(kind, W, w, lo, hi, tau)["max"] < 1e-9
    else:
        assert st == QP_INFEASIBLE and highs_infeasible(W, w, lo, hi)
