"""Figures of a design study: history, Pareto front, the best design next to the base.

``design_report(OUT)`` reads a study folder (its storage, through ``OUT/design.json``) and
writes ``OUT/report/``:

- ``history.png``: each objective per trial (feasible, infeasible, failed), the running best
  feasible value, the base design's value;
- ``pareto.png`` (several objectives): the feasible trials and their Pareto front;
- ``workspace.png``: the base design's and the best design's WFW side by side: a top view
  (how many z levels are feasible above each (x, y)) and a side view, with the exit points
  and the platform's anchors drawn;
- ``report.json``: the figures' paths and the headline numbers.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..errors import InputError, require
from ..fileio import atomic_path, atomic_write, check_output, output_folder, to_jsonable
from ..model.io import _parse_text, load_robot, parse_spec
from ..model.robot import Robot
from .objectives import DesignProblem
from .optimize import load_result, read_manifest
from .storage import load_stored_study

__all__ = ["design_report", "plot_history", "plot_pareto", "plot_workspaces"]


def _plt():
    require("matplotlib", feature="design figures", extra="plot")
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _planar(result) -> bool:
    """A study of a planar robot (its volume objective is the WFW area)."""
    return "area_m2" in (getattr(result, "base_metrics", None) or {})


def _label(objective: str, result) -> str:
    if objective == "volume":
        return "WFW area (m²)" if _planar(result) else "WFW volume (m³)"
    if objective == "margin":
        return "smallest capacity margin on the task box (N)"
    if getattr(result, "lock_measure", "stiffness") == "rank":
        return "lock: smallest lock-matrix singular value (m)"
    return "lock: smallest rotational stiffness (N·m/rad)"


def plot_history(result, *, objective: str | None = None, ax=None):
    """Objective value per trial and the running best feasible value.

    Parameters
    ----------
    result : DesignResult
    objective : str, optional
        Default the first objective.
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib Axes
    """
    plt = _plt()
    objective = objective or result.objectives[0]
    if objective not in result.objectives:
        raise InputError(f"objective: expected one of {list(result.objectives)}, got {objective!r}")
    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    rows = sorted(result.trials, key=lambda r: r["number"])
    xs_f, ys_f, xs_i, ys_i, xs_x = [], [], [], [], []
    best, best_x, best_y = -np.inf, [], []
    for r in rows:
        if r["state"] == "complete" and r["values"] is not None:
            v = r["values"][objective]
            if r["feasible"]:
                xs_f.append(r["number"])
                ys_f.append(v)
                best = max(best, v)
            else:
                xs_i.append(r["number"])
                ys_i.append(v)
        elif r["state"] == "fail":
            xs_x.append(r["number"])
        if np.isfinite(best):
            best_x.append(r["number"])
            best_y.append(best)
    ax.plot(xs_f, ys_f, "o", ms=3, color="tab:blue", label="feasible")
    if xs_i:
        ax.plot(xs_i, ys_i, "x", ms=3, color="tab:gray", label="infeasible")
    if best_x:
        ax.step(best_x, best_y, where="post", color="tab:red", label="best feasible")
    if objective in result.base_values:
        ax.axhline(result.base_values[objective], ls="--", color="k", lw=1, label="base design")
    if xs_x:
        lo = min(ys_f + ys_i) if (ys_f or ys_i) else 0.0
        ax.plot(xs_x, [lo] * len(xs_x), "v", ms=4, color="tab:orange", label="failed")
    ax.set_xlabel("trial")
    ax.set_ylabel(_label(objective, result))
    ax.set_title(f"{result.study}: {objective}")
    # Outside the axes: inside, it hides trials (the last ones, lower right, most often).
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
    ax.grid(alpha=0.3)
    return ax


def plot_pareto(result, *, ax=None):
    """The feasible trials of a two-objective study and their Pareto front.

    Parameters
    ----------
    result : DesignResult
        A study of two objectives or more (the first two are drawn).
    ax : matplotlib Axes, optional
        Drawn into; a new figure when omitted.

    Returns
    -------
    matplotlib.axes.Axes
    """
    plt = _plt()
    if len(result.objectives) < 2:
        raise InputError("plot_pareto: the study has one objective")
    o1, o2 = result.objectives[:2]
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 5))
    feas = [r for r in result.trials if r["state"] == "complete" and r["feasible"]]
    ax.plot(
        [r["values"][o1] for r in feas],
        [r["values"][o2] for r in feas],
        "o",
        ms=3,
        color="tab:gray",
        alpha=0.6,
        label="feasible trials",
    )
    front = sorted(result.pareto, key=lambda p: p["values"][o1])
    if front:
        ax.plot(
            [p["values"][o1] for p in front],
            [p["values"][o2] for p in front],
            "o-",
            color="tab:red",
            label="Pareto front",
        )
    if result.base_values:
        ax.plot(result.base_values[o1], result.base_values[o2], "k*", ms=12, label="base design")
    ax.set_xlabel(_label(o1, result))
    ax.set_ylabel(_label(o2, result))
    if len(result.objectives) > 2:
        # Members of a front of more objectives may look dominated in this projection.
        ax.set_title(
            f"Pareto front of {len(result.objectives)} objectives ({', '.join(result.objectives)})"
            f", seen on {o1} and {o2}",
            fontsize=9,
        )
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return ax


def plot_workspaces(designs, *, problem, axes=None):
    """WFW of several designs side by side: top view and side view, points drawn.

    Parameters
    ----------
    designs : sequence of (label, Robot)
    problem : DesignProblem
        Grid and loads.
    axes : ndarray of Axes, shape (2, len(designs)), optional

    Returns
    -------
    matplotlib Figure
    """
    plt = _plt()

    n = len(designs)
    planar = all(robot.is_planar for _, robot in designs)
    rows = 1 if planar else 2
    if axes is None:
        fig, axes = plt.subplots(rows, n, figsize=(5.2 * n, 4.4 * rows), squeeze=False)
    else:
        fig = axes.flat[0].figure
    g = problem.grid
    masks = [problem.workspace(robot).mask for _, robot in designs]
    # One colour scale per row for every design, so that equal colours mean equal sizes.
    # A planar grid has one layer: its top view is the WFW itself (1 inside, 0 outside).
    unit = 1.0 if planar else g.step
    tops = [m.sum(axis=2) * unit for m in masks]  # feasible height above each (x, y) (m)
    sides = [m.sum(axis=1) * g.step for m in masks]  # feasible depth along y at (x, z) (m)
    top_max = max(float(t.max()) for t in tops) or 1.0
    side_max = max(float(t.max()) for t in sides) or 1.0
    h = g.step / 2.0  # pixels are centred on the grid points
    for k, (label, robot) in enumerate(designs):
        top, side = tops[k], sides[k]
        size = f"WFW {g.measure(masks[k]):.2f} " + ("m²" if planar else "m³")
        ext = [g.x[0] - h, g.x[-1] + h, g.y[0] - h, g.y[-1] + h]
        ax = axes[0, k]
        im = ax.imshow(
            top.T,
            origin="lower",
            extent=ext,
            cmap="viridis",
            aspect="equal",
            vmin=0.0,
            vmax=top_max,
        )
        ax.plot(robot.exit_points[:, 0], robot.exit_points[:, 1], "r^", ms=6, label="exit points")
        for i in range(robot.n_cables):
            ax.annotate(robot.cable_names[i], robot.exit_points[i, :2], fontsize=7, color="k")
        P = np.asarray(robot.home_position)
        B = P + robot.anchors
        ax.plot(B[:, 0], B[:, 1], "o", ms=4, mfc="w", mec="k", mew=0.6, label="anchors (home)")
        ax.set_title(f"{label}: {size}" + ("" if planar else " (top view)"))
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        fig.colorbar(
            im, ax=ax, shrink=0.7, label="inside the WFW" if planar else "feasible height (m)"
        )
        ax.legend(fontsize=7, loc="lower left")
        if planar:
            continue
        ax = axes[1, k]
        im = ax.imshow(
            side.T,
            origin="lower",
            extent=[g.x[0] - h, g.x[-1] + h, g.z[0] - h, g.z[-1] + h],
            cmap="viridis",
            aspect="equal",
            vmin=0.0,
            vmax=side_max,
        )
        ax.plot(robot.exit_points[:, 0], robot.exit_points[:, 2], "r^", ms=6)
        ax.set_title(f"{label} (side view)")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        fig.colorbar(im, ax=ax, shrink=0.7, label="feasible depth along y (m)")
    fig.tight_layout()
    return fig


def _save(fig, path: Path) -> Path:
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    return path


def design_report(out, *, report_dir=None, force: bool = False) -> dict:
    """Write the figures of a study folder (see the module docstring).

    Parameters
    ----------
    out : path-like
        The folder written by :func:`cablekit.design.optimize_design`.
    report_dir : path-like, optional
        Default ``OUT/report``, part of the study folder (rewritten at each call). Another
        folder is a design report folder of its own (see
        :func:`cablekit.fileio.output_folder`).
    force : bool
        Replace a design report folder written earlier at ``report_dir``.

    Returns
    -------
    dict
        ``figures`` (name -> path), ``best_value``, ``base_values``, ``best_robot``,
        ``trials``.
    """

    out = Path(out)
    if report_dir is None:
        rd = out / "report"
        folder = output_folder(out, "design-study", resume=True, label="out")
    else:
        # Refused before the study is read: nothing is computed for a path that is taken.
        rd = Path(report_dir)
        check_output(rd, "design-report", force=force, label="report_dir")
        folder = output_folder(rd, "design-report", force=force, label="report_dir")
    plt = _plt()
    man = read_manifest(out)
    result = load_result(out)
    with folder:
        return _write_report(out, man, result, rd, plt)


def _write_report(out: Path, man: dict, result, rd: Path, plt) -> dict:

    figures = {}
    if result.trials:
        fig, axes = plt.subplots(
            len(result.objectives), 1, figsize=(8.8, 3.6 * len(result.objectives)), squeeze=False
        )
        for k, o in enumerate(result.objectives):
            plot_history(result, objective=o, ax=axes[k, 0])
        fig.tight_layout()
        figures["history"] = str(_save(fig, rd / "history.png"))
        plt.close(fig)
    if len(result.objectives) >= 2:
        fig, ax = plt.subplots(figsize=(6.5, 5.5))
        plot_pareto(result, ax=ax)
        fig.tight_layout()
        figures["pareto"] = str(_save(fig, rd / "pareto.png"))
        plt.close(fig)
    best_path = out / "best.yaml"
    # best.yaml is this study's best design only when the study has one (another study in
    # the same folder may have written it).
    if result.best_trial is not None and best_path.is_file():
        base = _load_base(man, result)
        best = load_robot(best_path)
        problem = DesignProblem.from_settings(base, man["problem"])
        fig = plot_workspaces(
            [("base " + base.name, base), (f"best (trial {result.best_trial})", best)],
            problem=problem,
        )
        figures["workspace"] = str(_save(fig, rd / "workspace.png"))
        plt.close(fig)
    summary = to_jsonable(
        {
            "figures": figures,
            "best_value": result.best_value,
            "best_trial": result.best_trial,
            "base_values": result.base_values,
            "best_metrics": result.best_metrics,
            "base_metrics": result.base_metrics,
            "best_robot": None if result.best_robot is None else str(result.best_robot),
            "trials": result.counts,
        }
    )
    atomic_write(rd / "report.json", json.dumps(summary, indent=2))
    summary["report"] = str(rd / "report.json")
    return summary


def _load_base(man: dict, result):
    """The base robot, from the study's stored file text (the original may have moved)."""

    src = man.get("base_source", "")
    if src.startswith("builtin:"):
        return load_robot(src.removeprefix("builtin:"))
    st = load_stored_study(man["storage"], man["study"])
    text = st.user_attrs.get("cablekit", {}).get("base_yaml")
    if text is None:
        return load_robot(src)
    spec = parse_spec(_parse_text(text, src, False), src)
    return Robot.from_spec(spec, source=src)
