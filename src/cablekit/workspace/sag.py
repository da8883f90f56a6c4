"""The wrench-feasible test with sagging cables (docs/cable-models.md), at given positions.

With catenary cables the force directions at the anchors depend on the tensions, so the
available wrench set is no longer the zonotope ``W [lo, hi]`` of one wrench matrix. Two
tests:

- ``approximate`` (the default): the catenaries' anchor directions at the straight-cable
  tensions (the robot's tension distribution under gravity alone), then the test of the
  straight model with that wrench matrix: every wrench of the set attainable with
  tensions within the limits (the minimum-norm QP per wrench, which finds such tensions
  whenever they exist: the zonotope ``W [lo, hi]`` contains the wrench). One catenary solve
  per cable and pose.
- ``exact``: for every wrench of the set, the catenary statics of
  :func:`cablekit.cable_statics` at its fixed point (directions consistent with the
  tensions that balance that wrench): feasible when every wrench is balanced with the
  anchor tensions within their limits.

Both bound the exit-end tensions (at the winches, where the limits are stated):
``approximate`` bounds the anchor-end tensions by the limits shifted by ``w z`` (the exit
tension is the anchor's minus the weight of the height difference, to first order),
``exact`` by the fixed point's exact shift (over exit pulleys ``approximate`` takes ``z``
from the exit point, which the tangent point lies within a wheel's radius of); neither
checks motor torques.
``benchmarks/bench_cable_models.py`` measures how often the two disagree on a grid.

The tension margin of a feasible position is the straight test's: the largest ``delta``
such that tensions in ``[lo + delta, hi - delta]`` balance every wrench of the set, the
least over the vertices of the largest-margin distribution (``max-margin``): an LP per
vertex with the approximate test's wrench matrix and shifted limits, or the fixed point of
that distribution and its exit tensions (``exact``). Where a position is not feasible it is
-inf (how far it is from feasible is not computed). The capacity margins and the condition
number have no counterpart: the available wrench set is no longer the zonotope of one
wrench matrix, and W changes with the tensions (:data:`NOT_UNDER_SAG`).

:func:`sag_feasibility` tests given positions; :func:`evaluate_sag_job` is the same test
on the chunks of a grid or a list of positions, for
:func:`cablekit.workspace.evaluate_workspace` and :func:`~cablekit.workspace.evaluate_points`
with ``cable_model='catenary'`` (:func:`sag_job` builds it from their options).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import product

import numpy as np

from ..budget import label
from ..errors import InputError
from ..kernels.reference import jacobian_rows, lever_arms, wrench_from_jacobian
from ..kernels.status import Status
from ..kernels.status import labels as status_labels
from ..kinematics import check_position, pose_rotation
from ..model.robot import Robot
from ..results import Result, jsonable, new_axes
from ..sag import (
    cable_geometry,
    cable_model_of,
    cable_statics,
    sag_inverse_kinematics,
    solve_distribution,
)
from ..statics import NUMBA_MIN_BATCH, external_wrench
from .conditions import _interval, _wrench_vertices
from .options import SAG_SOLVES, default_gamma

__all__ = [
    "NOT_UNDER_SAG",
    "SAG_SOLVES",
    "SagFeasibilityResult",
    "SagJob",
    "evaluate_sag_job",
    "sag_feasibility",
    "sag_job",
    "sag_test",
]


@dataclass(frozen=True)
class SagFeasibilityResult(Result):
    """Wrench feasibility of positions with a cable model (batch ``(N,)``).

    Attributes
    ----------
    positions : ndarray (N, 3)
        m.
    feasible : ndarray (N,) of bool
        ``status == 'ok'``.
    status : ndarray (N,) of str
        ``ok``, ``tension-limits`` (some wrench of the set is not balanced within the
        limits), ``singular``, ``not-converged`` (``exact``: a fixed point did not converge),
        ``non-finite``.
    tension_margin : ndarray (N,)
        The largest ``delta`` with tensions in ``[lo + delta, hi - delta]`` for every wrench
        of the set (N): the exit tensions of the largest-margin fixed point (``exact``), or
        the anchor tensions within the shifted limits (``approximate``), module docstring;
        -inf where not feasible.
    cable_model, solve : str
    message : str
    """

    positions: np.ndarray
    feasible: np.ndarray
    status: np.ndarray
    tension_margin: np.ndarray
    cable_model: str
    solve: str
    message: str = field(default="")

    @property
    def ok(self) -> np.ndarray:
        """``status == 'ok'`` per position, shape (N,)."""
        return self.feasible

    def to_dict(self) -> dict:
        """``positions`` (m), ``feasible``, ``ok``, ``status``, ``tension_margin`` (N),
        ``cable_model``, ``solve``, ``message``."""
        return jsonable(
            {
                "positions": self.positions,
                "feasible": self.feasible,
                "ok": self.ok,
                "status": self.status,
                "tension_margin": self.tension_margin,
                "cable_model": self.cable_model,
                "solve": self.solve,
                "message": self.message,
            }
        )

    def plot(self, ax=None):
        """The positions seen from above, feasible ones filled.

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="SagFeasibilityResult.plot")
        p = self.positions
        ax.scatter(
            p[~self.feasible, 0],
            p[~self.feasible, 1],
            s=8,
            facecolors="none",
            edgecolors="C3",
            label="infeasible",
        )
        ax.scatter(p[self.feasible, 0], p[self.feasible, 1], s=8, color="C0", label="feasible")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal")
        ax.legend(fontsize="small")
        ax.set_title(f"{self.cable_model} cables ({self.solve}): {self.message}")
        return ax


