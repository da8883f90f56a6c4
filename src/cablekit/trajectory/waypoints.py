"""Waypoint files (CSV or YAML) for user trajectories.

A waypoint file lists times and poses; consecutive waypoints are joined by quintic
segments. By default the platform is at rest at every waypoint (zero velocity and
acceleration, as in the paper's experiments); velocities and accelerations may be given.

CSV: a header row, then one row per waypoint::

    t,x,y,z,alpha
    0,0,0,1.0,0
    10,0,0,1.4,0
    20,0,0,1.4,6.283185307179586

Required columns: ``t`` (s), ``x``, ``y``, ``z`` (m), ``alpha`` (rad). Optional:
``vx, vy, vz`` (m/s), ``alpha_rate`` (rad/s), ``ax, ay, az`` (m/s^2),
``alpha_acceleration`` (rad/s^2); a missing optional column means zero.

YAML::

    name: square            # optional
    waypoints:
      - {t: 0, position: [0, 0, 1.0], alpha: 0}
      - {t: 10, position: [0, 0, 1.4], alpha: 0, velocity: [0, 0, 0], alpha_rate: 0}

Per waypoint: ``t``, ``position`` (3 numbers) and ``alpha`` required; ``velocity``,
``acceleration`` (3 numbers), ``alpha_rate``, ``alpha_acceleration`` optional.

Errors name the file, the line or the waypoint and the field.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..fileio import read_csv_table
from ..inputs import input_path, path_kind, printable, read_yaml, text_problem
from .polynomial import SegmentError, Trajectory

__all__ = ["CSV_REQUIRED", "CSV_OPTIONAL", "load_waypoints", "waypoints_from_table"]

CSV_REQUIRED = ("t", "x", "y", "z", "alpha")
CSV_OPTIONAL = ("vx", "vy", "vz", "alpha_rate", "ax", "ay", "az", "alpha_acceleration")


def load_waypoints(path) -> Trajectory:
    """Read a CSV (``.csv``) or YAML (``.yaml``/``.yml``) waypoint file into a trajectory.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    Trajectory

    Raises
    ------
    InputError
        A missing column or field, a value that is not a finite number, times that do not
        strictly increase, fewer than two waypoints; naming the file and the place.
    """
    path = input_path(path, "waypoint file")
    if path_kind(path) in ("missing", "broken symbolic link"):
        raise InputError(f"{printable(path, 300)}: no such waypoint file")
    suffix = path.suffix.lower()
    if suffix == ".csv":
        cols = read_csv_table(path, required=CSV_REQUIRED, optional=CSV_OPTIONAL)
        return waypoints_from_table(cols, source=str(path), first_line=2)
    if suffix in (".yaml", ".yml"):
        return _from_yaml(path)
    raise InputError(f"{path}: expected a .csv, .yaml or .yml waypoint file, got {suffix!r}")


def waypoints_from_table(
    cols: dict, *, source: str = "waypoints", first_line: int | None = None, name: str = ""
) -> Trajectory:
    """A trajectory from waypoint columns (see the CSV format above).

    Parameters
    ----------
    cols : dict of str -> array_like (N,)
    source : str
        For error messages.
    first_line : int, optional
        File line of the first waypoint (errors then cite lines, else waypoint indices).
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

    q = stack(("x", "y", "z", "alpha"))
    v = stack(("vx", "vy", "vz", "alpha_rate"))
    a = stack(("ax", "ay", "az", "alpha_acceleration"))
    try:
        return Trajectory.from_waypoints(t, q, velocities=v, accelerations=a, name=name)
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


def _from_yaml(path: Path) -> Trajectory:
    # The safe loader: no tags, no dates (2021-02-30 is text, refused below as a time),
    # bounded aliases and nesting, integers within the float range.
    doc = read_yaml(path, what="waypoint file")
    stem, path = path.stem, printable(path, 300)
    if not isinstance(doc, dict) or "waypoints" not in doc:
        raise InputError(f"{path}: expected a mapping with a 'waypoints' list")
    unknown = set(doc) - {"name", "description", "waypoints"}
    if unknown:
        raise InputError(f"{path}: unknown key(s) {sorted(unknown, key=str)}")
    wps = doc["waypoints"]
    if not isinstance(wps, list):
        raise InputError(f"{path}: waypoints: expected a list, got {type(wps).__name__}")
    allowed = {"t", "position", "alpha", "velocity", "alpha_rate", "acceleration"}
    allowed |= {"alpha_acceleration"}
    cols: dict[str, list[float]] = {c: [] for c in CSV_REQUIRED + CSV_OPTIONAL}
    for k, wp in enumerate(wps):
        at = f"{path}: waypoints[{k}]"
        if not isinstance(wp, dict):
            raise InputError(f"{at}: expected a mapping, got {printable(repr(wp), 60)}")
        extra = set(wp) - allowed
        if extra:
            raise InputError(
                f"{at}: unknown field(s) {sorted(extra, key=str)}; expected {sorted(allowed)}"
            )
        for req in ("t", "position", "alpha"):
            if req not in wp:
                raise InputError(f"{at}: missing field {req!r}")
        cols["t"].append(_number(wp["t"], f"{at}.t"))
        for c, x in zip("xyz", _vector(wp["position"], f"{at}.position"), strict=True):
            cols[c].append(x)
        cols["alpha"].append(_number(wp["alpha"], f"{at}.alpha"))
        vel = _vector(wp["velocity"], f"{at}.velocity") if "velocity" in wp else [0.0] * 3
        acc = (
            _vector(wp["acceleration"], f"{at}.acceleration") if "acceleration" in wp else [0.0] * 3
        )
        for c, x in zip(("vx", "vy", "vz"), vel, strict=True):
            cols[c].append(x)
        for c, x in zip(("ax", "ay", "az"), acc, strict=True):
            cols[c].append(x)
        cols["alpha_rate"].append(_number(wp.get("alpha_rate", 0.0), f"{at}.alpha_rate"))
        cols["alpha_acceleration"].append(
            _number(wp.get("alpha_acceleration", 0.0), f"{at}.alpha_acceleration")
        )
    name = doc.get("name", "") or stem
    if not isinstance(name, str | int) or isinstance(name, bool):
        raise InputError(f"{path}: name: expected a name, got {printable(repr(name), 60)}")
    name = str(name)
    bad = text_problem(name, name=True)
    if bad:
        raise InputError(f"{path}: name: a name may not contain a {bad}")
    return waypoints_from_table(
        {c: np.asarray(v) for c, v in cols.items()}, source=f"{path}: waypoints", name=name
    )
