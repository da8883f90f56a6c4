"""The per-pose tension solve: one dispatch for every engine.

:func:`solve_one` solves ``W tau + w = 0`` for one pose, within the tension limits when the
method allows it, and returns a :class:`~cablekit.kernels.status.Status` code. Statics
(:mod:`cablekit.kernels.tensions`), trajectories (:mod:`cablekit.trajectory._kernels`) and
anything else that needs tensions inside a compiled loop call it, so that they share the
singularity test, the methods and the verdicts. :func:`finish_pose` then adds what every
caller reports: the residual, the tension margin, the motor torques and their limits.

Method codes (:data:`METHODS`):

- ``EXACT`` (0), square W: ``tau = -W^-1 w`` (from the QR factors of W^T);
  ``out-of-bounds`` when a tension leaves its limits;
- ``CLOSED_FORM`` (1): the improved closed-form method of Pott, Bruckmann and Mikelsons
  (2009): ``tau = tau_m - W^+ (w + W tau_m)`` with ``tau_m`` the mid-range tensions; while
  a tension is out of its limits and redundancy is left, the most violated one is fixed at
  its limit and the rest are recomputed; ``out-of-bounds`` when it ends outside;
- ``QP`` (2): the minimum-norm tensions within the limits, exact, by the Goldfarb-Idnani
  dual active-set method (:mod:`cablekit.kernels.qp`), warm-started from the previous
  pose's active set; ``infeasible`` when no tensions within the limits balance the wrench
  (``tau`` is then the least-norm equilibrium);
- ``MIN_1_NORM`` (3), ``MIN_INF_NORM`` (4), ``MAX_MARGIN`` (5): the LP distributions of
  :mod:`cablekit.kernels.lp` (least total tension, least largest tension, largest smallest
  margin to the limits), each with the minimum 2-norm tie-break; ``infeasible`` as for QP.

Every method's criterion is stated in :mod:`cablekit.distributions`. A QP or LP solve that
reaches its iteration limit (never seen; the limits are generous) is ``not-converged``.

Buffers: ``work`` (float64) and ``iwork`` (int64), 1-D, of at least :func:`work_size` and
:func:`iwork_size` entries, allocated once per thread. The first :func:`state_size` entries
of ``iwork`` are the method's state carried from one pose to the next (the QP's last active
set, ``iwork[:m]``, valid when ``iwork[m] == 1``: the warm start along a trajectory or a
grid row); :func:`reset_state` clears them before the first pose of a sequence. The rest is
scratch.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.extending import register_jitable

from .linalg import gram_solve, qr_wt, qr_wt_solve, rcond_r
from .lp import distribution_carve, lp_iwork_size, lp_tensions, lp_work_size
from .qp import (
    QP_INFEASIBLE,
    QP_OK,
    QP_SINGULAR,
    min_norm_tensions,
    qp_carve,
    qp_iwork_size,
    qp_work_size,
)
from .status import Status
from .tolerances import BOUND_ATOL, BOUND_RTOL, RESIDUAL_RTOL, SINGULAR_RCOND

__all__ = [
    "EXACT",
    "CLOSED_FORM",
    "QP",
    "MIN_1_NORM",
    "MIN_INF_NORM",
    "MAX_MARGIN",
    "METHODS",
    "work_size",
    "iwork_size",
    "state_size",
    "reset_state",
    "bound_tol",
    "singularity",
    "solve_one",
    "solve_exact",
    "solve_closed_form",
    "solve_qp",
    "solve_lp",
    "finish_pose",
]

EXACT, CLOSED_FORM, QP, MIN_1_NORM, MIN_INF_NORM, MAX_MARGIN = range(6)
METHODS = {
    "exact": EXACT,
    "closed-form": CLOSED_FORM,
    "qp": QP,
    "min-1-norm": MIN_1_NORM,
    "min-inf-norm": MIN_INF_NORM,
    "max-margin": MAX_MARGIN,
}
"""Method names of :func:`cablekit.solve_tensions` and their codes."""

OK = int(Status.OK)
SINGULAR = int(Status.SINGULAR)
OUT_OF_BOUNDS = int(Status.OUT_OF_BOUNDS)
INFEASIBLE = int(Status.INFEASIBLE)
NON_FINITE = int(Status.NON_FINITE)
NOT_CONVERGED = int(Status.NOT_CONVERGED)


@register_jitable
def state_size(n, m):
    """Leading entries of ``iwork`` kept between poses (method state).

    Parameters
    ----------
    n, m : int
        Rows and columns of the wrench matrix W (n <= m).

    Returns
    -------
    int
    """
    return m + 2


@register_jitable
def _head(n, m):
    """Entries of ``work`` holding the QR factors of W^T (and R^-1) after the singularity test."""
    return m * n + 2 * n + n * n


@register_jitable
def work_size(n, m):
    """Length of the float64 ``work`` buffer for a W of shape (n, m), every method.

    Parameters
    ----------
    n, m : int
        Rows and columns of the wrench matrix W (n <= m).

    Returns
    -------
    int
    """
    closed = n * n + 4 * n + m
    qp = n + m + qp_work_size(m, n, 0)
    return _head(n, m) + max(closed, qp, lp_work_size(n, m))


@register_jitable
def iwork_size(n, m):
    """Length of the int64 ``iwork`` buffer for a W of shape (n, m), every method.

    Parameters
    ----------
    n, m : int
        Rows and columns of the wrench matrix W (n <= m).

    Returns
    -------
    int
    """
    return state_size(n, m) + max(n + m, qp_iwork_size(m, n, 0), lp_iwork_size(n, m))


@njit(cache=True)
def reset_state(iwork, n, m):
    """Forget the state carried between poses (call before the first pose)."""
    for i in range(state_size(n, m)):
        iwork[i] = -1


@njit(cache=True, inline="always")
def bound_tol(lo, hi):
    """Bound tolerance of limits lo, hi (:func:`cablekit.kernels.tolerances.bound_tolerance`)."""
    big = 0.0
    for i in range(lo.shape[0]):
        if abs(lo[i]) < np.inf:
            big = max(big, abs(lo[i]))
        if abs(hi[i]) < np.inf:
            big = max(big, abs(hi[i]))
    return max(BOUND_ATOL, BOUND_RTOL * big)


@njit(cache=True)
def singularity(W, work):
    """Reciprocal condition number of W by the criterion of
    :mod:`cablekit.kernels.tolerances` (the QR factors of W^T stay in ``work``)."""
    n, m = W.shape
    QA = work[0 : m * n].reshape((m, n))
    o = m * n
    rdiag = work[o : o + n]
    beta = work[o + n : o + 2 * n]
    Rinv = work[o + 2 * n : o + 2 * n + n * n].reshape((n, n))
    qr_wt(W, n, m, QA, rdiag, beta)
    return rcond_r(QA, rdiag, n, Rinv)


@njit(cache=True)
def _closed_form(W, w, lo, hi, tau, best, col, rhs, lam, free, G, piv, tol):
    n, m = W.shape
    st = OK
    for i in range(m):
        free[i] = 1
        tau[i] = 0.5 * (lo[i] + hi[i])
        best[i] = tau[i]
    for a in range(n):
        col[a] = w[a]  # w plus the fixed tensions' contribution
    nfree = m
    while True:
        for a in range(n):
            acc = col[a]
            for i in range(m):
                if free[i]:
                    acc += W[a, i] * 0.5 * (lo[i] + hi[i])
            rhs[a] = acc
        if not gram_solve(W, n, m, free, rhs, G, piv, lam):
            # The reduced W lost rank: keep the last equilibrium iterate.
            for i in range(m):
                tau[i] = best[i]
            st = OUT_OF_BOUNDS
            break
        for i in range(m):
            if free[i]:
                acc = 0.0
                for a in range(n):
                    acc += W[a, i] * lam[a]
                tau[i] = 0.5 * (lo[i] + hi[i]) - acc
        worst = tol
        wi = -1
        for i in range(m):
            if free[i]:
                viol = max(lo[i] - tau[i], tau[i] - hi[i])
                if viol > worst:
                    worst = viol
                    wi = i
        if wi < 0:
            break
        if nfree == n:
            st = OUT_OF_BOUNDS
            break
        # Fix the most violated tension at its limit (Pott et al. 2009).
        bound = lo[wi] if tau[wi] < lo[wi] else hi[wi]
        free[wi] = 0
        nfree -= 1
        for a in range(n):
            col[a] += W[a, wi] * bound
        for i in range(m):
            best[i] = tau[i]
        tau[wi] = bound
    return st


@njit(cache=True, inline="always")
def _status(code):
    """The Status of a QP_* code of :mod:`cablekit.kernels.qp`."""
    if code == QP_OK:
        return OK
    if code == QP_INFEASIBLE:
        return INFEASIBLE
    if code == QP_SINGULAR:
        return SINGULAR
    return NOT_CONVERGED


@njit(cache=True)
def _prologue(W, w, tau, work):
    """NON_FINITE (W or w), SINGULAR (the criterion of :mod:`cablekit.kernels.tolerances`;
    zero tensions for both) or -1: solve. The QR factors of W^T stay in ``work``."""
    n, m = W.shape
    for a in range(n):
        bad = not abs(w[a]) < np.inf
        for i in range(m):
            bad = bad or not abs(W[a, i]) < np.inf
        if bad:
            for i in range(m):
                tau[i] = 0.0
            return NON_FINITE
    if singularity(W, work) < SINGULAR_RCOND:
        for i in range(m):
            tau[i] = 0.0
        return SINGULAR
    return -1


@njit(cache=True, inline="always")
def _epilogue(tau, st):
    """``st``, or NON_FINITE (zero tensions) when a tension is not finite."""
    m = tau.shape[0]
    for i in range(m):
        if not abs(tau[i]) < np.inf:
            for j in range(m):
                tau[j] = 0.0
            return NON_FINITE
    return st


@njit(cache=True, inline="always")
def solve_exact(W, w, lo, hi, tau, work, iwork):
    """:func:`solve_one` with method ``EXACT`` (square W)."""
    n, m = W.shape
    st = _prologue(W, w, tau, work)
    if st >= 0:
        return st
    if n != m:
        raise ValueError("solve_one: method EXACT needs a square W")
    QA = work[0 : m * n].reshape((m, n))
    o = m * n
    rdiag = work[o : o + n]
    beta = work[o + n : o + 2 * n]
    o = _head(n, m)
    rhs = work[o : o + n]
    for a in range(n):
        rhs[a] = -w[a]
    qr_wt_solve(QA, rdiag, beta, n, m, rhs, tau)
    tol = bound_tol(lo, hi)
    st = OK
    for i in range(m):
        if tau[i] < lo[i] - tol or tau[i] > hi[i] + tol:
            st = OUT_OF_BOUNDS
    return _epilogue(tau, st)


@njit(cache=True, inline="always")
def solve_closed_form(W, w, lo, hi, tau, work, iwork):
    """:func:`solve_one` with method ``CLOSED_FORM``."""
    n, m = W.shape
    st = _prologue(W, w, tau, work)
    if st >= 0:
        return st
    o = _head(n, m)
    G = work[o : o + n * n].reshape((n, n))
    o += n * n
    lam = work[o : o + n]
    rhs = work[o + n : o + 2 * n]
    col = work[o + 2 * n : o + 3 * n]
    best = work[o + 3 * n : o + 3 * n + m]
    ns = state_size(n, m)
    piv = iwork[ns : ns + n]
    free = iwork[ns + n : ns + n + m]
    tol = bound_tol(lo, hi)
    st = _closed_form(W, w, lo, hi, tau, best, col, rhs, lam, free, G, piv, tol)
    return _epilogue(tau, st)


@njit(cache=True, inline="always")
def solve_qp(W, w, lo, hi, tau, work, iwork):
    """:func:`solve_one` with method ``QP`` (warm-started from the state in ``iwork``)."""
    n, m = W.shape
    ns = state_size(n, m)
    state = iwork[0:ns]
    st = _prologue(W, w, tau, work)
    if st >= 0:
        return st
    o = _head(n, m)
    lam = work[o : o + n]
    mu = work[o + n : o + n + m]
    # No inequality rows (np.int64: the LP's carve passes an int64, one compiled qp_carve).
    qw = qp_carve(work[o + n + m :], iwork[ns:], m, n, np.int64(0))
    warm = state[0:m]
    if state[m] != 1:
        for i in range(m):
            warm[i] = 0
    code = min_norm_tensions(W, w, lo, hi, warm, tau, lam, mu, warm, qw)
    state[m] = 1 if code == QP_OK else -1
    return _epilogue(tau, _status(code))


@njit(cache=True, inline="always")
def solve_lp(kind, W, w, lo, hi, tau, work, iwork):
    """:func:`solve_one` with an LP distribution (``kind`` = method - ``MIN_1_NORM``)."""
    n, m = W.shape
    st = _prologue(W, w, tau, work)
    if st >= 0:
        return st
    ns = state_size(n, m)
    dw = distribution_carve(kind, work[_head(n, m) :], iwork[ns:], n, m, lo, hi)
    return _epilogue(tau, _status(lp_tensions(kind, W, w, lo, hi, tau, dw)))


@njit(cache=True)
def solve_one(W, w, lo, hi, method, tau, work, iwork):
    """Tensions of one pose: ``W tau + w = 0``, within ``[lo, hi]`` as the method allows.

    This dispatch compiles every method; a compiled loop that knows its method calls the
    method's own function (:func:`solve_exact`, :func:`solve_closed_form`,
    :func:`solve_qp`, :func:`solve_lp`, same arguments and results), so that it compiles
    only that one (:mod:`cablekit.kernels.batch`).

    Parameters
    ----------
    W : ndarray (n, m), float64, C-contiguous
        Wrench matrix on the static model's rows (n <= m).
    w : ndarray (n,)
        External wrench w_e (N, N m).
    lo, hi : ndarray (m,)
        Tension limits (N).
    method : int
        A code of :data:`METHODS`.
    tau : ndarray (m,)
        Output tensions (N); zeros when singular or not finite.
    work, iwork : ndarray, float64 (:func:`work_size`,), int64 (:func:`iwork_size`,)
        Buffers (module docstring); the first entries of ``work`` keep the QR factors of
        W^T on return.

    Returns
    -------
    int
        A :class:`~cablekit.kernels.status.Status`: OK, SINGULAR (a non-finite number
        aside, by the criterion of :mod:`cablekit.kernels.tolerances`), OUT_OF_BOUNDS
        (exact, closed-form), INFEASIBLE (QP and LP distributions), NOT_CONVERGED (their
        iteration limit) or NON_FINITE (W, w or the tensions).
    """
    if method == EXACT:
        return solve_exact(W, w, lo, hi, tau, work, iwork)
    if method == CLOSED_FORM:
        return solve_closed_form(W, w, lo, hi, tau, work, iwork)
    if method == QP:
        return solve_qp(W, w, lo, hi, tau, work, iwork)
    if method >= MIN_1_NORM and method <= MAX_MARGIN:
        return solve_lp(method - MIN_1_NORM, W, w, lo, hi, tau, work, iwork)
    raise ValueError("solve_one: unknown method code")


@njit(cache=True)
def finish_pose(W, w, tau, lo, hi, G, torque_limit, st, torque):
    """Residual, tension margin and motor torques of a pose solved by :func:`solve_one`.

    ``torque`` (k,) receives ``G tau`` (G (k, m): motor torque per tension, N m / N). A
    motor torque beyond its limit makes an OK pose OUT_OF_BOUNDS; an OK pose whose residual
    exceeds :data:`~cablekit.kernels.tolerances.RESIDUAL_RTOL` ``(1 + max|w|)`` (the
    equilibrium lost to conditioning) is SINGULAR; anything not finite is NON_FINITE.
    SINGULAR and NON_FINITE poses get zero tensions and torques and a margin of -inf.

    Returns
    -------
    (status, residual, margin) : (int, float, float)
        residual ``|W tau + w|`` (N, N m); margin ``min(tau - lo, hi - tau)`` (N).
    """
    n, m = W.shape
    k = G.shape[0]
    wmax = 0.0
    wn = 0.0
    for a in range(n):
        wmax = max(wmax, abs(w[a]))
        wn += w[a] * w[a]
    res = 0.0  # one loop for the check and the result (each loop is compiled code)
    for a in range(n):
        acc = w[a]
        for i in range(m):
            acc += W[a, i] * tau[i]
        res += acc * acc
    if st == OK and not np.sqrt(res) <= RESIDUAL_RTOL * (1.0 + wmax):
        st = NON_FINITE if not res < np.inf else SINGULAR
    if st == SINGULAR or st == NON_FINITE:
        for i in range(m):
            tau[i] = 0.0
        for q in range(k):
            torque[q] = 0.0
        return st, np.sqrt(wn), -np.inf
    marg = np.inf
    for i in range(m):
        marg = min(marg, tau[i] - lo[i], hi[i] - tau[i])
    ttol = BOUND_ATOL
    for q in range(k):
        if torque_limit[q] < np.inf:
            ttol = max(ttol, BOUND_RTOL * abs(torque_limit[q]))
    finite = res < np.inf
    for q in range(k):
        acc = 0.0
        for i in range(m):
            acc += G[q, i] * tau[i]
        torque[q] = acc
        finite = finite and abs(acc) < np.inf
        if st == OK and abs(acc) > torque_limit[q] + ttol:
            st = OUT_OF_BOUNDS
    if not finite:
        for i in range(m):
            tau[i] = 0.0
        for q in range(k):
            torque[q] = 0.0
        return NON_FINITE, np.sqrt(wn), -np.inf
    return st, np.sqrt(res), marg
