"""Render a :class:`~cablekit.viewer.scene.Scene` to one self-contained HTML file (plotly).

The file embeds plotly.js (``include_plotlyjs=True``), so it opens offline in any browser.
Animated scenes get plotly frames, a play/pause menu and a time slider. Each dynamic node is
one trace whose coordinates (and colour values) the frames replace.
"""

from __future__ import annotations

from html import escape
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import require
from ..fileio import atomic_write
from .scene import Node, Scene

__all__ = [
    "GRAPH_ID",
    "LEGEND_NAMES",
    "NOTES_ID",
    "legend_name",
    "scene_figure",
    "scene_html",
    "write_html",
]

GRAPH_ID = "cablekit-view"
"""The id of the plotly graph div in the generated page (scripts and tests look it up)."""

FRAME_MS = 100
"""Playback: milliseconds per animation frame (a 300-frame motion plays in 30 s)."""

# plotly.js rejects the promise of an animation that another one interrupts (Pause, or a
# slider step during playback) with no reason; unhandled, it shows as an error in the console.
# Only those reason-less rejections are marked handled: every real error still shows.
_POST_SCRIPT = """
window.addEventListener('unhandledrejection', function (ev) {
  if (ev.reason === undefined) { ev.preventDefault(); }
});
"""

_COLORBAR_X = {"cables": 1.0, "workspace": 1.12}

LEGEND_NAMES = {
    "frame": "frame",
    "exit_points": "exit points",
    "exit_pulleys": "exit pulleys",
    "anchors": "anchor points",
    "cables": "cables",
    "platform": "platform",
    "platform_edges": "platform edges",
    "pulley": "pulley",
    "alpha_pointer": "pulley angle alpha",
    "alpha_arc": "alpha arc",
    "workspace": "workspace",
    "path": "path",
}
"""Legend text of each node (nodes not listed: their name with spaces for underscores)."""

NOTES_ID = "cablekit-notes"
"""The id of the notes line of the page (below plotly's toolbar, top right)."""


def legend_name(node: Node) -> str:
    """The legend text of a node, for people (``exit points``, not ``exit_points``).

    Parameters
    ----------
    node : Node
        A node of a scene.

    Returns
    -------
    str
    """
    return LEGEND_NAMES.get(node.name, node.name.replace("_", " "))


def _xyz(points: np.ndarray) -> dict:
    # NaN rows separate polylines; plotly's JSON encoder writes them as null (a gap).
    # Rounded to 10 um: far below what a view resolves, and it halves the file size.
    p = np.round(points, 5)
    return {"x": p[:, 0], "y": p[:, 1], "z": p[:, 2]}


def _trace(go, node: Node, frame: int, *, full: bool):
    """The plotly trace of ``node`` in animation frame ``frame``.

    ``full`` gives every attribute (the first frame); otherwise only what changes.
    """
    pts = node.points_at(frame)
    vals = node.values_at(frame)
    if node.kind == "mesh":
        kw = _xyz(pts)
        if full:
            kw.update(
                i=node.faces[:, 0],
                j=node.faces[:, 1],
                k=node.faces[:, 2],
                color=node.color,
                opacity=node.opacity,
                flatshading=True,
                name=legend_name(node),
                meta=node.name,
                legendgroup=node.group,
                showlegend=True,
                hoverinfo="name",
            )
        return go.Mesh3d(**kw)
    kw = _xyz(pts)
    mode = "lines" if node.kind == "lines" else "markers"
    if vals is not None:
        color = {"color": vals}
        if full:
            lo, hi = node.value_range
            color.update(
                colorscale=node.colorscale,
                cmin=lo,
                cmax=hi,
                showscale=True,
                colorbar={
                    "title": {"text": node.value_label},
                    "x": _COLORBAR_X.get(node.name, 1.0),
                    "len": 0.6,
                },
            )
    else:
        color = {"color": node.color} if full else {}
    if mode == "lines":
        style = dict(color, width=node.size) if full else color
        kw["line"] = style
    else:
        style = dict(color, size=node.size, opacity=node.opacity) if full else color
        kw["marker"] = style
    if full:
        # A legend entry of a line with per-vertex colours makes plotly.js warn (it cannot
        # draw an array colour as a swatch): the colour bar names those nodes instead.
        legend = not (mode == "lines" and vals is not None)
        kw.update(
            mode=mode,
            name=legend_name(node),
            meta=node.name,
            legendgroup=node.group,
            showlegend=legend,
        )
        if vals is None and node.labels is not None:
            kw.update(text=list(node.labels), hoverinfo="text")
        elif vals is not None and node.labels is None:
            kw.update(text=[f"{node.value_label}: {v:.3g}" for v in vals], hoverinfo="text")
    if node.hover is not None:
        # The node's own hover text per vertex and frame (a sagging cable's tension and sag).
        kw.update(text=node.hover_at(frame).tolist())
        if full:
            kw["hoverinfo"] = "text"
    elif vals is not None and node.labels is not None:
        # Per-vertex hover text with the current value (a cable's name and tension).
        kw.update(text=[f"{lab}: {v:.1f}" for lab, v in zip(node.labels, vals, strict=True)])
        if full:
            kw["hoverinfo"] = "text"
    return go.Scatter3d(**kw)


