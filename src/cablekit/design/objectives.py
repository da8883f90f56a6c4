"""Objectives and constraints of a cable-arrangement design, evaluated by the workspace engine.

Every objective is **maximised**:

``volume``
    Volume (m^3) of the wrench-feasible workspace (WFW) on a grid (default: the robot's
    workspace box, step 0.1 m) at the given loads (default the paper's: gravity and a pulley
    moment in [-0.5, 0.5] N m). For a planar robot, the WFW's area in its plane (m^2): the
    grid has one layer, and ``points x step^3`` would change with the step.
``margin``
    Smallest capacity margin (N, Guay et al. 2014, characteristic length L) over the task
    region: how much wrench is left at the worst point of a box that must be wholly
    feasible. Negative when some task point is outside the WFW; a singular point counts as
    ``-sum(tau_max)``, lower than any other.
``lock``
    Orientation-lock strength over the task region, by one of two measures:
    ``stiffness`` (default): the smallest eigenvalue (N m/rad) of the platform's effective
    rotational stiffness, ``(K^-1)_rr^-1`` from the elastic stiffness of
    :func:`cablekit.simulation.stiffness.stiffness_matrix` at the static tensions (gravity
    only; translation and the pulley free to follow), the minimum over task points (for a
    planar robot, the stiffness of its rotation in the plane, on its coordinates x, y, yaw);
    ``rank``: the smallest singular value (m) of the parallelograms' orientation-lock
    matrix (design §4), the third one, so zero with fewer than three parallelograms.

Constraints (Optuna's convention: satisfied when <= 0), on the task region (the
``task_box`` grid, or the home position alone when no box is given):

``task_outside``
    Fraction of task points outside the WFW.
``interference``
    Fraction of task points with cable-cable or cable-platform interference (when checked).

A design is *feasible* when every constraint is satisfied.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field

import numpy as np

from .. import budget as _budget
from ..errors import InputError
from ..kernels.status import Status
from ..model.robot import Robot
from ..results import Result, jsonable, new_axes
from ..simulation.stiffness import stiffness_matrix
from ..statics import solve_tensions
from ..workspace import evaluate_workspace
from ..workspace.backends import _parse_scheduler, evaluate_positions, open_client
from ..workspace.conditions import build_problem
from ..workspace.grid import grid_request, grid_shape, make_grid
from ..workspace.interference import interference
from ..workspace.metrics import orientation_lock_singular_values
from .space import DesignSpace, compile_space, parse_space, space_to_yaml

__all__ = [
    "OBJECTIVES",
    "LOCK_MEASURES",
    "CONSTRAINTS",
    "DaskClient",
    "DesignProblem",
    "DesignEvaluation",
    "make_problem",
    "evaluate_design",
]

DESIGN_POINT_BYTES = 2 + 4 + 3 * 8
"""Memory per grid point of a trial's workspace (reason, mask, tension margin, position)."""

OBJECTIVES = {
    "volume": "m^3 (planar robots: m^2)",
    "margin": "N",
    "lock": "N m/rad (stiffness) or m (rank)",
}
"""Objective names and their units."""

LOCK_MEASURES = ("stiffness", "rank")
CONSTRAINTS = ("task_outside", "interference")


