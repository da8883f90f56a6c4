"""The rigid calibration model: cable lengths from the motors against lengths from the
geometry at the measured pose, with its analytic Jacobian.

For sample k and branch i, with the measured position p_k and the platform orientation
``R_k = R_imu,k exp([phi]x)`` (identity for an orientation-locked robot without an IMU),

    l_ki  = lambda_i(p_k + R_k (b_i + db_i), a_i + da_i)          (geometry)
    rho_ki = l0_i + e_i r_p alpha_home + dl_i + (r_d + dr_d) (D theta_k)_d   (motors)
    g_ki  = l_ki - (rho_ki - e_i r_p alpha_k) (1 + tau_ki / EA_i)

where ``lambda_i(B, A)`` is the branch length from the exit point A to the anchor point B:
``|B - A|`` for a straight branch, the routed length (wrapped arc plus free segment,
:mod:`cablekit.kernels.pulley`) over a swivel pulley at the exit, whose wheel radius and
swivel axis are fixed parameters. l0_i is the branch length at the home pose of the
corrected geometry (motor angles count from the home pose), d the drum of branch i, D the
drum-from-motor matrix and ``tau / EA`` the elastic strain when tensions are logged (zero
otherwise): a stretched branch is ``l = L (1 + tau / EA)`` for its free length L. The
pulley angle alpha_k of a loop is not measured: the two branches of a loop enter as one
row, their sum, in which alpha cancels except in the strain term, where the rigid estimate
at the nominal geometry is used.

The rows are whitened per sample with the covariance of the measurement errors propagated
through the model at the nominal geometry (encoders, position, IMU, tensions), so the
weighted residual has unit variance when the model is right.

The Jacobian uses ``d lambda/dB = t`` and ``d lambda/dA = -t``, t the unit direction of the
free segment (the branch's unit vector when straight): lambda depends on the two points
through ``B - A`` only (the wheel's centre moves with A, its axis is fixed), and by the
envelope property its gradient in B is t.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..kernels.pulley import exit_pulley_geometry
from ..kernels.status import Status
from ..model.robot import Robot
from ..spatial import skew
from .logs import RobotLog
from .parameters import parameter_names, split_parameters

__all__ = ["Noise", "CalibrationModel", "build_model", "routed_lengths", "row_map", "exp_so3"]


@dataclass(frozen=True)
class Noise:
    """Standard deviations of the sensors (SI units) used to weight the residuals.

    Attributes
    ----------
    encoder : float
        Motor angle (rad).
    position : float
        Each measured coordinate (m), unless the log gives its own.
    imu : float
        Orientation, per axis (rad).
    tension : float
        Each logged tension (N).
    """

    encoder: float = 1e-4
    position: float = 1e-4
    imu: float = np.deg2rad(0.05)
    tension: float = 0.1

    def __post_init__(self):
        for n in ("encoder", "position", "imu", "tension"):
            v = getattr(self, n)
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"noise.{n}: expected a positive standard deviation, got {v!r}")


def exp_so3(phi) -> np.ndarray:
    """Rotation matrix of a rotation vector, shape (3, 3).

    Parameters
    ----------
    phi : array_like, shape (3,)
        Rotation vector (rad).
    """
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec(np.asarray(phi, dtype=float)).as_matrix()


def right_jacobian(phi) -> np.ndarray:
    """The right Jacobian of SO(3): ``exp(phi + d) ~ exp(phi) exp([J_r d]x)``, (3, 3)."""
    phi = np.asarray(phi, dtype=float)
    th = float(np.linalg.norm(phi))
    K = skew(phi)
    if th < 1e-8:
        return np.eye(3) - 0.5 * K
    return np.eye(3) - (1 - np.cos(th)) / th**2 * K + (th - np.sin(th)) / th**3 * (K @ K)


def routed_lengths(robot: Robot, anchor_points, exit_points):
    """Branch lengths and their gradients w.r.t. the anchor points, over the exit pulleys
    where the robot has them.

    The swivel axes and wheel radii are fixed: the routed length depends on the anchor and
    exit points only through ``B - A``, so its gradient w.r.t. the exit point is minus the
    one w.r.t. the anchor point, the free segment's direction (the envelope property,
    :mod:`cablekit.kernels.pulley`).

    Parameters
    ----------
    robot : Robot
        Gives the exit pulleys.
    anchor_points : ndarray (..., m, 3)
        B_i in F0 (m).
    exit_points : ndarray (m, 3)
        A_i in F0 (m): the corrected ones.

    Returns
    -------
    lengths : ndarray (..., m)
        (m).
    unit : ndarray (..., m, 3)
        dl/dB: the unit free-segment direction (the branch's unit vector when straight).
    status : ndarray (..., m) of int8 or None
        :class:`~cablekit.kernels.status.Status` of the routed branches; None without exit
        pulleys.
    """
    if not robot.has_exit_pulleys:
        v = anchor_points - exit_points
        lk = np.linalg.norm(v, axis=-1)
        return lk, v / lk[..., None], None
    g = exit_pulley_geometry(
        anchor_points,
        exit_points,
        robot.exit_pulley_axis,
        robot.exit_pulley_radius,
        robot.exit_pulley_max_wrap,
    )
    return g.lengths, g.free_unit, g.status


def row_map(robot: Robot) -> tuple[np.ndarray, tuple[str, ...]]:
    """The rows of the model from its branches: a loop's two branches summed.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    S : ndarray (n_rows, m)
    names : tuple of str
        Each row's branch, ``1+2`` for a loop.
    """
    m = robot.n_cables
    loop = np.flatnonzero(robot.loop_sign)
    rows, names = [], []
    for i in range(m):
        if i in loop[1:]:
            continue
        r = np.zeros(m)
        if i in loop:
            r[loop] = 1.0
            names.append("+".join(robot.cable_names[j] for j in loop))
        else:
            r[i] = 1.0
            names.append(robot.cable_names[i])
        rows.append(r)
    return np.asarray(rows), tuple(names)


@dataclass(frozen=True)
class CalibrationModel:
    """The rigid model of one log for one robot (see the module docstring)."""

    robot: Robot
    log: RobotLog
    rotation_imu: np.ndarray  # (T, 3, 3), identity without an IMU
    has_imu: bool
    strain_scale: np.ndarray  # (T, m): tau / EA, zero without tensions
    drum_motion: np.ndarray  # (T, m): (D theta)_d(i), rad
    alpha_hat: np.ndarray  # (T,)
    S: np.ndarray  # (n_rows, m)
    row_names: tuple[str, ...]
    whiten: np.ndarray  # (T, n_rows, n_rows): inverse Cholesky factors

    @property
    def names(self) -> tuple[str, ...]:
        return parameter_names(self.robot)

    @property
    def n_params(self) -> int:
        return len(self.names)

    def split(self, x):
        return split_parameters(self.robot, x)

    def branch_residuals(self, x, *, jacobian: bool = False):
        """g (T, m) in m, and optionally dg/dx (T, m, n)."""
        r = self.robot
        m, d = r.n_cables, r.n_drums
        da, db, dr, dl, phi = self.split(x)
        a = r.exit_points + da
        b = r.anchors + db
        E = exp_so3(phi)
        Rk = self.rotation_imu @ E  # (T, 3, 3)
        Rb = np.einsum("tij,mj->tmi", Rk, b)
        lk, u, _ = routed_lengths(r, self.log.position[:, None, :] + Rb, a)
        Rh = r.home_rotation
        l0, u0, _ = routed_lengths(r, r.home_position + b @ Rh.T, a)
        e, rp = r.loop_sign, r.pulley_radius
        radius = (r.drum_radius + dr)[r.drum_of_branch]
        rho = l0 + e * rp * r.home_alpha + dl + radius * self.drum_motion
        free = rho - e * rp * self.alpha_hat[:, None]
        k1 = 1.0 + self.strain_scale
        g = lk - free * k1
        if not jacobian:
            return g
        T = g.shape[0]
        J = np.zeros((T, m, self.n_params))
        idx = np.arange(m)
        for c in range(3):
            J[:, idx, 3 * idx + c] = -u[..., c] + u0[:, c] * k1
        Rtu = np.einsum("tij,tmi->tmj", Rk, u)  # R_k^T u
        Rtu0 = u0 @ Rh  # R_h^T u0
        for c in range(3):
            J[:, idx, 3 * m + 3 * idx + c] = Rtu[..., c] - Rtu0[:, c] * k1
        for j in range(d):
            on = r.drum_of_branch == j
            J[:, on, 6 * m + j] = -(self.drum_motion[:, on]) * k1[:, on]
        J[:, idx, 6 * m + d + idx] = -k1
        if self.has_imu:
            # d(R_k b)/dphi = -R_k [b]x J_r(phi)
            Jr = right_jacobian(phi)
            bx = np.stack([skew(bi) for bi in b])  # (m, 3, 3)
            M = -np.einsum("tmi,tij,mjk->tmk", u, Rk, bx) @ Jr
            J[..., 7 * m + d :] = M
        return g, J

    def residuals(self, x, *, jacobian: bool = False):
        """Whitened rows, flattened (T * n_rows,), and optionally their Jacobian."""
        out = self.branch_residuals(x, jacobian=jacobian)
        if not jacobian:
            y = np.einsum("rm,tm->tr", self.S, out)
            return np.einsum("trs,ts->tr", self.whiten, y).ravel()
        g, J = out
        y = np.einsum("rm,tm->tr", self.S, g)
        Jy = np.einsum("rm,tmn->trn", self.S, J)
        wy = np.einsum("trs,ts->tr", self.whiten, y).ravel()
        wJ = np.einsum("trs,tsn->trn", self.whiten, Jy).reshape(-1, self.n_params)
        return wy, wJ

    def rows(self, x) -> np.ndarray:
        """Unweighted rows (T, n_rows) in m: the length mismatch of each branch (or loop)."""
        return np.einsum("rm,tm->tr", self.S, self.branch_residuals(x))


def build_model(robot: Robot, log: RobotLog, noise: Noise = Noise()) -> CalibrationModel:
    """The rigid calibration model of ``log`` (see the module docstring).

    Parameters
    ----------
    robot : Robot
        The nominal robot.
    log : RobotLog
    noise : Noise
        Sensor noise for the weights.

    Raises
    ------
    InputError
        The log has no positions, or a rotating robot's log has no IMU orientation, or a
        measured pose puts an anchor on its exit pulley's swivel axis or inside its wheel.
    """
    if log.position is None:
        raise InputError(
            f"{log.source}: the rigid identification needs measured platform positions "
            f"(channels x, y, z); the log has {list(log.channels) or 'motor angles only'}"
        )
    T = log.n_samples
    has_imu = log.imu_rotation is not None
    if not has_imu and not robot.orientation_locked:
        raise InputError(
            f"{log.source}: {robot.name}'s platform turns ({robot.motion}): its log needs the "
            "IMU orientation (roll, pitch, yaw or qw, qx, qy, qz) beside the positions"
        )
    R_imu = log.imu_rotation if has_imu else np.broadcast_to(robot.home_rotation, (T, 3, 3))
    if robot.has_exit_pulleys:
        Rb = np.einsum("tij,mj->tmi", np.asarray(R_imu), robot.anchors)
        _, _, status = routed_lengths(robot, log.position[:, None, :] + Rb, robot.exit_points)
        bad = np.argwhere((status == Status.DEGENERATE) | (status == Status.NON_FINITE))
        if bad.size:
            k, i = bad[0]
            raise InputError(
                f"{log.source}: sample {k}: cable {robot.cable_names[i]}'s anchor is on its "
                "exit pulley's swivel axis or inside its wheel at the measured pose "
                f"({len(bad)} such branch-sample(s)): the routed length has no gradient "
                "there; drop those samples"
            )
    strain = (
        np.zeros((T, robot.n_cables)) if log.tensions is None else log.tensions / robot.stiffness
    )
    drum = (log.motor_angles @ robot.drum_from_motor.T)[:, robot.drum_of_branch]
    S, names = row_map(robot)
    pre = CalibrationModel(
        robot,
        log,
        np.asarray(R_imu),
        has_imu,
        strain,
        drum,
        np.zeros(T),
        S,
        names,
        np.broadcast_to(np.eye(S.shape[0]), (T, S.shape[0], S.shape[0])),
    )
    alpha = _alpha_estimate(pre)
    pre = CalibrationModel(
        robot, log, np.asarray(R_imu), has_imu, strain, drum, alpha, S, names, pre.whiten
    )
    W = _whitening(pre, noise)
    return CalibrationModel(
        robot, log, np.asarray(R_imu), has_imu, strain, drum, alpha, S, names, W
    )


def _alpha_estimate(model: CalibrationModel) -> np.ndarray:
    """The pulley angle from the loop's length difference at the nominal geometry (rigid)."""
    r = model.robot
    loop = np.flatnonzero(r.loop_sign)
    if loop.size != 2:
        return np.zeros(model.log.n_samples)
    g = model.branch_residuals(np.zeros(model.n_params))  # = l - rho at alpha_hat = 0
    i, j = loop
    e = r.loop_sign
    # g_i = l_i - rho_i; rho = l + e r_p alpha  =>  g_j - g_i = -(e_j - e_i) r_p alpha
    return -(g[:, j] - g[:, i]) / ((e[j] - e[i]) * r.pulley_radius)


def _whitening(model: CalibrationModel, noise: Noise) -> np.ndarray:
    """Inverse Cholesky factors of each sample's row covariance, (T, n_rows, n_rows)."""
    r, log = model.robot, model.log
    T, m = log.n_samples, r.n_cables
    Rb = np.einsum("tij,mj->tmi", model.rotation_imu, r.anchors)
    lk, u, _ = routed_lengths(r, log.position[:, None, :] + Rb, r.exit_points)
    k1 = 1.0 + model.strain_scale
    # encoders: dg/dtheta = -(1 + eps) r_d D[d(i), :]
    Dm = r.drum_from_motor[r.drum_of_branch] * r.branch_drum_radius[:, None]
    Eg = -k1[..., None] * Dm  # (T, m, k)
    C = noise.encoder**2 * Eg @ np.swapaxes(Eg, -1, -2)
    sp = (
        np.full((T, 3), noise.position)
        if log.position_sigma is None
        else np.asarray(log.position_sigma)
    )
    C += np.einsum("tmi,ti,tni->tmn", u, sp**2, u)
    if model.has_imu:
        bx = np.stack([skew(bi) for bi in r.anchors])
        G = -np.einsum("tmi,tij,mjk->tmk", u, model.rotation_imu, bx)
        C += noise.imu**2 * G @ np.swapaxes(G, -1, -2)
    if log.tensions is not None:
        free = lk / k1
        s = noise.tension * free / r.stiffness
        C += np.einsum("tm,mn->tmn", s**2, np.eye(m))
    Cy = np.einsum("rm,tmn,sn->trs", model.S, C, model.S)
    # A floor of 1e-12 of the trace keeps the factor finite for a noiseless row.
    Cy += 1e-12 * np.einsum("tii->t", Cy)[:, None, None] * np.eye(Cy.shape[-1])
    L = np.linalg.cholesky(Cy)
    return np.linalg.inv(L)
