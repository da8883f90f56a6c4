"""Tension-distribution kernels of :func:`cablekit.solve_tensions`, over blocks of poses.

Per pose: the wrench matrix from the core geometry (:func:`~.geometry.wrench_matrix_at`)
and the external wrench ``we[s] + gamma[s] * gvec`` (:func:`wrench_batch`), then the
method's batch solve (:func:`cablekit.kernels.batch.solve_batch`: methods, singularity test
and verdicts are documented in :mod:`cablekit.kernels.solve`). Blocks of poses run on
threads. The NumPy reference is :func:`cablekit.statics.solve_tensions` with
``backend='numpy'``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .batch import SOLVE, run_threads, solve_batch
from .geometry import BRANCH_DEGENERATE, BRANCH_NON_FINITE, wrench_matrix_at
from .routing import routed_wrench_batch
from .status import Status

SINGULAR = int(Status.SINGULAR)
NON_FINITE = int(Status.NON_FINITE)

BLOCK = 4096
"""Poses per block (each block's wrench matrices, (BLOCK, n, m), are allocated at once)."""


@njit(cache=True, nogil=True)
def wrench_batch(
    p, R, use_rotation, anchors, exits, loop_term, extent, rows, we, gamma, gvec, start, W, wv, pre
):
    """Wrench matrices W (B, n, m), external wrenches wv (B, n) and the geometry's verdict
    pre (B,) int8 (:data:`cablekit.kernels.batch.SOLVE`, SINGULAR or NON_FINITE) of the
    poses ``start .. start + B - 1`` (arguments as :func:`tensions_kernel`)."""
    B, n, m = W.shape
    J = np.empty(7)
    for b in range(B):
        s = start + b
        flag = wrench_matrix_at(
            p, R, use_rotation, anchors, exits, loop_term, rows, extent, s, W[b], J
        )
        iw = s if we.shape[0] > 1 else 0
        gs = gamma[s] if gamma.shape[0] > 1 else gamma[0]
        for r in range(n):
            wv[b, r] = we[iw, r] + gs * gvec[r]
        if flag == BRANCH_NON_FINITE:
            pre[b] = NON_FINITE
        elif flag == BRANCH_DEGENERATE:
            pre[b] = SINGULAR
        else:
            pre[b] = SOLVE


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
    routed=None,
):
    """Tensions for poses p (N, 3) [rotations R (N, 3, 3)] and external wrenches
    ``we[s] + gamma[s] * gvec`` (we (N, n) or (1, n), gamma (N,) or (1,), gvec (n,): the
    pulley load's direction, so that a batch of pulley loads needs no (N, n) array).

    ``method`` is a code of :data:`cablekit.kernels.solve.METHODS`; the QP's active set is
    carried along runs of ``chunk`` poses. Outputs (preallocated): tau_out (N, m);
    status_out (N,) int8 (:class:`Status`); residual_out (N,) ``|W tau + w_e|``;
    margin_out (N,) the smallest distance of a tension to its limits (-inf when singular);
    torque_out (N, k) ``G tau``. Over exit pulleys, ``routed`` is ``(unit (N, m, 3),
    flag (N,) int8)``: the free directions and pose flags of
    :mod:`cablekit.kernels.routing`, from which the wrench matrices are built instead.
    """
    N = p.shape[0]
    m = anchors.shape[0]
    n = rows.shape[0]
    block = max(chunk, BLOCK // chunk * chunk)

    def run(start, stop):
        for a in range(start, stop, block):
            b = min(stop, a + block)
            W = np.empty((b - a, n, m))
            wv = np.empty((b - a, n))
            pre = np.empty(b - a, dtype=np.int8)
            if routed is None:
                wrench_batch(
                    p, R, use_rotation, anchors, exits, loop_term, extent, rows, we, gamma,
                    gvec, a, W, wv, pre,
                )  # fmt: skip
            else:
                routed_wrench_batch(
                    *routed, R, use_rotation, anchors, loop_term, rows, we, gamma, gvec, a, W,
                    wv, pre,
                )  # fmt: skip
            solve_batch(
                method, W, wv, pre, lo, hi, G, torque_limit, chunk, tau_out[a:b],
                status_out[a:b], residual_out[a:b], margin_out[a:b], torque_out[a:b],
            )  # fmt: skip

    run_threads(run, N, align=chunk, min_items=max(chunk, 256))
