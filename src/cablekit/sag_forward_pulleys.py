"""Forward kinematics with stretching or sagging cables over exit pulleys
(docs/cable-models.md).

Over a swivel exit pulley the cable wraps the wheel from the exit point ``A`` to the
tangent point ``T`` and runs as the free elastic catenary from ``T`` to the anchor ``B``
(:mod:`cablekit.kernels.catenary_pulley`). The wheel swivels and the wrap ``beta`` grows
until the catenary leaves the wheel tangentially, so ``T`` depends on the pose and on the
catenary's own tangent at ``T``; the paid-out unstretched length is the free catenary's
plus the wrap's ``r beta / (1 + T_T / EA)`` (``T_T`` the tension at ``T``, carried along
the frictionless arc).

**Scheme:** an outer fixed point on the tangent points around the forward kinematics with
sag of :mod:`cablekit.sag_forward`, as :func:`cablekit.kernels.catenary_pulley.
solve_routed_catenary` does for the statics. With the tangent points held fixed they are
the catenaries' fixed upper ends, and the free lengths are ``rho - e r_p alpha`` less the
wraps' unstretched lengths: Newton's iteration of :mod:`cablekit.sag_forward` on the pose
and the end forces solves that system exactly (its Jacobian with the ends fixed). From its
solution each catenary's exit-end tangent sets its wheel
(:func:`~cablekit.kernels.catenary_pulley.wheel_from_tangent`), hence a new tangent point
and wrap, and the next Newton solve starts from the previous pose and end forces. Moving
``T`` by ``delta`` turns the free catenary by about ``delta / L_f`` and so moves ``T`` by
about ``r delta / L_f``: the fixed point contracts by about ``r / L_f`` (0.006 for a 0.06 m
wheel and a 10 m cable; 4 to 6 outer iterations from the straight pulleys' tangent points
at the straight-cable pose, each Newton solve after the first 1 to 3 iterations).

**Converged** when, for every cable over a pulley, the catenary's exit-end tangent and the
wheel's tangent at ``T`` differ by at most :data:`TANGENT_TOLERANCE` (rad; then ``T`` would
move by at most ``r`` times that) and the wrap's unstretched length would change by at
most :data:`ARC_RTOL` times the cable's scale, with Newton's own test met at those tangent
points (:data:`cablekit.sag_forward.SPAN_RTOL`, :data:`~cablekit.sag_forward.EQUILIBRIUM_RTOL`).

Statuses, per pose, never NaN: Newton's (``ok``, ``slack``, ``no-equilibrium``,
``not-converged``, ``non-finite``, from the solve at the last tangent points);
``degenerate`` where at the straight-cable start an anchor lies on a swivel axis or inside
or on its wheel (the pose returned is that start, with zero forces and residuals; no
catenary is solved); ``not-converged`` where the tangent points do not settle within
:data:`MAX_TANGENT_ITERATIONS`; ``unreachable`` where the equilibrium found wraps a wheel
beyond its ``max_wrap`` (as the inverse kinematics over pulleys). The continuation retry of
:mod:`cablekit.sag_forward` is not run here (its statics' catenaries leave from their own
tangent points, not the fixed ones).
"""

from __future__ import annotations

import numpy as np

from .kernels.catenary import catenary_end_tensions
from .kernels.catenary_pulley import TANGENT_TOLERANCE, free_spans, wheel_from_tangent
from .kernels.pulley import exit_pulley_geometry
from .kernels.reference import lever_arms
from .kernels.status import Status
from .model.robot import Robot
from .sag_forward_newton import _newton
from .sag_forward_system import _loop_term, _up, _weights

__all__ = ["ARC_RTOL", "MAX_TANGENT_ITERATIONS", "TANGENT_TOLERANCE", "pulley_newton"]

MAX_TANGENT_ITERATIONS = 30
"""Outer iterations on the tangent points at most."""

ARC_RTOL = 1e-13
"""... and the wraps' unstretched lengths within this fraction of ``max(L0, 1 m)``."""


def _anchors(robot: Robot, p, R):
    return p[:, None, :] + lever_arms(R, robot.anchors)


