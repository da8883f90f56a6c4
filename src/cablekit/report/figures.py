"""Figure helpers for the report: matplotlib without a display, files written atomically."""

from __future__ import annotations

from pathlib import Path

from ..errors import require
from ..fileio import atomic_path

__all__ = ["new_figure", "save_figure"]


def new_figure(
    nrows: int = 1, ncols: int = 1, *, size=(8.0, 5.0), sharex: bool = False, sharey: bool = False
):
    """A matplotlib figure and its axes, not tied to any display (no pyplot state).

    Parameters
    ----------
    nrows, ncols : int
    size : (float, float)
        Width and height (inches).
    sharex, sharey : bool
        Share the x (y) axis between all subplots.

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : ndarray (nrows, ncols) of Axes
    """
    require("matplotlib", feature="the report's figures", extra="plot")
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, sharex=sharex, sharey=sharey)
    return fig, axes


def save_figure(fig, out_dir: Path, name: str, *, dpi: int = 110) -> str:
    """Save ``fig`` as ``out_dir/figures/name`` (PNG) atomically; return the relative path.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    out_dir : Path
        The report's folder.
    name : str
        The file name (PNG) under ``figures/``.
    dpi : int
        Resolution (dots per inch).

    Returns
    -------
    str
        ``figures/name``, relative to ``out_dir``.
    """
    rel = Path("figures") / name
    with atomic_path(Path(out_dir) / rel, suffix=".png") as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return rel.as_posix()
