"""Export of joint-space profiles for a real-time controller: CSV, MATLAB .mat, JSON.

One row per sample. Columns, in order (names ``<motor>`` from ``robot.motor_names``,
``<branch>`` from ``robot.cable_names``):

==================  ======  =====================================================
column              unit    meaning
==================  ======  =====================================================
t                   s       time
x, y, z             m       position of P in F0
alpha               rad     pulley angle (counter-clockwise about z1), only for a
                            robot with a pulley
qw, qx, qy, qz      1       platform orientation as a unit quaternion (w >= 0 on the
                            first sample, then continuous), spatial robots with a
                            trajectory with orientation
roll, pitch, yaw    rad     the same orientation, R = Rz(yaw) Ry(pitch) Rx(roll);
                            a planar robot has its one angle only (continuous, not
                            wrapped)
motor_<motor>       rad     motor angle from the home pose
rho_<branch>        m       paid-out cable length (positive paying out)
tension_<branch>    N       cable tension (when tensions were solved)
equilibrium         code    tension status of the sample (when tensions were
                            solved), a cablekit.kernels.status.Status code:
                            0 ok, 1 singular, 5 out-of-bounds, 6 infeasible,
                            7 non-finite; at 1 and 7 the tensions are
                            placeholder zeros, at 6 the least-norm equilibrium
                            (outside the limits), not a usable solution
==================  ======  =====================================================

With ``rates=True`` these follow:

==========================  ========  ==========================================
vx, vy, vz                  m/s       velocity of P
ax, ay, az                  m/s^2     acceleration of P
alpha_rate                  rad/s     pulley rate (with a pulley)
alpha_acceleration          rad/s^2   pulley acceleration (with a pulley)
omega_x, omega_y, omega_z   rad/s     platform angular velocity in F0 (with
                                      orientation; a planar robot: the normal one)
omega_dot_x, ..._z          rad/s^2   platform angular acceleration in F0
motor_rate_<motor>          rad/s     motor rate
motor_acceleration_<motor>  rad/s^2   motor acceleration
rho_rate_<branch>           m/s       cable speed
rho_acceleration_<branch>   m/s^2     cable acceleration
torque_<motor>              N m       motor torque (ideal transmission)
==========================  ========  ==========================================

Formats:

- CSV: a header row with the column names, then the numbers (``%.12g``).
- MATLAB ``.mat`` (v5, loads in MATLAB and ``scipy.io.loadmat``): a struct ``trajectory``
  with one column vector (T x 1) per column, a struct ``units`` (field -> unit string), a
  cell ``columns`` (n x 2: each column's name and its field), ``robot``, ``rate_hz`` and
  ``cablekit`` (a string naming the file's kind and the cablekit version). Field names are
  valid MATLAB identifiers of at most 31 characters (:func:`matlab_fields`): a prime in a
  branch name (``4'``) becomes ``p`` (``rho_4p``), accents are dropped, other invalid
  characters become ``_``, and a longer name is cut to 24 characters plus ``_`` and a
  6-digit hash of the whole name (``rho_upper_left_front_cab_3f2a1c``); names that would
  clash are told apart the same way.
- JSON: ``{"cablekit": {"kind": "trajectory", "version"}, "robot", "columns": [names],
  "units": {name: unit}, "data": {name: [values]}, "summary": {...}}``.

Every file is written atomically, and only where :func:`cablekit.fileio.check_output`
allows (an existing table is replaced only with ``force``, when cablekit wrote it).
"""

from __future__ import annotations

import hashlib
import io
import json
import re
import unicodedata
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import InputError
from ..fileio import atomic_path, atomic_write, to_jsonable
from ..kernels.status import codes as status_codes
from ..model.robot import ANGLE_ABOUT
from ..spatial import planar_angle, quaternion_from_rotation, rpy_from_rotation

__all__ = [
    "FORMATS",
    "profile_columns",
    "column_units",
    "MATLAB_NAME_MAX",
    "matlab_fields",
    "matlab_name",
    "save_profile",
    "write_csv",
    "write_mat",
    "write_json",
]

FORMATS = ("csv", "mat", "json")

