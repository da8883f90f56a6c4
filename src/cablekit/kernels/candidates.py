"""Minimum-norm tensions within limits by enumerating candidate active sets (exact).

``min |tau|^2`` subject to ``W tau = -w`` and ``lo <= tau <= hi`` is strictly convex, so
its KKT point is the unique optimum. The optimum fixes at most ``r = m - n`` tensions at a
limit: the kernel tries the candidate active sets in order of size (:func:`qp_candidates`)
and returns the first that satisfies every KKT condition (primal feasibility and multiplier
signs). Exponential in the redundancy: robots with more than :data:`MAX_CANDIDATES` sets go
to the NumPy reference instead (:func:`cablekit.statics.solve_tensions`).
"""

from __future__ import annotations

from itertools import combinations, product

import numpy as np
from numba import njit

from .linalg import lu_factor, lu_solve
from .status import Status
from .tolerances import GRAM_PIVOT_RTOL, GRAM_RESIDUAL_RTOL, KKT_RTOL

__all__ = ["MAX_CANDIDATES", "qp_candidates", "gram_solve", "candidate_qp"]

OK = int(Status.OK)
INFEASIBLE = int(Status.INFEASIBLE)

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
def gram_solve(W, n, m, free, rhs, G, piv, lam):
    """lam = (W_F W_F^T)^-1 rhs over the free columns (``free[i] != 0``); False when W_F is
    numerically rank-deficient (:data:`GRAM_PIVOT_RTOL`, :data:`GRAM_RESIDUAL_RTOL`)."""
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
    if not lu_factor(G, n, piv):
        return False
    for a in range(n):
        if abs(G[a, a]) <= GRAM_PIVOT_RTOL * big:
            return False
    for a in range(n):
        lam[a] = rhs[a]
    lu_solve(G, n, piv, lam)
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
        if abs(acc) > GRAM_RESIDUAL_RTOL * scale:
            return False
    return True


@njit(cache=True)
def candidate_qp(W, w, lo, hi, cand, state, tau, best, free, rhs, G, piv, lam):
    """Minimum-norm tensions within limits for one pose; returns OK or INFEASIBLE.

    ``state[0]`` is the candidate accepted at the previous pose (-1 before the first):
    neighbouring poses of a batch (grids, trajectories) mostly share their active set, so
    it is tried first. Exactness is kept: a candidate is accepted only if it satisfies every
    KKT condition. When none does, ``tau`` is the least-norm equilibrium (candidate 0).
    ``best``, ``rhs``, ``lam`` are (m,), (n,), (n,) scratch; ``free`` (m,) int; G (n, n).
    """
    n, m = W.shape
    last = state[0]
    st = INFEASIBLE
    for i in range(m):
        best[i] = 0.0
    ncand = cand.shape[0]
    for step in range(ncand + 1):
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
            free[i] = 1 if cand[q, i] == 0 else 0
            nfree += free[i]
        if nfree < n:
            continue
        for a in range(n):
            acc = w[a]
            for i in range(m):
                if cand[q, i] < 0:
                    acc += W[a, i] * lo[i]
                elif cand[q, i] > 0:
                    acc += W[a, i] * hi[i]
            rhs[a] = acc
        if not gram_solve(W, n, m, free, rhs, G, piv, lam):
            continue
        ok = True
        for i in range(m):
            g = 0.0
            for a in range(n):
                g += W[a, i] * lam[a]
            if cand[q, i] == 0:
                t = -g
                if t < lo[i] - KKT_RTOL * (1.0 + abs(lo[i])) or t > hi[i] + KKT_RTOL * (
                    1.0 + abs(hi[i])
                ):
                    ok = False
            elif cand[q, i] < 0:
                t = lo[i]
                if lo[i] + g < -KKT_RTOL * (1.0 + abs(g)):
                    ok = False
            else:
                t = hi[i]
                if -(hi[i] + g) < -KKT_RTOL * (1.0 + abs(g)):
                    ok = False
            tau[i] = t
            if q == 0:
                best[i] = t  # the least-norm equilibrium, kept if infeasible
        if ok:
            st = OK
            state[0] = q
            break
    if st == INFEASIBLE:
        for i in range(m):
            tau[i] = best[i]
    else:
        # Clip round-off outside the limits of an optimal solution.
        for i in range(m):
            tau[i] = min(max(tau[i], lo[i]), hi[i])
    return st
