"""Calibration logs: what a robot records, read from CSV or from a MATLAB ``.mat`` struct.

CSV (a header row, one row per sample, SI units, angles in radians):

==========================  ============================================================
column                      meaning
==========================  ============================================================
``t``                       time (s), strictly increasing, without gaps (see below)
``motor_<name>``            each motor's angle from the home pose (rad); ``<name>`` alone
                            is accepted too, as in :func:`cablekit.trajectory.read_motor_log`
``roll, pitch, yaw``        optional IMU orientation, R = Rz(yaw) Ry(pitch) Rx(roll)
``qw, qx, qy, qz``          or the IMU orientation as a quaternion (scalar first)
``x, y, z``                 optional measured position of P in F0 (m), e.g. a laser tracker
``sigma_x, sigma_y,         optional standard deviation of each measured coordinate (m);
sigma_z``                   ``sigma_p`` gives one for all three
``tension_<cable>``         optional measured tension of each cable branch (N)
==========================  ============================================================

The IMU reports the orientation of its own frame; it is mounted on the platform with an
unknown rotation (a calibration parameter, :mod:`cablekit.calibration.identify`), so the
log holds what the sensor said, not the platform's orientation.

The ``.mat`` equivalent (``scipy.io.loadmat``) is one struct variable, named ``log`` (or
the file's only variable), with fields ``t`` (T), ``motor_angles`` (T, k) in the robot's
motor order (or one field ``motor_<name>`` per motor), and optionally ``rpy`` (T, 3) or
``quaternion`` (T, 4), ``position`` (T, 3), ``position_sigma`` (T, 3) and ``tensions``
(T, m) in the robot's branch order.

Problems each give one message naming the file and the channel: a missing motor channel,
motor or tension channels of another robot (their count), an incomplete orientation
(``roll`` without ``yaw``), times that do not increase, and gaps: a time step longer than
``max_gap`` (default: ten times the median step).
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..fileio import read_csv_table
from ..inputs import input_path, printable, read_bytes
from ..model.robot import Robot
from ..simulation.dynamics import rotation_from_quaternion
from ..spatial import rotation_from_rpy
from ..trajectory.reconstruct import check_increasing, motor_columns

__all__ = ["RobotLog", "read_log", "log_columns"]

GAP_FACTOR = 10.0
"""Default largest time step, in median steps, before a log counts as having a gap."""

_RPY = ("roll", "pitch", "yaw")
_QUAT = ("qw", "qx", "qy", "qz")
_XYZ = ("x", "y", "z")
_SIGMA = ("sigma_x", "sigma_y", "sigma_z")


@dataclass(frozen=True)
class RobotLog:
    """A calibration log (time first).

    Attributes
    ----------
    t : ndarray (T,)
        s.
    motor_angles : ndarray (T, k)
        rad, from the home pose, in the robot's motor order.
    imu_rotation : ndarray (T, 3, 3) or None
        What the IMU reported (its own frame in F0).
    position : ndarray (T, 3) or None
        Measured P in F0 (m).
    position_sigma : ndarray (T, 3) or None
        Standard deviation of each measured coordinate (m), when the log gives it.
    tensions : ndarray (T, m) or None
        Measured branch tensions (N), in the robot's branch order.
    source : str
        The file.
    """

    t: np.ndarray
    motor_angles: np.ndarray
    imu_rotation: np.ndarray | None = None
    position: np.ndarray | None = None
    position_sigma: np.ndarray | None = None
    tensions: np.ndarray | None = None
    source: str = "log"

    @property
    def n_samples(self) -> int:
        return int(self.t.size)

    @property
    def channels(self) -> tuple[str, ...]:
        """The optional channels present: ``imu``, ``position``, ``tensions``."""
        return tuple(
            n
            for n, v in (
                ("imu", self.imu_rotation),
                ("position", self.position),
                ("tensions", self.tensions),
            )
            if v is not None
        )

    def take(self, index) -> RobotLog:
        """The samples ``index`` (an index array or a boolean mask) as a new log."""

        def pick(v):
            return None if v is None else np.asarray(v)[index]

        return RobotLog(
            t=self.t[index],
            motor_angles=self.motor_angles[index],
            imu_rotation=pick(self.imu_rotation),
            position=pick(self.position),
            position_sigma=pick(self.position_sigma),
            tensions=pick(self.tensions),
            source=self.source,
        )


def read_log(path, robot: Robot, *, max_gap: float | None = None) -> RobotLog:
    """Read a calibration log, CSV or ``.mat`` (see the module docstring).

    Parameters
    ----------
    path : path-like
        A ``.csv`` or ``.mat`` file.
    robot : Robot
        The robot that wrote it (its motor and cable names name the channels).
    max_gap : float, optional
        Longest allowed time step (s); default ten times the median step. ``inf`` accepts
        any spacing (a log of separate static poses).

    Returns
    -------
    RobotLog

    Raises
    ------
    InputError
        The first problem, naming the file and the channel.
    """
    robot.require("a calibration log (motor angles)", "drum_radius")
    path = input_path(path, "calibration log")
    source = printable(str(path), 300)
    if str(path).lower().endswith(".mat"):
        cols = _mat_columns(path, robot, source)
        where = _sample_where
    else:
        cols = read_csv_table(path, required=("t",), any_of=True)
        where = _line_where
    return log_from_columns(cols, robot, source=source, max_gap=max_gap, where=where)


def _line_where(k: int) -> str:
    return f"line {k + 2}"


def _sample_where(k: int) -> str:
    return f"sample {k}"


def log_columns(robot: Robot) -> dict[str, str]:
    """Every column a log of ``robot`` may have, with its meaning.

    Parameters
    ----------
    robot : Robot
        Its motor and cable names name the channels.

    Returns
    -------
    dict of str -> str
    """
    cols = {"t": "time (s)"}
    cols.update({f"motor_{n}": f"motor {n} angle (rad)" for n in robot.motor_names})
    cols.update({n: "IMU roll/pitch/yaw (rad)" for n in _RPY})
    cols.update({n: "IMU quaternion, scalar first" for n in _QUAT})
    cols.update({n: "measured position of P (m)" for n in _XYZ})
    cols.update({n: "position standard deviation (m)" for n in (*_SIGMA, "sigma_p")})
    cols.update({f"tension_{n}": f"branch {n} tension (N)" for n in robot.cable_names})
    return cols


def log_from_columns(
    cols: dict, robot: Robot, *, source: str = "log", max_gap=None, where=_line_where
) -> RobotLog:
    """A :class:`RobotLog` from named columns (each shape (T,)), checked.

    Parameters
    ----------
    cols : dict of str -> array_like (T,)
        Column names as in a CSV log.
    robot : Robot
    source : str
        Named in messages.
    max_gap : float, optional
        See :func:`read_log`.
    where : callable
        Sample index -> place in the file, for messages.
    """
    cols = {k: np.asarray(v, dtype=float) for k, v in cols.items()}
    if "t" not in cols:
        raise InputError(f"{source}: missing channel 't' (time, s); the channels are {list(cols)}")
    T = cols["t"].size
    for k, v in cols.items():
        if v.shape != (T,):
            raise InputError(f"{source}: channel {k!r}: expected shape ({T},), got {v.shape}")
        if not np.all(np.isfinite(v)):
            i = int(np.flatnonzero(~np.isfinite(v))[0])
            raise InputError(f"{source}: {where(i)}, channel {k!r}: expected a finite number")
    _check_robot_channels(cols, robot, source)
    known = set(log_columns(robot)) | set(robot.motor_names)
    unknown = [k for k in cols if k not in known]
    if unknown:
        raise InputError(
            f"{source}: unknown channel(s) {unknown}; a log of {robot.name} has "
            f"{list(log_columns(robot))}"
        )
    angles = motor_columns(cols, robot, source)
    t = cols["t"]
    if T < 2:
        raise InputError(f"{source}: expected at least 2 samples, got {T}")
    if where is _line_where:
        check_increasing(t, source)
    else:
        steps = np.diff(t)
        if np.any(steps <= 0):
            k = int(np.argmax(steps <= 0)) + 1
            raise InputError(
                f"{source}: {where(k)}, channel 't': times must strictly increase, got "
                f"{t[k]} after {t[k - 1]}"
            )
    _check_gaps(t, max_gap, source, where)
    rot = _orientation(cols, source)
    pos = _group(cols, _XYZ, "position", source)
    sig = _group(cols, _SIGMA, "position uncertainty", source)
    if "sigma_p" in cols:
        if sig is not None:
            raise InputError(f"{source}: give sigma_p or sigma_x, sigma_y, sigma_z, not both")
        sig = np.repeat(cols["sigma_p"][:, None], 3, axis=1)
    if sig is not None:
        if pos is None:
            raise InputError(f"{source}: a position uncertainty without positions (x, y, z)")
        if np.any(sig <= 0):
            i = int(np.flatnonzero(np.any(sig <= 0, axis=1))[0])
            raise InputError(
                f"{source}: {where(i)}: position uncertainty: expected positive standard "
                f"deviations (m), got {sig[i].tolist()}"
            )
    tens = None
    names = [f"tension_{n}" for n in robot.cable_names]
    given = [n for n in names if n in cols]
    if given:
        if len(given) != len(names):
            missing = [n for n in names if n not in cols]
            raise InputError(
                f"{source}: tensions: missing channel(s) {missing}; give every branch's "
                "tension or none"
            )
        tens = np.stack([cols[n] for n in names], axis=-1)
    return RobotLog(
        t=t,
        motor_angles=angles,
        imu_rotation=rot,
        position=pos,
        position_sigma=sig,
        tensions=tens,
        source=source,
    )


def _check_robot_channels(cols, robot: Robot, source) -> None:
    """Motor or tension channels that name another robot's motors or cables."""
    for prefix, names, what in (
        ("motor_", robot.motor_names, "motors"),
        ("tension_", robot.cable_names, "cable branches"),
    ):
        chans = [k for k in cols if k.startswith(prefix)]
        foreign = [k for k in chans if k[len(prefix) :] not in names]
        if foreign:
            raise InputError(
                f"{source}: {len(chans)} {prefix}* channels ({', '.join(chans)}), but "
                f"{robot.name} has {len(names)} {what} ({', '.join(names)}): a log of "
                "another robot?"
            )


