"""NumPy references of the compiled core: geometry, wrench matrices and pose verdicts.

Vectorised over leading batch axes; the twins of :mod:`cablekit.kernels.geometry` and
:func:`cablekit.kernels.solve.finish_pose`. Every NumPy path of cablekit (kinematics,
statics, workspaces, stiffness) builds its branch vectors, unit vectors, Jacobians and
wrench matrices here, so that the compiled and reference paths differ only by round-off.
"""

from __future__ import annotations

import numpy as np

from .pulley import exit_pulley_geometry
from .status import Status
from .tolerances import RESIDUAL_RTOL, bound_tolerance, length_floor

__all__ = [
    "coordinate_extent",
    "lever_arms",
    "branch_vectors",
    "coordinate_floor",
    "unit_vectors",
    "routed_unit_vectors",
    "jacobian_rows",
    "wrench_from_jacobian",
    "wrench_matrix",
    "reciprocal_condition",
    "finish_poses",
]


def lever_arms(rotation, anchors) -> np.ndarray:
    """``R b_i`` (..., m, 3) (m); ``anchors`` (m, 3) itself when ``rotation`` is None.

    Parameters
    ----------
    rotation : array_like, shape (..., 3, 3) or None
        Platform orientation; None for the identity.
    anchors : array_like, shape (m, 3)
        b_i in F1 (m).

    Returns
    -------
    ndarray, shape (..., m, 3) or (m, 3)
    """
    if rotation is None:
        return np.asarray(anchors, dtype=float)
    return np.einsum("...ij,mj->...mi", np.asarray(rotation, dtype=float), anchors)


def branch_vectors(position, rotation, anchors, exit_points) -> np.ndarray:
    """Branch vectors ``p + R b_i - a_i``, shape (..., m, 3) (m).

    Parameters
    ----------
    position : array_like, shape (..., 3)
        P in F0 (m).
    rotation : array_like, shape (..., 3, 3) or None
        Platform orientation; None for the identity.
    anchors : array_like, shape (m, 3)
        b_i in F1 (m).
    exit_points : array_like, shape (m, 3)
        a_i in F0 (m).

    Returns
    -------
    ndarray, shape (..., m, 3)
    """
    p = np.asarray(position, dtype=float)
    return p[..., None, :] + lever_arms(rotation, anchors) - exit_points


def coordinate_floor(position, extent: float) -> np.ndarray:
    """Degenerate-branch length (m) at positions (..., 3): shape (...).

    Parameters
    ----------
    position : array_like, shape (..., 3)
        P in F0 (m).
    extent : float
        ``max_i |a_i|_inf + max_i |b_i|_2`` (m) (:func:`coordinate_extent`).

    Returns
    -------
    ndarray, shape (...)
    """
    p = np.asarray(position, dtype=float)
    return length_floor(np.abs(p).max(axis=-1) + extent)


