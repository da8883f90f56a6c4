"""The scene model: what a 3-D view of a cable robot shows, as plain data.

A :class:`Scene` is a tuple of named :class:`Node` objects (the frame, the exit points, the
cables, the platform box, the pulley and its alpha pointer, the workspace, the path) plus the
time axis of its animation. Geometry is in F0 (m); a node whose ``points`` have shape
``(T, n, 3)`` moves, one row per animation frame. Nothing here imports a plotting library:
:mod:`cablekit.viewer.render` turns a scene into HTML, and the tests check scenes directly.

Conventions: polylines are vertex arrays in which a row of NaN separates two pieces (so one
node can hold all cables); scalar ``values`` per vertex are mapped to colour through
``colorscale`` over ``value_range`` (cables: tension in N; workspace: capacity margin).
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, ShapeError
from ..model.robot import Robot
from ..sag import cable_model_of
from ..statics import solve_tensions
from .catenary import CATENARY_POINTS, catenary_cables
from .geometry import BOX_EDGES as BOX_EDGES
from .geometry import (
    BOX_FACES,
    WRAP_POINTS,
    _box_edges,
    _exit_pulley_paths,
    _polyline,
    _pulley_basis,
    box_corners,
    pointer_length,
)
from .nodes import KINDS as KINDS
from .nodes import Node, Scene
from .samples import DEFAULT_MAX_FRAMES, MAX_WORKSPACE_POINTS, trajectory_samples, workspace_samples

__all__ = [
    "Node",
    "Scene",
    "build_scene",
    "trajectory_samples",
    "workspace_samples",
    "box_corners",
    "BOX_FACES",
    "DEFAULT_MAX_FRAMES",
    "MAX_WORKSPACE_POINTS",
    "WORKSPACE_OPACITY",
]

ARC_POINTS = 49
"""Vertices of the alpha arc (constant, so that every animation frame has the same shape)."""

RIM_POINTS = 49


WORKSPACE_OPACITY = 0.12
"""Opacity of the workspace cloud: light, so that the platform inside it shows through (the
view has a button to hide it)."""

COLORS = {
    "frame": "#7f7f7f",
    "exit_points": "#d62728",
    "anchors": "#1f1f1f",
    "platform": "#4c72b0",
    "platform_edges": "#1f3b73",
    "pulley": "#dd8452",
    "alpha_pointer": "#c44e52",
    "alpha_arc": "#c44e52",
    "path": "#2ca02c",
    "exit_pulleys": "#8c564b",
}


def _as_frames(robot, position, alpha, rotation, times):
    if position is None:
        position = robot.home_position
    p = np.asarray(position, dtype=float)
    if p.shape == (3,):
        p = p[None]
    if p.ndim != 2 or p.shape[1] != 3:
        raise ShapeError(f"position: expected shape (3,) or (T, 3), got {p.shape}")
    T = p.shape[0]
    a = np.broadcast_to(
        np.asarray(robot.home_alpha if alpha is None else alpha, dtype=float), (T,)
    ).copy()
    if rotation is None:
        R = np.broadcast_to(robot.home_rotation, (T, 3, 3)).copy()
    else:
        R = np.asarray(rotation, dtype=float)
        if R.shape == (3, 3):
            R = np.broadcast_to(R, (T, 3, 3)).copy()
        if R.shape != (T, 3, 3):
            raise ShapeError(f"rotation: expected shape (3, 3) or ({T}, 3, 3), got {R.shape}")
    if times is None:
        t = np.arange(T, dtype=float)
    else:
        t = np.asarray(times, dtype=float).reshape(-1)
        if t.shape != (T,):
            raise ShapeError(f"times: expected shape ({T},), got {t.shape}")
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(a)) and np.all(np.isfinite(R))):
        raise InputError("position, alpha and rotation must be finite numbers")
    return t, p, a, R


def _tensions(robot, p, R, gamma, tensions):
    T, m = p.shape[0], robot.n_cables
    if tensions is not None:
        tau = np.asarray(tensions, dtype=float)
        if tau.shape == (m,):
            tau = np.broadcast_to(tau, (T, m)).copy()
        if tau.shape != (T, m):
            raise ShapeError(f"tensions: expected shape ({m},) or ({T}, {m}), got {tau.shape}")
        return tau, np.full(T, "given", dtype=object).astype(str)

    rot = None if np.allclose(R, np.eye(3)) else R
    res = solve_tensions(robot, p, rotation=rot, gamma=gamma)
    return np.asarray(res.tensions), np.asarray(res.status).astype(str)


def build_scene(
    robot: Robot,
    position=None,
    *,
    alpha=None,
    rotation=None,
    times=None,
    tensions=None,
    gamma=0.0,
    workspace=None,
    path=None,
    title: str | None = None,
    max_frames: int = DEFAULT_MAX_FRAMES,
    max_workspace_points: int = MAX_WORKSPACE_POINTS,
    cable_model: str | None = None,
) -> Scene:
    """Build the scene of a robot in one pose or along a motion.

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (3,) or (T, 3), optional
        Platform position P per frame (m); the home pose when omitted.
    alpha : array_like, shape () or (T,), optional
        Pulley angle (rad).
    rotation : array_like, shape (3, 3) or (T, 3, 3), optional
        Platform orientation (the identity of the ideal model when omitted).
    times : array_like (T,), optional
        Time of each frame (s); 0, 1, 2, ... when omitted.
    tensions : array_like, shape (m,) or (T, m), optional
        Cable tensions to draw (N); by default solved with :func:`cablekit.solve_tensions`
        for the platform's weight and ``gamma``.
    gamma : float or array_like (T,)
        Pulley moment for the tension solve (N m).
    workspace : object, optional
        A workspace to draw as a point cloud coloured by margin (see
        :func:`workspace_samples`).
    path : array_like (n, 3), optional
        A path to draw as a line (default: the frames' positions when animated).
    title : str, optional
    max_frames : int
        Motions with more frames are resampled uniformly (see :data:`DEFAULT_MAX_FRAMES`).
    max_workspace_points : int
    cable_model : {'straight', 'elastic', 'catenary'}, optional
        Default: the robot's (``statics.cable_model``). With ``catenary`` each cable is drawn
        as its elastic catenary at the frame's equilibrium (:func:`cablekit.cable_statics`,
        or under the given ``tensions`` at the anchors), coloured by the tension along it,
        its sag in the hover text (:mod:`cablekit.viewer.catenary`; over exit pulleys the
        wrap, then the free catenary from the tangent point); the others draw straight
        cables.

    Returns
    -------
    Scene

    Examples
    --------
    >>> import cablekit as ck
    >>> from cablekit.viewer import build_scene
    >>> scene = build_scene(ck.load_robot("cdsmg-b"))
    >>> scene.node("cables").points.shape, scene.n_frames
    ((21, 3), 1)
    """
    if not isinstance(robot, Robot):
        raise InputError(f"robot: expected a cablekit Robot, got {type(robot).__name__}")

    catenary = cable_model_of(robot, cable_model) == "catenary"
    t, p, a, R = _as_frames(robot, position, alpha, rotation, times)
    notes = []
    if len(t) > max_frames:
        keep = np.unique(np.linspace(0, len(t) - 1, max_frames).round().astype(int))
        notes.append(f"{len(t)} poses shown as {len(keep)} animation frames")
        t, p, a, R = t[keep], p[keep], a[keep], R[keep]
        if tensions is not None and np.ndim(tensions) == 2:
            tensions = np.asarray(tensions)[keep]
        if np.ndim(gamma) == 1:
            gamma = np.asarray(gamma)[keep]
    T = len(t)
    hover = None
    if catenary:
        # Sagging cables: the curves, the tension along them and their sag.
        given = None if tensions is None else _tensions(robot, p, R, gamma, tensions)[0]
        out = catenary_cables(robot, p, R, gamma, given)
        curves, tau_v, hover, tau, status, sag, cat_rims = out
        status = status if tensions is None else np.full(T, "given")
        notes.append(f"catenary cables: sag up to {1e3 * float(sag.max(initial=0.0)):.1f} mm")
    else:
        tau, status = _tensions(robot, p, R, gamma, tensions)
    animated = T > 1

    def frames(x):
        """(T, n, 3) for a moving node, (n, 3) for a still view."""
        return x if animated else x[0]

    nodes: list[Node] = []
    bounds = (
        np.asarray(robot.frame_bounds, dtype=float)
        if robot.frame_bounds is not None
        else np.stack(
            [
                np.minimum(robot.exit_points.min(0), p.min(0)) - 0.2,
                np.maximum(robot.exit_points.max(0), p.max(0)) + 0.2,
            ],
            axis=-1,
        )
    )
    size = bounds[:, 1] - bounds[:, 0]
    nodes.append(
        Node(
            "frame",
            "lines",
            _box_edges(box_corners(size, bounds.mean(axis=1))),
            color=COLORS["frame"],
            size=2.0,
        )
    )
    names = tuple(f"cable {n}" for n in robot.cable_names)
    nodes.append(
        Node(
            "exit_points",
            "points",
            robot.exit_points,
            color=COLORS["exit_points"],
            labels=tuple(f"A{n}" for n in robot.cable_names),
            size=4.0,
        )
    )
    # Anchors B_i in F0: p + R b_i, shape (T, m, 3).
    B = p[:, None, :] + np.einsum("tij,mj->tmi", R, robot.anchors)
    A = np.broadcast_to(robot.exit_points, B.shape)
    if robot.has_exit_pulleys:
        # The wrap over each wheel, from the exit point to the tangent point, then the
        # free segment (docs/cable-models.md); a branch without a pulley stays straight.
        wrap_pts, rims = _exit_pulley_paths(robot, B)
    if catenary:
        # The curve (over a pulley, the wrap first) and the separator.
        per = CATENARY_POINTS + 1 + (WRAP_POINTS if robot.has_exit_pulleys else 0)
        cables = curves
        if cat_rims is not None:
            rims = cat_rims  # the wheels turned into the catenaries' planes
    elif robot.has_exit_pulleys:
        cables = _polyline(np.concatenate([wrap_pts, B[..., None, :]], axis=-2))
        per = WRAP_POINTS + 3  # the wrap, B and the separator
    else:
        cables = _polyline(np.stack([A, B], axis=-2))  # (T, 3m, 3)
        per = 3
    if not catenary:
        tau_v = np.repeat(tau, per, axis=-1)  # one value per vertex, separator included
    lo = float(robot.tension_limits[:, 0].min())
    hi = float(robot.tension_limits[:, 1].max())
    # Colour range: from tau_min to the largest tension shown (rounded up to 10 N, at most
    # tau_max), so that typical tensions (tens of N against a 150 N limit) are told apart.
    finite = tau[np.isfinite(tau)]
    top = float(np.ceil(max(finite.max(), lo + 1.0) / 10.0) * 10.0) if finite.size else hi
    c_hi = min(hi, top) if top > lo else hi
    nodes.append(
        Node(
            "cables",
            "lines",
            frames(cables),
            values=frames(tau_v),
            value_range=(lo, c_hi),
            value_label="tension (N)",
            colorscale="Plasma",
            labels=tuple(np.repeat(names, per)),
            size=5.0,
            hover=None if hover is None else frames(hover),
        )
    )
    if robot.has_exit_pulleys:
        nodes.append(
            Node(
                "exit_pulleys",
                "lines",
                frames(rims),
                color=COLORS["exit_pulleys"],
                labels=tuple(
                    np.repeat(
                        [
                            f"pulley {n}"
                            for n, r in zip(
                                robot.cable_names, robot.exit_pulley_radius, strict=True
                            )
                            if r > 0
                        ],
                        4 * WRAP_POINTS + 2,
                    )
                ),
                size=2.0,
            )
        )
    nodes.append(
        Node(
            "anchors",
            "points",
            frames(B),
            color=COLORS["anchors"],
            labels=tuple(f"B{n}" for n in robot.cable_names),
            size=3.0,
            group="platform",
        )
    )
    if np.all(robot.box_size > 0):
        corners = box_corners(robot.box_size, p, R)  # (T, 8, 3)
        nodes.append(
            Node(
                "platform",
                "mesh",
                frames(corners),
                faces=BOX_FACES,
                color=COLORS["platform"],
                opacity=0.35,
                group="platform",
            )
        )
        nodes.append(
            Node(
                "platform_edges",
                "lines",
                frames(_box_edges(corners)),
                color=COLORS["platform_edges"],
                size=3.0,
                group="platform",
            )
        )
    if robot.pulley is not None:
        n, e1, e2 = _pulley_basis(robot)
        c = np.asarray(robot.pulley.center, dtype=float)
        r = robot.pulley_radius
        L = pointer_length(robot)
        phi = np.linspace(0.0, 2 * np.pi, RIM_POINTS)
        rim_f1 = c + r * (np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2)
        rim = p[:, None, :] + np.einsum("tij,kj->tki", R, rim_f1)
        nodes.append(
            Node(
                "pulley",
                "lines",
                frames(rim),
                color=COLORS["pulley"],
                size=6.0,
                labels=(f"pulley r_p = {r * 1e3:.0f} mm",) * RIM_POINTS,
                group="platform",
            )
        )
        # Arrow from the pulley centre along alpha (positive counter-clockwise about n): the
        # shaft, a NaN break, then the head's two barbs (a quarter of the length, +-30 deg).
        d_f1 = np.cos(a)[:, None] * e1 + np.sin(a)[:, None] * e2  # (T, 3)
        s_f1 = np.cross(n, d_f1)  # in the pulley plane, 90 deg ahead of d
        tip_f1 = c + L * d_f1
        h = 0.25 * L
        back = tip_f1 - h * np.cos(np.pi / 6) * d_f1
        side = h * np.sin(np.pi / 6) * s_f1
        ptr_f1 = np.stack(
            [
                np.broadcast_to(c, tip_f1.shape),
                tip_f1,
                np.full_like(tip_f1, np.nan),
                back + side,
                tip_f1,
                back - side,
            ],
            axis=1,
        )  # (T, 6, 3)
        ptr = p[:, None, :] + np.einsum("tij,tkj->tki", R, ptr_f1)
        deg = np.degrees(a)
        nodes.append(
            Node(
                "alpha_pointer",
                "lines",
                frames(ptr),
                color=COLORS["alpha_pointer"],
                size=7.0,
                labels=None,
                group="platform",
            )
        )
        # Arc swept from alpha = 0 to the current alpha (0.7 of the pointer length).
        s = np.linspace(0.0, 1.0, ARC_POINTS)
        ang = a[:, None] * s[None, :]  # (T, K)
        arc_f1 = c + 0.7 * L * (np.cos(ang)[..., None] * e1 + np.sin(ang)[..., None] * e2)
        arc = p[:, None, :] + np.einsum("tij,tkj->tki", R, arc_f1)
        nodes.append(
            Node(
                "alpha_arc",
                "lines",
                frames(arc),
                color=COLORS["alpha_arc"],
                size=3.0,
                labels=None,
                group="platform",
            )
        )
        if not animated:
            notes.append(f"alpha = {deg[0]:.1f} deg")
    if workspace is not None:
        wp, wm = workspace_samples(workspace, max_points=max_workspace_points)
        if len(wp):
            finite = wm[np.isfinite(wm)]
            rng = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
            if rng[0] == rng[1]:
                rng = (rng[0], rng[0] + 1.0)
            nodes.append(
                Node(
                    "workspace",
                    "points",
                    wp,
                    values=wm,
                    value_range=rng,
                    value_label="capacity margin",
                    colorscale="Viridis",
                    size=2.0,
                    opacity=WORKSPACE_OPACITY,
                    group="workspace",
                )
            )
        else:
            notes.append("the workspace has no feasible point")
    if path is not None:
        path = np.asarray(path, dtype=float)
        if path.ndim != 2 or path.shape[1] != 3:
            raise ShapeError(f"path: expected shape (n, 3), got {path.shape}")
    elif animated:
        path = p
    if path is not None:
        nodes.append(Node("path", "lines", path, color=COLORS["path"], size=3.0, group="motion"))
    failed = np.asarray(status).astype(str)
    failed = failed[(failed != "ok") & (failed != "given")]
    if failed.size:
        kinds, counts = np.unique(failed, return_counts=True)
        why = ", ".join(f"{c} {k}" for k, c in zip(kinds, counts, strict=True))
        notes.append(
            f"{failed.size} of {T} frames have no tensions within the limits "
            f"({lo:g}-{hi:g} N): {why}"
        )
    return Scene(
        title=title or f"{robot.name}",
        robot_name=robot.name,
        nodes=tuple(nodes),
        times=t,
        position=p,
        alpha=a,
        rotation=R,
        tensions=tau,
        tension_status=np.asarray(status).astype(str),
        bounds=bounds,
        notes=tuple(notes),
    )
