"""Calibration poses: the N wrench-feasible poses that best reveal the set-up errors.

The observability index is **D-optimality**: the log-determinant of the information matrix
of the scaled parameters (each parameter in units of its typical error,
:data:`cablekit.calibration.parameters.DEFAULT_SCALE`),

    M(S) = I + sum_{k in S} J_k^T J_k,

where J_k is the whitened, scaled Jacobian at candidate pose k of the rigid model
(:mod:`cablekit.calibration.model`) with measured positions and the IMU (``channels``
``position+imu``), or of the elastic model (:mod:`cablekit.calibration.elastic`) with the
IMU alone (``imu``), and I is the unit prior that the identification puts on unseen
combinations. Poses are chosen greedily (each step adds the candidate that raises log det M
most, a rank-r update per candidate); the greedy choice is within (1 - 1/e) of the optimum
for this submodular index. Candidates are the points of a grid inside the robot's workspace
bounds where the tensions balance gravity within their limits, with a margin
(:func:`cablekit.solve_tensions`), with the platform at its home orientation.

The chosen poses are joined, in nearest-neighbour order from the home pose, by rest-to-rest
quintic segments, and the joint-space profile (motor angles, tensions, limits) of that
trajectory is what ``cablekit calibrate plan`` writes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import budget as _budget
from ..errors import InputError
from ..kinematics import inverse_kinematics
from ..model.robot import Robot
from ..results import Result, jsonable, new_axes
from ..statics import solve_tensions
from ..trajectory import joint_space_profile
from ..trajectory.waypoints import waypoints_from_table
from .elastic import build_elastic_model
from .logs import RobotLog
from .model import Noise, build_model
from .parameters import default_scales, parameter_names

__all__ = ["CalibrationPlan", "plan_poses"]


@dataclass(frozen=True)
class CalibrationPlan(Result):
    """Chosen calibration poses (see the module docstring).

    Attributes
    ----------
    positions : ndarray (N, 3)
        In visiting order (m).
    logdet : float
        log det M of the chosen poses.
    random_logdet : float
        Mean log det M of ``N`` random feasible candidates.
    random_poses_to_match : int or None
        How many random candidates reach the planned log det (None: not even all of them).
    candidates : int
        Feasible candidates considered.
    profile : JointSpaceProfile
        The quintic trajectory through the poses, in joint space, with its limit checks.
    status : str
        ``ok``, or ``out-of-bounds`` when the trajectory breaks a limit.
    message : str
    channels : str
        The channels the index assumes (``position+imu`` or ``imu``).
    """

    positions: np.ndarray
    logdet: float
    random_logdet: float
    random_poses_to_match: int | None
    candidates: int
    profile: object = field(repr=False)
    status: str = "ok"
    message: str = ""
    channels: str = "position+imu"

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_dict(self) -> dict:
        """Poses, index values, the random comparison and the trajectory's verdict."""
        return jsonable(
            {
                "status": self.status,
                "ok": self.ok,
                "message": self.message,
                "index": "D-optimality: log det(I + sum J^T J), scaled parameters",
                "channels": self.channels,
                "poses": self.positions,
                "logdet": self.logdet,
                "random_logdet": self.random_logdet,
                "random_poses_to_match": self.random_poses_to_match,
                "candidates": self.candidates,
                "duration": float(self.profile.t[-1]),
                "limits_ok": bool(self.profile.feasible),
            }
        )

    def plot(self, ax=None):
        """The poses seen from above (x, y in m), in visiting order."""
        ax = new_axes(ax, feature="CalibrationPlan.plot")
        ax.plot(self.positions[:, 0], self.positions[:, 1], "o-")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(self.message, fontsize="small")
        return ax


MAX_SEGMENT_TIME = 1e6
"""The longest rest-to-rest segment of a plan (s): about 12 days, past any calibration run;
the times of longer ones lose the resolution of the trajectory's samples."""


def _candidates(robot: Robot, step: float) -> np.ndarray:
    b = robot.workspace_bounds if robot.workspace_bounds is not None else robot.frame_bounds
    if b is None:
        raise InputError(f"{robot.name}: no workspace or frame bounds for the candidate grid")
    # The candidate grid is counted before its axes are made (--step 1e-6 is 1e19 points).
    count = math.prod(max(1.0, (float(hi) - float(lo)) / step + 1.0) for lo, hi in np.asarray(b))
    _budget.check(
        count,
        what="candidate points",
        given=_budget.given(step=step),
        bytes_each=3 * 8 * 4.0,
        budget=None,
    )
    axes = [np.arange(lo + step / 2, hi, step) for lo, hi in np.asarray(b)]
    if robot.is_planar:
        axes[robot.plane_normal] = np.zeros(1)
    g = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return g


CHANNELS = ("position+imu", "imu")


def _information_rows(
    robot: Robot, P: np.ndarray, noise: Noise, channels: str = "position+imu"
) -> np.ndarray:
    """Whitened, scaled Jacobian rows per candidate, (K, r, n)."""
    ik = inverse_kinematics(robot, P)
    T = P.shape[0]
    if channels == "imu":
        log = RobotLog(
            t=np.arange(T, dtype=float),
            motor_angles=ik.motor_angles,
            imu_rotation=np.broadcast_to(robot.home_rotation, (T, 3, 3)).copy(),
            source="candidates",
        )
        # Start each equilibrium search just below the rigid pose (see ElasticModel).
        model = build_elastic_model(robot, log, noise, start=P - np.array([0.0, 0.0, 1e-3]))
        _, J = model.residuals(np.zeros(model.n_params), jacobian=True)
        return J.reshape(T, 3, -1) * default_scales(robot)
    ten = solve_tensions(robot, P, gamma=0.0).tensions
    log = RobotLog(
        t=np.arange(T, dtype=float),
        motor_angles=ik.motor_angles,
        imu_rotation=np.broadcast_to(robot.home_rotation, (T, 3, 3)).copy(),
        position=P,
        tensions=ten,
        source="candidates",
    )
    model = build_model(robot, log, noise)
    _, J = model.residuals(np.zeros(len(parameter_names(robot))), jacobian=True)
    r = model.S.shape[0]
    return J.reshape(T, r, -1) * default_scales(robot)


