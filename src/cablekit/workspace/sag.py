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
``exact`` by the fixed point's exact shift; neither checks motor torques.
``benchmarks/bench_cable_models.py`` measures how often the two disagree on a grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from itertools import product

import numpy as np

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

__all__ = ["SAG_SOLVES", "SagFeasibilityResult", "sag_feasibility"]

SAG_SOLVES = ("approximate", "exact")
"""The ``solve`` values of :func:`sag_feasibility`."""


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
        The least distance over the wrench set of the exit-end tensions to the limits
        (``exact``), or of the anchor-end tensions to the shifted limits (``approximate``)
        (N); -inf where not feasible.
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
    lo, hi = robot.tension_limits[:, 0], robot.tension_limits[:, 1]
    code = np.zeros(N, dtype=np.int8)
    margin = np.full(N, np.inf)
    if solve == "exact" and cm == "catenary":
        for k in range(len(V)):
            res = cable_statics(robot, p, rotation=R, wrench=V[k], cable_model=cm, method=method)
            # The exit tensions decide (module docstring): the fixed point bounds them.
            t = res.exit_tensions
            st = np.array([int(Status.from_label(s)) for s in res.status], dtype=np.int8)
            st[(st == Status.OUT_OF_BOUNDS) | (st == Status.INFEASIBLE)] = Status.TENSION_LIMITS
            worse = (code == Status.OK) & (st != Status.OK)
            code[worse] = st[worse]
            m_k = np.minimum(t - lo, hi - t).min(axis=-1)
            margin = np.minimum(margin, np.where(st == Status.OK, m_k, -np.inf))
    else:
        # The straight directions, or the catenaries' at the straight tensions.
        base = cable_statics(robot, p, rotation=R, cable_model="straight", method=method)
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
        rows = list(robot.wrench_rows())
        W = wrench_from_jacobian(
            jacobian_rows(u, lever_arms(R, robot.anchors), robot.loop_sign * robot.pulley_radius),
            rows,
        )
        we = external_wrench(robot, R, wrench=V)  # (K, n)
        K, n, m = len(V), len(rows), robot.n_cables
        # Each wrench of the set attainable within the limits: the minimum-norm QP finds
        # tensions in the box whenever some exist (the zonotope test, vertex by vertex).
        Wk = np.ascontiguousarray(np.broadcast_to(W[:, None], (N, K, n, m)).reshape(N * K, n, m))
        wk = np.ascontiguousarray(np.broadcast_to(we, (N, K, n)).reshape(N * K, n))
        per_pose = cm == "catenary"
        tau, st = solve_distribution(
            Wk,
            wk,
            np.repeat(lo_p, K, axis=0) if per_pose else lo,
            np.repeat(hi_p, K, axis=0) if per_pose else hi,
            "qp",
            np.zeros((0, m)),
            np.zeros(0),
            compiled=N * K >= NUMBA_MIN_BATCH,
        )
        st = st.reshape(N, K)
        tau = tau.reshape(N, K, m)
        st[st == Status.INFEASIBLE] = Status.TENSION_LIMITS
        code = np.where((st == Status.OK).all(axis=1), Status.OK, st.max(axis=1)).astype(np.int8)
        code[(st == Status.SINGULAR).any(axis=1)] = Status.SINGULAR
        code[(st == Status.NON_FINITE).any(axis=1)] = Status.NON_FINITE
        code[lost] = Status.NOT_CONVERGED
        margin = np.where(
            code == Status.OK,
            np.minimum(tau - lo_p[:, None], hi_p[:, None] - tau).min(axis=(1, 2)),
            -np.inf,
        )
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
