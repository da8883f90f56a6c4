"""Sagging cables over swivel exit pulleys: the elastic catenary leaving the wheel
tangentially (docs/cable-models.md), vectorised over poses.

The cable arrives at the exit point ``A`` along the swivel axis ``u``, wraps over the wheel
by the wrap angle ``beta`` and leaves it at the tangent point
``T = A + r (1 - cos beta) e + r sin beta u`` along the wheel's tangent
``t_w = sin beta e + cos beta u`` (``e`` the swivel direction, unit and normal to ``u``:
the wheel's centre is ``A + r e``). From ``T`` to the anchor ``B`` the cable is the elastic
catenary (:mod:`cablekit.kernels.catenary`) in the vertical plane through ``T`` and ``B``,
with the given tension at ``B``. The wheel swivels and the cable wraps so that the
catenary leaves the wheel tangentially: its tangent at ``T`` (the exit-end tangent, not the
chord) is ``t_w``. For a given exit-end tangent ``t`` that fixes the wheel:
``e = +-(t - (t.u) u) / |t - (t.u) u|`` (the sign that keeps ``e`` on the side it was, so
that the wrap stays on its branch, beyond pi where the straight model's is) and
``beta = atan2(t.e, t.u)`` in ``[0, 2 pi)``.

**Solve** (:func:`solve_routed_catenary`): a fixed point on the tangent point. Start from
the straight pulley's tangent point (:func:`cablekit.kernels.pulley.exit_pulley_geometry`);
solve the catenary from ``T`` to ``B`` with the anchor tension; take its exit-end tangent;
set the wheel (``e``, ``beta``) and the tangent point from it; repeat until the
catenary's exit-end tangent and the wheel's tangent at the current tangent point differ by
at most :data:`TANGENT_TOLERANCE` (then the tangent point moves by at most ``r`` times
that). Moving ``T`` by ``delta`` turns the free segment by about ``delta / L_f``, and that
moves ``T`` by ``r delta / L_f``: the iteration contracts by about ``r / L_f`` (0.006 for a
0.06 m wheel and a 10 m cable; 2 to 4 iterations from the straight start, one when started
from a nearby solution).

**The wrap** carries the catenary's exit-end tension ``T_T`` (a frictionless wheel: one
tension along the arc, the winch's load) and its weight is borne by the wheel, so its
unstretched length is ``r beta / (1 + T_T / EA)``: the cable's unstretched length is that
plus the free catenary's ``L0``.

Statuses per cable, never NaN: the straight start's ``degenerate`` (the anchor on the swivel
axis, or inside or on the wheel), the free catenary's (``infeasible``, ``not-converged``,
``non-finite``), ``not-converged`` when the tangent point's fixed point does not settle
within ``max_iterations``. A cable without a pulley (radius 0) is the catenary from ``A``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .catenary import CatenarySolution, catenary_end_tensions, solve_catenary_for_tension
from .pulley import exit_pulley_geometry
from .status import Status

__all__ = [
    "TANGENT_TOLERANCE",
    "MAX_TANGENT_ITERATIONS",
    "RoutedCatenary",
    "free_spans",
    "solve_routed_catenary",
    "wheel_from_tangent",
]

TANGENT_TOLERANCE = 1e-11
"""The tangent point's fixed point stops when the catenary's exit-end tangent and the
wheel's tangent at the tangent point differ by at most this (rad)."""

MAX_TANGENT_ITERATIONS = 50