def unit_vectors(v, floor=None):
    """Unit vectors, lengths and degenerate flags of branch vectors v (..., m, 3).

    Parameters
    ----------
    v : array_like, shape (..., m, 3)
    floor : array_like, shape (...), optional
        Degenerate length per pose (:func:`coordinate_floor`); default
        :data:`~cablekit.kernels.tolerances.MIN_LENGTH`.

    Returns
    -------
    u : ndarray (..., m, 3)
        Zero for degenerate branches; NaN where the length is not finite.
    length : ndarray (..., m)
    degenerate : ndarray (..., m) of bool
    """
    v = np.asarray(v, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        length = np.sqrt(np.einsum("...i,...i->...", v, v))
        fl = length_floor(0.0) if floor is None else np.asarray(floor, dtype=float)[..., None]
        degenerate = length < fl
        u = v / np.where(degenerate, np.inf, length)[..., None]
    return u, length, degenerate


def routed_unit_vectors(position, rotation, anchors, exit_points, pulleys=None, floor=None):
    """Branch vectors, force directions, lengths and flags of poses, over exit pulleys.

    Without pulleys, :func:`branch_vectors` and :func:`unit_vectors`. With them
    (:func:`cablekit.kernels.pulley.exit_pulley_geometry`), the vectors are the free segments
    ``B_i - T_i`` from the tangent points, the directions their units (the gradients of the
    lengths) and the lengths the routed ``r beta + L_f``.

    Parameters
    ----------
    position : array_like, shape (..., 3)
        P in F0 (m).
    rotation : array_like, shape (..., 3, 3) or None
    anchors, exit_points : array_like, shape (m, 3)
        b_i in F1 and a_i in F0 (m).
    pulleys : tuple of arrays, optional
        ``(radius (m,) (m), unit axis (m, 3), max_wrap (m,) (rad))``.
    floor : array_like, shape (...), optional
        See :func:`unit_vectors`.

    Returns
    -------
    v : ndarray (..., m, 3)
    u : ndarray (..., m, 3)
    length : ndarray (..., m)
    degenerate : ndarray (..., m) of bool
    status : ndarray (..., m) of int8 or None
        Per branch (``ok``, ``degenerate``, ``unreachable``: a wrap beyond the range,
        ``non-finite``); None without pulleys.
    """
    v = branch_vectors(position, rotation, anchors, exit_points)
    if pulleys is None:
        u, length, degenerate = unit_vectors(v, floor)
        return v, u, length, degenerate, None
    B = v + np.asarray(exit_points, dtype=float)
    radius, axis, max_wrap = pulleys
    g = exit_pulley_geometry(B, exit_points, axis, radius, max_wrap, floor=floor)
    degenerate = g.status == Status.DEGENERATE
    return B - g.tangent_points, g.free_unit, g.lengths, degenerate, g.status


def jacobian_rows(u, lever, loop_term) -> np.ndarray:
    """``J_i = [u_i, (R b_i) x u_i, e_i r_p]``, shape (..., m, 7).

    Parameters
    ----------
    u : array_like, shape (..., m, 3)
    lever : array_like, shape (..., m, 3) or (m, 3)
        ``R b_i`` (m).
    loop_term : array_like, shape (..., m) or (m,)
        ``e_i r_p`` (m/rad), or any alpha column.
    """
    u = np.asarray(u, dtype=float)
    b = np.broadcast_to(lever, u.shape)
    out = np.empty(u.shape[:-1] + (7,))
    out[..., 0:3] = u
    with np.errstate(invalid="ignore"):
        out[..., 3:6] = np.cross(b, u)
    out[..., 6] = loop_term
    return out


def wrench_from_jacobian(J, rows) -> np.ndarray:
    """``W = -J^T`` on the static model's rows: (..., m, 7) -> (..., n, m).

    Parameters
    ----------
    J : array_like, shape (..., m, 7)
        Jacobian rows ``[u_i, (R b_i) x u_i, e_i r_p]`` (:func:`jacobian_rows`).
    rows : sequence of int
        The static model's rows of the 7-wrench.

    Returns
    -------
    ndarray, shape (..., n, m)
    """
    return -np.swapaxes(np.asarray(J)[..., list(rows)], -1, -2)


def wrench_matrix(
    position, rotation, anchors, exit_points, loop_term, rows, floor=None, pulleys=None
):
    """W (..., n, m), the lengths and the degenerate flags (..., m) of poses, from the
    robot's arrays; over exit pulleys (see :func:`routed_unit_vectors`) when given.

    Parameters
    ----------
    position : array_like, shape (..., 3)
        P in F0 (m).
    rotation : array_like, shape (..., 3, 3) or None
        Platform orientation; None for the identity.
    anchors : array_like, shape (m, 3)
        b_i in F1 (m).
    exit_points : array_like, shape (m, 3)
        a_i in F0 (m).
    loop_term : array_like, shape (m,)
        ``e_i r_p`` (m/rad).
    rows : sequence of int
        The static model's rows of the 7-wrench.
    floor : array_like, shape (...), optional
        See :func:`unit_vectors`.
    pulleys : tuple of arrays, optional
        As :func:`routed_unit_vectors`: radii (m,), axes (m, 3), max wraps (m,).

    Returns
    -------
    W : ndarray (..., n, m)
    length : ndarray (..., m)
        m.
    degenerate : ndarray (..., m) of bool
    """
    _, u, length, degenerate, _ = routed_unit_vectors(
        position, rotation, anchors, exit_points, pulleys, floor
    )
    J = jacobian_rows(u, lever_arms(rotation, anchors), loop_term)
    return wrench_from_jacobian(J, rows), length, degenerate


def reciprocal_condition(W) -> np.ndarray:
    """The singularity measure ``1 / (|R|_1 |R^-1|_1)`` with ``W^T = Q R``, shape (...).

    See :mod:`cablekit.kernels.tolerances`; 0 when singular or not finite.

    Parameters
    ----------
    W : array_like, shape (..., n, m), n <= m
    """
    W = np.asarray(W, dtype=float)
    out = np.zeros(W.shape[:-2])
    finite = np.isfinite(W).all(axis=(-1, -2))
    if not finite.any():
        return out
    Wf = W[finite]
    R = np.linalg.qr(np.swapaxes(Wf, -1, -2), mode="r")
    with np.errstate(all="ignore"):
        c = np.linalg.cond(R, 1)
    out[finite] = np.where(np.isfinite(c) & (c > 0), 1.0 / np.where(c > 0, c, 1.0), 0.0)
    return out


def finish_poses(W, w, tau, status, lo, hi, G, torque_limit):
    """Vectorised twin of :func:`cablekit.kernels.solve.finish_pose` (N poses).

    Parameters
    ----------
    W : ndarray (N, n, m)
        Wrench matrices.
    w : ndarray (N, n)
        External wrenches (N, N m).
    tau : ndarray (N, m)
        Tensions of the solves (N).
    status : ndarray (N,) of int8
        The solves' status codes.
    lo, hi : ndarray (m,)
        Tension limits (N).
    G : ndarray (k, m)
        Motor torque per tension (N m / N).
    torque_limit : ndarray (k,)
        Motor torque limits (N m).

    Returns
    -------
    tau, status, residual, margin, torque : ndarrays (N, m), (N,), (N,), (N,), (N, k)
        Updated copies.
    """
    tau = np.array(tau, dtype=float)
    status = np.array(status, dtype=np.int8)
    with np.errstate(all="ignore"):
        r = np.linalg.norm(np.einsum("nij,nj->ni", W, tau) + w, axis=-1)
        wmax = np.abs(w).max(axis=-1) if w.shape[-1] else np.zeros(len(w))
        ok = status == Status.OK
        lost = ok & ~(r <= RESIDUAL_RTOL * (1.0 + wmax))
        status[lost] = np.where(np.isfinite(r[lost]), Status.SINGULAR, Status.NON_FINITE)
        torque = tau @ np.asarray(G).T
        lim = np.asarray(torque_limit, dtype=float)
        ttol = bound_tolerance(lim)
        over = np.any(np.abs(torque) > lim + ttol, axis=-1)
        status[(status == Status.OK) & over] = Status.OUT_OF_BOUNDS
        finite = np.isfinite(r) & np.isfinite(torque).all(axis=-1)
        status[~finite & (status != Status.SINGULAR)] = Status.NON_FINITE
        dead = (status == Status.SINGULAR) | (status == Status.NON_FINITE)
        tau[dead] = 0.0
        torque[dead] = 0.0
        r = np.where(dead, np.linalg.norm(w, axis=-1), r)
        margin = np.where(dead, -np.inf, np.minimum(tau - lo, hi - tau).min(axis=-1))
    return tau, status, r, margin, torque


def coordinate_extent(exit_points, anchors) -> float:
    """``max_i |a_i|_inf + max_i |b_i|_2`` (m): the size of the numbers a branch is made of
    (rotation-invariant in b), the scale of the degenerate-branch floor
    (:func:`cablekit.kernels.tolerances.length_floor`).

    Parameters
    ----------
    exit_points : array_like, shape (m, 3)
        a_i in F0 (m).
    anchors : array_like, shape (m, 3)
        b_i in F1 (m).
    """
    a = np.abs(np.asarray(exit_points, dtype=float))
    b = np.asarray(anchors, dtype=float)
    ea = float(a.max()) if a.size else 0.0
    eb = float(np.sqrt((b * b).sum(axis=-1)).max()) if b.size else 0.0
    return ea + eb