@dataclass(frozen=True)
class DesignProblem:
    """What a design is scored on (built by :func:`make_problem`, which checks it).

    Attributes
    ----------
    space : DesignSpace
    objectives : tuple of str
        Names in :data:`OBJECTIVES`, all maximised.
    bounds : ndarray (3, 2)
        WFW grid box (m).
    step : float
        WFW grid step (m).
    task_box : ndarray (3, 2) or None
        The task region (m); None: the home position.
    task_step : float
        Grid step over the task box (m).
    gamma : ndarray (2,) or None
        Pulley moment interval (N m); None: the workspace engine's default.
    wrench_box : ndarray (2, 6) or None
        An added external wrench box (N, N m).
    model : str or None
        Static model (default the robot's).
    lock_measure : {'stiffness', 'rank'}
    interference : bool
        Check cable-cable and cable-platform interference on the task region.
    characteristic_length : float
        L of the capacity margin (m).
    scheduler : str or None
        Dask scheduler for the WFW grid (``local:N`` or ``tcp://...``), for large grids.
    """

    space: DesignSpace
    objectives: tuple[str, ...]
    bounds: np.ndarray
    step: float
    task_box: np.ndarray | None
    task_step: float
    gamma: np.ndarray | None
    wrench_box: np.ndarray | None
    model: str | None
    lock_measure: str
    interference: bool
    characteristic_length: float
    scheduler: str | None = None
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def robot(self) -> Robot:
        return self.space.robot

    @property
    def task_points(self) -> np.ndarray:
        """Task-region positions (N, 3) (m)."""
        if "task" not in self._cache:
            if self.task_box is None:
                P = np.asarray(self.robot.home_position, dtype=float)[None]
            else:
                g = make_grid(self.task_box, self.task_step)
                X, Y, Z = np.meshgrid(g.x, g.y, g.z, indexing="ij")
                P = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
            self._cache["task"] = P
        return self._cache["task"]

    @property
    def grid(self):
        if "grid" not in self._cache:
            self._cache["grid"] = make_grid(self.bounds, self.step)
        return self._cache["grid"]

    @property
    def constraint_names(self) -> tuple[str, ...]:
        return ("task_outside", "interference") if self.interference else ("task_outside",)

    def settings(self) -> dict:
        """The problem as plain data (stored with the study; a resumed study must match)."""

        def lst(a):
            return None if a is None else np.asarray(a, dtype=float).tolist()

        return {
            "objectives": list(self.objectives),
            "bounds": lst(self.bounds),
            "step": float(self.step),
            "task_box": lst(self.task_box),
            "task_step": float(self.task_step),
            "gamma": lst(self.gamma),
            "wrench_box": lst(self.wrench_box),
            "model": self.model,
            "lock_measure": self.lock_measure,
            "interference": bool(self.interference),
            "characteristic_length": float(self.characteristic_length),
            "space": space_to_yaml(self.space.spec),
            "parameters": list(self.space.names),
        }

    @classmethod
    def from_settings(cls, robot: Robot, settings: dict) -> DesignProblem:
        """The problem of :meth:`settings` again, over ``robot`` (a study's base).

        The inverse of :meth:`settings` (the Dask scheduler is not stored: a report or a
        comparison evaluates in this process).
        """
        import yaml

        text = settings.get("space")
        spec = parse_space(yaml.safe_load(text) if text else {}, "stored design space")
        return make_problem(
            compile_space(robot, spec),
            tuple(settings["objectives"]),
            bounds=settings["bounds"],
            step=settings["step"],
            task_box=settings["task_box"],
            task_step=settings["task_step"],
            gamma=settings["gamma"],
            wrench_box=settings["wrench_box"],
            model=settings["model"],
            lock_measure=settings["lock_measure"],
            interference=settings["interference"],
            characteristic_length=settings["characteristic_length"],
        )

    def workspace(self, robot: Robot, *, client=None):
        """The WFW of a design on the problem's grid at its loads (mask and reasons only).

        Parameters
        ----------
        robot : Robot
        client : dask.distributed.Client, optional
            Where the grid's chunks go (a :class:`DaskClient`'s ``client``); None: in this
            process.
        """

        return evaluate_workspace(
            robot,
            grid=self.grid,
            model=self.model,
            gamma=self.gamma,
            wrench_box=self.wrench_box,
            characteristic_length=self.characteristic_length,
            margins=False,
            client=client,
            progress=False,
        )

    def __getstate__(self):
        d = self.__dict__.copy()
        d["_cache"] = {}
        return d


def _fmt(box: np.ndarray) -> str:
    return "{" + ", ".join(f"{'xyz'[k]}: [{lo:g}, {hi:g}]" for k, (lo, hi) in enumerate(box)) + "}"


def _check_boxes(robot: Robot, bounds: np.ndarray, task_box: np.ndarray | None) -> None:
    """The WFW grid box has a volume (spatial) or lies in the plane (planar); the task box
    lies inside it, where the volume is counted (and inside the frame, if declared)."""
    tol = 1e-9
    if robot.is_planar:
        k = robot.plane_normal
        n, z = "xyz"[k], float(robot.home_position[k])
        if np.any(np.abs(bounds[k] - z) > tol):
            raise InputError(
                f"bounds: {robot.name} is planar ({n} = {z:g}); expected {n} from {z:g} to "
                f"{z:g}, got {_fmt(bounds)}"
            )
        flat = [k for k in robot.plane_axes if bounds[k, 1] - bounds[k, 0] <= 0]
    else:
        flat = [k for k in range(3) if bounds[k, 1] - bounds[k, 0] <= 0]
    if flat:
        raise InputError(
            f"bounds: expected min < max along {', '.join('xyz'[k] for k in flat)} (a grid box "
            f"with a volume), got {_fmt(bounds)}"
        )
    if task_box is None:
        return
    outside = [
        "xyz"[k]
        for k in range(3)
        if task_box[k, 0] < bounds[k, 0] - tol or task_box[k, 1] > bounds[k, 1] + tol
    ]
    if outside:
        where = (
            "the robot's workspace box" if robot.workspace_bounds is not None else "the frame box"
        )
        raise InputError(
            f"task_box: {_fmt(task_box)} leaves the WFW grid box {_fmt(bounds)} along "
            f"{', '.join(outside)} (m); expected a task region inside it (default {where}; "
            "widen it with --bounds)"
        )


