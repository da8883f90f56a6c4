"""Workspace conditions: what is tested at each grid position, as plain arrays.

:func:`build_problem` turns a robot and the options of a condition into a
:class:`WorkspaceProblem`: a small, picklable bundle of arrays that the compiled kernels
(and Dask workers) evaluate on chunks of positions.

Conditions (design section 6):

- ``feasible``: wrench-feasible workspace (Eq. 34). The external wrench set is the platform's
  weight plus a box of pulley moments ``gamma`` and, optionally, a box (or a list of
  vertices) of added wrenches ``[f; m]`` in F0; tension limits; motor-torque limits through
  the transmission when the robot declares them.
- ``static``: gravity only (one wrench vertex).
- ``closure``: wrench closure: the columns of W positively span the wrench space. It is
  tested as a margin of the zonotope ``W [0, 1]^m`` at the origin: closure iff the largest
  delta with ``W tau = 0`` for some ``tau`` in ``[delta, 1 - delta]^m`` is > 0.

W does not depend on the pulley angle, so every condition is a set of positions.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from .. import budget as _budget
from ..budget import label
from ..errors import BudgetError, InputError, ShapeError
from ..kernels import reference as core
from ..kernels.reference import coordinate_extent
from ..kernels.tolerances import CLOSURE_TOLERANCE
from ..model.robot import Robot
from ..model.spec import MAX_MAGNITUDE
from ..statics import external_wrench
from ..transmission import refuse_motor_limits, torque_matrix
from .options import default_gamma

__all__ = [
    "MAX_COLUMN_SUBSETS",
    "CONDITIONS",
    "CLOSURE_TOLERANCE",
    "WorkspaceProblem",
    "build_problem",
    "torque_matrix",
    "reference_wrench_matrix",
]

CONDITIONS = ("feasible", "static", "closure")

MAX_COLUMN_SUBSETS = 1_000_000
"""The most column subsets of W (C(m, n - 1) for m cable branches and n wrench components)
that the hyperplane-shifting test enumerates at each point. Each subset is a facet test at
every point, so past it one point takes seconds and a grid days; such a robot is refused
before anything is made (40 branches against 6 components give 6.6e5 subsets, 64 give
7.6e6)."""


@dataclass(frozen=True, eq=False)
class WorkspaceProblem:
    """Arrays evaluated by the kernels (all float64 / int64, C-contiguous).

    Attributes
    ----------
    condition : str
    exit_points : ndarray (m, 3)
        a_i in F0 (m).
    anchors : ndarray (m, 3)
        R b_i in F0 axes (m), for the fixed orientation R.
    loop_term : ndarray (m,)
        e_i r_p, the pulley column of the Jacobian (m/rad).
    rows : ndarray (n,) of int
        Rows of the full 7-wrench kept by the static model.
    moment_rows : ndarray (n,) of bool
    lo, hi : ndarray (m,)
        Tension box (N); [0, 1] for ``closure``.
    required : ndarray (K, n)
        Required wrenches ``-w_e^(k)`` (vertices).
    is_box : bool
        ``required`` is an axis-aligned box: the kernels then use its centre and radius.
    box_center, box_radius : ndarray (n,)
    torque_matrix : ndarray (k, m)
        Motor torques ``Gamma = G tau`` (N m per N).
    torque_limit : ndarray (k,)
        inf where not limited.
    length : float
        Characteristic length of the capacity margin (m).
    combos : ndarray (C, n - 1) of int
        Column subsets for hyperplane shifting (empty for square W).
    exit_pulleys : tuple or None
        ``(radius (m,) (m), unit axis (m, 3), max_wrap (m,) (rad))`` of the swivel pulleys
        at the exits (docs/cable-models.md); None for straight branches.
    """

    condition: str
    exit_points: np.ndarray
    anchors: np.ndarray
    loop_term: np.ndarray
    rows: np.ndarray
    moment_rows: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    required: np.ndarray
    is_box: bool
    box_center: np.ndarray
    box_radius: np.ndarray
    torque_matrix: np.ndarray
    torque_limit: np.ndarray
    length: float
    combos: np.ndarray
    exit_pulleys: tuple | None = None

    @property
    def n_rows(self) -> int:
        return len(self.rows)

    @property
    def n_cables(self) -> int:
        return len(self.lo)

    @property
    def square(self) -> bool:
        return self.n_rows == self.n_cables

    @property
    def torque_limited(self) -> bool:
        return bool(np.any(np.isfinite(self.torque_limit)))

    @property
    def method(self) -> str:
        return "vertex" if self.square else "hyperplane-shifting"


def _interval(value, name: str) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.ndim == 0:
        a = np.array([float(a), float(a)])
    if a.shape != (2,):
        raise ShapeError(f"{name}: expected 2 numbers [min, max], got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite numbers, got {a.tolist()}")
    if a[0] > a[1]:
        raise InputError(f"{name}: expected min <= max, got [{a[0]:g}, {a[1]:g}]")
    return a


def _refuse_huge(a: np.ndarray, name: str) -> None:
    # A wrench of 1e308 N overflows the zonotope's widths (inf - inf): bounded as the robot
    # file bounds its numbers.
    big = np.abs(a).max(initial=0.0)
    if big > MAX_MAGNITUDE:
        raise InputError(
            f"{label(name)}: expected wrenches of at most {MAX_MAGNITUDE:g} (N, N m) in "
            f"magnitude, got {big:g}"
        )


def _wrench_vertices(wrench_box, wrench_vertices) -> np.ndarray:
    """Vertices (K, 6) of the added wrench set [f; m] (F0; N, N m)."""
    if wrench_box is not None and wrench_vertices is not None:
        raise InputError(
            f"{label('wrench_box')}: give {label('wrench_box')} or "
            f"{label('wrench_vertices')}, not both"
        )
    if wrench_vertices is not None:
        v = np.asarray(wrench_vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 6 or v.shape[0] < 1:
            raise ShapeError(
                f"wrench_vertices: expected shape (K, 6) (fx fy fz mx my mz), got {v.shape}"
            )
        if not np.all(np.isfinite(v)):
            raise InputError("wrench_vertices: expected finite numbers, got NaN or inf")
        _refuse_huge(v, "wrench_vertices")
        return v
    if wrench_box is None:
        return np.zeros((1, 6))
    b = np.asarray(wrench_box, dtype=float)
    if b.shape != (2, 6):
        raise ShapeError(
            f"wrench_box: expected shape (2, 6) ([lower, upper] of fx fy fz mx my mz), "
            f"got {b.shape}"
        )
    if not np.all(np.isfinite(b)):
        raise InputError("wrench_box: expected finite numbers, got NaN or inf")
    _refuse_huge(b, "wrench_box")
    if np.any(b[0] > b[1]):
        raise InputError(f"wrench_box: expected lower <= upper, got {b.tolist()}")
    wide = np.flatnonzero(b[1] > b[0])
    corners = np.array(list(itertools.product((0, 1), repeat=len(wide))), dtype=int)
    v = np.repeat(b[0][None], len(corners), axis=0)
    for c, j in enumerate(wide):
        v[:, j] = b[corners[:, c], j]
    return v


_COMPONENTS = ("fx", "fy", "fz", "mx", "my", "mz")


def _outside_model(robot: Robot, model: str | None) -> str:
    """Why a wrench component is not among the robot's rows, in words."""
    model = model or robot.static_model
    if robot.motion in ("point", "planar-point"):
        why = "a point mass takes no moment"
        if robot.motion == "planar-point":
            why += f" and no force out of its {robot.plane} plane"
        return why
    if robot.motion == "planar":
        return f"a planar robot in the {robot.plane} plane balances only the wrench in its plane"
    if model == "translational":
        return "the translational model holds the orientation: the cables balance forces only"
    return f"the {model} model of {robot.name} has no such row"


