"""Checks of exported robots in MuJoCo: static equilibrium and driven trajectories.

MuJoCo (the ``mujoco`` package, CPU) loads the MJCF model of :mod:`cablekit.interop.mjcf`
and integrates the bodies: the platform's free joint, the pulley's hinge, gravity, the
gyroscopic terms, the tendons' lengths, velocities and Jacobians. Two checks:

- :func:`static_check`: cablekit's tensions at a pose, applied as tendon forces
  (``-J_tendon^T tau``) and, on the pulley, ``-sum e_i r_p tau_i``: MuJoCo's accelerations
  must vanish (static equilibrium).
- :func:`compare_simulation`: cablekit's elastic simulation and MuJoCo driven by the same
  drum commands (:func:`cablekit.simulation.drive_from_trajectory`), from the same initial
  equilibrium, with the same step and the same cable law: a branch pulls with
  ``tau = max(0, EA s / L + c ds/dt / L)`` while taut, ``s = l - L``,
  ``L = rho(t) - e r_p alpha`` (the loop's free lengths follow the pulley). MuJoCo's
  tendon actuators hold ``k = EA / L0`` fixed; the law, the loop's coupling and the free
  lengths' change of stiffness are applied through MuJoCo's passive-force callback at every
  stage of its RK4 step, so both models carry the same stiffness and damping.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..errors import InputError, require
from ..model.robot import Robot
from ..results import Result, new_axes
from ..simulation import simulate
from ..simulation.dynamics import rotation_from_quaternion
from ..simulation.simulator import drive_from_trajectory
from ..spatial import planar_angle, rpy_from_rotation, tilt_angle
from ..statics import solve_tensions
from .mjcf import _quat, mjcf_text, platform_joints

__all__ = ["StaticCheck", "MujocoComparison", "static_check", "compare_simulation", "load_model"]


def _mujoco():
    return require("mujoco", feature="the MuJoCo checks", extra="mujoco")


def load_model(robot: Robot, *, joints: str = "physical", timestep: float = 1e-4):
    """Build MuJoCo's model and data of a robot's MJCF export.

    Parameters
    ----------
    robot : Robot
    joints : {'physical', 'motion'}
        See :data:`cablekit.interop.mjcf.JOINT_MODES`.
    timestep : float
        MuJoCo's step (s).

    Returns
    -------
    model : mujoco.MjModel
    data : mujoco.MjData
    """
    mj = _mujoco()
    model = mj.MjModel.from_xml_string(mjcf_text(robot, joints=joints, timestep=timestep))
    return model, mj.MjData(model)


def tendon_jacobian(model, data) -> np.ndarray:
    """The tendons' Jacobian ``d l / d qvel``, dense, shape (ntendon, nv) (MuJoCo keeps it
    sparse in ``data.ten_J`` since 3.x, dense before)."""
    mj = _mujoco()
    J = np.zeros((model.ntendon, model.nv))
    if hasattr(model, "ten_J_rownnz"):
        mj.mju_sparse2dense(
            J, data.ten_J, model.ten_J_rownnz, model.ten_J_rowadr, model.ten_J_colind
        )
    else:
        J[:] = np.asarray(data.ten_J).reshape(model.ntendon, model.nv)
    return J


def _set_pose(robot, model, data, joints, position, rotation, alpha):
    mj = _mujoco()
    q = np.zeros(model.nq)
    k = 0
    for _, kind, axis in platform_joints(robot, joints):
        if kind == "free":
            q[0:3] = position
            q[3:7] = _quat(rotation)
            k = 7
        elif kind == "slide":
            q[k] = float(np.dot(np.asarray(position) - robot.home_position, axis))
            k += 1
        else:
            q[k] = float(planar_angle(rotation, int(np.argmax(axis))))
            k += 1
    if robot.has_loop:
        q[k] = alpha
    data.qpos[:] = q
    data.qvel[:] = 0.0
    mj.mj_forward(model, data)
    return k


@dataclass(frozen=True)
class StaticCheck(Result):
    """MuJoCo's accelerations under cablekit's tensions at one pose.

    Attributes
    ----------
    tensions : ndarray (m,)
        cablekit's tensions (N), applied as tendon forces.
    qacc : ndarray (nv,)
        MuJoCo's generalised accelerations (m/s^2 for slides and the free joint's linear
        part, rad/s^2 for hinges and its angular part).
    linear : float
        Largest linear acceleration of the platform (m/s^2).
    angular : float
        Largest angular acceleration of the platform and the pulley (rad/s^2).
    feasible : bool
        cablekit's verdict on the tensions.
    status : str
        ``ok`` when both accelerations are within ``tolerance``, else ``inconsistent``.
    tolerance : float
        The bound checked (m/s^2 and rad/s^2).
    message : str
    """

    tensions: np.ndarray
    qacc: np.ndarray
    linear: float
    angular: float
    feasible: bool
    status: str
    tolerance: float
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_dict(self) -> dict:
        return {
            "status": self.status,
            "message": self.message,
            "linear_acceleration": self.linear,
            "angular_acceleration": self.angular,
            "tolerance": self.tolerance,
            "feasible": self.feasible,
            "tensions": self.tensions.tolist(),
            "qacc": self.qacc.tolist(),
        }

    def plot(self, ax=None):
        """MuJoCo's generalised accelerations, one bar per degree of freedom.

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """

        ax = new_axes(ax, feature="plots")
        ax.bar(np.arange(self.qacc.size), np.abs(self.qacc) + 1e-300, color="C0")
        ax.set_yscale("log")
        ax.axhline(self.tolerance, color="C3", ls="--", label="bound")
        ax.set_xlabel("degree of freedom")
        ax.set_ylabel("|acceleration| (m/s² or rad/s²)")
        ax.legend()
        return ax


def static_check(
    robot: Robot,
    position,
    *,
    rotation=None,
    alpha: float = 0.0,
    gamma: float = 0.0,
    joints: str = "physical",
    tolerance: float = 1e-6,
) -> StaticCheck:
    """Apply cablekit's tensions at a pose to the MJCF model; MuJoCo's accelerations.

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (3,)
        P (m).
    rotation : array_like, shape (3, 3), optional
        Default: the identity.
    alpha : float
        Pulley angle (rad).
    gamma : float
        Pulley load (N m), ``platform`` form: on the pulley's hinge.
    joints : {'physical', 'motion'}
    tolerance : float
        Largest acceleration accepted as static (m/s^2, rad/s^2).

    Returns
    -------
    StaticCheck
    """

    position = np.asarray(position, dtype=float).reshape(3)
    rotation = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    res = solve_tensions(robot, position, rotation=rotation, gamma=gamma)
    tau = np.asarray(res.tensions, dtype=float)
    mj = _mujoco()
    model, data = load_model(robot, joints=joints)
    k = _set_pose(robot, model, data, joints, position, rotation, alpha)
    J = tendon_jacobian(model, data)
    qfrc = -(J.T @ tau)
    if robot.has_loop:
        dof = model.jnt_dofadr[model.joint("pulley").id]
        qfrc[dof] += -float(np.dot(robot.loop_sign * robot.pulley_radius, tau)) + gamma
    data.qfrc_applied[:] = qfrc
    data.ctrl[:] = 0.0
    model.opt.disableflags |= mj.mjtDisableBit.mjDSBL_ACTUATION
    mj.mj_forward(model, data)
    qacc = np.array(data.qacc)
    free = platform_joints(robot, joints)[0][1] == "free"
    if free:
        lin, ang = np.abs(qacc[0:3]).max(), np.abs(qacc[3:]).max(initial=0.0)
    else:
        kinds = [kd for _, kd, _ in platform_joints(robot, joints)]
        slide = np.array([kd == "slide" for kd in kinds] + [False] * (model.nv - len(kinds)))
        lin = np.abs(qacc[slide]).max()
        ang = np.abs(qacc[~slide]).max(initial=0.0)
    del k
    ok = lin <= tolerance and ang <= tolerance
    return StaticCheck(
        tensions=tau,
        qacc=qacc,
        linear=float(lin),
        angular=float(ang),
        feasible=bool(np.all(res.feasible)),
        status="ok" if ok else "inconsistent",
        tolerance=float(tolerance),
        message=(
            f"largest accelerations {lin:.3g} m/s^2 and {ang:.3g} rad/s^2 under cablekit's "
            f"tensions (bound {tolerance:g})"
        ),
    )


@dataclass(frozen=True)
class MujocoComparison(Result):
    """cablekit's elastic simulation and MuJoCo driven by the same drum commands.

    Attributes (T samples, m branches)
    ----------------------------------
    robot_name : str
    t : ndarray (T,)
        (s).
    position, position_mujoco : ndarray (T, 3)
        P (m).
    rpy, rpy_mujoco : ndarray (T, 3)
        Roll, pitch, yaw (rad).
    tilt, tilt_mujoco : ndarray (T,)
        Angle between z1 and z0 (rad).
    alpha, alpha_mujoco : ndarray (T,)
        Pulley angle (rad); zeros without a pulley.
    tensions, tensions_mujoco : ndarray (T, m)
        (N).
    reference_position : ndarray (T, 3)
        The commanded position (m).
    max_position_error : float
        Largest distance between the two platforms' P (m).
    max_tilt_error : float
        Largest difference of the tilt (rad).
    max_rpy_error : float
        Largest difference of roll, pitch or yaw (rad).
    max_alpha_error : float
        (rad).
    max_tension_error : float
        (N).
    dt : float
        The common step (s).
    wall_s, wall_s_mujoco : float
        Wall-clock time of each run (s).
    status : str
        ``ok`` or the cablekit run's status.
    message : str
    """

    robot_name: str
    t: np.ndarray
    position: np.ndarray
    position_mujoco: np.ndarray
    rpy: np.ndarray
    rpy_mujoco: np.ndarray
    tilt: np.ndarray
    tilt_mujoco: np.ndarray
    alpha: np.ndarray
    alpha_mujoco: np.ndarray
    tensions: np.ndarray
    tensions_mujoco: np.ndarray
    reference_position: np.ndarray
    max_position_error: float
    max_tilt_error: float
    max_rpy_error: float
    max_alpha_error: float
    max_tension_error: float
    dt: float
    wall_s: float
    wall_s_mujoco: float
    status: str = "ok"
    message: str = ""

    def summary(self) -> dict:
        """The agreement in numbers (SI units; angles also in degrees)."""
        return {
            "robot": self.robot_name,
            "duration_s": float(self.t[-1] - self.t[0]),
            "dt_s": self.dt,
            "max_position_error_m": self.max_position_error,
            "max_tilt_error_deg": float(np.degrees(self.max_tilt_error)),
            "max_rpy_error_deg": float(np.degrees(self.max_rpy_error)),
            "max_alpha_error_deg": float(np.degrees(self.max_alpha_error)),
            "max_tension_error_N": self.max_tension_error,
            "max_tilt_deg": float(np.degrees(np.max(self.tilt))),
            "wall_s_cablekit": self.wall_s,
            "wall_s_mujoco": self.wall_s_mujoco,
        }

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    def to_dict(self) -> dict:
        return {"status": self.status, "message": self.message, **self.summary()}

    def plot(self, ax=None):
        """Position difference, tilt and pulley angle (or yaw, without a pulley) over time.

        Parameters
        ----------
        ax : array of 3 matplotlib Axes, optional
            Drawn into; default a new figure with three rows.

        Returns
        -------
        matplotlib.figure.Figure
        """

        ax = new_axes(ax, feature="plots", nrows=3, sharex=True, figsize=(8, 7.5))
        fig = ax[0].figure
        err = np.linalg.norm(self.position_mujoco - self.position, axis=1)
        ax[0].plot(self.t, err * 1e6, color="C3")
        ax[0].set_ylabel("|P_MuJoCo - P_cablekit| (µm)")
        ax[0].set_title(f"{self.robot_name}: cablekit elastic simulation vs MuJoCo")
        ax[1].plot(self.t, np.degrees(self.tilt), label="cablekit", lw=2.0)
        ax[1].plot(self.t, np.degrees(self.tilt_mujoco), "--", label="MuJoCo", lw=1.2)
        ax[1].set_ylabel("tilt (deg)")
        ax[1].legend(loc="upper right")
        if np.any(self.alpha) or np.any(self.alpha_mujoco):
            ours, theirs, what = self.alpha, self.alpha_mujoco, "pulley angle (deg)"
        else:  # no pulley: the platform's yaw in its place
            ours, theirs, what = self.rpy[:, 2], self.rpy_mujoco[:, 2], "yaw (deg)"
        ax[2].plot(self.t, np.degrees(ours), label="cablekit", lw=2.0)
        ax[2].plot(self.t, np.degrees(theirs), "--", label="MuJoCo", lw=1.2)
        ax[2].set_ylabel(what)
        ax[2].set_xlabel("t (s)")
        ax[2].legend(loc="upper right")
        for a in ax:
            a.grid(alpha=0.3)
        return fig


class _CableLaw:
    """cablekit's cable law on MuJoCo's tendons, as MuJoCo's passive-force callback."""

    def __init__(self, robot: Robot, model, drive, pulley_dof, pulley_qpos):
        self.ea = np.asarray(robot.stiffness, dtype=float)
        self.c = np.asarray(robot.damping, dtype=float)
        self.erp = np.asarray(robot.loop_sign, dtype=float) * robot.pulley_radius
        self.drive = drive
        self.nt, self.nv = model.ntendon, model.nv
        self.dof, self.qadr = pulley_dof, pulley_qpos
        self.tau = np.zeros(self.nt)

    def lengths(self, t: float):
        """Hermite interpolation of the drive at one time (the :class:`Drive` rule)."""
        dr = self.drive
        n = dr.rho.shape[0]
        x = (t - dr.t0) / dr.dt
        if x < 0 or n == 1:
            return dr.rho[0], np.zeros(self.nt)
        if x > n - 1:
            return dr.rho[-1], np.zeros(self.nt)
        k = min(int(x), n - 2)
        u = x - k
        h = dr.dt
        p0, p1 = dr.rho[k], dr.rho[k + 1]
        m0, m1 = dr.rho_rate[k] * h, dr.rho_rate[k + 1] * h
        u2, u3 = u * u, u * u * u
        rho = (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * p1
        rho = rho + (u3 - u2) * m1
        rate = ((6 * u2 - 6 * u) * p0 + (3 * u2 - 4 * u + 1) * m0 + (6 * u - 6 * u2) * p1
                + (3 * u2 - 2 * u) * m1) / h  # fmt: skip
        return rho, rate

    def tensions(self, data):
        rho, rate = self.lengths(float(data.time))
        if self.dof is None:
            a = ad = 0.0
        else:
            a, ad = float(data.qpos[self.qadr]), float(data.qvel[self.dof])
        L = rho - self.erp * a
        s = np.asarray(data.ten_length) - L
        sd = np.asarray(data.ten_velocity) - (rate - self.erp * ad)
        taut = s > 0
        te = np.where(taut, self.ea * s / L, 0.0)
        tau = np.where(taut, np.maximum(0.0, te + self.c * sd / L), 0.0)
        return tau, np.where(taut, 0.5 * te * s / L, 0.0)

    def __call__(self, model, data):
        tau, transport = self.tensions(data)
        J = tendon_jacobian(model, data)
        data.qfrc_passive[:] += -(J.T @ tau)
        if self.dof is not None:
            data.qfrc_passive[self.dof] += -float(self.erp @ (tau + transport))
        self.tau = tau


def compare_simulation(
    robot: Robot,
    trajectory,
    *,
    duration: float | None = None,
    output_rate: float = 100.0,
    dt: float | None = None,
) -> MujocoComparison:
    """Drive cablekit's elastic simulation and MuJoCo with the same drum commands.

    Parameters
    ----------
    robot : Robot
        A rigid platform (``spatial`` or ``translational``).
    trajectory : Trajectory
        The commanded motion (positions and the pulley angle).
    duration : float, optional
        Only the first ``duration`` seconds (s).
    output_rate : float
        Samples compared per second (Hz).
    dt : float, optional
        The common step (s); default cablekit's (from the highest natural frequency).

    Returns
    -------
    MujocoComparison
    """

    mj = _mujoco()
    if not robot.is_rigid_body or robot.motion == "planar":
        raise InputError(
            f"{robot.name}: the comparison needs a rigid platform in space (spatial or "
            f"translational), got motion {robot.motion!r}"
        )
    t0 = time.perf_counter()
    # The same drive in both: the rigid lengths of drive_from_trajectory's default.
    ck = simulate(
        robot, trajectory, duration=duration, dt=dt, output_rate=output_rate, pretension=False
    )
    wall = time.perf_counter() - t0
    if ck.status != "ok":
        raise InputError(f"cablekit's simulation did not run through: {ck.message}")
    step = float(ck.dt)
    drive, _, _ = drive_from_trajectory(robot, trajectory, rate=1000.0)
    model, data = load_model(robot, joints="physical", timestep=step)
    model.opt.disableflags |= mj.mjtDisableBit.mjDSBL_ACTUATION | mj.mjtDisableBit.mjDSBL_CONTACT
    pulley_dof = pulley_q = None
    if robot.has_loop:
        jid = model.joint("pulley").id
        pulley_dof, pulley_q = int(model.jnt_dofadr[jid]), int(model.jnt_qposadr[jid])
    y0 = np.asarray(ck.states[0], dtype=float)
    R0 = rotation_from_quaternion(y0[3:7])
    data.qpos[0:3] = y0[0:3] - R0 @ robot.center_of_mass
    data.qpos[3:7] = y0[3:7] / np.linalg.norm(y0[3:7])
    if pulley_q is not None:
        data.qpos[pulley_q] = y0[13]
    data.qvel[:] = 0.0  # cablekit starts at rest at the equilibrium
    data.time = float(ck.t[0])
    law = _CableLaw(robot, model, drive, pulley_dof, pulley_q)
    n_out = ck.t.size
    every = max(1, int(round(1.0 / (output_rate * step))))
    pos = np.empty((n_out, 3))
    rot = np.empty((n_out, 3, 3))
    alpha = np.zeros(n_out)
    tens = np.empty((n_out, robot.n_cables))
    mj.set_mjcb_passive(law)
    t1 = time.perf_counter()
    try:
        mj.mj_forward(model, data)
        for j in range(n_out):
            target = float(ck.t[j])
            while data.time < target - 0.5 * step:
                mj.mj_step(model, data)
            mj.mj_forward(model, data)
            pos[j] = data.qpos[0:3]
            rot[j] = np.asarray(data.xmat[model.body("platform").id]).reshape(3, 3)
            if pulley_q is not None:
                alpha[j] = data.qpos[pulley_q]
            tens[j] = law.tensions(data)[0]
    finally:
        mj.set_mjcb_passive(None)
    wall_mj = time.perf_counter() - t1
    del every
    rpy_mj = rpy_from_rotation(rot)
    tilt_mj = tilt_angle(rot)
    tilt_ck = tilt_angle(ck.rotation)
    rpy_ck = np.asarray(ck.rpy)
    d_rpy = np.angle(np.exp(1j * (rpy_mj - rpy_ck)))
    a_ck = np.zeros(n_out) if ck.alpha is None else np.asarray(ck.alpha)
    return MujocoComparison(
        robot_name=robot.name,
        t=np.asarray(ck.t),
        position=np.asarray(ck.position),
        position_mujoco=pos,
        rpy=rpy_ck,
        rpy_mujoco=rpy_mj,
        tilt=tilt_ck,
        tilt_mujoco=tilt_mj,
        alpha=a_ck,
        alpha_mujoco=alpha,
        tensions=np.asarray(ck.tensions),
        tensions_mujoco=tens,
        reference_position=np.asarray(ck.reference_position),
        max_position_error=float(np.linalg.norm(pos - ck.position, axis=1).max()),
        max_tilt_error=float(np.abs(tilt_mj - tilt_ck).max()),
        max_rpy_error=float(np.abs(d_rpy).max()),
        max_alpha_error=float(np.abs(alpha - a_ck).max()),
        max_tension_error=float(np.abs(tens - ck.tensions).max()),
        dt=step,
        wall_s=wall,
        wall_s_mujoco=wall_mj,
        message=f"MuJoCo {mj.__version__} and cablekit, RK4 with dt = {step:.3g} s",
    )
