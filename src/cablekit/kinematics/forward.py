"""Forward kinematics with straight cables: poses from motor angles by batched
Levenberg-Marquardt on the paid-out lengths, with a continuation and a grid of starts for the
poses where the first solve stalls; elastic and catenary cables are handed to
:func:`cablekit.sag_forward_kinematics`. Conventions: :mod:`cablekit.kinematics`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..budget import label
from ..errors import InputError, ShapeError
from ..kernels.status import Status
from ..model.robot import ANGLE_ABOUT, Robot
from ..results import Result, batch_records, jsonable, new_axes
from ..spatial import planar_angle, require_finite, rpy_from_rotation
from .branches import (
    _routed,
    _unit,
    branch_lengths,
    branch_vectors,
    paid_out_from_motor_angles,
    paid_out_lengths,
)
from .jacobians import coordinate_jacobian, coordinates_from_pose, jacobian, pose_from_coordinates

__all__ = [
    "ForwardKinematicsResult",
    "forward_kinematics",
]


@dataclass(frozen=True)
class ForwardKinematicsResult(Result):
    """Forward kinematics of a batch (batch shape ``...``).

    Follows the result protocol of :mod:`cablekit.results`; ``ok`` is ``success``.

    Attributes
    ----------
    coordinates : ndarray (..., n_q)
        q in the order of ``robot.coordinates``.
    position : ndarray (..., 3)
        P (m).
    alpha : ndarray (...)
        Pulley angle (rad).
    rotation : ndarray (..., 3, 3)
    rpy : ndarray (..., 3)
        Roll, pitch, yaw (rad).
    success : ndarray (...) of bool
        Converged with a residual within ``residual_tolerance``: ``status == 'ok'``.
    status : ndarray (...) of str
        ``ok``, ``inconsistent`` (a least-squares solution whose residual is too large:
        motor angles the transmission and geometry cannot produce together) or
        ``not-converged`` (the iteration limit); see :class:`cablekit.kernels.status.Status`.
    iterations : ndarray (...) of int
    residual : ndarray (...)
        Largest |rho(q) - rho_target| (m).
    """

    coordinates: np.ndarray
    position: np.ndarray
    alpha: np.ndarray
    rotation: np.ndarray
    rpy: np.ndarray
    success: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """Per solve: converged within the residual tolerance, shape (...)."""
        return self.success

    @property
    def message(self) -> str:
        n = self.success.size
        ok = int(np.count_nonzero(self.success))
        worst = float(np.max(self.residual)) if n else 0.0
        return f"{ok} of {n} solves converged; worst residual {worst:.3g} m"

    def _data(self) -> dict:
        return {
            "position": self.position,
            "alpha": self.alpha,
            "rpy": self.rpy,
            "rotation": self.rotation,
            "coordinates": self.coordinates,
            "success": self.success,
            "ok": self.success,
            "status": self.status,
            "residual": self.residual,
            "iterations": self.iterations,
            "message": self.message,
        }

    def to_dict(self) -> dict:
        """Batched arrays as nested lists: ``position`` (m), ``alpha``, ``rpy`` (rad),
        ``rotation`` (the matrix R, row by row), ``coordinates``, ``success``, ``ok``,
        ``status``, ``residual`` (m), ``iterations``, ``message``."""
        return jsonable(self._data())

    def records(self) -> list[dict]:
        """One JSON-ready dict per solve (C order), the keys of :meth:`to_dict`."""
        return batch_records(self._data(), self.success.shape)

    def plot(self, ax=None):
        """Positions found in the x-y plane (m), converged ones in blue, others in red.

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="ForwardKinematicsResult.plot")
        p = self.position.reshape(-1, 3)
        ok = self.success.reshape(-1)
        ax.plot(p[ok, 0], p[ok, 1], "o", color="C0", label="converged")
        if not ok.all():
            ax.plot(p[~ok, 0], p[~ok, 1], "x", color="C3", label="not converged")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(self.message)
        ax.legend(fontsize="small")
        return ax


