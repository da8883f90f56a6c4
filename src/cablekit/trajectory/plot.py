"""Matplotlib figures of a joint-space profile (optional extra ``plot``).

Figures are built on :class:`matplotlib.figure.Figure` objects (no pyplot state), so they
work headless and in threads. Long profiles are decimated for drawing only (at most
:data:`MAX_POINTS` points per line); the data are untouched.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import require
from ..fileio import atomic_path, output_folder
from .export import orientation_columns

__all__ = ["FIGURES", "MAX_POINTS", "plot_profile", "plot_panels"]

FIGURES = (
    "path3d",
    "position",
    "alpha",
    "orientation",
    "motor_angles",
    "cable_lengths",
    "tensions",
)
"""Every figure name; a profile draws those that exist for its robot: ``alpha`` only with a
pulley, ``orientation`` only for a trajectory with orientation."""
"""Names of the figures :func:`plot_profile` makes (``tensions`` only with tensions)."""

MAX_POINTS = 4000


def _figure(size=(8.0, 4.5)):
    require("matplotlib", feature="trajectory figures", extra="plot")
    from matplotlib.figure import Figure

    return Figure(figsize=size, layout="constrained")


def _limit_lines(ax, levels, **style):
    """Dashed lines at limit levels that leave the axis range to the data: a limit far
    from the data would otherwise squash the curves into a flat band."""
    ylim = ax.get_ylim()
    for k, b in enumerate(levels):
        ax.axhline(b, **(style if k == 0 else {**style, "label": None}))
    ax.set_ylim(ylim)


def plot_panels(profile, ax=None):
    """Position, motor angles, paid-out lengths and tensions against time in one figure.

    Parameters
    ----------
    profile : JointSpaceProfile
    ax : sequence of 4 matplotlib Axes, optional
        Draw into these; a new figure otherwise.

    Returns
    -------
    matplotlib.figure.Figure
    """
    r = profile.robot
    s = profile.sample
    step = max(1, int(np.ceil(len(s.t) / MAX_POINTS)))
    sl = slice(None, None, step)
    t = s.t[sl]
    if ax is None:
        fig = _figure((9.0, 8.0))
        ax = fig.subplots(4, 1, sharex=True)
    else:
        fig = ax[0].figure
    for i, c in enumerate("xyz"):
        ax[0].plot(t, s.position[sl, i], label=c)
    ax[0].set_ylabel("position (m)")
    ax[0].legend(fontsize="small", ncol=3)
    if profile.motor_angles is not None:
        for k, n in enumerate(r.motor_names):
            ax[1].plot(t, profile.motor_angles[sl, k], label=n)
        ax[1].legend(fontsize="small", ncol=len(r.motor_names))
    else:
        ax[1].text(0.3, 0.5, "no drum radius: no motor angles", transform=ax[1].transAxes)
    ax[1].set_ylabel("motor angle (rad)")
    for i, n in enumerate(r.cable_names):
        ax[2].plot(t, profile.cable_lengths[sl, i], label=n)
    ax[2].set_ylabel("rho (m)")
    if profile.tensions is not None:
        for i, n in enumerate(r.cable_names):
            ax[3].plot(t, profile.tensions[sl, i], label=n)
        ax[3].set_ylabel("tension (N)")
    else:
        ax[3].text(0.3, 0.5, "tensions not computed", transform=ax[3].transAxes)
    for a in ax:
        a.grid(alpha=0.3)
        _marks(a, profile)
    ax[-1].set_xlabel("t (s)")
    ax[0].set_title(profile.message)
    return fig


def _marks(ax, profile):
    """Mark where limits are broken (first times) with thin red lines."""
    for v in profile.violations:
        ax.axvline(v["first_time"], color="tab:red", lw=0.6, alpha=0.5)


def plot_profile(profile, *, directory=None, dpi: int = 120, force: bool = False) -> dict:
    """The figures of a profile: the Cartesian path in 3-D and per axis, the pulley angle
    (with a pulley), the platform's orientation (with orientation), motor angles, paid-out
    cable lengths and tensions with their limits.

    Parameters
    ----------
    profile : JointSpaceProfile
    directory : path-like, optional
        Save each figure there as ``<name>.png`` (atomically), a figure folder (see
        :func:`cablekit.fileio.output_folder`).
    dpi : int
    force : bool
        Replace a figure folder written earlier by cablekit.

    Returns
    -------
    dict of str -> matplotlib.figure.Figure
        Keyed by the names in :data:`FIGURES`.
    """
    if directory is None:
        return _figures(profile)
    d = Path(directory)
    # The folder is checked (and refused) before any figure is drawn.
    with output_folder(d, "figures", force=force, label="directory"):
        figs = _figures(profile)
        for name, f in figs.items():
            with atomic_path(d / f"{name}.png", suffix=".png") as tmp:
                f.savefig(tmp, dpi=dpi)
    return figs


def _figures(profile) -> dict:
    r = profile.robot
    s = profile.sample
    step = max(1, int(np.ceil(len(s.t) / MAX_POINTS)))
    sl = slice(None, None, step)
    t = s.t[sl]
    figs = {}

    fig = _figure((6.0, 5.5))
    ax = fig.add_subplot(projection="3d")
    p = s.position[sl]
    ax.plot(p[:, 0], p[:, 1], p[:, 2], lw=1.2)
    ax.scatter(*p[0], color="tab:green", label="start")
    ax.scatter(*p[-1], color="tab:red", label="end")
    # Equal scales on the three axes, centred on the path (the frame would dwarf it).
    centre = 0.5 * (s.position.min(axis=0) + s.position.max(axis=0))
    half = max(0.5 * float(np.ptp(s.position, axis=0).max()), 0.05) * 1.1
    ax.set(xlim=(centre[0] - half, centre[0] + half), ylim=(centre[1] - half, centre[1] + half))
    ax.set(zlim=(centre[2] - half, centre[2] + half))
    ax.set_box_aspect((1, 1, 1))
    ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)", title=f"{r.name}: path of P")
    ax.legend(loc="upper left", fontsize="small")
    figs["path3d"] = fig

    fig = _figure((8.0, 6.0))
    axes = fig.subplots(3, 1, sharex=True)
    for i, (ax, c) in enumerate(zip(axes, "xyz", strict=True)):
        ax.plot(t, s.position[sl, i])
        ax.set_ylabel(f"{c} (m)")
        ax.grid(alpha=0.3)
        if r.workspace_bounds is not None:
            _limit_lines(ax, r.workspace_bounds[i], color="tab:gray", ls="--", lw=0.8)
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title("Position of P")
    figs["position"] = fig

    if r.has_loop:
        fig = _figure()
        ax = fig.subplots()
        ax.plot(t, s.alpha[sl])
        ax.set(xlabel="t (s)", ylabel="alpha (rad)", title="Pulley angle")
        ax.grid(alpha=0.3)
        figs["alpha"] = fig

    if s.rotation is not None:
        fig = _figure()
        ax = fig.subplots()
        for name, v in orientation_columns(r, s).items():
            if name in ("roll", "pitch", "yaw"):
                ax.plot(t, v[sl], label=name)
        ax.set(xlabel="t (s)", ylabel="angle (rad)", title=f"{r.name}: orientation")
        ax.legend(fontsize="small")
        ax.grid(alpha=0.3)
        figs["orientation"] = fig

    if profile.motor_angles is not None:
        fig = _figure()
        ax = fig.subplots()
        for k, n in enumerate(r.motor_names):
            ax.plot(t, profile.motor_angles[sl, k], label=n)
        ax.set(xlabel="t (s)", ylabel="motor angle (rad)", title="Motor angles (from home)")
        ax.legend(fontsize="small", ncol=len(r.motor_names))
        ax.grid(alpha=0.3)
        _marks(ax, profile)
        figs["motor_angles"] = fig

    fig = _figure()
    ax = fig.subplots()
    for i, n in enumerate(r.cable_names):
        ax.plot(t, profile.cable_lengths[sl, i], label=n)
    ax.set(xlabel="t (s)", ylabel="rho (m)", title="Paid-out cable lengths")
    ax.legend(fontsize="small", ncol=min(7, r.n_cables))
    ax.grid(alpha=0.3)
    figs["cable_lengths"] = fig

    if profile.tensions is not None:
        fig = _figure()
        ax = fig.subplots()
        for i, n in enumerate(r.cable_names):
            ax.plot(t, profile.tensions[sl, i], label=n)
        lo, hi = r.tension_limits[:, 0].min(), r.tension_limits[:, 1].max()
        _limit_lines(ax, (lo, hi), color="tab:red", ls="--", lw=0.8, label="limits")
        ax.set(
            xlabel="t (s)",
            ylabel="tension (N)",
            title=f"Cable tensions ({profile.dynamics}, {profile.static_model} model)",
        )
        ax.legend(fontsize="small", ncol=4)
        ax.grid(alpha=0.3)
        _marks(ax, profile)
        figs["tensions"] = fig
    return figs
