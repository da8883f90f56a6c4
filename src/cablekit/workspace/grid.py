"""Regular grids of platform positions, and their split into chunks.

A grid is the tensor product of three axes, each given one of two ways:

- **by step** (one step for every axis, or one per axis): points at ``min + k * step`` for
  ``k = 0 .. n - 1``, with ``n = round((max - min) / step) + 1`` when ``max - min`` is a whole
  number of steps (within a relative tolerance of 1e-9, so that 3.8 / 0.1 counts as 38
  steps, not 37.999...), and ``floor((max - min) / step) + 1`` otherwise: the last point
  never exceeds ``max``. The default grid of the CDSMG (design section 8) has
  39 x 33 x 24 = 30,888 points.
- **by number of points** per axis: ``numpy.linspace(min, max, n)``, both end points
  included (``n = 1`` for an axis with ``min == max``).

Volume (area on a one-layer grid): each grid point stands for its cell, the box of one
spacing per axis centred on it, clipped to the box of the grid's points (first to last
point on each axis). Inner points count a whole cell, points on a face of the box half a
cell, on an edge a quarter, on a corner an eighth. A wholly feasible grid box so reports
the volume of that box exactly, and any feasible set within one cell layer; counting whole
cells (``points x step^3``) would add half a layer on each face (a 5 x 3 x 2.2 m box at
0.1 m: 36.36 m^3 instead of 33).

Chunks are blocks of whole ``(x, y)`` columns: ``(cx, cy, nz)``; they are the unit of work of
the backends and the chunk shape of the store.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .. import budget as _budget
from ..errors import BudgetError, InputError
from ..model.spec import MAX_MAGNITUDE

__all__ = [
    "Grid",
    "grid_shape",
    "grid_from_definition",
    "make_grid",
    "DEFAULT_STEP",
    "DEFAULT_CHUNK_POINTS",
]

DEFAULT_STEP = 0.1
"""Grid step of design section 8 (m)."""

DEFAULT_CHUNK_POINTS = 1 << 19
"""Target number of points per chunk (about 0.5 million: ~50 MB of scratch per chunk)."""

_AXES = ("x", "y", "z")


def _count(lo: float, hi: float, step: float) -> float:
    """Points along one axis; inf when the count overflows (checked by the budget)."""
    q = (hi - lo) / step
    if not math.isfinite(q):
        return math.inf
    k = round(q)
    if abs(q - k) <= 1e-9 * max(1.0, abs(q)):
        return int(k) + 1
    return int(math.floor(q)) + 1


@dataclass(frozen=True, eq=False)
class Grid:
    """A regular grid of positions.

    Attributes
    ----------
    bounds : ndarray, shape (3, 2)
        ``[[xmin, xmax], [ymin, ymax], [zmin, zmax]]`` as requested (m).
    step : float
        The spacing of a uniform grid (m); with different spacings per axis, the largest
        (see :attr:`spacing`).
    x, y, z : ndarray, shapes (nx,), (ny,), (nz,)
        Coordinates of the grid points (m).
    chunk_shape : tuple of int
        ``(cx, cy, nz)``, points per chunk along each axis.
    spacing : tuple of 3 float
        Spacing of the points along x, y, z (m): the step of each axis, or
        ``(max - min) / (n - 1)`` for an axis given by its number of points (0 for one
        point). Default ``(step, step, step)``.
    points : tuple of 3 int or None
        The numbers of points per axis when the grid was given by them (linspace), else None.
    """

    bounds: np.ndarray
    step: float
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    chunk_shape: tuple[int, int, int]
    spacing: tuple[float, float, float] | None = None
    points: tuple[int, int, int] | None = None

    def __post_init__(self):
        if self.spacing is None:
            object.__setattr__(self, "spacing", (float(self.step),) * 3)

    @property
    def shape(self) -> tuple[int, int, int]:
        return (len(self.x), len(self.y), len(self.z))

    @property
    def size(self) -> int:
        return len(self.x) * len(self.y) * len(self.z)

    @property
    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (self.x, self.y, self.z)

    @property
    def dimension(self) -> int:
        """Number of axes with more than one point: 3 for a box, 2 for the one-layer grid of
        a planar robot (or a slice)."""
        return sum(len(a) > 1 for a in self.axes)

    @property
    def uniform(self) -> bool:
        """The same spacing along every axis with more than one point."""
        d = {self.spacing[i] for i in range(3) if len(self.axes[i]) > 1}
        return len(d) <= 1

    def describe(self) -> str:
        """How the grid was asked for, in words: ``step 0.1 m``, ``steps 0.1, 0.2, 0.1 m`` or
        ``11 x 7 x 5 points (end points included)``."""
        if self.points is not None:
            return " x ".join(str(n) for n in self.points) + " points (end points included)"
        if len(set(self.spacing)) == 1:
            return f"step {self.step:g} m"
        return "steps " + ", ".join(f"{d:g}" for d in self.spacing) + " m"

    def weights(self, axis: int) -> np.ndarray:
        """Length each point of an axis stands for (m): the spacing, half of it at the two
        end points; 1 (no length) on an axis of one point. Shape (n,)."""
        n = len(self.axes[axis])
        if n == 1:
            return np.ones(1)
        w = np.full(n, float(self.spacing[axis]))
        w[0] = w[-1] = 0.5 * self.spacing[axis]
        return w

    def measure(self, mask) -> float:
        """The volume (3-D grid, m^3) or area (one-layer grid, m^2) of the points in ``mask``:
        each point's cell clipped to the box of the grid points (see the module docstring).

        Parameters
        ----------
        mask : array_like of bool, shape :attr:`shape`
        """
        m = np.asarray(mask, dtype=bool)
        if m.shape != self.shape:
            raise InputError(f"mask: expected shape {self.shape}, got {m.shape}")
        wx, wy, wz = (self.weights(i) for i in range(3))
        # One x-slab at a time: the mask is never copied as floats as a whole.
        total = 0.0
        for i in range(len(wx)):
            if m[i].any():
                total += wx[i] * float(wy @ (m[i] @ wz))
        return total

    @property
    def cell_volume(self) -> float:
        """Volume of an inner cell, the product of the spacings (m^3); 0 for a grid of fewer
        than three dimensions (a plane has no volume: see :attr:`cell_area`)."""
        return math.prod(self.spacing) if self.dimension == 3 else 0.0

    @property
    def cell_area(self) -> float | None:
        """Area of an inner cell of a two-dimensional grid, the product of its two spacings
        (m^2); None for grids of other dimensions."""
        if self.dimension != 2:
            return None
        return math.prod(d for d, a in zip(self.spacing, self.axes, strict=True) if len(a) > 1)

    @cached_property
    def chunk_grid(self) -> tuple[int, int]:
        """Number of chunks along x and y."""
        cx, cy, _ = self.chunk_shape
        return (-(-len(self.x) // cx), -(-len(self.y) // cy))

    @property
    def n_chunks(self) -> int:
        a, b = self.chunk_grid
        return a * b

    def chunk_index(self, k: int) -> tuple[int, int]:
        """(ix, iy) of chunk number k (row-major over the chunk grid)."""
        return divmod(k, self.chunk_grid[1])

    def chunk_slices(self, k: int) -> tuple[slice, slice, slice]:
        """Index slices of chunk k into arrays of shape :attr:`shape`."""
        ix, iy = self.chunk_index(k)
        cx, cy, _ = self.chunk_shape
        return (
            slice(ix * cx, min((ix + 1) * cx, len(self.x))),
            slice(iy * cy, min((iy + 1) * cy, len(self.y))),
            slice(0, len(self.z)),
        )

    def chunk_positions(self, k: int) -> np.ndarray:
        """Positions of chunk k, shape (cx * cy * nz, 3), C order over (x, y, z)."""
        sx, sy, _ = self.chunk_slices(k)
        return self.positions(self.x[sx], self.y[sy], self.z)

    @staticmethod
    def positions(x, y, z) -> np.ndarray:
        """Positions of the tensor grid of x, y, z, shape (len(x) * len(y) * len(z), 3)."""
        X, Y, Z = np.meshgrid(x, y, z, indexing="ij")
        return np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=-1)

    def all_positions(self) -> np.ndarray:
        """Every grid position, shape (size, 3) (only for grids that fit in memory)."""
        return self.positions(self.x, self.y, self.z)

    def nearest_index(self, position) -> tuple[int, int, int] | None:
        """Index of the grid point nearest to a position, or None outside the grid (more
        than half a spacing beyond its end points)."""
        p = np.asarray(position, dtype=float)
        out = []
        for a, c, d in zip(p, self.axes, self.spacing, strict=True):
            h = 0.5 * d if d > 0 else 1e-9 * max(1.0, abs(float(c[0])))
            if a < c[0] - h or a > c[-1] + h:
                return None
            out.append(int(np.argmin(np.abs(c - a))))
        return tuple(out)

    def definition(self) -> dict:
        """What rebuilds this grid with :func:`grid_from_definition`: ``bounds`` and
        ``step``, with ``spacing`` for different steps per axis and ``points`` for a grid
        given by its numbers of points (stores and files keep it)."""
        d = {"bounds": self.bounds.tolist(), "step": self.step}
        if self.points is not None:
            d["points"] = list(self.points)
        elif len(set(self.spacing)) > 1:
            d["spacing"] = list(self.spacing)
        return d

    def request(self) -> str:
        """The arguments this grid comes from, for budget messages."""
        if self.points is not None:
            return grid_request(self.bounds, None, points=self.points)
        return grid_request(self.bounds, self.step if self.uniform else self.spacing)

    def to_dict(self) -> dict:
        """``bounds``, ``step``, ``shape``, ``spacing`` and ``points`` (None for a grid by
        step)."""
        return {
            "bounds": self.bounds.tolist(),
            "step": self.step,
            "shape": list(self.shape),
            "spacing": list(self.spacing),
            "points": None if self.points is None else list(self.points),
        }


def _check_bounds(bounds, name: str = "bounds") -> np.ndarray:
    name = _budget.label(name)
    try:
        b = np.asarray(bounds, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(
            f"{name}: expected 6 numbers (xmin xmax ymin ymax zmin zmax), got {bounds!r}"
        ) from None
    if b.size != 6:
        raise InputError(
            f"{name}: expected 6 numbers (xmin xmax ymin ymax zmin zmax), got {b.size}"
        )
    b = b.reshape(3, 2)
    if not np.all(np.isfinite(b)):
        raise InputError(f"{name}: expected finite numbers, got {b.ravel().tolist()}")
    if np.any(np.abs(b) > MAX_MAGNITUDE):
        # The robot files' bound: beyond it the kernels' squared lengths leave the float range.
        raise InputError(
            f"{name}: expected coordinates within +-{MAX_MAGNITUDE:g} m (the bound of robot "
            f"files), got {b.ravel().tolist()}"
        )
    for axis, (lo, hi) in zip(_AXES, b, strict=True):
        if hi < lo:
            raise InputError(
                f"{name}: {axis} range is inverted (min {lo:g} > max {hi:g}); expected min <= max"
            )
        if not math.isfinite(float(hi) - float(lo)):
            raise InputError(
                f"{name}: the {axis} range {lo:g} .. {hi:g} is too wide: its length overflows"
            )
    return b


def _steps(step, name: str) -> float | tuple[float, float, float]:
    """A positive step (m), or three of them (one per axis), or an error naming ``name``."""
    if np.ndim(step) == 0:
        return _budget.positive(step, name, "m", what="a positive grid step")
    try:
        seq = [float(v) for v in np.ravel(step)]
    except (TypeError, ValueError):
        raise InputError(
            f"{_budget.label(name)}: expected one step or three (x y z, m), got {step!r}"
        ) from None
    if len(seq) == 1:
        return _budget.positive(seq[0], name, "m", what="a positive grid step")
    if len(seq) != 3:
        raise InputError(
            f"{_budget.label(name)}: expected one step or three (x y z, m), got {len(seq)}"
        )
    return tuple(_budget.positive(v, name, "m", what="positive grid steps") for v in seq)


def _points(points, b: np.ndarray, name: str = "points") -> tuple[int, int, int]:
    """Numbers of points per axis (linspace, end points included), checked against the box."""
    label = _budget.label(name)
    try:
        seq = np.ravel(np.asarray(points, dtype=float))
    except OverflowError:
        # An integer beyond the float range (--points 1000...0 2 2): a count the budget
        # refuses as one that overflows.
        raise BudgetError(f"{label}: gives more points than can be counted (overflow)") from None
    except (TypeError, ValueError):
        raise InputError(f"{label}: expected 3 whole numbers (nx ny nz), got {points!r}") from None
    if seq.size != 3:
        raise InputError(f"{label}: expected 3 whole numbers (nx ny nz), got {seq.size}")
    if not np.all(np.isfinite(seq)) or np.any(seq != np.round(seq)) or np.any(seq < 1):
        raise InputError(
            f"{label}: expected whole numbers >= 1 per axis (a grid of at least one point), "
            f"got {seq.tolist()}"
        )
    if np.any(seq > 2.0**62):
        return tuple(math.inf if v > 2.0**62 else int(v) for v in seq)  # the budget refuses
    out = tuple(int(v) for v in seq)
    for axis, n, (lo, hi) in zip(_AXES, out, b, strict=True):
        if n == 1 and hi > lo:
            raise InputError(
                f"{label}: 1 point on {axis} needs {axis}min == {axis}max, got the range "
                f"{lo:g} .. {hi:g}; give 2 or more points, or a one-value range"
            )
        if n > 1 and hi == lo:
            raise InputError(
                f"{label}: {n} points on {axis} need {axis}min < {axis}max, got {lo:g} .. {hi:g} "
                "(the same point repeated); give 1"
            )
    return out


def grid_shape(
    bounds,
    step=DEFAULT_STEP,
    *,
    points=None,
    names: tuple[str, str] = ("bounds", "step"),
) -> tuple[np.ndarray, float | tuple, tuple]:
    """Check ``bounds`` and ``step`` (or ``points``) and count the grid's points, without
    allocating.

    ``names`` are the arguments' names in messages (``("task_box", "task_step")``).

    Parameters
    ----------
    bounds : array_like, shape (6,) or (3, 2)
    step : float or sequence of 3 float
        One step for every axis, or one per axis (m). Not with ``points``.
    points : sequence of 3 int, optional
        Points per axis, end points included (``numpy.linspace``).
    names : tuple of str
        The names of ``bounds`` and ``step`` in messages.

    Returns
    -------
    bounds : ndarray, shape (3, 2)
    step : float or tuple of 3 float
        As given, checked (None with ``points``).
    shape : tuple of 3 numbers
        Points along x, y, z (``inf`` where a count overflows; :func:`make_grid` and
        :func:`cablekit.workspace.evaluate_workspace` refuse it through the budget).

    Raises
    ------
    InputError
        Naming ``bounds``, ``step`` or ``points``.
    """
    b = _check_bounds(bounds, names[0])
    if points is not None:
        if step is not None:
            raise InputError(
                f"{_budget.label('points')}: given with {_budget.label(names[1])}; a grid is "
                "given by its step or by its number of points, not both"
            )
        shape = _points(points, b)
        return b, None, shape
    step = _steps(DEFAULT_STEP if step is None else step, names[1])
    steps = (step,) * 3 if isinstance(step, float) else step
    shape = tuple(_count(float(lo), float(hi), d) for (lo, hi), d in zip(b, steps, strict=True))
    count = math.prod(float(n) for n in shape)
    try:
        volume = math.prod(steps) * count
    except OverflowError:
        volume = math.inf
    if math.isfinite(count) and not math.isfinite(volume):
        raise InputError(
            f"{_budget.label(names[1])}: {max(steps):g} m is too large: the grid's volume "
            "(points x step^3) overflows"
        )
    return b, step, shape


def grid_from_definition(
    definition: dict,
    *,
    chunk_points: int = DEFAULT_CHUNK_POINTS,
    budget: _budget.Budget | None = None,
) -> Grid:
    """The grid of :meth:`Grid.definition`.

    Parameters
    ----------
    definition : dict
        ``bounds`` (m) and ``step`` (m), with ``spacing`` (3 steps, m) or ``points``.
    chunk_points : int
        Target number of points per chunk.
    budget : Budget, optional
        As in :func:`make_grid`.
    """
    b = np.asarray(definition["bounds"], dtype=float).ravel()
    kw = {"chunk_points": chunk_points, "budget": budget}
    if definition.get("points") is not None:
        return make_grid(b, points=definition["points"], **kw)
    return make_grid(b, definition.get("spacing") or definition["step"], **kw)


def check_chunk_points(chunk_points) -> int:
    """``chunk_points`` as a positive int, or an error naming it."""
    if (
        isinstance(chunk_points, bool)
        or not isinstance(chunk_points, (int, np.integer))
        or chunk_points < 1
    ):
        raise InputError(f"chunk_points: expected a positive integer, got {chunk_points!r}")
    return int(chunk_points)


def grid_request(bounds, step, names: tuple[str, str] = ("bounds", "step"), *, points=None) -> str:
    """The arguments a grid comes from, for budget messages."""
    b = [float(v) for v in np.ravel(bounds)]
    if points is not None:
        return _budget.given(points=[float(n) for n in points], **{names[0]: b})
    st = float(step) if np.ndim(step) == 0 else [float(v) for v in step]
    return _budget.given(**{names[1]: st, names[0]: b})


def make_grid(
    bounds,
    step=None,
    *,
    points=None,
    chunk_points: int = DEFAULT_CHUNK_POINTS,
    budget: _budget.Budget | None = None,
):
    """A regular grid of positions, by step or by number of points per axis.

    Parameters
    ----------
    bounds : array_like, shape (3, 2) or (6,)
        ``[xmin, xmax, ymin, ymax, zmin, zmax]`` (m). ``min == max`` gives one layer (for
        planar robots); ``min > max`` is an error.
    step : float or sequence of 3 float, optional
        Spacing (m), > 0: one for every axis or one per axis (x, y, z); points at
        ``min + k * step``. Default :data:`DEFAULT_STEP` (0.1 m) unless ``points`` is given.
    points : sequence of 3 int, optional
        Points per axis, ``numpy.linspace(min, max, n)`` with both end points (``n = 1``
        for an axis with ``min == max``). Not with ``step``.
    chunk_points : int
        Target number of points per chunk.
    budget : Budget, optional
        Limits of the work (:mod:`cablekit.budget`); default from the environment.

    Returns
    -------
    Grid

    Raises
    ------
    InputError
        Naming ``bounds``, ``step`` or ``points``.
    BudgetError
        When the grid has more points than the budget allows.

    Examples
    --------
    >>> make_grid([-1.9, 1.9, -1.6, 1.6, 0.3, 2.6], 0.1).size
    30888
    >>> make_grid([0, 5, 0, 3, 0, 2.2], points=[51, 31, 23]).spacing
    (0.1, 0.1, 0.1)
    """
    b, step, shape = grid_shape(bounds, step, points=points)
    # The grid holds its axes only; the per-point memory is checked by the callers that
    # know what they store per point (evaluate_workspace).
    _budget.check(
        math.prod(shape),
        what="points",
        given=grid_request(b, step, points=None if points is None else shape),
        fixed_bytes=8.0 * sum(shape),
        budget=budget,
    )
    chunk_points = check_chunk_points(chunk_points)
    axes, spacing = [], []
    for i, (n, (lo, hi)) in enumerate(zip(shape, b, strict=True)):
        if points is None:
            d = step if isinstance(step, float) else step[i]
            # Rounded to 12 decimals so that printed coordinates read 0.7, not
            # 0.6999999999999997.
            axes.append(np.round(lo + d * np.arange(n), 12))
        else:
            d = 0.0 if n == 1 else (float(hi) - float(lo)) / (n - 1)
            a = np.round(np.linspace(lo, hi, n), 12)
            a[0], a[-1] = lo, hi  # the end points as given
            axes.append(a)
        spacing.append(float(d))
    nx, ny, nz = (len(a) for a in axes)
    # Chunk along x (and y, if one x-slab is already larger than the target).
    slab = ny * nz
    if slab <= chunk_points:
        cx, cy = max(1, min(nx, chunk_points // slab)), ny
    else:
        cx, cy = 1, max(1, min(ny, chunk_points // nz))
    for a in axes:
        a.setflags(write=False)
    b.setflags(write=False)
    extended = [d for d, n in zip(spacing, shape, strict=True) if n > 1]
    return Grid(
        bounds=b,
        step=float(step) if isinstance(step, float) else max(extended or spacing),
        x=axes[0],
        y=axes[1],
        z=axes[2],
        chunk_shape=(cx, cy, nz),
        spacing=tuple(spacing),
        points=None if points is None else tuple(shape),
    )
