"""Catenary cables in the elastic simulation: forces, energy and stiffness (NumPy reference).

With ``cable_model="catenary"`` each branch is the elastic catenary of Irvine
(:mod:`cablekit.kernels.catenary`) from its exit point ``A_i`` to its anchor
``B_i = x_c + R (b_i - c)``, of unstretched length ``L_i = rho_i(t) - e_i r_p alpha`` (the
drums' pay-out, as for the straight spring), weight ``w_i = rho_i |g|`` per length and
stiffness ``EA_i``. The cable's mass is quasi-static: at every instant the cable hangs in
its static equilibrium through ``A_i`` and ``B_i`` (no cable dynamics: no travelling waves,
no cable inertia; its weight acts through the end forces only).

- **Force.** ``(H_i, V_i)`` of :func:`~cablekit.kernels.catenary.solve_catenary` at the
  current spans; ``F_i = H_i e_i + V_i up`` is the force the platform exerts on the cable
  at ``B_i`` (``e_i`` the horizontal unit from A towards B), so the cable pulls the platform
  with ``-F_i``, along the tangent ``t_i = F_i / T_B,i`` at the anchor.
- **Energy.** The cable's potential (strain plus its own weight, absolute heights) is
  ``Pi = H x + V z - Pi_c(H, V) - w^2 L^3 / (6 EA) + w L z_A`` with the complementary
  energy ``Pi_c = (H^2 + V^2 - c V) L / (2 EA) + (L / 2)(V (2V - c) / (T_A + T_B) + T_A)
  + H x_i / 2`` (``c = w L``, ``x_i`` the inextensible part of the span): its gradient in
  ``B`` is ``F`` and ``dPi / dL = mu = -T_A (1 + T_A / (2 EA)) + w z_A``, which for
  ``w = 0`` are ``EA s^2 / (2 L)`` and ``-tau (1 + eps / 2)``, the straight spring's.
  The pulley's generalised force is ``Q_alpha = sum_i e_i r_p mu_i`` (the cable the pulley
  moves carries its strain energy and its height), so the model is conservative and the
  static equilibrium the minimum of the potential energy, as for the straight spring.
- **Slack.** A branch is *taut* when its anchor tension exceeds its own weight
  (``T_B > w L``), otherwise *slack*: it merely hangs. For ``w = 0`` that is the straight
  spring's test (any tension, ``s > 0``). A slack cable of positive weight still pulls
  with its catenary's force (at most its weight; the force is continuous), a weightless
  one with nothing, as the straight spring. Slack flags, slack events and the free-fall
  check count slack branches in this sense.
- **Damping.** On a taut branch, the Kelvin-Voigt term of the straight spring,
  ``(c_i / L_i) ds/dt`` with ``s = |B - A| - L`` (the chord's rate less the pay-out's), is
  added to the anchor tension along ``t_i``, the sum clipped at 0; a slack branch is not
  damped.

- **Exit pulleys.** Over a swivel pulley (:func:`routed_catenary_branches`) the branch is
  the catenary from the tangent point ``T`` to ``B`` at the free length ``L - r beta /
  (1 + T_A / EA)`` (the paid-out length less the wrap's, the frictionless wheel of
  :mod:`cablekit.kernels.catenary_pulley`: one tension ``T_A`` along the wrap), the wheel
  set by the catenary's tangent where it leaves it (a fixed point on ``T``, warm-started
  from the last solution). ``mu`` and the energy take ``z_T`` for ``z_A``; the energy adds
  the wrap's strain ``s0 T_A^2 / (2 EA)`` and weight ``w s0 z_T``. That model is not
  exactly conservative: the wheel bears the wrap's weight without a change of tension
  along it, so the forces differ from the potential's gradient by ``O(w r beta)`` per cable
  (1e-2 N of 1.3e3 N on ipanema-8-pulleys). The tangent stiffness over pulleys is central
  differences of the branch solve (:func:`routed_branch_stiffness`).

At ``w = 0`` every quantity is the straight spring's (:mod:`.dynamics`): the catenary's
spans are then the straight elastic cable's exactly (over pulleys, the routed spring's).
The compiled twin of the force is :mod:`.catenary_kernels`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..kernels.catenary import (
    _asinh_difference_over,
    catenary_jacobian,
    catenary_length_derivatives,
    solve_catenary,
)
from ..kernels.catenary_pulley import (
    MAX_TANGENT_ITERATIONS,
    TANGENT_TOLERANCE,
    free_spans,
    wheel_from_tangent,
)
from ..kernels.pulley import exit_pulley_geometry
from ..kernels.reference import lever_arms
from ..kernels.status import Status
from ..model.robot import Robot
from ..sag import cable_model_of, cable_statics
from ..spatial import as_vectors, skew
from ..trajectory import TrajectorySample
from ..trajectory.joint_space import inertial_wrench

__all__ = [
    "CatenaryBranches",
    "catenary_parameters",
    "catenary_branches",
    "catenary_potential",
    "RoutedWheels",
    "routed_catenary_branches",
]


def catenary_parameters(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Weight per length ``w = rho |g|`` (m,) (N/m) and the unit vertical ``up`` (3,).

    ``up = -g / |g|`` (``+z`` without gravity, where every cable is weightless).

    Parameters
    ----------
    robot : Robot
        Its ``linear_density`` (kg/m) and ``gravity``.
    """
    g = np.asarray(robot.gravity, dtype=float)
    n = float(np.linalg.norm(g))
    up = np.array([0.0, 0.0, 1.0]) if n == 0.0 else -g / n
    w = np.asarray(robot.linear_density, dtype=float) * n
    if np.any(~np.isfinite(w) | (w < 0)):
        i = int(np.flatnonzero(~np.isfinite(w) | (w < 0))[0])
        raise InputError(
            f"linear_density[{i}]: expected a non-negative mass per length (kg/m), got "
            f"{robot.linear_density[i]!r}"
        )
    return w, up