def _vertices(wrench_box) -> np.ndarray:
    """The vertices (K, 6) of a box of added wrenches ``[-h, h]`` (zero half-widths
    collapse); ``[[0] * 6]`` when None."""
    if wrench_box is None:
        return np.zeros((1, 6))
    h = np.asarray(wrench_box, dtype=float)
    if h.shape != (6,) or not np.all(np.isfinite(h)) or np.any(h < 0):
        raise InputError(
            f"wrench_box: expected 6 half-widths >= 0 (N, N m), got {np.asarray(wrench_box)}"
        )
    axes = [(-v, v) if v > 0 else (0.0,) for v in h]
    return np.array(list(product(*axes)), dtype=float)


def sag_feasibility(
    robot: Robot,
    positions,
    *,
    rotation=None,
    rpy=None,
    wrench_box=None,
    cable_model: str | None = None,
    solve: str = "approximate",
    method: str = "auto",
) -> SagFeasibilityResult:
    """Wrench-feasible test of positions with straight, elastic or catenary cables.

    Parameters
    ----------
    robot : Robot
    positions : array_like, shape (N, 3)
        P in F0 (m).
    rotation : array_like, shape (3, 3), optional
        One platform orientation for every position.
    rpy : array_like, shape (3,), optional
        Roll, pitch, yaw (rad), instead of ``rotation``.
    wrench_box : array_like, shape (6,), optional
        Half-widths of a box of added wrenches about P in F0 (N, N m) besides gravity;
        default none (the static workspace).
    cable_model : {'straight', 'elastic', 'catenary'}, optional
        Default: the robot's. ``straight`` and ``elastic`` have the straight directions.
    solve : {'approximate', 'exact'}
        Module docstring.
    method : str
        The tension distribution of the straight tensions (``approximate``) and of the
        fixed points (``exact``).

    Returns
    -------
    SagFeasibilityResult
    """
    cm = cable_model_of(robot, cable_model)
    if solve not in SAG_SOLVES:
        raise InputError(f"solve: expected one of {list(SAG_SOLVES)}, got {solve!r}")
    p = check_position(robot, np.atleast_2d(np.asarray(positions, dtype=float)))
    if p.ndim != 2:
        raise InputError(f"positions: expected shape (N, 3), got {p.shape}")
    R = pose_rotation(robot, rotation, rpy)
    if R is not None and R.shape != (3, 3):
        raise InputError(f"rotation: expected one orientation (3, 3), got {R.shape}")
    N = len(p)
    V = _vertices(wrench_box)
    code, margin = sag_test(robot, p, R, np.zeros(len(V)), V, cm, solve, method=method)
    ok = code == Status.OK
    return SagFeasibilityResult(
        positions=p,
        feasible=ok,
        status=status_labels(code),
        tension_margin=margin,
        cable_model=cm,
        solve=solve,
        message=f"{int(ok.sum())} of {N} positions feasible ({cm} cables, {solve})",
    )