_UNITS = {
    "t": "s",
    "x": "m",
    "y": "m",
    "z": "m",
    "alpha": "rad",
    "vx": "m/s",
    "vy": "m/s",
    "vz": "m/s",
    "ax": "m/s^2",
    "ay": "m/s^2",
    "az": "m/s^2",
    "alpha_rate": "rad/s",
    "alpha_acceleration": "rad/s^2",
    "qw": "1",
    "qx": "1",
    "qy": "1",
    "qz": "1",
    "roll": "rad",
    "pitch": "rad",
    "yaw": "rad",
    "omega_x": "rad/s",
    "omega_y": "rad/s",
    "omega_z": "rad/s",
    "omega_dot_x": "rad/s^2",
    "omega_dot_y": "rad/s^2",
    "omega_dot_z": "rad/s^2",
    "equilibrium": "code (0 ok, 1 singular, 5 out-of-bounds, 6 infeasible, 7 non-finite)",
}

_PREFIX_UNITS = (
    ("motor_rate_", "rad/s"),
    ("motor_acceleration_", "rad/s^2"),
    ("motor_", "rad"),
    ("rho_rate_", "m/s"),
    ("rho_acceleration_", "m/s^2"),
    ("rho_", "m"),
    ("tension_", "N"),
    ("torque_", "N m"),
)


def column_units(names) -> dict[str, str]:
    """The unit of each export column name.

    Parameters
    ----------
    names : iterable of str
        Export column names (:func:`profile_columns`).

    Returns
    -------
    dict of str -> str
    """
    out = {}
    for n in names:
        if n in _UNITS:
            out[n] = _UNITS[n]
            continue
        for prefix, unit in _PREFIX_UNITS:
            if n.startswith(prefix):
                out[n] = unit
                break
        else:
            raise InputError(f"column {n!r}: not a documented export column")
    return out


def profile_columns(profile, *, rates: bool = False) -> dict[str, np.ndarray]:
    """The export table of a :class:`~cablekit.trajectory.JointSpaceProfile`.

    Parameters
    ----------
    profile : JointSpaceProfile
        A profile of a robot with a drum radius.
    rates : bool
        Add the cable and motor rates and accelerations (module docstring).

    Returns
    -------
    dict of str -> ndarray (T,)
        In the documented column order.

    Raises
    ------
    InputError
        The robot file gives no drum radius (the motor columns need it).
    """
    r = profile.robot
    r.require("the export for a controller (motor angles)", "drum_radius")
    s = profile.sample
    cols: dict[str, np.ndarray] = {"t": s.t}
    for i, c in enumerate("xyz"):
        cols[c] = s.position[:, i]
    if r.has_loop:
        cols["alpha"] = s.alpha
    cols.update(orientation_columns(r, s))
    for k, n in enumerate(r.motor_names):
        cols[f"motor_{n}"] = profile.motor_angles[:, k]
    for i, n in enumerate(r.cable_names):
        cols[f"rho_{n}"] = profile.cable_lengths[:, i]
    if profile.tensions is not None:
        for i, n in enumerate(r.cable_names):
            cols[f"tension_{n}"] = profile.tensions[:, i]
        # A controller must be able to tell placeholder zeros from real tensions.
        cols["equilibrium"] = status_codes(profile.tension_status).astype(float)
    if rates:
        for i, c in enumerate("xyz"):
            cols[f"v{c}"] = s.velocity[:, i]
        for i, c in enumerate("xyz"):
            cols[f"a{c}"] = s.acceleration[:, i]
        if r.has_loop:
            cols["alpha_rate"] = s.alpha_rate
            cols["alpha_acceleration"] = s.alpha_acceleration
        if s.rotation is not None:
            axes = (r.plane_normal,) if r.motion == "planar" else (0, 1, 2)
            for j in axes:
                cols[f"omega_{'xyz'[j]}"] = s.angular_velocity[:, j]
            for j in axes:
                cols[f"omega_dot_{'xyz'[j]}"] = s.angular_acceleration[:, j]
        for k, n in enumerate(r.motor_names):
            cols[f"motor_rate_{n}"] = profile.motor_rates[:, k]
        for k, n in enumerate(r.motor_names):
            cols[f"motor_acceleration_{n}"] = profile.motor_accelerations[:, k]
        for i, n in enumerate(r.cable_names):
            cols[f"rho_rate_{n}"] = profile.cable_speeds[:, i]
        for i, n in enumerate(r.cable_names):
            cols[f"rho_acceleration_{n}"] = profile.cable_accelerations[:, i]
        if profile.motor_torques is not None:
            for k, n in enumerate(r.motor_names):
                cols[f"torque_{n}"] = profile.motor_torques[:, k]
    return cols


