"""Compiled right-hand side and RK4 integrator of the simulation with catenary cables.

The twin of :func:`cablekit.simulation.dynamics.rhs` with the catenary branches of
:mod:`cablekit.simulation.catenary` (tested against it on random states): the platform's
equations are those of :func:`cablekit.simulation.kernels.rhs_kernel`, the cable forces
come from the compiled catenary solve (:func:`cablekit.kernels.catenary_compiled.solve_spans_one`),
warm-started per branch from its last solution (the previous stage or step), with the
reference's cold start as a fall-back; over a swivel exit pulley, the fixed point on the
tangent point of :func:`cablekit.simulation.catenary.routed_catenary_branches`
(:func:`routed_branch`), warm-started from the last wheel too. Imported and compiled only
by a catenary simulation: a straight one never compiles this module.

A branch whose catenary does not converge (or has no solution: a drum paid in too far)
stops the run with that status (``not-converged``, ``infeasible``, ``non-finite``), the
time, the branch and the span residual, a degenerate wrap (the anchor on the swivel axis,
inside or on the wheel) with ``degenerate``, a tangent point that does not settle with
``not-converged`` and the tangents' mismatch: never NaN forces. The other checks are those of
:func:`cablekit.simulation.kernels.integrate_kernel` (``non-finite``, ``constraint-drift``,
``energy`` with the strain ``max(T_A, T_B) / EA``, ``free-fall`` with every branch slack).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..kernels.catenary import MAX_ITERATIONS
from ..kernels.catenary_compiled import solve_spans_one
from ..kernels.catenary_pulley import MAX_TANGENT_ITERATIONS, TANGENT_TOLERANCE
from ..kernels.geometry import length_floor
from ..kernels.routing import pulley_branch
from ..kernels.status import Status
from .kernels import (
    SPEED_LIMIT,
    STRAIN_LIMIT,
    _drive_at,
    _unit_quaternion_matrix,
    platform_rates,
    rk4_advance,
    rk4_stage,
)

__all__ = ["rhs_catenary", "integrate_catenary"]

OK = int(Status.OK)
NON_FINITE = int(Status.NON_FINITE)
CONSTRAINT_DRIFT = int(Status.CONSTRAINT_DRIFT)
ENERGY = int(Status.ENERGY)
FREE_FALL = int(Status.FREE_FALL)
DEGENERATE = int(Status.DEGENERATE)
NOT_CONVERGED = int(Status.NOT_CONVERGED)
TWO_PI = 2.0 * math.pi
WARM_SIZE = 7
"""Per-branch warm start: ``[H, V, e (3), beta, T_A]`` (the wheel's part unused without an
exit pulley; ``e = 0``: not yet solved)."""


@njit(cache=True)
def routed_branch(bx, by, bz, i, L, wi, eai, cat, floor, warm):
    """The catenary of branch ``i`` over its exit pulley at paid-out length ``L``.

    The fixed point of :func:`cablekit.simulation.catenary.routed_catenary_branches` for
    one branch, from the wheel and forces in ``warm[i]`` (``[H, V, e (3), beta, T_A]``, the
    last stage's or step's; ``e = 0``: the straight pulley's wheel and the cold catenary
    start), which it overwrites on success.

    Returns
    -------
    Tx, Ty, Tz : float
        The tangent point (m).
    Lf, H, V : float
        The free catenary's unstretched length (m) and anchor forces (N).
    status : int
    residual : float
        The span residual (m), or the tangents' mismatch (rad) where the tangent point did
        not settle.
    """
    w, up, a, radius, axis, ref, wmax, _ = cat
    r = radius[i]
    ax, ay, az = a[i, 0], a[i, 1], a[i, 2]
    ux, uy, uz = axis[i, 0], axis[i, 1], axis[i, 2]
    _, wrap0, _, _, _, _, _, _, pst = pulley_branch(
        bx, by, bz, ax, ay, az, ux, uy, uz, ref[i, 0], ref[i, 1], ref[i, 2], r, wmax[i], floor
    )
    if pst == DEGENERATE:
        return ax, ay, az, L, 0.0, 0.0, DEGENERATE, 0.0
    e0, e1, e2 = warm[i, 2], warm[i, 3], warm[i, 4]
    if e0 == 0.0 and e1 == 0.0 and e2 == 0.0:
        dx, dy, dz = bx - ax, by - ay, bz - az
        al = dx * ux + dy * uy + dz * uz
        px, py, pz = dx - al * ux, dy - al * uy, dz - al * uz
        hp = math.sqrt(px * px + py * py + pz * pz)
        e0, e1, e2 = px / hp, py / hp, pz / hp
        beta = wrap0
        TA = 0.0
        Hw = 0.0
        Vw = 0.0
    else:
        beta = warm[i, 5]
        TA = warm[i, 6]
        Hw = warm[i, 0]
        Vw = warm[i, 1]
    H = 0.0
    V = 0.0
    Lf = L
    Tx, Ty, Tz = ax, ay, az
    status = NOT_CONVERGED
    res = 0.0
    for it in range(MAX_TANGENT_ITERATIONS + 1):
        sb = math.sin(beta)
        cb = math.cos(beta)
        Tx = ax + r * (1.0 - cb) * e0 + r * sb * ux
        Ty = ay + r * (1.0 - cb) * e1 + r * sb * uy
        Tz = az + r * (1.0 - cb) * e2 + r * sb * uz
        arc = r * beta / (1.0 + TA / eai)
        Lf = L - arc
        d0, d1, d2 = bx - Tx, by - Ty, bz - Tz
        zz = d0 * up[0] + d1 * up[1] + d2 * up[2]
        h0, h1, h2 = d0 - zz * up[0], d1 - zz * up[1], d2 - zz * up[2]
        xx = math.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
        chord = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if wi == 0.0 and Lf >= chord and Lf > 0.0:
            # weightless and slack: no force, it leaves along its chord
            H = 0.0
            V = 0.0
            TAn = 0.0
            t0, t1, t2 = d0 / chord, d1 / chord, d2 / chord
        else:
            H, V, st, res, _ = solve_spans_one(xx, zz, Lf, wi, eai, Hw, Vw, MAX_ITERATIONS)
            if st != OK:
                return Tx, Ty, Tz, Lf, 0.0, 0.0, st, res
            c = V - wi * Lf
            TAn = math.sqrt(H * H + c * c)
            if xx > 0.0:
                q0, q1, q2 = h0 / xx, h1 / xx, h2 / xx
            else:
                q0, q1, q2 = 0.0, 0.0, 0.0
            t0 = (H * q0 + c * up[0]) / TAn
            t1 = (H * q1 + c * up[1]) / TAn
            t2 = (H * q2 + c * up[2]) / TAn
        g0 = t0 - (sb * e0 + cb * ux)
        g1 = t1 - (sb * e1 + cb * uy)
        g2 = t2 - (sb * e2 + cb * uz)
        res_t = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
        arc_new = r * beta / (1.0 + TAn / eai)
        if res_t <= TANGENT_TOLERANCE and abs(arc_new - arc) <= 1e-13 * max(L, 1.0):
            status = OK
            break
        if it == MAX_TANGENT_ITERATIONS:
            res = res_t
            break
        TA = TAn
        Hw = H
        Vw = V
        # the wheel that the catenary leaves tangentially (catenary_pulley.wheel_from_tangent)
        al = t0 * ux + t1 * uy + t2 * uz
        p0, p1, p2 = t0 - al * ux, t1 - al * uy, t2 - al * uz
        sp = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
        if sp > 1e-15:
            sg = -1.0 if p0 * e0 + p1 * e1 + p2 * e2 < 0.0 else 1.0
            e0, e1, e2 = sg * p0 / sp, sg * p1 / sp, sg * p2 / sp
        beta = math.atan2(t0 * e0 + t1 * e1 + t2 * e2, al)
        if beta < 0.0:
            beta += TWO_PI
    if status == OK:
        warm[i, 0] = H
        warm[i, 1] = V
        warm[i, 2] = e0
        warm[i, 3] = e1
        warm[i, 4] = e2
        warm[i, 5] = beta
        warm[i, 6] = TA
    return Tx, Ty, Tz, Lf, H, V, status, res


@njit(cache=True)
def rhs_catenary(y, rho, rate, p, cat, warm, dy, tau, strain, slack, fail):
    """Right-hand side for one state with catenary branches.

    Parameters
    ----------
    y : (15,) state.
    rho, rate : (m,) paid-out lengths and rates.
    p : tuple
        ``(a, b, ea, cd, e, mass, inertia, inertia_inv, ip, friction, n, has_pulley, g,
        gamma, env)`` as :meth:`cablekit.simulation.dynamics.DynamicsModel.kernel_arrays`.
    cat : tuple
        ``(w (m,), up (3,), exit points (m, 3), radius (m,), axis (m, 3), reference
        directions (m, 3), max_wrap (m,), extent)``: the exit pulleys as
        :func:`cablekit.kernels.routing.pulley_branch` takes them (radius 0: a branch
        without one, :func:`kernel_parameters`).
    warm : (m, WARM_SIZE)
        Each branch's last solution (:data:`WARM_SIZE`), read as the start and overwritten.
    dy, tau, strain : outputs (15,), (m,), (m,).
    slack : (m,) bool output.
    fail : (4,) output
        ``[status, branch, residual, kind]`` of the first branch whose solve failed (status
        0: none); kind 0: the span residual (m), 1: the tangents' mismatch at the wheel
        (rad).

    Returns
    -------
    int
        The number of taut branches.
    """
    a, b, ea, cd, e, mass, inertia, inertia_inv, ip, friction, n, has_pulley, g, gamma, env = p
    w, up = cat[0], cat[1]
    radius = cat[3]
    extent = cat[7]
    m = a.shape[0]
    nq = math.sqrt(y[3] * y[3] + y[4] * y[4] + y[5] * y[5] + y[6] * y[6])
    qw = y[3] / nq
    qx = y[4] / nq
    qy = y[5] / nq
    qz = y[6] / nq
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = _unit_quaternion_matrix(qw, qx, qy, qz)
    wb0, wb1, wb2 = y[10], y[11], y[12]
    ww0 = R00 * wb0 + R01 * wb1 + R02 * wb2
    ww1 = R10 * wb0 + R11 * wb1 + R12 * wb2
    ww2 = R20 * wb0 + R21 * wb1 + R22 * wb2
    fx = mass * g[0]
    fy = mass * g[1]
    fz = mass * g[2]
    mx = 0.0
    my = 0.0
    mz = 0.0
    qa = 0.0
    taut = 0
    fail[0] = 0.0
    for i in range(m):
        r0 = R00 * b[i, 0] + R01 * b[i, 1] + R02 * b[i, 2]
        r1 = R10 * b[i, 0] + R11 * b[i, 1] + R12 * b[i, 2]
        r2 = R20 * b[i, 0] + R21 * b[i, 1] + R22 * b[i, 2]
        L = rho[i] - e[i] * y[13]
        Ldot = rate[i] - e[i] * y[14]
        wi = w[i]
        Ax, Ay, Az = a[i, 0], a[i, 1], a[i, 2]
        Lf = L
        routed = radius[i] > 0.0
        H = 0.0
        V = 0.0
        if routed:
            floor = length_floor(y[0], y[1], y[2], extent)
            Ax, Ay, Az, Lf, H, V, st, res = routed_branch(
                y[0] + r0, y[1] + r1, y[2] + r2, i, L, wi, ea[i], cat, floor, warm
            )
            if st != OK:
                if fail[0] == 0.0:
                    fail[0] = st
                    fail[1] = i
                    fail[2] = res
                    fail[3] = 1.0 if st == NOT_CONVERGED and res < 1.0 else 0.0
                H = 0.0
                V = 0.0
        d0 = y[0] + r0 - Ax
        d1 = y[1] + r1 - Ay
        d2 = y[2] + r2 - Az
        zz = d0 * up[0] + d1 * up[1] + d2 * up[2]
        h0 = d0 - zz * up[0]
        h1 = d1 - zz * up[1]
        h2 = d2 - zz * up[2]
        xx = math.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
        chord = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if xx > 0.0:
            e0, e1, e2 = h0 / xx, h1 / xx, h2 / xx
        else:
            e0, e1, e2 = 0.0, 0.0, 0.0
        loose = wi == 0.0 and Lf >= chord and Lf > 0.0
        if not loose and not routed:
            H, V, st, res, _ = solve_spans_one(
                xx, zz, L, wi, ea[i], warm[i, 0], warm[i, 1], MAX_ITERATIONS
            )
            if st != OK:
                if fail[0] == 0.0:
                    fail[0] = st
                    fail[1] = i
                    fail[2] = res
                H = 0.0
                V = 0.0
            else:
                warm[i, 0] = H
                warm[i, 1] = V
        F0 = H * e0 + V * up[0]
        F1 = H * e1 + V * up[1]
        F2 = H * e2 + V * up[2]
        TB = math.sqrt(H * H + V * V)
        c = wi * Lf
        TA = math.sqrt(H * H + (V - c) * (V - c))
        if TB > 0.0:
            t0, t1, t2 = F0 / TB, F1 / TB, F2 / TB
        else:
            t0, t1, t2 = d0 / chord, d1 / chord, d2 / chord
        T = TB
        is_taut = TB > c  # holds more than its own weight (w = 0: any tension)
        if is_taut:
            vb0 = y[7] + ww1 * r2 - ww2 * r1
            vb1 = y[8] + ww2 * r0 - ww0 * r2
            vb2 = y[9] + ww0 * r1 - ww1 * r0
            sdot = (d0 * vb0 + d1 * vb1 + d2 * vb2) / chord - Ldot
            T = TB + cd[i] * sdot / L
            if T < 0.0:
                T = 0.0
            taut += 1
        slack[i] = not is_taut
        mu = 0.0
        if not loose and TB > 0.0:
            zA = Ax * up[0] + Ay * up[1] + Az * up[2]
            mu = -TA * (1.0 + 0.5 * TA / ea[i]) + wi * zA
        tau[i] = T
        strain[i] = max(TA, TB) / ea[i]
        f0 = -T * t0
        f1 = -T * t1
        f2 = -T * t2
        fx += f0
        fy += f1
        fz += f2
        mx += r1 * f2 - r2 * f1
        my += r2 * f0 - r0 * f2
        mz += r0 * f1 - r1 * f0
        qa += e[i] * (mu - (T - TB))
    platform_rates(
        y, (qw, qx, qy, qz), (R00, R01, R02, R10, R11, R12, R20, R21, R22), (fx, fy, fz),
        (mx, my, mz), qa, mass, inertia, inertia_inv, ip, friction, n, has_pulley, gamma, env,
        dy,
    )  # fmt: skip
    return taut


@njit(cache=True)
def _integrate(
    y0, t0, h, n_steps, record_every, t_drive, dt_drive, rho_s, rate_s, p, cat, warm,
    free_fall_limit, out_t, out_y, out_tau, out_slack, slack_events, fail,
):  # fmt: skip
    # The steps of cablekit.simulation.kernels.integrate_kernel (rk4_stage, rk4_advance: one
    # call site of the right-hand side in one flat loop over the evaluations), a failed
    # catenary solve stopping the run after the stage where it failed.
    m = rho_s.shape[1]
    y = np.empty(15)
    for j in range(15):
        y[j] = y0[j]
    k = np.empty((4, 15))
    tmp = np.empty(15)
    tau = np.empty(m)
    strain = np.empty(m)
    slack = np.empty(m, dtype=np.bool_)  # written by every evaluation
    rho = np.empty(m)
    rate = np.empty(m)
    was_slack = np.empty(m, dtype=np.bool_)  # set from the first evaluation
    rec = 0
    status = OK
    fall = 0.0
    fall_run = 0.0
    step = 0
    t = t0
    s = 0
    while True:
        dt = rk4_stage(s, h, y, k, tmp)
        if s == 1 or s == 3 or (s == 0 and step == 0):
            _drive_at(t + dt, t_drive, dt_drive, rho_s, rate_s, rho, rate)
        taut = rhs_catenary(tmp, rho, rate, p, cat, warm, k[s], tau, strain, slack, fail)
        if s > 0 and fail[0] != 0.0:
            status = int(fail[0])
            break
        if s == 0:
            if fail[0] != 0.0:
                status = int(fail[0])
            if step == 0:
                for i in range(m):
                    was_slack[i] = slack[i]
            else:
                speed = math.sqrt(y[7] * y[7] + y[8] * y[8] + y[9] * y[9])
                spin = 0.1 * math.sqrt(y[10] * y[10] + y[11] * y[11] + y[12] * y[12])
                if speed > SPEED_LIMIT or spin > SPEED_LIMIT or 0.04 * abs(y[14]) > SPEED_LIMIT:
                    status = ENERGY
                over = False
                for i in range(m):
                    if strain[i] > STRAIN_LIMIT:
                        over = True
                    if slack[i] and not was_slack[i]:
                        slack_events[i] += 1
                    was_slack[i] = slack[i]
                if over:
                    status = ENERGY
                if taut == 0:
                    fall += h
                    fall_run += h
                    if fall_run > free_fall_limit and status == OK:
                        status = FREE_FALL
                else:
                    fall_run = 0.0
            if step == 0 or step % record_every == 0 or status != OK:
                if rec < out_t.shape[0]:
                    out_t[rec] = t
                    for j in range(15):
                        out_y[rec, j] = y[j]
                    for i in range(m):
                        out_tau[rec, i] = tau[i]
                        out_slack[rec, i] = slack[i]
                    rec += 1
            if status != OK or step >= n_steps:
                break
        if s < 3:
            s += 1
            continue
        s = 0
        status = rk4_advance(y, k, h)
        step += 1
        t = t0 + step * h
        if status != OK:
            break
    return status, rec, step, fall


def kernel_parameters(model) -> tuple:
    """The model's parameters as the compiled functions take them: (p, cat)."""
    arrays = model.kernel_arrays()[:15]
    w, up = model.catenary
    m = model.n_cables
    if model.exit_pulleys is None:
        radius, axis, ref, wmax, extent = (
            np.zeros(m),
            np.zeros((m, 3)),
            np.zeros((m, 3)),
            np.zeros(m),
            0.0,
        )
    else:
        radius, axis, ref, wmax, extent = model.exit_pulleys
    c = np.ascontiguousarray
    return arrays, (
        c(w, dtype=float), c(up, dtype=float), c(model.exit_points, dtype=float),
        c(radius, dtype=float), c(axis, dtype=float), c(ref, dtype=float), c(wmax, dtype=float),
        float(extent),
    )  # fmt: skip


