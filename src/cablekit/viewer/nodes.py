"""The elements of a scene as plain data (:mod:`cablekit.viewer.scene`): a :class:`Node` (named
points, lines or a mesh, still or one row per animation frame, with values mapped to colour)
and the :class:`Scene` that holds the nodes and the time axis of the animation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, ShapeError
from ..fileio import to_jsonable

__all__ = [
    "Node",
    "Scene",
    "KINDS",
]


KINDS = ("lines", "points", "mesh")


@dataclass(frozen=True, eq=False)
class Node:
    """One named element of a scene.

    Attributes
    ----------
    name : str
        Unique within the scene (``cables``, ``platform``, ...).
    kind : {'lines', 'points', 'mesh'}
        Polylines (NaN rows separate pieces), markers, or a triangle mesh.
    points : ndarray, shape (n, 3) or (T, n, 3)
        Vertices in F0 (m); three axes when the node moves with the animation.
    color : str
        A '#rrggbb' colour, used when ``values`` is None.
    faces : ndarray (f, 3) of int, optional
        Triangles of a mesh.
    values : ndarray, shape (n,) or (T, n), optional
        A scalar per vertex, mapped to colour over ``value_range`` with ``colorscale``.
    value_range : (float, float), optional
    value_label : str
        What the values are, with unit (shown on the colour bar).
    colorscale : str
        A colour scale name the renderer knows (plotly names).
    labels : tuple of str, optional
        Hover text per vertex.
    size : float
        Line width or marker size (px).
    opacity : float
    group : str
        A legend group (``robot``, ``platform``, ``workspace``, ``motion``).
    hover : ndarray of str, shape (n,) or (T, n), optional
        Hover text per vertex (and frame), in place of ``labels`` and the value.
    """

    name: str
    kind: str
    points: np.ndarray
    color: str = "#444444"
    faces: np.ndarray | None = None
    values: np.ndarray | None = None
    value_range: tuple[float, float] | None = None
    value_label: str = ""
    colorscale: str = "Viridis"
    labels: tuple[str, ...] | None = None
    size: float = 4.0
    opacity: float = 1.0
    group: str = "robot"
    hover: np.ndarray | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise InputError(f"node {self.name}: kind must be one of {KINDS}, got {self.kind!r}")
        p = np.asarray(self.points, dtype=float)
        if p.ndim not in (2, 3) or p.shape[-1] != 3:
            raise ShapeError(
                f"node {self.name}: points: expected shape (n, 3) or (T, n, 3), got {p.shape}"
            )
        object.__setattr__(self, "points", p)
        if self.values is not None:
            v = np.asarray(self.values, dtype=float)
            if v.shape != p.shape[:-1] and v.shape != p.shape[-2:-1]:
                raise ShapeError(
                    f"node {self.name}: values: expected shape {p.shape[:-1]}, got {v.shape}"
                )
            object.__setattr__(self, "values", v)
        if self.hover is not None:
            h = np.asarray(self.hover, dtype=str)
            if h.shape != p.shape[:-1] and h.shape != p.shape[-2:-1]:
                raise ShapeError(
                    f"node {self.name}: hover: expected shape {p.shape[:-1]}, got {h.shape}"
                )
            object.__setattr__(self, "hover", h)

    @property
    def dynamic(self) -> bool:
        """True when the node changes from one animation frame to the next."""
        return (
            self.points.ndim == 3
            or (self.values is not None and self.values.ndim == 2)
            or (self.hover is not None and self.hover.ndim == 2)
        )

    def points_at(self, frame: int) -> np.ndarray:
        """Vertices (n, 3) shown in animation frame ``frame``."""
        return self.points[frame] if self.points.ndim == 3 else self.points

    def values_at(self, frame: int) -> np.ndarray | None:
        """Per-vertex values (n,) in frame ``frame`` (None when the node has none)."""
        if self.values is None:
            return None
        return self.values[frame] if self.values.ndim == 2 else self.values

    def hover_at(self, frame: int) -> np.ndarray | None:
        """Hover texts (n,) in frame ``frame`` (None when the node has none)."""
        if self.hover is None:
            return None
        return self.hover[frame] if self.hover.ndim == 2 else self.hover

    def to_dict(self) -> dict:
        """Plain JSON-able data (NaN separators become None)."""

        d = {
            "name": self.name,
            "kind": self.kind,
            "color": self.color,
            "points": self.points,
            "size": self.size,
            "opacity": self.opacity,
            "group": self.group,
        }
        if self.faces is not None:
            d["faces"] = self.faces
        if self.values is not None:
            d.update(
                values=self.values,
                value_range=self.value_range,
                value_label=self.value_label,
                colorscale=self.colorscale,
            )
        if self.labels is not None:
            d["labels"] = list(self.labels)
        if self.hover is not None:
            d["hover"] = self.hover.tolist()
        return to_jsonable(d)


@dataclass(frozen=True, eq=False)
class Scene:
    """A 3-D view of a robot, possibly animated.

    Attributes
    ----------
    title : str
    robot_name : str
    nodes : tuple of Node
    times : ndarray (T,)
        Time of each animation frame (s); a single frame for a still view.
    position : ndarray (T, 3)
        Platform position P in each frame (m).
    alpha : ndarray (T,)
        Pulley angle (rad).
    rotation : ndarray (T, 3, 3)
    tensions : ndarray (T, m)
        Cable tensions drawn (N).
    tension_status : ndarray (T,) of str
        ``ok`` or the solver's status (``out-of-bounds``, ``singular``, ``infeasible``).
    bounds : ndarray (3, 2)
        The box to show (m).
    notes : tuple of str
        Remarks shown beside the view (e.g. how the motion was resampled).
    """

    title: str
    robot_name: str
    nodes: tuple[Node, ...]
    times: np.ndarray
    position: np.ndarray
    alpha: np.ndarray
    rotation: np.ndarray
    tensions: np.ndarray
    tension_status: np.ndarray
    bounds: np.ndarray
    notes: tuple[str, ...] = field(default=())

    def __post_init__(self):
        names = [n.name for n in self.nodes]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise InputError(f"scene: node names must be unique, repeated: {dup}")
        T = len(self.times)
        for n in self.nodes:
            if n.points.ndim == 3 and n.points.shape[0] != T:
                raise ShapeError(
                    f"node {n.name}: points have {n.points.shape[0]} frames, the scene has {T}"
                )

    @property
    def n_frames(self) -> int:
        return len(self.times)

    @property
    def animated(self) -> bool:
        return self.n_frames > 1

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(n.name for n in self.nodes)

    def node(self, name: str) -> Node:
        """The node called ``name`` (InputError listing the names if there is none)."""
        for n in self.nodes:
            if n.name == name:
                return n
        raise InputError(f"scene has no node {name!r}; it has {list(self.names)}")

    def __contains__(self, name: str) -> bool:
        return name in self.names

    def to_dict(self) -> dict:
        """The whole scene as plain JSON-able data."""

        return to_jsonable(
            {
                "title": self.title,
                "robot": self.robot_name,
                "times": self.times,
                "position": self.position,
                "alpha": self.alpha,
                "tensions": self.tensions,
                "tension_status": self.tension_status.tolist(),
                "bounds": self.bounds,
                "notes": list(self.notes),
                "nodes": [n.to_dict() for n in self.nodes],
            }
        )
