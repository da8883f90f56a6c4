"""The equations of the forward kinematics with stretching or sagging cables and their
analytic Jacobian (the system of :mod:`cablekit.sag_forward`'s docstring): each catenary's
two spans from its exit point (or a fixed tangent point) to its anchor, and the platform's
equilibrium on the rows dual to its coordinates; the external wrench and its derivative in
the platform's rotation; the robot's scales; a Newton step applied to the state.
"""

from __future__ import annotations

import numpy as np

from .kernels.catenary import catenary_jacobian, catenary_length_derivatives, catenary_spans
from .kernels.catenary_pulley import free_spans
from .kernels.reference import lever_arms
from .model.robot import Robot
from .sag import cable_model_of
from .spatial import rotation_from_vector, skew
from .statics import external_wrench

__all__ = [
    "sag_fk_system",
    "equilibrium_rows",
]


def equilibrium_rows(robot: Robot) -> tuple[int, ...]:
    """Rows of the full 7-wrench dual to the robot's coordinates.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    tuple of int
        0-2 for x, y, z; 3-5 for the moments of roll, pitch, yaw (the twist's angular
        velocity) or of a planar body's angle about its normal; 6 for alpha. In the order
        of ``robot.coordinates``.
    """
    rows = []
    for c in robot.coordinates:
        if c in "xyz":
            rows.append("xyz".index(c))
        elif c == "alpha":
            rows.append(6)
        elif robot.motion == "planar":
            rows.append(3 + robot.plane_normal)
        else:
            rows.append(3 + ("roll", "pitch", "yaw").index(c))
    return tuple(rows)


def _model(robot: Robot, cable_model: str | None) -> str:

    return cable_model_of(robot, cable_model)


def _weights(robot: Robot, cm: str) -> tuple[np.ndarray, np.ndarray]:
    """w (N/m) and EA (N) per cable; ``elastic`` is the weightless catenary."""
    m = robot.n_cables
    if cm == "elastic":
        w = np.zeros(m)
    else:
        w = robot.linear_density * float(np.linalg.norm(robot.gravity))
    return np.asarray(w, dtype=float), np.asarray(robot.stiffness, dtype=float)


def _up(robot: Robot) -> np.ndarray:
    g = np.asarray(robot.gravity, dtype=float)
    n = float(np.linalg.norm(g))
    return np.array([0.0, 0.0, 1.0]) if n == 0.0 else -g / n


def _loop_term(robot: Robot) -> np.ndarray:
    """``e_i r_p`` per branch (m/rad); zeros without a loop."""
    if not robot.has_loop:
        return np.zeros(robot.n_cables)
    return robot.loop_sign * robot.pulley_radius


def _size(robot: Robot) -> float:
    """The robot's size: the largest extent of its exit points, at least 1 m (m)."""
    return max(float(np.ptp(robot.exit_points, axis=0).max()), 1.0)


def _geometry(robot: Robot, p, R, up, exits=None):
    """Lever arms r_i = R b_i, spans x_i, z_i and the horizontal units h_i (N, m), from
    the exit points, or from ``exits`` (N, m, 3) (the tangent points over exit pulleys)."""
    r = lever_arms(R, robot.anchors)
    x, z, h = free_spans(robot.exit_points if exits is None else exits, p[:, None, :] + r, up)
    return r, x, z, h