def _check_gaps(t, max_gap, source, where) -> None:
    steps = np.diff(t)
    if max_gap is None:
        max_gap = GAP_FACTOR * float(np.median(steps))
        why = f"ten times the median step of {np.median(steps):.6g} s"
    else:
        max_gap = float(max_gap)
        if not max_gap > 0:
            raise InputError(f"max_gap: expected a positive time (s), got {max_gap!r}")
        why = f"max_gap = {max_gap:.6g} s"
    big = steps > max_gap
    if np.any(big):
        k = int(np.argmax(big))
        raise InputError(
            f"{source}: {where(k + 1)}: a gap of {steps[k]:.6g} s in 't' after t = {t[k]:.6g} s "
            f"(longer than {why}); give max_gap to accept it"
        )


def _group(cols, names, what, source) -> np.ndarray | None:
    have = [n for n in names if n in cols]
    if not have:
        return None
    if len(have) != len(names):
        missing = [n for n in names if n not in cols]
        raise InputError(f"{source}: {what}: missing channel(s) {missing} beside {have}")
    return np.stack([cols[n] for n in names], axis=-1)


def _orientation(cols, source) -> np.ndarray | None:
    rpy = _group(cols, _RPY, "IMU orientation (roll, pitch, yaw)", source)
    quat = _group(cols, _QUAT, "IMU orientation (quaternion)", source)
    if rpy is not None and quat is not None:
        raise InputError(
            f"{source}: give the IMU orientation as roll, pitch, yaw or qw..qz, not both"
        )
    if rpy is not None:
        return rotation_from_rpy(rpy)
    if quat is None:
        return None
    norm = np.linalg.norm(quat, axis=-1)
    if np.any(norm < 1e-9):
        i = int(np.argmax(norm < 1e-9))
        raise InputError(f"{source}: sample {i}: quaternion of zero length")

    return rotation_from_quaternion(quat)


