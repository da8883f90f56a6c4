"""Tension-distribution kernels, parallel over poses.

Per pose the kernel builds the wrench matrix ``W = -J^T`` on the rows of the static model
and solves ``W tau + w_e = 0`` by one of three methods:

- ``exact`` (square W): ``tau = -W^-1 w_e``;
- ``closed-form``: the improved closed-form method of Pott, Bruckmann and Mikelsons (2009):
  ``tau = tau_m - W^+ (w_e + W tau_m)`` with ``tau_m`` the mid-range tensions; while a
  tension is out of its limits and redundancy is left, the most violated one is fixed at
  its limit and the rest are recomputed;
- ``qp``: the minimum-norm tensions within the limits, ``min |tau|^2`` subject to
  ``W tau = -w_e`` and ``lo <= tau <= hi``, solved exactly: the optimum fixes at most
  ``r = m - n`` tensions at a limit, so the kernel tries the candidate active sets in order
  of size (``qp_candidates``) and returns the first that satisfies every KKT condition
  (primal feasibility and multiplier signs), which is the unique optimum of this strictly
  convex problem.

Singularity: a pose is singular when a branch has zero length or when the reciprocal
condition number of W is below the tolerance: the 1-norm condition of W itself when square,
of the R factor of ``W^T = Q R`` when redundant (never ``W W^T``, whose condition number is
the square), with ``|A^-1|_1`` estimated by Hager's method. The NumPy reference is
:func:`cablekit.statics.solve_tensions` with ``backend='numpy'``.
"""

from __future__ import annotations

from itertools import combinations, product

import numpy as np
from numba import njit, prange

from .geometry import rotated_anchor

STATUS_CODES = ("ok", "out-of-bounds", "singular", "infeasible")
OK, OUT_OF_BOUNDS, SINGULAR, INFEASIBLE = range(4)
METHOD_CODES = {"exact": 0, "closed-form": 1, "qp": 2}

MAX_CANDIDATES = 20000
"""Largest number of QP active sets the exact kernel enumerates (m = 12, r = 3: 2,325)."""


def qp_candidates(m: int, r: int) -> np.ndarray | None:
    """Candidate active sets for the exact QP, smallest first.

    Each row has m entries: 0 free, -1 at the lower limit, +1 at the upper limit, with at
    most r fixed entries; row 0 is the empty set (the least-norm equilibrium). None when
    there are more than :data:`MAX_CANDIDATES`.
    """
    rows = []
    for k in range(0, max(r, 0) + 1):
        size_k = []
        for idx in combinations(range(m), k):
            for signs in product((-1, 1), repeat=k):
                row = np.zeros(m, dtype=np.int8)
                row[list(idx)] = signs
                size_k.append(row)
                if len(rows) + len(size_k) > MAX_CANDIDATES:
                    return None
        # Minimum-norm tensions sit at their lower limits far more often than at their
        # upper ones: try those sets first (the order does not change the answer).
        size_k.sort(key=lambda row: int(np.count_nonzero(row > 0)))
        rows.extend(size_k)
    return np.array(rows, dtype=np.int8).reshape(-1, m)


@njit(cache=True)
def _lu_factor(A, n, piv):
    """In-place LU with partial pivoting of A[:n, :n]; False if a pivot is exactly zero."""
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                p = i
        piv[k] = p
        if big == 0.0:
            return False
        if p != k:
            for j in range(n):
                t = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = t
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            f = A[i, k] * inv
            A[i, k] = f
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
    return True


@njit(cache=True)
def _lu_solve(A, n, piv, b):
    """Solve with the factors of :func:`_lu_factor`, overwriting b[:n]."""
    for k in range(n):
        p = piv[k]
        if p != k:
            t = b[k]
            b[k] = b[p]
            b[p] = t
    for i in range(n):
        acc = b[i]
        for j in range(i):
            acc -= A[i, j] * b[j]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= A[i, j] * b[j]
        b[i] = acc / A[i, i]


@njit(cache=True)
def _norm1(A, n):
    best = 0.0
    for j in range(n):
        s = 0.0
        for i in range(n):
            s += abs(A[i, j])
        if s > best:
            best = s
    return best