def _external(robot: Robot, R, gamma, wrench, pulley_load):
    """The external wrench on the 7 rows (N, 7) and its derivative in the platform's
    rotation (N, 7, 3): the weight's moment ``m (R c) x g`` and, with the pulley load on
    the environment, ``gamma R a``, both turn with R."""
    rows = list(robot.wrench_rows("full" if "full" in robot.static_models else None))
    we_rows = external_wrench(
        robot,
        R,
        gamma=gamma,
        wrench=wrench,
        pulley_load=pulley_load,
        model="full" if "full" in robot.static_models else None,
    )
    N = R.shape[0]
    we = np.zeros((N, 7))
    we[:, rows] = np.broadcast_to(we_rows, (N, len(rows)))
    dwe = np.zeros((N, 7, 3))
    F = robot.mass * np.asarray(robot.gravity, dtype=float)
    c = R @ robot.center_of_mass
    # d((R c) x F) / d omega = [F]x [R c]x  (d(R c) = omega x R c).
    dwe[:, 3:6, :] = skew(F) @ skew(c)
    mode = robot.pulley_load if pulley_load is None else pulley_load
    if robot.has_loop and mode == "environment":
        a = R @ robot.pulley.axis
        g = np.broadcast_to(np.asarray(gamma, dtype=float), (N,))
        dwe[:, 3:6, :] -= g[:, None, None] * skew(a)
    return we, dwe


def sag_fk_system(
    robot: Robot,
    paid_out,
    position,
    rotation,
    alpha,
    horizontal_forces,
    vertical_forces,
    *,
    cable_model: str | None = None,
    gamma=0.0,
    wrench=None,
    pulley_load: str | None = None,
    tangent_points=None,
):
    """The equations of the forward kinematics with sag and their Jacobian, unscaled.

    Parameters
    ----------
    robot : Robot
    paid_out : array_like, shape (N, m)
        Paid-out unstretched lengths rho_i (m).
    position : array_like, shape (N, 3)
        P (m).
    rotation : array_like, shape (N, 3, 3)
    alpha : array_like, shape (N,)
        Pulley angle (rad).
    horizontal_forces, vertical_forces : array_like, shape (N, m)
        H_i, V_i at the anchors (N).
    cable_model : {'elastic', 'catenary'}, optional
    gamma : array_like, shape (N,), optional
        Pulley moment (N m).
    wrench : array_like, shape (N, 6), optional
        Added force and moment about P (N, N m).
    pulley_load : {'platform', 'environment'}, optional
    tangent_points : array_like, shape (N, m, 3), optional
        The catenaries' upper ends, held fixed, instead of the exit points (the tangent
        points over exit pulleys, :mod:`cablekit.sag_forward_pulleys`; then ``paid_out``
        are the free catenaries' lengths) (m).

    Returns
    -------
    residual : ndarray, shape (N, 2 m + n_q)
        The span errors ``x_cat - x`` (m rows), ``z_cat - z`` (m rows) (m), then the
        equilibrium rows of :func:`equilibrium_rows` (N, N m).
    jacobian : ndarray, shape (N, 2 m + n_q, n_q + 2 m)
        Its derivative in ``[twist on the equilibrium rows, H_1..H_m, V_1..V_m]``: the
        twist is ``dp`` (m), ``d omega`` (rad, ``R <- exp([d omega]x) R``) and ``d alpha``
        (rad), each where the robot's coordinates move.
    """
    cm = _model(robot, cable_model)
    p = np.asarray(position, dtype=float)
    R = np.asarray(rotation, dtype=float)
    N = p.shape[0]
    rho = np.broadcast_to(np.asarray(paid_out, dtype=float), (N, robot.n_cables))
    a = np.broadcast_to(np.asarray(alpha, dtype=float), (N,))
    H = np.asarray(horizontal_forces, dtype=float)
    V = np.asarray(vertical_forces, dtype=float)
    w, EA = _weights(robot, "catenary" if cm == "straight" else cm)
    we, dwe = _external(robot, R, gamma, wrench, pulley_load)
    ex = None if tangent_points is None else np.asarray(tangent_points, dtype=float)
    up, rows = _up(robot), equilibrium_rows(robot)
    return _system(robot, rho, p, R, a, H, V, w, EA, we, dwe, up, rows, ex)