def sag_test(
    robot: Robot,
    p,
    R,
    gammas,
    added,
    cable_model: str,
    solve: str,
    *,
    method: str = "auto",
    model: str | None = None,
    pulley_load: str | None = None,
    backend: str = "auto",
):
    """The test of :func:`sag_feasibility` for a wrench set of K vertices, at checked input.

    Parameters
    ----------
    robot : Robot
    p : ndarray, shape (N, 3)
        Positions (m), checked.
    R : ndarray, shape (3, 3), or None
        The orientation of every position (None: the robot's home orientation).
    gammas : ndarray, shape (K,)
        The pulley moment of each vertex (N m).
    added : ndarray, shape (K, 6)
        The added wrench of each vertex, about P in F0 (N, N m), besides the weight.
    cable_model : str
        Checked (:func:`cablekit.sag.cable_model_of`).
    solve : {'approximate', 'exact'}
    method : str
        The tension distribution (:func:`sag_feasibility`).
    model : {'full', 'translational'} or None
        Static model; None: the robot's.
    pulley_load : {'platform', 'environment'} or None
        How the pulley's load acts; None: the robot's.
    backend : {'auto', 'numba', 'numpy'}
        The tension and catenary solves: compiled, the NumPy reference, or compiled for
        batches of :data:`cablekit.statics.NUMBA_MIN_BATCH` solves or more.

    Returns
    -------
    code : ndarray, shape (N,) of int8
        :class:`~cablekit.kernels.status.Status` codes (0 feasible).
    margin : ndarray, shape (N,)
        The tension margin (N), -inf where not feasible (:class:`SagFeasibilityResult`).
    """
    cm = cable_model
    N = len(p)
    K = len(added)
    lo, hi = robot.tension_limits[:, 0], robot.tension_limits[:, 1]
    code = np.zeros(N, dtype=np.int8)
    margin = np.full(N, np.inf)
    if solve == "exact" and cm == "catenary":
        for k in range(K):
            res = cable_statics(
                robot,
                p,
                rotation=R,
                gamma=gammas[k],
                wrench=added[k],
                cable_model=cm,
                method=method,
                model=model,
                pulley_load=pulley_load,
                backend=backend,
            )
            # The exit tensions decide (module docstring): the fixed point bounds them.
            t = res.exit_tensions
            st = np.array([int(Status.from_label(s)) for s in res.status], dtype=np.int8)
            st[(st == Status.OUT_OF_BOUNDS) | (st == Status.INFEASIBLE)] = Status.TENSION_LIMITS
            worse = (code == Status.OK) & (st != Status.OK)
            code[worse] = st[worse]
        # The tension margin of the feasible positions: the fixed point of the
        # largest-margin distribution per wrench, its exit tensions' least distance to the
        # limits (the straight test's margin, with the directions of that equilibrium).
        ok = np.flatnonzero(code == Status.OK)
        margin = np.full(N, -np.inf)
        if ok.size:
            margin[ok] = np.inf
        for k in range(K if ok.size else 0):
            res = cable_statics(
                robot,
                p[ok],
                rotation=R,
                gamma=gammas[k],
                wrench=added[k],
                cable_model=cm,
                method="max-margin",
                model=model,
                pulley_load=pulley_load,
                backend=backend,
            )
            t = res.exit_tensions
            m_k = np.minimum(t - lo, hi - t).min(axis=-1)
            margin[ok] = np.minimum(margin[ok], np.where(res.status == "ok", m_k, -np.inf))
        return code, margin
    # The straight directions, or the catenaries' at the straight tensions.
    base = cable_statics(
        robot, p, rotation=R, cable_model="straight", method=method, model=model,
        pulley_load=pulley_load, backend=backend,
    )  # fmt: skip

    def compiled(n):
        return backend == "numba" or (backend == "auto" and n >= NUMBA_MIN_BATCH)

    if cm == "catenary":
        T = np.where(base.tensions > 0, base.tensions, lo[None, :] + 1.0)
        dirs = sag_inverse_kinematics(robot, p, tensions=T, rotation=R, cable_model=cm)
        u = np.asarray(dirs.anchor_directions)
        lost = dirs.status != "ok"
        # The anchor limits that keep the exit tensions within the limits, to first
        # order: the exit tension is the anchor's minus w z (z: the anchor's height
        # above the exit).
        _, z, _, _ = cable_geometry(robot, p, R)
        wz = robot.linear_density * float(np.linalg.norm(robot.gravity)) * z
        lo_p, hi_p = lo[None, :] + wz, hi[None, :] + wz  # (N, m)
    else:
        u = np.asarray(base.anchor_directions)
        lost = np.zeros(N, dtype=bool)
        lo_p, hi_p = np.broadcast_to(lo, (N, len(lo))), np.broadcast_to(hi, (N, len(hi)))
    rows = list(robot.wrench_rows(model))
    W = wrench_from_jacobian(
        jacobian_rows(u, lever_arms(R, robot.anchors), robot.loop_sign * robot.pulley_radius),
        rows,
    )
    we = external_wrench(
        robot, R, gamma=gammas, wrench=added, pulley_load=pulley_load, model=model
    )  # (K, n)
    n, m = len(rows), robot.n_cables
    # Each wrench of the set attainable within the limits: the minimum-norm QP finds
    # tensions in the box whenever some exist (the zonotope test, vertex by vertex).
    Wk = np.ascontiguousarray(np.broadcast_to(W[:, None], (N, K, n, m)).reshape(N * K, n, m))
    wk = np.ascontiguousarray(np.broadcast_to(we, (N, K, n)).reshape(N * K, n))
    per_pose = cm == "catenary"
    lo_k = np.repeat(lo_p, K, axis=0) if per_pose else lo
    hi_k = np.repeat(hi_p, K, axis=0) if per_pose else hi
    none = (np.zeros((0, m)), np.zeros(0))
    _, st = solve_distribution(Wk, wk, lo_k, hi_k, "qp", *none, compiled=compiled(N * K))
    st = st.reshape(N, K)
    st[st == Status.INFEASIBLE] = Status.TENSION_LIMITS
    code = np.where((st == Status.OK).all(axis=1), Status.OK, st.max(axis=1)).astype(np.int8)
    code[(st == Status.SINGULAR).any(axis=1)] = Status.SINGULAR
    code[(st == Status.NON_FINITE).any(axis=1)] = Status.NON_FINITE
    code[lost] = Status.NOT_CONVERGED
    # The tension margin of the feasible positions, as the straight test defines it: the
    # largest delta with tensions in [lo + delta, hi - delta] for every wrench of the set,
    # the least over the vertices of the largest-margin distribution's (an LP per vertex).
    margin = np.full(N, -np.inf)
    ok = code == Status.OK
    if ok.any():
        sel = np.repeat(ok, K)
        lo_s = lo_k[sel] if per_pose else lo
        hi_s = hi_k[sel] if per_pose else hi
        tau, _ = solve_distribution(
            np.ascontiguousarray(Wk[sel]),
            np.ascontiguousarray(wk[sel]),
            lo_s,
            hi_s,
            "max-margin",
            *none,
            compiled=compiled(int(sel.sum())),
        )
        d = np.minimum(tau - lo_s, hi_s - tau).min(axis=-1)
        margin[ok] = d.reshape(-1, K).min(axis=-1)
    return code, margin


