"""3-D views of cable robots: a scene model (plain data) and its HTML rendering (plotly).

>>> import cablekit as ck
>>> from cablekit.viewer import build_scene
>>> scene = build_scene(ck.load_robot("cdsmg-b"))
>>> sorted(scene.names)[:3]
['alpha_arc', 'alpha_pointer', 'anchors']

:func:`write_html` needs the ``viewer`` extra (plotly); the scene model does not.
"""

from __future__ import annotations

from ..fileio import check_output
from .render import scene_html as _html
from .render import write_html as _write
from .scene import (
    DEFAULT_MAX_FRAMES,
    Node,
    Scene,
    box_corners,
    build_scene,
    trajectory_samples,
    workspace_samples,
)

__all__ = [
    "DEFAULT_MAX_FRAMES",
    "Node",
    "Scene",
    "box_corners",
    "build_scene",
    "scene_html",
    "trajectory_samples",
    "workspace_samples",
    "write_html",
    "write_view",
]


def scene_html(scene: Scene) -> str:
    """One self-contained HTML page of the scene (see :mod:`cablekit.viewer.render`).

    Parameters
    ----------
    scene : Scene
        What to draw (:func:`build_scene`).

    Returns
    -------
    str
    """

    return _html(scene)


def write_html(scene: Scene, path, *, force: bool = False):
    """Write the scene's HTML page atomically to ``path``; return the path.

    ``force`` replaces a view written earlier by cablekit; anything else at ``path`` is
    refused (see :func:`cablekit.fileio.check_output`).

    Parameters
    ----------
    scene : Scene
        What to draw (:func:`build_scene`).
    path : path-like
        The HTML file.
    force : bool
        Replace a view written earlier by cablekit.

    Returns
    -------
    Path
    """

    return _write(scene, path, force=force)


def write_view(
    robot,
    path,
    *,
    trajectory=None,
    workspace=None,
    gamma=0.0,
    title: str | None = None,
    max_frames: int = DEFAULT_MAX_FRAMES,
    force: bool = False,
    cable_model: str | None = None,
):
    """Build the scene of ``robot`` (home pose, or along ``trajectory``) and write it as HTML.

    Parameters
    ----------
    robot : Robot
    path : path-like
    trajectory : object, optional
        See :func:`trajectory_samples`; a mapping may also hold ``rotation`` (T, 3, 3) and
        ``tensions`` (T, m) of a recorded run (see :func:`cablekit.viewer.inputs.read_trajectory`).
    workspace : object, optional
        See :func:`workspace_samples`.
    gamma : float
        Pulley moment for the tensions (N m).
    title : str, optional
    max_frames : int
        Largest number of animation frames (motions are resampled).
    force : bool
        Replace a view written earlier by cablekit (anything else at ``path`` is refused).
    cable_model : {'straight', 'elastic', 'catenary'}, optional
        Default: the robot's; ``catenary`` draws the sagging cables (:func:`build_scene`).

    Returns
    -------
    Scene
        The scene that was written.
    """

    check_output(path, "view-html", force=force)
    if isinstance(trajectory, dict) and ("rotation" in trajectory or "tensions" in trajectory):
        # A recorded run (orientation and/or tensions per sample): frames are picked from
        # the samples, never interpolated, so that pose and tensions stay consistent.
        scene = build_scene(
            robot,
            trajectory["position"],
            alpha=trajectory.get("alpha"),
            rotation=trajectory.get("rotation"),
            times=trajectory["t"],
            tensions=trajectory.get("tensions"),
            gamma=gamma,
            workspace=workspace,
            title=title,
            max_frames=max_frames,
            cable_model=cable_model,
        )
    elif trajectory is not None:
        t, p, a = trajectory_samples(trajectory, max_frames=max_frames)
        scene = build_scene(
            robot,
            p,
            alpha=a,
            times=t,
            gamma=gamma,
            workspace=workspace,
            title=title,
            max_frames=max_frames,
            cable_model=cable_model,
        )
    else:
        scene = build_scene(
            robot, gamma=gamma, workspace=workspace, title=title, cable_model=cable_model
        )
    write_html(scene, path, force=force)
    return scene