def catenary_potential(H, V, x, z, L0, w, EA) -> np.ndarray:
    """Potential energy (J) of catenaries relative to their exit points' height.

    ``H x + V z - Pi_c - w^2 L0^3 / (6 EA)`` (module docstring); add ``w L0 z_A`` for the
    absolute height. Shapes broadcast; ``EA = inf`` the inextensible cable.

    Parameters
    ----------
    H, V : array_like
        End forces at the anchor (N), of the solved catenary.
    x, z : array_like
        Its spans (m).
    L0 : array_like
        Unstretched length (m).
    w : array_like
        Weight per length (N/m).
    EA : array_like
        Stiffness (N).
    """
    H, V, x, z, L0, w, EA = np.broadcast_arrays(
        *(np.asarray(a, float) for a in (H, V, x, z, L0, w, EA))
    )
    c = w * L0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv = np.where(np.isinf(EA), 0.0, 1.0 / EA)
        TB = np.hypot(H, V)
        TA = np.hypot(H, V - c)
        S = TA + TB
        f = np.where(H > 0, _asinh_difference_over(np.where(H > 0, H, 1.0), V, c), 0.0)
        ratio = np.where(S > 0, V * (2.0 * V - c) / np.where(S > 0, S, 1.0), 0.0)
        comp = (H * H + V * V - c * V) * L0 * inv / 2 + 0.5 * L0 * (ratio + TA) + 0.5 * H * L0 * f
        return H * x + V * z - comp - w * w * L0**3 * inv / 6.0


@dataclass(frozen=True)
class CatenaryBranches:
    """Catenary branches at rest (batch shape ``...``, m branches).

    Attributes
    ----------
    force : (..., m, 3)
        ``F = H e + V up``, the force the platform exerts on each cable at its anchor (N);
        the cable pulls the platform with ``-F``.
    tangent : (..., m, 3)
        ``F / T_B``: unit tangent at the anchor, from A towards B (the chord's direction
        where ``F = 0``).
    tension, exit_tension : (..., m)
        ``T_B``, ``T_A`` (N).
    chord, free_lengths : (..., m)
        ``|B - A|`` and ``L`` (m).
    chord_unit : (..., m, 3)
    horizontal : (..., m, 3)
        ``e``: unit horizontal from A towards B.
    x, z : (..., m)
        Spans (m).
    H, V : (..., m)
        N.
    mu : (..., m)
        ``dPi / dL`` (N).
    energy : (..., m)
        ``Pi`` (J), absolute heights.
    taut : (..., m) of bool
        ``T_B > w L`` (module docstring).
    status : (..., m) of int8
        The solve's :class:`~cablekit.kernels.status.Status` (a weightless slack branch is
        ``ok`` with zero force).
    residual : (..., m)
        Span residual (m).
    """

    force: np.ndarray
    tangent: np.ndarray
    tension: np.ndarray
    exit_tension: np.ndarray
    chord: np.ndarray
    free_lengths: np.ndarray
    chord_unit: np.ndarray
    horizontal: np.ndarray
    x: np.ndarray
    z: np.ndarray
    H: np.ndarray
    V: np.ndarray
    mu: np.ndarray
    energy: np.ndarray
    taut: np.ndarray
    status: np.ndarray
    residual: np.ndarray


