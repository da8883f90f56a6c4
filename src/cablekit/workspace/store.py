"""Workspace stores: Zarr, written chunk by chunk, resumable, renamed into place when whole.

Layout (Zarr v3, readable with ``xarray.open_zarr(path)``): coordinates ``x``, ``y``, ``z``
(m); per-point variables ``mask`` (bool), ``reason`` (int8) and the float32 fields of
:class:`~cablekit.workspace.result.WorkspaceResult`, chunked like the grid's chunks;
``chunk_done`` (chunk_x, chunk_y) uint8 marks the chunks written. Attributes:
``cablekit_workspace`` (JSON: robot, condition, grid, settings), ``fingerprint`` (of the
robot arrays, the grid and the settings) and ``complete`` (1 when whole).

A store is built under ``<name>.partial`` next to the target; a chunk is marked done only
after its data are written, so an interrupted run loses at most the chunks in flight.
``resume=True`` reopens the partial store when its fingerprint matches and computes only the
missing chunks; with no partial store but a complete one of the same fingerprint under the
target name, it computes nothing. The fingerprint covers the robot arrays, the grid, the
settings and the stored fields. When every chunk is done the store gets ``complete = 1``
and is renamed to its name: a store under the target name is always whole.

NetCDF (``*.nc``) output is written at the end in one piece (through a temporary file).
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import warnings
from pathlib import Path

import numpy as np

from ..errors import InputError, OutputPathError, require
from ..fileio import KINDS, atomic_path, check_output, describe_path, temp_name, to_jsonable
from .grid import Grid, grid_from_definition
from .result import BIT_FIELDS, FIELDS, INT_FIELDS, OPTIONAL_FIELDS, WorkspaceResult

__all__ = [
    "ChunkStore",
    "check_replaceable",
    "fingerprint",
    "foreign_entries",
    "load_result",
    "partial_path",
    "save_result",
]


def partial_path(path) -> Path:
    """Where a store is written until it is complete (``NAME.partial`` beside it).

    Parameters
    ----------
    path : path-like
        The store's path.

    Returns
    -------
    Path
    """
    path = Path(path)
    return path.with_name(path.name + ".partial")


def fingerprint(problem, grid: Grid, meta: dict) -> str:
    """A hash of everything that determines a store's content.

    Parameters
    ----------
    problem : WorkspaceProblem
        The compiled condition (its arrays, condition and length).
    grid : Grid
        The grid (bounds, step, chunks).
    meta : dict
        The settings stored with the result.

    Returns
    -------
    str
        32 hexadecimal digits.
    """
    h = hashlib.sha256()
    for name in (
        "exit_points",
        "anchors",
        "loop_term",
        "rows",
        "lo",
        "hi",
        "required",
        "torque_matrix",
        "torque_limit",
    ):
        h.update(np.ascontiguousarray(getattr(problem, name)).tobytes())
    h.update(problem.condition.encode())
    h.update(np.float64(problem.length).tobytes())
    h.update(np.ascontiguousarray(grid.bounds).tobytes())
    h.update(np.float64(grid.step).tobytes())
    h.update(np.asarray(grid.chunk_shape, dtype=np.int64).tobytes())
    h.update(json.dumps(to_jsonable(meta), sort_keys=True).encode())
    return h.hexdigest()[:32]


class ChunkStore:
    """A Zarr store filled chunk by chunk (see the module docstring).

    Parameters
    ----------
    path : path-like
        Target store (a folder, conventionally ``*.zarr``).
    grid : Grid
    fields : sequence of str
        Float fields to store (subset of :data:`FIELDS`).
    meta : dict
        JSON-able description (robot, condition, settings); stored as an attribute.
    fp : str
        Fingerprint (:func:`fingerprint`).
    resume : bool
        Continue a matching partial store.
    """

    def __init__(
        self,
        path,
        grid: Grid,
        fields,
        meta: dict,
        fp: str,
        *,
        resume: bool = False,
        force: bool = False,
    ):
        self.zarr = require("zarr", feature="workspace stores", extra="store")
        if Path(path).suffix == ".nc":
            raise InputError(f"{path}: chunked stores are Zarr folders; use a .zarr name")
        # The target and its partial store: new, or cablekit's own (never anything else).
        target = check_output(path, "workspace-store", force=force, resume=resume, label="store")
        self.path = target.path
        if target.state == "own":
            check_replaceable(self.path)
        self.tmp = partial_path(self.path)
        self.force = force
        _check_partial(self.tmp)
        self.grid = grid
        self.fields = [f for f in OPTIONAL_FIELDS if f in fields]
        self.meta = meta
        self.fp = fp
        self.resumed_chunks = 0
        if target.state == "own" and not force and not self._complete_match():
            raise OutputPathError(
                f"store: {self.path} holds a workspace store for other settings (robot, grid "
                "or loads); pass --force to replace it, or choose another path"
            )
        if resume and not self.tmp.exists() and self._complete_match():
            # A finished store of the same settings: reopen it as the partial store (every
            # chunk done); finish() renames it back, so nothing is recomputed.
            os.replace(self.path, self.tmp)
        if resume and self.tmp.exists():
            g = self.zarr.open_group(str(self.tmp), mode="r+")
            if g.attrs.get("fingerprint") != fp:
                raise InputError(
                    f"{self.tmp}: a partial store for other settings (robot, grid or loads); "
                    "remove it, or run without --resume to start over"
                )
            missing = [f for f in self.fields if f not in g]
            if missing:
                raise InputError(f"{self.tmp}: the partial store lacks the fields {missing}")
            self.group = g
            done = np.asarray(g["chunk_done"][:]).astype(bool)
            self.resumed_chunks = int(done.sum())
        else:
            if self.tmp.exists():
                shutil.rmtree(self.tmp)
            self.group = self._create()

    def _complete_match(self) -> bool:
        """The target is a complete ChunkStore with this fingerprint."""
        if not self.path.is_dir():
            return False
        try:
            g = self.zarr.open_group(str(self.path), mode="r")
        except Exception:  # not a Zarr group: start over
            return False
        return (
            g.attrs.get("fingerprint") == self.fp
            and int(g.attrs.get("complete", 0)) == 1
            and "chunk_done" in g
        )

    def _create(self):
        zarr = self.zarr
        g = zarr.open_group(str(self.tmp), mode="w")
        for name, c in (("x", self.grid.x), ("y", self.grid.y), ("z", self.grid.z)):
            a = g.create_array(
                name, shape=c.shape, dtype="f8", chunks=c.shape, dimension_names=[name]
            )
            a[:] = c
        shape = self.grid.shape
        chunks = self.grid.chunk_shape
        dims = ["x", "y", "z"]
        g.create_array(
            "mask", shape=shape, dtype="bool", chunks=chunks, fill_value=False, dimension_names=dims
        )
        g.create_array(
            "reason", shape=shape, dtype="i1", chunks=chunks, fill_value=-1, dimension_names=dims
        )
        for f in self.fields:
            dtype, fill = (
                ("u8", 0) if f in BIT_FIELDS else ("i1", -1) if f in INT_FIELDS else ("f4", np.nan)
            )
            g.create_array(
                f, shape=shape, dtype=dtype, chunks=chunks, fill_value=fill, dimension_names=dims
            )
        g.create_array(
            "chunk_done",
            shape=self.grid.chunk_grid,
            dtype="u1",
            chunks=(1, 1),
            fill_value=0,
            dimension_names=["chunk_x", "chunk_y"],
        )
        g.attrs.update(
            {
                "cablekit_workspace": json.dumps(to_jsonable(self.meta)),
                "fingerprint": self.fp,
                "complete": 0,
            }
        )
        return g

    def done_chunks(self) -> set[int]:
        done = np.asarray(self.group["chunk_done"][:]).astype(bool)
        nyc = self.grid.chunk_grid[1]
        return {int(ix * nyc + iy) for ix, iy in zip(*np.nonzero(done), strict=True)}

    def write(self, k: int, arrays: dict) -> None:
        sl = self.grid.chunk_slices(k)
        reason = arrays["reason"]
        self.group["mask"][sl] = reason == 0
        self.group["reason"][sl] = reason
        for f in self.fields:
            self.group[f][sl] = arrays[f]
        ix, iy = self.grid.chunk_index(k)
        self.group["chunk_done"][ix, iy] = 1

    def read_chunk(self, k: int) -> dict:
        sl = self.grid.chunk_slices(k)
        out = {"reason": np.asarray(self.group["reason"][sl])}
        for f in self.fields:
            out[f] = np.asarray(self.group[f][sl])
        return out

    def finish(self, summary: dict) -> Path:
        """Mark complete and rename into place; return the final path."""
        done = np.asarray(self.group["chunk_done"][:]).astype(bool)
        if not done.all():
            raise InputError(f"{self.tmp}: {int((~done).sum())} chunks missing; not finishing")
        self.group.attrs.update({"summary": json.dumps(to_jsonable(summary)), "complete": 1})
        _consolidate(self.zarr, self.tmp)
        return _replace_store(self.tmp, self.path)


def _consolidate(zarr, path) -> None:
    """Write the consolidated metadata of a finished store, so that ``xarray.open_zarr``
    opens it in one read and without its "no consolidated metadata" warning.

    Zarr notes that consolidated metadata is an extension of format 3, not yet in its
    specification; cablekit reads its stores either way (``load_result`` does not need it),
    so that notice is not shown to the user.
    """
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Consolidated metadata is currently not part")
        zarr.consolidate_metadata(str(path))


def _check_partial(tmp: Path) -> None:
    """A partial store next to a target must be cablekit's before it is reused or removed."""
    if os.path.lexists(tmp) and not (
        tmp.is_dir() and not tmp.is_symlink() and KINDS["workspace-store"].owns(tmp)
    ):
        raise OutputPathError(
            f"store: {tmp} is {describe_path(tmp)}, not a partial workspace store of cablekit; "
            "move it away or choose another path"
        )


