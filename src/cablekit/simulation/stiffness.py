"""Stiffness, mass matrix, natural frequencies and tilt compliance of the elastic robot.

Coordinates of every matrix here (7,): ``dx = [dp; dtheta; dalpha]``, the displacement of P
in F0, a small rotation of the platform about axes of F0 (``R -> exp([dtheta]x) R``) and the
pulley angle; moments are taken about P. The stiffness is ``K = -dw/dx`` with ``w`` the
generalised force of the cables, gravity and the pulley load at rest (design section 7):

    K = J~^T diag(k) J~ + sum_i tau_i K_g,i + K_gravity,

with ``k_i = EA / L_i`` for taut branches (0 for slack ones), ``J`` the exact Jacobian
(rows ``[u_i, (R b_i) x u_i, e_i r_p]``) whose alpha column is multiplied by
``l_i / L_i = 1 + eps_i`` in ``J~`` (the exact derivative of the strain-energy model of
:mod:`cablekit.simulation.dynamics`; design §7 is its zero-strain limit), and per branch
(``P_i = I - u_i u_i^T``, ``b = R b_i``, ``[.]x`` the cross-product matrix)::

    K_g,i = [[P_i / l_i,         -P_i [b]x / l_i                 ],
             [[b]x P_i / l_i,    [u_i]x [b]x - [b]x P_i [b]x / l_i]]   (alpha rows zero)

``K_gravity`` has the rotation block ``-m [g]x [R c]x`` (zero when c = 0) and an
``environment`` pulley load adds ``gamma [R n]x`` to it. K is symmetric at an equilibrium.

Over swivel pulleys at the exits (docs/cable-models.md) the stretch acts on the whole
routed length ``l_i = r beta + L_f`` (the cable slides over the wheel: one tension along the
wrap and the free segment), the force acts along the unit free segment ``t_i`` from the
tangent point, and ``P_i / l_i`` in ``K_g,i`` becomes the Hessian of the routed length in
the anchor point, ``H_i = p p^T / L_f + (t . e / h) n n^T`` (``n`` the wheel plane's normal,
``p = n x t``, ``e`` the swivel direction, ``h`` the anchor's distance from the swivel axis;
:mod:`cablekit.trajectory.joint_space`): ``K_g,i = [[H, -H [b]x], [[b]x H, [t]x [b]x -
[b]x H [b]x]]``. A branch whose routed geometry is degenerate (anchor on the swivel axis or
inside the wheel) has no Hessian there: its geometric term is left out.

With ``cable_model="catenary"`` (and ``paid_out``) the cables' part is the elastic
catenary's tangent stiffness, :func:`cablekit.simulation.catenary.stiffness_matrix`
(``dF/dB`` from the analytic Jacobian of the spans, and the pulley's row from ``dF/dL``
and ``dmu/dL``); gravity and the load terms are the same.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, ShapeError
from ..kernels import reference as core
from ..kernels.pulley import exit_pulley_geometry
from ..kernels.status import Status
from ..model.robot import Robot
from ..results import Result, jsonable, new_axes
from ..spatial import as_vectors, skew
from . import catenary
from .catenary import check_catenary
from .dynamics import body_inertia

__all__ = [
    "branch_forces",
    "generalized_forces",
    "stiffness_matrix",
    "mass_matrix",
    "ModalResult",
    "modal_analysis",
]


@dataclass(frozen=True)
class BranchForces:
    """Elastic branch quantities at rest (batch shape ``...``).

    Attributes
    ----------
    unit_vectors : (..., m, 3); lengths, free_lengths, stretch, tensions, transport : (..., m);
    lever : (..., m, 3) ``R b_i`` (m); taut : (..., m) bool.
    """

    unit_vectors: np.ndarray
    lengths: np.ndarray
    free_lengths: np.ndarray
    stretch: np.ndarray
    tensions: np.ndarray
    transport: np.ndarray
    lever: np.ndarray
    taut: np.ndarray


def _rotation(rotation, batch):
    if rotation is None:
        return np.broadcast_to(np.eye(3), batch + (3, 3))
    R = np.asarray(rotation, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise ShapeError(f"rotation: expected shape (..., 3, 3), got {R.shape}")
    return R


def branch_forces(robot: Robot, position, rotation=None, alpha=0.0, *, paid_out) -> BranchForces:
    """Lengths, stretches and elastic tensions (no damping: the robot at rest).

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P (m).
    rotation : array_like, shape (..., 3, 3), optional
    alpha : array_like, shape (...)
        Pulley angle (rad).
    paid_out : array_like, shape (..., m)
        Paid-out lengths rho_i commanded by the drums (m); the free lengths are
        ``L_i = rho_i - e_i r_p alpha``.
    """
    robot.require("the elastic cable model", "stiffness")
    p = as_vectors(position, "position")
    rho = np.asarray(paid_out, dtype=float)
    if rho.shape[-1:] != (robot.n_cables,):
        raise ShapeError(f"paid_out: expected shape (..., {robot.n_cables}), got {rho.shape}")
    a = np.asarray(alpha, dtype=float)
    batch = np.broadcast_shapes(p.shape[:-1], rho.shape[:-1], a.shape)
    R = _rotation(rotation, batch)
    lever = np.einsum("...ij,mj->...mi", R, robot.anchors)
    if robot.has_exit_pulleys:
        u, length, _ = routed_hessians(robot, p[..., None, :] + lever)
    else:
        d = p[..., None, :] + lever - robot.exit_points
        length = np.linalg.norm(d, axis=-1)
        u = d / np.where(length > 0, length, 1.0)[..., None]
    L = rho - robot.loop_sign * robot.pulley_radius * a[..., None]
    if np.any(L <= 0):
        raise InputError("paid_out: free lengths must be positive (a drum paid in too far)")
    s = length - L
    taut = s > 0
    te = np.where(taut, robot.stiffness * s / L, 0.0)
    return BranchForces(u, length, L, s, te, np.where(taut, 0.5 * te * s / L, 0.0), lever, taut)


def _outer(a, b):
    return a[..., :, None] * b[..., None, :]


def routed_hessians(robot: Robot, anchor_points):
    """Free directions, routed lengths and length Hessians over the exit pulleys.

    Parameters
    ----------
    robot : Robot
    anchor_points : array_like, shape (..., m, 3)
        ``B_i = p + R b_i`` in F0 (m).

    Returns
    -------
    t : ndarray (..., m, 3)
        Unit free segments (zero where degenerate).
    length : ndarray (..., m)
        Routed lengths ``r beta + L_f`` (m).
    H : ndarray (..., m, 3, 3)
        ``d t / d B`` (1/m), the Hessian of the length (module docstring); ``(I - t t^T) / l``
        for a straight branch; zero where degenerate.
    """
    B = np.asarray(anchor_points, dtype=float)
    g = exit_pulley_geometry(
        B,
        robot.exit_points,
        robot.exit_pulley_axis,
        robot.exit_pulley_radius,
        robot.exit_pulley_max_wrap,
    )
    t, lf, e = g.free_unit, g.free_lengths, g.swivel_direction
    axis = robot.exit_pulley_axis
    d = B - robot.exit_points
    h = np.linalg.norm(d - np.einsum("...mi,mi->...m", d, axis)[..., None] * axis, axis=-1)
    n = np.cross(axis, e)
    q = np.cross(n, t)
    live = (g.status != Status.DEGENERATE) & (g.status != Status.NON_FINITE) & (lf > 0)
    pulley = robot.exit_pulley_radius > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        routed = _outer(q, q) / lf[..., None, None] + (np.einsum("...i,...i->...", t, e) / h)[
            ..., None, None
        ] * _outer(n, n)
        straight = (np.eye(3) - _outer(t, t)) / lf[..., None, None]
    H = np.where(pulley[:, None, None], routed, straight)
    H = np.where(live[..., None, None], H, 0.0)
    return t, g.lengths, H


def _catenary(robot: Robot, cable_model) -> bool:
    """Whether a call models catenary branches (checked: the model, the stiffness)."""
    if cable_model == "straight":
        return False

    return check_catenary(robot, cable_model) == "catenary"


def _load_terms(robot: Robot, R, gamma, pulley_load):
    load = robot.pulley_load if pulley_load is None else pulley_load
    if load not in ("platform", "environment"):
        raise InputError(f"pulley_load: expected 'platform' or 'environment', got {load!r}")
    n = R @ (robot.pulley.axis if robot.pulley is not None else np.array([0.0, 0.0, 1.0]))
    return load == "environment", n


def generalized_forces(
    robot: Robot,
    position,
    rotation=None,
    alpha=0.0,
    *,
    paid_out,
    gamma=0.0,
    pulley_load=None,
    cable_model: str = "straight",
) -> np.ndarray:
    """Generalised force at rest ``w = [F; M_P; Q_alpha]`` of cables, gravity and load.

    Parameters
    ----------
    robot : Robot
    position, rotation, alpha, paid_out
        See :func:`branch_forces`.
    gamma : float
        Pulley load (N m).
    pulley_load : {'platform', 'environment'}, optional
    cable_model : {'straight', 'elastic', 'catenary'}
        The straight spring (``straight``, ``elastic``) or the elastic catenary
        (:mod:`cablekit.simulation.catenary`); None: the robot's.

    Returns
    -------
    ndarray, shape (..., 7)
        Force (N), moment about P in F0 (N m), pulley torque (N m). Zero at an equilibrium.
    """
    if _catenary(robot, cable_model):
        R = _rotation(rotation, as_vectors(position, "position").shape[:-1])
        env, n = _load_terms(robot, R, gamma, pulley_load)
        return catenary.generalized_forces(
            robot, position, rotation, alpha, paid_out, gamma, env, n
        )[0]
    bf = branch_forces(robot, position, rotation, alpha, paid_out=paid_out)
    R = _rotation(rotation, bf.lengths.shape[:-1])
    f = -bf.tensions[..., None] * bf.unit_vectors
    out = np.zeros(bf.lengths.shape[:-1] + (7,))
    out[..., 0:3] = f.sum(axis=-2) + robot.mass * robot.gravity
    com = R @ robot.center_of_mass
    out[..., 3:6] = np.cross(bf.lever, f).sum(axis=-2) + np.cross(com, robot.mass * robot.gravity)
    if robot.has_loop:
        e = robot.loop_sign * robot.pulley_radius
        out[..., 6] = -np.einsum("m,...m->...", e, bf.tensions + bf.transport) + gamma
        env, n = _load_terms(robot, R, gamma, pulley_load)
        if env:
            out[..., 3:6] += gamma * n
    return out


def stiffness_matrix(
    robot: Robot,
    position,
    rotation=None,
    alpha=0.0,
    *,
    paid_out=None,
    tensions=None,
    gamma=0.0,
    pulley_load=None,
    gravity: bool = True,
    cable_model: str = "straight",
) -> np.ndarray:
    """Stiffness matrix ``K = -dw/dx`` on ``[dp; dtheta; dalpha]`` (module docstring).

    Give either the drums' paid-out lengths (the exact elastic model: the tensions follow
    from the stretch, slack branches contribute nothing) or the tensions of a static solution
    (design §7 as written: ``k_i = EA / l_i``, every branch taut).

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    rotation : array_like, shape (..., 3, 3), optional
    alpha : array_like, shape (...)
        Pulley angle (rad).
    paid_out : array_like, shape (..., m), optional
    tensions : array_like, shape (..., m), optional
        (N).
    gamma : float
        Pulley load, used only in the ``environment`` form (N m).
    pulley_load : {'platform', 'environment'}, optional
    gravity : bool
        Include the gravity term (non-zero only with an offset centre of mass).
    cable_model : {'straight', 'elastic', 'catenary'}
        With ``paid_out``: the straight spring (``straight``, ``elastic``) or the elastic
        catenary's tangent stiffness (:mod:`cablekit.simulation.catenary`, from the
        analytic Jacobian of its spans); None: the robot's. ``tensions`` are always
        straight branches.

    Returns
    -------
    ndarray, shape (..., 7, 7)
        Rows/columns x, y, z (N/m), rotation (N m/rad), alpha.
    """
    robot.require("the stiffness matrix", "stiffness")
    if (paid_out is None) == (tensions is None):
        raise InputError("give exactly one of paid_out (elastic model) or tensions")
    p = as_vectors(position, "position")
    if paid_out is not None and _catenary(robot, cable_model):
        K, cb = catenary.stiffness_matrix(robot, p, rotation, alpha, paid_out)
        R = _rotation(rotation, cb.tension.shape[:-1])
        return _platform_terms(robot, K, R, gamma, pulley_load, gravity)
    if paid_out is not None:
        bf = branch_forces(robot, p, rotation, alpha, paid_out=paid_out)
        u, length, lever, tau = bf.unit_vectors, bf.lengths, bf.lever, bf.tensions
        k = np.where(bf.taut, robot.stiffness / bf.free_lengths, 0.0)
        factor = np.where(bf.taut, length / bf.free_lengths, 1.0)
    else:
        tau = np.asarray(tensions, dtype=float)
        if tau.shape[-1:] != (robot.n_cables,):
            raise ShapeError(f"tensions: expected shape (..., {robot.n_cables}), got {tau.shape}")
        batch = np.broadcast_shapes(p.shape[:-1], tau.shape[:-1])
        R = _rotation(rotation, batch)
        lever = np.einsum("...ij,mj->...mi", R, robot.anchors)
        if robot.has_exit_pulleys:
            u, length, _ = routed_hessians(robot, p[..., None, :] + lever)
        else:
            d = p[..., None, :] + lever - robot.exit_points
            length = np.linalg.norm(d, axis=-1)
            u = d / length[..., None]
        k = robot.stiffness / length
        factor = np.ones_like(length)
    batch = length.shape[:-1]
    R = _rotation(rotation, batch)
    # J~: the core's Jacobian rows with the alpha column scaled by l_i / L_i.
    J = core.jacobian_rows(u, lever, robot.loop_sign * robot.pulley_radius * factor)
    K = np.einsum("...mi,...m,...mj->...ij", J, k, J)
    # geometric term
    B = skew(lever)
    U = skew(u)
    t = tau[..., None, None]
    if robot.has_exit_pulleys:
        # tau_i H_i in place of tau_i P_i / l_i (module docstring).
        _, _, H = routed_hessians(robot, p[..., None, :] + lever)
        G = t * H
        Kg_pp = G.sum(axis=-3)
        Kg_pr = -(G @ B).sum(axis=-3)
        Kg_rp = (B @ G).sum(axis=-3)
        Kg_rr = (t * (U @ B) - B @ G @ B).sum(axis=-3)
    else:
        P = np.eye(3) - u[..., :, None] * u[..., None, :]
        inv_l = (tau / length)[..., None, None]
        Kg_pp = (inv_l * P).sum(axis=-3)
        Kg_pr = -(inv_l * (P @ B)).sum(axis=-3)
        Kg_rp = (inv_l * (B @ P)).sum(axis=-3)
        Kg_rr = (t * (U @ B) - inv_l * (B @ P @ B)).sum(axis=-3)
    K[..., 0:3, 0:3] += Kg_pp
    K[..., 0:3, 3:6] += Kg_pr
    K[..., 3:6, 0:3] += Kg_rp
    K[..., 3:6, 3:6] += Kg_rr
    return _platform_terms(robot, K, R, gamma, pulley_load, gravity)


def _platform_terms(robot: Robot, K, R, gamma, pulley_load, gravity: bool):
    """Add the gravity and ``environment``-load terms to the cables' stiffness K."""
    if gravity:
        com = R @ robot.center_of_mass
        K[..., 3:6, 3:6] += (
            -robot.mass * skew(np.broadcast_to(robot.gravity, com.shape)) @ skew(com)
        )
    if robot.has_loop and gamma != 0.0:
        env, n = _load_terms(robot, R, gamma, pulley_load)
        if env:
            K[..., 3:6, 3:6] += gamma * skew(n)
    return K


