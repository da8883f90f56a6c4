"""Waypoint files (CSV or YAML) for user trajectories.

A waypoint file lists times and poses; consecutive waypoints are joined by quintic
segments. By default the platform is at rest at every waypoint (zero velocity and
acceleration, as in the paper's experiments); velocities and accelerations may be given.

CSV: a header row, then one row per waypoint::

    t,x,y,z,alpha
    0,0,0,1.0,0
    10,0,0,1.4,0
    20,0,0,1.4,6.283185307179586

Required columns: ``t`` (s), ``x``, ``y``, ``z`` (m). Optional: ``alpha`` (rad, the
pulley angle: only for a robot with a pulley; default 0), ``vx, vy, vz`` (m/s),
``alpha_rate`` (rad/s), ``ax, ay, az`` (m/s^2), ``alpha_acceleration`` (rad/s^2); a missing
optional column means zero. For a platform that rotates (motion ``spatial`` or ``planar``),
the orientation in one of the forms of :mod:`cablekit.orientation` (``roll, pitch, yaw``;
``qw, qx, qy, qz``; ``r11 .. r33``; ``euler1..3`` with a sequence; a planar body's one
angle), and optionally ``omega_x, omega_y, omega_z`` (rad/s) and ``omega_dot_x,
omega_dot_y, omega_dot_z`` (rad/s^2), the angular velocity and acceleration in F0 (default
zero). The rotation is interpolated on SO(3) (:mod:`.polynomial`).

YAML::

    name: square            # optional
    waypoints:
      - {t: 0, position: [0, 0, 1.0], alpha: 0}
      - {t: 10, position: [0, 0, 1.4], alpha: 0, velocity: [0, 0, 0], alpha_rate: 0}

Per waypoint: ``t`` and ``position`` (3 numbers) required; ``alpha``, ``velocity``,
``acceleration`` (3 numbers), ``alpha_rate``, ``alpha_acceleration`` optional; the
orientation as ``rpy`` (3 numbers), ``quaternion`` ([w, x, y, z]), ``rotation`` (3 rows of
3), ``euler`` (3 angles, with a top-level ``euler: SEQUENCE``) or a planar body's angle
(``yaw``, ``pitch`` or ``roll``), with ``angular_velocity`` and ``angular_acceleration``
(3 numbers, F0). A top-level ``degrees: true`` reads every angle in degrees.

Errors name the file, the line or the waypoint and the field.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..fileio import read_csv_table
from ..inputs import input_path, path_kind, printable, read_yaml, text_problem
from ..orientation import ORIENTATION_COLUMNS, rotations_from_columns
from .polynomial import SegmentError, Trajectory

__all__ = [
    "CSV_REQUIRED",
    "CSV_OPTIONAL",
    "RATE_COLUMNS",
    "load_waypoints",
    "waypoints_from_table",
]

CSV_REQUIRED = ("t", "x", "y", "z")
RATE_COLUMNS = (
    "omega_x",
    "omega_y",
    "omega_z",
    "omega_dot_x",
    "omega_dot_y",
    "omega_dot_z",
)
"""Angular velocity (rad/s) and acceleration (rad/s^2) of the platform in F0."""
ALPHA_COLUMNS = ("alpha", "alpha_rate", "alpha_acceleration")
CSV_OPTIONAL = (
    ("alpha", "vx", "vy", "vz", "alpha_rate", "ax", "ay", "az", "alpha_acceleration")
    + ORIENTATION_COLUMNS
    + RATE_COLUMNS
)


def load_waypoints(path, robot=None, *, euler: str | None = None, degrees: bool = False):
    """Read a CSV (``.csv``) or YAML (``.yaml``/``.yml``) waypoint file into a trajectory.

    Parameters
    ----------
    path : path-like
    robot : Robot, optional
        The robot the trajectory is for: an ``alpha`` column is refused when it has no
        pulley, an orientation when its platform does not rotate, and a planar body takes
        its one angle. Without a robot the file is read as it is.
    euler : str, optional
        The Euler sequence of the columns ``euler1..3``
        (:data:`cablekit.spatial.EULER_SEQUENCES`).
    degrees : bool
        Orientation angles in degrees (default radians).

    Returns
    -------
    Trajectory
        With the platform's rotation when the file gives an orientation.

    Raises
    ------
    InputError
        A missing column or field, a value that is not a finite number, times that do not
        strictly increase, fewer than two waypoints, a column the robot cannot take; naming
        the file and the place.
    """
    path = input_path(path, "waypoint file")
    if path_kind(path) in ("missing", "broken symbolic link"):
        raise InputError(f"{printable(path, 300)}: no such waypoint file")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        cols = read_csv_table(path, required=CSV_REQUIRED, optional=CSV_OPTIONAL)
        return waypoints_from_table(
            cols, source=str(path), first_line=2, robot=robot, euler=euler, degrees=degrees
        )
    if suffix in (".yaml", ".yml"):
        return _from_yaml(path, robot, euler, degrees)
    raise InputError(f"{path}: expected a .csv, .yaml or .yml waypoint file, got {suffix!r}")


def waypoints_from_table(
    cols: dict,
    *,
    source: str = "waypoints",
    first_line: int | None = None,
    name: str = "",
    robot=None,
    euler: str | None = None,
    degrees: bool = False,
) -> Trajectory:
    """A trajectory from waypoint columns (see the CSV format above).

    Parameters
    ----------
    cols : dict of str -> array_like (N,)
    source : str
        For error messages.
    first_line : int, optional
        File line of the first waypoint (errors then cite lines, else waypoint indices).
    name : str
        The trajectory's name.
    robot, euler, degrees
        As :func:`load_waypoints`.
    """
    missing = [c for c in CSV_REQUIRED if c not in cols]
    if missing:
        raise InputError(f"{source}: missing column(s) {missing}")
    t = np.asarray(cols["t"], dtype=float)
    n = t.size

    def where(k):
        return f"line {first_line + k}" if first_line is not None else f"waypoint {k}"

    if n < 2:
        raise InputError(f"{source}: expected at least 2 waypoints, got {n}")
    if robot is not None and not robot.has_loop:
        given = [c for c in ALPHA_COLUMNS if c in cols]
        if given:
            raise InputError(
                f"{source}: column {given[0]!r}: {robot.name} has no pulley, so its "
                "waypoints take no alpha; remove the column"
            )
    if "alpha" not in cols:
        cols = {**cols, "alpha": np.zeros(n)}
    for c, v in cols.items():
        v = np.asarray(v, dtype=float)
        bad = ~np.isfinite(v)
        if bad.any():
            k = int(np.argmax(bad))
            raise InputError(f"{source}: {where(k)}, column {c!r}: expected a finite number")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise InputError(
            f"{source}: {where(k)}, column 't': times must strictly increase, got {t[k]} "
            f"after {t[k - 1]}"
        )

    def stack(names):
        if not any(c in cols for c in names):
            return None
        return np.stack([np.asarray(cols.get(c, np.zeros(n)), dtype=float) for c in names], -1)

    R, angle = rotations_from_columns(
        cols, n, robot, source=source, euler=euler, degrees=degrees, turns=True
    )
    rates = [c for c in RATE_COLUMNS if c in cols]
    if rates and R is None:
        raise InputError(
            f"{source}: column {rates[0]!r}: an angular rate needs an orientation "
            "(roll, pitch, yaw; qw, qx, qy, qz; ...)"
        )
    extra = {}
    if R is not None:
        w = stack(RATE_COLUMNS[:3])
        dw = stack(RATE_COLUMNS[3:])
        if robot is not None and robot.motion == "planar" and rates:
            k = robot.plane_normal
            for arr, names in ((w, RATE_COLUMNS[:3]), (dw, RATE_COLUMNS[3:])):
                off = [names[j] for j in range(3) if j != k and arr is not None and arr[:, j].any()]
                if off:
                    raise InputError(
                        f"{source}: column {off[0]!r}: {robot.name} turns about "
                        f"{'xyz'[k]} only; its angular rates are along {'xyz'[k]}"
                    )
        changes = None
        if angle is not None:
            # A planar body turns by the angle given, even beyond pi between waypoints.
            changes = np.zeros((n - 1, 3))
            changes[:, robot.plane_normal] = np.diff(angle)
        extra = dict(
            rotations=R, angular_velocities=w, angular_accelerations=dw, rotation_changes=changes
        )
    q = stack(("x", "y", "z", "alpha"))
    v = stack(("vx", "vy", "vz", "alpha_rate"))
    a = stack(("ax", "ay", "az", "alpha_acceleration"))
    try:
        return Trajectory.from_waypoints(t, q, velocities=v, accelerations=a, name=name, **extra)
    except SegmentError as exc:
        k = (exc.index or 0) + 1
        raise InputError(f"{source}: {where(k)}, column 't': {exc.reason}") from None


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(f"{where}: expected a number, got {printable(repr(value), 60)}")
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{where}: expected a finite number, got {printable(repr(value), 60)}")
    return v


def _vector(value, where: str) -> list[float]:
    if not isinstance(value, list | tuple) or len(value) != 3:
        got = f"{len(value)} numbers" if isinstance(value, list | tuple) else repr(value)
        raise InputError(f"{where}: expected 3 numbers [x, y, z], got {got}")
    return [_number(x, f"{where}[{i}]") for i, x in enumerate(value)]


POSE_FIELDS = frozenset(("alpha", "rpy", "euler", "quaternion", "rotation", "roll", "pitch", "yaw"))
"""The fields every waypoint of a YAML file gives alike (the others default to zero)."""


def _from_yaml(path: Path, robot, euler, degrees) -> Trajectory:
    # The safe loader: no tags, no dates (2021-02-30 is text, refused below as a time),
    # bounded aliases and nesting, integers within the float range.
    doc = read_yaml(path, what="waypoint file")
    stem, path = path.stem, printable(path, 300)
    if not isinstance(doc, dict) or "waypoints" not in doc:
        raise InputError(f"{path}: expected a mapping with a 'waypoints' list")
    unknown = set(doc) - {"name", "description", "waypoints", "euler", "degrees"}
    if unknown:
        raise InputError(f"{path}: unknown key(s) {sorted(unknown, key=str)}")
    if "euler" in doc:
        if euler is not None and doc["euler"] != euler:
            raise InputError(
                f"{path}: euler: the file says {doc['euler']!r}, the command {euler!r}"
            )
        euler = doc["euler"]
        if not isinstance(euler, str):
            raise InputError(f"{path}: euler: expected a sequence such as ZYX, got {euler!r}")
    if "degrees" in doc:
        if not isinstance(doc["degrees"], bool):
            raise InputError(f"{path}: degrees: expected true or false, got {doc['degrees']!r}")
        degrees = degrees or doc["degrees"]
    wps = doc["waypoints"]
    if not isinstance(wps, list):
        raise InputError(f"{path}: waypoints: expected a list, got {type(wps).__name__}")
    vectors = {
        "position": ("x", "y", "z"),
        "velocity": ("vx", "vy", "vz"),
        "acceleration": ("ax", "ay", "az"),
        "rpy": ("roll", "pitch", "yaw"),
        "euler": ("euler1", "euler2", "euler3"),
        "angular_velocity": RATE_COLUMNS[:3],
        "angular_acceleration": RATE_COLUMNS[3:],
    }
    scalars = ("t", "alpha", "alpha_rate", "alpha_acceleration", "roll", "pitch", "yaw")
    allowed = set(vectors) | set(scalars) | {"quaternion", "rotation"}
    cols: dict[str, list[float]] = {}
    for k, wp in enumerate(wps):
        at = f"{path}: waypoints[{k}]"
        if not isinstance(wp, dict):
            raise InputError(f"{at}: expected a mapping, got {printable(repr(wp), 60)}")
        extra = set(wp) - allowed
        if extra:
            raise InputError(
                f"{at}: unknown field(s) {sorted(extra, key=str)}; expected {sorted(allowed)}"
            )
        for req in ("t", "position"):
            if req not in wp:
                raise InputError(f"{at}: missing field {req!r}")
        if k and set(wp) & POSE_FIELDS != set(wps[0]) & POSE_FIELDS:
            raise InputError(
                f"{at}: expected the pose fields of waypoints[0] "
                f"{sorted(set(wps[0]) & POSE_FIELDS, key=str)}, got "
                f"{sorted(set(wp) & POSE_FIELDS, key=str)}"
            )
        row: dict[str, float] = {}
        for key, value in wp.items():
            if key in vectors:
                names = vectors[key]
                for c, x in zip(names, _vector(value, f"{at}.{key}"), strict=True):
                    row[c] = x
            elif key == "quaternion":
                for c, x in zip(
                    ("qw", "qx", "qy", "qz"), _numbers(value, 4, f"{at}.quaternion"), strict=True
                ):
                    row[c] = x
            elif key == "rotation":
                if not isinstance(value, list | tuple) or len(value) != 3:
                    raise InputError(f"{at}.rotation: expected 3 rows of 3 numbers")
                for i, rw in enumerate(value):
                    for j, x in enumerate(_numbers(rw, 3, f"{at}.rotation[{i}]")):
                        row[f"r{i + 1}{j + 1}"] = x
            else:
                row[key] = _number(value, f"{at}.{key}")
        for c, x in row.items():
            cols.setdefault(c, [0.0] * k).append(x)
        for c in cols:
            if len(cols[c]) < k + 1:
                cols[c].append(0.0)
    name = doc.get("name", "") or stem
    if not isinstance(name, str | int) or isinstance(name, bool):
        raise InputError(f"{path}: name: expected a name, got {printable(repr(name), 60)}")
    name = str(name)
    bad = text_problem(name, name=True)
    if bad:
        raise InputError(f"{path}: name: a name may not contain a {bad}")
    return waypoints_from_table(
        {c: np.asarray(v) for c, v in cols.items()},
        source=f"{path}: waypoints",
        name=name,
        robot=robot,
        euler=euler,
        degrees=degrees,
    )


def _numbers(value, n: int, where: str) -> list[float]:
    if not isinstance(value, list | tuple) or len(value) != n:
        got = f"{len(value)} numbers" if isinstance(value, list | tuple) else repr(value)
        raise InputError(f"{where}: expected {n} numbers, got {got}")
    return [_number(x, f"{where}[{i}]") for i, x in enumerate(value)]
