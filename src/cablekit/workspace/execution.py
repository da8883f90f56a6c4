"""Collaborators of a workspace evaluation: where the chunks run and where they are kept.

:func:`cablekit.workspace.evaluate_workspace` takes them as objects:

- an **executor** runs the chunks of a grid: :class:`InProcess` (one after the other, in
  this process) or :class:`DaskExecutor` (on a Dask cluster: an existing client, or one
  opened for a ``local:N`` / ``tcp://HOST:PORT`` scheduler string and closed after the run);
- a **store** keeps the chunks as they finish: :class:`ZarrStore` (a resumable Zarr folder)
  or None (memory only).

The progress display is the third collaborator: a :class:`cablekit.progress.ProgressBar`
factory (see :func:`progress_factory`).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from pathlib import Path

from ..errors import InputError
from ..progress import ProgressBar
from .backends import _parse_scheduler, open_client, run_chunks
from .store import ChunkStore

__all__ = [
    "DaskExecutor",
    "InProcess",
    "ZarrStore",
    "executor_for",
    "progress_factory",
]


class InProcess:
    """Evaluate the chunks one after the other in this process."""

    def __enter__(self) -> InProcess:
        return self

    def __exit__(self, *exc) -> None:
        return None

    def run(self, job, grid, chunks, on_chunk) -> None:
        """Evaluate ``chunks`` of ``grid`` and pass each ``(k, arrays)`` to ``on_chunk``."""
        run_chunks(job, grid, chunks, on_chunk, client=None)

    def __repr__(self) -> str:
        return "InProcess()"


class DaskExecutor:
    """Evaluate the chunks on a Dask cluster.

    Parameters
    ----------
    client : dask.distributed.Client, optional
        An existing client (kept open after the run: its owner closes it).
    scheduler : str, optional
        ``'local:N'`` (a LocalCluster of N processes) or ``'tcp://HOST:PORT'`` (a running
        scheduler): a client opened on entry and closed on exit. Exactly one of the two.
    """

    def __init__(self, client=None, *, scheduler: str | None = None):
        if (client is None) == (scheduler is None):
            raise InputError("give scheduler or client, not both (and not neither)")
        if scheduler is not None:
            kind, _ = _parse_scheduler(scheduler)  # its form, before any work
            if kind is None:
                raise InputError(f"scheduler: {scheduler!r} runs in this process; use InProcess()")
        self.client = client
        self.scheduler = scheduler
        self._stack: contextlib.ExitStack | None = None

    def __enter__(self) -> DaskExecutor:
        if self.scheduler is not None:
            self._stack = contextlib.ExitStack()
            self.client = self._stack.enter_context(open_client(self.scheduler))
        return self

    def __exit__(self, *exc) -> None:
        if self._stack is not None:
            self._stack.close()
            self._stack = None
            self.client = None

    def run(self, job, grid, chunks, on_chunk) -> None:
        """Evaluate ``chunks`` of ``grid`` on the cluster; ``on_chunk`` runs here."""
        if self.client is None:
            raise InputError("DaskExecutor: enter it (with ...) before running chunks")
        run_chunks(job, grid, chunks, on_chunk, client=self.client)

    def __repr__(self) -> str:
        what = f"scheduler={self.scheduler!r}" if self.scheduler else "client"
        return f"DaskExecutor({what})"


def executor_for(scheduler: str | None = None, client=None):
    """The executor of the ``scheduler`` / ``client`` flags (None, ``local``: in process).

    Parameters
    ----------
    scheduler : str, optional
        ``'local:N'`` or ``'tcp://HOST:PORT'``; None or ``local``: in this process.
    client : dask.distributed.Client, optional
        An existing client (not with ``scheduler``).

    Returns
    -------
    InProcess or DaskExecutor
    """
    if client is not None and scheduler is not None:
        raise InputError("give scheduler or client, not both")
    if client is not None:
        return DaskExecutor(client)
    if _parse_scheduler(scheduler)[0] is None:
        return InProcess()
    return DaskExecutor(scheduler=scheduler)


@dataclass(frozen=True)
class ZarrStore:
    """A resumable Zarr store the chunks are written to as they finish.

    Attributes
    ----------
    path : Path
        The store folder (conventionally ``*.zarr``).
    resume : bool
        Continue a partial store of the same settings (see :mod:`cablekit.workspace.store`).
    force : bool
        Replace a store cablekit wrote earlier for other settings (anything else at
        ``path`` is refused: :func:`cablekit.fileio.check_output`).
    """

    path: Path
    resume: bool = False
    force: bool = False

    def __post_init__(self):
        object.__setattr__(self, "path", Path(self.path))
        for name in ("resume", "force"):
            v = getattr(self, name)
            if not isinstance(v, bool):
                raise InputError(f"{name}: expected True or False, got {v!r}")

    def open(self, grid, fields, meta: dict, fp: str) -> ChunkStore:
        """The chunk store for a grid, its fields, its metadata and fingerprint."""
        return ChunkStore(self.path, grid, fields, meta, fp, resume=self.resume, force=self.force)


def progress_factory(progress):
    """A ``total -> progress bar`` factory from a ``progress`` argument.

    ``True``, ``False`` or None (on a terminal only) give a :class:`ProgressBar` of grid
    points; a callable is used as the factory itself (it gets the number of points to do and
    returns a context manager with ``advance(n)``).

    Parameters
    ----------
    progress : bool, callable or None
        As above.

    Returns
    -------
    callable
        ``total -> progress bar``.
    """
    if progress is None or isinstance(progress, bool):
        return lambda total: ProgressBar("workspace", total, unit="points", enabled=progress)
    if callable(progress):
        return progress
    raise InputError(
        f"progress: expected True, False, None or a factory of progress bars, got {progress!r}"
    )
