"""Jacobians: the exact one over the twist ``[p_dot; omega; alpha_dot]``, the one over the
generalised coordinates q (with the maps between q and poses), and the paper's A_g, B_g and
J_m. Conventions: :mod:`cablekit.kinematics`.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, ShapeError
from ..kernels import reference as core
from ..model.robot import ANGLE_ABOUT, Robot
from ..spatial import (
    angular_velocity_matrix_rpy,
    as_vectors,
    planar_angle,
    rotation_from_rpy,
    rpy_from_rotation,
)
from .branches import _routed, _unit, check_position

__all__ = [
    "jacobian",
    "coordinate_jacobian",
    "pose_from_coordinates",
    "coordinates_from_pose",
    "paper_jacobians",
]


def jacobian(robot: Robot, position, rotation=None, *, unit_vectors=None) -> np.ndarray:
    """Exact Jacobian ``rho_dot = J [p_dot; omega; alpha_dot]``.

    Rows ``J_i = [u_i, (R b_i) x u_i, e_i r_p]`` (design section 5; the paper's J_m
    differs in the moment arm of the loop branches, erratum 5).

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    rotation : array_like, shape (..., 3, 3), optional
    unit_vectors : array_like, shape (..., m, 3), optional
        Reuse u_i from :func:`inverse_kinematics`.

    Returns
    -------
    ndarray, shape (..., m, 7) (m/m, m/rad)
    """
    p = check_position(robot, position)
    if unit_vectors is None:
        unit_vectors = _routed(robot, p, rotation)[1]
    u = np.asarray(unit_vectors, dtype=float)
    if u.shape[-2:] != (robot.n_cables, 3):
        raise ShapeError(f"unit_vectors: expected shape (..., {robot.n_cables}, 3), got {u.shape}")
    lever = core.lever_arms(rotation, robot.anchors)
    return core.jacobian_rows(u, lever, robot.loop_sign * robot.pulley_radius)


def pose_from_coordinates(robot: Robot, q) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Position, rotation (None for identity) and alpha from generalised coordinates.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (..., n_q)
        In the order of ``robot.coordinates``.

    Returns
    -------
    position : ndarray (..., 3)
    rotation : ndarray (..., 3, 3) or None
    alpha : ndarray (...)
    """
    q = np.asarray(q, dtype=float)
    names = robot.coordinates
    if q.shape[-1:] != (len(names),):
        raise ShapeError(f"q: expected shape (..., {len(names)}), got {q.shape}")
    col = {n: i for i, n in enumerate(names)}
    p = np.zeros(q.shape[:-1] + (3,))
    for axis, n in enumerate("xyz"):
        if n in col:
            p[..., axis] = q[..., col[n]]
    rot = None
    if robot.motion == "spatial":
        rot = rotation_from_rpy(q[..., [col["roll"], col["pitch"], col["yaw"]]])
    elif robot.motion == "planar":
        k = robot.plane_normal
        rpy = np.zeros(q.shape[:-1] + (3,))
        rpy[..., k] = q[..., col[ANGLE_ABOUT[k]]]
        rot = rotation_from_rpy(rpy)
    alpha = q[..., col["alpha"]] if "alpha" in col else np.zeros(q.shape[:-1])
    return p, rot, alpha


def coordinates_from_pose(robot: Robot, position, alpha=0.0, rotation=None) -> np.ndarray:
    """Generalised coordinates q (order ``robot.coordinates``) of poses.

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    alpha : array_like, shape (...)
        Pulley angle (rad); ignored without a loop.
    rotation : array_like, shape (..., 3, 3), optional
        Platform orientation; None for the identity. A planar body's angle is read about
        its plane's normal, in (-pi, pi].

    Returns
    -------
    ndarray, shape (..., n_q)
    """
    p = as_vectors(position, "position")
    a = np.asarray(alpha, dtype=float)
    shape = np.broadcast_shapes(p.shape[:-1], a.shape)
    cols = []
    rpy = None
    if rotation is not None and robot.motion == "planar":
        # The angle about the plane's normal, in (-pi, pi]: not through roll-pitch-yaw,
        # whose pitch is confined to [-pi/2, pi/2].
        rpy = np.zeros(np.shape(rotation)[:-2] + (3,))
        rpy[..., robot.plane_normal] = planar_angle(rotation, robot.plane_normal)
    elif rotation is not None:
        rpy = rpy_from_rotation(rotation)
    for n in robot.coordinates:
        if n in "xyz":
            cols.append(np.broadcast_to(p[..., "xyz".index(n)], shape))
        elif n == "alpha":
            cols.append(np.broadcast_to(a, shape))
        else:
            k = ("roll", "pitch", "yaw").index(n)
            cols.append(np.zeros(shape) if rpy is None else np.broadcast_to(rpy[..., k], shape))
    return np.stack(cols, axis=-1)