def check_components(robot: Robot, added, name: str, model: str | None = None) -> None:
    """Refuse added wrenches (K, 6) with a non-zero component outside the static model.

    The cables of a point mass balance no moment, those of a planar robot nothing out of
    its plane: dropping such a component would evaluate another wrench set than the one
    given, so it is an error naming ``name`` and the components.

    Parameters
    ----------
    robot : Robot
    added : array_like, shape (K, 6)
        Added wrenches [fx, fy, fz, mx, my, mz] in F0 (N, N m).
    name : str
        The argument's name in messages (``wrench_box``).
    model : {'full', 'translational'}, optional
        Static model; default the robot's.
    """
    rows = set(robot.wrench_rows(model))
    a = np.asarray(added, dtype=float).reshape(-1, 6)
    out = [j for j in range(6) if j not in rows and np.any(a[:, j] != 0)]
    if out:
        kept = ", ".join(_COMPONENTS[j] for j in range(6) if j in rows)
        raise InputError(
            f"{label(name)}: {', '.join(_COMPONENTS[j] for j in out)} is outside the static "
            f"model of {robot.name} ({_outside_model(robot, model)}); it balances {kept}: "
            "give 0 there"
        )


def _as_box(V: np.ndarray):
    lo, hi = V.min(axis=0), V.max(axis=0)
    wide = hi > lo
    n_wide = int(wide.sum())
    if len(V) != 2**n_wide or n_wide > 20:
        return False, lo, hi
    on_corner = np.all((V == lo) | (V == hi), axis=1)
    unique = len(np.unique(V, axis=0)) == len(V)
    return bool(on_corner.all() and unique), lo, hi