@dataclass(frozen=True)
class RoutedCatenary:
    """Catenaries over exit pulleys (shapes: batch ``N``, m cables).

    Attributes
    ----------
    free : CatenarySolution
        The free catenary from the tangent point to the anchor: ``H``, ``V`` (N) at the
        anchor, its unstretched length ``L0`` (m), per-cable status and span residual.
    tangent_points : ndarray (N, m, 3)
        T in F0 (m); the exit point for a cable without a pulley.
    wrap : ndarray (N, m)
        beta (rad), 0 without a pulley.
    swivel_direction : ndarray (N, m, 3)
        Unit e (the wheel's centre is ``A + r e``).
    horizontal : ndarray (N, m, 3)
        Unit horizontal direction of the free span from T towards B.
    exit_tension : ndarray (N, m)
        The catenary's tension at T: the wrap's and the winch's (N).
    exit_tangent : ndarray (N, m, 3)
        The catenary's unit tangent at T, from T towards B.
    unstretched_lengths : ndarray (N, m)
        ``L0 + r beta / (1 + T_T / EA)`` (m).
    status : ndarray (N, m) of int8
    iterations : ndarray (N, m) of int
        Fixed-point iterations of the tangent point.
    """

    free: CatenarySolution
    tangent_points: np.ndarray
    wrap: np.ndarray
    swivel_direction: np.ndarray
    horizontal: np.ndarray
    exit_tension: np.ndarray
    exit_tangent: np.ndarray
    unstretched_lengths: np.ndarray
    status: np.ndarray
    iterations: np.ndarray


def free_spans(T, B, up):
    """Spans of the free segments from T to B in their vertical planes.

    Parameters
    ----------
    T, B : ndarray (..., m, 3)
        Tangent points and anchor points in F0 (m).
    up : ndarray (3,)
        Unit vertical.

    Returns
    -------
    x : ndarray (..., m)
        Horizontal span (m), >= 0.
    z : ndarray (..., m)
        Span upwards (m).
    horizontal : ndarray (..., m, 3)
        Unit horizontal direction from T towards B (any horizontal unit where x = 0).
    """
    d = B - T
    z = d @ up
    dh = d - z[..., None] * up
    x = np.linalg.norm(dh, axis=-1)
    ref = np.cross(up, [1.0, 0.0, 0.0] if abs(up[0]) < 0.9 else [0.0, 1.0, 0.0])
    ref = ref / np.linalg.norm(ref)
    with np.errstate(invalid="ignore", divide="ignore"):
        e = np.where((x > 0)[..., None], dh / np.where(x > 0, x, 1.0)[..., None], ref)
    return x, z, e