def mass_matrix(robot: Robot, rotation=None) -> np.ndarray:
    """Mass matrix on ``[v_P; omega; alpha_dot]`` (omega in F0), shape (..., 7, 7).

    ``T = m |v_P + omega x R c|^2 / 2 + omega^T R I R^T omega / 2
    + I_p (n . omega + alpha_dot)^2 / 2``; without a pulley the last row and column hold
    only a unit on the diagonal (alpha is then not a degree of freedom). A point mass's
    rotational block is the unit inertia of :func:`cablekit.simulation.dynamics.body_inertia`
    (its rotation is not excited: the modes that matter are the translational ones).
    """
    if robot.is_rigid_body:
        robot.require("the mass matrix (modes, dynamics)", "inertia")
    R = _rotation(rotation, ())
    batch = R.shape[:-2]
    c = R @ robot.center_of_mass
    C = skew(c)
    M = np.zeros(batch + (7, 7))
    M[..., 0:3, 0:3] = robot.mass * np.eye(3)
    M[..., 0:3, 3:6] = -robot.mass * C
    M[..., 3:6, 0:3] = robot.mass * C
    inertia = body_inertia(robot)
    M[..., 3:6, 3:6] = R @ inertia @ np.swapaxes(R, -1, -2) - robot.mass * C @ C
    if robot.has_loop:
        ip = robot.pulley.inertia
        n = R @ robot.pulley.axis
        M[..., 3:6, 3:6] += ip * n[..., :, None] * n[..., None, :]
        M[..., 3:6, 6] = ip * n
        M[..., 6, 3:6] = ip * n
        M[..., 6, 6] = ip
    else:
        M[..., 6, 6] = 1.0
    return M