def build_problem(
    robot: Robot,
    *,
    condition: str = "feasible",
    model: str | None = None,
    gamma=None,
    wrench_box=None,
    wrench_vertices=None,
    rotation=None,
    pulley_load: str | None = None,
    characteristic_length: float = 1.0,
    torque_limits: bool = True,
    gravity: bool = True,
    budget: _budget.Budget | None = None,
) -> WorkspaceProblem:
    """The arrays of one workspace condition.

    Parameters
    ----------
    robot : Robot
    condition : {'feasible', 'static', 'closure'}
    model : {'full', 'translational'}, optional
        Static model; default the robot's.
    gamma : array_like, shape (2,), optional
        Interval of pulley moments [min, max] (N m); default
        :func:`~cablekit.workspace.options.default_gamma` ([-0.5, 0.5] for robots with a
        loop, the paper's load; 0 otherwise). Only with ``feasible`` (as the added
        wrenches): ``static`` balances the weight alone, ``closure`` the origin.
    wrench_box : array_like, shape (2, 6), optional
        Lower and upper bounds of an added wrench [fx, fy, fz, mx, my, mz] in F0.
    wrench_vertices : array_like, shape (K, 6), optional
        Vertices of an added wrench polytope (instead of a box).
    rotation : array_like, shape (3, 3), optional
        Fixed platform orientation (robots without an orientation lock).
    pulley_load : {'platform', 'environment'}, optional
    characteristic_length : float
        L (m) of the capacity margin's metric ``|f|^2 + (|m| / L)^2``.
    torque_limits : bool
        Apply the motor-torque limits the robot declares.
    gravity : bool
        Include the platform's weight (``feasible``; ``static`` is the weight itself and
        ``closure`` has none).
    budget : Budget, optional
        Limits of the work (:mod:`cablekit.budget`): the column subsets of W, C(m, n - 1)
        of them, and the memory they take are refused before they are made.

    Returns
    -------
    WorkspaceProblem

    Raises
    ------
    BudgetError
        Too many column subsets (many cables against many wrench components).
    """
    if condition not in CONDITIONS:
        raise InputError(f"condition: expected one of {list(CONDITIONS)}, got {condition!r}")
    if condition != "feasible":
        # The wrench set of 'static' is the weight, of 'closure' the origin: a load given
        # with them would be ignored, so it is refused.
        for name, value in (
            ("gamma", gamma),
            ("wrench_box", wrench_box),
            ("wrench_vertices", wrench_vertices),
        ):
            if value is not None:
                raise InputError(
                    f"{name}: applies to condition 'feasible' only, got condition {condition!r}"
                )
    if not gravity and condition == "static":
        raise InputError(
            "gravity: the static condition balances the weight; without gravity use "
            "condition 'feasible' (added wrenches) or 'closure'"
        )
    rows = np.asarray(robot.wrench_rows(model), dtype=np.int64)
    L = float(characteristic_length)
    if not np.isfinite(L) or L <= 0:
        raise InputError(f"characteristic_length: expected a positive length (m), got {L!r}")
    R = np.eye(3)
    if rotation is not None:
        R = np.asarray(rotation, dtype=float)
        if R.shape != (3, 3):
            raise ShapeError(f"rotation: expected shape (3, 3), got {R.shape}")
        if not np.all(np.isfinite(R)):
            raise InputError("rotation: expected finite numbers, got NaN or inf")
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0:
            raise InputError("rotation: expected a rotation matrix (orthonormal, det +1)")
        if robot.motion == "planar":
            k = robot.plane_normal
            if not np.allclose(R[:, k], np.eye(3)[k], atol=1e-9):
                raise InputError(
                    f"rotation: {robot.name} is planar ({robot.plane} plane) and turns about "
                    f"{'xyz'[k]} only, got a rotation that moves the {'xyz'[k]} axis"
                )
        elif robot.motion != "spatial" and not np.allclose(R, np.eye(3)):
            raise InputError(
                f"rotation: {robot.name} has a fixed orientation (motion {robot.motion!r})"
            )
    m = robot.n_cables
    if condition == "closure":
        lo, hi = np.zeros(m), np.ones(m)
        required = np.zeros((1, len(rows)))
    else:
        lo = np.ascontiguousarray(robot.tension_limits[:, 0], dtype=float)
        hi = np.ascontiguousarray(robot.tension_limits[:, 1], dtype=float)
        if condition == "static":
            g = np.zeros(1)
            added = np.zeros((1, 6))
        else:
            if gamma is None:
                g = np.array(default_gamma(robot))
            else:
                g = _interval(gamma, "gamma")
            if not robot.has_loop and np.any(g != 0):
                raise InputError(f"gamma: {robot.name} has no pulley, so gamma must be 0")
            g = np.unique(g)
            added = _wrench_vertices(wrench_box, wrench_vertices)
            check_components(
                robot, added, "wrench_box" if wrench_box is not None else "wrench_vertices", model
            )
        G, A = np.meshgrid(np.arange(len(g)), np.arange(len(added)), indexing="ij")
        # A weight that overflows (a platform of 1e308 kg) is not an error here: the kernels
        # give every pose the status non-finite.
        with np.errstate(over="ignore", invalid="ignore"):
            we = external_wrench(
                robot,
                R,
                gamma=g[G.ravel()],
                wrench=added[A.ravel()],
                pulley_load=pulley_load,
                model=model,
                gravity=gravity or condition == "static",
            )
            required = -np.unique(we, axis=0)
    is_box, blo, bhi = _as_box(required)
    moment_rows = rows >= 3
    n = len(rows)
    if n > m:
        raise InputError(
            f"{robot.name}: {m} cables cannot balance {n} wrench components "
            f"(model {model or robot.static_model!r}): the robot is under-constrained"
        )
    if n < m:
        # C(m, n - 1) subsets, each with its indices, its complement's and a mask of m while
        # they are made: 64 cables against 7 components are 75 million (about 48 GB), so
        # they are counted and refused before itertools makes them. Each is a facet test at
        # every point: past MAX_COLUMN_SUBSETS one point takes seconds, a grid hours.
        subsets = math.comb(m, n - 1)
        if subsets > MAX_COLUMN_SUBSETS:
            raise BudgetError(
                f"{robot.name}: {m} cable branches against {n} wrench components give "
                f"{_budget.format_count(subsets)} column subsets of the wrench matrix, each a "
                f"facet test at every point; the wrench-feasibility test takes at most "
                f"{_budget.format_count(MAX_COLUMN_SUBSETS)} (seconds per point): use fewer "
                "cables or a model with fewer components"
            )
        _budget.check(
            subsets,
            what="column subsets of the wrench matrix",
            given=f"{robot.name}'s {m} cable branches against {n} wrench components",
            bytes_each=9.0 * m + 8.0 * n + 64.0,
            budget=budget,
        )
    combos = (
        np.zeros((0, max(n - 1, 0)), dtype=np.int64)
        if n == m
        else np.array(list(itertools.combinations(range(m), n - 1)), dtype=np.int64)
    )
    lim = np.asarray(robot.motor_torque_limit, dtype=float) if torque_limits else None
    if condition == "feasible" and torque_limits:
        refuse_motor_limits(robot, "the wrench-feasible workspace")
    if condition != "feasible" or lim is None:
        lim = np.full(robot.n_motors, np.inf)

    def c(a, dtype=float):
        return np.ascontiguousarray(a, dtype=dtype)

    return WorkspaceProblem(
        condition=condition,
        exit_points=c(robot.exit_points),
        anchors=c(robot.anchors @ R.T),
        loop_term=c(robot.loop_sign * robot.pulley_radius),
        rows=c(rows, np.int64),
        moment_rows=c(moment_rows, np.bool_),
        lo=c(lo),
        hi=c(hi),
        required=c(required),
        is_box=is_box,
        box_center=c(0.5 * (blo + bhi)),
        box_radius=c(0.5 * (bhi - blo)),
        torque_matrix=c(torque_matrix(robot)),
        torque_limit=c(lim),
        length=L,
        combos=c(combos, np.int64),
        exit_pulleys=(
            (
                c(robot.exit_pulley_radius),
                c(robot.exit_pulley_axis),
                c(robot.exit_pulley_max_wrap),
            )
            if robot.has_exit_pulleys
            else None
        ),
    )


def reference_wrench_matrix(problem: WorkspaceProblem, positions) -> np.ndarray:
    """W for positions (N, 3) -> (N, n, m), by NumPy (the core's
    :func:`cablekit.kernels.reference.wrench_matrix`, over the exit pulleys where there are;
    zero force columns for degenerate branches).

    Parameters
    ----------
    problem : WorkspaceProblem
    positions : array_like, shape (N, 3)
        P in F0 (m).
    """
    p = np.asarray(positions, dtype=float)
    floor = core.coordinate_floor(p, coordinate_extent(problem.exit_points, problem.anchors))
    W, _, _ = core.wrench_matrix(
        p,
        None,
        problem.anchors,
        problem.exit_points,
        problem.loop_term,
        problem.rows,
        floor,
        problem.exit_pulleys,
    )
    return W