class DaskClient:
    """The Dask client of a problem's ``scheduler``: an explicit resource.

    A cluster costs seconds to start, so a study opens one client per worker process and
    passes it to every :func:`evaluate_design`; :meth:`close` (or leaving a ``with`` block)
    shuts it down. Without a scheduler it holds no client (``client`` is None).

    Parameters
    ----------
    scheduler : str or None
        ``local:N`` or ``tcp://HOST:PORT``.

    Examples
    --------
    >>> with DaskClient(problem.scheduler) as dask:  # doctest: +SKIP
    ...     scores = [evaluate_design(problem, u, client=dask.client) for u in designs]
    """

    def __init__(self, scheduler: str | None):

        self.scheduler = scheduler
        self._stack = contextlib.ExitStack()
        self.client = None
        if scheduler is not None:
            self.client = self._stack.enter_context(open_client(scheduler))

    def close(self) -> None:
        """Close the client (and a ``local:N`` cluster); idempotent."""
        self.client = None
        self._stack.close()

    def __enter__(self) -> DaskClient:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _box(value, name: str) -> np.ndarray | None:
    if value is None:
        return None
    a = np.asarray(value, dtype=float)
    if a.shape == (6,):
        a = a.reshape(3, 2)
    if a.shape != (3, 2):
        raise InputError(
            f"{name}: expected XMIN XMAX YMIN YMAX ZMIN ZMAX (6 numbers, m), got shape {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite numbers (m), got {a.ravel().tolist()}")
    if np.any(a[:, 0] > a[:, 1]):
        raise InputError(f"{name}: empty box, expected min <= max per axis, got {a.tolist()}")
    return a