def orientation_columns(robot, sample) -> dict[str, np.ndarray]:
    """The orientation columns of a sample with rotation (none without): ``qw, qx, qy, qz``
    and ``roll, pitch, yaw`` for a spatial robot, the one angle of a planar one (unwrapped
    along time, so a turn of several revolutions reads as such)."""

    R = sample.rotation
    if R is None:
        return {}

    if robot.motion == "planar":
        k = robot.plane_normal
        return {ANGLE_ABOUT[k]: np.unwrap(planar_angle(R, k))}
    q = quaternion_from_rotation(R)
    # One sign along time (q and -q are the same rotation): no jumps for a controller.
    flip = np.cumsum(np.r_[0, np.einsum("ti,ti->t", q[1:], q[:-1]) < 0]) % 2 == 1
    q = np.where(flip[:, None], -q, q)
    rpy = rpy_from_rotation(R)
    out = {n: q[:, i] for i, n in enumerate(("qw", "qx", "qy", "qz"))}
    out.update({n: rpy[:, i] for i, n in enumerate(("roll", "pitch", "yaw"))})
    return out


MATLAB_NAME_MAX = 31
"""The longest field name MATLAB accepts (``namelengthmax``), and MAT v5 files store."""


def matlab_name(name: str) -> str:
    """A valid MATLAB identifier for a column name (``rho_4'`` -> ``rho_4p``), at most
    :data:`MATLAB_NAME_MAX` characters.

    A prime becomes ``p``; letters with accents lose them (``é`` -> ``e``); any other
    character that is not an ASCII letter, digit or ``_`` becomes ``_``; a name that does not
    start with a letter gets ``c_`` in front. A longer result keeps its first 24 characters
    and ends with ``_`` and 6 hexadecimal digits of a hash of the whole name, so it stays
    the same from run to run and differs between names that share their first characters.

    Parameters
    ----------
    name : str
        A column name.

    Returns
    -------
    str
    """
    ascii_ = unicodedata.normalize("NFKD", name.replace("'", "p"))
    ascii_ = "".join(ch for ch in ascii_ if not unicodedata.combining(ch))
    out = re.sub(r"[^0-9A-Za-z_]", "_", ascii_)
    if not out or not ("a" <= out[0].lower() <= "z"):
        out = "c_" + out
    if len(out) > MATLAB_NAME_MAX:
        out = out[:24] + "_" + _digest(name)
    return out


def _digest(name: str, salt: int = 0) -> str:
    return hashlib.sha256(f"{salt}:{name}".encode()).hexdigest()[:6]


def matlab_fields(names) -> dict[str, str]:
    """Valid, distinct MATLAB field names for column names, in order (see :func:`matlab_name`).

    A name that is already a valid field keeps it. Two names that would map to the same
    field (``rho_a-b`` and ``rho_a_b``, ``tension_é`` and ``tension_e``) are told apart
    deterministically: a name that is valid as it is keeps its field, then the first in
    order; each later one gets the hash ending of :func:`matlab_name` (salted again until
    it is free).

    Parameters
    ----------
    names : iterable of str
        Column names.

    Returns
    -------
    dict of str -> str
        The field of each name, in the order of ``names``.
    """
    names = list(names)
    fields: dict[str, str] = {}
    taken: set[str] = set()
    valid = [n for n in names if matlab_name(n) == n]
    for n in valid + [n for n in names if n not in set(valid)]:
        if n in fields:
            continue
        f = matlab_name(n)
        salt = 0
        while f in taken:
            salt += 1
            f = matlab_name(n)[:24] + "_" + _digest(n, salt)
        fields[n] = f
        taken.add(f)
    return {n: fields[n] for n in names}


def _table(cols: dict) -> np.ndarray:
    return np.column_stack([np.asarray(v, dtype=float) for v in cols.values()])


def write_csv(path, cols: dict, *, kind: str = "trajectory-csv", force: bool = False) -> Path:
    """Write columns as CSV (header row, ``%.12g``), atomically.

    Parameters
    ----------
    path : path-like
    cols : dict of str -> ndarray (T,)
    kind : str
        The output kind (:data:`cablekit.fileio.KINDS`): ``trajectory-csv`` or
        ``reconstruction-csv``.
    force : bool
        Replace an existing table of that kind written by cablekit.
    """
    buf = io.StringIO()
    buf.write(",".join(cols) + "\n")
    np.savetxt(buf, _table(cols), fmt="%.12g", delimiter=",")
    return atomic_write(path, buf.getvalue(), kind=kind, force=force)


