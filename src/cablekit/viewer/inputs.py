"""Read what a view shows from files: trajectories (CSV or the motion module's files) and
workspaces (the workspace module's files or a NumPy ``.npz`` with the grid arrays)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError

__all__ = ["read_trajectory", "read_workspace"]

TIME_COLUMNS = ("t", "time")


def read_trajectory(path, robot=None) -> dict:
    """Read a trajectory file into ``{'t', 'position', 'alpha'}`` arrays.

    A CSV table of samples with a time column ``t`` (or ``time``, s) and ``x``, ``y``, ``z``
    (m); ``alpha`` (rad) is optional. When the table also has ``roll``, ``pitch``, ``yaw``
    (rad) the platform is drawn with that orientation, and when it has a
    ``tension_<cable>`` column for every cable of ``robot`` those tensions are drawn (the
    time series ``cablekit simulate`` writes have both). Other columns are ignored, so the
    tables ``cablekit trajectory`` writes can be read as they are.

    Returns
    -------
    dict with ``t`` (T,), ``position`` (T, 3), ``alpha`` (T,), ``notes`` (list of str:
    what of the table was not used, and why) and, when present, ``rotation`` (T, 3, 3) and
    ``tensions`` (T, m)
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"--trajectory: no such file: {path}")
    if path.suffix.lower() != ".csv":
        raise InputError(
            f"--trajectory: {path}: expected a CSV table with columns t, x, y, z (and "
            "optionally alpha); give waypoint files (CSV or YAML) with --waypoints"
        )
    from ..fileio import read_csv_table

    cols = read_csv_table(path, any_of=True)
    tcol = next((c for c in TIME_COLUMNS if c in cols), None)
    missing = [c for c in ("x", "y", "z") if c not in cols] + ([] if tcol else ["t"])
    if missing:
        raise InputError(
            f"{path}: missing column(s) {missing}; a trajectory needs t (or time), x, y, z "
            f"and optionally alpha; the header is {list(cols)}"
        )
    t = cols[tcol]
    if len(t) < 2 or np.any(np.diff(t) <= 0):
        raise InputError(f"{path}: column {tcol!r}: expected at least 2 increasing times")
    n = len(t)
    out = {
        "t": t,
        "position": np.stack([cols["x"], cols["y"], cols["z"]], axis=-1),
        "alpha": cols.get("alpha", np.zeros(n)),
    }
    rpy = [c for c in ("roll", "pitch", "yaw") if c in cols]
    if rpy and len(rpy) < 3:
        raise InputError(f"{path}: give all of roll, pitch, yaw or none of them, got {rpy}")
    if rpy:
        from ..spatial import rotation_from_rpy

        out["rotation"] = rotation_from_rpy(
            np.stack([cols["roll"], cols["pitch"], cols["yaw"]], axis=-1)
        )
    out["notes"] = []
    if robot is not None:
        names = [f"tension_{c}" for c in robot.cable_names]
        given = [c for c in cols if c.startswith("tension_")]
        if all(n_ in cols for n_ in names):
            out["tensions"] = np.stack([cols[n_] for n_ in names], axis=-1)
        elif given:
            # A table of another robot: its tensions would be drawn on the wrong cables.
            out["notes"].append(
                f"the table's columns {given} do not name the cables of {robot.name} "
                f"({list(robot.cable_names)}): tensions are solved instead"
            )
    return out


WORKSPACE_SUFFIXES = (".nc", ".zarr", ".npz")


def read_workspace(path):
    """Read a saved workspace.

    Parameters
    ----------
    path : path-like
        A NetCDF file (``*.nc``) or Zarr store (``*.zarr``) written by
        :meth:`cablekit.workspace.WorkspaceResult.save` or ``cablekit workspace --out``, or a
        NumPy ``.npz`` with arrays ``x``, ``y``, ``z`` (grid axes, m), ``mask`` and
        ``margin`` (nx, ny, nz).

    Returns
    -------
    WorkspaceResult or dict
        Either is accepted by :func:`cablekit.viewer.workspace_samples`.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"--workspace: no such file: {path}")
    suffix = path.suffix.lower()
    if suffix not in WORKSPACE_SUFFIXES:
        raise InputError(
            f"--workspace: {path}: expected a saved workspace ({', '.join(WORKSPACE_SUFFIXES)}), "
            f"got a {suffix or 'suffix-less'} file"
        )
    if suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as data:
                d = {k: data[k] for k in data.files}
        except (OSError, ValueError) as exc:
            raise InputError(f"--workspace: {path}: cannot read the file: {exc}") from None
        missing = [k for k in ("x", "y", "z", "mask") if k not in d]
        if missing:
            raise InputError(
                f"--workspace: {path}: missing array(s) {missing}; expected x, y, z, mask "
                f"and margin; the file has {sorted(d)}"
            )
        return d
    from ..errors import CablekitError
    from ..workspace import WorkspaceResult

    try:
        return WorkspaceResult.load(path)
    except CablekitError:
        raise
    except Exception as exc:  # xarray/zarr/scipy raise many types for a damaged file
        msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise InputError(f"--workspace: {path}: cannot read a saved workspace: {msg}") from None
