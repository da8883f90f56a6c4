"""Compiled kernels (Numba): wrench feasibility and margins over a chunk of positions.

Both kernels build ``W^T`` for a block of :data:`~cablekit.kernels.lanes.LANES` positions with
the core geometry (:func:`cablekit.kernels.lanes.build_wt`), factor it ``W^T = Q R``
(Householder) and apply the singularity test of :mod:`cablekit.kernels.tolerances` (the one
of :func:`cablekit.solve_tensions`): a degenerate branch or ``rcond(R) < SINGULAR_RCOND``
makes the pose singular. Lanes are processed with the pose index innermost, so that every
arithmetic loop is vectorised (:mod:`cablekit.kernels.lanes` says how the loops are written
for that). The kernels are sequential and release the GIL (``nogil``): the caller
(:func:`cablekit.workspace.backends.evaluate_positions`) runs slices of whole lane blocks on
threads (:func:`cablekit.kernels.batch.run_threads`), which compiles in half the time of
``parallel=True`` and runs as fast.

- square W (the vertex test, :func:`square_kernel`): ``W^-1 = Q R^-T``; tensions
  ``tau^(k) = W^-1 w^(k)`` for every required wrench (with the explicit inverse when the
  margins are wanted: its rows are the facet normals);
- redundant W (hyperplane shifting, :func:`~cablekit.workspace.facets.hyperplane_kernel`,
  with its certificate of feasibility for the mask alone).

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
    LANE_OK,
    LANE_SINGULAR,
    LANES,
    PW_ROWS,
    apply_q,
    build_wt,
    householder,
    r_inverse,
    ratio,
)
from ..kernels.solve import bound_tol
from ..kernels.status import Status
from ..kernels.tolerances import BOUND_ATOL, BOUND_RTOL
from .facets import CERT_RTOL, hyperplane_kernel

__all__ = ["REASONS", "LANES", "CERT_RTOL", "square_kernel", "hyperplane_kernel", "complements"]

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
    tension; -inf where the pose is singular or not finite); with ``want_margins`` False
    only the tension margin (column 3) is written.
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
    # Scratch for one lane block, allocated once per call (the caller's threads each run
    # their own call).
    M = np.empty((n, n, LANES))
    J = np.empty((7, LANES))
    pw = np.empty((PW_ROWS, LANES))
    rdiag = np.empty((n, LANES))
    beta = np.empty((n, LANES))
    dinv = np.empty((n, LANES))
    Rinv = np.empty((n, n, LANES))
    x = np.empty((n, LANES))
    Xt = np.empty((n if want_margins else 0, n, LANES))  # W^-1 by columns: Xt[c] = W^-1 e_c
    smin = np.empty((n, LANES))
    flag = np.empty(LANES, dtype=np.int8)
    nocol = np.empty(0)
    # Flags as numbers, updated without branches (vectorised): the worst torque excess,
    # and a finiteness probe (x * 0 is NaN exactly when x is inf or NaN).
    lv = np.empty((12, LANES))
    torque_bad, fin, tmp, acc, nr, ni, ms, mf, mm, nf, nm, tm = (
        lv[0],
        lv[1],
        lv[2],
        lv[3],
        lv[4],
        lv[5],
        lv[6],
        lv[7],
        lv[8],
        lv[9],
        lv[10],
        lv[11],
    )
    for lb in range(nlane):
        i0 = lb * LANES
        build_wt(P, i0, N, A, B, E, rows, extent, U, F, M, J, flag, nocol, pw)
        householder(M, n, rdiag, beta, tmp)
        r_inverse(M, rdiag, n, Rinv, dinv, flag, acc, nr, ni)
        for b in range(LANES):
            torque_bad[b] = -np.inf
            fin[b] = 0.0
            tm[b] = half
        if want_margins:
            for r in range(n):
                for b in range(LANES):
                    smin[r, b] = np.inf
        if want_margins:
            # W^-1 = Q R^-T: column c is Q times row c of R^-1.
            for c in range(n):
                xc = Xt[c]
                for r in range(n):
                    if r >= c:
                        for b in range(LANES):
                            xc[r, b] = Rinv[c, r, b]
                    else:
                        for b in range(LANES):
                            xc[r, b] = 0.0
                apply_q(M, beta, n, xc, tmp)
        for k in range(K):
            if want_margins:
                for j in range(n):
                    for b in range(LANES):
                        x[j, b] = 0.0
                    for c in range(n):
                        v = req[k, c]
                        xc = Xt[c]
                        for b in range(LANES):
                            x[j, b] += xc[j, b] * v
            else:
                # tau = Q (R^-T w): forward part with the explicit R^-1.
                for i in range(n):
                    for b in range(LANES):
                        x[i, b] = 0.0
                    for c in range(i + 1):
                        v = req[k, c]
                        for b in range(LANES):
                            x[i, b] += Rinv[c, i, b] * v
                apply_q(M, beta, n, x, tmp)
            for j in range(n):
                lj = lo[j]
                hj = hi[j]
                if want_margins:
                    # each facet's own margin (its row of W^-1 gives its norms)
                    for b in range(LANES):
                        xv = x[j, b]
                        fin[b] += xv * 0.0
                        smin[j, b] = np.fmin(smin[j, b], min(xv - lj, hj - xv))
                else:
                    for b in range(LANES):
                        xv = x[j, b]
                        fin[b] += xv * 0.0
                        tm[b] = np.fmin(tm[b], min(xv - lj, hj - xv))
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
                        torque_bad[b] = np.fmax(torque_bad[b], abs(tmp[b]) - lim)
        if want_margins:
            for j in range(n):
                for b in range(LANES):
                    tm[b] = np.fmin(tm[b], smin[j, b])
            for b in range(LANES):
                ms[b] = np.inf
                mf[b] = np.inf
                mm[b] = np.inf
            for j in range(n):
                for b in range(LANES):
                    nf[b] = 0.0
                    nm[b] = 0.0
                for c in range(n):
                    xc = Xt[c]
                    if mom[c]:
                        for b in range(LANES):
                            nm[b] += xc[j, b] * xc[j, b]
                    else:
                        for b in range(LANES):
                            nf[b] += xc[j, b] * xc[j, b]
                for b in range(LANES):
                    sj = smin[j, b]
                    tot = np.sqrt(nf[b] + nm[b])
                    ms[b] = np.fmin(ms[b], sj / np.sqrt(nf[b] + L * L * nm[b]))
                    mf[b] = np.fmin(mf[b], ratio(sj, np.sqrt(nf[b]), tot))
                    mm[b] = np.fmin(mm[b], ratio(sj, np.sqrt(nm[b]), tot))
        # Verdicts by selects (no branches, so that the loop is vectorised): a flagged or
        # non-finite lane is out with margins -inf, else the tension and torque tests.
        for b in range(min(LANES, N - i0)):
            i = i0 + b
            fl = flag[b]
            bad = fl != LANE_OK or fin[b] != 0.0
            st = SINGULAR if fl == LANE_SINGULAR else NON_FINITE
            st = (
                st if bad else (TENSION if tm[b] < -btol else TORQUE if torque_bad[b] > 0.0 else OK)
            )
            out_reason[i] = st
            out_margins[i, 3] = -np.inf if bad else tm[b]
            if want_margins:
                out_margins[i, 0] = -np.inf if bad else ms[b]
                out_margins[i, 1] = -np.inf if bad else mf[b]
                out_margins[i, 2] = -np.inf if bad else mm[b]