def coordinate_jacobian(robot: Robot, q, *, full_jacobian=None) -> np.ndarray:
    """d rho / d q for generalised coordinates q.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (..., n_q)
    full_jacobian : array_like, shape (..., m, 7), optional
        J at that pose, if already computed.

    Returns
    -------
    ndarray, shape (..., m, n_q)
    """
    q = np.asarray(q, dtype=float)
    p, rot, _ = pose_from_coordinates(robot, q)
    J = jacobian(robot, p, rot) if full_jacobian is None else full_jacobian
    names = robot.coordinates
    out = np.empty(J.shape[:-1] + (len(names),))
    col = {n: i for i, n in enumerate(names)}
    for axis, n in enumerate("xyz"):
        if n in col:
            out[..., col[n]] = J[..., axis]
    if "alpha" in col:
        out[..., col["alpha"]] = J[..., 6]
    if robot.motion == "spatial":
        rpy = q[..., [col["roll"], col["pitch"], col["yaw"]]]
        E = angular_velocity_matrix_rpy(rpy)
        out[..., [col["roll"], col["pitch"], col["yaw"]]] = np.einsum(
            "...mi,...ij->...mj", J[..., 3:6], E
        )
    elif robot.motion == "planar":
        # A turn about a fixed axis e_k: omega = theta_dot e_k.
        k = robot.plane_normal
        out[..., col[ANGLE_ABOUT[k]]] = J[..., 3 + k]
    return out


def paper_jacobians(robot: Robot, position) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's A_g, B_g and J_m = B_g^-1 A_g (Eqs. 23-25), for comparison.

    The loop's two branches are replaced by the virtual cable 12 (exit and anchor the means
    of theirs); rows are: virtual cable 12, the other branches in order, the pulley. With
    erratum 2 applied, the pulley row reads ``alpha_dot = sum_i e_i rho_dot_i / (2 r_p)``.
    R = I, as in the paper.

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).

    Returns
    -------
    A_g : ndarray (..., m, 7)
    B_g : ndarray (m, m)
    J_m : ndarray (..., m, 7)
        Maps the twist [p_dot; omega; alpha_dot] to rho_dot (branch order).
    """
    robot.refuse_exit_pulleys("the paper's Jacobians")
    if not robot.has_loop or not robot.is_rigid_body:
        raise InputError(f"{robot.name}: the paper's Jacobians need a rigid platform with a loop")
    p = as_vectors(position, "position")
    loop = np.flatnonzero(robot.loop_sign)
    others = np.flatnonzero(robot.loop_sign == 0)
    m = robot.n_cables
    a12 = robot.exit_points[loop].mean(axis=0)
    b12 = robot.anchors[loop].mean(axis=0)
    a = np.vstack([a12, robot.exit_points[others]])
    b = np.vstack([b12, robot.anchors[others]])
    u, _, _ = _unit(p[..., None, :] + b - a)
    A = np.zeros(p.shape[:-1] + (m, 7))
    A[..., : m - 1, 0:3] = u
    A[..., : m - 1, 3:6] = np.cross(np.broadcast_to(b, u.shape), u)
    A[..., m - 1, 6] = 1.0
    B = np.zeros((m, m))
    B[0, loop] = 0.5
    for r, i in enumerate(others, start=1):
        B[r, i] = 1.0
    B[m - 1, loop] = robot.loop_sign[loop] / (2.0 * robot.pulley_radius)
    Jm = np.linalg.solve(B, A)
    return A, B, Jm
