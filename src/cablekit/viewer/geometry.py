"""The geometry of a scene (:mod:`cablekit.viewer.scene`): boxes and their faces and edges,
NaN-separated polylines, the cables' wraps over the exit pulleys and the wheels' rims, the
pulley's basis and the length of the drawn alpha pointer. In F0 (m), plain arrays.
"""

from __future__ import annotations

import numpy as np

from ..kernels.pulley import exit_pulley_geometry
from ..model.robot import Robot

__all__ = [
    "box_corners",
    "BOX_FACES",
    "BOX_EDGES",
    "WRAP_POINTS",
]

# Corners of the unit box (+-1/2) in the order used by BOX_FACES and BOX_EDGES.
_UNIT_CORNERS = 0.5 * np.array(
    [
        [-1, -1, -1],
        [1, -1, -1],
        [1, 1, -1],
        [-1, 1, -1],
        [-1, -1, 1],
        [1, -1, 1],
        [1, 1, 1],
        [-1, 1, 1],
    ],
    dtype=float,
)

BOX_FACES = np.array(
    [
        [0, 1, 2],
        [0, 2, 3],
        [4, 5, 6],
        [4, 6, 7],
        [0, 1, 5],
        [0, 5, 4],
        [1, 2, 6],
        [1, 6, 5],
        [2, 3, 7],
        [2, 7, 6],
        [3, 0, 4],
        [3, 4, 7],
    ],
    dtype=int,
)
"""Triangles (12, 3) of a box over the corners of :func:`box_corners` (outward order not
guaranteed: the renderer draws both sides)."""

BOX_EDGES = ((0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4))
BOX_EDGES += ((0, 4), (1, 5), (2, 6), (3, 7))


WRAP_POINTS = 12
"""Points of each cable's wrap over its exit pulley in the view (exit point to tangent
point); the wheel's rim is drawn with 4 times as many."""


def box_corners(size, position=None, rotation=None) -> np.ndarray:
    """Corners of a box of edge lengths ``size`` centred on ``position``.

    Parameters
    ----------
    size : array_like (3,)
        Edge lengths along the box axes (m).
    position : array_like (..., 3), optional
        P in F0 (m).
    rotation : array_like (..., 3, 3), optional

    Returns
    -------
    ndarray (..., 8, 3)
        In the corner order of :data:`BOX_FACES`.
    """
    c = _UNIT_CORNERS * np.asarray(size, dtype=float)
    if rotation is not None:
        c = np.einsum("...ij,kj->...ki", np.asarray(rotation, dtype=float), c)
    if position is not None:
        c = np.asarray(position, dtype=float)[..., None, :] + c
    return c


def _polyline(pieces: np.ndarray) -> np.ndarray:
    """Join pieces (..., k, v, 3) into one NaN-separated polyline (..., k*(v+1), 3)."""
    pad = np.full(pieces.shape[:-2] + (1, 3), np.nan)
    pad = np.broadcast_to(pad, pieces.shape[:-2] + (1, 3))
    joined = np.concatenate([pieces, pad], axis=-2)
    return joined.reshape(pieces.shape[:-3] + (-1, 3))


def _exit_pulley_paths(robot: Robot, B: np.ndarray):
    """The wraps (T, m, WRAP_POINTS + 1, 3), from each exit point to its tangent point, and
    the rims of the wheels (T, k * (4 WRAP_POINTS + 2), 3) as a polyline, for anchor points
    B (T, m, 3); straight branches have their exit point repeated as the wrap."""
    g = exit_pulley_geometry(
        B,
        robot.exit_points,
        robot.exit_pulley_axis,
        robot.exit_pulley_radius,
        robot.exit_pulley_max_wrap,
    )
    r = robot.exit_pulley_radius
    u = robot.exit_pulley_axis
    e = g.swivel_direction
    C = g.centers

    def on_wheel(phi):
        # C + r (-cos phi e + sin phi u): phi = 0 at the exit point, phi = beta at T.
        c, sn = np.cos(phi)[..., None], np.sin(phi)[..., None]
        return C[..., None, :] + r[:, None, None] * (-c * e[..., None, :] + sn * u[:, None, :])

    s = np.linspace(0.0, 1.0, WRAP_POINTS + 1)
    wraps = on_wheel(g.wrap[..., None] * s)
    full = np.linspace(0.0, 2 * np.pi, 4 * WRAP_POINTS + 1)
    rims = on_wheel(np.broadcast_to(full, g.wrap.shape + full.shape))[:, r > 0]
    return wraps, _polyline(rims)


def _box_edges(corners: np.ndarray) -> np.ndarray:
    idx = np.array(BOX_EDGES)
    return _polyline(corners[..., idx, :])


def _pulley_basis(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Axis n and the in-plane directions e1 (alpha = 0) and e2 = n x e1, in F1."""
    n = np.asarray(robot.pulley.axis, dtype=float)
    n = n / np.linalg.norm(n)
    # alpha = 0 points along x1 projected onto the pulley plane (y1 if x1 is the axis).
    ref = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = ref - n * (ref @ n)
    e1 /= np.linalg.norm(e1)
    return n, e1, np.cross(n, e1)


def pointer_length(robot: Robot) -> float:
    """Length of the drawn alpha pointer (m).

    The real pulley (r_p = 4 cm on the CDSMG) is hard to see in a 4 m frame, so the pointer is
    drawn at 40 % of the platform's smaller half-width when that is longer than r_p.

    Parameters
    ----------
    robot : Robot
        Its pulley radius and platform box.

    Returns
    -------
    float
    """
    half = 0.5 * float(np.min(robot.box_size[:2])) if np.all(robot.box_size[:2] > 0) else 0.0
    return max(robot.pulley_radius, 0.4 * half)
