"""Orientations as users write them: roll-pitch-yaw, any Euler sequence, quaternions,
rotation matrices, in radians or degrees; checked against what the robot's platform can do.

One reader for every input that carries an orientation (pose CSVs and the CLI's pose
options, waypoint files, a robot file's ``home``), so that they accept the same forms:

- roll-pitch-yaw: columns ``roll, pitch, yaw``, ``R = Rz(yaw) Ry(pitch) Rx(roll)``;
- an Euler sequence: columns ``euler1, euler2, euler3`` with a sequence (``--euler ZYX``),
  :func:`cablekit.spatial.rotation_from_euler`;
- a quaternion: columns ``qw, qx, qy, qz``, unit ``[w, x, y, z]`` (normalised);
- a rotation matrix: columns ``r11, r12, ..., r33`` (row, column), F1 in F0;
- a planar body's one angle: ``yaw`` in x-y, ``pitch`` in x-z, ``roll`` in y-z, a turn
  about the plane's normal.

Angles are radians unless ``degrees`` is set; an orientation angle above 2 pi in magnitude
given in radians is refused with a hint to ``--degrees`` (it is almost always a value in
degrees). A robot whose orientation is fixed (``translational``, ``point``,
``planar-point``) takes no orientation at all: it is refused with the reason.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError
from .model.robot import ANGLE_ABOUT, Robot
from .spatial import (
    check_euler_sequence,
    check_rotation,
    rotation_from_euler,
    rotation_from_quaternion,
    rotation_from_rpy,
)

__all__ = [
    "RPY_COLUMNS",
    "EULER_COLUMNS",
    "QUATERNION_COLUMNS",
    "MATRIX_COLUMNS",
    "ORIENTATION_COLUMNS",
    "TWO_PI",
    "check_angles",
    "check_robot_rotation",
    "rotation_from_options",
    "rotation_from_angles",
    "rotations_from_columns",
    "robot_rotates",
    "held_rotation",
]

RPY_COLUMNS = ("roll", "pitch", "yaw")
EULER_COLUMNS = ("euler1", "euler2", "euler3")
QUATERNION_COLUMNS = ("qw", "qx", "qy", "qz")
MATRIX_COLUMNS = tuple(f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))
ORIENTATION_COLUMNS = RPY_COLUMNS + EULER_COLUMNS + QUATERNION_COLUMNS + MATRIX_COLUMNS
"""Every column name that gives an orientation."""

TWO_PI = 2.0 * np.pi
QUATERNION_NORM_TOLERANCE = 1e-3
"""A given quaternion's norm may differ from 1 by this much (rounded values); it is then
normalised. Beyond it the numbers are not a unit quaternion and are refused."""


def robot_rotates(robot: Robot) -> bool:
    """True when the platform's orientation is a coordinate (``spatial``, ``planar``).

    Parameters
    ----------
    robot : Robot
    """
    return robot.motion in ("spatial", "planar")


def held_rotation(robot: Robot) -> np.ndarray | None:
    """The rotation (3, 3) a turning platform holds along a trajectory that gives none.

    Its home rotation (the robot file's ``home``): a motion given by positions only keeps
    the platform as it stands at home. None when the platform does not turn (its
    orientation is R = I by its mechanism or it is a point) or when the home rotation is
    R = I itself (nothing to hold: the locked-orientation paths apply).

    Parameters
    ----------
    robot : Robot
    """
    if not robot_rotates(robot):
        return None
    R = np.asarray(robot.home_rotation, dtype=float)
    return None if np.array_equal(R, np.eye(3)) else R


def check_angles(angles, name: str, *, degrees: bool = False) -> np.ndarray:
    """Angles in radians: converted from degrees when ``degrees``; in radians, a magnitude
    above 2 pi is refused with a hint to ``--degrees``.

    Parameters
    ----------
    angles : array_like, shape (...)
        (rad, or degrees with ``degrees``).
    name : str
        The argument, column or field named in the error.
    degrees : bool
    """
    a = np.asarray(angles, dtype=float)
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite angles, got NaN or infinity")
    if degrees:
        return np.radians(a)
    big = np.abs(a) > TWO_PI * (1 + 1e-12)
    if np.any(big):
        v = float(a[big].flat[0]) if a.ndim else float(a)
        raise InputError(
            f"{name}: {v:g} rad is more than a full turn (2 pi = 6.283 rad); angles are in "
            "radians: give --degrees (or degrees: true) if these are degrees"
        )
    return a


def rotation_from_angles(angles, *, euler: str | None = None) -> np.ndarray:
    """Rotations (..., 3, 3) from three angles (rad).

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        (rad).
    euler : str, optional
        The Euler sequence; None or ``xyz``: roll, pitch, yaw.
    """
    if euler is None or euler == "xyz":
        return rotation_from_rpy(angles)
    return rotation_from_euler(angles, check_euler_sequence(euler, "--euler"))


def _present(cols, names):
    return [c for c in names if c in cols]


def rotations_from_columns(
    cols: dict,
    n: int,
    robot: Robot | None,
    *,
    source: str,
    euler: str | None = None,
    degrees: bool = False,
    turns: bool = False,
):
    """The orientation given by a table's columns (see the module docstring).

    Parameters
    ----------
    cols : dict of str -> ndarray (n,)
    n : int
        Rows.
    robot : Robot or None
        Checks that the platform can take the orientation; None: no check (spatial).
    source : str
        Named in errors (the file).
    euler : str, optional
        The Euler sequence of the columns ``euler1..3`` (:data:`cablekit.spatial.EULER_SEQUENCES`).
    degrees : bool
        Angles in degrees.
    turns : bool
        A planar robot's angle may exceed a full turn (a trajectory that turns several
        times); otherwise it is checked like the other angles.

    Returns
    -------
    rotations : ndarray (n, 3, 3) or None
        None when the table gives no orientation.
    planar_angle : ndarray (n,) or None
        The planar body's angle (rad) as given (not wrapped), for a planar robot.
    """
    groups = {
        "roll, pitch, yaw": _present(cols, RPY_COLUMNS),
        "euler1, euler2, euler3": _present(cols, EULER_COLUMNS),
        "qw, qx, qy, qz": _present(cols, QUATERNION_COLUMNS),
        "r11 ... r33": _present(cols, MATRIX_COLUMNS),
    }
    given = {k: v for k, v in groups.items() if v}
    if euler is not None:
        check_euler_sequence(euler, "--euler")
    if not given:
        return None, None
    first = next(iter(given.values()))[0]
    if robot is not None and not robot_rotates(robot):
        held = ", held at R = I by its mechanism" if robot.motion == "translational" else ""
        raise InputError(
            f"{source}: column {first!r}: {robot.name} has a fixed orientation (motion "
            f"{robot.motion!r}{held}); remove the orientation columns"
        )
    if len(given) > 1:
        raise InputError(
            f"{source}: orientation given twice ({' and '.join(given)}); give one form"
        )
    ((form, present),) = given.items()
    if robot is not None and robot.motion == "planar":
        k = robot.plane_normal
        angle = ANGLE_ABOUT[k]
        if form != "roll, pitch, yaw" or present != [angle]:
            other = [c for c in present if c != angle] or present
            raise InputError(
                f"{source}: column {other[0]!r}: {robot.name} is planar ({robot.plane} plane) "
                f"and turns about {'xyz'[k]} only; give its angle in the column {angle!r} alone"
            )
        a = np.asarray(cols[angle], dtype=float)
        if turns:
            a = np.radians(a) if degrees else a
            if not np.all(np.isfinite(a)):
                raise InputError(f"{source}: column {angle!r}: expected finite angles")
        else:
            a = check_angles(a, f"{source}: column {angle!r}", degrees=degrees)
        rpy = np.zeros((n, 3))
        rpy[:, k] = a
        return rotation_from_rpy(rpy), a
    if form == "roll, pitch, yaw":
        if euler not in (None, "xyz"):
            raise InputError(
                f"{source}: columns roll, pitch, yaw are the xyz (roll-pitch-yaw) angles; with "
                f"the Euler sequence {euler!r} give the columns euler1, euler2, euler3"
            )
        missing = [c for c in RPY_COLUMNS if c not in cols]
        if missing:
            raise InputError(
                f"{source}: missing column(s) {missing}: give all of roll, pitch, yaw or none"
            )
        ang = np.stack([cols[c] for c in RPY_COLUMNS], axis=-1)
        ang = check_angles(ang, f"{source}: columns roll, pitch, yaw", degrees=degrees)
        return rotation_from_rpy(ang), None
    if form == "euler1, euler2, euler3":
        if euler is None:
            raise InputError(
                f"{source}: columns euler1, euler2, euler3 need an Euler sequence (--euler, "
                "e.g. ZYX or zxz)"
            )
        missing = [c for c in EULER_COLUMNS if c not in cols]
        if missing:
            raise InputError(f"{source}: missing column(s) {missing} of the Euler angles")
        ang = np.stack([cols[c] for c in EULER_COLUMNS], axis=-1)
        ang = check_angles(ang, f"{source}: columns euler1, euler2, euler3", degrees=degrees)
        return rotation_from_euler(ang, euler), None
    if form == "qw, qx, qy, qz":
        missing = [c for c in QUATERNION_COLUMNS if c not in cols]
        if missing:
            raise InputError(f"{source}: missing column(s) {missing} of the quaternion")
        q = np.stack([cols[c] for c in QUATERNION_COLUMNS], axis=-1)
        return quaternion_rotations(q, f"{source}: columns qw, qx, qy, qz"), None
    missing = [c for c in MATRIX_COLUMNS if c not in cols]
    if missing:
        raise InputError(f"{source}: missing column(s) {missing} of the rotation matrix")
    R = np.stack([cols[c] for c in MATRIX_COLUMNS], axis=-1).reshape(n, 3, 3)
    return check_rotation(R, f"{source}: columns r11 ... r33"), None


def quaternion_rotations(q, name: str) -> np.ndarray:
    """Rotations of given quaternions ``[w, x, y, z]``, shape (..., 3, 3); a norm away from 1
    by more than :data:`QUATERNION_NORM_TOLERANCE` is refused, naming ``name``."""
    q = np.asarray(q, dtype=float)
    if not np.all(np.isfinite(q)):
        raise InputError(f"{name}: expected finite numbers")
    with np.errstate(over="ignore"):
        # A component of 1e308 squares to inf: the norm is inf, refused below, no warning.
        norm = np.linalg.norm(q, axis=-1)
    bad = np.abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE
    if np.any(bad):
        raise InputError(
            f"{name}: expected a unit quaternion [w, x, y, z], got one of norm "
            f"{float(norm[bad].flat[0]):.6g}"
        )
    return rotation_from_quaternion(q)


def check_robot_rotation(robot: Robot, R, name: str):
    """``R`` if the robot's platform can take it: none but the identity for a fixed
    orientation, a turn about the plane's normal for a planar body.

    Parameters
    ----------
    robot : Robot
    R : array_like, shape (..., 3, 3), or None
    name : str
        The argument or file named in the error.
    """
    if R is None:
        return None
    R = np.asarray(R, dtype=float)
    off_identity = np.abs(R - np.eye(3)).max() > 1e-12 if R.size else False
    if not robot_rotates(robot):
        if off_identity:
            raise InputError(
                f"{name}: {robot.name} has a fixed orientation (motion {robot.motion!r}); "
                "give no orientation (the tilt of a real platform is the simulation's business)"
            )
        return R
    if robot.motion == "planar":
        k = robot.plane_normal
        off = [j for j in range(3) if j != k]
        tilt = np.abs(R[..., off, k]).max() if R.size else 0.0
        if tilt > 1e-9:
            raise InputError(
                f"{name}: {robot.name} is planar ({robot.plane} plane) and turns about "
                f"{'xyz'[k]} only; got a rotation about another axis"
            )
    return R


def rotation_from_options(
    robot: Robot,
    *,
    rpy=None,
    quaternion=None,
    rotation=None,
    euler: str | None = None,
    degrees: bool = False,
):
    """The rotation (3, 3) given by the CLI's pose options, or None (at most one form).

    Parameters
    ----------
    robot : Robot
    rpy : sequence of 3 float, optional
        ``--rpy``: the three angles of ``euler`` (default roll, pitch, yaw) (rad; degrees
        with ``degrees``).
    quaternion : sequence of 4 float, optional
        ``--quaternion`` W X Y Z.
    rotation : sequence of 9 float, optional
        ``--rotation``, row by row.
    euler : str, optional
        ``--euler``, one of :data:`cablekit.spatial.EULER_SEQUENCES`.
    degrees : bool
        ``--degrees``.
    """
    given = [
        n
        for n, v in (("--rpy", rpy), ("--quaternion", quaternion), ("--rotation", rotation))
        if v is not None
    ]
    if euler is not None:
        check_euler_sequence(euler, "--euler")
    if len(given) > 1:
        raise InputError(f"give one orientation, not {' and '.join(given)}")
    if not given:
        if euler is not None:
            raise InputError("--euler: give the three angles with --rpy A B C")
        return None
    if rpy is not None:
        ang = check_angles(rpy, "--rpy", degrees=degrees)
        R = rotation_from_angles(ang, euler=euler)
    elif quaternion is not None:
        R = quaternion_rotations(quaternion, "--quaternion")
    else:
        R = check_rotation(np.asarray(rotation, dtype=float).reshape(3, 3), "--rotation")
    return check_robot_rotation(robot, R, given[0])
