"""Compiled kernels (Numba): wrench feasibility and margins over a chunk of positions.

Each kernel builds W for its positions from the exit points, the rotated anchors and the
loop term (``W = -J^T`` on the model's rows, ``J_i = [u_i, (R b_i) x u_i, e_i r_p]``,
design section 5) in a small scratch buffer, so no (N, n, m) array is ever materialised.

Layout: poses are processed :data:`LANES` at a time with the pose index innermost
(structure of arrays, ``W[r, j, lane]``), so that every arithmetic loop runs over lanes and
is vectorised by LLVM; ``prange`` spreads groups of lanes over the cores. The
factorisations are Householder QR (backward stable without pivoting, hence branch-free over
lanes):

- square W (the vertex test): ``W = QR``, ``tau^(k) = R^-1 Q^T w^(k)``; the facet normals
  for the margins are the rows of ``W^-1 = R^-1 Q^T``;
- redundant W (hyperplane shifting): for each column subset S of size n - 1, QR of
  ``W[:, S]`` gives the normal of the hyperplane they span as the last column of Q (the
  QR of a common prefix of subsets is computed once, depth first); a diagonal entry of R
  below ``RANK_TOL * max|W|`` means rank < n - 1 and the subset is skipped.

Outputs per pose: a reason code (:data:`REASONS`) and four margins: the capacity margin in
the metric with characteristic length L (N), its force (N) and moment (N m) parts, and the
tension margin (N) (see :mod:`cablekit.workspace.hyperplane`). Both kernels are tested
against the NumPy reference on random inputs.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

__all__ = ["REASONS", "LANES", "square_kernel", "hyperplane_kernel"]

REASONS = {0: "ok", 1: "singular", 2: "tension-limits", 3: "motor-torque", 4: "interference"}
"""Reason codes: why a pose is not in the workspace (0: it is)."""

OK, SINGULAR, TENSION, TORQUE = 0, 1, 2, 3

LANES = 64  # poses per vector block
GROUP = 4  # lane blocks per parallel task (one scratch allocation per task)
MIN_LENGTH = 1e-9  # as cablekit.kinematics.MIN_LENGTH: shorter branches have no direction
RANK_TOL = 1e-10  # as cablekit.workspace.hyperplane.RANK_TOLERANCE
FEAS_TOL = 1e-9  # N: a tension margin above -FEAS_TOL counts as feasible
ZERO_NORM = 1e-12  # relative: a normal's force or moment part below this is zero

# IEEE infinities are kept (no 'nnan'/'ninf'): infeasible margins are -inf.
_FM = {"contract", "arcp", "nsz"}


@njit(cache=True, fastmath=_FM, inline="always")
def _ratio(s, d, total):
    if d > ZERO_NORM * total:
        return s / d
    if s >= 0.0:
        return np.inf
    return -np.inf


@njit(cache=True, fastmath=_FM)
def _build_w(P, i0, N, A, B, E, rows, W, bad, scale, colmax):
    """W[r, j, lane] for poses i0 .. i0 + LANES - 1 (lanes past N repeat pose N - 1)."""
    m = A.shape[0]
    n = rows.shape[0]
    J = np.empty((7, LANES))
    px = np.empty(LANES)
    py = np.empty(LANES)
    pz = np.empty(LANES)
    for b in range(LANES):
        i = min(i0 + b, N - 1)
        px[b] = P[i, 0]
        py[b] = P[i, 1]
        pz[b] = P[i, 2]
        bad[b] = False
        scale[b] = 0.0
        colmax[b] = 0.0
    for j in range(m):
        ax, ay, az = A[j, 0], A[j, 1], A[j, 2]
        bx, by, bz = B[j, 0], B[j, 1], B[j, 2]
        e = E[j]
        for b in range(LANES):
            vx = px[b] + bx - ax
            vy = py[b] + by - ay
            vz = pz[b] + bz - az
            ln = np.sqrt(vx * vx + vy * vy + vz * vz)
            bad[b] = bad[b] or (ln < MIN_LENGTH)
            il = 1.0 / max(ln, MIN_LENGTH)
            ux = vx * il
            uy = vy * il
            uz = vz * il
            J[0, b] = ux
            J[1, b] = uy
            J[2, b] = uz
            J[3, b] = by * uz - bz * uy
            J[4, b] = bz * ux - bx * uz
            J[5, b] = bx * uy - by * ux
            J[6, b] = e
        for r in range(n):
            rr = rows[r]
            for b in range(LANES):
                W[r, j, b] = -J[rr, b]
        for b in range(LANES):
            cn = 0.0
            for r in range(n):
                cn += W[r, j, b] * W[r, j, b]
                scale[b] = max(scale[b], abs(W[r, j, b]))
            colmax[b] = max(colmax[b], np.sqrt(cn))


@njit(cache=True, fastmath=_FM)
def _householder(M, ncols, V, beta, diag):
    """In-place Householder QR of M[:, :ncols, lane] (rows = M.shape[0]).

    On return the strict upper part of M holds R (diagonal in ``diag``), V[r, k, lane] the
    reflector vectors (v_r = 0 for r < k) and beta[k, lane] their scale: H_k = I - beta v v^T.
    """
    nr = M.shape[0]
    nrm = np.empty(LANES)
    for k in range(ncols):
        for b in range(LANES):
            nrm[b] = 0.0
        for r in range(k, nr):
            for b in range(LANES):
                nrm[b] += M[r, k, b] * M[r, k, b]
        for b in range(LANES):
            x0 = M[k, k, b]
            nv = np.sqrt(nrm[b])
            alpha = -nv if x0 >= 0.0 else nv
            v0 = x0 - alpha
            vn = nrm[b] - x0 * x0 + v0 * v0
            beta[k, b] = 2.0 / vn if vn > 0.0 else 0.0
            diag[k, b] = alpha
            V[k, k, b] = v0
        for r in range(k + 1, nr):
            for b in range(LANES):
                V[r, k, b] = M[r, k, b]
        for q in range(k + 1, ncols):
            for b in range(LANES):
                nrm[b] = 0.0
            for r in range(k, nr):
                for b in range(LANES):
                    nrm[b] += V[r, k, b] * M[r, q, b]
            for b in range(LANES):
                nrm[b] *= beta[k, b]
            for r in range(k, nr):
                for b in range(LANES):
                    M[r, q, b] -= nrm[b] * V[r, k, b]


@njit(cache=True, fastmath=_FM)
def _apply_qt(V, beta, ncols, x):
    """x <- Q^T x (x[r, lane])."""
    nr = x.shape[0]
    s = np.empty(LANES)
    for k in range(ncols):
        for b in range(LANES):
            s[b] = 0.0
        for r in range(k, nr):
            for b in range(LANES):
                s[b] += V[r, k, b] * x[r, b]
        for b in range(LANES):
            s[b] *= beta[k, b]
        for r in range(k, nr):
            for b in range(LANES):
                x[r, b] -= s[b] * V[r, k, b]


@njit(cache=True, fastmath=_FM)
def _back_substitute(M, diag, x):
    """x <- R^-1 x with R = strict upper part of M plus diag."""
    n = x.shape[0]
    for r in range(n - 1, -1, -1):
        for q in range(r + 1, n):
            for b in range(LANES):
                x[r, b] -= M[r, q, b] * x[q, b]
        for b in range(LANES):
            x[r, b] /= diag[r, b]


@njit(cache=True, parallel=True, fastmath=_FM)
def square_kernel(
    P, A, B, E, rows, mom, lo, hi, req, G, tlim, L, want_margins, out_reason, out_margins
):
    """Vertex test for square W at positions P (N, 3).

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
    nlane = (N + LANES - 1) // LANES
    ngroup = (nlane + GROUP - 1) // GROUP
    for g in prange(ngroup):
        W = np.empty((n, n, LANES))
        V = np.empty((n, n, LANES))
        beta = np.empty((n, LANES))
        diag = np.empty((n, LANES))
        x = np.empty((n, LANES))
        X = np.empty((n, n, LANES))
        smin = np.empty((n, LANES))
        bad = np.empty(LANES, dtype=np.bool_)
        scale = np.empty(LANES)
        colmax = np.empty(LANES)
        reason = np.empty(LANES, dtype=np.int8)
        tm = np.empty(LANES)
        ms = np.empty(LANES)
        mf = np.empty(LANES)
        mm = np.empty(LANES)
        for lb in range(g * GROUP, min(nlane, (g + 1) * GROUP)):
            i0 = lb * LANES
            _build_w(P, i0, N, A, B, E, rows, W, bad, scale, colmax)
            _householder(W, n, V, beta, diag)
            for b in range(LANES):
                reason[b] = OK
                tm[b] = half
            for r in range(n):
                for b in range(LANES):
                    if abs(diag[r, b]) <= RANK_TOL * scale[b] or bad[b]:
                        reason[b] = SINGULAR
                    smin[r, b] = np.inf
            for b in range(LANES):
                if reason[b] == SINGULAR:
                    # Keep the solves finite for singular lanes; their results are discarded.
                    for r in range(n):
                        diag[r, b] = 1.0
            for k in range(K):
                for r in range(n):
                    v = req[k, r]
                    for b in range(LANES):
                        x[r, b] = v
                _apply_qt(V, beta, n, x)
                _back_substitute(W, diag, x)
                for j in range(n):
                    lj = lo[j]
                    hj = hi[j]
                    for b in range(LANES):
                        s = min(x[j, b] - lj, hj - x[j, b])
                        smin[j, b] = min(smin[j, b], s)
                if limited:
                    for q in range(km):
                        lim = tlim[q] + 1e-9
                        for b in range(LANES):
                            acc = 0.0
                            for j in range(n):
                                acc += G[q, j] * x[j, b]
                            if abs(acc) > lim and reason[b] == OK:
                                reason[b] = TORQUE
            for j in range(n):
                for b in range(LANES):
                    tm[b] = min(tm[b], smin[j, b])
            if want_margins:
                # Rows of W^-1 = R^-1 Q^T: X[:, c] = R^-1 Q^T e_c.
                for c in range(n):
                    for r in range(n):
                        for b in range(LANES):
                            x[r, b] = 1.0 if r == c else 0.0
                    _apply_qt(V, beta, n, x)
                    _back_substitute(W, diag, x)
                    for r in range(n):
                        for b in range(LANES):
                            X[r, c, b] = x[r, b]
                for b in range(LANES):
                    ms[b] = np.inf
                    mf[b] = np.inf
                    mm[b] = np.inf
                for j in range(n):
                    for b in range(LANES):
                        nf = 0.0
                        nm = 0.0
                        for c in range(n):
                            v = X[j, c, b] * X[j, c, b]
                            if mom[c]:
                                nm += v
                            else:
                                nf += v
                        tot = np.sqrt(nf + nm)
                        ms[b] = min(ms[b], smin[j, b] / np.sqrt(nf + L * L * nm))
                        mf[b] = min(mf[b], _ratio(smin[j, b], np.sqrt(nf), tot))
                        mm[b] = min(mm[b], _ratio(smin[j, b], np.sqrt(nm), tot))
            for b in range(LANES):
                i = i0 + b
                if i >= N:
                    break
                if reason[b] == SINGULAR:
                    out_reason[i] = SINGULAR
                    for q in range(4):
                        out_margins[i, q] = -np.inf
                    continue
                if tm[b] < -FEAS_TOL:
                    reason[b] = TENSION
                out_reason[i] = reason[b]
                out_margins[i, 3] = tm[b]
                if want_margins:
                    out_margins[i, 0] = ms[b]
                    out_margins[i, 1] = mf[b]
                    out_margins[i, 2] = mm[b]


