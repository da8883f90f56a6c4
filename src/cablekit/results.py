"""One protocol for every result object of cablekit.

Every public result (:class:`~cablekit.TensionResult`, the workspace, trajectory,
simulation, design and reproduction results, ...) derives from :class:`Result` and so
behaves the same way:

- **frozen**: a frozen dataclass (or an object whose ``__setattr__`` refuses), with every
  NumPy array read-only. An array given to the constructor is not frozen in the caller's
  hands: the result keeps a read-only *view* of it (no copy of large workspace grids);
  arrays that cablekit's functions compute belong to the result alone.
- **ok**: the mask "this pose / sample / run is fine", the same name everywhere. It is
  exactly ``status == "ok"``. The domain's own names stay as documented aliases
  (``TensionResult.feasible``, ``InverseKinematicsResult.reachable``,
  ``ForwardKinematicsResult.success``, ``WorkspaceResult.mask``); see
  ``docs/conventions.md``.
- **status**: labels of :class:`cablekit.kernels.status.Status` (an array with the batch
  shape for batched results, one label for a run); JSON carries the labels.
- **message**: one human sentence on what happened.
- **to_dict()**: JSON-ready data (``json.dumps(r.to_dict(), allow_nan=False)`` works:
  non-finite numbers become ``null``, as beside a non-ok status). The CLI prints it.
- **plot(ax=None)**: draws and returns the matplotlib Axes it drew on when the result has
  one panel, or the Figure when it has several (``ax`` is then a sequence of Axes). It never
  writes a file.
- **save(path)**: the only method that writes files (atomically, through
  :mod:`cablekit.fileio`); returns the path written.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from .errors import require
from .fileio import atomic_write, output_folder, to_jsonable
from .kernels.status import labels as status_labels

__all__ = ["Result", "readonly", "status_labels", "new_axes"]


def readonly(value):
    """``value`` with NumPy arrays made read-only (views: the caller's array stays writeable).

    Tuples of arrays are handled element by element; other values are returned as they are.

    Parameters
    ----------
    value : object
        An array, a tuple or anything else.
    """
    if isinstance(value, np.ndarray):
        if not value.flags.writeable:
            return value
        v = value.view()
        v.setflags(write=False)
        return v
    if isinstance(value, tuple) and any(isinstance(v, np.ndarray) for v in value):
        return tuple(readonly(v) for v in value)
    return value


def new_axes(
    ax,
    *,
    feature: str,
    nrows: int = 1,
    ncols: int = 1,
    sharex: bool = False,
    squeeze: bool = True,
    figsize: tuple[float, float] | None = None,
):
    """The Axes to draw into: ``ax`` when given, else a new figure's (one or an array).

    Parameters
    ----------
    ax : matplotlib Axes, sequence of Axes, or None
    feature : str
        Named in the error when matplotlib is not installed.
    nrows, ncols : int
        Panels of a new figure.
    sharex, squeeze : bool
        As in ``matplotlib.pyplot.subplots``.
    figsize : tuple of 2 float, optional
        Figure size (inches).
    """
    if ax is not None:
        return ax
    plt = require("matplotlib.pyplot", feature=feature, extra="plot")
    _, axes = plt.subplots(
        nrows, ncols, sharex=sharex, squeeze=squeeze, figsize=figsize, constrained_layout=True
    )
    return axes


class Result:
    """Base of every result object (see the module docstring for the protocol).

    Subclasses are frozen dataclasses; they define ``ok``, ``status``, ``message``,
    :meth:`to_dict` and :meth:`plot`. The default :meth:`save` writes ``result.json``.
    """

    __slots__ = ()

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            r = readonly(v)
            if r is not v:
                object.__setattr__(self, f.name, r)

    # The subclasses provide these (as fields or properties).
    ok: object
    status: object
    message: str

    def to_dict(self) -> dict:
        """JSON-ready data: numbers, strings, lists, dicts and ``null`` only."""
        raise NotImplementedError

    def plot(self, ax=None):
        """Draw the result; return the Axes (one panel) or the Figure (several)."""
        raise NotImplementedError

    def save(self, path, *, force: bool = False) -> Path:
        """Write ``result.json`` (:meth:`to_dict`) into the folder ``path``; return it.

        The folder is a result folder (output kind ``result``, with a manifest): a new path
        or an empty folder is written, a result folder written earlier is replaced only with
        ``force``, and anything else (a file, a folder of someone else's, a FIFO, a dangling
        link) is refused (:func:`cablekit.fileio.check_output`).

        Parameters
        ----------
        path : path-like
            A folder, created if needed.
        force : bool
            Replace a result folder written earlier.

        Returns
        -------
        pathlib.Path
            ``path``.
        """
        with output_folder(path, "result", force=force, label="path"):
            atomic_write(Path(path) / "result.json", self.to_json() + "\n")
        return Path(path)

    def to_json(self, *, indent: int | None = 2) -> str:
        """:meth:`to_dict` as JSON text (strict: no NaN or Infinity tokens).

        Parameters
        ----------
        indent : int or None
            As in :func:`json.dumps`.
        """
        return json.dumps(jsonable(self.to_dict()), indent=indent, allow_nan=False)


def plot_per_cable(ax, values, names, *, ylabel: str, title: str, colors=None):
    """One pose as a bar per cable, several as one line per cable against the pose index.

    Parameters
    ----------
    ax : matplotlib Axes
    values : array_like, shape (..., m)
        A value per cable for each pose (leading axes flattened).
    names : sequence of str or None
        The m cable names; ``None`` numbers them.
    ylabel, title : str
    colors : sequence of colours, optional
        Bar colours for a single pose.

    Returns
    -------
    matplotlib.axes.Axes
    """
    v = np.asarray(values, dtype=float)
    v = v.reshape(-1, v.shape[-1])
    names = names or tuple(str(i) for i in range(v.shape[-1]))
    if len(v) == 1:
        ax.bar(names, v[0], color=colors)
        ax.set_xlabel("cable")
    else:
        for i, n in enumerate(names):
            ax.plot(v[:, i], label=n)
        ax.set_xlabel("pose")
        ax.legend(fontsize="small", ncol=2)
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    return ax


def jsonable(obj):
    """:func:`cablekit.fileio.to_jsonable`, also for results nested in ``obj`` and enums."""
    if isinstance(obj, Result):
        return jsonable(obj.to_dict())
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    return to_jsonable(obj)


def batch_records(data: dict, batch_shape: tuple) -> list[dict]:
    """Split a :meth:`Result.to_dict`-style dict of batched arrays into one dict per pose.

    Values whose leading axes are ``batch_shape`` are indexed; the others (``method``,
    ``message``) are repeated. Returns the records in C order, JSON-ready.
    """
    n = int(np.prod(batch_shape)) if batch_shape else 1
    nb = len(batch_shape)
    flat = {}
    for k, v in data.items():
        a = v if isinstance(v, np.ndarray) else None
        if a is not None and a.shape[:nb] == tuple(batch_shape):
            flat[k] = a.reshape((n,) + a.shape[nb:])
        else:
            flat[k] = None
    out = []
    for i in range(n):
        rec = {}
        for k, v in data.items():
            rec[k] = flat[k][i] if flat[k] is not None else v
        out.append(jsonable(rec))
    return out
