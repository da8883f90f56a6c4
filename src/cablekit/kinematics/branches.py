"""The branches of poses: branch vectors and lengths (straight or over exit pulleys), the
routed geometry of the exit pulleys, paid-out lengths, and the maps between paid-out lengths,
drum angles and motor angles. Conventions: :mod:`cablekit.kinematics`.
"""

from __future__ import annotations

import numpy as np

from ..budget import label
from ..errors import InputError, ShapeError
from ..kernels import reference as core
from ..kernels.pulley import exit_pulley_geometry as geometry
from ..kernels.reference import coordinate_extent
from ..model.robot import ANGLE_ABOUT, Robot
from ..spatial import as_vectors, require_finite, rotation_from_rpy

__all__ = [
    "pose_rotation",
    "check_position",
    "branch_vectors",
    "branch_lengths",
    "exit_pulley_geometry",
    "paid_out_lengths",
    "drum_angles_from_paid_out",
    "paid_out_from_drum_angles",
]


def pose_rotation(robot: Robot, rotation=None, rpy=None) -> np.ndarray | None:
    """The platform rotation for a pose, or None for the identity (fast path).

    Parameters
    ----------
    robot : Robot
        A planar robot accepts only turns about its plane's normal.
    rotation : array_like, shape (..., 3, 3), optional
        Platform orientation (rotation matrices), checked for shape and finiteness.
    rpy : array_like, shape (..., 3), optional
        Roll, pitch, yaw (rad); exclusive with ``rotation``.

    Returns
    -------
    ndarray, shape (..., 3, 3), or None
        The batch shape of ``rotation`` or ``rpy``. None for no rotation given, or for a
        single zero ``rpy`` (the identity).
    """
    if rotation is not None and rpy is not None:
        raise InputError("give either rotation or rpy, not both")
    if rpy is not None:
        rpy = require_finite(as_vectors(rpy, "rpy"), "rpy")
        if rpy.shape == (3,) and not np.any(rpy):
            # Identity fast path for one zero rpy only: a batch of zeros keeps its batch
            # shape in the results (the output shape never depends on the values).
            return None
        if robot.motion == "planar":
            k = robot.plane_normal
            off = [a for a in range(3) if a != k]
            if np.any(rpy[..., off]):
                names = " = ".join(ANGLE_ABOUT[a] for a in off)
                raise InputError(
                    f"rpy: a planar robot in the {robot.plane} plane turns about "
                    f"{'xyz'[k]} only ({names} = 0)"
                )
        return rotation_from_rpy(rpy)
    if rotation is None:
        return None
    R = np.asarray(rotation, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise ShapeError(f"rotation: expected shape (..., 3, 3), got {R.shape}")
    return require_finite(R, "rotation")


def check_position(robot: Robot, position) -> np.ndarray:
    """``position`` as a float array (..., 3), checked: finite, and 0 along the normal of a
    planar robot's plane (z = 0 in the x-y plane).

    Parameters
    ----------
    robot : Robot
        Its plane, for a planar robot.
    position : array_like, shape (..., 3)
        P in F0 (m).

    Returns
    -------
    ndarray, shape (..., 3)
        The positions as floats (m).

    Raises
    ------
    ShapeError, InputError
    """
    p = require_finite(as_vectors(position, "position"), "position")
    if robot.is_planar and np.any(p[..., robot.plane_normal]):
        z = p[..., robot.plane_normal]
        axis = "xyz"[robot.plane_normal]
        raise InputError(
            f"position: {robot.name} is planar ({robot.plane} plane), expected {axis} = 0, "
            f"got {axis} = {float(z.flat[np.flatnonzero(z)[0]])!r}"
        )
    return p


def branch_vectors(robot: Robot, position, rotation=None) -> np.ndarray:
    """Branch vectors ``l_i u_i = p + R b_i - a_i``; over an exit pulley, the free segment
    ``B_i - T_i`` from the tangent point (whose length is not ``l_i``).

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    rotation : array_like, shape (..., 3, 3), optional
        Platform orientation; identity when omitted.

    Returns
    -------
    ndarray, shape (..., m, 3) (m)
    """
    p = as_vectors(position, "position")
    if robot.has_exit_pulleys:
        return _routed(robot, p, rotation, floor=False)[0]
    return core.branch_vectors(p, rotation, robot.anchors, robot.exit_points)


def _pulleys(robot: Robot):
    """The exit pulleys' arrays for the core, or None for straight branches only."""
    if not robot.has_exit_pulleys:
        return None
    return robot.exit_pulley_radius, robot.exit_pulley_axis, robot.exit_pulley_max_wrap


def _routed(robot: Robot, p, rotation, floor: bool = True):
    """``(v, u, length, degenerate, status)`` at positions p (..., 3), from
    :func:`cablekit.kernels.reference.routed_unit_vectors`; with the poses' length floor
    when ``floor``."""
    fl = None
    if floor:
        fl = core.coordinate_floor(p, coordinate_extent(robot.exit_points, robot.anchors))
    return core.routed_unit_vectors(
        p, rotation, robot.anchors, robot.exit_points, _pulleys(robot), fl
    )


def exit_pulley_geometry(robot: Robot, position, rotation=None, *, rpy=None):
    """The routed branches over the exit pulleys: wrap and swivel angles, wheel centres,
    tangent points, free segments and lengths (docs/cable-models.md).

    Branches without a pulley are straight (wrap 0, tangent point = exit point).

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    rotation : array_like, shape (..., 3, 3), optional
    rpy : array_like, shape (..., 3), optional
        Alternative to ``rotation`` (rad).

    Returns
    -------
    cablekit.kernels.pulley.PulleyGeometry
        Per branch, with a status: ``degenerate`` (anchor on the swivel axis or inside the
        wheel), ``unreachable`` (wrap beyond ``max_wrap``), ``non-finite``.
    """
    p = check_position(robot, position)
    R = pose_rotation(robot, rotation, rpy)
    B = core.branch_vectors(p, R, robot.anchors, robot.exit_points) + robot.exit_points
    floor = core.coordinate_floor(p, coordinate_extent(robot.exit_points, robot.anchors))
    return geometry(
        B,
        robot.exit_points,
        robot.exit_pulley_axis,
        robot.exit_pulley_radius,
        robot.exit_pulley_max_wrap,
        floor=floor,
    )


def _last_axis(a, n: int, name: str) -> np.ndarray:
    """``a`` as a float array of shape (..., n), or a ShapeError naming it."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 0 or a.shape[-1] != n:
        raise ShapeError(f"{name}: expected shape (..., {n}), got {a.shape}")
    return a


def _unit(v, position=None, robot=None):
    """Unit vectors, lengths, degenerate flags; the length floor of the poses when given."""
    floor = None
    if position is not None:
        floor = core.coordinate_floor(position, coordinate_extent(robot.exit_points, robot.anchors))
    return core.unit_vectors(v, floor)


def branch_lengths(robot: Robot, position, rotation=None) -> np.ndarray:
    """Branch lengths l_i, shape (..., m) (m).

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    rotation : array_like, shape (..., 3, 3), optional
        Platform orientation (default: the robot's fixed orientation).
    """
    if robot.has_exit_pulleys:
        return _routed(robot, as_vectors(position, "position"), rotation, floor=False)[2]
    v = branch_vectors(robot, position, rotation)
    return np.sqrt(np.einsum("...i,...i->...", v, v))


def paid_out_lengths(robot: Robot, lengths, alpha=0.0) -> np.ndarray:
    """rho_i = l_i + e_i r_p alpha.

    Parameters
    ----------
    robot : Robot
    lengths : array_like, shape (..., m) (m)
    alpha : array_like, shape (...) (rad)

    Returns
    -------
    ndarray, shape (..., m) (m)
    """
    lengths = _last_axis(lengths, robot.n_cables, "lengths")
    if not robot.has_loop:
        return lengths
    a = np.asarray(alpha, dtype=float)
    return lengths + (robot.loop_sign * robot.pulley_radius) * a[..., None]


def drum_angles_from_paid_out(robot: Robot, paid_out) -> np.ndarray:
    """Drum angles theta = (rho - rho_home) / r_w, in drum order, shape (..., d) (rad).

    Parameters
    ----------
    robot : Robot
        With a drum radius.
    paid_out : array_like, shape (..., m)
        Paid-out cable lengths rho_i in branch order (m).

    Returns
    -------
    ndarray, shape (..., d)
        rad, from the home pose, positive paying out.

    Raises
    ------
    InputError
        The robot file gives no drum radius (:meth:`Robot.require`).
    """
    robot.require("drum angles", "drum_radius")
    rho = _last_axis(paid_out, robot.n_cables, "paid_out")
    return (rho[..., robot.branch_of_drum] - robot.home_paid_out[robot.branch_of_drum]) / (
        robot.drum_radius
    )


def paid_out_from_drum_angles(robot: Robot, drum_angles) -> np.ndarray:
    """Paid-out lengths (branch order) from drum angles (drum order), shape (..., m) (m).

    Parameters
    ----------
    robot : Robot
        With a drum radius.
    drum_angles : array_like, shape (..., d)
        Drum angles theta in drum order (rad), from the home pose, positive paying out.

    Returns
    -------
    ndarray, shape (..., m)
        Paid-out cable lengths rho_i (m).

    Raises
    ------
    InputError
        The robot file gives no drum radius (:meth:`Robot.require`).
    """
    robot.require("paid-out lengths from drum angles", "drum_radius")
    th = _last_axis(drum_angles, robot.n_drums, "drum_angles")
    return robot.home_paid_out + (th * robot.drum_radius)[..., robot.drum_of_branch]


def paid_out_from_motor_angles(robot: Robot, motor_angles) -> np.ndarray:
    """Paid-out lengths (branch order) from motor angles, shape (..., m) (m).

    Parameters
    ----------
    robot : Robot
        With a drum radius.
    motor_angles : array_like, shape (..., k)
        Motor angles (rad) from the home pose.

    Returns
    -------
    ndarray, shape (..., m)
        Paid-out cable lengths rho_i (m).

    Raises
    ------
    InputError
        Naming ``motor_angles`` (as the caller knows it, see :func:`cablekit.budget.label`)
        and the first sample whose lengths overflow the float range; or the robot file
        gives no drum radius.
    """
    robot.require("paid-out lengths from motor angles", "drum_radius")
    th = np.asarray(motor_angles, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        target = paid_out_from_drum_angles(robot, th @ robot.drum_from_motor.T)
    bad = ~np.isfinite(target).all(axis=-1)
    if np.any(bad):
        k = np.unravel_index(int(np.argmax(bad)), bad.shape) if bad.ndim else ()
        where = f" at sample {', '.join(map(str, k))}" if len(k) else ""
        raise InputError(
            f"{label('motor_angles')}: {th[k].tolist()} rad{where} give paid-out cable "
            "lengths beyond the float range (the drum angles overflow); expected motor "
            "angles of a physical motion"
        )
    return target