@njit(cache=True, parallel=True, fastmath=_FM)
def hyperplane_kernel(
    P, A, B, E, rows, mom, lo, hi, req, is_box, bc, br, combos, L, out_reason, out_margins
):
    """Hyperplane shifting for redundant W (n < m) at positions P (N, 3).

    The (n - 1)-subsets of columns are enumerated depth first in lexicographic order, and the
    Householder QR of a subset's first k columns is shared by all subsets with that prefix:
    level k holds ``Q_k^T W`` for all m columns. At a leaf the projections ``c.w_j`` are the
    last row of ``Q^T W`` and the normal is ``c = Q e_n``. A prefix whose new diagonal entry
    of R is below ``RANK_TOL * max|W|`` has rank < k: its whole subtree is skipped.
    ``combos`` is unused (kept for a uniform call signature). Motor-torque limits are not
    applied here (the caller checks those poses by LP).
    """
    N = P.shape[0]
    n = rows.shape[0]
    m = A.shape[0]
    K = req.shape[0]
    s1 = n - 1
    half = np.inf
    for j in range(m):
        half = min(half, 0.5 * (hi[j] - lo[j]))
    nlane = (N + LANES - 1) // LANES
    ngroup = (nlane + GROUP - 1) // GROUP
    for g in prange(ngroup):
        S = np.empty((s1 + 1, n, m, LANES))
        V = np.empty((s1, n, LANES))
        beta = np.empty((s1, LANES))
        dead = np.empty((s1 + 1, LANES), dtype=np.bool_)
        choice = np.empty(s1 + 1, dtype=np.int64)
        c = np.empty((n, LANES))
        bad = np.empty(LANES, dtype=np.bool_)
        scale = np.empty(LANES)
        colmax = np.empty(LANES)
        full = np.empty(LANES, dtype=np.bool_)
        ms = np.empty(LANES)
        mf = np.empty(LANES)
        mm = np.empty(LANES)
        tm = np.empty(LANES)
        tmp = np.empty(LANES)
        dp = np.empty(LANES)
        dm = np.empty(LANES)
        asum = np.empty(LANES)
        hp = np.empty(LANES)
        hm = np.empty(LANES)
        nf = np.empty(LANES)
        nm = np.empty(LANES)
        for lb in range(g * GROUP, min(nlane, (g + 1) * GROUP)):
            i0 = lb * LANES
            _build_w(P, i0, N, A, B, E, rows, S[0], bad, scale, colmax)
            for b in range(LANES):
                full[b] = False
                dead[0, b] = False
                ms[b] = np.inf
                mf[b] = np.inf
                mm[b] = np.inf
                tm[b] = np.inf
            k = 0
            choice[0] = -1
            while k >= 0:
                choice[k] += 1
                j = choice[k]
                if j > m - (s1 - k):
                    k -= 1
                    continue
                # Reflector from column j of level k (rows k..n-1).
                alive = False
                for b in range(LANES):
                    tmp[b] = 0.0
                for r in range(k, n):
                    for b in range(LANES):
                        tmp[b] += S[k, r, j, b] * S[k, r, j, b]
                for b in range(LANES):
                    x0 = S[k, k, j, b]
                    nv = np.sqrt(tmp[b])
                    alpha = -nv if x0 >= 0.0 else nv
                    v0 = x0 - alpha
                    vn = tmp[b] - x0 * x0 + v0 * v0
                    beta[k, b] = 2.0 / vn if vn > 0.0 else 0.0
                    V[k, k, b] = v0
                    d = dead[k, b] or nv <= RANK_TOL * scale[b]
                    dead[k + 1, b] = d
                    alive = alive or not d
                if not alive:
                    continue
                for r in range(k + 1, n):
                    for b in range(LANES):
                        V[k, r, b] = S[k, r, j, b]
                # Level k + 1: rows k+1..n-1 of H_k (level k), every column.
                for q in range(m):
                    for b in range(LANES):
                        tmp[b] = 0.0
                    for r in range(k, n):
                        for b in range(LANES):
                            tmp[b] += V[k, r, b] * S[k, r, q, b]
                    for b in range(LANES):
                        tmp[b] *= beta[k, b]
                    for r in range(k + 1, n):
                        for b in range(LANES):
                            S[k + 1, r, q, b] = S[k, r, q, b] - tmp[b] * V[k, r, b]
                if k + 1 < s1:
                    k += 1
                    choice[k] = j
                    continue
                # Leaf: the subset choice[0..s1-1]; projections are the last row.
                for b in range(LANES):
                    dp[b] = 0.0
                    dm[b] = 0.0
                    asum[b] = 0.0
                for q in range(m):
                    member = False
                    for a in range(s1):
                        if choice[a] == q:
                            member = True
                    if member:
                        continue
                    lq = lo[q]
                    hq = hi[q]
                    for b in range(LANES):
                        v = S[s1, n - 1, q, b]
                        dp[b] += max(v * hq, v * lq)
                        dm[b] += max(-v * lq, -v * hq)
                        asum[b] += abs(v)
                # Normal c = Q e_n = H_0 ... H_{s1-1} e_n.
                for r in range(n):
                    for b in range(LANES):
                        c[r, b] = 1.0 if r == n - 1 else 0.0
                for kk in range(s1 - 1, -1, -1):
                    for b in range(LANES):
                        tmp[b] = 0.0
                    for r in range(kk, n):
                        for b in range(LANES):
                            tmp[b] += V[kk, r, b] * c[r, b]
                    for b in range(LANES):
                        tmp[b] *= beta[kk, b]
                    for r in range(kk, n):
                        for b in range(LANES):
                            c[r, b] -= tmp[b] * V[kk, r, b]
                if is_box:
                    for b in range(LANES):
                        hp[b] = 0.0
                        hm[b] = 0.0
                    for r in range(n):
                        cr = bc[r]
                        rr = br[r]
                        for b in range(LANES):
                            hp[b] += c[r, b] * cr
                            hm[b] += abs(c[r, b]) * rr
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
                        for r in range(n):
                            v = req[kv, r]
                            for b in range(LANES):
                                tmp[b] += c[r, b] * v
                        for b in range(LANES):
                            hp[b] = max(hp[b], tmp[b])
                            hm[b] = max(hm[b], -tmp[b])
                for b in range(LANES):
                    nf[b] = 0.0
                    nm[b] = 0.0
                for r in range(n):
                    if mom[r]:
                        for b in range(LANES):
                            nm[b] += c[r, b] * c[r, b]
                    else:
                        for b in range(LANES):
                            nf[b] += c[r, b] * c[r, b]
                for b in range(LANES):
                    if dead[s1, b]:
                        continue
                    tot = np.sqrt(nf[b] + nm[b])
                    if asum[b] > 1e-9 * tot * colmax[b]:
                        full[b] = True
                    sv = min(dp[b] - hp[b], dm[b] - hm[b])
                    ms[b] = min(ms[b], sv / np.sqrt(nf[b] + L * L * nm[b]))
                    mf[b] = min(mf[b], _ratio(sv, np.sqrt(nf[b]), tot))
                    mm[b] = min(mm[b], _ratio(sv, np.sqrt(nm[b]), tot))
                    tm[b] = min(tm[b], _ratio(sv, asum[b], tot * colmax[b]))
            for b in range(LANES):
                i = i0 + b
                if i >= N:
                    break
                if bad[b] or not full[b]:
                    out_reason[i] = SINGULAR
                    for q in range(4):
                        out_margins[i, q] = -np.inf
                    continue
                t1 = min(tm[b], half)
                out_reason[i] = OK if t1 >= -FEAS_TOL else TENSION
                out_margins[i, 0] = ms[b]
                out_margins[i, 1] = mf[b]
                out_margins[i, 2] = mm[b]
                out_margins[i, 3] = t1