def _start_coordinates(robot: Robot, rho, initial_guess, batch) -> np.ndarray:
    """Starting coordinates (N, nq) of a forward-kinematics solve: the closed-form guess of
    :func:`_initial_guess` from the flat paid-out lengths ``rho`` (N, m), or the caller's
    ``initial_guess`` broadcast to ``batch`` and checked (the error names it)."""
    if initial_guess is None:
        return _initial_guess(robot, rho)
    nq = len(robot.coordinates)
    guess = np.asarray(initial_guess, dtype=float)
    try:
        q = np.broadcast_to(guess, batch + (nq,))
    except ValueError:
        raise ShapeError(
            f"initial_guess: expected shape {batch + (nq,)} (coordinates "
            f"{', '.join(robot.coordinates)}) or one that broadcasts to it, "
            f"got {guess.shape}"
        ) from None
    return require_finite(q.reshape(-1, nq).copy(), "initial_guess")


def _initial_guess(robot: Robot, rho_target):
    q_home = coordinates_from_pose(
        robot,
        robot.home_position,
        robot.home_alpha,
        robot.home_rotation if robot.motion in ("spatial", "planar") else None,
    )
    Jh = coordinate_jacobian(robot, q_home)
    # One Gauss-Newton step from home: exact for pure translations to first order and
    # typically within a few mm of the solution across the CDSMG workspace.
    step = np.linalg.lstsq(
        Jh, (rho_target - robot.home_paid_out).reshape(-1, robot.n_cables).T, rcond=None
    )[0].T
    return q_home + step.reshape(rho_target.shape[:-1] + (len(robot.coordinates),))


_CONTINUATION_STEPS = 8
"""Steps of the continuation retry of :func:`forward_kinematics`."""


def _start_grid(robot: Robot):
    """Coarse grid of start poses for forward kinematics: (q, position, rotation, alpha).

    5 points per position axis over the workspace bounds (or +-1 m around home), 3 per
    rotation angle over +-0.3 rad; alpha at 0 (it is taken from the first guess).
    """
    b = robot.workspace_bounds
    if b is None:
        b = np.stack([robot.home_position - 1.0, robot.home_position + 1.0], axis=-1)
    axes = []
    for c in robot.coordinates:
        if c in "xyz":
            lo, hi = b["xyz".index(c)]
            axes.append(np.linspace(lo, hi, 5) if hi > lo else np.array([lo]))
        elif c == "alpha":
            axes.append(np.array([0.0]))
        else:
            axes.append(np.array([-0.3, 0.0, 0.3]))
    q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))
    p, R, alpha = pose_from_coordinates(robot, q)
    return q, p, R, alpha


def _home_coordinates(robot: Robot) -> np.ndarray:
    return coordinates_from_pose(
        robot,
        robot.home_position,
        robot.home_alpha,
        robot.home_rotation if robot.motion in ("spatial", "planar") else None,
    )


