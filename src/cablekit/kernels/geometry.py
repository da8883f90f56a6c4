"""Branch vectors, unit vectors and wrench-matrix columns for the compiled kernels.

One definition of the geometry for every kernel (inverse kinematics, tensions,
trajectories, workspaces), inlined into their loops; the NumPy twin is
:mod:`cablekit.kernels.reference`. Design section 5:

- branch vector ``l_i u_i = p + R b_i - a_i`` (exit A_i to anchor B_i);
- Jacobian row ``J_i = [u_i, (R b_i) x u_i, e_i r_p]``;
- wrench matrix ``W = -J^T`` on the rows of the static model.

A branch shorter than the length floor (:func:`cablekit.kernels.tolerances.length_floor`)
has no direction: its unit vector is zero and the caller flags the pose.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .tolerances import LENGTH_RTOL, MIN_LENGTH

BRANCHES_OK, BRANCH_DEGENERATE, BRANCH_NON_FINITE = 0, 1, 2
"""What :func:`wrench_matrix_at` found about the branches of a pose."""


@njit(cache=True, inline="always")
def rotated_anchor(R, use_rotation, anchors, s, i):
    """``R_s b_i`` (the lever arm P->B_i in F0) of pose ``s`` and branch ``i`` as (x, y, z).

    ``R`` (N, 3, 3) is read only when ``use_rotation`` is true (identity otherwise).
    """
    bx = anchors[i, 0]
    by = anchors[i, 1]
    bz = anchors[i, 2]
    if use_rotation:
        return (
            R[s, 0, 0] * bx + R[s, 0, 1] * by + R[s, 0, 2] * bz,
            R[s, 1, 0] * bx + R[s, 1, 1] * by + R[s, 1, 2] * bz,
            R[s, 2, 0] * bx + R[s, 2, 1] * by + R[s, 2, 2] * bz,
        )
    return bx, by, bz


@njit(cache=True, inline="always")
def length_floor(px, py, pz, extent):
    """Degenerate-branch length (m) at position p, for a robot of coordinate extent
    ``max|a|_inf + max|b|_2`` (:func:`cablekit.kernels.reference.coordinate_extent`)."""
    s = max(abs(px), abs(py), abs(pz)) + extent
    return max(MIN_LENGTH, LENGTH_RTOL * s)


@njit(cache=True, inline="always")
def branch(px, py, pz, rx, ry, rz, ax, ay, az, floor):
    """Length and unit vector of the branch from exit ``a`` to the anchor at ``p + r``.

    Returns ``(l, ux, uy, uz, degenerate)``; the unit vector is zero when ``l < floor``
    (and NaN when the length is not finite: the caller's finiteness test catches it).
    """
    vx = px + rx - ax
    vy = py + ry - ay
    vz = pz + rz - az
    ln = np.sqrt(vx * vx + vy * vy + vz * vz)
    deg = ln < floor
    d = np.inf if deg else ln
    return ln, vx / d, vy / d, vz / d, deg


@njit(cache=True, inline="always")
def moment_arm(rx, ry, rz, ux, uy, uz):
    """``r x u``: the moment part of a Jacobian row (lever ``r = R b``, direction ``u``)."""
    return ry * uz - rz * uy, rz * ux - rx * uz, rx * uy - ry * ux


@njit(cache=True, inline="always")
def jacobian_row(rx, ry, rz, ux, uy, uz, e, J):
    """``J[:] = [u, r x u, e]`` (7,): the Jacobian row of a branch with lever ``r = R b``."""
    J[0] = ux
    J[1] = uy
    J[2] = uz
    J[3], J[4], J[5] = moment_arm(rx, ry, rz, ux, uy, uz)
    J[6] = e


@njit(cache=True, inline="always")
def wrench_column(W, i, rows, J):
    """Column i of ``W = -J^T`` on the static model's rows, from the Jacobian row J (7,)."""
    for r in range(rows.shape[0]):
        W[r, i] = -J[rows[r]]


@njit(cache=True)
def wrench_matrix_at(p, R, use_rotation, anchors, exits, loop_term, rows, extent, s, W, J):
    """Fill W (n, m) for pose ``s`` of positions p (N, 3) [rotations R (N, 3, 3)].

    Returns :data:`BRANCHES_OK`, :data:`BRANCH_DEGENERATE` (a branch shorter than the
    length floor: its column is zero in the force rows) or :data:`BRANCH_NON_FINITE` (a
    length overflowed or is NaN; this wins). J (7,) is scratch.
    """
    m = anchors.shape[0]
    floor = length_floor(p[s, 0], p[s, 1], p[s, 2], extent)
    flag = BRANCHES_OK
    for i in range(m):
        rx, ry, rz = rotated_anchor(R, use_rotation, anchors, s, i)
        ln, ux, uy, uz, deg = branch(
            p[s, 0], p[s, 1], p[s, 2], rx, ry, rz, exits[i, 0], exits[i, 1], exits[i, 2], floor
        )
        if not ln < np.inf:
            flag = BRANCH_NON_FINITE
        elif deg and flag == BRANCHES_OK:
            flag = BRANCH_DEGENERATE
        jacobian_row(rx, ry, rz, ux, uy, uz, loop_term[i], J)
        wrench_column(W, i, rows, J)
    return flag
