"""Static equilibrium of the elastic robot for given drum / motor angles.

The equilibrium is the minimum of the potential energy

    V(p, R, alpha) = sum_i EA max(0, s_i)^2 / (2 L_i) - m g . (p + R c) - gamma alpha

over the 7 coordinates (position of P, orientation, pulley angle), with
``s_i = l_i - L_i`` and ``L_i = rho_i - e_i r_p alpha`` (see
:mod:`cablekit.simulation.dynamics`). No orientation is imposed, so it is valid for
under-constrained robots such as ``cdsmg-a``, whose orientation is set by gravity.

Method: Levenberg-Marquardt-damped Newton steps on the manifold (``R -> exp([dtheta]x) R``)
with the analytic gradient (minus the generalised force, :func:`generalized_forces`) and the
analytic Hessian (the stiffness matrix, symmetrised), accepting a step only when the energy
decreases. The damping uses the all-taut cable stiffness as its metric so that the first steps
from a zero-stretch start (every branch exactly unstretched: zero Hessian) have the right
scale. An ``environment`` pulley load is not conservative; then the merit is the residual.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from ..errors import InputError, ShapeError
from ..kernels.status import Status
from ..kinematics import inverse_kinematics, paid_out_from_drum_angles
from ..model.robot import Robot
from ..results import Result, jsonable, new_axes
from ..spatial import rpy_from_rotation
from . import catenary
from .catenary import robot_branches
from .stiffness import _catenary, branch_forces, generalized_forces, stiffness_matrix

__all__ = [
    "EquilibriumResult",
    "potential_energy",
    "static_equilibrium",
    "equilibrium_from_motor_angles",
    "TiltCompliance",
    "tilt_compliance",
]


def potential_energy(
    robot: Robot, position, rotation, alpha, *, paid_out, gamma=0.0, cable_model: str = "straight"
):
    """Potential energy (J) of poses, shape (...) (see the module docstring); with
    ``cable_model="catenary"`` the catenaries' (:mod:`cablekit.simulation.catenary`)."""
    if _catenary(robot, cable_model):
        return catenary.potential_energy(robot, position, rotation, alpha, paid_out, gamma)
    bf = branch_forces(robot, position, rotation, alpha, paid_out=paid_out)
    s = np.maximum(bf.stretch, 0.0)
    elastic = (0.5 * robot.stiffness * s * s / bf.free_lengths).sum(axis=-1)
    R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    com = np.asarray(position, dtype=float) + R @ robot.center_of_mass
    return elastic - robot.mass * (com @ robot.gravity) - gamma * np.asarray(alpha, dtype=float)


