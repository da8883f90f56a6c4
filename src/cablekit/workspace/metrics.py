"""Per-pose and per-workspace metrics: condition number, orientation-lock rank, volume,
bounding box, the connected component of the home pose."""

from __future__ import annotations

import numpy as np

from ..errors import InputError, ShapeError
from ..kernels import reference as core
from ..model.robot import Robot
from .conditions import WorkspaceProblem, reference_wrench_matrix

__all__ = [
    "condition_numbers",
    "orientation_lock_rank",
    "orientation_lock_singular_values",
    "bounding_box",
    "home_component",
    "LOCK_TOLERANCE",
]

LOCK_TOLERANCE = 1e-6
"""Relative singular value below which a row of the orientation-lock matrix is dependent."""


def condition_numbers(problem: WorkspaceProblem, positions, *, chunk: int = 65536) -> np.ndarray:
    """2-norm condition number of W at positions, shape (N,) (inf where singular).

    Parameters
    ----------
    problem : WorkspaceProblem
    positions : array_like, shape (N, 3) (m)
    chunk : int
        Positions per block (memory).

    Returns
    -------
    ndarray, shape (N,)
    """
    P = np.asarray(positions, dtype=float)
    out = np.empty(len(P))
    for s in range(0, len(P), chunk):
        W = reference_wrench_matrix(problem, P[s : s + chunk])
        sv = np.linalg.svd(W, compute_uv=False)
        with np.errstate(divide="ignore"):
            out[s : s + chunk] = np.where(sv[:, -1] > 0, sv[:, 0] / sv[:, -1], np.inf)
    return out


def orientation_lock_singular_values(robot: Robot, positions) -> np.ndarray:
    """Singular values of the orientation-lock matrix of the parallelograms (design §4).

    For each declared parallelogram with sides a and b (a side is the mean of its branches:
    cable 12 is the mean of branches 1 and 2), the row ``(b_b - b_a) x u_a`` with u_a the
    direction of side a. The smallest singular value (m) measures how strongly the
    parallelograms hold the orientation: it is zero when a rotation is free to first order.

    Parameters
    ----------
    robot : Robot
        Needs at least one parallelogram.
    positions : array_like, shape (N, 3) or (3,) (m)

    Returns
    -------
    ndarray (N, min(r, 3))
        Descending (m); (1, ...) for a single position. r is the number of parallelograms.
    """
    if not robot.parallelograms:
        raise InputError(f"{robot.name} declares no parallelograms: no orientation-lock rank")
    P = np.asarray(positions, dtype=float)
    if P.shape == (3,):
        P = P[None]
    if P.ndim != 2 or P.shape[1] != 3:
        raise ShapeError(f"positions: expected shape (N, 3) or (3,) (m), got {P.shape}")
    if not np.all(np.isfinite(P)):
        raise InputError("positions: expected finite numbers (m), got NaN or inf")
    rows = []
    for pg in robot.parallelograms:
        a = list(pg.side_a)
        b = list(pg.side_b)
        ba = robot.anchors[a].mean(axis=0)
        bb = robot.anchors[b].mean(axis=0)
        aa = robot.exit_points[a].mean(axis=0)
        v = P + ba - aa
        # A side of zero length has no direction: its row is zero (the rank drops).
        u, _, _ = core.unit_vectors(v[:, None, :])
        rows.append(np.cross(bb - ba, u[:, 0]))
    M = np.stack(rows, axis=1)  # (N, r, 3)
    return np.linalg.svd(M, compute_uv=False)


def orientation_lock_rank(robot: Robot, positions, *, tol: float = LOCK_TOLERANCE) -> np.ndarray:
    """Rank of the orientation-lock matrix of the parallelograms (design section 4).

    The orientation is held to first order iff the rank is 3 (see
    :func:`orientation_lock_singular_values` for the matrix). With all cables parallel the
    rank is 2 (yaw free).

    Parameters
    ----------
    robot : Robot
        Needs at least one parallelogram.
    positions : array_like, shape (N, 3) or (3,) (m)
    tol : float
        Relative tolerance on the singular values.

    Returns
    -------
    ndarray (N,) of int
        (1,) for a single position.
    """
    sv = orientation_lock_singular_values(robot, positions)
    ref = np.maximum(sv[:, :1], 1e-300)
    return (sv > tol * ref).sum(axis=1) * (sv[:, 0] > 0)


def bounding_box(mask, x, y, z) -> np.ndarray | None:
    """[min, max] of the grid coordinates of True points per axis, shape (3, 2), or None.

    Parameters
    ----------
    mask : ndarray of bool, shape (nx, ny, nz)
        The points inside.
    x, y, z : ndarray, shape (nx,), (ny,), (nz,)
        The grid's axes (m).

    Returns
    -------
    ndarray, shape (3, 2), or None
        m; None when no point is inside.
    """
    if not mask.any():
        return None
    out = []
    for axis, c in enumerate((x, y, z)):
        other = tuple(a for a in range(3) if a != axis)
        idx = np.flatnonzero(mask.any(axis=other))
        out.append([float(c[idx[0]]), float(c[idx[-1]])])
    return np.asarray(out)


def home_component(mask, index) -> np.ndarray:
    """The face-connected component of ``mask`` containing grid index ``index``.

    Parameters
    ----------
    mask : ndarray (nx, ny, nz) of bool
    index : tuple of 3 int or None

    Returns
    -------
    ndarray (nx, ny, nz) of bool
        All False when ``index`` is None or not in the mask.
    """
    from scipy import ndimage

    if index is None or not mask[index]:
        return np.zeros_like(mask, dtype=bool)
    labels, _ = ndimage.label(mask)
    return labels == labels[index]