@dataclass(frozen=True)
class ModalResult(Result):
    """Small-amplitude vibration modes about a pose.

    Follows the result protocol of :mod:`cablekit.results`: ``ok`` is ``stable``,
    ``status`` ``ok`` or ``unstable``.

    Attributes
    ----------
    frequencies : ndarray (n,)
        Natural frequencies (Hz), ascending; negative values mark unstable directions
        (``-sqrt(|lambda|) / 2 pi``).
    eigenvalues : ndarray (n,)
        ``omega^2`` (rad^2/s^2).
    modes : ndarray (7, n)
        Mass-normalised mode shapes (columns) on ``[dp; dtheta; dalpha]``.
    stiffness, mass : ndarray (7, 7)
    asymmetry : float
        ``|K - K^T| / |K|``: small at an equilibrium.
    stable : bool
        Every eigenvalue positive.
    """

    frequencies: np.ndarray
    eigenvalues: np.ndarray
    modes: np.ndarray
    stiffness: np.ndarray
    mass: np.ndarray
    asymmetry: float
    stable: bool

    @property
    def highest_angular_frequency(self) -> float:
        """Largest omega (rad/s)."""
        return float(np.sqrt(max(self.eigenvalues.max(), 0.0)))

    @property
    def ok(self) -> bool:
        """Every mode stable."""
        return self.stable

    @property
    def status(self) -> str:
        """``ok`` or ``unstable`` (a direction of negative stiffness)."""
        return Status.OK.label if self.stable else Status.UNSTABLE.label

    @property
    def message(self) -> str:
        f = self.frequencies
        text = f"{len(f)} modes, {f.min():.4g} to {f.max():.4g} Hz" if f.size else "no modes"
        return text + ("" if self.stable else "; unstable")

    def to_dict(self) -> dict:
        """Every attribute (Hz, rad^2/s^2), ``ok``, ``status`` and ``message``."""
        return jsonable(
            {
                "frequencies": self.frequencies,
                "eigenvalues": self.eigenvalues,
                "modes": self.modes,
                "stiffness": self.stiffness,
                "mass": self.mass,
                "asymmetry": self.asymmetry,
                "stable": self.stable,
                "ok": self.ok,
                "status": self.status,
                "message": self.message,
            }
        )

    def plot(self, ax=None):
        """Natural frequencies (Hz) by mode number, unstable ones in red.

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="ModalResult.plot")
        f = self.frequencies
        ax.bar(np.arange(1, len(f) + 1), f, color=np.where(f < 0, "C3", "C0"))
        ax.set_xlabel("mode")
        ax.set_ylabel("frequency (Hz)")
        ax.set_title(self.message)
        return ax


def modal_analysis(
    robot: Robot,
    position,
    rotation=None,
    alpha=0.0,
    *,
    paid_out=None,
    tensions=None,
    cable_model: str = "straight",
) -> ModalResult:
    """Natural frequencies and mode shapes: ``K phi = omega^2 M phi``.

    K is symmetrised (it is symmetric at an equilibrium; ``asymmetry`` reports the rest).
    Without a pulley the alpha coordinate is left out (``n = 6``).

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (3,)
        P in F0 (m).
    rotation : array_like, shape (3, 3), optional
    alpha : float
        Pulley angle (rad).
    paid_out, tensions : array_like, shape (m,)
        See :func:`stiffness_matrix`.
    cable_model : {'straight', 'elastic', 'catenary'}
        See :func:`stiffness_matrix` (the cables' mass is quasi-static: no cable modes).
    """
    from scipy.linalg import eigh

    p = as_vectors(position, "position")
    if p.shape != (3,):
        raise ShapeError(f"position: expected shape (3,), got {p.shape}")
    K = stiffness_matrix(
        robot, p, rotation, alpha, paid_out=paid_out, tensions=tensions, cable_model=cable_model
    )
    M = mass_matrix(robot, rotation)
    norm = np.linalg.norm(K)
    asym = float(np.linalg.norm(K - K.T) / norm) if norm > 0 else 0.0
    Ks = 0.5 * (K + K.T)
    n = 7 if robot.has_loop else 6
    lam, vec = eigh(Ks[:n, :n], M[:n, :n])
    modes = np.zeros((7, n))
    modes[:n] = vec
    freq = np.sign(lam) * np.sqrt(np.abs(lam)) / (2 * np.pi)
    return ModalResult(freq, lam, modes, K, M, asym, bool(np.all(lam > 0)))