def _levenberg_marquardt(robot: Robot, q, target, tolerance, max_iterations):
    """Batched LM on ``rho(q) = target``; q (n, n_q) is updated in place.

    Returns (q, residual vectors (n, m), iterations (n,), still-active mask (n,)).
    """
    n, nq = q.shape

    def evaluate(qs, tgt):
        p, rot, alpha = pose_from_coordinates(robot, qs)
        if robot.has_exit_pulleys:
            _, u, length, _, _ = _routed(robot, p, rot, floor=False)
        else:
            u, length, _ = _unit(branch_vectors(robot, p, rot))
        r = paid_out_lengths(robot, length, alpha) - tgt
        return r, u

    r, u = evaluate(q, target)
    cost = np.einsum("ni,ni->n", r, r)
    lam = np.full(n, 1e-3)
    iterations = np.zeros(n, dtype=int)
    active = np.ones(n, dtype=bool)
    eye = np.eye(nq)
    for _ in range(max_iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        qa = q[idx]
        pa, rota, _ = pose_from_coordinates(robot, qa)
        Jfull = jacobian(robot, pa, rota, unit_vectors=u[idx])
        Jq = coordinate_jacobian(robot, qa, full_jacobian=Jfull)
        JtJ = np.einsum("nmi,nmj->nij", Jq, Jq)
        g = np.einsum("nmi,nm->ni", Jq, r[idx])
        diag = np.einsum("nii->ni", JtJ)
        A = JtJ + lam[idx, None, None] * (diag[:, :, None] * eye + 1e-12 * eye)
        step = -np.linalg.solve(A, g[..., None])[..., 0]
        qn = qa + step
        rn, un = evaluate(qn, target[idx])
        cn = np.einsum("ni,ni->n", rn, rn)
        better = cn <= cost[idx]
        acc = idx[better]
        q[acc] = qn[better]
        r[acc] = rn[better]
        u[acc] = un[better]
        cost[acc] = cn[better]
        lam[acc] = np.maximum(lam[acc] / 3.0, 1e-9)
        rej = idx[~better]
        lam[rej] = lam[rej] * 4.0
        iterations[idx] += 1
        step2 = np.einsum("ni,ni->n", step, step)
        done = (step2 < tolerance) | (np.abs(r[idx]).max(axis=1) < 1e-13) | (lam[idx] > 1e8)
        active[idx[done]] = False
    return q, r, iterations, active


def _solve_paid_out(robot: Robot, q, target, tolerance, residual_tolerance, max_iterations):
    """Straight-cable poses with the paid-out lengths ``target`` (N, m), from the starts q
    (N, n_q): LM, then for the poses left with a residual a continuation from home and a
    coarse grid of starts. Returns (q, residual vectors (N, m), iterations, still-active)."""
    nq = q.shape[1]
    q, r, iterations, active = _levenberg_marquardt(robot, q, target, tolerance, max_iterations)
    residual = np.abs(r).max(axis=1)
    failed = np.flatnonzero(residual > residual_tolerance)
    if failed.size:
        # Far from home the one-step guess can lead LM to a local minimum: retry by
        # continuation, moving the target from the home lengths to the goal in steps and
        # warm-starting each step from the previous one.
        qh = np.broadcast_to(_home_coordinates(robot), (failed.size, nq)).copy()
        start = robot.home_paid_out
        total = np.zeros(failed.size, dtype=int)
        for s in np.linspace(0.0, 1.0, _CONTINUATION_STEPS + 1)[1:]:
            tgt = start + s * (target[failed] - start)
            qh, rh, it, act = _levenberg_marquardt(robot, qh, tgt, tolerance, max_iterations)
            total += it
        rh_max = np.abs(rh).max(axis=1)
        better = rh_max < residual[failed]
        idx = failed[better]
        q[idx], r[idx], active[idx] = qh[better], rh[better], act[better]
        iterations[failed] += total
        residual = np.abs(r).max(axis=1)
        failed = np.flatnonzero(residual > residual_tolerance)
    if failed.size:
        # Last resort: start from the pose of a coarse grid over the workspace whose
        # paid-out lengths are nearest the target (multi-start for far or near-singular
        # poses where both the linearised guess and the continuation stall).
        grid = _start_grid(robot)
        rho_grid = paid_out_lengths(robot, branch_lengths(robot, *grid[1:3]), grid[3])
        tgt = target[failed]
        d2 = ((tgt[:, None, :] - rho_grid[None, :, :]) ** 2).sum(axis=-1)
        qs = grid[0][np.argmin(d2, axis=1)].copy()
        if "alpha" in robot.coordinates:
            ia = robot.coordinates.index("alpha")
            qs[:, ia] = q[failed, ia]
        qs, rs, it, act = _levenberg_marquardt(robot, qs, tgt, tolerance, max_iterations)
        better = np.abs(rs).max(axis=1) < residual[failed]
        idx = failed[better]
        q[idx], r[idx], active[idx] = qs[better], rs[better], act[better]
        iterations[failed] += it
        residual = np.abs(r).max(axis=1)
    return q, r, iterations, active


def forward_kinematics(
    robot: Robot,
    motor_angles,
    *,
    initial_guess=None,
    tolerance: float = 1e-24,
    residual_tolerance: float = 1e-6,
    max_iterations: int = 50,
    cable_model: str | None = None,
) -> ForwardKinematicsResult:
    """Poses from motor angles, by batched Levenberg-Marquardt on the paid-out lengths.

    Solves ``rho(q) = rho_target`` in the least-squares sense, where ``rho_target`` follows
    from the motor angles through the transmission and the drums, and q are the robot's
    generalised coordinates (x, y, z, alpha for the CDSMG; x, y, z, roll, pitch, yaw for a
    spatial robot).

    Parameters
    ----------
    robot : Robot
    motor_angles : array_like, shape (..., k) (rad, from the home pose)
    initial_guess : array_like, shape (..., n_q), optional
        Warm start (e.g. the previous sample of a log); default: one linearised step from
        the home pose.
    tolerance : float
        Stop when the squared step norm falls below this (m^2 / rad^2).
    residual_tolerance : float
        Largest residual (m) that counts as success.
    max_iterations : int
    cable_model : {'straight', 'elastic', 'catenary'}, optional
        Default: the robot's (``statics.cable_model``, also over exit pulleys).
        ``elastic`` and ``catenary`` find
        the platform's static equilibrium with stretching or sagging cables
        (:func:`cablekit.sag_forward_kinematics`, from the motor angles counted from the
        home pose under that model; ``tolerance`` and ``residual_tolerance`` are the
        straight start's).

    Returns
    -------
    ForwardKinematicsResult
        A :class:`cablekit.SagForwardKinematicsResult` for ``elastic`` and ``catenary``.
    """
    # sag_forward imports this module at its top (a cycle).
    from ..sag_forward import fk_cable_model, sag_forward_kinematics

    cm = fk_cable_model(robot, cable_model)
    if cm != "straight":
        robot.require("forward kinematics from motor angles", "drum_radius")
        return sag_forward_kinematics(
            robot,
            motor_angles=motor_angles,
            cable_model=cm,
            initial_guess=initial_guess,
            max_iterations=max_iterations,
        )
    robot.require("forward kinematics from motor angles", "drum_radius")
    th = np.asarray(motor_angles, dtype=float)
    if th.ndim == 0 or th.shape[-1] != robot.n_motors:
        raise ShapeError(
            f"motor_angles: expected shape (..., {robot.n_motors}) (motors "
            f"{', '.join(robot.motor_names)}), got {th.shape}"
        )
    if not np.all(np.isfinite(th)):
        raise InputError(f"{label('motor_angles')}: expected finite numbers, got NaN or inf")
    for name, value in (("tolerance", tolerance), ("residual_tolerance", residual_tolerance)):
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"{name}: expected a finite number > 0, got {value!r}")
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int | np.integer):
        raise InputError(f"max_iterations: expected an integer >= 1, got {max_iterations!r}")
    if max_iterations < 1:
        raise InputError(f"max_iterations: expected an integer >= 1, got {max_iterations}")
    batch = th.shape[:-1]
    target = paid_out_from_motor_angles(robot, th).reshape(-1, robot.n_cables)
    nq = len(robot.coordinates)
    q = _start_coordinates(robot, target, initial_guess, batch)
    q, r, iterations, active = _solve_paid_out(
        robot, q, target, tolerance, residual_tolerance, max_iterations
    )
    residual = np.abs(r).max(axis=1)
    success = residual <= residual_tolerance
    status = np.where(
        success,
        Status.OK.label,
        np.where(active, Status.NOT_CONVERGED.label, Status.INCONSISTENT.label),
    )
    p, rot, alpha = pose_from_coordinates(robot, q)
    if rot is None:
        rot = np.broadcast_to(np.eye(3), q.shape[:-1] + (3, 3)).copy()
    rpy = rpy_from_rotation(rot)
    if robot.motion == "planar":
        # The angle about the normal in (-pi, pi]; the others are 0 (pitch beyond pi/2 in
        # the x-z plane is not rewritten as roll = yaw = pi).
        k = robot.plane_normal
        angle = planar_angle(rot, k)
        rpy = np.zeros_like(rpy)
        rpy[:, k] = angle
        q[:, robot.coordinates.index(ANGLE_ABOUT[k])] = angle
    elif robot.motion == "spatial":
        # Report the canonical angles (pitch in [-pi/2, pi/2], the others in (-pi, pi]):
        # LM may converge to the same orientation written with angles 2 pi apart.
        col = {c: i for i, c in enumerate(robot.coordinates)}
        for k, c in enumerate(("roll", "pitch", "yaw")):
            if c in col:
                q[:, col[c]] = rpy[:, k]

    def shape(a, tail=()):
        return a.reshape(batch + tail)

    return ForwardKinematicsResult(
        coordinates=shape(q, (nq,)),
        position=shape(p, (3,)),
        alpha=shape(alpha),
        rotation=shape(rot, (3, 3)),
        rpy=shape(rpy, (3,)),
        success=shape(success),
        status=shape(status),
        iterations=shape(iterations),
        residual=shape(residual),
    )
