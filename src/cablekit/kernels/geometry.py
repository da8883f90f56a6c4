"""Geometry shared by the compiled kernels (inlined into their loops)."""

from __future__ import annotations

from numba import njit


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