@dataclass(frozen=True, eq=False)
class SagJob:
    """The test with catenary cables on the chunks of a grid or a list of positions
    (picklable: it travels to Dask workers with its :class:`~cablekit.workspace.ChunkJob`).

    Attributes
    ----------
    robot : Robot
    solve : {'approximate', 'exact'}
    gammas : ndarray, shape (K,)
        Pulley moment of each vertex of the wrench set (N m).
    added : ndarray, shape (K, 6)
        Added wrench of each vertex, about P in F0 (N, N m), besides the weight.
    rotations : tuple of ndarray (3, 3), or None
        A position is inside when it is inside for every orientation (None: home).
    model : {'full', 'translational'} or None
    pulley_load : {'platform', 'environment'} or None
    cable_model : str
        ``catenary``.
    """

    robot: Robot
    solve: str
    gammas: np.ndarray
    added: np.ndarray
    rotations: tuple | None = None
    model: str | None = None
    pulley_load: str | None = None
    cable_model: str = "catenary"

    @property
    def method(self) -> str:
        """The result's ``method``: ``catenary-approximate`` or ``catenary-exact``."""
        return f"{self.cable_model}-{self.solve}"


BLOCK_SOLVES = 1 << 15
"""Tension solves (positions times wrench vertices) per block of :func:`evaluate_sag_job`."""