def integrate_catenary(model, y0, t0, h, n_steps, record_every, drive, free_fall_limit, warm):
    """Integrate a catenary simulation (:func:`cablekit.simulation.simulate`'s compiled path).

    Parameters
    ----------
    model : DynamicsModel
        With ``catenary`` set.
    y0 : ndarray (15,)
    t0, h : float
        Start time and step (s).
    n_steps, record_every : int
    drive : Drive
    free_fall_limit : float
        s.
    warm : ndarray (m, 2)
        Starting (H, V) per branch (e.g. the start equilibrium's), updated in place.

    Returns
    -------
    status : int
    t, y, tau : ndarray (n, ), (n, 15), (n, m)
        Recorded times, states and anchor tensions.
    slack : ndarray (n, m) of bool
    slack_events : ndarray (m,) of int
    steps : int
    fall : float
        Time with every branch slack (s).
    fail : ndarray (3,)
        ``[status, branch, residual (m)]`` of a failed catenary solve (status 0: none).
    """
    p, cat = kernel_parameters(model)
    m = model.n_cables
    n_out = n_steps // record_every + 2
    out_t = np.zeros(n_out)
    out_y = np.zeros((n_out, 15))
    out_tau = np.zeros((n_out, m))
    out_slack = np.zeros((n_out, m), dtype=np.bool_)
    events = np.zeros(m, dtype=np.int64)
    fail = np.zeros(4)
    code, rec, done, fall = _integrate(
        np.ascontiguousarray(y0, dtype=float), float(t0), float(h), int(n_steps),
        int(record_every), float(drive.t0), float(drive.dt), drive.rho, drive.rho_rate, p, cat,
        warm, float(free_fall_limit), out_t, out_y, out_tau, out_slack, events, fail,
    )  # fmt: skip
    return (
        int(code),
        out_t[:rec],
        out_y[:rec],
        out_tau[:rec],
        out_slack[:rec],
        events,
        int(done),
        float(fall),
        fail,
    )


def rhs_catenary_state(model, y, rho, rate, warm=None):
    """The compiled right-hand side at one state (tests): ``(dy, tau, slack, fail)``."""
    p, cat = kernel_parameters(model)
    m = model.n_cables
    warm = np.zeros((m, WARM_SIZE)) if warm is None else warm
    dy = np.empty(15)
    tau = np.empty(m)
    strain = np.empty(m)
    slack = np.zeros(m, dtype=np.bool_)
    fail = np.zeros(4)
    rhs_catenary(
        np.ascontiguousarray(y, dtype=float),
        np.ascontiguousarray(rho, dtype=float),
        np.ascontiguousarray(rate, dtype=float),
        p,
        cat,
        warm,
        dy,
        tau,
        strain,
        slack,
        fail,
    )
    return dy, tau, slack, fail
