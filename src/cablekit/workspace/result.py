"""The result of a workspace evaluation, with summary, plots and files."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from ..errors import InputError, require
from ..fileio import to_jsonable
from ..results import Result, jsonable, status_labels
from .grid import Grid
from .kernels import REASONS
from .metrics import bounding_box, home_component

__all__ = [
    "WorkspaceResult",
    "FIELDS",
    "BIT_FIELDS",
    "INT_FIELDS",
    "OPTIONAL_FIELDS",
    "FIELD_UNITS",
    "cables_phrase",
    "field_dtype",
    "reason_counts",
]

FIELDS = ("margin", "force_margin", "moment_margin", "tension_margin", "condition_number")
"""Optional per-point float32 fields, in this order when present."""

BIT_FIELDS = ("cable_pairs", "platform_branches")
"""Optional per-point uint64 bit masks of the interference check."""

INT_FIELDS = ("lock_rank",)
"""Optional per-point int8 fields."""


OPTIONAL_FIELDS = FIELDS + BIT_FIELDS + INT_FIELDS

FIELD_UNITS = {
    "margin": "N",
    "force_margin": "N",
    "moment_margin": "N m",
    "tension_margin": "N",
    "condition_number": "",
    "lock_rank": "",
    "reason": "",
}
"""The unit of each per-point field (empty: a number without unit), for plots."""


def reason_counts(reason) -> dict[str, int]:
    """Number of points per reason label (:data:`~cablekit.workspace.kernels.REASONS`,
    and the status label of any other code, e.g. ``not-converged`` under sag).

    Parameters
    ----------
    reason : ndarray of int8
        Reason codes, any shape.
    """
    codes, counts = np.unique(reason, return_counts=True)
    return {
        REASONS.get(int(c)) or status_labels(np.array([c], dtype=np.int8))[0]: int(n)
        for c, n in zip(codes, counts, strict=True)
    }


def cables_phrase(result) -> str:
    """``""`` for straight cables, else ``", catenary cables (approximate)"``: what a
    result's message adds for its cable model.

    Parameters
    ----------
    result : WorkspaceResult or PointsResult
        Its ``cable_model`` and ``sag_solve``.
    """
    if result.cable_model == "straight":
        return ""
    solve = f" ({result.sag_solve})" if result.sag_solve else ""
    return f", {result.cable_model} cables{solve}"


def field_dtype(name: str):
    """NumPy dtype of an optional per-point field.

    Parameters
    ----------
    name : str
        A field name (:data:`OPTIONAL_FIELDS`).

    Returns
    -------
    numpy dtype
        uint64 for the bit masks, int8 for the lock rank, float32 otherwise.
    """
    if name in BIT_FIELDS:
        return np.uint64
    if name in INT_FIELDS:
        return np.int8
    return np.float32


@dataclass(frozen=True, eq=False)
class WorkspaceResult(Result):
    """A workspace on a regular grid of positions.

    Follows the result protocol of :mod:`cablekit.results`: ``ok`` is ``mask``,
    ``status`` the labels of ``reason``; :meth:`to_dict` is :meth:`summary` (the per-point
    arrays go to files through :meth:`save`).

    The fields below are a stable interface (the viewer reads them): arrays are indexed
    ``[ix, iy, iz]`` over the grid coordinates ``x``, ``y``, ``z`` (all in metres, F0).

    Attributes
    ----------
    robot : str
        Robot name.
    condition : str
        ``feasible``, ``static`` or ``closure``.
    model : str
        Static model, ``full`` or ``translational``.
    method : str
        ``vertex`` (square W) or ``hyperplane-shifting``.
    grid : Grid
        ``grid.x``, ``grid.y``, ``grid.z`` (m), ``grid.step`` (m), ``grid.bounds`` (3, 2).
    mask : ndarray (nx, ny, nz) of bool
        True inside the workspace.
    reason : ndarray (nx, ny, nz) of int8
        0 inside; otherwise why not (:data:`cablekit.workspace.kernels.REASONS`: 1
        singular W, 2 tension limits, 3 motor torque, 4 interference, 7 non-finite, 8 a wrap
        beyond an exit pulley's range, 14 not converged (sagging cables), 19 no wrench
        closure).
    margin : ndarray (nx, ny, nz) of float32, or None
        Capacity margin (N): signed distance of the wrench set to the boundary of the
        available wrench set, in the metric ``|f|^2 + (|m| / L)^2``; > 0 inside, -inf where
        singular. Its zero level set is the workspace boundary (the viewer's iso-surface).
    force_margin, moment_margin : ndarray (nx, ny, nz) of float32, or None
        The capacity margin in force alone (N) and moment alone (N m).
    tension_margin : ndarray (nx, ny, nz) of float32, or None
        Largest delta such that tensions in [tau_min + delta, tau_max - delta] balance every
        wrench of the set (N).
    condition_number : ndarray (nx, ny, nz) of float32, or None
        2-norm condition number of W.
    cable_pairs : ndarray (nx, ny, nz) of uint64, or None
        Interference: bit p set when the branch pair ``settings['pair_index'][p]`` collides.
    platform_branches : ndarray (nx, ny, nz) of uint64, or None
        Interference: bit i set when branch i runs through the platform box.
    lock_rank : ndarray (nx, ny, nz) of int8, or None
        Rank of the orientation-lock matrix of the parallelograms (design section 4; 3: the
        orientation is held to first order).
    settings : dict
        The evaluation's options (gamma, wrench set, characteristic length, ...).
    home_position : ndarray (3,)
        The robot's home position (m).
    cable_model : str
        ``straight``, ``elastic`` (the straight test: the same directions, one tension
        along each cable) or ``catenary`` (the test with sag,
        :mod:`cablekit.workspace.sag`: ``reason`` and ``tension_margin`` only; the capacity
        margins and the condition number are None, ``settings['not_computed']``).
    sag_solve : str or None
        ``approximate`` or ``exact`` with catenary cables, else None.
    """

    robot: str
    condition: str
    model: str
    method: str
    grid: Grid
    mask: np.ndarray
    reason: np.ndarray
    margin: np.ndarray | None = None
    force_margin: np.ndarray | None = None
    moment_margin: np.ndarray | None = None
    tension_margin: np.ndarray | None = None
    condition_number: np.ndarray | None = None
    cable_pairs: np.ndarray | None = None
    platform_branches: np.ndarray | None = None
    lock_rank: np.ndarray | None = None
    settings: dict = field(default_factory=dict)
    home_position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    cable_model: str = "straight"
    sag_solve: str | None = None

    # ------------------------------------------------------------------ protocol
    @property
    def ok(self) -> np.ndarray:
        """``mask`` under the protocol's name, (nx, ny, nz) of bool."""
        return self.mask

    @property
    def status(self) -> np.ndarray:
        """Labels of ``reason`` (:class:`cablekit.kernels.status.Status`), (nx, ny, nz)."""
        return status_labels(self.reason)

    @property
    def message(self) -> str:
        return (
            f"{self.robot}: {self.feasible_count} of {self.total_count} grid points inside "
            f"({self.condition}, {self.model}{cables_phrase(self)}); volume "
            f"{self.volume_m3:.4g} m^3"
        )

    def to_dict(self) -> dict:
        """:meth:`summary` and ``message``, JSON-ready."""
        return jsonable({**self.summary(), "message": self.message})

    # ------------------------------------------------------------------ numbers
    @property
    def x(self) -> np.ndarray:
        return self.grid.x

    @property
    def y(self) -> np.ndarray:
        return self.grid.y

    @property
    def z(self) -> np.ndarray:
        return self.grid.z

    @cached_property
    def feasible_count(self) -> int:
        return int(np.count_nonzero(self.mask))

    @property
    def total_count(self) -> int:
        return int(self.mask.size)

    @property
    def volume_m3(self) -> float:
        """Volume of the points inside (m^3): each point's cell clipped to the grid's box
        (:meth:`Grid.measure`; a wholly feasible box reports its own volume); 0 for a
        planar grid (see :attr:`area_m2`)."""
        return self.grid.measure(self.mask) if self.grid.dimension == 3 else 0.0

    @property
    def area_m2(self) -> float | None:
        """For a two-dimensional grid (a planar robot's plane): the area of the points
        inside, as :attr:`volume_m3` does it (m^2); None for other grids."""
        return self.grid.measure(self.mask) if self.grid.dimension == 2 else None

    @property
    def fraction(self) -> float:
        """Share of the grid inside the workspace."""
        return self.feasible_count / max(self.total_count, 1)

    @cached_property
    def bounding_box(self) -> np.ndarray | None:
        """[min, max] per axis of the points inside, shape (3, 2) (m), or None if empty."""
        return bounding_box(self.mask, self.x, self.y, self.z)

    @cached_property
    def home_index(self) -> tuple[int, int, int] | None:
        return self.grid.nearest_index(self.home_position)

    @property
    def home_feasible(self) -> bool:
        """The grid point nearest to the home position is inside."""
        return self.home_index is not None and bool(self.mask[self.home_index])

    @cached_property
    def home_component(self) -> np.ndarray:
        """The face-connected part of the mask that contains the home point, (nx, ny, nz)."""
        return home_component(self.mask, self.home_index)

    @property
    def home_component_volume_m3(self) -> float:
        """Volume of :attr:`home_component` (m^3), as :attr:`volume_m3`."""
        return self.grid.measure(self.home_component) if self.grid.dimension == 3 else 0.0

    def reason_counts(self) -> dict[str, int]:
        """Number of grid points per reason code name."""
        return reason_counts(self.reason)

    def summary(self) -> dict:
        """Numbers for reports and ``--json``: volume_m3, feasible_count, total_count,
        bounds, step, and more."""
        bb = self.bounding_box
        return {
            "robot": self.robot,
            "condition": self.condition,
            "model": self.model,
            "method": self.method,
            "cable_model": self.cable_model,
            "sag_solve": self.sag_solve,
            "volume_m3": self.volume_m3,
            "area_m2": self.area_m2,
            "feasible_count": self.feasible_count,
            "total_count": self.total_count,
            "fraction": self.fraction,
            "bounds": self.grid.bounds.tolist(),
            "step": self.grid.step,
            "spacing": list(self.grid.spacing),
            "points": None if self.grid.points is None else list(self.grid.points),
            "shape": list(self.grid.shape),
            "extents": None if bb is None else bb.tolist(),
            "home_feasible": self.home_feasible,
            "home_component_volume_m3": self.home_component_volume_m3,
            "home_component_area_m2": None
            if self.grid.dimension != 2
            else self.grid.measure(self.home_component),
            "reasons": self.reason_counts(),
            "interference": self.interference_counts(),
            "lock_rank": None
            if self.lock_rank is None
            else {
                str(int(k)): int(n)
                for k, n in zip(*np.unique(self.lock_rank, return_counts=True), strict=True)
            },
            "settings": self.settings,
        }

    def fields(self) -> dict[str, np.ndarray]:
        """The per-point arrays present (mask, reason and the optional fields)."""
        out = {"mask": self.mask, "reason": self.reason}
        for name in OPTIONAL_FIELDS:
            v = getattr(self, name)
            if v is not None:
                out[name] = v
        return out

    def interference_counts(self) -> dict | None:
        """Grid points with cable-cable and cable-platform interference (None if unchecked)."""
        if self.cable_pairs is None:
            return None
        names = self.settings.get("cable_names")
        pairs = self.settings.get("pair_index") or []
        by_pair, by_branch = {}, {}
        for p, (i, j) in enumerate(pairs):
            n = int(np.count_nonzero((self.cable_pairs >> np.uint64(p)) & np.uint64(1)))
            if n:
                by_pair[f"{names[i]}-{names[j]}" if names else f"{i}-{j}"] = n
        for i in range(len(names or [])):
            n = int(np.count_nonzero((self.platform_branches >> np.uint64(i)) & np.uint64(1)))
            if n:
                by_branch[names[i]] = n
        return {
            "cable_cable": int(np.count_nonzero(self.cable_pairs)),
            "cable_platform": int(np.count_nonzero(self.platform_branches)),
            "pairs": by_pair,
            "platform_branches": by_branch,
        }

    # ------------------------------------------------------------------ files
    def to_dataset(self):
        """An ``xarray.Dataset`` with coordinates x, y, z and the per-point fields."""
        xr = require("xarray", feature="WorkspaceResult.to_dataset", extra="store")
        data = {k: (("x", "y", "z"), v) for k, v in self.fields().items()}
        return xr.Dataset(data, coords={"x": self.x, "y": self.y, "z": self.z}, attrs=self._attrs())

    def _attrs(self) -> dict:
        return {
            "cablekit_workspace": json.dumps(
                to_jsonable(
                    {
                        "robot": self.robot,
                        "condition": self.condition,
                        "model": self.model,
                        "method": self.method,
                        "cable_model": self.cable_model,
                        "sag_solve": self.sag_solve,
                        **self.grid.definition(),
                        "settings": self.settings,
                        "home_position": np.asarray(self.home_position).tolist(),
                    }
                )
            ),
            "complete": 1,
        }

    def save(self, path, *, force: bool = False) -> Path:
        """Save to a Zarr store (``*.zarr``, a folder) or a NetCDF file (``*.nc``),
        atomically; ``force`` replaces a store or file written earlier by cablekit (anything
        else at ``path`` is refused)."""
        # workspace.store imports this module at its top.
        from .store import save_result

        return save_result(self, path, force=force)

    @classmethod
    def load(cls, path) -> WorkspaceResult:
        """Load a result saved by :meth:`save` or by ``cablekit workspace --out``."""
        # workspace.store imports this module at its top.
        from .store import load_result

        return load_result(path)

    # ------------------------------------------------------------------ plots
    def plot(self, ax=None, *, field: str = "mask", z=None, y=None):
        """Slices of the workspace: x-y at height ``z`` and x-z at ``y`` (default: home).

        Parameters
        ----------
        field : str
            ``mask`` or one of the float fields (e.g. ``margin``).
        z, y : float, optional
            Slice positions (m); by default the home position's, and the titles say
            "(home)".
        ax : sequence of 2 matplotlib Axes, optional

        A mask is drawn in two colours with a legend (inside, outside the workspace); a
        field has a colour bar with its unit (:data:`FIELD_UNITS`), one scale for both
        slices.

        Returns
        -------
        matplotlib.figure.Figure
        """
        require("matplotlib", feature="WorkspaceResult.plot", extra="plot")
        import matplotlib.pyplot as plt

        data = self.fields().get(field)
        if data is None:
            raise InputError(f"field: expected one of {list(self.fields())}, got {field!r}")
        zwhy = " (home)" if z is None else ""
        ywhy = " (home)" if y is None else ""
        z = float(self.home_position[2] if z is None else z)
        y = float(self.home_position[1] if y is None else y)
        iz = int(np.argmin(np.abs(self.z - z)))
        iy = int(np.argmin(np.abs(self.y - y)))
        if ax is None:
            fig, ax = plt.subplots(1, 2, figsize=(11, 4.5), constrained_layout=True)
        else:
            fig = ax[0].figure
        d = np.asarray(data, dtype=float)
        mask = field == "mask"
        if not mask:
            d = np.where(np.isfinite(d), d, np.nan)
        cuts = (
            (
                ax[0],
                d[:, :, iz],
                (self.x, self.y),
                ("x (m)", "y (m)", f"z = {self.z[iz]:.2f} m{zwhy}"),
            ),
            (
                ax[1],
                d[:, iy, :],
                (self.x, self.z),
                ("x (m)", "z (m)", f"y = {self.y[iy]:.2f} m{ywhy}"),
            ),
        )
        if mask:
            from matplotlib.colors import ListedColormap
            from matplotlib.patches import Patch

            colours = ("#eeeeee", "tab:green")
            cmap, vmin, vmax = ListedColormap(colours), 0, 1
        else:
            cmap = "viridis"
            both = np.concatenate([c[1].ravel() for c in cuts])
            both = both[np.isfinite(both)]
            vmin, vmax = (float(both.min()), float(both.max())) if both.size else (0.0, 1.0)
        hx, hy, hz = (0.5 * d for d in self.grid.spacing)
        for (a, sl, (c1, c2), lab), (h1, h2) in zip(cuts, ((hx, hy), (hx, hz)), strict=True):
            im = a.imshow(
                sl.T,
                origin="lower",
                extent=(c1[0] - h1, c1[-1] + h1, c2[0] - h2, c2[-1] + h2),
                cmap=cmap,
                vmin=vmin,
                vmax=vmax,
                interpolation="nearest",
                aspect="equal",
            )
            a.set_xlabel(lab[0])
            a.set_ylabel(lab[1])
            a.set_title(f"{self.robot} ({self.model}): {field.replace('_', ' ')}, {lab[2]}")
        if mask:
            ax[1].legend(
                handles=[
                    Patch(color=colours[1], label="in the workspace"),
                    Patch(color=colours[0], label="outside"),
                ],
                loc="upper right",
                fontsize="small",
            )
        else:
            unit = FIELD_UNITS.get(field, "")
            label = field.replace("_", " ") + (f" ({unit})" if unit else "")
            fig.colorbar(im, ax=list(ax), shrink=0.8, label=label)
        return fig