def make_problem(
    space: DesignSpace,
    objectives=("volume",),
    *,
    bounds=None,
    step: float = 0.1,
    task_box=None,
    task_step: float = 0.1,
    gamma=None,
    wrench_box=None,
    model: str | None = None,
    lock_measure: str = "stiffness",
    interference: bool = True,
    characteristic_length: float = 1.0,
    scheduler: str | None = None,
    budget=None,
) -> DesignProblem:
    """Check and build a :class:`DesignProblem`.

    ``budget`` (:mod:`cablekit.budget`) bounds the points of the WFW and task grids.

    Parameters
    ----------
    space : DesignSpace
        The design space, with its base robot.
    objectives : str or sequence of str
        Names in :data:`OBJECTIVES`, each once, all maximised.
    bounds : array_like, shape (3, 2), optional
        WFW grid box (m); default the robot's workspace box, else its frame box.
    step : float
        WFW grid step (m).
    task_box : array_like, shape (3, 2), optional
        The task region (m); None: the home position. Needed by ``margin``.
    task_step : float
        Grid step over the task box (m).
    gamma : array_like, shape (2,), optional
        Pulley moment interval ``[GMIN, GMAX]`` (N m); None: the workspace engine's default.
    wrench_box : array_like, shape (2, 6), optional
        An added external wrench box (N, N m).
    model : {'full', 'translational'}, optional
        Static model (default the robot's).
    lock_measure : {'stiffness', 'rank'}
        How ``lock`` scores the orientation lock (:data:`OBJECTIVES`).
    interference : bool
        Check cable-cable and cable-platform interference on the task region.
    characteristic_length : float
        L of the capacity margin (m).
    scheduler : str, optional
        Dask scheduler for the WFW grid (``local:N`` or ``tcp://...``), for large grids.
    budget : Budget, optional
        Limits of the work (:mod:`cablekit.budget`); default from the environment.

    Returns
    -------
    DesignProblem

    Raises
    ------
    InputError
        An unknown objective or lock measure, a ``margin`` objective without a task box, a
        ``lock`` objective the robot cannot have, bad boxes, steps, loads or model; each
        message names the argument.
    """
    if not isinstance(space, DesignSpace):
        raise InputError(f"space: expected a DesignSpace (see compile_space), got {space!r}")
    if isinstance(objectives, str):
        objectives = (objectives,)
    objectives = tuple(objectives)
    if not objectives:
        raise InputError("objective: give at least one of " + ", ".join(OBJECTIVES))
    for o in objectives:
        if o not in OBJECTIVES:
            raise InputError(f"objective: unknown {o!r}; expected one of {list(OBJECTIVES)}")
    if len(set(objectives)) != len(objectives):
        raise InputError(f"objective: each objective once, got {list(objectives)}")
    if lock_measure not in LOCK_MEASURES:
        raise InputError(
            f"lock_measure: expected one of {list(LOCK_MEASURES)}, got {lock_measure!r}"
        )
    robot = space.robot
    for name, v in (("step", step), ("task_step", task_step)):
        if not (np.isfinite(v) and v > 0):
            raise InputError(f"{name}: expected a grid step > 0 (m), got {v}")
    if bounds is None:
        bounds = (
            robot.workspace_bounds if robot.workspace_bounds is not None else robot.frame_bounds
        )
        if bounds is None:
            raise InputError(
                f"bounds: {robot.name} declares no workspace or frame box; give the WFW grid "
                "box (--bounds XMIN XMAX YMIN YMAX ZMIN ZMAX, m)"
            )
    bounds = _box(bounds, "bounds")
    task_box = _box(task_box, "task_box")
    _check_boxes(robot, bounds, task_box)
    # Every trial evaluates both grids: refuse them here, once, rather than in each trial.
    grids = ((bounds, step, ("bounds", "step")), (task_box, task_step, ("task_box", "task_step")))
    for box, st, names in grids:
        if box is not None:
            b, st, shape = grid_shape(box, st, names=names)
            _budget.check(
                math.prod(shape),
                what="points",
                given=grid_request(b, st, names),
                bytes_each=DESIGN_POINT_BYTES,
                budget=budget,
            )
    if "margin" in objectives and task_box is None:
        raise InputError("objective margin: needs a task box (--task-box) to hold the margin on")
    if "lock" in objectives:
        if not robot.is_rigid_body:
            raise InputError(f"objective lock: {robot.name} has a point platform, no orientation")
        if lock_measure == "rank" and not robot.parallelograms:
            raise InputError(
                f"objective lock: {robot.name} declares no parallelograms, so no lock rank; "
                "use lock_measure='stiffness'"
            )
        if lock_measure == "rank" and len(robot.parallelograms) < 3:
            # The third singular value of a matrix with fewer than three rows is 0 for every
            # design: an objective that cannot move.
            raise InputError(
                f"objective lock: {robot.name} declares {len(robot.parallelograms)} "
                "parallelogram(s); the lock rank needs 3 (design section 4), so it is 0 for "
                "every design; use lock_measure='stiffness'"
            )
    if model is not None and model not in robot.static_models:
        raise InputError(f"model: expected one of {list(robot.static_models)}, got {model!r}")
    if gamma is not None:
        gamma = np.asarray(gamma, dtype=float).reshape(-1)
        if gamma.shape != (2,) or not np.all(np.isfinite(gamma)) or gamma[0] > gamma[1]:
            raise InputError(f"gamma: expected GMIN <= GMAX (N m), got {gamma.tolist()}")
    if wrench_box is not None:
        wrench_box = np.asarray(wrench_box, dtype=float)
        if wrench_box.shape != (2, 6) or not np.all(np.isfinite(wrench_box)):
            raise InputError(f"wrench_box: expected shape (2, 6) finite, got {wrench_box.shape}")
    if scheduler is not None:
        if not isinstance(scheduler, str):
            raise InputError(
                f"scheduler: expected 'local:N' or 'tcp://HOST:PORT', got {scheduler!r}"
            )
        _parse_scheduler(scheduler)  # its form; a server that does not answer fails a trial
    if not (np.isfinite(characteristic_length) and characteristic_length > 0):
        raise InputError(
            f"characteristic_length: expected a length > 0 (m), got {characteristic_length}"
        )
    problem = DesignProblem(
        space=space,
        objectives=objectives,
        bounds=bounds,
        step=float(step),
        task_box=task_box,
        task_step=float(task_step),
        gamma=gamma,
        wrench_box=wrench_box,
        model=model,
        lock_measure=lock_measure,
        interference=bool(interference),
        characteristic_length=float(characteristic_length),
        scheduler=scheduler,
    )
    # Build the workspace problem of the base robot once: bad loads fail here, not in a trial.
    _workspace_problem(problem, robot)
    return problem


