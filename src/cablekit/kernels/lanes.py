"""Lane-parallel twins of :mod:`cablekit.kernels.linalg` and of the wrench assembly.

The workspace kernels process :data:`LANES` poses at once with the pose index innermost
(structure of arrays, ``M[i, j, lane]``), so that every arithmetic loop runs over lanes and
is vectorised by LLVM; the factorisations are branch-free over lanes. Same algorithms as
the scalar versions (Householder QR of W^T, the explicit R^-1 of the singularity test), so
the two agree to round-off (the lane kernels allow fused multiply-adds).

:data:`LANES` = 64: every inner loop then runs 16 AVX2 operations, which amortises the
vectoriser's per-loop overhead (a Householder QR of 7 x 7 blocks takes 2.5 times longer per
pose with 16 or 32 lanes on the benchmark machine, although their blocks fit in L1).

How the loops are written was checked by timing variants in one process and reading the
machine code of the compiled kernels under ``perf``: a reduction over rows runs with the row
loop outside the lane loop (a lane loop around a row loop is not vectorised: the column
norms of :func:`build_wt`, written that way, took half of its time). A running minimum or
maximum over rows is written ``a[b] = np.fmin(a[b], v)`` (``np.fmax``; ``np.maximum`` where
NaN must propagate), not ``min(a[b], v)``: LLVM turns the select of the stored value into a
masked store (``vmaskmovpd``), four times slower per element on the benchmark machine (AMD
EPYC, Zen 3) than the compare and blend of ``np.fmin``, which gives the same value (the
accumulator is never NaN). Reading each reflector once for two wrench vertices
(``apply_q`` on two vectors at once) ran 4 % faster on cdsmg-b but compiled 1.6 s longer
(``bench_first_run.py``), and was left out.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .geometry import branch, length_floor, moment_arm
from .tolerances import SINGULAR_RCOND, ZERO_NORM_RTOL

__all__ = [
    "LANES",
    "FASTMATH",
    "PW_ROWS",
    "build_wt",
    "householder",
    "r_inverse",
    "apply_q",
    "ratio",
]

LANES = 64

FASTMATH = {"contract", "arcp", "nsz"}
"""IEEE infinities and NaNs are kept (no 'nnan'/'ninf'): infeasible margins are -inf and
overflow is detected; contraction (FMA) and reciprocals are allowed. The lane functions are
also compiled with ``error_model="numpy"``: a float division by zero gives inf (IEEE) instead
of a Python ZeroDivisionError check, whose branch would stop LLVM from vectorising the loop
(the callers test singular and non-finite lanes explicitly)."""

LANE_OK, LANE_SINGULAR, LANE_NON_FINITE = 0, 1, 2
"""Per-lane verdict of :func:`build_wt` and :func:`r_inverse`."""

PW_ROWS = 7
"""Rows of the per-lane scratch ``pw`` of :func:`build_wt`: the position (3), the length
floor, the degenerate and non-finite flags, the largest squared column norm."""


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def build_wt(P, i0, N, A, B, E, rows, extent, U, F, M, J, flag, colmax, pw):
    """``M[j, r, lane] = W[r, j]`` (W^T, m x n) for poses i0 .. i0 + LANES - 1.

    Lanes past N repeat pose N - 1. ``flag[lane]``: LANE_SINGULAR for a degenerate branch,
    LANE_NON_FINITE for a length that overflowed, else LANE_OK. ``colmax[lane]``: the
    largest column norm of W, computed only when ``colmax`` has LANES elements (pass an
    empty array where it is not needed). J (7, LANES) and pw (:data:`PW_ROWS`, LANES) are
    scratch. Geometry of :mod:`cablekit.kernels.geometry` (``B`` holds the rotated anchors
    R b_i). Over exit pulleys, ``U`` (N, m, 3) and ``F`` (N,) are the free directions and
    pose flags of :mod:`cablekit.kernels.routing` (computed before), or None for straight
    branches: Numba then prunes the routed branch before typing, so that a robot without
    exit pulleys compiles and runs the code it always did.
    """
    m = A.shape[0]
    n = rows.shape[0]
    want_colmax = colmax.shape[0] > 0
    # The squared column norm over the static model's rows, branch-free: a weight of one on
    # the kept rows of the Jacobian row [u, r x u, e], zero on the others.
    wt = np.zeros(7)
    for r in range(n):
        wt[rows[r]] = 1.0
    w0, w1, w2, w3, w4, w5, w6 = wt[0], wt[1], wt[2], wt[3], wt[4], wt[5], wt[6]
    for b in range(LANES):
        i = min(i0 + b, N - 1)
        pw[0, b] = P[i, 0]
        pw[1, b] = P[i, 1]
        pw[2, b] = P[i, 2]
        pw[3, b] = length_floor(P[i, 0], P[i, 1], P[i, 2], extent)
        pw[4, b] = 0.0  # a degenerate branch
        pw[5, b] = 0.0  # a length that is not finite
        pw[6, b] = 0.0  # the largest squared column norm
    if U is not None:
        for b in range(LANES):
            f = F[min(i0 + b, N - 1)]
            pw[4, b] = 1.0 if f == LANE_SINGULAR else 0.0
            pw[5, b] = 1.0 if f == LANE_NON_FINITE else 0.0
    for j in range(m):
        ax, ay, az = A[j, 0], A[j, 1], A[j, 2]
        bx, by, bz = B[j, 0], B[j, 1], B[j, 2]
        e = E[j]
        ee = w6 * e * e
        if U is not None:
            for b in range(LANES):
                i = min(i0 + b, N - 1)
                ux, uy, uz = U[i, j, 0], U[i, j, 1], U[i, j, 2]
                mx, my, mz = moment_arm(bx, by, bz, ux, uy, uz)
                J[0, b] = ux
                J[1, b] = uy
                J[2, b] = uz
                J[3, b] = mx
                J[4, b] = my
                J[5, b] = mz
                J[6, b] = e
        else:
            for b in range(LANES):
                ln, ux, uy, uz, deg = branch(
                    pw[0, b], pw[1, b], pw[2, b], bx, by, bz, ax, ay, az, pw[3, b]
                )
                mx, my, mz = moment_arm(bx, by, bz, ux, uy, uz)
                J[0, b] = ux
                J[1, b] = uy
                J[2, b] = uz
                J[3, b] = mx
                J[4, b] = my
                J[5, b] = mz
                J[6, b] = e
                pw[4, b] = np.fmax(pw[4, b], 1.0 if deg else 0.0)
                pw[5, b] = np.fmax(pw[5, b], 0.0 if ln < np.inf else 1.0)
        if want_colmax:
            for b in range(LANES):
                ux, uy, uz, mx, my, mz = J[0, b], J[1, b], J[2, b], J[3, b], J[4, b], J[5, b]
                cn = w0 * ux * ux + w1 * uy * uy + w2 * uz * uz
                cn += w3 * mx * mx + w4 * my * my + w5 * mz * mz + ee
                pw[6, b] = np.fmax(pw[6, b], cn)
        for r in range(n):
            rr = rows[r]
            for b in range(LANES):
                M[j, r, b] = -J[rr, b]
    for b in range(LANES):
        if pw[5, b] != 0.0:
            flag[b] = LANE_NON_FINITE
        elif pw[4, b] != 0.0:
            flag[b] = LANE_SINGULAR
        else:
            flag[b] = LANE_OK
    if want_colmax:
        for b in range(LANES):
            colmax[b] = np.sqrt(pw[6, b])


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def householder(M, nc, rdiag, beta, tmp):
    """In-place Householder QR of M[:, :nc, lane] (rows = M.shape[0]), as
    :func:`cablekit.kernels.linalg.qr_wt`: reflector ``v_k`` in ``M[k:, k]``, R's strict
    upper part in ``M[k, j > k]``, its diagonal in ``rdiag[k]``; ``beta[k]`` the scales.
    ``tmp`` (LANES,) is scratch."""
    nr = M.shape[0]
    for k in range(nc):
        for b in range(LANES):
            tmp[b] = 0.0
        for r in range(k, nr):
            for b in range(LANES):
                tmp[b] += M[r, k, b] * M[r, k, b]
        for b in range(LANES):
            s = tmp[b]
            x0 = M[k, k, b]
            nv = np.sqrt(s)
            alpha = -nv if x0 >= 0.0 else nv
            v0 = x0 - alpha
            vv = s - x0 * x0 + v0 * v0
            M[k, k, b] = v0
            beta[k, b] = 2.0 / vv if vv > 0.0 else 0.0
            rdiag[k, b] = alpha
        for q in range(k + 1, nc):
            for b in range(LANES):
                tmp[b] = 0.0
            for r in range(k, nr):
                for b in range(LANES):
                    tmp[b] += M[r, k, b] * M[r, q, b]
            # The scale beta_k taken with the first row's update (a loop of its own was
            # compiled to scalar code).
            for b in range(LANES):
                f = tmp[b] * beta[k, b]
                tmp[b] = f
                M[k, q, b] -= f * M[k, k, b]
            for r in range(k + 1, nr):
                for b in range(LANES):
                    M[r, q, b] -= tmp[b] * M[r, k, b]


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def r_inverse(M, rdiag, n, Rinv, dinv, flag, acc, nr, ni):
    """R^-1 into Rinv (n, n, lane) and the singularity test of
    :mod:`cablekit.kernels.tolerances` (``1 / (|R|_1 |R^-1|_1) < SINGULAR_RCOND``): sets
    ``flag[lane]`` to LANE_SINGULAR where it holds, LANE_NON_FINITE where R is not finite
    (flags already set are kept). ``dinv`` (n, LANES) receives ``1 / diag(R)``; ``acc``,
    ``nr``, ``ni`` (LANES,) are scratch."""
    for b in range(LANES):
        nr[b] = 0.0
        ni[b] = 0.0
    for j in range(n):
        for b in range(LANES):
            d = rdiag[j, b]
            acc[b] = abs(d)
            # A zero diagonal makes R^-1 infinite: the NaN or inf norm below marks it.
            dinv[j, b] = 1.0 / d
            Rinv[j, j, b] = 1.0 / d
        for i in range(j):
            for b in range(LANES):
                acc[b] += abs(M[i, j, b])
        for b in range(LANES):
            # max that propagates NaN (a NaN norm must end up singular, not be dropped)
            nr[b] = np.maximum(nr[b], acc[b])
    for j in range(n):
        for i in range(j - 1, -1, -1):
            for b in range(LANES):
                acc[b] = 0.0
            for k in range(i + 1, j):
                for b in range(LANES):
                    acc[b] += M[i, k, b] * Rinv[k, j, b]
            # The last term (k = j, with R^-1[j, j] = dinv[j]) and the scale in one loop.
            for b in range(LANES):
                Rinv[i, j, b] = -(acc[b] + M[i, j, b] * dinv[j, b]) * dinv[i, b]
        for b in range(LANES):
            acc[b] = 0.0
        for i in range(j + 1):
            for b in range(LANES):
                acc[b] += abs(Rinv[i, j, b])
        for b in range(LANES):
            ni[b] = np.maximum(ni[b], acc[b])
    for b in range(LANES):
        c = nr[b] * ni[b]
        if flag[b] == LANE_OK:
            if not nr[b] < np.inf:
                flag[b] = LANE_NON_FINITE
            elif not c < np.inf or c == 0.0 or 1.0 / c < SINGULAR_RCOND:
                flag[b] = LANE_SINGULAR


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def apply_q(M, beta, nc, x, tmp):
    """``x <- Q x`` (x[r, lane], r < M.shape[0]) with Q = H_0 ... H_{nc-1} from
    :func:`householder`."""
    nr = M.shape[0]
    for k in range(nc - 1, -1, -1):
        for b in range(LANES):
            tmp[b] = 0.0
        for r in range(k, nr):
            for b in range(LANES):
                tmp[b] += M[r, k, b] * x[r, b]
        for b in range(LANES):
            f = tmp[b] * beta[k, b]
            tmp[b] = f
            x[k, b] -= f * M[k, k, b]
        for r in range(k + 1, nr):
            for b in range(LANES):
                x[r, b] -= tmp[b] * M[r, k, b]


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline="always")
def ratio(s, d, total):
    """s / d, or +-inf (the sign of s) where d is zero relative to ``total``; branch-free
    (selects), so that loops over lanes stay vectorised."""
    inf = np.inf if s >= 0.0 else -np.inf
    return s / d if d > ZERO_NORM_RTOL * total else inf
