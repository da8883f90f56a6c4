"""What a view animates and shows, from the toolkit's objects: trajectory frames and workspace
points (used by :func:`cablekit.viewer.build_scene`)."""

from __future__ import annotations

import numpy as np

from .. import budget as _budget
from ..errors import InputError, ShapeError

__all__ = [
    "DEFAULT_MAX_FRAMES",
    "MAX_WORKSPACE_POINTS",
    "trajectory_samples",
    "workspace_samples",
]

DEFAULT_MAX_FRAMES = 300
"""Largest number of animation frames; longer motions are resampled uniformly in time.

A few hundred frames keep the HTML file small (a few MB with plotly.js) and playback smooth.
"""

FRAME_BYTES = 96 * 1024
"""Memory per animation frame while a view is built and written (bytes): the peak that
``tracemalloc`` measures for the cdsmg-b reference view grows by about 93 KiB per frame
(300 frames: 97 MiB, 1,200 frames: 178 MiB; the HTML file by 8.6 KB per frame)."""

MAX_WORKSPACE_POINTS = 20000
"""Largest number of workspace points drawn; denser clouds are thinned by a regular stride."""


def check_frames(max_frames, budget=None) -> int:
    """``max_frames`` as an int >= 2 that fits the work budget (frames and their memory)."""
    name = _budget.label("max_frames")
    if isinstance(max_frames, bool) or not isinstance(max_frames, int | np.integer):
        raise InputError(f"{name}: expected an integer >= 2, got {max_frames!r}")
    if max_frames < 2:
        raise InputError(f"{name}: expected an integer >= 2, got {max_frames}")
    return _budget.check(
        int(max_frames),
        what="frames",
        given=_budget.given(max_frames=int(max_frames)),
        bytes_each=FRAME_BYTES,
        budget=budget,
    )


def trajectory_samples(trajectory, *, max_frames: int = DEFAULT_MAX_FRAMES):
    """Times, positions and pulley angles of a trajectory, resampled for animation.

    Parameters
    ----------
    trajectory : object
        Anything with ``duration`` (s) and ``evaluate(t)`` returning an object or mapping
        with ``position`` (T, 3) and optionally ``alpha`` (T,), such as
        :func:`cablekit.trajectory.reference_trajectory`; or a mapping / object with arrays
        ``t`` (or ``time``), ``position`` and optionally ``alpha``.
    max_frames : int

    Returns
    -------
    t : ndarray (T,)
    position : ndarray (T, 3)
    alpha : ndarray (T,)
    """
    check_frames(max_frames)

    def get(obj, *names):
        for n in names:
            if isinstance(obj, dict) and n in obj:
                return obj[n]
            if not isinstance(obj, dict) and hasattr(obj, n):
                return getattr(obj, n)
        return None

    if hasattr(trajectory, "evaluate") and get(trajectory, "duration") is not None:
        duration = float(get(trajectory, "duration"))
        t0 = float(get(trajectory, "start_time", "t0") or 0.0)
        t = np.linspace(t0, t0 + duration, max_frames)
        state = trajectory.evaluate(t)
    else:
        state = trajectory
        t = get(state, "t", "time", "times")
        if t is None:
            raise InputError("trajectory: expected `t` (or `time`) and `position` arrays")
        t = np.asarray(t, dtype=float)
    pos = get(state, "position", "positions")
    if pos is None:
        raise InputError("trajectory: expected a `position` array of shape (T, 3)")
    pos = np.asarray(pos, dtype=float)
    alpha = get(state, "alpha")
    alpha = np.zeros(len(t)) if alpha is None else np.asarray(alpha, dtype=float)
    if pos.shape != (len(t), 3) or alpha.shape != (len(t),):
        raise ShapeError(
            f"trajectory: expected position ({len(t)}, 3) and alpha ({len(t)},) for "
            f"{len(t)} times, got {pos.shape} and {alpha.shape}"
        )
    if len(t) > max_frames:
        # Uniform in time, ends kept: linear interpolation of the samples.
        tn = np.linspace(t[0], t[-1], max_frames)
        pos = np.stack([np.interp(tn, t, pos[:, i]) for i in range(3)], axis=-1)
        alpha = np.interp(tn, t, alpha)
        t = tn
    return t, pos, alpha


def workspace_samples(workspace, *, max_points: int = MAX_WORKSPACE_POINTS):
    """Feasible grid points of a workspace and their margins.

    Parameters
    ----------
    workspace : object or mapping
        With 1-D grid axes ``x``, ``y``, ``z`` (m), a boolean ``mask`` of shape
        (nx, ny, nz) and a ``margin`` of the same shape (or ``points`` (n, 3) with
        ``margin`` (n,) and optionally ``mask`` (n,)), such as a
        :class:`cablekit.workspace.WorkspaceResult`.
    max_points : int

    Returns
    -------
    points : ndarray (n, 3)
    margin : ndarray (n,)
    """

    def get(name):
        if isinstance(workspace, dict):
            return workspace.get(name)
        return getattr(workspace, name, None)

    margin = get("margin")
    mask = get("mask")
    if get("points") is not None:
        pts = np.asarray(get("points"), dtype=float).reshape(-1, 3)
        margin = np.asarray(margin, dtype=float).reshape(-1)
        mask = np.ones(len(pts), bool) if mask is None else np.asarray(mask, bool).reshape(-1)
    else:
        axes = [get(a) for a in ("x", "y", "z")]
        if any(a is None for a in axes) or mask is None:
            raise InputError("workspace: expected grid axes x, y, z and a mask (nx, ny, nz)")
        axes = [np.asarray(a, dtype=float).reshape(-1) for a in axes]
        mask = np.asarray(mask, dtype=bool)
        shape = tuple(len(a) for a in axes)
        if mask.shape != shape:
            raise ShapeError(f"workspace: mask: expected shape {shape}, got {mask.shape}")
        margin = np.zeros(shape) if margin is None else np.asarray(margin, dtype=float)
        if margin.shape != shape:
            raise ShapeError(f"workspace: margin: expected shape {shape}, got {margin.shape}")
        X, Y, Z = np.meshgrid(*axes, indexing="ij")
        pts = np.stack([X, Y, Z], axis=-1).reshape(-1, 3)
        mask = mask.reshape(-1)
        margin = margin.reshape(-1)
    if len(margin) != len(pts) or len(mask) != len(pts):
        raise ShapeError(
            f"workspace: points ({len(pts)}), margin ({len(margin)}) and mask ({len(mask)}) "
            "must have the same length"
        )
    keep = mask & np.isfinite(margin)
    pts, margin = pts[keep], margin[keep]
    if len(pts) > max_points:
        stride = int(np.ceil(len(pts) / max_points))
        pts, margin = pts[::stride], margin[::stride]
    return pts, margin