def _system(robot, rho, p, R, alpha, H, V, w, EA, we, dwe, up, rows, exits=None):
    """Residual (N, 2m + n) and Jacobian (N, 2m + n, n + 2m) (module docstring); the
    catenaries from ``exits`` (N, m, 3) where given, held fixed."""
    N, m = H.shape
    n = len(rows)
    s = _loop_term(robot)
    L0 = rho - s * alpha[:, None]
    r, x, z, h = _geometry(robot, p, R, up, exits)
    xc, zc = catenary_spans(H, V, L0, w, EA)
    Jc = catenary_jacobian(H, V, L0, w, EA)
    dxL, dzL = catenary_length_derivatives(H, V, L0, w, EA)
    f = H[..., None] * h + V[..., None] * up
    tau = np.hypot(H, V)
    g7 = we - np.concatenate(
        [f.sum(axis=1), np.cross(r, f).sum(axis=1), (s * tau).sum(axis=1)[:, None]], axis=-1
    )
    res = np.concatenate([xc - x, zc - z, g7[:, rows]], axis=-1)

    # Spans in the twist (7 columns): dd_i = dp - [r_i]x d omega; L0 in alpha.
    upb = np.broadcast_to(up, h.shape)
    Dx = np.zeros((N, m, 7))
    Dx[..., 0:3] = -h
    Dx[..., 3:6] = -np.cross(r, h)
    Dx[..., 6] = -dxL * s
    Dz = np.zeros((N, m, 7))
    Dz[..., 0:3] = -upb
    Dz[..., 3:6] = -np.cross(r, upb)
    Dz[..., 6] = -dzL * s
    # Equilibrium in the twist: dh_i = M_i dd_i with M_i = (P_h - h h^T) / x_i.
    Ph = np.eye(3) - np.outer(up, up)
    with np.errstate(divide="ignore", invalid="ignore"):
        M = (Ph - h[..., :, None] * h[..., None, :]) / np.where(x > 0, x, np.inf)[..., None, None]
    HM = H[..., None, None] * M  # d f_i / d d_i
    Sr = skew(r)  # [r_i]x
    Dg = np.zeros((N, 7, 7))
    Dg[:, 0:3, 0:3] = -HM.sum(axis=1)
    Dg[:, 0:3, 3:6] = (HM @ Sr).sum(axis=1)
    Dg[:, 3:6, 0:3] = -(Sr @ HM).sum(axis=1)
    Dg[:, 3:6, 3:6] = (Sr @ HM @ Sr).sum(axis=1) - (skew(f) @ Sr).sum(axis=1)
    Dg[:, :, 3:6] += dwe
    # Equilibrium in the end forces.
    with np.errstate(divide="ignore", invalid="ignore"):
        cos = np.where(tau > 0, H / tau, 0.0)
        sin = np.where(tau > 0, V / tau, 0.0)
    GH = -np.concatenate([h, np.cross(r, h), (s * cos)[..., None]], axis=-1)  # (N, m, 7)
    GV = -np.concatenate([upb, np.cross(r, upb), (s * sin)[..., None]], axis=-1)
    K = 2 * m + n
    J = np.zeros((N, K, K))
    idx = np.arange(m)
    J[:, :m, :n] = Dx[..., rows]
    J[:, m : 2 * m, :n] = Dz[..., rows]
    J[:, idx, n + idx] = Jc[..., 0, 0]
    J[:, idx, n + m + idx] = Jc[..., 0, 1]
    J[:, m + idx, n + idx] = Jc[..., 1, 0]
    J[:, m + idx, n + m + idx] = Jc[..., 1, 1]
    J[:, 2 * m :, :n] = Dg[:, rows][:, :, rows]
    J[:, 2 * m :, n : n + m] = np.swapaxes(GH[..., rows], -1, -2)
    J[:, 2 * m :, n + m :] = np.swapaxes(GV[..., rows], -1, -2)
    return res, J


def _apply(p, R, alpha, H, V, step, rows, m):
    """The state moved by a step ``[twist on rows, dH, dV]`` (N, n + 2m)."""
    n = len(rows)
    tw = np.zeros((step.shape[0], 7))
    tw[:, list(rows)] = step[:, :n]
    Rn = rotation_from_vector(tw[:, 3:6]) @ R
    return p + tw[:, 0:3], Rn, alpha + tw[:, 6], H + step[:, n : n + m], V + step[:, n + m :]
