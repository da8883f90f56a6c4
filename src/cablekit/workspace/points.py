"""A workspace condition at a list of positions (not a grid): :func:`evaluate_points`.

The positions are any (N, 3) array, or a CSV file with columns ``x,y,z`` (m) read by
:func:`read_positions`. A list of points has no cells, so no volume: the result counts
the points inside and gives, per point, the reason code and the margins.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import budget as _budget
from ..errors import InputError, ShapeError
from ..fileio import atomic_write, read_csv_table
from ..model.robot import Robot
from ..results import Result, jsonable, new_axes, status_labels
from ..sag import cable_model_of
from .backends import ChunkJob, evaluate_job
from .conditions import build_problem
from .grid import DEFAULT_CHUNK_POINTS
from .interference import interference
from .options import WorkspaceOptions, WrenchSet
from .result import OPTIONAL_FIELDS, cables_phrase, field_dtype, reason_counts
from .sag import sag_job

__all__ = ["PointsResult", "evaluate_points", "read_positions", "check_positions"]

POSITION_COLUMNS = ("x", "y", "z")


def check_positions(positions, name: str = "positions") -> np.ndarray:
    """``positions`` as a C-contiguous float array of shape (N, 3), N >= 1, finite.

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Platform positions in F0 (m).
    name : str
        The argument's name in messages.

    Raises
    ------
    ShapeError, InputError
        Naming ``name``: not (N, 3), empty, or NaN / inf (with the first such row).
    """
    label = _budget.label(name)
    try:
        P = np.ascontiguousarray(positions, dtype=float)
    except (TypeError, ValueError):
        raise InputError(
            f"{label}: expected numbers of shape (N, 3) (m), got {positions!r}"
        ) from None
    if P.ndim != 2 or P.shape[1] != 3:
        raise ShapeError(f"{label}: expected shape (N, 3) (x y z, m), got {P.shape}")
    if len(P) == 0:
        raise InputError(f"{label}: expected at least one position, got none")
    bad = ~np.isfinite(P).all(axis=1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"{label}: expected finite numbers (m), got {P[i].tolist()} in row {i + 1} "
            f"({int(bad.sum())} rows with NaN or inf)"
        )
    return P


def read_positions(path, name: str = "positions") -> np.ndarray:
    """Positions (N, 3) from a CSV file with a header naming the columns ``x,y,z`` (m).

    Parameters
    ----------
    path : path-like
        The CSV file.
    name : str
        The argument's name in messages (``--positions``).

    Raises
    ------
    InputError
        Naming ``name``: a missing or extra column, a value that is not a number, NaN or
        inf, or no rows.
    """
    label = _budget.label(name)
    try:
        # Any other column is refused, so that a table of another kind is not read as
        # positions; so are text, NaN and inf (naming the line and the column).
        cols = read_csv_table(path, required=POSITION_COLUMNS)
    except InputError as exc:
        raise InputError(f"{label}: {exc}") from None
    P = np.stack([np.asarray(cols[c], dtype=float) for c in POSITION_COLUMNS], axis=-1)
    return check_positions(P, name)


@dataclass(frozen=True, eq=False)
class PointsResult(Result):
    """A workspace condition evaluated at a list of positions.

    Follows the result protocol of :mod:`cablekit.results`: ``ok`` is :attr:`mask`,
    ``status`` the labels of :attr:`reason`.

    Attributes
    ----------
    robot, condition, model, method : str
        As in :class:`~cablekit.workspace.result.WorkspaceResult`.
    positions : ndarray, shape (N, 3)
        The positions (m, F0).
    reason : ndarray, shape (N,), int8
        0 inside, otherwise a :class:`~cablekit.kernels.status.Status` code
        (:data:`cablekit.workspace.kernels.REASONS`).
    margin, force_margin, moment_margin, tension_margin : ndarray, shape (N,), or None
        Capacity margins (N, N, N m; None without ``margins``) and the tension margin (N).
    condition_number, cable_pairs, platform_branches, lock_rank : ndarray, shape (N,), or None
        The optional fields of :class:`~cablekit.workspace.result.WorkspaceResult`, when
        asked for.
    cable_model : str
        ``straight``, ``elastic`` or ``catenary`` (the test with sag: the reason and the
        tension margin only, the other fields None).
    sag_solve : str or None
        ``approximate`` or ``exact`` with catenary cables, else None.
    settings : dict
        The wrench set and options.
    """

    robot: str
    condition: str
    model: str
    method: str
    positions: np.ndarray
    reason: np.ndarray
    cable_model: str = "straight"
    sag_solve: str | None = None
    margin: np.ndarray | None = None
    force_margin: np.ndarray | None = None
    moment_margin: np.ndarray | None = None
    tension_margin: np.ndarray | None = None
    condition_number: np.ndarray | None = None
    cable_pairs: np.ndarray | None = None
    platform_branches: np.ndarray | None = None
    lock_rank: np.ndarray | None = None
    settings: dict = field(default_factory=dict)

    @property
    def mask(self) -> np.ndarray:
        """Inside the workspace, (N,) bool."""
        return self.reason == 0

    @property
    def ok(self) -> np.ndarray:
        """:attr:`mask` under the protocol's name, (N,) bool."""
        return self.mask

    @property
    def status(self) -> np.ndarray:
        """Labels of :attr:`reason`, (N,) str."""
        return status_labels(self.reason)

    @property
    def feasible_count(self) -> int:
        return int(np.count_nonzero(self.mask))

    @property
    def total_count(self) -> int:
        return int(len(self.reason))

    @property
    def fraction(self) -> float:
        return self.feasible_count / max(self.total_count, 1)

    def reason_counts(self) -> dict[str, int]:
        """Number of positions per reason label."""
        return reason_counts(self.reason)

    @property
    def message(self) -> str:
        return (
            f"{self.robot}: {self.feasible_count} of {self.total_count} positions inside the "
            f"{self.condition} workspace ({self.model} model{cables_phrase(self)})"
        )

    def summary(self) -> dict:
        """Counts and settings: robot, condition, model, method, cable_model, sag_solve,
        feasible_count, total_count, fraction, reasons, settings."""
        return {
            "robot": self.robot,
            "condition": self.condition,
            "model": self.model,
            "method": self.method,
            "cable_model": self.cable_model,
            "sag_solve": self.sag_solve,
            "feasible_count": self.feasible_count,
            "total_count": self.total_count,
            "fraction": self.fraction,
            "reasons": self.reason_counts(),
            "settings": self.settings,
        }

    def to_dict(self) -> dict:
        """:meth:`summary`, ``message`` and the per-point lists ``positions`` (m), ``ok``,
        ``status`` and the margins computed (N, N m)."""
        d = {**self.summary(), "message": self.message}
        d.update(positions=self.positions, ok=self.ok, status=self.status)
        for name in OPTIONAL_FIELDS:
            v = getattr(self, name)
            if v is not None:
                d[name] = v
        return jsonable(d)

    def save(self, path, *, force: bool = False):
        """Write the per-point results as a CSV table; return the path written.

        Columns: ``x, y, z`` (m), ``inside`` (1 or 0), ``reason`` (the
        :class:`~cablekit.kernels.status.Status` code, 0 inside), then each per-point field
        computed (``margin``, ``force_margin``, ``tension_margin`` in N, ``moment_margin``
        in N m, ``condition_number``, ``cable_pairs`` and ``platform_branches`` bit masks,
        ``lock_rank``); a non-finite margin is written as ``nan``. The file is written
        atomically, and only where :func:`cablekit.fileio.check_output` allows: an existing
        table is replaced only with ``force``, when cablekit wrote it
        (:doc:`docs/outputs.md <outputs>`).

        Parameters
        ----------
        path : path-like
            A ``.csv`` file.
        force : bool
            Replace a table written earlier by this method.

        Returns
        -------
        pathlib.Path
        """
        path = Path(path)
        if path.suffix != ".csv":
            raise InputError(f"path: expected a .csv file, got {str(path)!r}")
        cols = {"x": self.positions[:, 0], "y": self.positions[:, 1], "z": self.positions[:, 2]}
        cols["inside"] = self.mask.astype(np.int64)
        cols["reason"] = self.reason.astype(np.int64)
        for name in OPTIONAL_FIELDS:
            v = getattr(self, name)
            if v is not None:
                cols[name] = np.asarray(v)
        lines = [",".join(cols)]
        text = [
            [repr(float(x)) if c.dtype.kind == "f" else str(int(x)) for x in c]
            for c in cols.values()
        ]
        lines += [",".join(row) for row in zip(*text, strict=True)]
        return atomic_write(
            path, "\n".join(lines) + "\n", kind="workspace-points", force=force, label="path"
        )

    def plot(self, ax=None):
        """The positions in the x-y plane, inside in green, outside in grey.

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="PointsResult.plot")
        p, ok = self.positions, self.mask
        ax.plot(p[~ok, 0], p[~ok, 1], ".", color="0.7", label="outside")
        ax.plot(p[ok, 0], p[ok, 1], "o", color="tab:green", ms=3, label="inside")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(self.message, fontsize="small")
        ax.legend(fontsize="small")
        return ax


def chunk_job(
    robot: Robot,
    wrenches: WrenchSet,
    options: WorkspaceOptions,
    rotations=None,
    budget: _budget.Budget | None = None,
):
    """The evaluation of a set of positions: one problem per orientation and the options.

    Parameters
    ----------
    robot : Robot
    wrenches : WrenchSet
    options : WorkspaceOptions
    rotations : list of array_like, each shape (3, 3), optional
        Fixed platform orientations (a position is inside when inside for all); ``None``:
        the robot's home orientation.
    budget : Budget, optional
        Limits of the work (:func:`~cablekit.workspace.conditions.build_problem`).

    Returns
    -------
    ChunkJob
    """

    o = options
    # The cable model decided once, as in statics and inverse kinematics (the robot's
    # statics.cable_model unless given).
    cm = cable_model_of(robot, o.cable_model)
    if cm != "catenary" and o.sag_solve is not None:
        raise InputError(
            f"{_budget.label('sag_solve')}: applies to cable_model 'catenary', got "
            f"{o.sag_solve!r} with {cm!r} cables"
        )
    problems = tuple(
        build_problem(
            robot,
            condition=o.condition,
            model=o.model,
            rotation=R,
            characteristic_length=o.characteristic_length,
            budget=budget,
            **wrenches.problem_keywords(),
        )
        for R in (rotations or [None])
    )
    sag = None
    if cm == "catenary":
        sag = sag_job(robot, wrenches, o, rotations)
    return ChunkJob(
        problems=problems,
        margins=o.margins and sag is None,
        condition_number=o.condition_number,
        robot=robot,
        rotations=None if rotations is None else tuple(rotations),
        interference=o.interference,
        exclude_interference=o.exclude_interference,
        lock_rank=o.lock_rank,
        sag=sag,
    )


def cable_metadata(robot: Robot, options: WorkspaceOptions, job: ChunkJob) -> dict:
    """The cable model of an evaluation as results and stores record it: ``cable_model``,
    ``sag_solve`` (None unless catenary) and ``method`` (the straight test's, or
    ``catenary-approximate`` / ``catenary-exact``)."""
    if job.sag is None:
        return {
            "cable_model": cable_model_of(robot, options.cable_model),
            "sag_solve": None,
            "method": job.problems[0].method,
        }
    return {"cable_model": "catenary", "sag_solve": job.sag.solve, "method": job.sag.method}


def evaluate_points(
    robot: Robot,
    positions,
    *,
    wrenches: WrenchSet | None = None,
    options: WorkspaceOptions | None = None,
    rotations=None,
    budget: _budget.Budget | None = None,
) -> PointsResult:
    """A workspace condition at a list of positions, in this process.

    Parameters
    ----------
    robot : Robot
    positions : array_like, shape (N, 3)
        Platform positions in F0 (m).
    wrenches : WrenchSet, optional
        The added wrenches of the ``feasible`` condition (default: the robot's).
    options : WorkspaceOptions, optional
        The condition, the static model and what is computed per point.
    rotations : array_like, shape (r, 3, 3), optional
        Fixed orientations: a position is inside when it is inside for all of them.
    budget : Budget, optional
        The positions and their memory are checked against it (:mod:`cablekit.budget`).

    Returns
    -------
    PointsResult

    Raises
    ------
    InputError, ShapeError
        Bad positions (the message names ``positions``), wrench set or options.
    """
    # cablekit.workspace imports this module at its top.
    from . import _point_bytes, _sag_settings, _settings

    if not isinstance(robot, Robot):
        raise InputError(f"robot: expected a Robot (see cablekit.load_robot), got {robot!r}")
    P = check_positions(positions)
    wrenches = WrenchSet() if wrenches is None else wrenches
    o = WorkspaceOptions() if options is None else options
    if o.lock_rank and not robot.parallelograms:
        raise InputError(f"lock_rank: {robot.name} declares no parallelograms")
    Rs = None if rotations is None else list(np.asarray(rotations, dtype=float))
    job = chunk_job(robot, wrenches, o, Rs, budget)
    _budget.check(
        len(P),
        what="points",
        given=f"{_budget.label('positions')} ({len(P)} rows)",
        bytes_each=_point_bytes(job.fields, True) + 3 * 8,
        fixed_bytes=min(len(P), DEFAULT_CHUNK_POINTS)
        * _point_bytes(job.fields, True, scratch=True),
        budget=budget,
    )
    reason = np.empty(len(P), dtype=np.int8)
    arrays = {f: np.empty(len(P), dtype=field_dtype(f)) for f in job.fields}
    for s in range(0, len(P), DEFAULT_CHUNK_POINTS):
        sl = slice(s, s + DEFAULT_CHUNK_POINTS)
        r = evaluate_job(job, P[sl])
        reason[sl] = r["reason"]
        for f in job.fields:
            arrays[f][sl] = r[f]
    settings = _settings(robot, wrenches, o, Rs)
    if job.interference:
        settings["pair_index"] = interference(robot, robot.home_position[None]).pair_index.tolist()
        settings["cable_names"] = list(robot.cable_names)
    if job.sag is not None:
        settings.update(_sag_settings(robot))
    return PointsResult(
        robot=robot.name,
        condition=o.condition,
        model=o.model or robot.static_model,
        **cable_metadata(robot, o, job),
        positions=P,
        reason=reason,
        settings=settings,
        **arrays,
    )
