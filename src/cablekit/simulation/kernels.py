"""Compiled (Numba) right-hand side and fixed-step integrator of the elastic dynamics.

The right-hand side is the same model as :func:`cablekit.simulation.dynamics.rhs` (tested
against it on random states), written as scalar loops for speed. The integrator is the
classical fourth-order Runge-Kutta scheme with a fixed step ``h``; the quaternion is
renormalised after every step. RK4 is stable for purely oscillatory modes with
``omega h < 2.8``; the default step (see :func:`cablekit.simulation.simulate`) keeps
``omega_max h <= 0.25`` so the fastest mode (the pulley, ~150 Hz) is resolved with about 25
steps per period and an amplitude error per period below 1e-5.

Blow-up checks after every step (codes of :class:`cablekit.kernels.status.Status`):

- ``non-finite``: a NaN or infinity in the state;
- ``constraint-drift``: the quaternion's norm drifted by more than 1e-6 within one step
  (it stays within ~1e-12 for a resolved motion);
- ``energy``: a speed beyond :data:`SPEED_LIMIT` or a strain beyond
  :data:`STRAIN_LIMIT`, which no cable robot survives (the integration is unstable);
- ``free-fall``: every branch slack for longer than the allowed free-fall time.

Integration stops at the first of these; the caller turns the code into a status and advice.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..kernels.geometry import length_floor
from ..kernels.routing import pulley_branch
from ..kernels.status import Status

__all__ = [
    "rhs_kernel",
    "integrate_kernel",
    "platform_rates",
    "rk4_stage",
    "rk4_advance",
    "SPEED_LIMIT",
    "STRAIN_LIMIT",
]

OK = int(Status.OK)
NON_FINITE = int(Status.NON_FINITE)
CONSTRAINT_DRIFT = int(Status.CONSTRAINT_DRIFT)
ENERGY = int(Status.ENERGY)
FREE_FALL = int(Status.FREE_FALL)
SPEED_LIMIT = 50.0
"""m/s of the centre of mass, or rad/s x 0.1 m of the platform or pulley, beyond which the
integration is declared unstable."""
STRAIN_LIMIT = 0.05
"""Cable strain (5 %) beyond which the integration is declared unstable: real cables break
at about 2-3 %."""


@njit(cache=True, inline="always")
def _drive_at(t, t0, dts, rho_s, rate_s, rho, rate):
    n, m = rho_s.shape
    if n == 1:
        for i in range(m):
            rho[i] = rho_s[0, i]
            rate[i] = 0.0
        return
    x = (t - t0) / dts
    # Held before the first sample and after the last, but at the samples themselves the
    # interpolant (their rates): a pre-tensioned drive's first rate is not 0.
    if x < 0.0:
        for i in range(m):
            rho[i] = rho_s[0, i]
            rate[i] = 0.0
        return
    if x > n - 1:
        for i in range(m):
            rho[i] = rho_s[n - 1, i]
            rate[i] = 0.0
        return
    k = np.int64(np.floor(x))  # a cast: int() compiles an implementation of its own
    if k > n - 2:
        k = n - 2
    u = x - k
    u2 = u * u
    u3 = u2 * u
    h00 = 2 * u3 - 3 * u2 + 1
    h10 = u3 - 2 * u2 + u
    h01 = -2 * u3 + 3 * u2
    h11 = u3 - u2
    d00 = 6 * u2 - 6 * u
    d10 = 3 * u2 - 4 * u + 1
    d01 = 6 * u - 6 * u2
    d11 = 3 * u2 - 2 * u
    for i in range(m):
        p0 = rho_s[k, i]
        p1 = rho_s[k + 1, i]
        m0 = rate_s[k, i] * dts
        m1 = rate_s[k + 1, i] * dts
        rho[i] = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1
        rate[i] = (d00 * p0 + d10 * m0 + d01 * p1 + d11 * m1) / dts


@njit(cache=True, inline="always")
def _unit_quaternion_matrix(w, x, y, z):
    """The rotation matrix of the unit quaternion (w, x, y, z) as 9 numbers, row by row:
    scalars instead of a (3, 3) array (no allocation per call, and no array read per use:
    each read is compiled code of its own)."""
    return (
        1 - 2 * (y * y + z * z),
        2 * (x * y - w * z),
        2 * (x * z + w * y),
        2 * (x * y + w * z),
        1 - 2 * (x * x + z * z),
        2 * (y * z - w * x),
        2 * (x * z - w * y),
        2 * (y * z + w * x),
        1 - 2 * (x * x + y * y),
    )


@njit(cache=True)
def rhs_kernel(
    y,
    rho,
    rate,
    a,
    b,
    ea,
    cd,
    e,
    mass,
    inertia,
    inertia_inv,
    ip,
    friction,
    n,
    has_pulley,
    g,
    gamma,
    env,
    pulleys,
    dy,
    tau,
    strain,
):
    """Right-hand side for one state; writes ``dy`` (15,), ``tau`` (m,) and ``strain`` (m,).

    ``pulleys`` is None for straight branches (that code is then all that is compiled), or
    ``(radius, axis, reference, max_wrap, extent)`` of the exit pulleys
    (:func:`cablekit.kernels.routing.pulley_branch`): the length is then the routed one and
    the force acts along the free segment. Returns the number of taut branches.
    """
    m = a.shape[0]
    # The state's components read once (each array read is compiled code of its own).
    px, py, pz = y[0], y[1], y[2]
    vx, vy, vz = y[7], y[8], y[9]
    alpha, alpha_rate = y[13], y[14]
    nq = np.sqrt(y[3] * y[3] + y[4] * y[4] + y[5] * y[5] + y[6] * y[6])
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
    for i in range(m):
        b0, b1, b2 = b[i, 0], b[i, 1], b[i, 2]
        r0 = R00 * b0 + R01 * b1 + R02 * b2
        r1 = R10 * b0 + R11 * b1 + R12 * b2
        r2 = R20 * b0 + R21 * b1 + R22 * b2
        if pulleys is None:
            d0 = px + r0 - a[i, 0]
            d1 = py + r1 - a[i, 1]
            d2 = pz + r2 - a[i, 2]
            ln = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
            u0 = d0 / ln
            u1 = d1 / ln
            u2 = d2 / ln
        else:
            ln, _, _, _, _, u0, u1, u2, _ = pulley_branch(
                px + r0, py + r1, pz + r2, a[i, 0], a[i, 1], a[i, 2],
                pulleys[1][i, 0], pulleys[1][i, 1], pulleys[1][i, 2],
                pulleys[2][i, 0], pulleys[2][i, 1], pulleys[2][i, 2],
                pulleys[0][i], pulleys[3][i],
                length_floor(px, py, pz, pulleys[4]),
            )  # fmt: skip
        L = rho[i] - e[i] * alpha
        s = ln - L
        strain[i] = s / L
        t = 0.0
        tr = 0.0
        if s > 0.0:
            vb0 = vx + ww1 * r2 - ww2 * r1
            vb1 = vy + ww2 * r0 - ww0 * r2
            vb2 = vz + ww0 * r1 - ww1 * r0
            sdot = u0 * vb0 + u1 * vb1 + u2 * vb2 - (rate[i] - e[i] * alpha_rate)
            te = ea[i] * s / L
            t = te + cd[i] * sdot / L
            if t < 0.0:
                t = 0.0
            tr = 0.5 * te * s / L
            taut += 1
        tau[i] = t
        f0 = -t * u0
        f1 = -t * u1
        f2 = -t * u2
        fx += f0
        fy += f1
        fz += f2
        mx += r1 * f2 - r2 * f1
        my += r2 * f0 - r0 * f2
        mz += r0 * f1 - r1 * f0
        qa -= e[i] * (t + tr)
    platform_rates(
        y, (qw, qx, qy, qz), (R00, R01, R02, R10, R11, R12, R20, R21, R22), (fx, fy, fz),
        (mx, my, mz), qa, mass, inertia, inertia_inv, ip, friction, n, has_pulley, gamma, env,
        dy,
    )  # fmt: skip
    return taut


@njit(cache=True, inline="always")
def platform_rates(
    y, q, R, force, moment, qa, mass, inertia, inertia_inv, ip, friction, n, has_pulley, gamma,
    env, dy,
):  # fmt: skip
    """The rigid platform's and the pulley loop's rates: writes ``dy`` (15,).

    The part of the right-hand side that every cable model shares (straight,
    :func:`rhs_kernel`; catenary, :func:`cablekit.simulation.catenary_kernels.rhs_catenary`).
    Inlined into each (as the RK4 helpers and the drive): compiled as functions of their
    own they cost a straight run's first compile 0.3 to 0.4 s of CPU more (their wrappers
    and modules), inlined nothing measurable; the right-hand side itself inlined into the
    integrator would cost 1.2 s more (the compile grows faster than the function). Measured
    on a 2-core AMD EPYC at load 9, each variant compiled 3 or 4 times in fresh processes.

    Parameters
    ----------
    y : (15,) state.
    q : tuple of 4 floats
        The normalised quaternion (w, x, y, z).
    R : tuple of 9 floats
        Its rotation matrix, row by row.
    force, moment : tuples of 3 floats
        The total force (N) and moment about P (N m) in the world frame, gravity and cables.
    qa : float
        The generalised force on the pulley angle from the cables (N m per rad).
    mass, inertia, inertia_inv, ip, friction, n, has_pulley, gamma, env
        As :meth:`cablekit.simulation.dynamics.DynamicsModel.kernel_arrays`.
    """
    qw, qx, qy, qz = q
    R00, R01, R02, R10, R11, R12, R20, R21, R22 = R
    fx, fy, fz = force
    mx, my, mz = moment
    wb0, wb1, wb2 = y[10], y[11], y[12]
    alpha_rate = y[14]
    n0, n1, n2 = n[0], n[1], n[2]
    h = 0.0
    if has_pulley:
        qa += gamma - friction * alpha_rate
        if env:
            mx += gamma * (R00 * n0 + R01 * n1 + R02 * n2)
            my += gamma * (R10 * n0 + R11 * n1 + R12 * n2)
            mz += gamma * (R20 * n0 + R21 * n1 + R22 * n2)
        h = ip * (wb0 * n0 + wb1 * n1 + wb2 * n2 + alpha_rate)
    else:
        qa = 0.0
    # moment in the body frame
    mb0 = R00 * mx + R10 * my + R20 * mz
    mb1 = R01 * mx + R11 * my + R21 * mz
    mb2 = R02 * mx + R12 * my + R22 * mz
    H0 = inertia[0, 0] * wb0 + inertia[0, 1] * wb1 + inertia[0, 2] * wb2 + h * n0
    H1 = inertia[1, 0] * wb0 + inertia[1, 1] * wb1 + inertia[1, 2] * wb2 + h * n1
    H2 = inertia[2, 0] * wb0 + inertia[2, 1] * wb1 + inertia[2, 2] * wb2 + h * n2
    c0 = mb0 - qa * n0 - (wb1 * H2 - wb2 * H1)
    c1 = mb1 - qa * n1 - (wb2 * H0 - wb0 * H2)
    c2 = mb2 - qa * n2 - (wb0 * H1 - wb1 * H0)
    a0 = inertia_inv[0, 0] * c0 + inertia_inv[0, 1] * c1 + inertia_inv[0, 2] * c2
    a1 = inertia_inv[1, 0] * c0 + inertia_inv[1, 1] * c1 + inertia_inv[1, 2] * c2
    a2 = inertia_inv[2, 0] * c0 + inertia_inv[2, 1] * c1 + inertia_inv[2, 2] * c2
    dy[0] = y[7]
    dy[1] = y[8]
    dy[2] = y[9]
    dy[3] = 0.5 * (-qx * wb0 - qy * wb1 - qz * wb2)
    dy[4] = 0.5 * (qw * wb0 + qy * wb2 - qz * wb1)
    dy[5] = 0.5 * (qw * wb1 + qz * wb0 - qx * wb2)
    dy[6] = 0.5 * (qw * wb2 + qx * wb1 - qy * wb0)
    dy[7] = fx / mass
    dy[8] = fy / mass
    dy[9] = fz / mass
    dy[10] = a0
    dy[11] = a1
    dy[12] = a2
    dy[13] = alpha_rate
    if has_pulley:
        dy[14] = qa / ip - (a0 * n0 + a1 * n1 + a2 * n2)
    else:
        dy[14] = 0.0


@njit(cache=True, inline="always")
def rk4_stage(s, h, y, k, tmp):
    """The state of RK4 stage ``s`` (0 to 3) into ``tmp`` (15,): ``y``, then ``y + c h
    k[s - 1]`` with ``c`` = 1/2, 1/2, 1. Returns the stage's time offset ``c h`` (s)."""
    c = 0.0 if s == 0 else (0.5 if s < 3 else 1.0)
    for j in range(15):
        tmp[j] = y[j] if s == 0 else y[j] + c * h * k[s - 1, j]
    return c * h


