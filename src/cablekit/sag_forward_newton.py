"""Newton's iteration of the forward kinematics with stretching or sagging cables, from the
straight-cable pose towards given paid-out lengths, with the catenaries' upper ends at the
exit points or held fixed (the tangent points over exit pulleys,
:mod:`cablekit.sag_forward_pulleys`), its tolerances, and the retry by continuation from
the catenary statics (:mod:`cablekit.sag_forward`'s docstring).
"""

from __future__ import annotations

import numpy as np

from .kernels.catenary import solve_catenary
from .kernels.status import Status
from .sag import cable_statics
from .sag_forward_system import (
    _apply,
    _external,
    _geometry,
    _loop_term,
    _size,
    _system,
    _up,
    _weights,
    equilibrium_rows,
)
from .statics import solve_tensions

__all__ = [
    "SPAN_RTOL",
    "EQUILIBRIUM_RTOL",
    "SLACK_FRACTION",
    "SLACK_UNCONVERGED",
    "MAX_ITERATIONS",
    "CONTINUATION_STEPS",
    "STEP_RTOL",
]

SPAN_RTOL = 1e-13
"""Converged when every span residual is within this fraction of the cable's scale
``max(L0, chord, 1 m)`` (m/m)."""

EQUILIBRIUM_RTOL = 1e-12
"""... and every equilibrium row within this fraction of the force scale (the platform's
weight, the added wrench and the tensions; moments per metre of the robot's size)."""

SLACK_FRACTION = 1e-9
"""A cable whose horizontal force ends below this fraction of the force scale is slack ..."""

SLACK_UNCONVERGED = 1e-5
"""... or below this fraction when the iteration did not converge."""

MAX_ITERATIONS = 50
"""Newton iterations at most (converged runs take 3 to 10 from the straight-cable pose)."""

CONTINUATION_STEPS = 8
"""Steps of the retry from the statics' equilibrium at the straight-cable pose."""

STEP_RTOL = 1e-13
"""... or when Newton's step moves the pose and forces by less than this fraction of their
scales (the round-off floor of stiff cables, whose equilibrium rows cannot fall below
``EA / L`` times the round-off of the pose)."""