def pulley_newton(
    robot: Robot, cm, rho, p, R, alpha, gamma, wrench, pulley_load, max_iterations
) -> dict:
    """The forward kinematics with sag over exit pulleys of N poses (module docstring).

    Parameters
    ----------
    robot : Robot
        With exit pulleys.
    cm : {'elastic', 'catenary'}
    rho : ndarray (N, m)
        Paid-out unstretched lengths (m).
    p, R, alpha : ndarray (N, 3), (N, 3, 3), (N,)
        The straight-cable forward kinematics of ``rho``: the start (m, -, rad).
    gamma : ndarray (N,)
        Pulley moment (N m).
    wrench : ndarray (N, 6) or None
    pulley_load : str or None
    max_iterations : int
        Newton iterations at most, per solve at fixed tangent points.

    Returns
    -------
    dict
        The state of :func:`cablekit.sag_forward._result` (``L0`` the cables' unstretched
        lengths, ``free_lengths`` the free catenaries'), with ``tangent_points`` (N, m, 3),
        ``wrap`` (N, m) and ``outer_iterations`` (N,).
    """

    N, m = rho.shape
    up = _up(robot)
    w, EA = _weights(robot, cm)
    s = _loop_term(robot)
    A = np.asarray(robot.exit_points, dtype=float)
    u = np.asarray(robot.exit_pulley_axis, dtype=float)
    r = np.asarray(robot.exit_pulley_radius, dtype=float)
    pulley = r > 0
    p, R, alpha = (np.array(a, dtype=float) for a in (p, R, alpha))
    g = exit_pulley_geometry(_anchors(robot, p, R), A, u, r)
    degenerate = (pulley & (g.status == Status.DEGENERATE)).any(axis=1)
    T = np.array(g.tangent_points)
    e = np.array(g.swivel_direction)
    beta = np.where(pulley, np.array(g.wrap), 0.0)
    # The wraps' unstretched lengths: at first unstretched; then at each catenary's T_T.
    arc = r * beta
    H = np.zeros((N, m))
    V = np.zeros((N, m))
    free = rho - s * alpha[:, None] - arc
    status = np.full(N, int(Status.NOT_CONVERGED), dtype=np.int8)
    status[degenerate] = Status.DEGENERATE
    iterations = np.zeros(N, dtype=int)
    outer = np.zeros(N, dtype=int)
    span_res = np.zeros(N)
    eq_res = np.zeros(N)
    active = ~degenerate
    lscale = np.maximum(np.abs(rho), 1.0)
    for k in range(MAX_TANGENT_ITERATIONS):
        a = np.flatnonzero(active)
        if a.size == 0:
            break
        out = _newton(
            robot,
            cm,
            rho[a] - arc[a],
            p[a],
            R[a],
            alpha[a],
            gamma[a],
            None if wrench is None else wrench[a],
            pulley_load,
            max_iterations,
            exits=T[a],
            start=None if k == 0 else (H[a], V[a]),
        )
        p[a], R[a], alpha[a], H[a], V[a] = out["p"], out["R"], out["alpha"], out["H"], out["V"]
        free[a] = out["L0"]
        iterations[a] += out["iterations"]
        outer[a] += 1
        span_res[a], eq_res[a] = out["span_residual"], out["equilibrium_residual"]
        st = out["status"]
        status[a] = st
        good = st == Status.OK
        # Each catenary's tangent at T, from T towards B: it sets the wheel.
        B = _anchors(robot, p[a], R[a])
        _, _, hz = free_spans(T[a], B, up)
        TA, _ = catenary_end_tensions(H[a], V[a], free[a], w)
        with np.errstate(invalid="ignore", divide="ignore"):
            t = (H[a][..., None] * hz + (V[a] - w * free[a])[..., None] * up) / np.where(
                TA > 0, TA, 1.0
            )[..., None]
        tw = np.sin(beta[a])[..., None] * e[a] + np.cos(beta[a])[..., None] * u
        e_new, b_new = wheel_from_tangent(t, u, e[a])
        b_new = np.where(pulley, b_new, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            arc_new = r * b_new / (1.0 + TA / EA)
        mismatch = np.where(pulley, np.linalg.norm(t - tw, axis=-1), 0.0).max(axis=1)
        darc = (np.abs(arc_new - arc[a]) / lscale[a]).max(axis=1)
        finite = np.isfinite(arc_new).all(axis=1) & np.isfinite(mismatch)
        settled = good & finite & (mismatch <= TANGENT_TOLERANCE) & (darc <= ARC_RTOL)
        go = good & finite & ~settled
        # Poses whose Newton solve failed keep its status; settled ones are done.
        active[a[~go]] = False
        status[a[go]] = Status.NOT_CONVERGED
        kk = a[go]
        e[kk], beta[kk], arc[kk] = e_new[go], b_new[go], arc_new[go]
        T[kk] = (
            A
            + (r * (1 - np.cos(beta[kk])))[..., None] * e[kk]
            + (r * np.sin(beta[kk]))[..., None] * u
        )
    beyond = (pulley & (beta > robot.exit_pulley_max_wrap)).any(axis=1)
    status[(status == Status.OK) & beyond] = Status.UNREACHABLE
    return dict(
        p=p,
        R=R,
        alpha=alpha,
        H=H,
        V=V,
        L0=rho - s * alpha[:, None],
        free_lengths=free,
        w=w,
        status=status,
        iterations=iterations,
        span_residual=span_res,
        equilibrium_residual=eq_res,
        tangent_points=np.where(pulley[..., None], T, A),
        wrap=beta,
        outer_iterations=outer,
    )
