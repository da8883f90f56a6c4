"""LP tension distributions: minimum 1-norm, minimum inf-norm, maximum margin (compiled).

Each is solved in two exact stages (criteria in :mod:`cablekit.distributions`):

1. the LP by a dense bounded-variable primal simplex (:func:`bounded_simplex`), sized for
   these problems (n <= 7 rows of W, m <= 16 cables: at most n + m rows, 2 m + 1 columns);
2. the tie-break: the minimum 2-norm tensions on the LP's optimal face, by the
   Goldfarb–Idnani QP of :mod:`cablekit.kernels.qp` — for the inf-norm with the limits
   narrowed to ``[max(lo, -t*), min(hi, t*)]``, for the margin to ``[lo + s*, hi - s*]``,
   for the 1-norm with the row ``sum_i |tau_i| <= v*``. The face is widened by
   ``FACE_TOL * scale`` so that the rounding of the LP value cannot make it empty; the
   result is optimal for the LP to within that.

The simplex starts from every variable at its lower bound, with the rows' own slack columns
basic where they fit and artificial variables elsewhere (phase 1 minimises their sum; a
positive minimum proves the problem infeasible). Pricing is Dantzig's (the most negative
reduced cost); after ``2 (rows + 1)`` consecutive degenerate pivots it switches to Bland's
rule (the lowest index enters and leaves), which cannot cycle, until a pivot makes progress.
The ratio test prefers the largest pivot among near-ties (stability). Rows are scaled to
unit length.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange
from numba.extending import register_jitable

from .qp import QP_MAX_ITER, QP_OK, QP_SINGULAR, gi_solve, qp_carve, qp_iwork_size, qp_work_size
from .tolerances import LP_COST_ATOL, LP_FACE_RTOL, LP_FEASIBILITY_RTOL, LP_PIVOT_ATOL

LP_OK, LP_INFEASIBLE, LP_UNBOUNDED, LP_MAX_ITER = 0, 1, 2, 3
KIND_CODES = {"min-1-norm": 0, "min-inf-norm": 1, "max-margin": 2}
# Tolerances (reasons in cablekit.kernels.tolerances).
FACE_TOL = LP_FACE_RTOL
_PIV_TOL = LP_PIVOT_ATOL
_COST_TOL = LP_COST_ATOL
_FEAS_TOL = LP_FEASIBILITY_RTOL


@njit(cache=True)
def lp_work(nr, nc):
    """Work arrays of :func:`bounded_simplex` for nr rows and nc columns."""
    nt = nc + nr
    return (
        np.empty((nr, nt)),  # tableau B^-1 [A | I]
        np.empty((6, nt)),  # reduced costs, lower and upper bounds, cost, x, scratch
        np.empty((2, nr)),  # basic values, row scale
        np.empty(nr, dtype=np.int64),  # basis
        np.empty(nt, dtype=np.int64),  # 0 basic, -1 at lower, +1 at upper
    )


@njit(cache=True)
def _pivot(T, dr, r, j, nr, nt):
    p = T[r, j]
    for k in range(nt):
        T[r, k] /= p
    for i in range(nr):
        if i != r:
            f = T[i, j]
            if f != 0.0:
                for k in range(nt):
                    T[i, k] -= f * T[r, k]
    f = dr[j]
    if f != 0.0:
        for k in range(nt):
            dr[k] -= f * T[r, k]


@njit(cache=True)
def _iterate(T, dr, lb, ub, xb, basis, state, nr, nt, max_iter, tol_x):
    """Primal simplex iterations on the current costs dr; returns a status."""
    degenerate = 0
    bland = False
    for _ in range(max_iter):
        # Pricing.
        enter = -1
        best = 0.0
        for j in range(nt):
            sj = state[j]
            if sj == 0 or not ub[j] > lb[j]:
                continue
            dj = dr[j]
            if (sj < 0 and dj < -_COST_TOL) or (sj > 0 and dj > _COST_TOL):
                if bland:
                    enter = j
                    break
                if abs(dj) > best:
                    best = abs(dj)
                    enter = j
        if enter < 0:
            return LP_OK
        sigma = 1.0 if state[enter] < 0 else -1.0
        # Ratio test (bounded variables): the entering variable's own range, then the rows.
        theta = ub[enter] - lb[enter]
        leave = np.int64(-1)  # not a literal: one compiled _pivot
        piv = 0.0
        for i in range(nr):
            a = sigma * T[i, enter]
            if a > _PIV_TOL:
                lim = (xb[i] - lb[basis[i]]) / a
            elif a < -_PIV_TOL and np.isfinite(ub[basis[i]]):
                lim = (ub[basis[i]] - xb[i]) / -a
            else:
                continue
            if lim < 0.0:
                lim = 0.0
            if leave < 0 and lim < theta:
                theta, leave, piv = lim, i, abs(a)
            elif leave >= 0:
                if lim < theta - tol_x:
                    theta, leave, piv = lim, i, abs(a)
                elif lim <= theta + tol_x:
                    if bland:
                        if basis[i] < basis[leave]:
                            theta, leave, piv = min(lim, theta), i, abs(a)
                    elif abs(a) > piv:
                        theta, leave, piv = min(lim, theta), i, abs(a)
        if theta == np.inf:
            return LP_UNBOUNDED
        if theta <= tol_x:
            degenerate += 1
            if degenerate > 2 * (nr + 1):
                bland = True
        else:
            degenerate = 0
            bland = False
        for i in range(nr):
            xb[i] -= sigma * theta * T[i, enter]
        if leave < 0:
            state[enter] = -state[enter]  # a bound flip, no pivot
            continue
        value = (lb[enter] if state[enter] < 0 else ub[enter]) + sigma * theta
        out = basis[leave]
        state[out] = -1 if sigma * T[leave, enter] > 0.0 else 1
        _pivot(T, dr, leave, enter, nr, nt)
        basis[leave] = enter
        state[enter] = 0
        xb[leave] = value
    return LP_MAX_ITER


@njit(cache=True)
def bounded_simplex(A, b, c, lo, hi, slack, x, work):
    """min c^T x s.t. A x = b, lo <= x <= hi, by the two-phase bounded primal simplex.

    Parameters
    ----------
    A : ndarray (nr, nc)
    b : ndarray (nr,)
    c, lo, hi : ndarray (nc,)
        Costs and bounds; lo finite, hi may be +inf.
    slack : ndarray (nr,) int64
        For each row, a column that is the unit vector of that row (basic at the start
        when its value fits its bounds), or -1.
    x : ndarray (nc,)
        Output: a basic optimal solution.
    work : tuple
        From :func:`lp_work`.

    Returns
    -------
    (int, float)
        An ``LP_*`` status and the optimal value.
    """
    T, F, V, basis, state = work
    nr, nc = A.shape
    nt = nc + nr
    dr = F[0]
    lb = F[1]
    ub = F[2]
    cost = F[3]
    xv = F[4]
    xb = V[0]
    scale = 0.0
    for j in range(nc):
        lb[j] = lo[j]
        ub[j] = hi[j]
        cost[j] = c[j]
        xv[j] = lo[j]
        state[j] = -1
        scale = max(scale, abs(lo[j]))
        if np.isfinite(hi[j]):
            scale = max(scale, abs(hi[j]))
    for i in range(nr):
        s = 0.0
        for j in range(nc):
            s += A[i, j] * A[i, j]
        s = np.sqrt(s)
        f = 1.0 / s if s > 0.0 else 1.0
        acc = b[i]
        for j in range(nc):
            acc -= A[i, j] * lo[j]
        scale = max(scale, abs(b[i] * f))
        # Row i scaled to unit length, and signed so that its residual is >= 0.
        if acc < 0.0:
            f = -f
        for j in range(nc):
            T[i, j] = A[i, j] * f
        for k in range(nr):
            T[i, nc + k] = 0.0
        xb[i] = acc * f
    tol_x = _FEAS_TOL * max(scale, 1e-300)
    # Initial basis: a row's slack column where its value fits, an artificial elsewhere.
    for i in range(nr):
        k = nc + i
        T[i, k] = 1.0
        lb[k] = 0.0
        ub[k] = np.inf
        cost[k] = 0.0
        basis[i] = k
        state[k] = 0
    for i in range(nr):
        j = slack[i]
        if j < 0:
            continue
        a = T[i, j]
        v = lo[j] + xb[i] / a if a != 0.0 else -np.inf
        if not (v >= lo[j] - tol_x and v <= hi[j] + tol_x):
            continue
        # The artificial leaves at zero: pivot the slack in.
        state[nc + i] = -1
        for k in range(nt):
            F[5, k] = 0.0
        _pivot(T, F[5], i, j, nr, nt)
        basis[i] = j
        state[j] = 0
        xb[i] = min(max(v, lo[j]), hi[j])
    # Phase 1: minimise the artificials still basic (the others are fixed at zero).
    for i in range(nr):
        k = nc + i
        if state[k] != 0:
            ub[k] = 0.0
    for k in range(nt):
        dr[k] = 0.0
    for i in range(nr):
        if basis[i] >= nc:
            dr[basis[i]] = 1.0
    # dr = c1 - c1_B^T T.
    for i in range(nr):
        if basis[i] >= nc:
            for k in range(nt):
                dr[k] -= T[i, k]
    max_iter = 50 * (nt + 1)
    st = _iterate(T, dr, lb, ub, xb, basis, state, nr, nt, max_iter, tol_x)
    if st == LP_MAX_ITER:
        return st, np.nan
    infeas = 0.0
    for i in range(nr):
        if basis[i] >= nc:
            infeas += abs(xb[i])
    for k in range(nc, nt):
        if state[k] != 0:
            state[k] = -1
    if infeas > 10.0 * tol_x * nr:
        return LP_INFEASIBLE, np.nan
    # Phase 2: the artificials are held at zero (a basic one leaves at the first pivot
    # through its row).
    for k in range(nc, nt):
        ub[k] = 0.0
    for k in range(nt):
        dr[k] = cost[k]
    for i in range(nr):
        cb = cost[basis[i]]
        if cb != 0.0:
            for k in range(nt):
                dr[k] -= cb * T[i, k]
    st = _iterate(T, dr, lb, ub, xb, basis, state, nr, nt, max_iter, tol_x)
    for j in range(nc):
        if state[j] < 0:
            x[j] = lb[j]
        elif state[j] > 0:
            x[j] = ub[j]
    for i in range(nr):
        if basis[i] < nc:
            x[basis[i]] = min(max(xb[i], lb[basis[i]]), ub[basis[i]])
    val = 0.0
    for j in range(nc):
        val += c[j] * x[j]
    return st, val


@njit(cache=True)
def _counts(lo, hi):
    """Cables whose range holds negative tensions (1-norm split), rows of the inf-norm."""
    k = 0
    n_up = 0
    n_dn = 0
    for i in range(lo.shape[0]):
        if lo[i] < 0.0 and hi[i] > 0.0:
            k += 1
        if hi[i] > 0.0:
            n_up += 1
        if lo[i] < 0.0:
            n_dn += 1
    return k, n_up, n_dn


@njit(cache=True)
def _sizes(kind, n, m, lo, hi):
    """Rows and columns of the LP of a kind, variables and inequality rows of its tie-break."""
    k, n_up, n_dn = _counts(lo, hi)
    if kind == 0:
        nr, nc = n, m + k
    elif kind == 1:
        nr, nc = n + n_up + n_dn, m + 1 + n_up + n_dn
    else:
        nr, nc = n + m, 2 * m + 1
    nv = m + k if kind == 0 else m
    ni = 1 if kind == 0 else 0
    return nr, nc, nv, ni


@register_jitable
def lp_work_size(n, m):
    """Length of the float64 buffer of :func:`lp_tensions`, any kind and any limits, for a
    W of shape (n, m)."""
    nr, nc, nv = n + 2 * m, 3 * m + 1, 2 * m
    nt = nr + nc
    return (
        nr * nc
        + nr
        + 3 * nc
        + nc  # A, b, c, bounds, x
        + nr * nt
        + 6 * nt
        + 2 * nr  # simplex
        + n * nv
        + nv
        + 1
        + 2 * nv
        + 4 * nv
        + n
        + 1  # tie-break
        + qp_work_size(nv, n, 1)
    )


@register_jitable
def lp_iwork_size(n, m):
    """Length of the int64 buffer of :func:`lp_tensions`."""
    nr, nc, nv = n + 2 * m, 3 * m + 1, 2 * m
    return nr + nr + nr + nc + nv + qp_iwork_size(nv, n, 1)


@njit(cache=True)
def distribution_carve(kind, fwork, iwork, n, m, lo, hi):
    """The work arrays of :func:`lp_tensions` as views of flat buffers of at least
    :func:`lp_work_size` (float64) and :func:`lp_iwork_size` (int64) entries."""
    nr, nc, nv, ni = _sizes(kind, n, m, lo, hi)
    nt = nr + nc
    o = 0
    A = fwork[o : o + nr * nc].reshape((nr, nc))
    o += nr * nc
    b = fwork[o : o + nr]
    o += nr
    c = fwork[o : o + nc]
    o += nc
    LB = fwork[o : o + 2 * nc].reshape((2, nc))
    o += 2 * nc
    xlp = fwork[o : o + nc]
    o += nc
    T = fwork[o : o + nr * nt].reshape((nr, nt))
    o += nr * nt
    F = fwork[o : o + 6 * nt].reshape((6, nt))
    o += 6 * nt
    V = fwork[o : o + 2 * nr].reshape((2, nr))
    o += 2 * nr
    E2 = fwork[o : o + n * nv].reshape((n, nv))
    o += n * nv
    C2 = fwork[o : o + ni * nv].reshape((ni, nv))
    o += ni * nv
    c2 = fwork[o : o + ni]
    o += ni
    B2 = fwork[o : o + 2 * nv].reshape((2, nv))
    o += 2 * nv
    X2 = fwork[o : o + 4 * nv].reshape((4, nv))
    o += 4 * nv
    lam2 = fwork[o : o + n]
    o += n
    lamc2 = fwork[o : o + ni]
    o += ni
    q = 0
    slack = iwork[q : q + nr]
    q += nr
    basis = iwork[q : q + nr]
    q += nr
    state = iwork[q : q + nt]
    q += nt
    act2 = iwork[q : q + nv]
    q += nv
    qw = qp_carve(fwork[o:], iwork[q:], nv, n, ni)
    return (
        A,
        b,
        c,
        LB,
        slack,
        xlp,
        (T, F, V, basis, state),
        E2,
        C2,
        c2,
        B2,
        X2,
        lam2,
        lamc2,
        act2,
        qw,
    )


@njit(cache=True)
def distribution_work(kind, n, m, lo, hi):
    """Freshly allocated work arrays of :func:`lp_tensions` for a kind, a W of shape
    (n, m) and these limits."""
    return distribution_carve(
        kind,
        np.empty(lp_work_size(n, m)),
        np.empty(lp_iwork_size(n, m), dtype=np.int64),
        n,
        m,
        lo,
        hi,
    )


@njit(cache=True)
def lp_tensions(kind, W, w, lo, hi, tau, work):
    """One LP tension distribution with its 2-norm tie-break, at one pose.

    Parameters
    ----------
    kind : int
        0 ``min-1-norm``, 1 ``min-inf-norm``, 2 ``max-margin`` (:data:`KIND_CODES`).
    W : ndarray (n, m)
        Wrench matrix, C-contiguous float64.
    w : ndarray (n,)
        External wrench.
    lo, hi : ndarray (m,)
        Tension limits: lo finite; hi finite for ``max-margin``.
    tau : ndarray (m,)
        Output tensions.
    work : tuple
        ``distribution_work(kind, n, m, lo, hi)``.

    Returns
    -------
    int
        A ``QP_*`` status of :mod:`cablekit.kernels.qp`: ok; infeasible or singular (with
        the tensions of :func:`cablekit.kernels.qp.min_norm_tensions` then: the least-norm
        equilibrium, or zeros); max-iter.
    """
    A, b, c, LB, slack, xlp, lw, E2, C2, c2, B2, X2, lam2, lamc2, act2, qw = work
    n, m = W.shape
    nr, nc = A.shape
    nv = E2.shape[1]
    for r_ in range(nr):
        slack[r_] = -1
        for j in range(nc):
            A[r_, j] = 0.0
    scale = 0.0
    for i in range(m):
        scale = max(scale, abs(lo[i]))
        if np.isfinite(hi[i]):
            scale = max(scale, abs(hi[i]))
    for a in range(n):
        s = 0.0
        for i in range(m):
            s += W[a, i] * W[a, i]
        if s > 0.0:
            scale = max(scale, abs(w[a]) / np.sqrt(s))
    delta = FACE_TOL * max(scale, 1e-300)
    lo2 = B2[0]
    hi2 = B2[1]
    x2 = X2[0]
    mu2 = X2[1]
    # ---------------------------------------------------------------- stage 1: the LP
    if kind == 0:
        q = m
        for i in range(m):
            neg = lo[i] < 0.0 and hi[i] > 0.0
            c[i] = -1.0 if hi[i] <= 0.0 else 1.0
            LB[0, i] = 0.0 if neg else lo[i]
            LB[1, i] = hi[i]
            for a in range(n):
                A[a, i] = W[a, i]
            if neg:
                c[q] = 1.0
                LB[0, q] = 0.0
                LB[1, q] = -lo[i]
                for a in range(n):
                    A[a, q] = -W[a, i]
                q += 1
        for a in range(n):
            b[a] = -w[a]
    elif kind == 1:
        tl = 0.0
        tu = 0.0
        for i in range(m):
            tl = max(tl, lo[i], -hi[i])
            tu = max(tu, abs(lo[i]), abs(hi[i]))
        for j in range(nc):
            c[j] = 0.0
            LB[0, j] = 0.0
            LB[1, j] = np.inf
        c[m] = 1.0
        LB[0, m] = tl
        LB[1, m] = tu
        for i in range(m):
            LB[0, i] = lo[i]
            LB[1, i] = hi[i]
            for a in range(n):
                A[a, i] = W[a, i]
        for a in range(n):
            b[a] = -w[a]
        row = n
        col = m + 1
        for i in range(m):
            if hi[i] > 0.0:  # tau_i - t + h = 0
                A[row, i] = 1.0
                A[row, m] = -1.0
                A[row, col] = 1.0
                b[row] = 0.0
                slack[row] = col
                row += 1
                col += 1
            if lo[i] < 0.0:  # -tau_i - t + g = 0
                A[row, i] = -1.0
                A[row, m] = -1.0
                A[row, col] = 1.0
                b[row] = 0.0
                slack[row] = col
                row += 1
                col += 1
    else:
        smax = np.inf
        for i in range(m):
            smax = min(smax, 0.5 * (hi[i] - lo[i]))
        # tau = lo + s + a, a + b + 2 s = hi - lo, W a + (W 1) s = -w - W lo.
        for a in range(n):
            acc = -w[a]
            ws = 0.0
            for i in range(m):
                A[a, i] = W[a, i]
                acc -= W[a, i] * lo[i]
                ws += W[a, i]
            A[a, 2 * m] = ws
            b[a] = acc
        for i in range(m):
            A[n + i, i] = 1.0
            A[n + i, m + i] = 1.0
            A[n + i, 2 * m] = 2.0
            b[n + i] = hi[i] - lo[i]
            slack[n + i] = m + i
            for j in (i, m + i):
                c[j] = 0.0
                LB[0, j] = 0.0
                LB[1, j] = hi[i] - lo[i]
        c[2 * m] = -1.0
        LB[0, 2 * m] = 0.0
        LB[1, 2 * m] = max(smax, 0.0)
    st, val = bounded_simplex(A, b, c, LB[0], LB[1], slack, xlp, lw)
    if st != LP_OK:
        # No tensions within the limits (or no LP optimum): the QP's verdict and point.
        for i in range(m):
            act2[i] = 0
            lo2[i] = lo[i]
            hi2[i] = hi[i]
        # No inequality rows: a (0, m) view, C-contiguous like the tie-break's C2 (one
        # compiled gi_solve for both calls).
        sq = gi_solve(
            W,
            w,
            -1.0,
            c2[:0].reshape((0, m)),
            c2[:0],
            lo,
            hi,
            act2[:m],
            x2[:m],
            lam2,
            lamc2[:0],
            mu2[:m],
            act2[:m],
            qw,
        )
        for i in range(m):
            tau[i] = x2[i]
        return sq if st != LP_MAX_ITER else QP_MAX_ITER
    # ---------------------------------------------------------------- the LP vertex
    if kind == 0:
        q = m
        for i in range(m):
            tau[i] = xlp[i]
            if lo[i] < 0.0 and hi[i] > 0.0:
                tau[i] -= xlp[q]
                q += 1
    elif kind == 1:
        for i in range(m):
            tau[i] = xlp[i]
    else:
        for i in range(m):
            tau[i] = lo[i] + xlp[2 * m] + xlp[i]
    # ---------------------------------------------------------------- stage 2: tie-break
    for i in range(nv):
        act2[i] = 0
    if kind == 0:
        for a in range(n):
            for j in range(nv):
                E2[a, j] = A[a, j]
        for j in range(nv):
            C2[0, j] = -c[j]
            lo2[j] = LB[0, j]
            hi2[j] = LB[1, j]
        c2[0] = -(val + delta)
        sq = gi_solve(E2, b, 1.0, C2, c2, lo2, hi2, act2, x2, lam2, lamc2, mu2, act2, qw)
    else:
        if kind == 1:
            t = val + delta
            for i in range(m):
                lo2[i] = max(lo[i], -t)
                hi2[i] = min(hi[i], t)
        else:
            s = max(-val - delta, 0.0)
            for i in range(m):
                lo2[i] = lo[i] + s
                hi2[i] = hi[i] - s
                if lo2[i] > hi2[i]:
                    lo2[i] = hi2[i] = 0.5 * (lo[i] + hi[i])
        sq = gi_solve(W, w, -1.0, C2, c2, lo2, hi2, act2, x2, lam2, lamc2, mu2, act2, qw)
    if sq == QP_SINGULAR:
        for i in range(m):
            tau[i] = 0.0
        return QP_SINGULAR
    if sq != QP_OK:
        # The widened face is empty only through rounding: keep the LP vertex (optimal).
        return QP_OK
    if kind == 0:
        q = m
        for i in range(m):
            tau[i] = x2[i]
            if lo[i] < 0.0 and hi[i] > 0.0:
                tau[i] -= x2[q]
                q += 1
    else:
        for i in range(m):
            tau[i] = x2[i]
    for i in range(m):
        tau[i] = min(max(tau[i], lo[i]), hi[i])
    return QP_OK


@njit(cache=True, parallel=True)
def lp_batch(kind, W, w, lo, hi, chunk, tau, status):
    """:func:`lp_tensions` over poses W (N, n, m), w (N, n); outputs tau (N, m), status (N,)."""
    N, n, m = W.shape
    nchunks = (N + chunk - 1) // chunk
    for ch in prange(nchunks):
        work = distribution_work(kind, n, m, lo, hi)
        start = ch * chunk
        stop = min(N, start + chunk)
        for s in range(start, stop):
            status[s] = lp_tensions(kind, W[s], w[s], lo, hi, tau[s], work)