def _mat_columns(path, robot: Robot, source) -> dict:
    """The columns of a ``.mat`` log struct (see the module docstring)."""
    from scipy.io import loadmat

    data = read_bytes(path, what="calibration log")
    try:
        mat = loadmat(io.BytesIO(data), squeeze_me=True, simplify_cells=True)
    except Exception as exc:  # scipy raises ValueError, TypeError, MatReadError, ...
        raise InputError(f"{source}: not a MATLAB .mat file: {printable(str(exc), 120)}") from None
    names = [k for k in mat if not k.startswith("__")]
    if "log" in mat:
        log = mat["log"]
    elif len(names) == 1:
        log = mat[names[0]]
    else:
        raise InputError(f"{source}: expected one struct variable named 'log', got {names}")
    if not isinstance(log, dict):
        raise InputError(f"{source}: 'log' must be a struct, got {type(log).__name__}")
    cols: dict[str, np.ndarray] = {}
    matrices = {
        "motor_angles": [f"motor_{n}" for n in robot.motor_names],
        "rpy": list(_RPY),
        "quaternion": list(_QUAT),
        "position": list(_XYZ),
        "position_sigma": list(_SIGMA),
        "tensions": [f"tension_{n}" for n in robot.cable_names],
    }
    for key, value in log.items():
        try:
            v = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{source}: field {key!r}: expected numbers") from None
        if key in matrices:
            width = len(matrices[key])
            if v.ndim == 1 and width == 1:
                v = v[:, None]
            if v.ndim != 2 or v.shape[1] != width:
                what = {"motor_angles": "motors", "tensions": "cable branches"}.get(key)
                extra = (
                    f": {robot.name} has {width} {what} (a log of another robot?)" if what else ""
                )
                raise InputError(
                    f"{source}: field {key!r}: expected shape (T, {width}), got {v.shape}{extra}"
                )
            for j, n in enumerate(matrices[key]):
                cols[n] = v[:, j]
        else:
            cols[key] = np.atleast_1d(v)
    return cols
