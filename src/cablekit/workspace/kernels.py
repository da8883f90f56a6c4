"""Compiled kernels (Numba): wrench feasibility and margins over a chunk of positions.

Both kernels build ``W^T`` for a block of :data:`~cablekit.kernels.lanes.LANES` positions with
the core geometry (:func:`cablekit.kernels.lanes.build_wt`), factor it ``W^T = Q R``
(Householder) and apply the singularity test of :mod:`cablekit.kernels.tolerances` (the one
of :func:`cablekit.solve_tensions`): a degenerate branch or ``rcond(R) < SINGULAR_RCOND``
makes the pose singular. Lanes are processed with the pose index innermost, so that every
arithmetic loop is vectorised. The kernels are sequential and release the GIL (``nogil``):
the caller (:func:`cablekit.workspace.backends.evaluate_positions`) runs slices of whole
lane blocks on threads (:func:`cablekit.kernels.batch.run_threads`), which compiles in half
the time of ``parallel=True`` and runs as fast.

- square W (the vertex test): ``W^-1 = Q R^-T``; tensions ``tau^(k) = W^-1 w^(k)`` for
  every required wrench (with the explicit inverse when the margins are wanted: its rows
  are the facet normals);
- redundant W (hyperplane shifting): the facets of the zonotope ``W [lo, hi]`` are normal to
  n - 1 columns S. With ``N`` (m x r) an orthonormal basis of the null space of W (the last
  r columns of Q) and T the r + 1 other columns, the projections ``p = W^T c`` of a facet
  normal c vanish on S and satisfy ``N_T^T p_T = 0``: p_T is the generalised cross product
  of the columns of ``N_T`` (r + 1 numbers), and ``c = R^-1 Q_1^T p`` with
  ``Q_1 = W^T R^-1``. The facet offset needs only the r + 1 columns of T, so a subset costs
  O(n^2 + r^3) instead of a QR of ``W_S``. ``|p_T|`` (the product of the singular values of
  ``N_T``) below :data:`~cablekit.kernels.tolerances.FACET_RANK_RTOL` means ``rank W_S < n - 1``:
  the subset spans no facet and is skipped.

Outputs per pose: a :class:`~cablekit.kernels.status.Status` code (:data:`REASONS`) and four
margins: the capacity margin in the metric with characteristic length L (N), its force (N)
and moment (N m) parts, and the tension margin (N) (see :mod:`cablekit.workspace.hyperplane`).
Both kernels are tested against the NumPy reference on random inputs.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..kernels.lanes import (
    FASTMATH,
    LANE_NON_FINITE,
    LANE_OK,
    LANE_SINGULAR,
    LANES,
    apply_q,
    build_wt,
    householder,
    r_inverse,
)
from ..kernels.solve import bound_tol
from ..kernels.status import Status
from ..kernels.tolerances import BOUND_ATOL, BOUND_RTOL, FACET_RANK_RTOL, ZERO_NORM_RTOL

__all__ = ["REASONS", "LANES", "square_kernel", "hyperplane_kernel", "complements"]

REASONS = {
    int(s): s.label
    for s in (
        Status.OK,
        Status.SINGULAR,
        Status.TENSION_LIMITS,
        Status.MOTOR_TORQUE,
        Status.INTERFERENCE,
        Status.NON_FINITE,
        Status.NO_CLOSURE,
        Status.UNREACHABLE,
    )
}
"""Reason codes (:class:`~cablekit.kernels.status.Status`): why a pose is not in the
workspace (0: it is)."""

OK = int(Status.OK)
SINGULAR = int(Status.SINGULAR)
TENSION = int(Status.TENSION_LIMITS)
TORQUE = int(Status.MOTOR_TORQUE)
NON_FINITE = int(Status.NON_FINITE)

GROUP = 4  # lane blocks per scratch allocation


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def _ratio(s, d, total):
    """s / d, or +-inf (the sign of s) where d is zero relative to ``total``; branch-free
    (selects), so that loops over lanes stay vectorised."""
    inf = np.inf if s >= 0.0 else -np.inf
    return s / d if d > ZERO_NORM_RTOL * total else inf


@njit(cache=True)
def _torque_tol(tlim):
    t = BOUND_ATOL
    for q in range(tlim.shape[0]):
        if tlim[q] < np.inf:
            t = max(t, BOUND_RTOL * abs(tlim[q]))
    return t


def complements(combos: np.ndarray, m: int) -> np.ndarray:
    """The columns not in each subset: (C, n - 1) -> (C, m - n + 1), increasing."""
    C = combos.shape[0]
    keep = np.ones((C, m), dtype=bool)
    if combos.size:
        keep[np.arange(C)[:, None], combos] = False
    return np.ascontiguousarray(np.nonzero(keep)[1].reshape(C, -1), dtype=np.int64)


@njit(cache=True, nogil=True, fastmath=FASTMATH, error_model="numpy")
def square_kernel(
    P,
    A,
    B,
    E,
    rows,
    mom,
    lo,
    hi,
    req,
    G,
    tlim,
    L,
    extent,
    U,
    F,
    want_margins,
    out_reason,
    out_margins,
):
    """Vertex test for square W at positions P (N, 3).

    ``U``, ``F``: the free directions and pose flags over exit pulleys, or None
    (:func:`cablekit.kernels.lanes.build_wt`).

    Writes out_reason (N,) int8 and out_margins (N, 4) float64 (margin, force, moment,
    tension); with ``want_margins`` False only the tension margin (column 3) is written.
    """
    N = P.shape[0]
    n = rows.shape[0]
    K = req.shape[0]
    km = G.shape[0]
    limited = False
    for q in range(km):
        if np.isfinite(tlim[q]):
            limited = True
    half = np.inf
    for j in range(n):
        half = min(half, 0.5 * (hi[j] - lo[j]))
    btol = bound_tol(lo, hi)
    ttol = _torque_tol(tlim)
    nlane = (N + LANES - 1) // LANES
    ngroup = (nlane + GROUP - 1) // GROUP
    for g in range(ngroup):
        M = np.empty((n, n, LANES))
        J = np.empty((7, LANES))
        pw = np.empty((6, LANES))
        rdiag = np.empty((n, LANES))
        beta = np.empty((n, LANES))
        Rinv = np.empty((n, n, LANES))
        x = np.empty((n, LANES))
        X = np.empty((n, n, LANES))
        smin = np.empty((n, LANES))
        flag = np.empty(LANES, dtype=np.int8)
        colmax = np.empty(LANES)
        # Flags as numbers, updated without branches (vectorised): the worst torque excess,
        # and a finiteness probe (x * 0 is NaN exactly when x is inf or NaN).
        torque_bad = np.empty(LANES)
        fin = np.empty(LANES)
        tmp = np.empty(LANES)
        acc = np.empty(LANES)
        nr = np.empty(LANES)
        ni = np.empty(LANES)
        ms = np.empty(LANES)
        mf = np.empty(LANES)
        mm = np.empty(LANES)
        nf = np.empty(LANES)
        nm = np.empty(LANES)
        for lb in range(g * GROUP, min(nlane, (g + 1) * GROUP)):
            i0 = lb * LANES
            build_wt(P, i0, N, A, B, E, rows, extent, U, F, M, J, flag, colmax, pw)
            householder(M, n, rdiag, beta, tmp)
            r_inverse(M, rdiag, n, Rinv, flag, acc, nr, ni)
            for b in range(LANES):
                torque_bad[b] = -np.inf
                fin[b] = 0.0
            for r in range(n):
                for b in range(LANES):
                    smin[r, b] = np.inf
            if want_margins:
                # W^-1 = Q R^-T: column c is Q times row c of R^-1.
                for c in range(n):
                    for r in range(n):
                        for b in range(LANES):
                            x[r, b] = Rinv[c, r, b] if r >= c else 0.0
                    apply_q(M, beta, n, x, tmp)
                    for r in range(n):
                        for b in range(LANES):
                            X[r, c, b] = x[r, b]
            for k in range(K):
                if want_margins:
                    for j in range(n):
                        for b in range(LANES):
                            tmp[b] = 0.0
                        for c in range(n):
                            v = req[k, c]
                            for b in range(LANES):
                                tmp[b] += X[j, c, b] * v
                        for b in range(LANES):
                            x[j, b] = tmp[b]
                else:
                    # tau = Q (R^-T w): forward part with the explicit R^-1.
                    for i in range(n):
                        for b in range(LANES):
                            tmp[b] = 0.0
                        for c in range(i + 1):
                            v = req[k, c]
                            for b in range(LANES):
                                tmp[b] += Rinv[c, i, b] * v
                        for b in range(LANES):
                            x[i, b] = tmp[b]
                    apply_q(M, beta, n, x, tmp)
                for j in range(n):
                    lj = lo[j]
                    hj = hi[j]
                    for b in range(LANES):
                        xv = x[j, b]
                        fin[b] += xv * 0.0
                        smin[j, b] = min(smin[j, b], min(xv - lj, hj - xv))
                if limited:
                    for q in range(km):
                        lim = tlim[q] + ttol
                        for b in range(LANES):
                            tmp[b] = 0.0
                        for j in range(n):
                            gq = G[q, j]
                            for b in range(LANES):
                                tmp[b] += gq * x[j, b]
                        for b in range(LANES):
                            torque_bad[b] = max(torque_bad[b], abs(tmp[b]) - lim)
            if want_margins:
                for b in range(LANES):
                    ms[b] = np.inf
                    mf[b] = np.inf
                    mm[b] = np.inf
                for j in range(n):
                    for b in range(LANES):
                        nf[b] = 0.0
                        nm[b] = 0.0
                    for c in range(n):
                        if mom[c]:
                            for b in range(LANES):
                                nm[b] += X[j, c, b] * X[j, c, b]
                        else:
                            for b in range(LANES):
                                nf[b] += X[j, c, b] * X[j, c, b]
                    for b in range(LANES):
                        sj = smin[j, b]
                        tot = np.sqrt(nf[b] + nm[b])
                        ms[b] = min(ms[b], sj / np.sqrt(nf[b] + L * L * nm[b]))
                        mf[b] = min(mf[b], _ratio(sj, np.sqrt(nf[b]), tot))
                        mm[b] = min(mm[b], _ratio(sj, np.sqrt(nm[b]), tot))
            for b in range(LANES):
                i = i0 + b
                if i >= N:
                    break
                if flag[b] == LANE_NON_FINITE:
                    st = NON_FINITE
                elif flag[b] == LANE_SINGULAR:
                    st = SINGULAR
                elif fin[b] != 0.0:
                    st = NON_FINITE
                else:
                    st = OK
                if st != OK:
                    out_reason[i] = st
                    for q in range(4):
                        out_margins[i, q] = -np.inf
                    continue
                tm = half
                for j in range(n):
                    tm = min(tm, smin[j, b])
                if tm < -btol:
                    st = TENSION
                elif torque_bad[b] > 0.0:
                    st = TORQUE
                out_reason[i] = st
                out_margins[i, 3] = tm
                if want_margins:
                    out_margins[i, 0] = ms[b]
                    out_margins[i, 1] = mf[b]
                    out_margins[i, 2] = mm[b]


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _null_cross(Nn, T, r, p, Ns, sd, sb, tmp):
    """p (r + 1, lane): the generalised cross product of the columns of ``N_T`` (rows T of
    the null basis Nn (m, r, lane)): orthogonal to them, of norm the product of their
    singular values. Closed forms for r = 1, 2; a Householder QR of N_T otherwise."""
    if r == 1:
        t0 = T[0]
        t1 = T[1]
        for b in range(LANES):
            p[0, b] = Nn[t1, 0, b]
            p[1, b] = -Nn[t0, 0, b]
        return
    if r == 2:
        t0 = T[0]
        t1 = T[1]
        t2 = T[2]
        for b in range(LANES):
            a0, a1, a2 = Nn[t0, 0, b], Nn[t1, 0, b], Nn[t2, 0, b]
            c0, c1, c2 = Nn[t0, 1, b], Nn[t1, 1, b], Nn[t2, 1, b]
            p[0, b] = a1 * c2 - a2 * c1
            p[1, b] = a2 * c0 - a0 * c2
            p[2, b] = a0 * c1 - a1 * c0
        return
    for i in range(r + 1):
        for c in range(r):
            for b in range(LANES):
                Ns[i, c, b] = Nn[T[i], c, b]
    householder(Ns, r, sd, sb, tmp)
    # The last column of Q is Q e_r; scaled by prod |R_kk| (the cross product's norm).
    for i in range(r + 1):
        for b in range(LANES):
            p[i, b] = 1.0 if i == r else 0.0
    apply_q(Ns, sb, r, p, tmp)
    for b in range(LANES):
        tmp[b] = 1.0
    for k in range(r):
        for b in range(LANES):
            tmp[b] *= abs(sd[k, b])
    for i in range(r + 1):
        for b in range(LANES):
            p[i, b] *= tmp[b]


@njit(cache=True, nogil=True, fastmath=FASTMATH, error_model="numpy")
def hyperplane_kernel(
    P,
    A,
    B,
    E,
    rows,
    mom,
    lo,
    hi,
    req,
    is_box,
    bc,
    br,
    combos,
    comps,
    L,
    extent,
    U,
    F,
    want_margins,
    out_reason,
    out_margins,
):
    """Hyperplane shifting for redundant W (n < m) at positions P (N, 3).

    ``combos`` (C, n - 1) are the column subsets S, ``comps`` (C, m - n + 1) their
    complements T (:func:`complements`). With ``want_margins`` False only the tension
    margin (column 3 of out_margins) is written, and a block of poses stops at the first
    facet that every pose of it violates: the tension margin of a pose outside is then that
    facet's (negative, not necessarily the smallest). Motor-torque limits are not applied
    here (the caller checks those poses by LP). ``U``, ``F`` as in :func:`square_kernel`.
    """
    N = P.shape[0]
    n = rows.shape[0]
    m = A.shape[0]
    K = req.shape[0]
    r = m - n
    C = combos.shape[0]
    half = np.inf
    for j in range(m):
        half = min(half, 0.5 * (hi[j] - lo[j]))
    btol = bound_tol(lo, hi)
    nlane = (N + LANES - 1) // LANES
    ngroup = (nlane + GROUP - 1) // GROUP
    for g in range(ngroup):
        WT = np.empty((m, n, LANES))
        M = np.empty((m, n, LANES))
        J = np.empty((7, LANES))
        pw = np.empty((6, LANES))
        rdiag = np.empty((n, LANES))
        beta = np.empty((n, LANES))
        Rinv = np.empty((n, n, LANES))
        Q1 = np.empty((m, n, LANES))
        Nn = np.empty((m, max(r, 1), LANES))
        x = np.empty((m, LANES))
        p = np.empty((r + 1, LANES))
        z = np.empty((n, LANES))
        c = np.empty((n, LANES))
        Ns = np.empty((r + 1, max(r, 1), LANES))
        sd = np.empty((max(r, 1), LANES))
        sb = np.empty((max(r, 1), LANES))
        flag = np.empty(LANES, dtype=np.int8)
        colmax = np.empty(LANES)
        fin = np.empty(LANES)  # finiteness probe, as in square_kernel
        tmp = np.empty(LANES)
        acc = np.empty(LANES)
        nr = np.empty(LANES)
        ni = np.empty(LANES)
        ms = np.empty(LANES)
        mf = np.empty(LANES)
        mm = np.empty(LANES)
        tm = np.empty(LANES)
        pn = np.empty(LANES)
        dp = np.empty(LANES)
        dm = np.empty(LANES)
        asum = np.empty(LANES)
        hp = np.empty(LANES)
        hm = np.empty(LANES)
        nf = np.empty(LANES)
        nm = np.empty(LANES)
        for lb in range(g * GROUP, min(nlane, (g + 1) * GROUP)):
            i0 = lb * LANES
            build_wt(P, i0, N, A, B, E, rows, extent, U, F, WT, J, flag, colmax, pw)
            for i in range(m):
                for k in range(n):
                    for b in range(LANES):
                        M[i, k, b] = WT[i, k, b]
            householder(M, n, rdiag, beta, tmp)
            r_inverse(M, rdiag, n, Rinv, flag, acc, nr, ni)
            # Q_1 = W^T R^-1 (m x n): the range of W^T, orthonormal.
            for i in range(m):
                for k in range(n):
                    for b in range(LANES):
                        tmp[b] = 0.0
                    for q in range(k + 1):
                        for b in range(LANES):
                            tmp[b] += WT[i, q, b] * Rinv[q, k, b]
                    for b in range(LANES):
                        Q1[i, k, b] = tmp[b]
            # N = Q [0; I_r] (m x r): the null space of W, orthonormal.
            for cc in range(r):
                for i in range(m):
                    for b in range(LANES):
                        x[i, b] = 1.0 if i == n + cc else 0.0
                apply_q(M, beta, n, x, tmp)
                for i in range(m):
                    for b in range(LANES):
                        Nn[i, cc, b] = x[i, b]
            for b in range(LANES):
                ms[b] = np.inf
                mf[b] = np.inf
                mm[b] = np.inf
                tm[b] = np.inf
                fin[b] = 0.0
            for ci in range(C):
                T = comps[ci]
                _null_cross(Nn, T, r, p, Ns, sd, sb, tmp)
                for b in range(LANES):
                    pn[b] = 0.0
                    dp[b] = 0.0
                    dm[b] = 0.0
                    asum[b] = 0.0
                for t in range(r + 1):
                    q = T[t]
                    lq = lo[q]
                    hq = hi[q]
                    for b in range(LANES):
                        v = p[t, b]
                        pn[b] += v * v
                        dp[b] += max(v * hq, v * lq)
                        dm[b] += max(-v * lq, -v * hq)
                        asum[b] += abs(v)
                # c = R^-1 Q_1^T p (p vanishes outside T).
                for k in range(n):
                    for b in range(LANES):
                        tmp[b] = 0.0
                    for t in range(r + 1):
                        q = T[t]
                        for b in range(LANES):
                            tmp[b] += Q1[q, k, b] * p[t, b]
                    for b in range(LANES):
                        z[k, b] = tmp[b]
                for i in range(n):
                    for b in range(LANES):
                        tmp[b] = 0.0
                    for k in range(i, n):
                        for b in range(LANES):
                            tmp[b] += Rinv[i, k, b] * z[k, b]
                    for b in range(LANES):
                        c[i, b] = tmp[b]
                if is_box:
                    for b in range(LANES):
                        hp[b] = 0.0
                        hm[b] = 0.0
                    for i in range(n):
                        ci_ = bc[i]
                        ri_ = br[i]
                        for b in range(LANES):
                            hp[b] += c[i, b] * ci_
                            hm[b] += abs(c[i, b]) * ri_
                    for b in range(LANES):
                        t0 = hp[b]
                        hp[b] = t0 + hm[b]
                        hm[b] = hm[b] - t0
                else:
                    for b in range(LANES):
                        hp[b] = -np.inf
                        hm[b] = -np.inf
                    for kv in range(K):
                        for b in range(LANES):
                            tmp[b] = 0.0
                        for i in range(n):
                            v = req[kv, i]
                            for b in range(LANES):
                                tmp[b] += c[i, b] * v
                        for b in range(LANES):
                            hp[b] = max(hp[b], tmp[b])
                            hm[b] = max(hm[b], -tmp[b])
                for b in range(LANES):
                    nf[b] = 0.0
                    nm[b] = 0.0
                if want_margins:
                    for i in range(n):
                        if mom[i]:
                            for b in range(LANES):
                                nm[b] += c[i, b] * c[i, b]
                        else:
                            for b in range(LANES):
                                nf[b] += c[i, b] * c[i, b]
                else:
                    for i in range(n):
                        for b in range(LANES):
                            nf[b] += c[i, b] * c[i, b]
                # Branch-free over lanes: a subset of rank < n - 1 contributes +inf.
                for b in range(LANES):
                    live = pn[b] > FACET_RANK_RTOL * FACET_RANK_RTOL
                    sv = min(dp[b] - hp[b], dm[b] - hm[b])
                    fin[b] += (sv if live else 0.0) * 0.0
                    tot = np.sqrt(nf[b] + nm[b])
                    t = _ratio(sv, asum[b], tot * colmax[b])
                    tm[b] = min(tm[b], t if live else np.inf)
                if want_margins:
                    for b in range(LANES):
                        live = pn[b] > FACET_RANK_RTOL * FACET_RANK_RTOL
                        sv = min(dp[b] - hp[b], dm[b] - hm[b])
                        tot = np.sqrt(nf[b] + nm[b])
                        a = sv / np.sqrt(nf[b] + L * L * nm[b])
                        f = _ratio(sv, np.sqrt(nf[b]), tot)
                        q = _ratio(sv, np.sqrt(nm[b]), tot)
                        ms[b] = min(ms[b], a if live else np.inf)
                        mf[b] = min(mf[b], f if live else np.inf)
                        mm[b] = min(mm[b], q if live else np.inf)
                else:
                    # Mask only: once every lane has a violated facet (or is singular or
                    # non-finite), the block is outside whatever the other facets give.
                    done = True
                    for b in range(LANES):
                        if flag[b] == LANE_OK and fin[b] == 0.0 and tm[b] >= -btol:
                            done = False
                    if done:
                        break
            for b in range(LANES):
                i = i0 + b
                if i >= N:
                    break
                if flag[b] == LANE_NON_FINITE:
                    st = NON_FINITE
                elif flag[b] == LANE_SINGULAR:
                    st = SINGULAR
                elif fin[b] != 0.0:
                    st = NON_FINITE
                else:
                    st = OK
                if st != OK:
                    out_reason[i] = st
                    for q in range(4):
                        out_margins[i, q] = -np.inf
                    continue
                t1 = min(tm[b], half)
                out_reason[i] = OK if t1 >= -btol else TENSION
                out_margins[i, 3] = t1
                if want_margins:
                    out_margins[i, 0] = ms[b]
                    out_margins[i, 1] = mf[b]
                    out_margins[i, 2] = mm[b]
