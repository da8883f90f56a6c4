"""Tension-distribution kernel of :func:`cablekit.solve_tensions`, parallel over poses.

Per pose: the wrench matrix from the core geometry (:func:`~.geometry.wrench_matrix_at`),
the external wrench ``we[s] + gamma[s] * gvec``, then :func:`~.solve.solve_one` and
:func:`~.solve.finish_pose` (methods, singularity test and verdicts are documented there).
The NumPy reference is :func:`cablekit.statics.solve_tensions` with ``backend='numpy'``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .geometry import BRANCH_DEGENERATE, BRANCH_NON_FINITE, wrench_matrix_at
from .solve import finish_pose, iwork_size, reset_state, solve_one, work_size
from .status import Status

SINGULAR = int(Status.SINGULAR)
NON_FINITE = int(Status.NON_FINITE)


@njit(cache=True, parallel=True)
def tensions_kernel(
    p,
    R,
    use_rotation,
    anchors,
    exits,
    loop_term,
    extent,
    rows,
    we,
    gamma,
    gvec,
    lo,
    hi,
    method,
    chunk,
    G,
    torque_limit,
    tau_out,
    status_out,
    residual_out,
    margin_out,
    torque_out,
):
    """Tensions for poses p (N, 3) [rotations R (N, 3, 3)] and external wrenches
    ``we[s] + gamma[s] * gvec`` (we (N, n) or (1, n), gamma (N,) or (1,), gvec (n,): the
    pulley load's direction, so that a batch of pulley loads needs no (N, n) array).

    Outputs (preallocated): tau_out (N, m); status_out (N,) int8 (:class:`Status`);
    residual_out (N,) ``|W tau + w_e|``; margin_out (N,) the smallest distance of a tension
    to its limits (-inf when singular); torque_out (N, k) ``G tau``.
    """
    N = p.shape[0]
    m = anchors.shape[0]
    n = rows.shape[0]
    k = G.shape[0]
    nchunks = (N + chunk - 1) // chunk
    for c in prange(nchunks):
        W = np.empty((n, m))
        J = np.empty(7)
        wv = np.empty(n)
        tau = np.empty(m)
        torque = np.empty(k)
        work = np.empty(work_size(n, m))
        iwork = np.empty(iwork_size(n, m), dtype=np.int64)
        reset_state(iwork, n, m)
        for s in range(c * chunk, min(N, (c + 1) * chunk)):
            flag = wrench_matrix_at(
                p, R, use_rotation, anchors, exits, loop_term, rows, extent, s, W, J
            )
            iw = s if we.shape[0] > 1 else 0
            gs = gamma[s] if gamma.shape[0] > 1 else gamma[0]
            for r in range(n):
                wv[r] = we[iw, r] + gs * gvec[r]
            if flag == BRANCH_NON_FINITE:
                st = NON_FINITE
            elif flag == BRANCH_DEGENERATE:
                st = SINGULAR
            else:
                st = solve_one(W, wv, lo, hi, method, tau, work, iwork)
            st, res, marg = finish_pose(W, wv, tau, lo, hi, G, torque_limit, st, torque)
            for i in range(m):
                tau_out[s, i] = tau[i]
            for q in range(k):
                torque_out[s, q] = torque[q]
            status_out[s] = st
            residual_out[s] = res
            margin_out[s] = marg