def _newton(
    robot, cm, rho, p, R, alpha, gamma, wrench, pulley_load, max_iterations, exits=None,
    start=None,
):  # fmt: skip
    """Newton's iteration from the pose ``p, R, alpha`` (N) towards the paid-out lengths
    ``rho`` (N, m). ``exits`` (N, m, 3): the catenaries' fixed upper ends instead of the exit
    points (then ``rho`` are the free catenaries' lengths and the continuation retry is
    not run: its statics' catenaries leave from their own tangent points); ``start``:
    the end forces ``(H, V)`` (N, m) to start from instead of the straight-cable ones."""

    N, m = rho.shape
    rows = equilibrium_rows(robot)
    n = len(rows)
    up = _up(robot)
    w, EA = _weights(robot, cm)
    s = _loop_term(robot)
    # Starting end forces: each cable's catenary through the straight-cable pose.
    _, x, z, _ = _geometry(robot, p, R, up, exits)
    L0 = rho - s * alpha[:, None]
    sol = solve_catenary(x, z, L0, w, EA)
    weight = robot.mass * float(np.linalg.norm(robot.gravity))
    added = 0.0 if wrench is None else np.abs(wrench[:, :3]).max(initial=0.0)
    F0 = max(weight, added, 1.0)
    good = (sol.status == Status.OK) & (sol.H > 0)
    # Where no catenary joins the ends (a weightless cable longer than its chord), a small
    # tension along the chord; Newton takes it from there.
    chord = np.hypot(x, z)
    t0 = 1e-3 * F0
    H = np.where(good, sol.H, t0 * x / np.where(chord > 0, chord, 1.0) + 1e-6 * F0)
    V = np.where(good, sol.V, t0 * z / np.where(chord > 0, chord, 1.0) + 0.5 * w * L0)
    # Better where there is one: straight-cable tensions balancing the wrench at that pose
    # (the closed-form distribution: a tenth of a millisecond per pose, where a QP takes
    # milliseconds without the compiled kernels), along the chords plus half each cable's
    # weight at its anchor, as the parabolic sag; Newton then fits the lengths. From it,
    # cables that sag much converge where the catenaries through the pose alone can lead
    # the iteration astray.
    if start is not None:
        H, V = (np.array(a, dtype=float) for a in start)
    else:
        base = solve_tensions(
            robot,
            p,
            rotation=R,
            gamma=gamma,
            wrench=wrench,
            pulley_load=pulley_load,
            method="closed-form",
        )
        tau = base.tensions
        usable = np.isin(base.status, ("ok", "out-of-bounds")) & (tau > 0).all(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            c = np.where(chord > 0, chord, 1.0)
            H = np.where(usable[:, None], tau * x / c, H)
            V = np.where(usable[:, None], tau * z / c + 0.5 * w * L0, V)
    # Scales: the robot's size (m) and the forces (N); the pulley row per pulley radius.
    size = _size(robot)
    F = np.maximum(F0, np.hypot(H, V).sum(axis=1))  # (N,)
    rp = float(robot.pulley_radius) if robot.has_loop else 1.0
    row_len = np.array([1.0 if k < 3 else (size if k < 6 else rp) for k in rows])
    col_len = np.array([size if k < 3 else (1.0 if k < 6 else size / rp) for k in rows])
    lscale = np.maximum(np.maximum(L0, chord), 1.0)  # (N, m)

    def iterate(sel, target, p, R, alpha, H, V):
        """Damped Newton for the poses ``sel`` towards the lengths ``target``; returns the
        state, the status codes, iterations and the residual vectors."""
        K = sel.size
        g_sel = gamma[sel]
        w_sel = None if wrench is None else wrench[sel]
        dr_all = np.concatenate(
            [1.0 / lscale[sel], 1.0 / lscale[sel], 1.0 / (F[sel, None] * row_len)], axis=-1
        )
        du_all = np.concatenate(
            [np.broadcast_to(col_len, (K, n)), np.repeat(F[sel, None], 2 * m, axis=1)], axis=-1
        )

        def system(k, p, R, alpha, H, V):
            we, dwe = _external(
                robot, R, g_sel[k], None if w_sel is None else w_sel[k], pulley_load
            )
            ex = None if exits is None else exits[sel][k]
            return _system(robot, target[k], p, R, alpha, H, V, w, EA, we, dwe, up, rows, ex)

        def converged(res, k):
            r = np.abs(res) * dr_all[k]
            return (r[:, : 2 * m].max(axis=1) <= SPAN_RTOL) & (
                r[:, 2 * m :].max(axis=1) <= EQUILIBRIUM_RTOL
            )

        every = np.arange(K)
        res, J = system(every, p, R, alpha, H, V)
        merit = np.linalg.norm(res * dr_all, axis=1)
        iterations = np.zeros(K, dtype=int)
        status = np.full(K, int(Status.NOT_CONVERGED), dtype=np.int8)
        finite = np.isfinite(res).all(axis=1)
        done = converged(res, every) & finite
        status[done] = Status.OK
        status[~finite] = Status.NON_FINITE
        active = ~done & finite
        for _ in range(max_iterations):
            a = np.flatnonzero(active)
            if a.size == 0:
                break
            dr, du = dr_all[a], du_all[a]
            Js = dr[:, :, None] * J[a] * du[:, None, :]
            with np.errstate(all="ignore"):
                try:
                    d_s = -np.linalg.solve(Js, (res[a] * dr)[..., None])[..., 0]
                except np.linalg.LinAlgError:
                    d_s = -np.stack(
                        [np.linalg.lstsq(Js[i], res[a][i] * dr[i], rcond=None)[0]
                         for i in range(a.size)]
                    )  # fmt: skip
            d_s = np.where(np.isfinite(d_s), d_s, 0.0)
            step = d_s * du
            # At the round-off floor: a step below it is convergence.
            tiny = np.abs(d_s).max(axis=1) <= STEP_RTOL
            # H stays positive: at most a tenfold fall per step.
            dH = step[:, n : n + m]
            with np.errstate(divide="ignore", invalid="ignore"):
                lim = np.where(dH < -0.9 * H[a], 0.9 * H[a] / np.abs(dH), 1.0).min(axis=1)
            t = np.minimum(1.0, lim)
            old = merit[a]
            for _ in range(40):
                pn, Rn, an, Hn, Vn = _apply(
                    p[a], R[a], alpha[a], H[a], V[a], t[:, None] * step, rows, m
                )
                with np.errstate(all="ignore"):
                    rn, Jn = system(a, pn, Rn, an, Hn, Vn)
                mn = np.linalg.norm(rn * dr, axis=1)
                ok_n = converged(rn, a)
                worse = ~(mn < old) & ~ok_n & ~tiny
                if not worse.any():
                    break
                t = np.where(worse, 0.5 * t, t)
            ok_n |= tiny
            stuck = ~(mn < old) & ~ok_n
            move = ~stuck & ~tiny
            k = a[move]
            p[k], R[k], alpha[k], H[k], V[k] = pn[move], Rn[move], an[move], Hn[move], Vn[move]
            res[k], J[k], merit[k] = rn[move], Jn[move], mn[move]
            iterations[a] += 1
            status[a[ok_n]] = Status.OK
            status[a[stuck]] = Status.NO_EQUILIBRIUM
            lost = ~np.isfinite(rn).all(axis=1) & move
            status[a[lost]] = Status.NON_FINITE
            active[a[ok_n | stuck | lost]] = False
        return p, R, alpha, H, V, status, iterations, res

    every = np.arange(N)
    p0, R0, a0 = p.copy(), R.copy(), alpha.copy()
    p, R, alpha, H, V, status, iterations, res = iterate(every, rho, p, R, alpha, H, V)
    # Retry the others by continuation from the statics' equilibrium at the start pose (an
    # exact solution for its own lengths), moving the lengths to theirs in steps.
    retry = np.flatnonzero(status != Status.OK) if exits is None else np.zeros(0, dtype=int)
    if retry.size:
        st = cable_statics(
            robot,
            p0[retry],
            rotation=R0[retry],
            gamma=gamma[retry],
            wrench=None if wrench is None else wrench[retry],
            pulley_load=pulley_load,
            cable_model=cm,
        )
        good = np.isin(st.status, ("ok", "out-of-bounds")) & (st.horizontal_forces > 0).all(axis=1)
        retry = retry[good]
    if retry.size:
        s0 = st.unstretched_lengths[good] + s * a0[retry, None]
        state = (
            p0[retry].copy(),
            R0[retry].copy(),
            a0[retry].copy(),
            st.horizontal_forces[good].copy(),
            st.vertical_forces[good].copy(),
        )
        total = np.zeros(retry.size, dtype=int)
        for frac in np.linspace(0.0, 1.0, CONTINUATION_STEPS + 1)[1:]:
            tgt = s0 + frac * (rho[retry] - s0)
            *state, st_k, it_k, res_k = iterate(retry, tgt, *state)
            total += it_k
        better = st_k == Status.OK
        k = retry[better]
        p[k], R[k], alpha[k], H[k], V[k] = (a_[better] for a_ in state)
        status[k], res[k] = st_k[better], res_k[better]
        iterations[retry] += total
    # Slack: a cable without tension at the end, or one heading there when the iteration
    # stopped short (its H falls at most tenfold a step and the line search slows it).
    low = np.where(status == Status.OK, SLACK_FRACTION, SLACK_UNCONVERGED)[:, None] * F[:, None]
    slack = (H <= low).any(axis=1) & (status != Status.NON_FINITE)
    status[slack] = Status.SLACK
    L0 = rho - s * alpha[:, None]
    return dict(
        p=p,
        R=R,
        alpha=alpha,
        H=H,
        V=V,
        L0=L0,
        w=w,
        status=status,
        iterations=iterations,
        span_residual=np.abs(res[:, : 2 * m]).max(axis=1),
        equilibrium_residual=np.abs(res[:, 2 * m :]).max(axis=1),
    )