def foreign_entries(store: Path) -> list[str]:
    """Entries at the top of a Zarr store that Zarr did not write (a user's notes), sorted.

    A Zarr v3 group holds its ``zarr.json`` and one folder per array, each with its own
    ``zarr.json``; anything else was put there by someone else.

    Parameters
    ----------
    store : Path
        A Zarr store (folder).

    Returns
    -------
    list of str
    """
    out = []
    for e in os.scandir(store):
        if e.name == "zarr.json" and e.is_file(follow_symlinks=False):
            continue
        if e.is_dir(follow_symlinks=False) and os.path.isfile(os.path.join(e.path, "zarr.json")):
            continue
        out.append(e.name)
    return sorted(out)


def check_replaceable(path: Path, label: str = "store") -> None:
    """Refuse to replace a store that holds files Zarr did not write (they would be lost).

    Parameters
    ----------
    path : Path
        An existing store (a folder) or anything else (not checked).
    label : str
        The argument's name in the error.
    """
    if os.path.isdir(path) and not os.path.islink(path):
        extra = foreign_entries(path)
        if extra:
            shown = ", ".join(extra[:3]) + (", ..." if len(extra) > 3 else "")
            raise OutputPathError(
                f"{label}: {path} holds files that are not part of the workspace store cablekit "
                f"wrote ({shown}); move them away or choose another path"
            )