def wheel_from_tangent(t, axis, e_prev):
    """The wheel that a cable leaving along ``t`` leaves tangentially.

    Parameters
    ----------
    t : ndarray (..., m, 3)
        Unit direction of the cable at the tangent point (from the wheel towards B).
    axis : ndarray (m, 3)
        Unit swivel axes u.
    e_prev : ndarray (..., m, 3)
        The swivel directions so far: the sign of ``e``, and ``e`` itself where ``t`` is
        along the axis.

    Returns
    -------
    e : ndarray (..., m, 3)
        Unit swivel directions.
    beta : ndarray (..., m)
        Wrap angles in ``[0, 2 pi)`` with ``t = sin beta e + cos beta u``.
    """
    along = np.einsum("...i,...i->...", t, axis)
    perp = t - along[..., None] * axis
    s = np.linalg.norm(perp, axis=-1)
    keep = s <= 1e-15
    sign = np.where(np.einsum("...i,...i->...", perp, e_prev) < 0, -1.0, 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        e = np.where(
            keep[..., None], e_prev, sign[..., None] * perp / np.where(keep, 1.0, s)[..., None]
        )
    beta = np.arctan2(np.einsum("...i,...i->...", t, e), along)
    return e, np.where(beta < 0, beta + 2 * np.pi, beta)


def _catenary_solver(x, z, T, w, EA) -> CatenarySolution:
    return solve_catenary_for_tension(x, z, T, w, EA)


def solve_routed_catenary(
    anchor_points,
    exit_points,
    axis,
    radius,
    up,
    tensions,
    w,
    EA,
    *,
    start: tuple | None = None,
    solver: Callable[..., CatenarySolution] | None = None,
    max_iterations: int = MAX_TANGENT_ITERATIONS,
) -> RoutedCatenary:
    """The catenaries from the exit pulleys to the anchors with given anchor tensions.

    Parameters
    ----------
    anchor_points : array_like, shape (N, m, 3)
        B in F0 (m).
    exit_points : array_like, shape (m, 3)
        A in F0 (m).
    axis : array_like, shape (m, 3)
        Unit swivel axes.
    radius : array_like, shape (m,)
        Wheel radii (m); 0: no pulley.
    up : array_like, shape (3,)
        Unit vertical (against gravity).
    tensions : array_like, shape (N, m)
        Tensions at the anchors (N), positive.
    w : array_like, shape (N, m)
        Weight per unstretched length (N/m).
    EA : array_like, shape (N, m)
        Axial stiffness (N).
    start : (tangent_points, swivel_direction, wrap), optional
        Where the fixed point starts, shapes (N, m, 3), (N, m, 3), (N, m) (a previous
        solution's); default the straight pulleys'.
    solver : callable, optional
        ``solver(x, z, T, w, EA) -> CatenarySolution`` of the free catenaries; default the
        NumPy reference :func:`cablekit.kernels.catenary.solve_catenary_for_tension`.
    max_iterations : int

    Returns
    -------
    RoutedCatenary
    """
    B = np.asarray(anchor_points, dtype=float)
    A = np.asarray(exit_points, dtype=float)
    u = np.asarray(axis, dtype=float)
    r = np.asarray(radius, dtype=float)
    up = np.asarray(up, dtype=float)
    Tq = np.asarray(tensions, dtype=float)
    w = np.broadcast_to(np.asarray(w, dtype=float), Tq.shape)
    EA = np.broadcast_to(np.asarray(EA, dtype=float), Tq.shape)
    solve = _catenary_solver if solver is None else solver
    g = exit_pulley_geometry(B, A, u, r)
    pulley = np.broadcast_to(r > 0, Tq.shape)
    degenerate = pulley & (g.status == Status.DEGENERATE)
    if start is None:
        T, e, beta = (np.array(a) for a in (g.tangent_points, g.swivel_direction, g.wrap))
    else:
        T, e, beta = (np.array(a, dtype=float) for a in start)
        T = np.where(degenerate[..., None], g.tangent_points, T)
        e = np.where(degenerate[..., None], g.swivel_direction, e)
        beta = np.where(degenerate, g.wrap, beta)
    active = pulley & ~degenerate
    iterations = np.zeros(Tq.shape, dtype=int)
    settled = ~active
    n_max = max(0, int(max_iterations))
    for k in range(n_max + 1):
        x, z, hz = free_spans(T, B, up)
        sol = solve(x, z, Tq, w, EA)
        TA, _ = catenary_end_tensions(sol.H, sol.V, sol.L0, w)
        with np.errstate(invalid="ignore", divide="ignore"):
            t = (sol.H[..., None] * hz + (sol.V - w * sol.L0)[..., None] * up) / np.where(
                TA > 0, TA, 1.0
            )[..., None]
        # Converged where the catenary leaves along the wheel's tangent at T.
        tw = np.sin(beta)[..., None] * e + np.cos(beta)[..., None] * u
        ok = sol.status == Status.OK
        settled |= active & ok & (np.linalg.norm(t - tw, axis=-1) <= TANGENT_TOLERANCE)
        go = active & ~settled & ok
        if k == n_max or not go.any():
            break
        e_new, b_new = wheel_from_tangent(t, u, e)
        e = np.where(go[..., None], e_new, e)
        beta = np.where(go, b_new, beta)
        T_new = A + (r * (1 - np.cos(beta)))[..., None] * e + (r * np.sin(beta))[..., None] * u
        T = np.where(go[..., None], T_new, T)
        iterations += go
    status = np.array(sol.status, dtype=np.int8)
    status[active & ~settled & (status == Status.OK)] = Status.NOT_CONVERGED
    status[degenerate] = Status.DEGENERATE
    bad = ~np.isfinite(T).all(axis=-1) | ~np.isfinite(beta)
    status[bad] = Status.NON_FINITE
    with np.errstate(invalid="ignore", divide="ignore"):
        arc = np.where(pulley, r * beta / (1.0 + TA / EA), 0.0)
    L0 = np.where(np.isfinite(arc), sol.L0 + arc, 0.0)
    return RoutedCatenary(
        free=sol,
        tangent_points=np.where(pulley[..., None], T, A),
        wrap=np.where(pulley, beta, 0.0),
        swivel_direction=e,
        horizontal=hz,
        exit_tension=TA,
        exit_tangent=np.where(np.isfinite(t), t, 0.0),
        unstretched_lengths=L0,
        status=status,
        iterations=iterations,
    )