@njit(cache=True)
def _lu_solve_transpose(A, n, piv, b):
    """Solve ``M^T x = b`` with the factors of M from :func:`_lu_factor`, overwriting b."""
    # M = P^T L U  =>  M^T = U^T L^T P: solve U^T c = b, L^T d = c, x = P^T d.
    for i in range(n):
        acc = b[i]
        for j in range(i):
            acc -= A[j, i] * b[j]
        b[i] = acc / A[i, i]
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= A[j, i] * b[j]
        b[i] = acc
    for k in range(n - 1, -1, -1):
        p = piv[k]
        if p != k:
            t = b[k]
            b[k] = b[p]
            b[p] = t


@njit(cache=True)
def _rcond1(A, n, LU, piv, col, xv, zv):
    """Reciprocal 1-norm condition number of A[:n, :n] (0 when singular); LU keeps the
    factors for later solves; col, xv, zv are work vectors of length n.

    ``|A^-1|_1`` is estimated by Hager's method (Hager 1984; Higham 1988, as LAPACK's
    xGECON does): a lower bound that is almost always within a factor 3 of the true value,
    at the price of a few solves instead of an explicit inverse.
    """
    for i in range(n):
        for j in range(n):
            LU[i, j] = A[i, j]
    if not _lu_factor(LU, n, piv):
        return 0.0
    na = _norm1(A, n)
    if na == 0.0:
        return 0.0
    for i in range(n):
        xv[i] = 1.0 / n
        col[i] = xv[i]
    _lu_solve(LU, n, piv, col)
    est = 0.0
    for i in range(n):
        est += abs(col[i])
    for _ in range(5):
        for i in range(n):
            zv[i] = 1.0 if col[i] >= 0.0 else -1.0
        _lu_solve_transpose(LU, n, piv, zv)
        j = 0
        big = abs(zv[0])
        ztx = 0.0
        for i in range(n):
            ztx += zv[i] * xv[i]
            if abs(zv[i]) > big:
                big = abs(zv[i])
                j = i
        if big <= ztx:
            break
        for i in range(n):
            xv[i] = 0.0
            col[i] = 0.0
        xv[j] = 1.0
        col[j] = 1.0
        _lu_solve(LU, n, piv, col)
        new = 0.0
        for i in range(n):
            new += abs(col[i])
        if not new > est:
            break
        est = new
    if not np.isfinite(est) or est == 0.0:
        return 0.0
    return 1.0 / (na * est)


@njit(cache=True)
def _r_factor(W, n, m, QA, Rm):
    """R (n, n) of the Householder QR of W^T (m, n): W^T = Q [R; 0]. cond(W) = cond(R)."""
    for i in range(m):
        for j in range(n):
            QA[i, j] = W[j, i]
    for k in range(n):
        s = 0.0
        for i in range(k, m):
            s += QA[i, k] * QA[i, k]
        nrm = np.sqrt(s)
        if nrm == 0.0:
            continue
        alpha = -nrm if QA[k, k] >= 0.0 else nrm
        v0 = QA[k, k] - alpha
        vv = s - QA[k, k] * QA[k, k] + v0 * v0
        QA[k, k] = v0
        if vv > 0.0:
            for j in range(k + 1, n):
                dot = 0.0
                for i in range(k, m):
                    dot += QA[i, k] * QA[i, j]
                f = 2.0 * dot / vv
                for i in range(k, m):
                    QA[i, j] -= f * QA[i, k]
        QA[k, k] = alpha
    for i in range(n):
        for j in range(n):
            Rm[i, j] = QA[i, j] if j >= i else 0.0


@njit(cache=True)
def _gram_solve(W, n, m, free, rhs, G, piv, lam):
    """lam = (W_F W_F^T)^-1 rhs over the free columns; False when singular."""
    for a in range(n):
        for b in range(a, n):
            acc = 0.0
            for i in range(m):
                if free[i]:
                    acc += W[a, i] * W[b, i]
            G[a, b] = acc
            G[b, a] = acc
    big = 0.0
    for a in range(n):
        if G[a, a] > big:
            big = G[a, a]
    if not _lu_factor(G, n, piv):
        return False
    for a in range(n):
        # A pivot this small relative to the Gram matrix means W_F is rank-deficient.
        if abs(G[a, a]) <= 1e-15 * big:
            return False
    for a in range(n):
        lam[a] = rhs[a]
    _lu_solve(G, n, piv, lam)
    # LU is backward stable, so on a (numerically) rank-deficient W_F the solve still
    # "succeeds" with a huge lam; the residual of the normal equations exposes it
    # (it grows like eps cond(G) |rhs|).
    scale = 1.0
    for a in range(n):
        scale = max(scale, abs(rhs[a]))
    for a in range(n):
        acc = -rhs[a]
        for b in range(n):
            g = 0.0
            for i in range(m):
                if free[i]:
                    g += W[a, i] * W[b, i]
            acc += g * lam[b]
        if abs(acc) > 1e-7 * scale:
            return False
    return True