NOT_UNDER_SAG = ("margin", "force_margin", "moment_margin", "condition_number")
"""Per-point fields of the straight test that catenary cables do not define: the available
wrench set is no longer the zonotope of one wrench matrix (its capacity margins), and W
changes with the tensions (its condition number)."""


def sag_job(robot: Robot, wrenches, options, rotations=None) -> SagJob:
    """The :class:`SagJob` of a workspace evaluation with catenary cables.

    Parameters
    ----------
    robot : Robot
    wrenches : WrenchSet
        Checked by :func:`cablekit.workspace.conditions.build_problem` first.
    options : WorkspaceOptions
        With ``cable_model`` resolved to ``catenary``.
    rotations : list of ndarray (3, 3), optional

    Raises
    ------
    InputError
        An option the test with sag does not have (the condition ``closure``, a condition
        number, the interference check, no gravity), naming it.
    """

    o = options
    # Name where the catenary came from: the robot file's model or the call's option.
    if robot.cable_model == "catenary":
        cm = "the robot file's statics.cable_model 'catenary'"
    else:
        cm = f"{label('cable_model')} 'catenary'"
    if o.condition == "closure":
        raise InputError(
            f"condition: 'closure' (the unit tension box) is not defined for sagging cables "
            f"({cm}); use 'feasible' or 'static', or the cable model 'straight'"
        )
    if o.condition_number:
        raise InputError(
            "condition_number: the condition number of W is not defined for sagging cables "
            f"({cm}: W changes with the tensions)"
        )
    if o.interference:
        raise InputError(
            f"{label('check_interference')}: tests straight cable segments, not sagging ones "
            f"({cm}); use the cable model 'straight'"
        )
    if not wrenches.gravity:
        raise InputError(
            f"{label('gravity')}: sagging cables ({cm}) hang under gravity: the platform's "
            "weight stays in the wrench set"
        )
    if o.condition == "static":
        g, added = np.zeros(1), np.zeros((1, 6))
    else:
        g = np.unique(
            np.array(default_gamma(robot))
            if wrenches.gamma is None
            else _interval(wrenches.gamma, "gamma")
        )
        added = _wrench_vertices(wrenches.box, wrenches.vertices)
    G, A = np.meshgrid(np.arange(len(g)), np.arange(len(added)), indexing="ij")
    return SagJob(
        robot=robot,
        solve=o.sag_solve or "approximate",
        gammas=g[G.ravel()],
        added=added[A.ravel()],
        rotations=None if rotations is None else tuple(rotations),
        model=o.model,
        pulley_load=wrenches.pulley_load,
    )


def evaluate_sag_job(job: SagJob, positions) -> dict:
    """The test with sag at positions: ``reason`` (N,) int8 (0 inside, the first failing
    orientation's status), ``mask`` and ``tension_margin`` (N,) (the least over the
    orientations, -inf outside).

    Parameters
    ----------
    job : SagJob
    positions : array_like, shape (N, 3)
        P in F0 (m), checked by the caller.
    """
    P = np.asarray(positions, dtype=float)
    N = len(P)
    reason = np.zeros(N, dtype=np.int8)
    margin = np.full(N, np.inf)
    # Blocks of positions, so that the (pose, vertex) arrays of one solve stay within
    # BLOCK_SOLVES whatever the chunk's size (a grid chunk holds half a million points).
    block = max(1, BLOCK_SOLVES // len(job.gammas))
    for first, R in enumerate(job.rotations or (None,)):
        Rf = None if R is None else np.asarray(R, dtype=float)
        for a in range(0, N, block):
            sl = slice(a, min(N, a + block))
            code, m = sag_test(
                job.robot,
                P[sl],
                Rf,
                job.gammas,
                job.added,
                job.cable_model,
                job.solve,
                model=job.model,
                pulley_load=job.pulley_load,
                # Compiled whatever the block's size (a grid's last chunk may be small).
                backend="numba",
            )
            if first == 0:
                reason[sl] = code
            else:
                reason[sl] = np.where((reason[sl] == 0) & (code != 0), code, reason[sl])
            margin[sl] = np.minimum(margin[sl], m)
    return {"reason": reason, "mask": reason == 0, "tension_margin": margin}