def _replace_store(new: Path, path: Path) -> Path:
    """Rename the finished store ``new`` to ``path``; an earlier store there (cablekit's, as
    checked before computing) goes aside under a temporary name first, then away."""
    old = None
    if path.is_dir() and not path.is_symlink() and not any(os.scandir(path)):
        pass  # an empty folder (allowed by check_output): the rename takes its place
    elif os.path.lexists(path):
        if not KINDS["workspace-store"].owns(path) or path.is_symlink():
            raise OutputPathError(
                f"store: {path} is now {describe_path(path)}, not the workspace store that "
                "was there; the new store stays at " + str(new)
            )
        check_replaceable(path)
        old = path.with_name(temp_name(path.name, ".old"))
        os.replace(path, old)
    os.replace(new, path)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return path


def save_result(result: WorkspaceResult, path, *, force: bool = False) -> Path:
    """Write a result to ``*.zarr`` (folder) or ``*.nc`` atomically.

    An existing store or NetCDF file is replaced only with ``force``, and only when cablekit
    wrote it (see :func:`cablekit.fileio.check_output`).

    Parameters
    ----------
    result : WorkspaceResult
        The result to write.
    path : path-like
        ``*.zarr`` (a folder) or ``*.nc``.
    force : bool
        Replace a store or NetCDF file written earlier by cablekit.

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    if path.suffix == ".nc":
        # Refused before the dataset is built (the write below checks again, atomically).
        check_output(path, "workspace-netcdf", force=force)
        ds = result.to_dataset()
        # NetCDF-3 (scipy, no extra dependency) has no bool and no 64-bit integers: the mask
        # is int8 and each uint64 bit mask is split into two int32 words.
        ds = ds.assign(mask=ds.mask.astype("i1"))
        for f in BIT_FIELDS:
            if f in ds:
                v = ds[f].values.astype(np.uint64)
                lo = (v & np.uint64(0xFFFFFFFF)).astype(np.uint32).view(np.int32)
                hi = (v >> np.uint64(32)).astype(np.uint32).view(np.int32)
                ds = ds.drop_vars(f).assign(
                    {f + "_lo": (("x", "y", "z"), lo), f + "_hi": (("x", "y", "z"), hi)}
                )
        with atomic_path(path, suffix=".nc", kind="workspace-netcdf", force=force) as tmp:
            ds.to_netcdf(tmp, engine="scipy")
        return path
    target = check_output(path, "workspace-store", force=force)
    path = target.path
    if target.state == "own":
        check_replaceable(path)
    tmp = partial_path(path)
    _check_partial(tmp)
    ds = result.to_dataset()
    if tmp.exists():
        shutil.rmtree(tmp)
    ds.to_zarr(str(tmp), mode="w", consolidated=False, zarr_format=3)
    _consolidate(require("zarr", feature="workspace stores", extra="store"), tmp)
    return _replace_store(tmp, path)


def load_result(path) -> WorkspaceResult:
    """Read a workspace store (``*.zarr``) or NetCDF file written by cablekit.

    Parameters
    ----------
    path : path-like
        A ``*.zarr`` store or ``*.nc`` file.

    Returns
    -------
    WorkspaceResult
    """
    xr = require("xarray", feature="WorkspaceResult.load", extra="store")
    path = Path(path)
    if not path.exists():
        if partial_path(path).exists():
            raise InputError(f"{path}: not complete (a partial store exists: resume the run)")
        raise InputError(f"{path}: no such store")
    if path.suffix == ".nc":
        ds = xr.open_dataset(path, engine="scipy").load()
        for f in BIT_FIELDS:
            if f + "_lo" in ds:
                lo = ds[f + "_lo"].values.astype(np.int32).view(np.uint32).astype(np.uint64)
                hi = ds[f + "_hi"].values.astype(np.int32).view(np.uint32).astype(np.uint64)
                ds[f] = (("x", "y", "z"), lo | (hi << np.uint64(32)))
    else:
        ds = xr.open_zarr(str(path), consolidated=False)
    if int(ds.attrs.get("complete", 0)) != 1:
        raise InputError(f"{path}: the store is not complete")
    try:
        meta = json.loads(ds.attrs["cablekit_workspace"])
    except (KeyError, ValueError):
        raise InputError(f"{path}: not a cablekit workspace store") from None
    grid = grid_from_definition(meta)
    if grid.shape != (ds.sizes["x"], ds.sizes["y"], ds.sizes["z"]):
        raise InputError(f"{path}: the grid in the attributes does not match the data")
    kw = {}
    for f in FIELDS:
        if f in ds:
            kw[f] = np.asarray(ds[f].values, dtype=np.float32)
    for f in BIT_FIELDS:
        if f in ds:
            kw[f] = np.asarray(ds[f].values, dtype=np.uint64)
    for f in INT_FIELDS:
        if f in ds:
            kw[f] = np.asarray(ds[f].values, dtype=np.int8)
    return WorkspaceResult(
        robot=meta["robot"],
        condition=meta["condition"],
        model=meta["model"],
        method=meta["method"],
        grid=grid,
        mask=np.asarray(ds["mask"].values).astype(bool),
        reason=np.asarray(ds["reason"].values, dtype=np.int8),
        settings=meta.get("settings", {}),
        home_position=np.asarray(meta.get("home_position", [0, 0, 0]), dtype=float),
        # Stores written before the cable model was recorded are of straight cables.
        cable_model=meta.get("cable_model", "straight"),
        sag_solve=meta.get("sag_solve"),
        **kw,
    )
