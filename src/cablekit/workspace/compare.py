"""The paper's comparison of cable arrangements (Sec. 4, Fig. 6): WFW under both static
models, a table and figures (3-D boundary and slices)."""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, require
from ..fileio import atomic_path, check_output, output_folder
from ..kernels.status import Status
from ..model.robot import Robot
from ..results import Result, jsonable, new_axes
from ..spatial import require_finite, rotation_from_rpy
from . import backends, evaluate_workspace
from .grid import DEFAULT_CHUNK_POINTS
from .options import WorkspaceOptions, WrenchSet
from .points import check_positions, evaluate_points
from .result import WorkspaceResult

__all__ = [
    "ComparisonResult",
    "compare_workspaces",
    "boundary_mesh",
    "boundary_figure",
    "save_figures",
    "MODELS",
]

MODELS = ("full", "translational")


@dataclass(frozen=True)
class ComparisonResult(Result):
    """Workspaces of several robots under several static models.

    Follows the result protocol of :mod:`cablekit.results`: ``ok`` and ``status`` are per
    row (``ok`` or ``unsupported``: the robot has no such static model).

    Attributes
    ----------
    results : dict of (robot name, model) -> WorkspaceResult or PointsResult
        Only the models a robot supports; a
        :class:`~cablekit.workspace.points.PointsResult` for a list of positions.
    rows : tuple of dict
        One per (robot, model): robot, model, available, volume_m3, feasible_count,
        total_count, fraction, extents, home_feasible, home_component_volume_m3 (for a
        list of positions: no volume, ``volume_m3``, ``home_feasible`` and
        ``home_component_volume_m3`` None, the extents those of the points inside).
    figures : tuple of Path
        PNG files written.
    """

    results: dict
    rows: list
    figures: list

    @property
    def ok(self) -> np.ndarray:
        """Per row: the workspace was evaluated (the robot has the model), (rows,) bool."""
        return np.array([bool(r["available"]) for r in self.rows], dtype=bool)

    @property
    def status(self) -> np.ndarray:
        """Per row: ``ok`` or ``unsupported``, (rows,) str."""
        return np.where(self.ok, Status.OK.label, Status.UNSUPPORTED.label)

    @property
    def message(self) -> str:
        rows = [r for r in self.rows if r["available"]]
        if not rows:
            return "no robot has any of the asked-for static models"
        if rows[0]["volume_m3"] is None:
            best = max(rows, key=lambda r: r["feasible_count"])
            return (
                f"{len(self.results)} workspaces at {best['total_count']} positions; most "
                f"inside: {best['robot']} ({best['model']}), {best['feasible_count']}"
            )
        best = max(rows, key=lambda r: r["volume_m3"])
        return (
            f"{len(self.results)} workspaces; largest {best['robot']} ({best['model']}), "
            f"{best['volume_m3']:.4g} m^3"
        )

    def to_dict(self) -> dict:
        """``rows`` (each with its ``status``), ``figures`` (paths) and ``message``."""
        rows = [{**r, "status": str(st)} for r, st in zip(self.rows, self.status, strict=True)]
        return jsonable({"rows": rows, "figures": self.figures, "message": self.message})

    def plot(self, ax=None):
        """Volume (m^3) per robot, one bar per static model.

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="ComparisonResult.plot")
        robots = list(dict.fromkeys(r["robot"] for r in self.rows))
        models = list(dict.fromkeys(r["model"] for r in self.rows))
        width = 0.8 / max(len(models), 1)
        for j, model in enumerate(models):
            vol = {r["robot"]: r.get("volume_m3") for r in self.rows if r["model"] == model}
            vals = [vol.get(rb) or 0.0 for rb in robots]
            ax.bar(np.arange(len(robots)) + j * width, vals, width, label=model)
        ax.set_xticks(np.arange(len(robots)) + 0.4 - width / 2, robots)
        ax.set_ylabel("volume (m^3)")
        ax.set_title("wrench-feasible workspace")
        ax.legend(fontsize="small")
        return ax

    def table(self) -> str:
        """A plain-text table of :attr:`rows`."""
        head = (
            f"{'robot':<10} {'model':<13} {'volume m³':>10} {'points':>13} "
            f"{'x extent (m)':>15} {'y extent (m)':>15} {'z extent (m)':>15} {'home':>5}"
        )
        lines = [head, "-" * len(head)]
        for r in self.rows:
            if not r["available"]:
                lines.append(f"{r['robot']:<10} {r['model']:<13} {'(model not available)':>27}")
                continue
            ext = r["extents"]

            def span(i, ext=ext):
                return "empty" if ext is None else f"[{ext[i][0]:+.2f}, {ext[i][1]:+.2f}]"

            vol = "n/a" if r["volume_m3"] is None else f"{r['volume_m3']:.3f}"
            home = {None: "n/a", True: "yes", False: "no"}[r["home_feasible"]]
            lines.append(
                f"{r['robot']:<10} {r['model']:<13} {vol:>10} "
                f"{r['feasible_count']:>6}/{r['total_count']:<6} {span(0):>15} {span(1):>15} "
                f"{span(2):>15} {home:>5}"
            )
        return "\n".join(lines)


def _points_row(robot: Robot, model: str, res) -> dict:
    """The comparison row of a list of positions: counts, and the extents of those inside."""
    inside = res.positions[res.mask]
    ext = None if not len(inside) else np.stack([inside.min(0), inside.max(0)], -1).tolist()
    return {
        "robot": robot.name,
        "model": model,
        "available": True,
        "volume_m3": None,
        "feasible_count": res.feasible_count,
        "total_count": res.total_count,
        "fraction": res.fraction,
        "extents": ext,
        "home_feasible": None,
        "home_component_volume_m3": None,
    }


def boundary_mesh(result: WorkspaceResult, *, field: str = "margin", level: float = 0.0):
    """Iso-surface of a margin field (marching cubes), in F0 coordinates.

    The field is padded with an outside value so that the surface is closed at the grid's
    faces; non-finite values (singular poses) count as outside.

    Parameters
    ----------
    result : WorkspaceResult
        A workspace on a grid.
    field : str
        The margin field; the mask when the result does not hold it.
    level : float
        The iso-value (0: the boundary of the positive margin).

    Returns
    -------
    vertices : ndarray (V, 3) (m)
    faces : ndarray (F, 3) of int
    """
    measure = require("skimage.measure", feature="the workspace boundary", extra="plot")
    data = result.fields().get(field)
    if data is None:
        data = result.mask.astype(np.float32) - 0.5
        level = 0.0
    d = np.asarray(data, dtype=float)
    finite = np.isfinite(d)
    if not finite.any() or not (d[finite] > level).any():
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=int)
    low = min(float(d[finite].min()), level) - 1.0
    d = np.where(finite, d, low)
    d = np.pad(d, 1, constant_values=low)
    if d.shape[2] < 2 or min(d.shape) < 2:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=int)
    s = np.asarray(result.grid.spacing, dtype=float)
    s = np.where(s > 0, s, 1.0)  # an axis of one point (linspace): any pad distance does
    verts, faces, _, _ = measure.marching_cubes(d, level=level, spacing=tuple(s))
    origin = np.array([result.x[0], result.y[0], result.z[0]]) - s
    return verts + origin, faces


def _available(results, robots, model) -> list[str]:
    # A robot without this static model (cdsmg-a has no full model) is left out of the
    # model's figures; the table says "model not available".
    return [n for n in robots if results.get((n, model)) is not None]


def boundary_figure(results: dict, robots, model: str):
    """The workspace boundaries of ``robots`` under ``model`` in 3-D, one panel each; the
    axes span each workspace found (one grid step around it), not the grid box.

    Parameters
    ----------
    results : dict of (robot name, model) -> WorkspaceResult
    robots : sequence of str
    model : str

    Returns
    -------
    matplotlib.figure.Figure
        One panel per robot that has ``model`` (the others are left out).
    """
    require("matplotlib", feature="workspace figures", extra="plot")
    from matplotlib.figure import Figure

    names = _available(results, robots, model)
    fig = Figure(figsize=(5 * max(len(names), 1), 4.8), layout="constrained")
    for i, name in enumerate(names):
        ax = fig.add_subplot(1, len(names), i + 1, projection="3d")
        res = results[(name, model)]
        ax.set_title(f"{name}, {model} model")
        v, f = boundary_mesh(res)
        if len(f):
            ax.plot_trisurf(
                v[:, 0], v[:, 1], v[:, 2], triangles=f, color="tab:green", alpha=0.6, lw=0
            )
        # A small workspace would be a speck in the frame of the grid box.
        b = res.bounding_box
        b = res.grid.bounds if b is None else b + np.outer(res.grid.spacing, [-1.0, 1.0])
        ax.set_xlim(*b[0])
        ax.set_ylim(*b[1])
        ax.set_zlim(*b[2])
        ax.set_box_aspect(tuple(np.maximum(np.ptp(b, axis=1), res.grid.step)))
        ax.text2D(
            0.02,
            0.95,
            f"{res.volume_m3:.2f} m³ (grid {res.grid.describe()})",
            transform=ax.transAxes,
        )
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
    return fig


def _plot_3d(results, robots, model, path):
    fig = boundary_figure(results, robots, model)
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")


def _plot_slices(results, robots, model, path):
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    names = _available(results, robots, model)
    fig, axes = plt.subplots(
        len(names), 2, figsize=(11, 4.2 * len(names)), constrained_layout=True, squeeze=False
    )
    for i, name in enumerate(names):
        # Each robot is cut through its home position (the slice titles say so).
        results[(name, model)].plot(ax=axes[i])
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)


def save_figures(
    results: dict, directory, *, robots, models, force: bool = False, label: str = "directory"
) -> list[Path]:
    """Write ``wfw-3d-<model>.png`` (the boundary, an iso-surface of the capacity margin, or
    of the mask without margins) and ``wfw-slices-<model>.png`` (x-y at the home height,
    x-z through the home y) into the output folder ``directory``, one panel per robot.

    Parameters
    ----------
    results : dict of (robot name, model) -> WorkspaceResult
        A robot without a model is left out of that model's figures; a model no robot has
        gets no figures.
    directory : path-like
        An output folder of kind ``workspace-figures`` (created, with its manifest; see
        :func:`cablekit.fileio.output_folder`).
    robots : sequence of str
        Robot names, one panel each, in this order.
    models : sequence of str
        One pair of figures per model.
    force : bool
        Replace a workspace figure folder written earlier at ``directory``.
    label : str
        The argument's name in messages (``"--figures"``).

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    cablekit.errors.OutputPathError
        ``directory`` holds something cablekit did not write (or, without ``force``, a
        figure folder written earlier).
    """
    require("matplotlib", feature="workspace figures", extra="plot")
    out = Path(directory)
    names = list(robots)
    figures = []
    with output_folder(out, "workspace-figures", force=force, label=label):
        for model in models:
            if not _available(results, names, model):
                continue  # no robot has this model: no figure of empty panels
            p3 = out / f"wfw-3d-{model}.png"
            _plot_3d(results, names, model, p3)
            ps = out / f"wfw-slices-{model}.png"
            _plot_slices(results, names, model, ps)
            figures += [p3, ps]
    return figures


def compare_workspaces(
    robots: list[Robot],
    *,
    models=MODELS,
    figures_dir=None,
    bounds=None,
    step=None,
    gamma=None,
    wrench_box=None,
    wrench_vertices=None,
    rpy=None,
    rotations=None,
    points=None,
    positions=None,
    pulley_load: str | None = None,
    characteristic_length: float = 1.0,
    check_interference: bool = False,
    exclude_interference: bool = False,
    scheduler: str | None = None,
    client=None,
    progress: bool | None = None,
    chunk_points: int = DEFAULT_CHUNK_POINTS,
    force: bool = False,
) -> ComparisonResult:
    """Wrench-feasible workspaces of robots under several static models.

    Parameters
    ----------
    robots : list of Robot
    models : sequence of str
        Static models to evaluate; a model a robot does not support gives a row with
        ``available = False``.
    figures_dir : path-like, optional
        Write ``wfw-3d-<model>.png`` (the boundary, an iso-surface of the capacity margin)
        and ``wfw-slices-<model>.png`` (x-y at the home height, x-z through the home y).
    bounds, step, gamma, wrench_box, wrench_vertices, rpy, pulley_load, \
    characteristic_length, check_interference, exclude_interference, scheduler, client, \
    progress, chunk_points
        As in :func:`cablekit.workspace.evaluate_workspace`, the same for every robot and
        model (default: each robot's workspace box, step 0.1 m, the paper's loads).
    rotations : array_like, shape (r, 3, 3), optional
        Fixed orientations (instead of ``rpy``): inside for all of them.
    points : sequence of 3 int, optional
        Grid by points per axis (end points included) instead of ``step``.
    positions : array_like, shape (N, 3), optional
        A list of positions (m) instead of a grid
        (:func:`cablekit.workspace.evaluate_points`): each row counts the positions inside;
        no volume and no figures (``figures_dir`` is refused), no ``scheduler``.
    force : bool
        Replace a workspace figure folder written earlier at ``figures_dir`` (anything else
        there is refused before computing; see :func:`cablekit.fileio.check_output`).

    Returns
    -------
    ComparisonResult
    """

    robots = list(robots)
    if not robots or not all(isinstance(r, Robot) for r in robots):
        raise InputError(f"robots: expected a non-empty list of Robot, got {robots!r}")
    models = tuple(models)
    bad = [m for m in models if m not in MODELS]
    if bad or not models:
        raise InputError(f"models: expected some of {list(MODELS)}, got {list(models)}")
    if positions is not None:
        P = check_positions(positions)
        grid = {"bounds": bounds, "step": step, "points": points}
        clash = [k for k, v in grid.items() if v is not None]
        clash += [k for k, v in (("figures_dir", figures_dir), ("scheduler", scheduler)) if v]
        if clash:
            raise InputError(
                f"positions: a list of points has no grid; {', '.join(clash)} apply to grids"
            )
    if figures_dir is not None:
        check_output(figures_dir, "workspace-figures", force=force, label="figures_dir")
    if rpy is not None and rotations is not None:
        raise InputError("give one of rpy or rotations")
    if rpy is not None:
        r = np.asarray(rpy, dtype=float)
        if r.shape not in ((3,), (r.size // 3, 3)) or r.size == 0:
            raise InputError(f"rpy: expected shape (3,) or (r, 3), got {r.shape}")
        rotations = rotation_from_rpy(require_finite(r.reshape(-1, 3), "rpy"))
    with contextlib.ExitStack() as stack:
        if client is None and scheduler is not None:
            # One cluster for every evaluation (not one per robot and model).
            client = stack.enter_context(backends.open_client(scheduler))
        results, rows = {}, []
        for robot in robots:
            for model in models:
                if model not in robot.static_models:
                    rows.append({"robot": robot.name, "model": model, "available": False})
                    continue
                if positions is not None:
                    res = evaluate_points(
                        robot,
                        P,
                        wrenches=WrenchSet(
                            gamma=gamma,
                            box=wrench_box,
                            vertices=wrench_vertices,
                            pulley_load=pulley_load,
                        ),
                        options=WorkspaceOptions(
                            condition="feasible",
                            model=model,
                            characteristic_length=characteristic_length,
                            interference=check_interference,
                            exclude_interference=exclude_interference,
                        ),
                        rotations=rotations,
                    )
                    results[(robot.name, model)] = res
                    rows.append(_points_row(robot, model, res))
                    continue
                res = evaluate_workspace(
                    robot,
                    model=model,
                    condition="feasible",
                    bounds=bounds,
                    step=step,
                    points=points,
                    gamma=gamma,
                    wrench_box=wrench_box,
                    wrench_vertices=wrench_vertices,
                    rotations=rotations,
                    pulley_load=pulley_load,
                    characteristic_length=characteristic_length,
                    check_interference=check_interference,
                    exclude_interference=exclude_interference,
                    client=client,
                    progress=progress,
                    chunk_points=chunk_points,
                )
                results[(robot.name, model)] = res
                s = res.summary()
                rows.append(
                    {
                        "robot": robot.name,
                        "model": model,
                        "available": True,
                        **{
                            k: s[k]
                            for k in (
                                "volume_m3",
                                "feasible_count",
                                "total_count",
                                "fraction",
                                "extents",
                                "home_feasible",
                                "home_component_volume_m3",
                            )
                        },
                    }
                )
    figures = []
    if figures_dir is not None:
        figures = save_figures(
            results,
            figures_dir,
            robots=[r.name for r in robots],
            models=models,
            force=force,
            label="figures_dir",
        )
    return ComparisonResult(results=results, rows=tuple(rows), figures=tuple(figures))