@njit(cache=True, parallel=True)
def tensions_kernel(
    p,
    R,
    use_rotation,
    anchors,
    exits,
    eloop,
    rows,
    we,
    gamma,
    gvec,
    lo,
    hi,
    method,
    cand,
    rcond_tol,
    min_length,
    chunk,
    branch_of_drum,
    drum_radius,
    drum_from_motor,
    torque_limit,
    tau_out,
    status_out,
    residual_out,
    margin_out,
    torque_out,
    feasible_out,
):
    """Tensions for poses p (N, 3) [rotations R (N, 3, 3)] and external wrenches
    ``we[s] + gamma[s] * gvec`` (we (N, n) or (1, n), gamma (N,) or (1,), gvec (n,): the
    pulley load's direction, so that a batch of pulley loads needs no (N, n) array).

    Outputs (preallocated): tau_out (N, m); status_out (N,) int8 (see STATUS_CODES);
    residual_out (N,) = |W tau + w_e|; margin_out (N,) the smallest distance of a tension
    to its limits (-inf when singular); torque_out (N, k) = T^T (r_w tau);
    feasible_out (N,) bool.
    """
    N = p.shape[0]
    m = anchors.shape[0]
    n = rows.shape[0]
    d = branch_of_drum.shape[0]
    k = drum_from_motor.shape[1]
    nchunks = (N + chunk - 1) // chunk
    for c in prange(nchunks):
        W = np.empty((n, m))
        J = np.empty(7)
        A = np.empty((n, n))
        LU = np.empty((n, n))
        piv = np.empty(n, dtype=np.int64)
        col = np.empty(n)
        xv = np.empty(n)
        zv = np.empty(n)
        lam = np.empty(n)
        rhs = np.empty(n)
        wv = np.empty(n)
        tau = np.empty(m)
        best = np.empty(m)
        free = np.empty(m, dtype=np.bool_)
        QA = np.empty((m, n))
        Rm = np.empty((n, n))
        last = -1  # active set of the previous pose of this chunk (QP warm start)
        start = c * chunk
        stop = min(N, start + chunk)
        for s in range(start, stop):
            bad = False
            for i in range(m):
                rx, ry, rz = rotated_anchor(R, use_rotation, anchors, s, i)
                vx = p[s, 0] + rx - exits[i, 0]
                vy = p[s, 1] + ry - exits[i, 1]
                vz = p[s, 2] + rz - exits[i, 2]
                ln = np.sqrt(vx * vx + vy * vy + vz * vz)
                if ln < min_length:
                    bad = True
                    ux = 0.0
                    uy = 0.0
                    uz = 0.0
                else:
                    ux = vx / ln
                    uy = vy / ln
                    uz = vz / ln
                J[0] = ux
                J[1] = uy
                J[2] = uz
                J[3] = ry * uz - rz * uy
                J[4] = rz * ux - rx * uz
                J[5] = rx * uy - ry * ux
                J[6] = eloop[i]
                for r in range(n):
                    W[r, i] = -J[rows[r]]
            iw = s if we.shape[0] > 1 else 0
            gs = gamma[s] if gamma.shape[0] > 1 else gamma[0]
            wnorm = 0.0
            for r in range(n):
                wv[r] = we[iw, r] + gs * gvec[r]
                wnorm += wv[r] * wv[r]
            wnorm = np.sqrt(wnorm)
            # ---------------------------------------------------------- singularity
            if n == m:
                # Square W: its own LU (kept in LU for the solve below).
                rc = _rcond1(W, n, LU, piv, col, xv, zv)
            else:
                # cond(W) = cond(R) with W^T = Q R: no squaring of the condition number.
                _r_factor(W, n, m, QA, Rm)
                rc = _rcond1(Rm, n, LU, piv, col, xv, zv)
            if bad or rc < rcond_tol:
                for i in range(m):
                    tau_out[s, i] = 0.0
                status_out[s] = SINGULAR
                residual_out[s] = wnorm
                margin_out[s] = -np.inf
                for q in range(k):
                    torque_out[s, q] = 0.0
                feasible_out[s] = False
                continue
            st = OK
            if method == 0:
                # Square W: LU holds the factors of W from the condition estimate.
                for a in range(n):
                    col[a] = wv[a]
                _lu_solve(LU, n, piv, col)
                for i in range(m):
                    tau[i] = -col[i]
                for i in range(m):
                    if tau[i] < lo[i] - 1e-9 or tau[i] > hi[i] + 1e-9:
                        st = OUT_OF_BOUNDS
            elif method == 1:
                for i in range(m):
                    free[i] = True
                    tau[i] = 0.5 * (lo[i] + hi[i])
                    best[i] = tau[i]
                for a in range(n):
                    col[a] = wv[a]  # w_e plus the fixed tensions' contribution
                nfree = m
                while True:
                    for a in range(n):
                        acc = col[a]
                        for i in range(m):
                            if free[i]:
                                acc += W[a, i] * 0.5 * (lo[i] + hi[i])
                        rhs[a] = acc
                    if not _gram_solve(W, n, m, free, rhs, A, piv, lam):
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
                    worst = 1e-9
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
                    free[wi] = False
                    nfree -= 1
                    for a in range(n):
                        col[a] += W[a, wi] * bound
                    for i in range(m):
                        best[i] = tau[i]
                    tau[wi] = bound
            else:
                st = INFEASIBLE
                for i in range(m):
                    best[i] = 0.0
                ncand = cand.shape[0]
                for step in range(ncand + 1):
                    # Try the previous pose's active set first: neighbouring poses of a
                    # batch (grids, trajectories) mostly share it. Exactness is kept: a
                    # candidate is accepted only if it satisfies every KKT condition.
                    if step == 0:
                        if last <= 0:
                            continue
                        q = last
                    else:
                        q = step - 1
                        if q == last and last > 0:
                            continue
                    nfree = 0
                    for i in range(m):
                        free[i] = cand[q, i] == 0
                        if free[i]:
                            nfree += 1
                    if nfree < n:
                        continue
                    for a in range(n):
                        acc = wv[a]
                        for i in range(m):
                            if cand[q, i] < 0:
                                acc += W[a, i] * lo[i]
                            elif cand[q, i] > 0:
                                acc += W[a, i] * hi[i]
                        rhs[a] = acc
                    if not _gram_solve(W, n, m, free, rhs, A, piv, lam):
                        continue
                    ok = True
                    for i in range(m):
                        g = 0.0
                        for a in range(n):
                            g += W[a, i] * lam[a]
                        if cand[q, i] == 0:
                            t = -g
                            if t < lo[i] - 1e-9 * (1.0 + abs(lo[i])) or t > hi[i] + 1e-9 * (
                                1.0 + abs(hi[i])
                            ):
                                ok = False
                        elif cand[q, i] < 0:
                            t = lo[i]
                            if lo[i] + g < -1e-9 * (1.0 + abs(g)):
                                ok = False
                        else:
                            t = hi[i]
                            if -(hi[i] + g) < -1e-9 * (1.0 + abs(g)):
                                ok = False
                        tau[i] = t
                        if q == 0:
                            best[i] = t  # the least-norm equilibrium, kept if infeasible
                    if ok:
                        st = OK
                        last = q
                        break
                if st == INFEASIBLE:
                    for i in range(m):
                        tau[i] = best[i]
                else:
                    # Clip round-off outside the limits of an optimal solution.
                    for i in range(m):
                        tau[i] = min(max(tau[i], lo[i]), hi[i])
            res = 0.0
            for a in range(n):
                acc = wv[a]
                for i in range(m):
                    acc += W[a, i] * tau[i]
                res += acc * acc
            marg = np.inf
            for i in range(m):
                tau_out[s, i] = tau[i]
                marg = min(marg, tau[i] - lo[i], hi[i] - tau[i])
            for q in range(k):
                acc = 0.0
                for j in range(d):
                    acc += drum_from_motor[j, q] * drum_radius[j] * tau[branch_of_drum[j]]
                torque_out[s, q] = acc
                if st == OK and abs(acc) > torque_limit[q] + 1e-9:
                    st = OUT_OF_BOUNDS
            wmax = 0.0
            for a in range(n):
                wmax = max(wmax, abs(wv[a]))
            status_out[s] = st
            residual_out[s] = np.sqrt(res)
            margin_out[s] = marg
            feasible_out[s] = st == OK and np.sqrt(res) <= 1e-6 * (1.0 + wmax)