@dataclass(frozen=True)
class EquilibriumResult(Result):
    """A static equilibrium.

    Follows the result protocol of :mod:`cablekit.results`; ``ok`` is ``success``.

    Attributes
    ----------
    position : ndarray (3,)
        P (m).
    rotation : ndarray (3, 3)
    rpy : ndarray (3,)
        Roll, pitch, yaw (rad).
    alpha : float
        Pulley angle (rad).
    tensions : ndarray (m,)
        (N).
    slack : ndarray (m,) of bool
    stiffness : ndarray (7, 7)
        At the equilibrium (see :func:`stiffness_matrix`).
    residual : ndarray (7,)
        Generalised force left (N, N m).
    energy : float
        (J).
    success : bool
        ``status == 'ok'``.
    status : str
        ``ok`` or ``not-converged`` (the iteration limit, or no step lowers the merit
        function any more).
    iterations : int
    paid_out : ndarray (m,)
    """

    position: np.ndarray
    rotation: np.ndarray
    rpy: np.ndarray
    alpha: float
    tensions: np.ndarray
    slack: np.ndarray
    stiffness: np.ndarray
    residual: np.ndarray
    energy: float
    success: bool
    status: str
    iterations: int
    paid_out: np.ndarray

    @property
    def tilt(self) -> float:
        """Angle between the platform's z axis and the vertical (rad)."""
        return float(np.arccos(np.clip(self.rotation[2, 2], -1.0, 1.0)))

    @property
    def ok(self) -> bool:
        """Converged (``status == 'ok'``)."""
        return self.success

    @property
    def message(self) -> str:
        verdict = "equilibrium found" if self.success else "no equilibrium within the iterations"
        return (
            f"{verdict} after {self.iterations} iterations; tilt "
            f"{np.degrees(self.tilt):.3g} deg, {int(np.count_nonzero(self.slack))} slack"
        )

    def to_dict(self) -> dict:
        """Every attribute (rad, m, N, J), ``ok`` and ``message``, JSON-ready."""
        return jsonable(
            {
                "position": self.position,
                "rotation": self.rotation,
                "rpy": self.rpy,
                "alpha": self.alpha,
                "tensions": self.tensions,
                "slack": self.slack,
                "stiffness": self.stiffness,
                "residual": self.residual,
                "energy": self.energy,
                "success": self.success,
                "ok": self.ok,
                "status": self.status,
                "iterations": self.iterations,
                "paid_out": self.paid_out,
                "message": self.message,
            }
        )

    def plot(self, ax=None):
        """Branch tensions at the equilibrium (N), slack branches in red.

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="EquilibriumResult.plot")
        idx = np.arange(len(self.tensions))
        ax.bar(idx, self.tensions, color=np.where(self.slack, "C3", "C0"))
        ax.set_xlabel("branch")
        ax.set_ylabel("tension (N)")
        ax.set_title(self.message)
        return ax


def _scale(robot: Robot) -> np.ndarray:
    w = robot.mass * np.linalg.norm(robot.gravity)
    size = max(float(np.max(np.abs(robot.anchors))), 1e-3)
    rp = robot.pulley_radius if robot.has_loop else 1.0
    return np.array([w, w, w, w * size, w * size, w * size, w * rp])


def _norm(w, scale, n) -> float:
    return float(np.max(np.abs(w[:n] / scale[:n])))


def static_equilibrium(
    robot: Robot,
    paid_out,
    *,
    initial_position=None,
    initial_rotation=None,
    initial_alpha: float | None = None,
    gamma: float = 0.0,
    pulley_load: str | None = None,
    tolerance: float = 1e-9,
    max_iterations: int = 200,
    cable_model: str = "straight",
) -> EquilibriumResult:
    """Minimum-potential-energy equilibrium for fixed drums.

    Parameters
    ----------
    robot : Robot
    paid_out : array_like, shape (m,)
        Paid-out lengths rho_i (m).
    initial_position : array_like, shape (3,), optional
        Start of the search (default: the robot's home position).
    initial_rotation : array_like, shape (3, 3), optional
        Default identity.
    initial_alpha : float, optional
        Default the home alpha.
    gamma : float
        Constant pulley load (N m).
    pulley_load : {'platform', 'environment'}, optional
    tolerance : float
        On the generalised force, relative to the weight (and weight x size for moments).
    max_iterations : int
    cable_model : {'straight', 'elastic', 'catenary'}
        The straight spring (``straight``, ``elastic``) or the elastic catenary
        (:mod:`cablekit.simulation.catenary`: its potential, forces and tangent stiffness;
        ``tensions`` are then the anchor-end tensions and ``slack`` the branches that
        hold no more than their own weight); None: the robot's.

    Returns
    -------
    EquilibriumResult
        ``success`` False (with a status) when the search did not converge (also when a
        catenary has no solution at the best pose found).
    """
    rho = np.asarray(paid_out, dtype=float)
    if rho.shape != (robot.n_cables,):
        raise ShapeError(f"paid_out: expected shape ({robot.n_cables},), got {rho.shape}")
    if not np.all(np.isfinite(rho)):
        raise InputError("paid_out: expected finite lengths")
    p = np.array(robot.home_position if initial_position is None else initial_position, float)
    if p.shape != (3,):
        raise ShapeError(f"initial_position: expected shape (3,), got {p.shape}")
    R = np.eye(3) if initial_rotation is None else np.array(initial_rotation, dtype=float)
    a = float(robot.home_alpha if initial_alpha is None else initial_alpha)
    load = robot.pulley_load if pulley_load is None else pulley_load
    conservative = not (load == "environment" and gamma != 0.0)
    scale = _scale(robot)
    n = 7 if robot.has_loop else 6
    cm = "catenary" if _catenary(robot, cable_model) else "straight"

    def evaluate(p, R, a):
        w = generalized_forces(
            robot, p, R, a, paid_out=rho, gamma=gamma, pulley_load=load, cable_model=cm
        )
        if conservative:
            merit = float(
                potential_energy(robot, p, R, a, paid_out=rho, gamma=gamma, cable_model=cm)
            )
        else:
            merit = float(np.sum((w / scale) ** 2))
        if not (np.all(np.isfinite(w)) and np.isfinite(merit)):
            merit = np.inf  # a catenary without a solution: a step to reject
        return w, merit

    w, merit = evaluate(p, R, a)
    # Metric for the damping: the all-taut elastic stiffness (positive on every direction the
    # cables can hold) plus a floor for directions only gravity holds.
    D = stiffness_matrix(robot, p, R, a, tensions=np.zeros(robot.n_cables))
    d = np.clip(np.diag(D)[:n], 1e-12, None)
    d = d + 1e-9 * d.max()
    lam = 1.0
    status = Status.NOT_CONVERGED.label
    it = 0
    for it in range(1, max_iterations + 1):  # noqa: B007
        if np.max(np.abs(w[:n] / scale[:n])) < tolerance:
            status = Status.OK.label
            it -= 1
            break
        K = stiffness_matrix(
            robot, p, R, a, paid_out=rho, gamma=gamma, pulley_load=load, cable_model=cm
        )
        H = 0.5 * (K + K.T)[:n, :n]
        accepted = False
        for _ in range(40):
            try:
                step = np.linalg.solve(H + lam * np.diag(d), w[:n])
            except np.linalg.LinAlgError:
                lam *= 4.0
                continue
            full = np.zeros(7)
            full[:n] = step
            pn = p + full[0:3]
            Rn = Rotation.from_rotvec(full[3:6]).as_matrix() @ R
            an = a + full[6]
            try:
                wn, mn = evaluate(pn, Rn, an)
            except InputError:
                lam *= 4.0
                continue
            # Near the minimum the energy changes by less than its round-off: then accept a
            # step that does not raise it beyond round-off and lowers the residual.
            flat = mn <= merit + 1e-13 * max(1.0, abs(merit))
            if mn < merit or (flat and _norm(wn, scale, n) < _norm(w, scale, n)):
                p, R, a, w, merit = pn, Rn, an, wn, mn
                lam = max(lam / 3.0, 1e-12)
                accepted = True
                break
            lam *= 4.0
        if not accepted:
            # No step lowers the merit function: converged if close enough, else stalled.
            near = np.max(np.abs(w[:n] / scale[:n])) < 1e3 * tolerance
            status = Status.OK.label if near else Status.NOT_CONVERGED.label
            break
    # re-orthonormalise the rotation
    U, _, Vt = np.linalg.svd(R)
    R = U @ Vt
    if cm == "catenary":
        cb = robot_branches(robot, p, R, a, paid_out=rho)[0]
        tensions, slack = cb.tension, ~cb.taut
        if np.any(cb.status != Status.OK):
            status = Status.NOT_CONVERGED.label
    else:
        bf = branch_forces(robot, p, R, a, paid_out=rho)
        tensions, slack = bf.tensions, ~bf.taut
    K = stiffness_matrix(
        robot, p, R, a, paid_out=rho, gamma=gamma, pulley_load=load, cable_model=cm
    )
    return EquilibriumResult(
        position=p,
        rotation=R,
        rpy=rpy_from_rotation(R),
        alpha=a,
        tensions=tensions,
        slack=slack,
        stiffness=K,
        residual=w,
        energy=float(potential_energy(robot, p, R, a, paid_out=rho, gamma=gamma, cable_model=cm)),
        success=status == Status.OK.label,
        status=status,
        iterations=it,
        paid_out=rho,
    )


def equilibrium_from_motor_angles(
    robot: Robot,
    motor_angles,
    *,
    initial_position=None,
    initial_rotation=None,
    initial_alpha: float | None = None,
    gamma: float = 0.0,
    pulley_load: str | None = None,
    tolerance: float = 1e-9,
    max_iterations: int = 200,
) -> EquilibriumResult:
    """Static equilibrium for motor angles (k,) (rad), through the robot's transmission.

    The drum angles are ``drum_from_motor @ motor_angles`` and the paid-out lengths
    ``rho_home + r_w theta`` (motor angles relative to the home pose); the keywords are
    those of :func:`static_equilibrium`.
    """
    th = np.asarray(motor_angles, dtype=float)
    if th.shape != (robot.n_motors,):
        raise ShapeError(f"motor_angles: expected shape ({robot.n_motors},), got {th.shape}")
    if not np.all(np.isfinite(th)):
        raise InputError(f"motor_angles: expected finite angles (rad), got {th.tolist()}")
    rho = paid_out_from_drum_angles(robot, robot.drum_from_motor @ th)
    return static_equilibrium(
        robot,
        rho,
        initial_position=initial_position,
        initial_rotation=initial_rotation,
        initial_alpha=initial_alpha,
        gamma=gamma,
        pulley_load=pulley_load,
        tolerance=tolerance,
        max_iterations=max_iterations,
    )


@dataclass(frozen=True)
class TiltCompliance(Result):
    """Linear response of the platform to a pulley load at an equilibrium.

    Follows the result protocol of :mod:`cablekit.results`: ``ok`` and ``status`` are the
    equilibrium's.

    Attributes
    ----------
    rotation : ndarray (3,)
        Small rotation about F0's axes per N m of pulley load (rad / (N m)); for small angles
        these are roll, pitch and yaw.
    translation : ndarray (3,)
        (m / (N m)).
    alpha : float
        (rad / (N m)).
    tilt : float
        ``|(rotation_x, rotation_y)|``: tilt of the z axis per N m (rad / (N m)).
    equilibrium : EquilibriumResult
        The unloaded equilibrium where K was taken.
    """

    rotation: np.ndarray
    translation: np.ndarray
    alpha: float
    tilt: float
    equilibrium: EquilibriumResult

    def tilt_deg(self, gamma: float) -> float:
        """Tilt (degrees) under a load gamma (N m).

        Parameters
        ----------
        robot : Robot
        gamma : float
            Pulley load (N m).
        """
        return float(np.degrees(abs(gamma) * self.tilt))

    @property
    def ok(self) -> bool:
        """The equilibrium converged."""
        return self.equilibrium.ok

    @property
    def status(self) -> str:
        """The equilibrium's status label."""
        return self.equilibrium.status

    @property
    def message(self) -> str:
        return f"tilt {np.degrees(self.tilt):.4g} deg per N m of pulley load"

    def to_dict(self) -> dict:
        """``rotation`` (rad/(N m)), ``translation`` (m/(N m)), ``alpha``, ``tilt``,
        ``ok``, ``status``, ``message`` and the ``equilibrium``."""
        return jsonable(
            {
                "rotation": self.rotation,
                "translation": self.translation,
                "alpha": self.alpha,
                "tilt": self.tilt,
                "ok": self.ok,
                "status": self.status,
                "message": self.message,
                "equilibrium": self.equilibrium.to_dict(),
            }
        )

    def plot(self, ax=None):
        """Rotation per N m of pulley load about x, y, z (deg/(N m)), as bars.

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="TiltCompliance.plot")
        ax.bar(["x", "y", "z"], np.degrees(self.rotation))
        ax.set_ylabel("rotation per pulley load (deg / (N m))")
        ax.set_title(self.message)
        return ax


def tilt_compliance(
    robot: Robot, position, alpha: float = 0.0, *, pulley_load: str | None = None
) -> TiltCompliance:
    """Tilt of the platform per unit pulley load, from the stiffness at the equilibrium.

    The drums are set by inverse kinematics (R = I) for the pose; the elastic equilibrium
    under gravity is found first, then ``dx = K^-1 dw`` with ``dw`` the generalised force of a
    unit pulley load (only the alpha row for the ``platform`` form; also ``R n`` on the moment
    rows for the ``environment`` form).

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (3,)
        P in F0 (m).
    alpha : float
        Pulley angle (rad).
    pulley_load : {'platform', 'environment'}, optional
    """

    if not robot.has_loop:
        raise InputError(f"{robot.name}: no pulley, so no pulley load")
    ik = inverse_kinematics(robot, position, alpha=alpha)
    eq = static_equilibrium(robot, ik.cable_lengths, initial_position=position, initial_alpha=alpha)
    load = robot.pulley_load if pulley_load is None else pulley_load
    dw = np.zeros(7)
    dw[6] = 1.0
    if load == "environment":
        dw[3:6] = eq.rotation @ robot.pulley.axis
    dx = np.linalg.solve(eq.stiffness, dw)
    return TiltCompliance(
        rotation=dx[3:6],
        translation=dx[0:3],
        alpha=float(dx[6]),
        tilt=float(np.hypot(dx[3], dx[4])),
        equilibrium=eq,
    )