@njit(cache=True, inline="always")
def rk4_advance(y, k, h):
    """One RK4 step from the stages' rates ``k`` (4, 15): ``y`` advanced in place, its
    quaternion renormalised. Returns ``OK``, ``NON_FINITE`` or ``CONSTRAINT_DRIFT`` (the
    quaternion's norm off by more than 1e-6: ``y`` then not renormalised)."""
    for j in range(15):
        y[j] += h / 6.0 * (k[0, j] + 2.0 * k[1, j] + 2.0 * k[2, j] + k[3, j])
    nq = np.sqrt(y[3] * y[3] + y[4] * y[4] + y[5] * y[5] + y[6] * y[6])
    for j in range(15):
        if not abs(y[j]) < np.inf:
            return NON_FINITE
    if abs(nq - 1.0) > 1e-6:
        return CONSTRAINT_DRIFT
    for j in range(4):
        y[3 + j] /= nq
    return OK


@njit(cache=True, inline="always")
def _record(out_y, out_tau, r, y, tau):
    # Element loops: a slice assignment compiles a shape check with its message (seconds).
    for j in range(y.shape[0]):
        out_y[r, j] = y[j]
    for i in range(tau.shape[0]):
        out_tau[r, i] = tau[i]


@njit(cache=True)
def integrate_kernel(
    y0,
    t0,
    h,
    n_steps,
    record_every,
    t_drive,
    dt_drive,
    rho_s,
    rate_s,
    a,
    b,
    ea,
    cd,
    e,
    mass,
    inertia,
    inertia_inv,
    ip,
    friction,
    n,
    has_pulley,
    g,
    gamma,
    env,
    pulleys,
    free_fall_limit,
    out_t,
    out_y,
    out_tau,
    slack_events,
):
    """Integrate ``n_steps`` RK4 steps of size ``h`` from ``(t0, y0)``.

    Records the state and the tensions every ``record_every`` steps (and at step 0) into
    ``out_t``, ``out_y``, ``out_tau``; counts taut-to-slack transitions per branch in
    ``slack_events``.

    Returns
    -------
    status : int
        A :class:`~cablekit.kernels.status.Status` code (module docstring).
    n_recorded : int
    steps_done : int
    free_fall_time : float
        Total time with every branch slack (s).
    """
    m = a.shape[0]
    # Filled element by element: array.copy, np.zeros and np.isfinite would each compile an
    # implementation of their own (a first run's compile time), np.empty is compiled anyway.
    y = np.empty(15)
    for j in range(15):
        y[j] = y0[j]
    k = np.empty((4, 15))
    tmp = np.empty(15)
    tau = np.empty(m)
    strain = np.empty(m)
    rho = np.empty(m)
    rate = np.empty(m)
    was_slack = np.empty(m, dtype=np.bool_)  # set from the first tensions below
    rec = 0
    status = OK
    fall = 0.0
    fall_run = 0.0
    step = 0
    t = t0
    # One step is four evaluations of the right-hand side, at one call site in one flat loop
    # over the evaluations (a call site or an unrolled loop is compiled code of its own):
    # stage 0 at (t, y) is also the check of the state that the last step reached (its
    # tensions and strains, recorded), then t + h / 2 twice and t + h. The drive is read at
    # t0, t + h / 2 and t + h; stage 0 of the next step reuses the last.
    s = 0
    while True:
        dt = rk4_stage(s, h, y, k, tmp)
        if s == 1 or s == 3 or (s == 0 and step == 0):
            _drive_at(t + dt, t_drive, dt_drive, rho_s, rate_s, rho, rate)
        taut = rhs_kernel(
            tmp,
            rho,
            rate,
            a,
            b,
            ea,
            cd,
            e,
            mass,
            inertia,
            inertia_inv,
            ip,
            friction,
            n,
            has_pulley,
            g,
            gamma,
            env,
            pulleys,
            k[s],
            tau,
            strain,
        )
        if s == 0:
            if step == 0:
                for i in range(m):
                    was_slack[i] = tau[i] <= 0.0
                out_t[0] = t0
                _record(out_y, out_tau, 0, y, tau)
                rec = 1
            else:
                speed = np.sqrt(y[7] * y[7] + y[8] * y[8] + y[9] * y[9])
                spin = 0.1 * np.sqrt(y[10] * y[10] + y[11] * y[11] + y[12] * y[12])
                over = speed > SPEED_LIMIT or spin > SPEED_LIMIT or 0.04 * abs(y[14]) > SPEED_LIMIT
                if not over:
                    for i in range(m):
                        if strain[i] > STRAIN_LIMIT:
                            over = True
                        sl = tau[i] <= 0.0
                        if sl and not was_slack[i]:
                            slack_events[i] += 1
                        was_slack[i] = sl
                if over:
                    status = ENERGY
                elif taut == 0:
                    fall += h
                    fall_run += h
                    if fall_run > free_fall_limit:
                        status = FREE_FALL
                else:
                    fall_run = 0.0
                if status == ENERGY:
                    break  # not recorded
                if step % record_every == 0 or status != OK:
                    if rec < out_t.shape[0]:
                        out_t[rec] = t
                        _record(out_y, out_tau, rec, y, tau)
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