def write_mat(
    path, cols: dict, *, robot: str = "", rate_hz: float | None = None, force: bool = False
) -> Path:
    """Write columns as a MATLAB struct of column vectors with units, atomically.

    The field names come from :func:`matlab_fields`; the cell ``columns`` gives, row by row,
    each column's name and its field (``{name, field}``, n x 2).

    Parameters
    ----------
    path : path-like
        The output ``.mat`` file.
    cols : dict of str -> array_like, shape (T,)
        The columns (:func:`profile_columns`), in order.
    robot : str
        The robot's name.
    rate_hz : float, optional
        The sample rate (Hz), NaN in the file when not given.
    force : bool
        Replace an existing trajectory MAT file.

    Returns
    -------
    Path
        ``path``.
    """
    from scipy.io import savemat

    fields = matlab_fields(cols)
    units = column_units(cols)
    struct = {fields[c]: np.asarray(v, dtype=float).reshape(-1, 1) for c, v in cols.items()}
    columns = np.empty((len(cols), 2), dtype=object)
    for i, c in enumerate(cols):
        columns[i] = c, fields[c]
    doc = {
        "cablekit": f"trajectory table, cablekit {_version()}",
        "trajectory": struct,
        "units": {fields[c]: units[c] for c in cols},
        "columns": columns,
        "robot": robot,
        "rate_hz": float("nan") if rate_hz is None else float(rate_hz),
    }
    with atomic_path(path, kind="trajectory-mat", force=force) as tmp:
        savemat(tmp, doc, appendmat=False, do_compression=True, oned_as="column")
    return Path(path)


def write_json(
    path, cols: dict, *, robot: str = "", summary: dict | None = None, force: bool = False
) -> Path:
    """Write columns, units and an optional summary as JSON, atomically.

    Parameters
    ----------
    path : path-like
        The output file.
    cols : dict of str -> array_like, shape (T,)
        The columns (:func:`profile_columns`), in order.
    robot : str
        The robot's name.
    summary : dict, optional
        Added as ``summary``.
    force : bool
        Replace an existing trajectory JSON file.

    Returns
    -------
    Path
        ``path``.
    """
    data = {}
    for c, v in cols.items():
        v = np.asarray(v, dtype=float)
        # tolist() is much faster than a recursive conversion; non-finite values become null.
        data[c] = v.tolist() if np.all(np.isfinite(v)) else to_jsonable(v)
    # The "cablekit" entry comes first: it marks the file as cablekit's (see output_kinds).
    doc = {
        "cablekit": {"kind": "trajectory", "version": _version()},
        "robot": robot,
        "columns": list(cols),
        "units": column_units(cols),
        "data": data,
    }
    if summary is not None:
        doc["summary"] = to_jsonable(summary)
    return atomic_write(path, json.dumps(doc, allow_nan=False), kind="trajectory-json", force=force)


def _version() -> str:

    return __version__


def _rate(profile) -> float | None:
    t = profile.sample.t
    if len(t) < 2:
        return None
    dt = np.diff(t)
    return float(1.0 / dt.mean()) if np.allclose(dt, dt[0], rtol=1e-6) else None


def save_profile(
    profile, path, *, format: str | None = None, rates: bool = False, force: bool = False
) -> Path:
    """Write a profile's export table to ``path``.

    Parameters
    ----------
    profile : JointSpaceProfile
    path : path-like
    format : {'csv', 'mat', 'json'}, optional
        Default: from the file suffix.
    rates : bool
        Add the rate, acceleration and torque columns.
    force : bool
        Replace an existing table of the same format written by cablekit (anything else
        at ``path`` is refused, see :func:`cablekit.fileio.check_output`).
    """
    path = Path(path)
    fmt = format or path.suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise InputError(f"format: expected one of {list(FORMATS)}, got {fmt!r}")
    cols = profile_columns(profile, rates=rates)
    name = profile.robot.name
    if fmt == "csv":
        return write_csv(path, cols, force=force)
    if fmt == "mat":
        return write_mat(path, cols, robot=name, rate_hz=_rate(profile), force=force)
    return write_json(path, cols, robot=name, summary=profile.summary(), force=force)
