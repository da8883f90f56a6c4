"""Design spaces: where the exit points and anchors of a base robot may move.

A design space turns a vector of unit parameters ``u in [0, 1]^n`` into the exit points
``a_i`` (F0) and anchors ``b_i`` (F1) of a variant of a base robot. The parallelogram
conditions of the design reference (section 4) hold *by construction*, not as penalties:

- the branches are gathered in **groups** that move rigidly (their exit points translate
  together, and so do their anchors): each side of a declared parallelogram is a group (the
  cable loop's branches 1 and 2 form the side ``12``, so their own parallelogram
  ``a_2 - a_1 = b_2 - b_1`` is kept as in the base robot), and every other branch (or loop)
  is a group of its own;
- a parallelogram is **a base point plus a shared offset**: side A's mean exit point P and
  mean anchor Q, and one offset d, with side B at ``P + d`` and ``Q + d``. Then
  ``a_B - a_A = b_B - b_A = d`` exactly.

Every point stays inside its region (an axis-aligned box; a zero-width axis fixes that
coordinate, e.g. the ceiling ``z = 3``): the offset is drawn from the box of offsets that
both sides' regions allow, then the base point from the box that keeps both sides inside.
All boxes are computed once, when the space is compiled, so an empty one is an error before
any trial runs. A unit parameter maps linearly onto its box, so the parameter space is the
fixed cube ``[0, 1]^n`` that evolution strategies (CMA-ES) need.

**Mirror symmetry** (``symmetry``): a unit may be the mirror image of another through the
plane ``x = 0`` (``yz``) or ``y = 0`` (``xz``), in F0 and F1 alike; it has no parameters
and the source's regions are narrowed so that the image stays inside the mirror's own.
**Fixed** units keep the base geometry.

The file format (YAML or JSON; every key optional)::

    exits:   {x: [-2.0, 2.0], y: [-1.75, 1.75], z: [3.0, 3.0]}   # F0 (m); or fixed | default
    anchors: {x: [-0.25, 0.25], y: [-0.25, 0.25], z: [0.1, 0.1]} # F1 (m); or fixed | default
    cables:                         # per-branch regions, overriding the two above
      "5": {exit: {x: [1.0, 2.0], y: [1.0, 1.75], z: [3.0, 3.0]}}
    fixed: ["12-3"]                 # parallelograms (by name) or branches held as in the base
    symmetry: {plane: yz, mirror: {"6": "4", "7": "5"}}   # branch: the branch it mirrors

``default`` (the default) is the rule of :func:`default_regions`: an exit point lying on a
face of the frame moves on that face (the CDSMG's exits on the ceiling), an anchor lying on a
face of the platform box moves on that face (the top face).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..model.robot import Robot
from .regions import ON_FACE_TOL as ON_FACE_TOL
from .regions import _default_anchor_regions, _default_exit_regions, default_regions
from .spacefile import (
    Box,
    CableRegions,
    DesignSpaceSpec,
    Symmetry,
    load_space,
    parse_space,
    space_to_yaml,
)

__all__ = [
    "Box",
    "DesignSpace",
    "DesignSpaceSpec",
    "Unit",
    "compile_space",
    "default_regions",
    "default_space",
    "load_space",
    "parse_space",
    "space_to_yaml",
]

AXES = "xyz"
MIRRORS = {"yz": np.array([-1.0, 1.0, 1.0]), "xz": np.array([1.0, -1.0, 1.0])}


# ---------------------------------------------------------------------------- compiled
@dataclass(frozen=True)
class Group:
    """Branches that translate together: ``a_c = P + s_c``, ``b_c = Q + t_c``."""

    branches: tuple[int, ...]
    exit_shape: np.ndarray  # (g, 3) s_c, offsets from the mean exit point
    anchor_shape: np.ndarray  # (g, 3) t_c


@dataclass(frozen=True)
class Unit:
    """One independent part of the design: a parallelogram, or a lone group.

    Attributes
    ----------
    name : str
        The parallelogram's name, or the branch names joined by ``+``.
    groups : tuple of Group
        One (lone) or two (side A, side B of a parallelogram).
    kind : {'free', 'fixed', 'mirror'}
    mirror_of : int or None
        For ``mirror`` units: the index of the source unit.
    mirror_map : dict
        Branch index of this unit -> branch index of the source.
    exit_box, anchor_box : ndarray (3, 2)
        Box of the base points P and Q of side A (offset-independent part: lone groups).
    offset_box : ndarray (3, 2) or None
        Box of the offset d (parallelograms).
    exit_box_b, anchor_box_b : ndarray (3, 2) or None
        Boxes that side B's base points must stay in (parallelograms).
    axes : dict
        ``'offset' | 'exit' | 'anchor'`` -> the axes that have a parameter.
    """

    name: str
    groups: tuple[Group, ...]
    kind: str
    mirror_of: int | None = None
    mirror_map: dict = field(default_factory=dict)
    exit_box: np.ndarray | None = None
    anchor_box: np.ndarray | None = None
    offset_box: np.ndarray | None = None
    exit_box_b: np.ndarray | None = None
    anchor_box_b: np.ndarray | None = None
    axes: dict = field(default_factory=dict)

    @property
    def branches(self) -> tuple[int, ...]:
        return tuple(b for g in self.groups for b in g.branches)


@dataclass(frozen=True)
class Parameter:
    """One unit parameter: ``value = lo + u (hi - lo)`` of one coordinate."""

    name: str
    unit: int
    what: str  # 'offset', 'exit' or 'anchor'
    axis: int


@dataclass(frozen=True)
class DesignSpace:
    """A compiled design space over a base robot (see the module docstring).

    Attributes
    ----------
    robot : Robot
        The base robot.
    spec : DesignSpaceSpec
        The file it was compiled from.
    units : tuple of Unit
    parameters : tuple of Parameter
        In decoding order; ``names`` gives their names.
    exit_regions, anchor_regions : ndarray (m, 3, 2)
        Every branch's region (m), after symmetry.
    """

    robot: Robot
    spec: DesignSpaceSpec
    units: tuple[Unit, ...]
    parameters: tuple[Parameter, ...]
    exit_regions: np.ndarray
    anchor_regions: np.ndarray
    plane: str | None = None

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    @property
    def dimension(self) -> int:
        return len(self.parameters)

    # ------------------------------------------------------------------ decoding
    def decode(self, u) -> tuple[np.ndarray, np.ndarray]:
        """Exit points and anchors for unit parameters.

        Parameters
        ----------
        u : array_like, shape (n,) or mapping name -> value
            Each in [0, 1] (values outside are clipped: a sampler may step past the bound).

        Returns
        -------
        exit_points : ndarray (m, 3)
            In F0 (m).
        anchors : ndarray (m, 3)
            In F1 (m).
        """
        u = self._vector(u)
        A = np.array(self.robot.exit_points, dtype=float)
        B = np.array(self.robot.anchors, dtype=float)
        values: dict[tuple[int, str], np.ndarray] = {}
        k = 0
        for ui, unit in enumerate(self.units):
            if unit.kind != "free":
                continue
            v = {}
            for what in ("offset", "exit", "anchor"):
                box = self._box(unit, what, v)
                if box is None:
                    continue
                # Axes without a parameter are pinned: their box is one point (lo = hi), or
                # lo is the only value that keeps the other side inside.
                x = box[:, 0].copy()
                for ax in unit.axes.get(what, ()):
                    x[ax] = box[ax, 0] + u[k] * max(box[ax, 1] - box[ax, 0], 0.0)
                    k += 1
                v[what] = x
            values[ui] = v
            self._place(unit, v, A, B)
        for unit in self.units:
            if unit.kind == "mirror":
                mirror = MIRRORS[self.plane]
                for dst, src in unit.mirror_map.items():
                    A[dst] = mirror * A[src]
                    B[dst] = mirror * B[src]
        return A, B

    def _vector(self, u) -> np.ndarray:
        if isinstance(u, dict):
            missing = [n for n in self.names if n not in u]
            if missing:
                raise InputError(f"design parameters: missing {missing}")
            u = [u[n] for n in self.names]
        u = np.asarray(u, dtype=float).reshape(-1)
        if u.shape != (self.dimension,):
            raise InputError(
                f"design parameters: expected {self.dimension} values, got {u.shape[0]}"
            )
        if not np.all(np.isfinite(u)):
            raise InputError("design parameters: expected finite numbers, got NaN or inf")
        return np.clip(u, 0.0, 1.0)

    def _box(self, unit: Unit, what: str, v: dict) -> np.ndarray | None:
        """The box of one base quantity, given those decoded before it."""
        two = len(unit.groups) == 2
        if what == "offset":
            return unit.offset_box if two else None
        own = unit.exit_box if what == "exit" else unit.anchor_box
        if not two:
            return own
        other = unit.exit_box_b if what == "exit" else unit.anchor_box_b
        d = v["offset"]
        return np.stack(
            [np.maximum(own[:, 0], other[:, 0] - d), np.minimum(own[:, 1], other[:, 1] - d)],
            axis=1,
        )

    @staticmethod
    def _place(unit: Unit, v: dict, A: np.ndarray, B: np.ndarray) -> None:
        d = v.get("offset", np.zeros(3))
        for gi, g in enumerate(unit.groups):
            shift = d if gi == 1 else 0.0
            idx = list(g.branches)
            A[idx] = v["exit"] + shift + g.exit_shape
            B[idx] = v["anchor"] + shift + g.anchor_shape

    def encode(self, exit_points=None, anchors=None) -> np.ndarray:
        """Unit parameters of a geometry (default the base robot's), clipped into the space.

        The geometry must keep the groups' shapes; a point outside its region maps to the
        nearest parameter (so decoding gives the nearest design in the space).
        """
        A = np.asarray(self.robot.exit_points if exit_points is None else exit_points, float)
        B = np.asarray(self.robot.anchors if anchors is None else anchors, float)
        out = []
        for unit in self.units:
            if unit.kind != "free":
                continue
            g0 = unit.groups[0]
            v = {
                "exit": A[list(g0.branches)].mean(axis=0),
                "anchor": B[list(g0.branches)].mean(axis=0),
            }
            if len(unit.groups) == 2:
                g1 = unit.groups[1]
                da = A[list(g1.branches)].mean(axis=0) - v["exit"]
                db = B[list(g1.branches)].mean(axis=0) - v["anchor"]
                # Equal for a parallelogram; the anchors' offset when they differ.
                v["offset"] = db if np.any(db != 0) else da
            got = {}
            for what in ("offset", "exit", "anchor"):
                box = self._box(unit, what, got)
                if box is None:
                    continue
                x = np.clip(v[what], box[:, 0], np.maximum(box[:, 0], box[:, 1]))
                for ax in unit.axes.get(what, ()):
                    w = box[ax, 1] - box[ax, 0]
                    out.append(float((x[ax] - box[ax, 0]) / w) if w > 0 else 0.0)
                got[what] = x
        return np.array(out, dtype=float)

    def robot_for(self, u) -> Robot:
        """The base robot with the geometry of unit parameters ``u``."""
        A, B = self.decode(u)
        return self.robot.replace(exit_points=A, anchors=B)

    def describe(self) -> list[dict]:
        """One row per unit: name, kind, branches, parameters (for ``design space``)."""
        rows = []
        names = self.robot.cable_names
        for unit in self.units:
            rows.append(
                {
                    "unit": unit.name,
                    "kind": unit.kind,
                    "branches": [names[b] for b in unit.branches],
                    "parameters": [p.name for p in self.parameters if self.units[p.unit] is unit],
                }
            )
        return rows


# ---------------------------------------------------------------------------- compile
def _region(value, default: np.ndarray, base_point: np.ndarray) -> np.ndarray:
    if value is None or value == "default":
        return default
    if value == "fixed":
        return np.stack([base_point, base_point], axis=1)
    return value.array()


def _intersect(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.stack([np.maximum(a[:, 0], b[:, 0]), np.minimum(a[:, 1], b[:, 1])], axis=1)


def _empty_axes(box: np.ndarray) -> list[str]:
    return [AXES[k] for k in range(3) if box[k, 0] > box[k, 1] + 1e-12]


def _minkowski_diff(b: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Box of ``y - x`` for x in a, y in b."""
    return np.stack([b[:, 0] - a[:, 1], b[:, 1] - a[:, 0]], axis=1)


def _fmt_box(box: np.ndarray) -> str:
    return "{" + ", ".join(f"{AXES[k]}: [{box[k, 0]:g}, {box[k, 1]:g}]" for k in range(3)) + "}"


def compile_space(robot: Robot, spec: DesignSpaceSpec | dict | None = None) -> DesignSpace:
    """Compile a design space over a base robot.

    Parameters
    ----------
    robot : Robot
        The base robot (its parallelograms and loop define the groups).
    spec : DesignSpaceSpec or mapping, optional
        Default: every region ``default`` (:func:`default_regions`).

    Raises
    ------
    InputError
        An unknown branch or parallelogram name, a region outside the frame or platform, a
        parallelogram whose regions admit no common offset (the design conditions could not
        hold), a symmetry that maps a unit onto a different kind of unit, or an empty box;
        each message names the field.
    """
    if not isinstance(robot, Robot):
        raise InputError(f"robot: expected a Robot (see cablekit.load_robot), got {robot!r}")
    if not isinstance(spec, DesignSpaceSpec):
        spec = parse_space(spec)
    names = list(robot.cable_names)
    index = {n: i for i, n in enumerate(names)}
    m = robot.n_cables
    for key in spec.cables:
        if key not in index:
            raise InputError(f"design space: cables.{key}: unknown branch; branches are {names}")
    # Only the default regions in use are built: a robot without a frame box can still
    # have its exit regions given and its anchors' left to the default.
    exit_words = [
        (c.exit if c.exit is not None else spec.exits)
        for c in (spec.cables.get(n, CableRegions()) for n in names)
    ]
    if any(w == "default" for w in exit_words):
        first = next(n for n, w in zip(names, exit_words, strict=True) if w == "default")
        where = "exits: " if spec.exits == "default" else f"cables.{first}.exit: "
        dex = _default_exit_regions(robot, where)
    else:
        dex = np.zeros((m, 3, 2))
    dan = _default_anchor_regions(robot)
    ex = np.empty((m, 3, 2))
    an = np.empty((m, 3, 2))
    given_ex, given_an = {}, {}
    for i, n in enumerate(names):
        c = spec.cables.get(n, CableRegions())
        e = c.exit if c.exit is not None else spec.exits
        a = c.anchor if c.anchor is not None else spec.anchors
        ex[i] = _region(e, dex[i], robot.exit_points[i])
        an[i] = _region(a, dan[i], robot.anchors[i])
        # Boxes written in the file are checked against the frame and the platform box.
        if isinstance(e, Box):
            given_ex[i] = f"cables.{n}.exit" if c.exit is not None else "exits"
        if isinstance(a, Box):
            given_an[i] = f"cables.{n}.anchor" if c.anchor is not None else "anchors"
    _check_inside(robot, spec, ex, an, names, given_ex, given_an)

    # ---- groups: parallelogram sides, the loop, lone branches
    groups_of: dict[int, tuple[int, ...]] = {}
    pg_units = []
    for pg in robot.parallelograms:
        for side in (pg.side_a, pg.side_b):
            for b in side:
                groups_of[b] = tuple(side)
        pg_units.append((pg.name, (tuple(pg.side_a), tuple(pg.side_b))))
    loop = tuple(i for i in range(m) if robot.loop_sign[i] != 0)
    lone = []
    if loop and not any(b in groups_of for b in loop):
        lone.append(("+".join(names[b] for b in loop), (loop,)))
        for b in loop:
            groups_of[b] = loop
    for i in range(m):
        if i not in groups_of:
            lone.append((names[i], ((i,),)))
    raw_units = pg_units + lone

    # ---- fixed and mirrored units
    unit_of_branch = {}
    for ui, (_, sides) in enumerate(raw_units):
        for side in sides:
            for b in side:
                unit_of_branch[b] = ui
    unit_names = [n for n, _ in raw_units]
    fixed = set()
    for k, name in enumerate(spec.fixed):
        if name in unit_names:
            fixed.add(unit_names.index(name))
        elif name in index:
            ui = unit_of_branch[index[name]]
            if len(raw_units[ui][1]) == 2 or len(raw_units[ui][1][0]) > 1:
                raise InputError(
                    f"design space: fixed[{k}]: branch {name!r} belongs to {unit_names[ui]!r}, "
                    f"which moves as one; fix it by that name"
                )
            fixed.add(ui)
        else:
            raise InputError(
                f"design space: fixed[{k}]: unknown part {name!r}; parts are {unit_names}"
            )
    mirror_of: dict[int, int] = {}
    maps: dict[int, dict[int, int]] = {}
    plane = None
    if spec.symmetry is not None:
        plane = spec.symmetry.plane
        mirror_of, maps = _mirror_units(spec.symmetry, raw_units, unit_of_branch, index, names)
        for k, name in enumerate(spec.fixed):
            ui = unit_names.index(name) if name in unit_names else unit_of_branch[index[name]]
            if ui in mirror_of:
                raise InputError(
                    f"design space: fixed[{k}]: {name!r} is the mirror image of "
                    f"{unit_names[mirror_of[ui]]!r}; fix that part instead"
                )
        M = MIRRORS[plane]
        for dst, src_map in maps.items():
            # The source's regions narrow so that its image stays in the mirror's regions.
            for d_b, s_b in src_map.items():
                ex[s_b] = _intersect(ex[s_b], _mirror_box(ex[d_b], M))
                an[s_b] = _intersect(an[s_b], _mirror_box(an[d_b], M))
            if mirror_of[dst] in fixed:
                fixed.add(dst)  # the image of a fixed unit is fixed too (checked below)

    units = []
    params = []
    for ui, (uname, sides) in enumerate(raw_units):
        groups = tuple(
            Group(
                branches=side,
                exit_shape=robot.exit_points[list(side)] - robot.exit_points[list(side)].mean(0),
                anchor_shape=robot.anchors[list(side)] - robot.anchors[list(side)].mean(0),
            )
            for side in sides
        )
        if ui in mirror_of:
            units.append(
                Unit(uname, groups, "mirror", mirror_of=mirror_of[ui], mirror_map=maps[ui])
            )
            continue
        if ui in fixed:
            units.append(Unit(uname, groups, "fixed"))
            continue
        unit = _free_unit(uname, groups, ex, an, robot, narrowed=ui in mirror_of.values())
        if unit.kind == "fixed":
            units.append(unit)
            continue
        axes = {}
        for what in ("offset", "exit", "anchor"):
            if what == "offset" and unit.offset_box is None:
                continue
            axes[what] = tuple(ax for ax in range(3) if _widths(unit, what)[ax] > 0)
            for ax in axes[what]:
                params.append(Parameter(f"{uname}.{what}.{AXES[ax]}", ui, what, ax))
        units.append(dataclasses.replace(unit, axes=axes))
    space = DesignSpace(
        robot=robot,
        spec=spec,
        units=tuple(units),
        parameters=tuple(params),
        exit_regions=ex,
        anchor_regions=an,
        plane=plane,
    )
    _check_mirror_base(space, fixed, mirror_of)
    return space


def _mirror_box(box: np.ndarray, M: np.ndarray) -> np.ndarray:
    b = box * M[:, None]
    return np.sort(b, axis=1)


def _widths(unit: Unit, what: str) -> np.ndarray:
    if what == "offset":
        return unit.offset_box[:, 1] - unit.offset_box[:, 0]
    own = unit.exit_box if what == "exit" else unit.anchor_box
    if len(unit.groups) == 1:
        return own[:, 1] - own[:, 0]
    other = unit.exit_box_b if what == "exit" else unit.anchor_box_b
    # The box of P is own ∩ (other - d). If own or other has zero width on an axis, P (or
    # P + d) is pinned there for every admissible d; otherwise the width is positive for
    # all but the extreme offsets, so that axis gets a parameter.
    w = np.minimum(own[:, 1] - own[:, 0], other[:, 1] - other[:, 0])
    return np.where(w > 1e-12, w, 0.0)


def _side_box(regions: np.ndarray, side, shape) -> np.ndarray:
    """Box of a side's mean point so that every branch stays in its region."""
    box = np.stack([np.full(3, -np.inf), np.full(3, np.inf)], axis=1)
    for b, s in zip(side, shape, strict=True):
        box = _intersect(box, regions[b] - s[:, None])
    return box


def _free_unit(name, groups, ex, an, robot: Robot, narrowed: bool = False) -> Unit:
    where = f"design space: {name}"
    why = (
        " (narrowed by symmetry: their mirror images must stay in the mirrored branches' regions)"
        if narrowed
        else ""
    )
    boxes = []
    for g in groups:
        eb = _side_box(ex, g.branches, g.exit_shape)
        ab = _side_box(an, g.branches, g.anchor_shape)
        for what, box in (("exit", eb), ("anchor", ab)):
            bad = _empty_axes(box)
            if bad:
                br = [robot.cable_names[b] for b in g.branches]
                raise InputError(
                    f"{where}: the {what} regions of branches {br}{why} leave no room for them "
                    f"to move together (empty along {', '.join(bad)}); widen those regions"
                )
        boxes.append((eb, ab))
    if len(groups) == 1:
        eb, ab = boxes[0]
        kind = (
            "fixed"
            if np.all(eb[:, 1] - eb[:, 0] <= 0) and np.all(ab[:, 1] - ab[:, 0] <= 0)
            else "free"
        )
        return Unit(name, groups, kind, exit_box=eb, anchor_box=ab)
    (ea, aa), (eb, ab) = boxes
    offsets = _intersect(_minkowski_diff(eb, ea), _minkowski_diff(ab, aa))
    # Pinned points of a parallelogram written to a file (rounded to 1e-9 m) give exit and
    # anchor offsets that differ by rounding: within the robot's own parallelogram tolerance
    # the two are one offset (their midpoint), not an empty box.
    gap = offsets[:, 0] - offsets[:, 1]
    snap = (gap > 0) & (gap <= robot.parallelogram_tolerance)
    offsets[snap] = offsets[snap].mean(axis=1, keepdims=True)
    bad = _empty_axes(offsets)
    if bad:
        raise InputError(
            f"{where}: the regions{why} violate the parallelogram condition a_B - a_A = b_B - b_A: "
            f"no common offset along {', '.join(bad)} (exit offsets "
            f"{_fmt_box(_minkowski_diff(eb, ea))}, anchor offsets "
            f"{_fmt_box(_minkowski_diff(ab, aa))})"
        )
    unit = Unit(
        name,
        groups,
        "free",
        exit_box=ea,
        anchor_box=aa,
        offset_box=offsets,
        exit_box_b=eb,
        anchor_box_b=ab,
    )
    if all(np.all(_widths(unit, w) <= 0) for w in ("offset", "exit", "anchor")):
        return Unit(name, groups, "fixed")
    return unit


def _check_inside(robot: Robot, spec, ex, an, names, given_ex, given_an) -> None:
    """Given exit regions inside the frame, given anchor regions inside the platform box."""
    if robot.frame_bounds is not None:
        fr = np.asarray(robot.frame_bounds, dtype=float)
        for i, where in given_ex.items():
            n = names[i]
            # The frame, widened to hold the base point (the CDSMG's loop exits stand 4 cm
            # beyond its y face).
            fi = np.stack(
                [
                    np.minimum(fr[:, 0], robot.exit_points[i]),
                    np.maximum(fr[:, 1], robot.exit_points[i]),
                ],
                axis=1,
            )
            if np.any(ex[i, :, 0] < fi[:, 0] - 1e-9) or np.any(ex[i, :, 1] > fi[:, 1] + 1e-9):
                raise InputError(
                    f"design space: {where}: region {_fmt_box(ex[i])} of branch {n} leaves the "
                    f"frame {_fmt_box(fr)}"
                )
    half = np.asarray(robot.box_size, dtype=float) / 2.0
    if np.any(half > 0):
        box = np.stack([-half, half], axis=1)
        for i, where in given_an.items():
            n = names[i]
            if np.any(an[i, :, 0] < box[:, 0] - 1e-9) or np.any(an[i, :, 1] > box[:, 1] + 1e-9):
                raise InputError(
                    f"design space: {where}: region {_fmt_box(an[i])} of branch {n} leaves the "
                    f"platform box {_fmt_box(box)}"
                )


def _mirror_units(sym: Symmetry, raw_units, unit_of_branch, index, names):
    mirror_of: dict[int, int] = {}
    maps: dict[int, dict[int, int]] = {}
    for dst_name, src_name in sym.mirror.items():
        for key, n in (("key", dst_name), ("value", src_name)):
            if n not in index:
                raise InputError(
                    f"design space: symmetry.mirror.{dst_name}: unknown branch {n!r} "
                    f"(as {key}); branches are {names}"
                )
        d, s = index[dst_name], index[src_name]
        du, su = unit_of_branch[d], unit_of_branch[s]
        if du == su:
            raise InputError(
                f"design space: symmetry.mirror.{dst_name}: branch {dst_name} and its source "
                f"{src_name} belong to the same part {raw_units[du][0]!r}; a part cannot mirror "
                "itself"
            )
        if mirror_of.get(du, su) != su:
            raise InputError(
                f"design space: symmetry.mirror.{dst_name}: part {raw_units[du][0]!r} would "
                "mirror two different parts"
            )
        mirror_of[du] = su
        maps.setdefault(du, {})[d] = s
    for du, su in mirror_of.items():
        if su in mirror_of:
            raise InputError(
                f"design space: symmetry.mirror: {raw_units[su][0]!r} is both a mirror image "
                "and the source of one"
            )
        dn, dsides = raw_units[du]
        sn, ssides = raw_units[su]
        # Every branch of the image named, sides onto sides.
        want = {b for side in dsides for b in side}
        if set(maps[du]) != want:
            missing = sorted(names[b] for b in want - set(maps[du]))
            raise InputError(
                f"design space: symmetry.mirror: part {dn!r} is mirrored only in part; also "
                f"name {missing}"
            )
        image_sides = sorted(tuple(sorted(maps[du][b] for b in side)) for side in dsides)
        if image_sides != sorted(tuple(sorted(side)) for side in ssides):
            raise InputError(
                f"design space: symmetry.mirror: part {dn!r} does not map side by side onto {sn!r}"
            )
    return mirror_of, maps


def _check_mirror_base(space: DesignSpace, fixed, mirror_of) -> None:
    """A mirror of a fixed part must already be its mirror image in the base robot."""
    if not mirror_of:
        return
    robot = space.robot
    M = MIRRORS[space.plane]
    for unit in space.units:
        if unit.kind != "mirror" or space.units[unit.mirror_of].kind != "fixed":
            continue
        for d, s in unit.mirror_map.items():
            if not (
                np.allclose(robot.exit_points[d], M * robot.exit_points[s], atol=1e-9)
                and np.allclose(robot.anchors[d], M * robot.anchors[s], atol=1e-9)
            ):
                raise InputError(
                    f"design space: symmetry.mirror.{robot.cable_names[d]}: the source part "
                    f"{space.units[unit.mirror_of].name!r} is fixed but branch "
                    f"{robot.cable_names[d]} is not its mirror image in {robot.name}"
                )


def default_space(robot: Robot) -> DesignSpace:
    """The default design space of a robot (every region ``default``; mirror symmetry when
    the base robot is symmetric through ``x = 0`` part by part, as the CDSMG's pairs 4-5 and
    6-7 are).

    Parameters
    ----------
    robot : Robot
        The base robot.

    Returns
    -------
    DesignSpace
    """
    spec = DesignSpaceSpec()
    sym = _detect_symmetry(robot)
    if sym is not None:
        spec = DesignSpaceSpec(symmetry=sym)
    return compile_space(robot, spec)


def _detect_symmetry(robot: Robot) -> Symmetry | None:
    M = MIRRORS["yz"]
    mirror = {}
    used = set()
    for i in range(robot.n_cables):
        if i in used or robot.loop_sign[i] != 0:
            continue
        for j in range(robot.n_cables):
            if j == i or j in used or robot.loop_sign[j] != 0:
                continue
            if np.allclose(
                robot.exit_points[j], M * robot.exit_points[i], atol=1e-9
            ) and np.allclose(robot.anchors[j], M * robot.anchors[i], atol=1e-9):
                if robot.exit_points[i, 0] > 0:
                    mirror[robot.cable_names[j]] = robot.cable_names[i]
                    used |= {i, j}
                break
    if not mirror:
        return None
    try:
        compile_space(robot, DesignSpaceSpec(symmetry=Symmetry(plane="yz", mirror=mirror)))
    except InputError:
        return None
    return Symmetry(plane="yz", mirror=mirror)
