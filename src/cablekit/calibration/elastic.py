"""The elastic calibration model: the platform's pose predicted from the motor angles through
the elastic static equilibrium, against the IMU (and, when logged, the measured positions).

For sample k the motors give the paid-out lengths through the transmission of the corrected
robot (as in :mod:`cablekit.calibration.model`),

    rho_ki = l0_i + e_i r_p alpha_home + dl_i + (r_d + dr_d) (D theta_k)_d,

and the platform settles where the generalised force of the elastic cables and gravity
vanishes (:mod:`cablekit.simulation.equilibrium`, the simulation's model):

    w(q_k; a + da, b + db, rho_k) = 0,    q_k = (p_k, R_k, alpha_k).

The IMU is predicted to read ``R_k exp([phi]x)^T``. Rows per sample: the orientation
mismatch ``e_k = vee(skew(M_k))`` with ``M_k = R_k exp([phi]x)^T R_imu,k^T`` (rad, about the
axes of F0; zero when prediction and IMU agree) and, when positions are logged,
``p_k - p_measured`` (m).

Jacobian by the implicit-function theorem: with ``K = -dw/dq`` the stiffness matrix at the
equilibrium (:func:`cablekit.simulation.stiffness.stiffness_matrix`, on
``[dp; dtheta; dalpha]``, dtheta a small rotation about F0's axes),

    dq/dx = K^-1 dw/dx,

where ``dw/dx`` is the analytic derivative of the cables' generalised force with respect to
the exit points, the anchors and the paid-out lengths (:func:`wrench_partials`), and
``de = (tr(M) I - M) / 2 (dtheta - R_k J_r(phi) dphi)``.

The equilibria are solved for all samples at once by Newton steps from the previous
solution (a least-squares step moves the parameters a little); a sample whose Newton
iteration does not settle falls back to the damped search of
:func:`cablekit.simulation.equilibrium.static_equilibrium`.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..kinematics import forward_kinematics
from ..model.robot import Robot
from ..simulation.equilibrium import static_equilibrium
from ..simulation.stiffness import generalized_forces, routed_hessians, stiffness_matrix
from ..spatial import rotation_from_vector
from .logs import RobotLog
from .model import Noise, exp_so3, right_jacobian, routed_lengths
from .parameters import parameter_names, split_parameters

__all__ = ["ElasticModel", "build_elastic_model", "wrench_partials"]

TOLERANCE = 1e-10
"""Equilibrium tolerance on the generalised force, relative to the weight (and weight x
platform size for moments): far below what the IMU resolves."""


def wrench_partials(robot: Robot, position, rotation, alpha, *, paid_out):
    """Derivatives of the cables' generalised force with respect to the geometry.

    The generalised force is that of :func:`cablekit.simulation.stiffness.generalized_forces`
    (force, moment about P in F0, pulley torque); gravity does not depend on the geometry.
    Slack branches contribute nothing.

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (T, 3)
        P in F0 (m).
    rotation : array_like, shape (T, 3, 3)
        The platform's orientation.
    alpha : array_like, shape (T,)
        Pulley angle (rad).
    paid_out : array_like, shape (T, m)
        Paid-out lengths rho_i (m).

    Returns
    -------
    d_exit : ndarray (T, 7, m, 3)
        dw / da_i (N/m, N m/m, N m/m).
    d_anchor : ndarray (T, 7, m, 3)
        dw / db_i, anchors in F1.
    d_rho : ndarray (T, 7, m)
        dw / drho_i.
    """
    p = np.asarray(position, dtype=float)
    R = np.asarray(rotation, dtype=float)
    al = np.asarray(alpha, dtype=float)
    rho = np.asarray(paid_out, dtype=float)
    EA = robot.stiffness
    e_rp = robot.loop_sign * robot.pulley_radius
    c = np.einsum("tij,mj->tmi", R, robot.anchors)  # lever R b_i
    if robot.has_exit_pulleys:
        # The routed length depends on B - A only (fixed swivel axes and wheel radii): its
        # gradient is the free direction t and its Hessian H = dt/dB for both points.
        u, ln, H = routed_hessians(robot, p[:, None, :] + c)
    else:
        v = p[:, None, :] + c - robot.exit_points
        ln = np.linalg.norm(v, axis=-1)
        u = v / ln[..., None]
        H = (np.eye(3) - u[..., :, None] * u[..., None, :]) / ln[..., None, None]
    L = rho - e_rp * al[:, None]
    taut = ln > L
    tau = np.where(taut, EA * (ln - L) / L, 0.0)
    # tension and pulley term g = tau (1 + s / 2L) = EA (l^2 / L^2 - 1) / 2
    t_l = np.where(taut, EA / L, 0.0)
    t_L = np.where(taut, -EA * ln / L**2, 0.0)
    g_l = np.where(taut, EA * ln / L**2, 0.0)
    g_L = np.where(taut, -EA * ln**2 / L**3, 0.0)
    f = -tau[..., None] * u  # (T, m, 3)

    def response(dv, dc, dL):
        # dv, dc: (T, m, 3, k) changes of the branch vector and the lever; dL: (T, m, k)
        dl = np.einsum("tmi,tmik->tmk", u, dv)
        du = np.einsum("tmij,tmjk->tmik", H, dv)
        dtau = t_l[..., None] * dl + t_L[..., None] * dL
        df = -dtau[..., None, :] * u[..., None] - tau[..., None, None] * du
        dm = np.cross(dc, f[..., None], axis=-2) + np.cross(c[..., None], df, axis=-2)
        dq = -e_rp[None, :, None] * (g_l[..., None] * dl + g_L[..., None] * dL)
        out = np.zeros((p.shape[0], 7) + dl.shape[1:])
        out[:, 0:3] = np.moveaxis(df, 2, 1)
        out[:, 3:6] = np.moveaxis(dm, 2, 1)
        if robot.has_loop:
            out[:, 6] = dq
        return out

    T, m = rho.shape
    eye = np.broadcast_to(np.eye(3), (T, m, 3, 3))
    zero = np.zeros((T, m, 3, 3))
    d_exit = response(-eye, zero, np.zeros((T, m, 3)))
    Rm = np.broadcast_to(R[:, None], (T, m, 3, 3))
    d_anchor = response(Rm, Rm, np.zeros((T, m, 3)))
    d_rho = response(np.zeros((T, m, 3, 1)), np.zeros((T, m, 3, 1)), np.ones((T, m, 1)))[..., 0]
    return d_exit, d_anchor, d_rho


def _scale(robot: Robot) -> np.ndarray:
    w = robot.mass * np.linalg.norm(robot.gravity)
    size = max(float(np.max(np.abs(robot.anchors))), 1e-3)
    rp = robot.pulley_radius if robot.has_loop else 1.0
    return np.array([w, w, w, w * size, w * size, w * size, w * rp])


class ElasticModel:
    """The elastic model of one log for one robot (see the module docstring).

    It keeps the last equilibria as the start of the next solve; otherwise it is fixed
    at construction.
    """

    def __init__(self, robot: Robot, log: RobotLog, noise: Noise, start=None):
        robot.require("the elastic calibration model", "stiffness")
        if log.imu_rotation is None and log.position is None:
            raise InputError(
                f"{log.source}: the elastic identification needs the IMU orientation (roll, "
                "pitch, yaw or qw, qx, qy, qz) or measured positions (x, y, z); the log has "
                "motor angles only"
            )
        self.robot = robot
        self.log = log
        self.has_imu = log.imu_rotation is not None
        self.has_position = log.position is not None
        self.n_dof = 7 if robot.has_loop else 6
        self.drum_motion = (log.motor_angles @ robot.drum_from_motor.T)[:, robot.drum_of_branch]
        names = []
        if self.has_imu:
            names += ["imu.x", "imu.y", "imu.z"]
        if self.has_position:
            names += ["x", "y", "z"]
        self.row_names = tuple(names)
        self._start = None
        self._cache = None
        self._guess = None
        if start is not None:
            guess = np.asarray(start, dtype=float)
            if guess.shape != (log.n_samples, 3):
                raise InputError(
                    f"start: expected shape ({log.n_samples}, 3) (m), got {guess.shape}"
                )
            self._guess = guess
        self.whiten = np.broadcast_to(np.eye(len(names)), (log.n_samples, len(names), len(names)))
        self.whiten = self._whitening(noise)

    # ---------------------------------------------------------------- geometry
    @property
    def names(self) -> tuple[str, ...]:
        return parameter_names(self.robot)

    @property
    def n_params(self) -> int:
        return len(self.names)

    def split(self, x):
        return split_parameters(self.robot, x)

    def geometry(self, x):
        """The corrected robot and the paid-out lengths (T, m) of every sample."""
        r = self.robot
        da, db, dr, dl, _ = self.split(x)
        actual = r.replace(
            exit_points=r.exit_points + da, anchors=r.anchors + db, drum_radius=r.drum_radius + dr
        )
        l0, _, _ = routed_lengths(
            r, r.home_position + (r.anchors + db) @ r.home_rotation.T, r.exit_points + da
        )
        radius = (r.drum_radius + dr)[r.drum_of_branch]
        rho = l0 + r.loop_sign * r.pulley_radius * r.home_alpha + dl + radius * self.drum_motion
        return actual, rho

    def _initial(self, rho):
        r, T = self.robot, self.log.n_samples
        R = np.tile(np.eye(3), (T, 1, 1))
        if self._guess is not None:
            p = self._guess.copy()
        elif self.has_position:
            p = np.array(self.log.position, dtype=float)
        else:
            # The nominal rigid pose of the motor angles, 1 mm lower: there every branch
            # that pulls up is stretched, so the stiffness is not zero (at the rigid pose
            # itself every branch is exactly unstretched).
            fk = forward_kinematics(r, self.log.motor_angles, cable_model="straight")
            p = np.where(fk.success[:, None], fk.position, r.home_position)
            p = p - np.array([0.0, 0.0, 1e-3])
            if fk.rotation is not None:
                R = np.where(fk.success[:, None, None], fk.rotation, R)
        e = r.loop_sign
        if r.has_loop:
            # Under translation the loop's branches keep their lengths: the pulley turns by
            # the difference of what its drums paid out.
            a = r.home_alpha + (rho - r.home_paid_out) @ e / (r.pulley_radius * (e @ e))
        else:
            a = np.zeros(T)
        return p, R, np.asarray(a, dtype=float)

    def equilibria(self, x):
        """Positions (T, 3), rotations (T, 3, 3), pulley angles (T,), stiffness (T, 7, 7)
        and a converged flag (T,) at the parameters ``x``."""
        x = np.asarray(x, dtype=float)
        if self._cache is not None and np.array_equal(self._cache[0], x):
            return self._cache[1]
        actual, rho = self.geometry(x)
        # Newton from the last solution (or the first guess); the damped search where it
        # does not settle.
        p, R, a = self._initial(rho) if self._start is None else (np.array(v) for v in self._start)
        p, R, a, ok = self._newton(actual, rho, p, R, a)
        for k in np.flatnonzero(~ok):
            eq = static_equilibrium(
                actual,
                rho[k],
                initial_position=p[k],
                initial_rotation=R[k],
                initial_alpha=a[k],
                tolerance=TOLERANCE,
            )
            p[k], R[k], a[k], ok[k] = eq.position, eq.rotation, eq.alpha, eq.success
        K = stiffness_matrix(actual, p, R, a, paid_out=rho)
        out = (p, R, a, K, ok, actual, rho)
        if ok.all():
            self._start = (p, R, a)
        self._cache = (x.copy(), out)
        return out

    def _newton(self, actual, rho, p, R, a, iterations: int = 8):
        n = self.n_dof
        scale = _scale(actual)[:n]
        ok = np.zeros(len(a), dtype=bool)
        for _ in range(iterations):
            w = generalized_forces(actual, p, R, a, paid_out=rho)[:, :n]
            ok = np.max(np.abs(w / scale), axis=1) < TOLERANCE
            if ok.all():
                break
            go = ~ok
            K = stiffness_matrix(actual, p[go], R[go], a[go], paid_out=rho[go])[:, :n, :n]
            try:
                step = np.linalg.solve(K, w[go][..., None])[..., 0]
            except np.linalg.LinAlgError:
                break
            big = (np.abs(step[:, 0:3]).max(axis=1) > 0.05) | (
                np.abs(step[:, 3:n]).max(axis=1) > 0.2
            )
            if big.any():
                # Far from the last solution: leave those to the damped search.
                step[big] = 0.0
            idx = np.flatnonzero(go)
            p[idx] += step[:, 0:3]
            R[idx] = rotation_from_vector(step[:, 3:6]) @ R[idx]
            if n == 7:
                a[idx] += step[:, 6]
            # Newton keeps the rotation orthonormal up to round-off; re-orthonormalise.
            U, _, Vt = np.linalg.svd(R[idx])
            R[idx] = U @ Vt
        w = generalized_forces(actual, p, R, a, paid_out=rho)[:, :n]
        ok = np.max(np.abs(w / scale), axis=1) < TOLERANCE
        return p, R, a, ok

    def converged(self, x) -> np.ndarray:
        """Whether the equilibrium of each sample was found, (T,) of bool."""
        return self.equilibria(x)[4]

    # ---------------------------------------------------------------- rows
    def _rows(self, x, *, jacobian: bool):
        p, R, a, K, ok, actual, rho = self.equilibria(x)
        _, _, _, _, phi = self.split(x)
        E = exp_so3(phi)
        parts = []
        if self.has_imu:
            M = R @ E.T @ np.swapaxes(self.log.imu_rotation, -1, -2)
            S = 0.5 * (M - np.swapaxes(M, -1, -2))
            parts.append(np.stack([S[:, 2, 1], S[:, 0, 2], S[:, 1, 0]], axis=-1))
        if self.has_position:
            parts.append(p - self.log.position)
        y = np.concatenate(parts, axis=-1)
        if not jacobian:
            return y
        dq, dq_rho = self.pose_derivatives(x)
        r = self.robot
        m, d = r.n_cables, r.n_drums
        blocks, blocks_rho = [], []
        if self.has_imu:
            tr = np.trace(M, axis1=-2, axis2=-1)
            N = 0.5 * (tr[:, None, None] * np.eye(3) - M)
            Jq = np.einsum("tij,tjn->tin", N, dq[:, 3:6])
            Jq[..., 7 * m + d :] = -N @ R @ right_jacobian(phi)
            blocks.append(Jq)
            blocks_rho.append(np.einsum("tij,tjn->tin", N, dq_rho[:, 3:6]))
        if self.has_position:
            blocks.append(dq[:, 0:3])
            blocks_rho.append(dq_rho[:, 0:3])
        return y, np.concatenate(blocks, axis=1), np.concatenate(blocks_rho, axis=1)

    def pose_derivatives(self, x):
        """d q / d x (T, 7, n) and d q / d rho (T, 7, m) at the equilibria of ``x``
        (implicit-function theorem; q = [p; rotation about F0's axes; alpha])."""
        p, R, a, K, ok, actual, rho = self.equilibria(x)
        r = self.robot
        m, d, n = r.n_cables, r.n_drums, self.n_dof
        _, db, dr, _, _ = self.split(x)
        d_exit, d_anchor, d_rho = wrench_partials(actual, p, R, a, paid_out=rho)
        # rho depends on the home lengths l0(a, b), the drum radii and the offsets.
        _, u0, _ = routed_lengths(
            r, r.home_position + (r.anchors + db) @ r.home_rotation.T, actual.exit_points
        )
        T = p.shape[0]
        W = np.zeros((T, 7, self.n_params))
        W[..., : 3 * m] = (d_exit - d_rho[..., None] * u0).reshape(T, 7, 3 * m)
        W[..., 3 * m : 6 * m] = (d_anchor + d_rho[..., None] * (u0 @ r.home_rotation)).reshape(
            T, 7, 3 * m
        )
        for j in range(d):
            on = r.drum_of_branch == j
            W[..., 6 * m + j] = np.einsum("tqm,tm->tq", d_rho[..., on], self.drum_motion[:, on])
        W[..., 6 * m + d : 7 * m + d] = d_rho
        Kn = K[:, :n, :n]
        dq = np.zeros((T, 7, self.n_params))
        dq[:, :n] = np.linalg.solve(Kn, W[:, :n])
        dq_rho = np.zeros((T, 7, m))
        dq_rho[:, :n] = np.linalg.solve(Kn, d_rho[:, :n])
        return dq, dq_rho

    def branch_rows(self, x, *, jacobian: bool = False):
        """Unweighted rows (T, r) (rad, m) and optionally their Jacobian (T, r, n)."""
        out = self._rows(x, jacobian=jacobian)
        return out[:2] if jacobian else out

    def rows(self, x) -> np.ndarray:
        """Unweighted rows (T, r): the orientation mismatch (rad) and position mismatch (m)."""
        return self._rows(x, jacobian=False)

    def residuals(self, x, *, jacobian: bool = False):
        """Whitened rows, flattened (T * r,), and optionally their Jacobian."""
        if not jacobian:
            y = self._rows(x, jacobian=False)
            return np.einsum("trs,ts->tr", self.whiten, y).ravel()
        y, J, _ = self._rows(x, jacobian=True)
        wy = np.einsum("trs,ts->tr", self.whiten, y).ravel()
        wJ = np.einsum("trs,tsn->trn", self.whiten, J).reshape(-1, self.n_params)
        return wy, wJ

    def position_rows(self, x) -> np.ndarray:
        """d p / d x (T * 3, n), whitened by ``noise.position``: the rows that logged
        positions would add (for saying what would make a combination observable)."""
        dq, _ = self.pose_derivatives(x)
        return dq[:, 0:3].reshape(-1, self.n_params)

    def _whitening(self, noise: Noise) -> np.ndarray:
        """Inverse Cholesky factors of each sample's row covariance at the nominal robot:
        the IMU (isotropic), the positions, and the encoders through the equilibrium."""
        r, log = self.robot, self.log
        T, nr = log.n_samples, len(self.row_names)
        _, _, G_rho = self._rows(np.zeros(self.n_params), jacobian=True)
        Dm = r.drum_from_motor[r.drum_of_branch] * r.branch_drum_radius[:, None]  # (m, k)
        G = G_rho @ Dm  # rows per motor angle
        C = noise.encoder**2 * G @ np.swapaxes(G, -1, -2)
        k = 0
        if self.has_imu:
            C[:, 0:3, 0:3] += noise.imu**2 * np.eye(3)
            k = 3
        if self.has_position:
            sp = (
                np.full((T, 3), noise.position)
                if log.position_sigma is None
                else np.asarray(log.position_sigma)
            )
            C[:, k : k + 3, k : k + 3] += np.einsum("ti,ij->tij", sp**2, np.eye(3))
        L = np.linalg.cholesky(C + 1e-18 * np.eye(nr))
        return np.linalg.inv(L)


def build_elastic_model(
    robot: Robot, log: RobotLog, noise: Noise | None = None, *, start=None
) -> ElasticModel:
    """The elastic calibration model of ``log`` (see the module docstring).

    Parameters
    ----------
    robot : Robot
        The nominal robot.
    log : RobotLog
        With the IMU orientation, measured positions, or both.
    noise : Noise, optional
        Sensor noise for the weights (default :class:`Noise`).
    start : array_like, shape (T, 3), optional
        Where the first equilibrium search of each sample starts (m): default the logged
        positions, else the home position.

    Raises
    ------
    InputError
        A log with neither the IMU nor positions, a robot without cable stiffness.
    """
    return ElasticModel(robot, log, Noise() if noise is None else noise, start)
