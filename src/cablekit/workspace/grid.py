"""Regular grids of platform positions, and their split into chunks.

Grid points lie at ``min + k * step`` for ``k = 0 .. n - 1`` on each axis, with
``n = round((max - min) / step) + 1`` when ``max - min`` is a whole number of steps (within
a relative tolerance of 1e-9, so that 3.8 / 0.1 counts as 38 steps, not 37.999...), and
``floor((max - min) / step) + 1`` otherwise: the last point never exceeds ``max``. The default
grid of the CDSMG (design section 8) has 39 x 33 x 24 = 30,888 points.

Chunks are blocks of whole ``(x, y)`` columns: ``(cx, cy, nz)``; they are the unit of work of
the backends and the chunk shape of the store.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .. import budget as _budget
from ..errors import InputError
from ..model.spec import MAX_MAGNITUDE

__all__ = ["Grid", "grid_shape", "make_grid", "DEFAULT_STEP", "DEFAULT_CHUNK_POINTS"]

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
        Spacing (m), the same on every axis.
    x, y, z : ndarray, shapes (nx,), (ny,), (nz,)
        Coordinates of the grid points (m).
    chunk_shape : tuple of int
        ``(cx, cy, nz)``, points per chunk along each axis.
    """

    bounds: np.ndarray
    step: float
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    chunk_shape: tuple[int, int, int]

    @property
    def shape(self) -> tuple[int, int, int]:
        return (len(self.x), len(self.y), len(self.z))

    @property
    def size(self) -> int:
        return len(self.x) * len(self.y) * len(self.z)

    @property
    def dimension(self) -> int:
        """Number of axes the grid box extends along (``min < max``): 3 for a box, 2 for
        the one-layer grid of a planar robot (or a slice)."""
        return int(np.count_nonzero(self.bounds[:, 1] > self.bounds[:, 0]))

    @property
    def cell_volume(self) -> float:
        """Volume each grid point stands for, ``step**3`` (m^3); 0 for a grid of fewer than
        three dimensions (a plane has no volume: see :attr:`cell_area`)."""
        return self.step**3 if self.dimension == 3 else 0.0

    @property
    def cell_area(self) -> float | None:
        """Area each point of a two-dimensional grid stands for, ``step**2`` (m^2); None
        for grids of other dimensions."""
        return self.step**2 if self.dimension == 2 else None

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
        """Index of the grid point nearest to a position, or None outside the grid."""
        p = np.asarray(position, dtype=float)
        out = []
        for a, c in zip(p, (self.x, self.y, self.z), strict=True):
            if a < c[0] - 0.5 * self.step or a > c[-1] + 0.5 * self.step:
                return None
            out.append(int(np.clip(np.rint((a - c[0]) / self.step), 0, len(c) - 1)))
        return tuple(out)

    def to_dict(self) -> dict:
        return {"bounds": self.bounds.tolist(), "step": self.step, "shape": list(self.shape)}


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


def grid_shape(
    bounds, step: float = DEFAULT_STEP, *, names: tuple[str, str] = ("bounds", "step")
) -> tuple[np.ndarray, float, tuple]:
    """Check ``bounds`` and ``step`` and count the grid's points, without allocating.

    ``names`` are the arguments' names in messages (``("task_box", "task_step")``).

    Returns
    -------
    bounds : ndarray, shape (3, 2)
    step : float
    shape : tuple of 3 numbers
        Points along x, y, z (``inf`` where a count overflows; :func:`make_grid` and
        :func:`cablekit.workspace.evaluate_workspace` refuse it through the budget).

    Raises
    ------
    InputError
        Naming ``bounds`` or ``step``.
    """
    b = _check_bounds(bounds, names[0])
    step = _budget.positive(step, names[1], "m", what="a positive grid step")
    shape = tuple(_count(float(lo), float(hi), step) for lo, hi in b)
    points = math.prod(float(n) for n in shape)
    try:
        volume = step**3 * points
    except OverflowError:
        volume = math.inf
    if math.isfinite(points) and not math.isfinite(volume):
        raise InputError(
            f"{_budget.label(names[1])}: {step:g} m is too large: the grid's volume "
            "(points x step^3) overflows"
        )
    return b, step, shape


def check_chunk_points(chunk_points) -> int:
    """``chunk_points`` as a positive int, or an error naming it."""
    if (
        isinstance(chunk_points, bool)
        or not isinstance(chunk_points, (int, np.integer))
        or chunk_points < 1
    ):
        raise InputError(f"chunk_points: expected a positive integer, got {chunk_points!r}")
    return int(chunk_points)


def grid_request(bounds, step, names: tuple[str, str] = ("bounds", "step")) -> str:
    """The arguments a grid comes from, for budget messages."""
    return _budget.given(**{names[1]: float(step), names[0]: [float(v) for v in np.ravel(bounds)]})


def make_grid(
    bounds,
    step: float = DEFAULT_STEP,
    *,
    chunk_points: int = DEFAULT_CHUNK_POINTS,
    budget: _budget.Budget | None = None,
):
    """A regular grid of positions.

    Parameters
    ----------
    bounds : array_like, shape (3, 2) or (6,)
        ``[xmin, xmax, ymin, ymax, zmin, zmax]`` (m). ``min == max`` gives one layer (for
        planar robots); ``min > max`` is an error.
    step : float
        Spacing (m), > 0.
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
        Naming ``bounds`` or ``step``.
    BudgetError
        When the grid has more points than the budget allows.

    Examples
    --------
    >>> make_grid([-1.9, 1.9, -1.6, 1.6, 0.3, 2.6], 0.1).size
    30888
    """
    b, step, shape = grid_shape(bounds, step)
    # The grid holds its axes only; the per-point memory is checked by the callers that
    # know what they store per point (evaluate_workspace).
    _budget.check(
        math.prod(shape),
        what="points",
        given=grid_request(b, step),
        fixed_bytes=8.0 * sum(shape),
        budget=budget,
    )
    chunk_points = check_chunk_points(chunk_points)
    axes = []
    for n, (lo, _) in zip(shape, b, strict=True):
        # Rounded to 12 decimals so that printed coordinates read 0.7, not 0.6999999999999997.
        axes.append(np.round(lo + step * np.arange(n), 12))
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
    return Grid(bounds=b, step=step, x=axes[0], y=axes[1], z=axes[2], chunk_shape=(cx, cy, nz))
