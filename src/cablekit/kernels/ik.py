"""Inverse kinematics kernel: branch vectors to motor angles, parallel over poses.

The NumPy reference is :func:`cablekit.kinematics.inverse_kinematics` with
``backend='numpy'``; geometry from :mod:`cablekit.kernels.geometry`, tolerances from
:mod:`cablekit.kernels.tolerances`, statuses from :mod:`cablekit.kernels.status`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .geometry import branch, length_floor, rotated_anchor
from .status import Status
from .tolerances import REACHABILITY_ATOL, REACHABILITY_RTOL

OK = int(Status.OK)
UNREACHABLE = int(Status.UNREACHABLE)
DEGENERATE = int(Status.DEGENERATE)
NON_FINITE = int(Status.NON_FINITE)


@njit(cache=True, nogil=True, fastmath=False)
def inverse_kinematics_kernel(
    p,
    alpha,
    R,
    use_rotation,
    anchors,
    exits,
    eloop,
    extent,
    home_rho,
    branch_of_drum,
    drum_radius,
    motor_from_drum,
    drum_from_motor,
    routed_length,
    routed_status,
    length,
    rho,
    theta,
    motors,
    residual,
    status,
    degenerate,
):
    """Fill the output arrays for poses ``p`` (N, 3), ``alpha`` (N,), ``R`` (N, 3, 3).

    Outputs (preallocated): length, rho (N, m); theta, residual (N, d); motors (N, k);
    status (N,) int8 (OK, UNREACHABLE, DEGENERATE or NON_FINITE); degenerate (N,) bool.
    Over exit pulleys, ``routed_length`` and ``routed_status`` (N, m) are the routed
    lengths and branch statuses of :func:`cablekit.kernels.routing.routed_branches` (a wrap
    beyond the range makes the pose unreachable); None for straight branches (the routed
    branch is then pruned before typing: the straight kernel compiles as it always did).
    ``R`` is read only when ``use_rotation`` is true (identity otherwise). Branch and unit
    vectors are left to the caller (they are derived on demand from the poses: the kernel's
    memory traffic is its cost). Sequential and ``nogil``: callers spread slices of the
    poses over threads (:func:`cablekit.kernels.batch.run_threads`).
    """
    n = p.shape[0]
    m = anchors.shape[0]
    d = branch_of_drum.shape[0]
    k = motor_from_drum.shape[0]
    for s in range(n):
        bad = False
        wrap_out = False
        finite = True
        big = 0.0
        floor = length_floor(p[s, 0], p[s, 1], p[s, 2], extent)
        for i in range(m):
            if routed_length is not None:
                ln = routed_length[s, i]
                deg = routed_status[s, i] == DEGENERATE
                wrap_out = wrap_out or routed_status[s, i] == UNREACHABLE
            else:
                rx, ry, rz = rotated_anchor(R, use_rotation, anchors, s, i)
                ln, _, _, _, deg = branch(
                    p[s, 0], p[s, 1], p[s, 2], rx, ry, rz, exits[i, 0], exits[i, 1], exits[i, 2],
                    floor,
                )  # fmt: skip
            length[s, i] = ln
            # Zero-length branch: no direction (design policy: pose flagged).
            bad = bad or deg
            r = ln + eloop[i] * alpha[s]
            rho[s, i] = r
            finite = finite and abs(r) < np.inf
            big = max(big, abs(r))
        for j in range(d):
            b = branch_of_drum[j]
            theta[s, j] = (rho[s, b] - home_rho[b]) / drum_radius[j]
        for q in range(k):
            acc = 0.0
            for j in range(d):
                acc += motor_from_drum[q, j] * theta[s, j]
            motors[s, q] = acc
            finite = finite and abs(acc) < np.inf
        worst = 0.0
        for j in range(d):
            acc = 0.0
            for q in range(k):
                acc += drum_from_motor[j, q] * motors[s, q]
            r = (theta[s, j] - acc) * drum_radius[j]
            residual[s, j] = r
            finite = finite and abs(r) < np.inf and abs(theta[s, j]) < np.inf
            if abs(r) > worst:
                worst = abs(r)
        degenerate[s] = bad
        if not finite:
            status[s] = NON_FINITE
        elif bad:
            status[s] = DEGENERATE
        elif wrap_out or not worst <= max(REACHABILITY_ATOL, REACHABILITY_RTOL * big):
            status[s] = UNREACHABLE
        else:
            status[s] = OK