def _frame_title(scene: Scene, k: int) -> str:
    parts = [scene.title]
    if scene.animated:
        parts.append(f"t = {scene.times[k]:.2f} s")
    p = scene.position[k]
    parts.append(f"P = ({p[0]:.3f}, {p[1]:.3f}, {p[2]:.3f}) m")
    if "alpha_pointer" in scene:
        # Only a robot with a pulley has an angle alpha to show.
        parts.append(f"alpha = {np.degrees(scene.alpha[k]):.1f} deg")
    if scene.tension_status[k] not in ("ok", "given"):
        parts.append(f"tensions: {scene.tension_status[k]}")
    return "   ".join(parts)


def scene_figure(scene: Scene):
    """The plotly Figure of a scene (frames, play/pause and slider when animated).

    Parameters
    ----------
    scene : Scene
        What to draw (:func:`cablekit.viewer.build_scene`).

    Returns
    -------
    plotly.graph_objects.Figure
    """
    go = require("plotly.graph_objects", feature="the 3-D viewer", extra="viewer")
    traces = [_trace(go, n, 0, full=True) for n in scene.nodes]
    b = scene.bounds
    span = b[:, 1] - b[:, 0]
    layout = {
        "title": {"text": _frame_title(scene, 0), "x": 0.02, "font": {"size": 14}},
        "scene": {
            "xaxis": {"title": {"text": "x (m)"}, "range": list(b[0])},
            "yaxis": {"title": {"text": "y (m)"}, "range": list(b[1])},
            "zaxis": {"title": {"text": "z (m)"}, "range": list(b[2])},
            "aspectmode": "manual",
            "aspectratio": dict(zip("xyz", (span / span.max()).tolist(), strict=True)),
            "camera": {"eye": {"x": 1.5, "y": -1.6, "z": 0.9}},
        },
        # Top left, under the title: clear of the play/pause buttons and the slider at the
        # bottom, of plotly's toolbar and the colour bars on the right.
        "legend": {"x": 0.0, "y": 1.0, "yanchor": "top", "bgcolor": "rgba(255,255,255,0.6)"},
        "margin": {"l": 0, "r": 0, "t": 40, "b": 0},
        "paper_bgcolor": "white",
        "uirevision": "keep",
    }
    menus = []
    if "workspace" in scene:
        # A toggle for the cloud (a click on its legend entry does the same).
        wi = scene.names.index("workspace")
        menus.append(
            {
                "type": "buttons",
                "x": 0.0,
                "y": 1.0,
                "xanchor": "left",
                "yanchor": "top",
                "showactive": False,
                # No button active: the first click applies args (hide), the next args2.
                "active": -1,
                "buttons": [
                    {
                        "label": "Show / hide the workspace",
                        "method": "restyle",
                        "args": [{"visible": False}, [wi]],
                        "args2": [{"visible": True}, [wi]],
                    }
                ],
            }
        )
        layout["legend"]["y"] = 0.93
    frames = []
    if scene.animated:
        dyn = [i for i, n in enumerate(scene.nodes) if n.dynamic]
        for k in range(scene.n_frames):
            frames.append(
                go.Frame(
                    name=str(k),
                    data=[_trace(go, scene.nodes[i], k, full=False) for i in dyn],
                    traces=dyn,
                    layout={"title": {"text": _frame_title(scene, k)}},
                )
            )
        anim = {
            "frame": {"duration": FRAME_MS, "redraw": True},
            "transition": {"duration": 0},
            "fromcurrent": True,
            "mode": "immediate",
        }
        menus.insert(
            0,
            {
                "type": "buttons",
                "direction": "left",
                "x": 0.02,
                "y": 0.06,
                "xanchor": "left",
                "yanchor": "top",
                "pad": {"t": 40, "r": 10},
                "showactive": False,
                "buttons": [
                    {"label": "Play", "method": "animate", "args": [None, anim]},
                    {
                        "label": "Pause",
                        "method": "animate",
                        "args": [
                            [None],
                            {"frame": {"duration": 0, "redraw": False}, "mode": "immediate"},
                        ],
                    },
                ],
            },
        )
        layout["sliders"] = [
            {
                "active": 0,
                "x": 0.15,
                "len": 0.8,
                "y": 0.06,
                "yanchor": "top",
                "currentvalue": {"prefix": "t = ", "suffix": " s"},
                "pad": {"t": 30},
                "steps": [
                    {
                        "label": f"{scene.times[k]:.1f}",
                        "method": "animate",
                        "args": [
                            [str(k)],
                            {
                                "frame": {"duration": 0, "redraw": True},
                                "mode": "immediate",
                                "transition": {"duration": 0},
                            },
                        ],
                    }
                    for k in range(scene.n_frames)
                ],
            }
        ]
        layout["margin"]["b"] = 90
    if menus:
        layout["updatemenus"] = menus
    return go.Figure(data=traces, layout=layout, frames=frames or None)


