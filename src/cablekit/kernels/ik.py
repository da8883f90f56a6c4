"""Inverse kinematics kernel: branch vectors to motor angles, parallel over poses.

The NumPy reference is :func:`cablekit.kinematics.inverse_kinematics` with
``backend='numpy'``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .geometry import rotated_anchor


@njit(cache=True, parallel=True, fastmath=False)
def inverse_kinematics_kernel(
    p,
    alpha,
    R,
    use_rotation,
    anchors,
    exits,
    eloop,
    home_rho,
    branch_of_drum,
    drum_radius,
    motor_from_drum,
    drum_from_motor,
    min_length,
    tolerance,
    length,
    rho,
    theta,
    motors,
    residual,
    reachable,
    degenerate,
):
    """Fill the output arrays for poses ``p`` (N, 3), ``alpha`` (N,), ``R`` (N, 3, 3).

    Outputs (preallocated): length, rho (N, m); theta, residual (N, d); motors (N, k);
    reachable, degenerate (N,) bool. ``R`` is read only when ``use_rotation`` is true
    (identity otherwise). Branch and unit vectors are left to the caller (they are
    derived on demand from the poses: the kernel's memory traffic is its cost).
    """
    n = p.shape[0]
    m = anchors.shape[0]
    d = branch_of_drum.shape[0]
    k = motor_from_drum.shape[0]
    for s in prange(n):
        bad = False
        for i in range(m):
            rx, ry, rz = rotated_anchor(R, use_rotation, anchors, s, i)
            vx = p[s, 0] + rx - exits[i, 0]
            vy = p[s, 1] + ry - exits[i, 1]
            vz = p[s, 2] + rz - exits[i, 2]
            ln = np.sqrt(vx * vx + vy * vy + vz * vz)
            length[s, i] = ln
            if ln < min_length:
                # Zero-length branch: no direction (design policy: pose flagged).
                bad = True
            rho[s, i] = ln + eloop[i] * alpha[s]
        for j in range(d):
            b = branch_of_drum[j]
            theta[s, j] = (rho[s, b] - home_rho[b]) / drum_radius[j]
        for q in range(k):
            acc = 0.0
            for j in range(d):
                acc += motor_from_drum[q, j] * theta[s, j]
            motors[s, q] = acc
        worst = 0.0
        for j in range(d):
            acc = 0.0
            for q in range(k):
                acc += drum_from_motor[j, q] * motors[s, q]
            r = (theta[s, j] - acc) * drum_radius[j]
            residual[s, j] = r
            if abs(r) > worst:
                worst = abs(r)
        degenerate[s] = bad
        reachable[s] = (worst <= tolerance) and not bad
