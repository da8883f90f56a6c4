"""Read what a view shows from files: trajectories (CSV or the motion module's files) and
workspaces (the workspace module's files or a NumPy ``.npz`` with the grid arrays)."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from ..errors import CablekitError, InputError, InputFileError
from ..fileio import read_csv_table
from ..inputs import (
    DATA_MAX_BYTES,
    MAX_BYTES_ENV,
    input_limit,
    input_path,
    open_input,
    path_kind,
    printable,
)
from ..spatial import rotation_from_rpy
from ..workspace import WorkspaceResult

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

    Parameters
    ----------
    path : path-like
        A CSV table (columns above).
    robot : Robot, optional
        Its cable names, for the ``tension_<cable>`` columns; without it tensions are not read.

    Returns
    -------
    dict with ``t`` (T,), ``position`` (T, 3), ``alpha`` (T,), ``notes`` (list of str:
    what of the table was not used, and why) and, when present, ``rotation`` (T, 3, 3) and
    ``tensions`` (T, m)
    """
    path = input_path(path, "--trajectory")
    if path_kind(path) in ("missing", "broken symbolic link"):
        raise InputError(f"--trajectory: no such file: {printable(path, 300)}")
    if path.suffix.lower() != ".csv":
        raise InputError(
            f"--trajectory: {path}: expected a CSV table with columns t, x, y, z (and "
            "optionally alpha); give waypoint files (CSV or YAML) with --waypoints"
        )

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
    """Read a saved workspace (see :func:`_read_workspace`); errors start with --workspace.

    Parameters
    ----------
    path : path-like
        A NetCDF file (``*.nc``), a Zarr store (``*.zarr``) or a NumPy ``.npz``, as
        :func:`_read_workspace` reads them.

    Returns
    -------
    WorkspaceResult or dict
        Either is accepted by :func:`cablekit.viewer.workspace_samples`.
    """
    try:
        return _read_workspace(path)
    except InputFileError as exc:
        if exc.source is None or exc.source.startswith("--workspace"):
            raise
        raise InputFileError(
            exc.reason,
            f"--workspace: {exc.source}",
            field=exc.field,
            line=exc.line,
            column=exc.column,
        ) from None


def _read_workspace(path):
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

    Raises
    ------
    InputError
        A missing file or a wrong suffix; a FIFO, device or other non-file (a Zarr store is
        a folder), a file over the size limit, and a truncated, damaged or foreign file
        ("not a cablekit workspace file") are :class:`~cablekit.errors.InputFileError`.
    """
    path = input_path(path, "--workspace")
    source = printable(path, 300)
    kind = path_kind(path)
    if kind in ("missing", "broken symbolic link"):
        raise InputError(f"--workspace: no such file: {source}")
    suffix = path.suffix.lower()
    if suffix not in WORKSPACE_SUFFIXES:
        raise InputError(
            f"--workspace: {source}: expected a saved workspace ({', '.join(WORKSPACE_SUFFIXES)}), "
            f"got a {suffix or 'suffix-less'} file"
        )
    if suffix == ".npz":
        return _read_npz(path, source)
    if suffix == ".zarr":
        if kind != "directory" or not any((path / m).is_file() for m in ZARR_MARKERS):
            raise InputFileError(
                f"not a cablekit workspace file (a Zarr store is a folder holding "
                f"{' or '.join(ZARR_MARKERS)}; this is a {kind})",
                source,
            )
    else:
        with open_input(path, what="workspace file"):
            pass  # a regular file within the size limit: the NetCDF reader opens it by name

    try:
        return WorkspaceResult.load(path)
    except CablekitError:
        raise
    except Exception as exc:  # xarray/zarr/scipy raise many types for a damaged file
        raise InputFileError(f"not a cablekit workspace file ({_reason(exc)})", source) from None


ZARR_MARKERS = ("zarr.json", ".zgroup")


def _reason(exc: BaseException) -> str:
    text = str(exc).strip()
    first = text.splitlines()[0] if text else type(exc).__name__
    return printable(first, 160)


def _read_npz(path: Path, source: str) -> dict:
    limit = input_limit(None, DATA_MAX_BYTES)
    with open_input(path, what="workspace file") as f:
        try:
            with zipfile.ZipFile(f) as zf:
                unpacked = sum(m.file_size for m in zf.infolist())
            if unpacked > limit:  # a small file that unpacks to a huge one
                raise InputFileError(
                    f"unpacks to {unpacked / 2**20:.1f} MiB, over the {limit / 2**20:.1f} MiB "
                    f"limit; set {MAX_BYTES_ENV} to read it",
                    source,
                )
            f.seek(0)
            with np.load(f, allow_pickle=False) as data:
                d = {k: data[k] for k in data.files}
        except CablekitError:
            raise
        except zipfile.BadZipFile:
            raise InputFileError(
                "not a cablekit workspace file (not a zip archive, or a truncated one)", source
            ) from None
        except Exception as exc:  # a damaged member: zlib, CRC, header, reshape errors
            raise InputFileError(
                f"not a cablekit workspace file ({_reason(exc)})", source
            ) from None
    missing = [k for k in ("x", "y", "z", "mask") if k not in d]
    if missing:
        raise InputFileError(
            f"not a cablekit workspace file: missing array(s) {missing}; expected x, y, z, "
            f"mask and margin; the file has {sorted(printable(k, 40) for k in d)}",
            source,
        )
    for a in ("x", "y", "z"):
        v = d[a]
        if v.ndim != 1 or v.size == 0 or not _numeric(v) or not np.all(np.isfinite(v)):
            raise InputFileError(
                f"not a cablekit workspace file: {a}: expected a 1-D array of finite numbers "
                f"(m), got shape {v.shape} {v.dtype}",
                source,
            )
    shape = (d["x"].size, d["y"].size, d["z"].size)
    for a in ("mask", "margin"):
        v = d.get(a)
        if v is not None and (v.shape != shape or not (_numeric(v) or v.dtype == bool)):
            raise InputFileError(
                f"not a cablekit workspace file: {a}: expected shape {shape} (the grid axes) "
                f"of numbers, got shape {v.shape} {v.dtype}",
                source,
            )
    return d


def _numeric(a: np.ndarray) -> bool:
    return np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating)