def catenary_branches(exit_points, anchor_points, free_lengths, w, EA, up) -> CatenaryBranches:
    """Solve every branch's catenary (NumPy reference).

    Parameters
    ----------
    exit_points : array_like, shape (m, 3)
        A_i (m).
    anchor_points : array_like, shape (..., m, 3)
        B_i in F0 (m).
    free_lengths : array_like, shape (..., m)
        Unstretched lengths L_i (m).
    w : array_like, shape (m,)
        Weight per length (N/m).
    EA : array_like, shape (m,)
        Stiffness (N).
    up : array_like, shape (3,)
        Unit vertical.

    Returns
    -------
    CatenaryBranches
    """
    A = np.asarray(exit_points, dtype=float)
    B = np.asarray(anchor_points, dtype=float)
    L = np.asarray(free_lengths, dtype=float)
    d = B - A
    x, z, e = free_spans(A, B, up)
    chord = np.linalg.norm(d, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cu = d / np.where(chord > 0, chord, 1.0)[..., None]
    wb = np.broadcast_to(w, L.shape)
    eab = np.broadcast_to(EA, L.shape)
    sol = solve_catenary(x, z, L, wb, eab)
    status = np.array(sol.status)
    loose = (wb == 0) & (L >= chord) & (L > 0)
    status[loose] = Status.OK
    good = status == Status.OK
    H = np.where(good, sol.H, 0.0)
    V = np.where(good, sol.V, 0.0)
    F = H[..., None] * e + V[..., None] * up
    TB = np.hypot(H, V)
    TA = np.hypot(H, V - wb * L)
    TA = np.where(loose | ~good, 0.0, TA)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where((TB > 0)[..., None], F / np.where(TB > 0, TB, 1.0)[..., None], cu)
        inv = np.where(np.isinf(eab), 0.0, 1.0 / eab)
    zA = A @ up
    mu = np.where(good & ~loose, -TA * (1.0 + 0.5 * TA * inv) + wb * zA, 0.0)
    energy = np.where(good & ~loose, catenary_potential(H, V, x, z, L, wb, eab) + wb * L * zA, 0.0)
    return CatenaryBranches(
        force=F,
        tangent=t,
        tension=TB,
        exit_tension=TA,
        chord=chord,
        free_lengths=L,
        chord_unit=cu,
        horizontal=e,
        x=x,
        z=z,
        H=H,
        V=V,
        mu=mu,
        energy=energy,
        taut=TB > wb * L,
        status=status.astype(np.int8),
        residual=np.where(good, sol.residual, sol.residual),
    )


@dataclass(frozen=True)
class RoutedWheels:
    """The exit pulleys' wheels of routed catenary branches (batch ``...``, m branches).

    Attributes
    ----------
    tangent_points : (..., m, 3)
        T in F0 (m); the exit point where a branch has no pulley.
    swivel_direction : (..., m, 3)
        Unit e (the wheel's centre is ``A + r e``).
    wrap : (..., m)
        beta (rad).
    arc : (..., m)
        The wrap's unstretched length ``r beta / (1 + T_A / EA)`` (m).
    exit_tension : (..., m)
        The tension along the wrap, the catenary's at T (N).
    iterations : (..., m) of int
        Fixed-point iterations of the tangent point.
    """

    tangent_points: np.ndarray
    swivel_direction: np.ndarray
    wrap: np.ndarray
    arc: np.ndarray
    exit_tension: np.ndarray
    iterations: np.ndarray

    def start(self):
        """``(tangent_points, swivel_direction, wrap, exit_tension)``: a warm start."""
        return self.tangent_points, self.swivel_direction, self.wrap, self.exit_tension


def routed_catenary_branches(
    exit_points,
    axis,
    radius,
    anchor_points,
    lengths,
    w,
    EA,
    up,
    *,
    start=None,
    max_iterations: int = MAX_TANGENT_ITERATIONS,
) -> tuple[CatenaryBranches, RoutedWheels]:
    """Catenary branches over swivel exit pulleys at paid-out unstretched lengths.

    Each branch is the elastic catenary from its tangent point T to its anchor B, of
    unstretched length ``L - r beta / (1 + T_A / EA)`` (the paid-out length less the wrap's,
    the frictionless wheel of :mod:`cablekit.kernels.catenary_pulley`), with the wheel set
    so that the catenary leaves it tangentially: the fixed point of
    :func:`cablekit.kernels.catenary_pulley.solve_routed_catenary` on the tangent point,
    here at a given length instead of a given tension, stopped when the catenary's
    exit-end tangent and the wheel's differ by at most
    :data:`~cablekit.kernels.catenary_pulley.TANGENT_TOLERANCE` and the wrap's length
    changed by at most 1e-13 of the cable's. A branch without a pulley (radius 0) is
    :func:`catenary_branches`' from its exit point.

    Parameters
    ----------
    exit_points : array_like, shape (m, 3)
        A_i (m).
    axis : array_like, shape (m, 3)
        Unit swivel axes.
    radius : array_like, shape (m,)
        Wheel radii (m), 0: no pulley.
    anchor_points : array_like, shape (..., m, 3)
        B_i in F0 (m).
    lengths : array_like, shape (..., m)
        Paid-out unstretched lengths from the exit points (m).
    w, EA : array_like, shape (m,)
        Weight per length (N/m), stiffness (N).
    up : array_like, shape (3,)
        Unit vertical.
    start : tuple, optional
        :meth:`RoutedWheels.start` of a nearby solution; default the straight pulleys'
        wheels (:func:`cablekit.kernels.pulley.exit_pulley_geometry`) and no wrap tension.
    max_iterations : int

    Returns
    -------
    branches : CatenaryBranches
        Of the free catenaries (``free_lengths`` theirs; ``energy`` with the wrap's strain
        ``s0 T_A^2 / (2 EA)`` and its weight at T's height; ``mu = -T_A (1 + T_A / (2 EA))
        + w z_T``). Status ``degenerate`` where the straight pulley's is (the anchor on the
        swivel axis, inside or on the wheel), ``not-converged`` where the tangent point did
        not settle.
    wheels : RoutedWheels
    """
    A = np.asarray(exit_points, dtype=float)
    u = np.asarray(axis, dtype=float)
    r = np.asarray(radius, dtype=float)
    B = np.asarray(anchor_points, dtype=float)
    L = np.asarray(lengths, dtype=float)
    up = np.asarray(up, dtype=float)
    shape = L.shape
    wb = np.broadcast_to(w, shape)
    eab = np.broadcast_to(EA, shape)
    inv = np.where(np.isinf(eab), 0.0, 1.0 / eab)
    g = exit_pulley_geometry(B, A, u, r)
    pulley = np.broadcast_to(r > 0, shape)
    degenerate = pulley & (g.status == Status.DEGENERATE)
    if start is None:
        T, e, beta = (
            np.array(a, dtype=float) for a in (g.tangent_points, g.swivel_direction, g.wrap)
        )
        TA = np.zeros(shape)
    else:
        T, e, beta, TA = (
            np.array(np.broadcast_to(a, s), dtype=float)
            for a, s in zip(start, (shape + (3,), shape + (3,), shape, shape), strict=True)
        )
    T = np.where(degenerate[..., None], g.tangent_points, np.where(pulley[..., None], T, A))
    e = np.where(degenerate[..., None], g.swivel_direction, e)
    beta = np.where(pulley & ~degenerate, beta, np.where(pulley, g.wrap, 0.0))
    active = pulley & ~degenerate
    settled = ~active
    iterations = np.zeros(shape, dtype=int)
    n_max = max(0, int(max_iterations))
    for k in range(n_max + 1):
        arc = np.where(pulley, r * beta / (1.0 + TA * inv), 0.0)
        cb = catenary_branches(T, B, L - arc, w, EA, up)
        TA_new = cb.exit_tension
        Lf = cb.free_lengths
        with np.errstate(invalid="ignore", divide="ignore"):
            t = (cb.H[..., None] * cb.horizontal + (cb.V - wb * Lf)[..., None] * up) / np.where(
                TA_new > 0, TA_new, 1.0
            )[..., None]
        # A weightless slack branch has no tangent: it leaves along its chord.
        t = np.where((TA_new > 0)[..., None], t, cb.chord_unit)
        tw = np.sin(beta)[..., None] * e + np.cos(beta)[..., None] * u
        arc_new = np.where(pulley, r * beta / (1.0 + TA_new * inv), 0.0)
        ok = cb.status == Status.OK
        settled |= (
            active
            & ok
            & (np.linalg.norm(t - tw, axis=-1) <= TANGENT_TOLERANCE)
            & (np.abs(arc_new - arc) <= 1e-13 * np.maximum(L, 1.0))
        )
        go = active & ~settled & ok
        if k == n_max or not go.any():
            break
        TA = np.where(go, TA_new, TA)
        e_new, b_new = wheel_from_tangent(t, u, e)
        e = np.where(go[..., None], e_new, e)
        beta = np.where(go, b_new, beta)
        T_new = A + (r * (1 - np.cos(beta)))[..., None] * e + (r * np.sin(beta))[..., None] * u
        T = np.where(go[..., None], T_new, T)
        iterations += go
    status = np.array(cb.status)
    status[active & ~settled & (status == Status.OK)] = Status.NOT_CONVERGED
    status[degenerate] = Status.DEGENERATE
    good = status == Status.OK
    zT = T @ up
    wrap_energy = np.where(pulley & good, arc * TA_new**2 * inv / 2 + wb * arc * zT, 0.0)
    cb = CatenaryBranches(
        **{
            **{f: getattr(cb, f) for f in cb.__dataclass_fields__},
            "energy": np.where(good, cb.energy + wrap_energy, 0.0),
            "status": status.astype(np.int8),
        }
    )
    wheels = RoutedWheels(T, e, beta, arc, TA_new, iterations)
    return cb, wheels


def branch_stiffness(cb: CatenaryBranches, w, EA, up):
    """Tangent stiffness of catenary branches at fixed lengths and in the length.

    From the analytic Jacobian of the spans (:func:`~cablekit.kernels.catenary.catenary_jacobian`).

    Returns
    -------
    K : ndarray (..., m, 3, 3)
        ``dF / dB`` (N/m): ``(H / x) n n^T + E J^-1 E^T`` with ``E = [e, up]`` and ``n``
        the horizontal normal of the cable's plane (symmetric).
    F_L : ndarray (..., m, 3)
        ``dF / dL`` at fixed B (N/m), equal to ``d mu / dB``.
    mu_L : ndarray (..., m)
        ``d mu / dL`` at fixed B (N/m).

    Zero for weightless slack branches and failed solves.
    """
    L = cb.free_lengths
    wb = np.broadcast_to(w, L.shape)
    eab = np.broadcast_to(EA, L.shape)
    live = (cb.status == Status.OK) & (cb.tension > 0)
    Hs = np.where(live, cb.H, 1.0)
    Vs = np.where(live, cb.V, 0.0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        J = catenary_jacobian(Hs, Vs, L, wb, eab)
        Jinv = np.linalg.inv(np.where(live[..., None, None], J, np.eye(2)))
        xL, zL = catenary_length_derivatives(Hs, Vs, L, wb, eab)
        dHV = -np.einsum("...ij,...j->...i", Jinv, np.stack([xL, zL], axis=-1))
        scale = np.maximum(L, cb.chord)
        ratio = np.where(cb.x > 1e-9 * scale, cb.H / np.where(cb.x > 0, cb.x, 1.0), Jinv[..., 0, 0])
        TA = np.where(live, cb.exit_tension, 1.0)
        inv = np.where(np.isinf(eab), 0.0, 1.0 / eab)
        dTA = (Hs * dHV[..., 0] + (Vs - wb * L) * (dHV[..., 1] - wb)) / TA
    e = cb.horizontal
    n = np.cross(up, e)
    E = np.stack([e, np.broadcast_to(up, e.shape)], axis=-1)  # (..., m, 3, 2)
    K = ratio[..., None, None] * n[..., :, None] * n[..., None, :] + E @ Jinv @ np.swapaxes(
        E, -1, -2
    )
    F_L = np.einsum("...ij,...j->...i", E, dHV)
    mu_L = -(1.0 + TA * inv) * dTA
    K = np.where(live[..., None, None], K, 0.0)
    F_L = np.where(live[..., None], F_L, 0.0)
    mu_L = np.where(live, mu_L, 0.0)
    return K, F_L, mu_L


# ------------------------------------------------------------------ robot-level helpers
def _pose(robot: Robot, position, rotation, alpha, paid_out):
    p = as_vectors(position, "position")
    rho = np.asarray(paid_out, dtype=float)
    if rho.shape[-1:] != (robot.n_cables,):
        raise InputError(f"paid_out: expected shape (..., {robot.n_cables}), got {rho.shape}")
    a = np.asarray(alpha, dtype=float)
    batch = np.broadcast_shapes(p.shape[:-1], rho.shape[:-1], a.shape)
    if rotation is None:
        R = np.broadcast_to(np.eye(3), batch + (3, 3))
    else:
        R = np.asarray(rotation, dtype=float)
    lever = lever_arms(R, robot.anchors)
    L = rho - robot.loop_sign * robot.pulley_radius * a[..., None]
    if np.any(L <= 0):
        raise InputError("paid_out: free lengths must be positive (a drum paid in too far)")
    B = p[..., None, :] + lever
    return p, R, lever, L, B


def solve_branches(exit_points, pulleys, B, L, w, EA, up, start=None):
    """:func:`catenary_branches`, or :func:`routed_catenary_branches` where ``pulleys``
    (``(radius (m,), axis (m, 3))``) is not None; returns (branches, wheels or None)."""
    if pulleys is None:
        return catenary_branches(exit_points, B, L, w, EA, up), None
    radius, axis = pulleys
    return routed_catenary_branches(exit_points, axis, radius, B, L, w, EA, up, start=start)


def robot_pulleys(robot: Robot):
    """``(radius, axis)`` of the robot's exit pulleys, None without."""
    if not robot.has_exit_pulleys:
        return None
    return np.asarray(robot.exit_pulley_radius, float), np.asarray(robot.exit_pulley_axis, float)


def robot_branches(robot: Robot, position, rotation=None, alpha=0.0, *, paid_out, wheels=False):
    """:func:`catenary_branches` (over the exit pulleys: :func:`routed_catenary_branches`)
    of a robot at poses; returns (branches, lever, R), and the wheels (None without exit
    pulleys) with ``wheels=True``."""
    w, up = catenary_parameters(robot)
    _, R, lever, L, B = _pose(robot, position, rotation, alpha, paid_out)
    cb, wh = solve_branches(robot.exit_points, robot_pulleys(robot), B, L, w, robot.stiffness, up)
    return (cb, lever, R, wh) if wheels else (cb, lever, R)


ROUTED_STEP = 1e-5
"""Step (m) of the central differences that give routed branches' tangent stiffness."""


def routed_branch_stiffness(robot: Robot, B, L, wheels: RoutedWheels):
    """:func:`branch_stiffness` of branches over exit pulleys (the same outputs).

    Central differences of :func:`routed_catenary_branches` in the anchor point and the
    paid-out length (step :data:`ROUTED_STEP`, warm-started from the solution): the wheel
    turns with the anchor, which the catenary's closed-form Jacobian at a fixed exit point
    does not see. The differences' error is that of the fixed point and of the span solve
    (1e-11 rad, 1e-12 of the span), below 1e-5 of the stiffness.
    """
    w, up = catenary_parameters(robot)
    h = ROUTED_STEP
    steps = np.zeros((8, 4))
    for k in range(4):
        steps[2 * k, k] = h
        steps[2 * k + 1, k] = -h
    pad = (slice(None),) + (None,) * (np.ndim(L))
    Bp = B[None] + steps[pad + (slice(0, 3),)]
    Lp = L[None] + steps[pad + (3,)]
    cb, _ = routed_catenary_branches(
        robot.exit_points, robot.exit_pulley_axis, robot.exit_pulley_radius, Bp, Lp, w,
        robot.stiffness, up, start=wheels.start(),
    )  # fmt: skip
    dF = (cb.force[0::2] - cb.force[1::2]) / (2 * h)  # (4, ..., m, 3)
    dmu = (cb.mu[0::2] - cb.mu[1::2]) / (2 * h)  # (4, ..., m)
    live = np.all(cb.status == Status.OK, axis=0)
    K = np.moveaxis(dF[:3], 0, -1)  # K[..., i, k] = dF_i / dB_k
    F_L = dF[3]
    mu_L = dmu[3]
    return (
        np.where(live[..., None, None], K, 0.0),
        np.where(live[..., None], F_L, 0.0),
        np.where(live, mu_L, 0.0),
    )


def generalized_forces(robot: Robot, position, rotation, alpha, paid_out, gamma, env, n_axis):
    """``[F; M_P; Q_alpha]`` (..., 7) of catenary cables, gravity and the pulley load, and
    the branches (see :func:`cablekit.simulation.stiffness.generalized_forces`)."""
    cb, lever, R = robot_branches(robot, position, rotation, alpha, paid_out=paid_out)
    f = -cb.force
    out = np.zeros(cb.tension.shape[:-1] + (7,))
    out[..., 0:3] = f.sum(axis=-2) + robot.mass * robot.gravity
    com = R @ robot.center_of_mass
    out[..., 3:6] = np.cross(lever, f).sum(axis=-2) + np.cross(com, robot.mass * robot.gravity)
    if robot.has_loop:
        e = robot.loop_sign * robot.pulley_radius
        out[..., 6] = np.einsum("m,...m->...", e, cb.mu) + gamma
        if env:
            out[..., 3:6] += gamma * n_axis
    return out, cb


def potential_energy(robot: Robot, position, rotation, alpha, paid_out, gamma):
    """Cables' (absolute heights), platform's and pulley load's potential energy (J);
    ``inf`` where a branch's catenary failed."""
    cb, _, R = robot_branches(robot, position, rotation, alpha, paid_out=paid_out)
    com = np.asarray(position, dtype=float) + R @ robot.center_of_mass
    total = (
        cb.energy.sum(axis=-1)
        - robot.mass * (com @ robot.gravity)
        - gamma * np.asarray(alpha, dtype=float)
    )
    # inf where a branch has no catenary (no energy: the equilibrium search rejects it)
    return np.where(np.all(cb.status == Status.OK, axis=-1), total, np.inf)


def stiffness_matrix(robot: Robot, position, rotation, alpha, paid_out):
    """The cables' part of ``K = -dw/dx`` (..., 7, 7) (module docstring of
    :mod:`cablekit.simulation.stiffness`; gravity and the load are added there)."""
    w, up = catenary_parameters(robot)
    _, R, lever, L, B = _pose(robot, position, rotation, alpha, paid_out)
    cb, wh = solve_branches(robot.exit_points, robot_pulleys(robot), B, L, w, robot.stiffness, up)
    if wh is None:
        Kc, F_L, mu_L = branch_stiffness(cb, w, robot.stiffness, up)
    else:
        Kc, F_L, mu_L = routed_branch_stiffness(robot, B, L, wh)
    Bx = skew(lever)
    f = -cb.force
    e = robot.loop_sign * robot.pulley_radius  # (m,)
    K = np.zeros(cb.tension.shape[:-1] + (7, 7))
    K[..., 0:3, 0:3] = Kc.sum(axis=-3)
    K[..., 0:3, 3:6] = -(Kc @ Bx).sum(axis=-3)
    K[..., 3:6, 0:3] = (Bx @ Kc).sum(axis=-3)
    K[..., 3:6, 3:6] = (-skew(f) @ Bx - Bx @ Kc @ Bx).sum(axis=-3)
    if robot.has_loop:
        eF = e[:, None] * F_L
        K[..., 0:3, 6] = -eF.sum(axis=-2)
        K[..., 6, 0:3] = -eF.sum(axis=-2)
        bF = np.einsum("...ij,...j->...i", Bx, eF).sum(axis=-2)
        K[..., 3:6, 6] = -bF
        K[..., 6, 3:6] = -bF
        K[..., 6, 6] = np.einsum("m,...m->...", e * e, mu_L)
    return K, cb


# ------------------------------------------------------------------ dynamics
def cable_state(model, y, rho, rho_rate):
    """The :class:`cablekit.simulation.dynamics.CableState` of catenary branches.

    ``unit_vectors`` are the anchor tangents, ``tensions`` the anchor tensions with the
    damping, ``transport = -mu - T_B`` so that the pulley's ``-sum e (tau + transport)``
    is ``sum e (mu - damping)``; ``slack`` marks the slack branches (``T_B <= w L``).
    """
    # dynamics imports this module at its top (a cycle).
    from .dynamics import CableState, rotation_from_quaternion

    w, up = model.catenary
    y = np.asarray(y, dtype=float)
    R = rotation_from_quaternion(y[..., 3:7])
    wv = np.einsum("...ij,...j->...i", R, y[..., 10:13])
    lever = np.einsum("...ij,mj->...mi", R, model.anchors)
    B = y[..., None, 0:3] + lever
    L = np.asarray(rho, dtype=float) - model.loop_term * y[..., None, 13]
    Ldot = np.asarray(rho_rate, dtype=float) - model.loop_term * y[..., None, 14]
    pulleys = None if model.exit_pulleys is None else model.exit_pulleys[:2]
    cb, _ = solve_branches(model.exit_points, pulleys, B, L, w, model.stiffness, up)
    vb = y[..., None, 7:10] + np.cross(wv[..., None, :], lever)
    sdot = np.einsum("...mi,...mi->...m", cb.chord_unit, vb) - Ldot
    taut = cb.taut
    tau = np.where(taut, np.maximum(0.0, cb.tension + model.damping * sdot / L), cb.tension)
    transport = -cb.mu - cb.tension
    return CableState(cb.tangent, cb.chord, L, cb.chord - L, sdot, tau, transport, lever, ~taut), cb


def check_catenary(robot: Robot, cable_model: str | None, label: str = "cable_model") -> str:
    """The simulation's cable model: ``straight`` (also for ``elastic``: the simulation's
    cables are always elastic) or ``catenary``, checked (:func:`cablekit.sag.cable_model_of`:
    a known model, the stiffness; and a valid ``linear_density``), the
    error naming ``label`` (e.g. ``--cable-model``)."""

    try:
        cm = cable_model_of(robot, cable_model)
    except InputError as err:
        text = str(err)
        if text.startswith("cable_model: ") and label != "cable_model":
            text = f"{label}: " + text[len("cable_model: ") :]
        raise InputError(text) from None
    if cm == "catenary":
        catenary_parameters(robot)
    return "catenary" if cm == "catenary" else "straight"


def catenary_set_points(robot: Robot, sample, rotation, rigid, *, gamma=0.0, pulley_load=None):
    """Paid-out lengths (T, m) (m) that hold the planned poses on catenary cables.

    The pre-tension compensation of :func:`cablekit.simulation.drive_from_trajectory` under
    the catenary: at each sample, the equilibrium of :func:`cablekit.cable_statics` (the
    robot's tension method, gravity, ``gamma`` and, for a trajectory sample, its d'Alembert
    loads as an added wrench) gives the planned anchor tensions and the catenaries'
    unstretched lengths ``L0`` there (those of :func:`cablekit.sag_inverse_kinematics` at
    those tensions); the drums pay out ``L0 + e_i r_p alpha``. Samples without an
    equilibrium keep the rigid lengths.

    Parameters
    ----------
    robot : Robot
        The nominal robot.
    sample : TrajectorySample or a sample with t, position, alpha
    rotation : ndarray (T, 3, 3) or None
    rigid : ndarray (T, m)
        The rigid paid-out lengths (m).
    gamma : float
    pulley_load : {'platform', 'environment'}, optional

    Returns
    -------
    ndarray (T, m)
    """

    if pulley_load is not None and pulley_load != robot.pulley_load:
        robot = robot.replace(pulley_load=pulley_load)
    pos = np.asarray(sample.position, dtype=float)
    alpha = np.asarray(sample.alpha, dtype=float)
    g = np.full(pos.shape[0], float(gamma) if robot.has_loop else 0.0)
    wrench = None
    if isinstance(sample, TrajectorySample):
        iw = inertial_wrench(robot, sample)
        wrench = np.array(iw[:, :6])
        if robot.has_loop:
            # The pulley's d'Alembert torque acts on alpha alone: in the environment form a
            # gamma would also turn the platform, which this term does not.
            g = g + iw[:, 6]
            if robot.pulley_load == "environment":
                axis = robot.pulley.axis if rotation is None else rotation @ robot.pulley.axis
                wrench[:, 3:6] -= iw[:, 6, None] * axis
    res = cable_statics(
        robot, pos, rotation=rotation, gamma=g, wrench=wrench, cable_model="catenary"
    )
    good = np.isin(res.status, ("ok", "out-of-bounds"))
    paid = res.unstretched_lengths + robot.loop_sign * robot.pulley_radius * alpha[:, None]
    return np.where(good[:, None], paid, rigid)


def run_compiled(model, y0, t0, h, n_steps, record_every, drive, free_fall_limit):
    """The compiled catenary run (:mod:`.catenary_kernels`), warm-started from the start
    state's catenaries; returns what :func:`cablekit.simulation.simulator.run_simulation`
    records, and a message for a failed catenary (empty otherwise)."""
    # Lazy: the compiled catenary kernels are imported (and compiled) by catenary runs only;
    # dynamics imports this module at its top (a cycle).
    from .catenary_kernels import WARM_SIZE, integrate_catenary
    from .dynamics import pose_from_state

    p, R, alpha = pose_from_state(model, y0)
    rho0, _ = drive.evaluate(t0)
    cb, _, _, wh = robot_branches(model.robot, p, R, alpha, paid_out=rho0, wheels=True)
    warm = np.zeros((model.n_cables, WARM_SIZE))
    warm[:, 0] = cb.H
    warm[:, 1] = cb.V
    if wh is not None:
        live = np.asarray(model.robot.exit_pulley_radius) > 0
        warm[live, 2:5] = wh.swivel_direction[live]
        warm[live, 5] = wh.wrap[live]
        warm[live, 6] = wh.exit_tension[live]
    code, t, y, tau, slack, events, steps, fall, fail = integrate_catenary(
        model, y0, t0, h, n_steps, record_every, drive, free_fall_limit, warm
    )
    message = ""
    if fail[0] != 0:
        i = int(fail[1])
        what = (
            f"its exit-end tangent and its wheel's differ by {fail[2]:.3g} rad"
            if fail[3] == 1.0
            else f"span residual {fail[2]:.3g} m"
        )
        message = (
            f"the catenary of cable {model.robot.cable_names[i]} has no solution at "
            f"t = {t0 + steps * h:.6g} s ({Status(int(fail[0])).label}, {what}); the run "
            "was stopped"
        )
    return code, t, y, tau, slack, events, steps, fall, message


def first_failure(model, t, y, rho):
    """The first recorded state (SciPy engine) whose catenaries failed: ``((status label,
    message), index)``, or ``("", len(t))`` where none did (the recorded states up to it are
    kept; the reference right-hand side gave those branches no force)."""
    cb = cable_state(model, y, rho, np.zeros_like(rho))[1]
    bad = cb.status != Status.OK
    if not bad.any():
        return "", len(t)
    k = int(np.flatnonzero(bad.any(axis=-1))[0])
    i = int(np.flatnonzero(bad[k])[0])
    label = Status(int(cb.status[k, i])).label
    return (
        label,
        f"the catenary of cable {model.robot.cable_names[i]} has no solution at "
        f"t = {t[k]:.6g} s ({label}, span residual {cb.residual[k, i]:.3g} m); the run was "
        "stopped",
    ), max(k, 1)