def _logdet(J: np.ndarray, idx) -> float:
    n = J.shape[-1]
    M = np.eye(n) + np.einsum("krn,krm->nm", J[idx], J[idx])
    return float(np.linalg.slogdet(M)[1])


def plan_poses(
    robot: Robot,
    n: int,
    *,
    step: float = 0.2,
    segment_time: float = 5.0,
    margin: float = 2.0,
    noise: Noise | None = None,
    channels: str = "position+imu",
    seed: int = 0,
) -> CalibrationPlan:
    """Choose ``n`` calibration poses by greedy D-optimality (see the module docstring).

    Parameters
    ----------
    robot : Robot
    n : int
        Number of poses.
    step : float
        Candidate grid step (m).
    segment_time : float
        Duration of each rest-to-rest quintic segment (s).
    margin : float
        Tension margin of a candidate (N): every tension at least this far inside its
        limits, so that the segments between poses keep the limits too.
    noise : Noise, optional
        Sensor noise of the weights.
    channels : {'position+imu', 'imu'}
        What the log will record beside the motor angles: the index uses the rigid model
        with positions and the IMU, or the elastic model with the IMU alone.
    seed : int
        For the random selection it is compared with.

    Returns
    -------
    CalibrationPlan
    """
    robot.require("a calibration plan (a joint-space trajectory)", "drum_radius")
    noise = Noise() if noise is None else noise
    n = int(n)
    if n < 1:
        raise InputError(f"--poses: expected a positive number of poses, got {n}")
    step = _budget.positive(step, "step", "m", what="a positive grid step")
    if channels not in CHANNELS:
        raise InputError(f"channels: expected position+imu or imu, got {channels!r}")
    segment_time = _budget.positive(segment_time, "segment_time", "s", what="a positive duration")
    if segment_time > MAX_SEGMENT_TIME:
        raise InputError(
            f"{_budget.label('segment_time')}: expected at most {MAX_SEGMENT_TIME:g} s per "
            f"segment, got "
            f"{segment_time:g}"
        )
    P = _candidates(robot, float(step))
    if not (np.isfinite(margin) and margin >= 0):
        raise InputError(f"margin: expected a non-negative tension (N), got {margin!r}")
    tight = robot.tension_limits + np.array([margin, -margin])
    if np.any(tight[:, 0] >= tight[:, 1]):
        raise InputError(f"margin: {margin} N leaves no tension range inside the limits")
    ten = solve_tensions(robot.replace(tension_limits=tight), P, gamma=0.0)
    P = P[np.asarray(ten.feasible, dtype=bool)]
    if P.shape[0] < n:
        raise InputError(
            f"--poses: {n} poses asked, but the grid of step {step} m has only {P.shape[0]} "
            "wrench-feasible candidates; use a finer step"
        )
    J = _information_rows(robot, P, noise, channels)
    nparam = J.shape[-1]
    Minv = np.eye(nparam)
    chosen: list[int] = []
    for _ in range(n):
        # log det(M + J_k^T J_k) - log det M = log det(I_r + J_k M^-1 J_k^T)
        S = np.einsum("krn,nm,ksm->krs", J, Minv, J)
        gain = np.linalg.slogdet(np.eye(S.shape[-1]) + S)[1]
        gain[chosen] = -np.inf
        k = int(np.argmax(gain))
        chosen.append(k)
        Jk = J[k]
        # Woodbury update of M^-1
        W = np.linalg.inv(np.eye(Jk.shape[0]) + Jk @ Minv @ Jk.T)
        Minv = Minv - Minv @ Jk.T @ W @ Jk @ Minv
    best = _logdet(J, chosen)
    rng = np.random.default_rng(seed)
    rand = float(np.mean([_logdet(J, rng.choice(P.shape[0], n, replace=False)) for _ in range(10)]))
    order = rng.permutation(P.shape[0])
    match = None
    for m in sorted({int(v) for v in np.unique(np.geomspace(n, P.shape[0], 24).astype(int))}):
        if _logdet(J, order[:m]) >= best:
            match = m
            break
    # Visit in nearest-neighbour order from the home position.
    left = list(chosen)
    path, here = [], robot.home_position
    while left:
        j = min(left, key=lambda i: float(np.linalg.norm(P[i] - here)))
        path.append(j)
        left.remove(j)
        here = P[j]
    pts = np.vstack([robot.home_position, P[path]])
    cols = {"t": segment_time * np.arange(len(pts))}
    cols.update({c: pts[:, i] for i, c in enumerate("xyz")})
    traj = waypoints_from_table(cols, source="plan", robot=robot)
    prof = joint_space_profile(robot, traj, rate=20.0)
    status = "ok" if prof.feasible else "out-of-bounds"
    msg = (
        f"{n} poses of {P.shape[0]} candidates: log det {best:.4g} (random {rand:.4g}; "
        + (f"{match} random poses match it" if match else "all candidates do not match it")
        + f"); {'limits kept' if prof.feasible else 'limits broken'} along "
        f"{float(prof.t[-1]):.4g} s"
    )
    return CalibrationPlan(
        positions=P[path],
        logdet=best,
        random_logdet=rand,
        random_poses_to_match=match,
        candidates=int(P.shape[0]),
        profile=prof,
        status=status,
        message=msg,
        channels=channels,
    )
