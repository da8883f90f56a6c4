"""The default regions of a design space (:mod:`cablekit.design.space`): each exit point
moves on the face of the frame box it lies on, each anchor on the face of the platform box
it lies on; a point inside moves anywhere in its box.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..model.robot import Robot

__all__ = ["default_regions", "ON_FACE_TOL"]

ON_FACE_TOL = 1e-9  # a point within this of a face lies on it (m)


def _lies_on(value: float, lo: float, hi: float) -> bool:
    return abs(value - lo) <= ON_FACE_TOL or abs(value - hi) <= ON_FACE_TOL


def default_regions(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """The default regions of every branch: on the face of the frame / platform it lies on.

    An exit point on a face of the frame box (``robot.frame_bounds``) moves on that face
    (z checked first, so a point on the ceiling's edge moves on the ceiling), one inside the
    frame anywhere in it. An anchor on a face of the platform box moves on that face, one
    inside the box anywhere in it; a point platform (box of size 0) keeps its anchors.

    Parameters
    ----------
    robot : Robot
        The base robot, with its frame box and platform box.

    Returns
    -------
    exits, anchors : ndarray, shape (m, 3, 2)
        ``[lo, hi]`` per branch and axis (m), in F0 and F1.
    """
    return _default_exit_regions(robot), _default_anchor_regions(robot)


def _default_exit_regions(robot: Robot, where: str = "") -> np.ndarray:
    """Default exit regions (m, 3, 2): on the frame face each exit point lies on."""
    if robot.frame_bounds is None:
        raise InputError(
            f"design space: {where}{robot.name} declares no frame box, so there is no default "
            "region for its exit points; give `exits` (a box, or `fixed`) in a design-space "
            "file, or a frame box in the robot file"
        )
    frame = np.asarray(robot.frame_bounds, dtype=float)
    m = robot.n_cables
    ex = np.repeat(frame[None], m, axis=0)
    order = robot.plane_axes if robot.is_planar else (2, 0, 1)
    for i in range(m):
        if robot.is_planar:
            ex[i, robot.plane_normal] = robot.exit_points[i, robot.plane_normal]
        for k in order:
            v = robot.exit_points[i, k]
            if _lies_on(v, *frame[k]):
                ex[i, k] = v
                break
    # A base point slightly outside the frame (the CDSMG's loop exits stand 4 cm beyond the
    # frame's y face) widens its own region, so that the base design is in its space.
    ex[..., 0] = np.minimum(ex[..., 0], robot.exit_points)
    ex[..., 1] = np.maximum(ex[..., 1], robot.exit_points)
    return ex


def _default_anchor_regions(robot: Robot) -> np.ndarray:
    """Default anchor regions (m, 3, 2): on the platform-box face each anchor lies on."""
    half = np.asarray(robot.box_size, dtype=float) / 2.0
    box = np.stack([-half, half], axis=1)
    m = robot.n_cables
    an = np.repeat(box[None], m, axis=0)
    # A planar robot stays in its plane: the normal coordinate is pinned, and the faces
    # are the platform's edges along the two in-plane axes.
    order = robot.plane_axes if robot.is_planar else (2, 0, 1)
    for i in range(m):
        if robot.is_planar:
            an[i, robot.plane_normal] = robot.anchors[i, robot.plane_normal]
        for k in order:
            v = robot.anchors[i, k]
            if half[k] > 0 and _lies_on(v, *box[k]):
                an[i, k] = v
                break
        an[i, half == 0] = robot.anchors[i, half == 0][:, None]
    an[..., 0] = np.minimum(an[..., 0], robot.anchors)
    an[..., 1] = np.maximum(an[..., 1], robot.anchors)
    return an