def scene_html(scene: Scene) -> str:
    """The scene as one self-contained HTML page (plotly.js embedded).

    Parameters
    ----------
    scene : Scene
        What to draw (:func:`cablekit.viewer.build_scene`).

    Returns
    -------
    str
        The HTML page, with plotly.js and the scene's notes.
    """
    pio = require("plotly.io", feature="the 3-D viewer", extra="viewer")
    fig = scene_figure(scene)
    body = pio.to_html(
        fig,
        include_plotlyjs=True,
        full_html=True,
        div_id=GRAPH_ID,
        auto_play=False,
        default_width="100%",
        default_height="100vh",
        config={"displaylogo": False, "responsive": True},
        post_script=_POST_SCRIPT if scene.animated else None,
    )

    # The generator tag marks the page as cablekit's (cablekit.output_kinds, view-html).
    body = body.replace(
        "<head>", f'<head>\n    <meta name="generator" content="cablekit {__version__}" />', 1
    )
    if scene.notes:
        notes = "; ".join(escape(n) for n in scene.notes)
        body = body.replace(
            "<body>",
            f'<body><div id="{NOTES_ID}" style="font:12px sans-serif;position:absolute;'
            # Below plotly's toolbar (top right, in the 40-px top margin).
            f'right:8px;top:44px;z-index:10;color:#555;text-align:right">{notes}</div>',
            1,
        )
    return body


def write_html(scene: Scene, path, *, force: bool = False) -> Path:
    """Write :func:`scene_html` to ``path`` atomically; return the path.

    Parameters
    ----------
    scene : Scene
    path : path-like
        The HTML file (see :func:`cablekit.fileio.check_output`).
    force : bool
        Replace a view written earlier by cablekit.
    """
    return atomic_write(path, scene_html(scene), kind="view-html", force=force)