@dataclass(frozen=True)
class DesignEvaluation(Result):
    """The score of one design.

    Follows the result protocol of :mod:`cablekit.results`: ``ok`` is ``feasible`` (every
    constraint <= 0), ``status`` ``ok`` or ``infeasible``.

    Attributes
    ----------
    values : dict
        Objective name -> value (maximised; units in :data:`OBJECTIVES`).
    constraints : dict
        Constraint name -> value (satisfied when <= 0).
    metrics : dict
        Every measure computed, objective or not: ``volume_m3``,
        ``home_component_volume_m3``, ``home_feasible``, ``task_points``,
        ``task_outside``, ``task_min_margin`` (N), ``interference``, ``lock_stiffness``
        (N m/rad), ``lock_singular_value`` (m), ``seconds``.
    exit_points, anchors : ndarray (m, 3)
        The design's geometry (F0, F1; m).
    """

    values: dict
    constraints: dict
    metrics: dict
    exit_points: np.ndarray
    anchors: np.ndarray

    @property
    def feasible(self) -> bool:
        """Every constraint satisfied (<= 0)."""
        return all(v <= 0 for v in self.constraints.values())

    @property
    def ok(self) -> bool:
        """``feasible`` under the protocol's name."""
        return self.feasible

    @property
    def status(self) -> str:
        """``ok`` or ``infeasible``."""
        return Status.OK.label if self.feasible else Status.INFEASIBLE.label

    @property
    def message(self) -> str:
        vals = ", ".join(f"{k} {v:.4g}" for k, v in self.values.items())
        broken = [k for k, v in self.constraints.items() if v > 0]
        return vals + ("" if not broken else f"; constraints broken: {', '.join(broken)}")

    def to_dict(self) -> dict:
        """``values``, ``constraints``, ``metrics``, ``exit_points`` and ``anchors`` (m),
        ``ok``, ``status``, ``message``."""
        return jsonable(
            {
                "values": self.values,
                "constraints": self.constraints,
                "metrics": self.metrics,
                "exit_points": self.exit_points,
                "anchors": self.anchors,
                "ok": self.ok,
                "status": self.status,
                "message": self.message,
            }
        )

    def plot(self, ax=None):
        """The design's exit points (x) and anchors (o) in the x-y plane (m).

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="DesignEvaluation.plot")
        ax.plot(self.exit_points[:, 0], self.exit_points[:, 1], "x", label="exit points")
        ax.plot(self.anchors[:, 0], self.anchors[:, 1], "o", label="anchors (F1)")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal")
        ax.legend(fontsize="small")
        ax.set_title(self.message)
        return ax

    def value_tuple(self, objectives) -> tuple[float, ...]:
        return tuple(float(self.values[o]) for o in objectives)


def _workspace_problem(problem: DesignProblem, robot: Robot):

    return build_problem(
        robot,
        condition="feasible",
        model=problem.model,
        gamma=problem.gamma,
        wrench_box=problem.wrench_box,
        characteristic_length=problem.characteristic_length,
    )


def margin_floor(robot: Robot) -> float:
    """The capacity margin given to a singular task point (N): below any other margin."""
    return -float(np.sum(robot.tension_limits[:, 1]))


def evaluate_design(problem: DesignProblem, u=None, *, robot: Robot | None = None, client=None):
    """Score a design: its objectives, constraints and metrics.

    Parameters
    ----------
    problem : DesignProblem
    u : array_like, shape (n,) or mapping, optional
        Unit parameters of ``problem.space``; default the base design.
    robot : Robot, optional
        Score this robot instead (a variant of the base with other exit points/anchors).
    client : dask.distributed.Client, optional
        The client of ``problem.scheduler`` (:class:`DaskClient`), reused over many
        evaluations. With a scheduler and no client, one is opened for this call alone.

    Returns
    -------
    DesignEvaluation
    """

    t0 = time.perf_counter()
    if robot is None:
        robot = problem.space.robot_for(problem.space.encode() if u is None else u)
    if problem.scheduler is not None and client is None:
        with DaskClient(problem.scheduler) as dask:
            return evaluate_design(problem, robot=robot, client=dask.client)
    ws = problem.workspace(robot, client=client)
    P = problem.task_points
    task = evaluate_positions(_workspace_problem(problem, robot), P, margins=True)
    outside = float(np.mean(task["reason"] != 0))
    margin = np.asarray(task["margin"], dtype=float)
    margin = np.where(np.isfinite(margin), margin, margin_floor(robot))
    metrics = {
        "volume_m3": float(ws.volume_m3),
        "home_component_volume_m3": float(ws.home_component_volume_m3),
        "home_feasible": bool(ws.home_feasible),
        "task_points": int(len(P)),
        "task_outside": outside,
        "task_min_margin": float(margin.min()),
    }
    if robot.is_planar:
        # One grid layer: the WFW's area in the plane (m^2), not a volume.
        metrics["area_m2"] = float(ws.area_m2 or 0.0)
    constraints = {"task_outside": outside}
    if problem.interference:
        itf = interference(robot, P)
        constraints["interference"] = float(np.mean(itf.any))
        metrics["interference"] = constraints["interference"]
    if robot.is_rigid_body:
        metrics["lock_stiffness"] = lock_stiffness(robot, P)
        if robot.parallelograms:
            sv = orientation_lock_singular_values(robot, P)
            metrics["lock_singular_value"] = float(sv[:, 2].min()) if sv.shape[1] >= 3 else 0.0
    values = {}
    for o in problem.objectives:
        if o == "volume":
            values[o] = metrics["area_m2" if robot.is_planar else "volume_m3"]
        elif o == "margin":
            values[o] = metrics["task_min_margin"]
        else:
            key = "lock_stiffness" if problem.lock_measure == "stiffness" else "lock_singular_value"
            values[o] = metrics[key]
    metrics["seconds"] = time.perf_counter() - t0
    return DesignEvaluation(
        values=values,
        constraints=constraints,
        metrics=metrics,
        exit_points=np.asarray(robot.exit_points, dtype=float),
        anchors=np.asarray(robot.anchors, dtype=float),
    )


def lock_stiffness(robot: Robot, positions) -> float:
    """Smallest effective rotational stiffness (N m/rad) over positions.

    At each position the tensions of the static equilibrium (gravity only, R = I) give the
    elastic stiffness K (7 x 7, :func:`cablekit.simulation.stiffness.stiffness_matrix`); the
    platform's rotation is resisted by ``K_eff = ((K^-1)_rr)^-1`` (translation and pulley
    free to follow, the drums held). Returns the smallest eigenvalue of ``K_eff`` over the
    positions; 0 where the equilibrium needs tensions outside the limits or K is singular
    (the orientation is not held there). A planar robot is held in its plane by its
    mechanism, not by the cables: K is taken on its coordinates (x, y, yaw in the x-y
    plane), and ``K_eff`` is the stiffness of the rotation about the plane's normal.

    Parameters
    ----------
    robot : Robot
        A design's robot, with cable stiffness.
    positions : array_like, shape (..., 3)
        Platform positions P (m).

    Returns
    -------
    float
        N m/rad.
    """

    P = np.asarray(positions, dtype=float).reshape(-1, 3)
    st = solve_tensions(robot, P)
    T = np.where(st.feasible[:, None], st.tensions, 0.0)
    K = stiffness_matrix(robot, P, tensions=np.maximum(T, 0.0))
    # Rows/columns x, y, z, three rotations, alpha: keep the robot's own coordinates (the
    # pulley only with a loop); ``rot`` are the rotations among them.
    if robot.is_planar:
        keep = [*robot.plane_axes, 3 + robot.plane_normal]
    else:
        keep = [0, 1, 2, 3, 4, 5]
    if robot.has_loop:
        keep.append(6)
    rot = [keep.index(k) for k in (3, 4, 5) if k in keep]
    K = K[:, keep][:, :, keep]
    K = 0.5 * (K + np.swapaxes(K, -1, -2))
    out = np.zeros(len(P))
    # A point with no feasible tensions, or a singular K, holds no orientation: 0 there.
    good = st.feasible & (np.linalg.cond(K) < 1e12)
    if np.any(good):
        C = np.linalg.inv(K[good])
        Keff = np.linalg.inv(C[:, rot][:, :, rot])
        Keff = 0.5 * (Keff + np.swapaxes(Keff, -1, -2))
        out[good] = np.linalg.eigvalsh(Keff)[:, 0]
    return float(max(out.min(), 0.0))
