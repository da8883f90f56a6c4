"""The fixed point of the statics with catenary cables (:mod:`cablekit.sag`'s docstring): the
tension distribution on the catenaries' anchor-end directions, each cable's catenary with
that tension, its tangent as the new direction, until the directions settle; and the tension
distributions of a batch of wrench matrices with limits per pose
(:func:`solve_distribution`, by the statics' engines).
"""

from __future__ import annotations

import numpy as np

from .kernels.catenary import CatenarySolution, catenary_end_tensions
from .kernels.reference import finish_poses, jacobian_rows, lever_arms, wrench_from_jacobian
from .kernels.status import Status
from .kernels.tolerances import SINGULAR_RCOND, bound_tolerance
from .kinematics.inverse import _flat
from .sag_cables import (
    DIRECTION_TOLERANCE,
    _catenary_state,
    _for_tension,
    _result,
    _Routing,
    cable_geometry,
)
from .spatial import require_finite
from .statics import NUMBA_MIN_BATCH, _numpy_tensions, external_wrench
from .statics import reciprocal_condition as _rcond
from .transmission import torque_matrix

__all__ = ["solve_distribution"]


def solve_distribution(W, w, lo, hi, method, G, tlim, *, compiled: bool):
    """Tensions of N poses from their wrench matrices, by the statics' engines.

    Parameters
    ----------
    W : ndarray, shape (N, n, m)
    w : ndarray, shape (N, n)
        External wrenches (N, N m).
    lo, hi : ndarray, shape (m,) or (N, m)
        Tension limits (N), for every pose or per pose (the compiled kernels take rows of
        limits in one call; the NumPy reference solves one pose per call).
    method : str
        A concrete method of :data:`cablekit.statics.TENSION_METHODS` (not ``auto``).
    G : ndarray, shape (k, m)
        Motor torque per tension (N m / N).
    tlim : ndarray, shape (k,)
        Motor torque limits (N m).
    compiled : bool
        The compiled batch kernels (:func:`cablekit.kernels.batch.solve_batch`) or the
        NumPy reference.

    Returns
    -------
    tau : ndarray, shape (N, m)
        N.
    code : ndarray, shape (N,) of int8
        :class:`~cablekit.kernels.status.Status` codes.
    """
    N, n, m = W.shape
    if compiled:
        lo = np.ascontiguousarray(lo if np.ndim(lo) == 1 else np.broadcast_to(lo, (N, m)))
        hi = np.ascontiguousarray(hi if np.ndim(hi) == 1 else np.broadcast_to(hi, (N, m)))
    elif np.ndim(lo) == 2 or np.ndim(hi) == 2:
        # Limits per pose in the NumPy reference: one call per pose.
        lo2 = np.broadcast_to(lo, (N, m))
        hi2 = np.broadcast_to(hi, (N, m))
        tau = np.zeros((N, m))
        code = np.empty(N, dtype=np.int8)
        for k in range(N):
            tau[k : k + 1], code[k : k + 1] = solve_distribution(
                W[k : k + 1],
                w[k : k + 1],
                np.ascontiguousarray(lo2[k]),
                np.ascontiguousarray(hi2[k]),
                method,
                G,
                tlim,
                compiled=compiled,
            )
        return tau, code
    if compiled:
        # The kernels test each pose for non-finite numbers and singularity themselves.
        # Imported here: Numba's import is paid by the first compiled call.
        from .kernels.batch import SOLVE, solve_batch
        from .kernels.solve import METHODS

        pre = np.full(N, SOLVE, dtype=np.int8)
        Wc = np.ascontiguousarray(W)
        wc = np.ascontiguousarray(w)
        tau = np.zeros((N, m))
        code = np.empty(N, dtype=np.int8)
        residual = np.empty(N)
        margin = np.empty(N)
        torque = np.empty((N, G.shape[0]))
        solve_batch(
            METHODS[method],
            Wc,
            wc,
            pre,
            lo,
            hi,
            np.ascontiguousarray(G),
            tlim,
            64,
            tau,
            code,
            residual,
            margin,
            torque,
        )
        return tau, code
    finite = np.isfinite(W).all(axis=(-1, -2)) & np.isfinite(w).all(axis=-1)
    singular = finite & (_rcond(W) < SINGULAR_RCOND)
    tau, code = _numpy_tensions(W, w, lo, hi, method, finite & ~singular)
    code[singular] = Status.SINGULAR
    code[~finite] = Status.NON_FINITE
    tau, code, _, _, _ = finish_poses(W, w, tau, code, lo, hi, G, tlim)
    return tau, code


def _catenary_statics(
    robot,
    flatp,
    flatR,
    d,
    chord,
    batch,
    gamma,
    wrench,
    model,
    pulley_load,
    method,
    backend,
    max_iterations,
):
    N, m = chord.shape
    rows = list(robot.wrench_rows(model))
    n = len(rows)
    gam = np.broadcast_to(require_finite(np.asarray(gamma, dtype=float), "gamma"), batch)
    extra = None
    if wrench is not None:
        extra = _flat(np.asarray(wrench, dtype=float), batch + (6,)).reshape(N, 6)
    we = external_wrench(
        robot, flatR, gamma=gam.reshape(N), wrench=extra, pulley_load=pulley_load, model=model
    )
    we = np.broadcast_to(we, (N, n))
    x, z, e, up = cable_geometry(robot, flatp, flatR)
    w = np.broadcast_to(robot.linear_density * float(np.linalg.norm(robot.gravity)), (N, m))
    EA = np.broadcast_to(robot.stiffness, (N, m))
    lever = lever_arms(flatR, robot.anchors)
    loop = robot.loop_sign * robot.pulley_radius
    lo, hi = robot.tension_limits[:, 0], robot.tension_limits[:, 1]
    G = torque_matrix(robot)
    tlim = np.asarray(robot.motor_torque_limit, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = d / np.where(chord > 0, chord, 1.0)[..., None]
    route = _Routing.start(robot, flatp, lever) if robot.has_exit_pulleys else None
    if route is not None:
        # Over exit pulleys: the straight pulleys' free directions and routed lengths.
        t, chord = np.array(route.geometry.free_unit), route.geometry.lengths
    tau = np.zeros((N, m))
    code = np.zeros(N, dtype=np.int8)
    H = np.zeros((N, m))
    V = np.zeros((N, m))
    L0 = np.zeros((N, m))
    cat_code = np.zeros((N, m), dtype=np.int8)
    iterations = np.zeros(N, dtype=int)
    active = np.ones(N, dtype=bool)
    no_cable = np.zeros(N, dtype=bool)
    # The exit tension minus the anchor's, per cable: -w z to first order (T_B - T_A =
    # w (z_B - z_A) for an inextensible cable), then exactly from the current catenary.
    # The distribution bounds the anchor tensions by the limits shifted by it, so that the
    # exit tensions (at the winches, where the limits are stated) meet the limits.
    shift = -w * z
    scale = max(
        1.0, float(np.abs(robot.tension_limits[np.isfinite(robot.tension_limits)]).max(initial=1.0))
    )
    # One engine for every iteration (the active poses dwindle), as solve_tensions picks it.
    compiled = backend == "numba" or (backend == "auto" and N >= NUMBA_MIN_BATCH)
    for _ in range(max_iterations):
        a = np.flatnonzero(active)
        if a.size == 0:
            break
        J = jacobian_rows(t[a], lever if flatR is None else lever[a], loop)
        W = wrench_from_jacobian(J, rows)
        ta, ca = solve_distribution(
            np.ascontiguousarray(W),
            np.ascontiguousarray(we[a]),
            lo[None, :] - shift[a],
            hi[None, :] - shift[a],
            method,
            G,
            tlim,
            compiled=compiled,
        )
        tau[a], code[a] = ta, ca
        iterations[a] += 1
        # Poses without positive equilibrium tensions (singular, non-finite, or infeasible
        # with a cable pushing) have no catenaries: they stop with the distribution's status.
        go = (ca == Status.OK) | (ca == Status.OUT_OF_BOUNDS) | (ca == Status.INFEASIBLE)
        go &= np.all(ta > 0, axis=-1)
        stop = a[~go]
        active[stop] = False
        no_cable[stop] = True
        a = a[go]
        if a.size == 0:
            continue
        if route is None:
            sol = _for_tension(x[a], z[a], tau[a], w[a], EA[a], compiled)
            st, ea = sol.status, e[a]
        else:
            sol, st, ea = route.solve(a, tau[a], w[a], EA[a], compiled, up)
        h, v = sol.H, sol.V
        H[a], V[a], L0[a], cat_code[a] = h, v, sol.L0, st
        t_new = (h[..., None] * ea + v[..., None] * up) / tau[a][..., None]
        with np.errstate(invalid="ignore"):
            shift_new = catenary_end_tensions(h, v, sol.L0, w[a])[0] - tau[a]
        change = np.maximum(
            np.abs(t_new - t[a]).max(axis=(-1, -2)),
            np.abs(shift_new - shift[a]).max(axis=-1) / scale,
        )
        t[a] = t_new
        shift[a] = np.where(np.isfinite(shift_new), shift_new, shift[a])
        bad = (st != Status.OK).any(axis=-1)
        active[a[(change <= DIRECTION_TOLERANCE) | bad]] = False
    # Residual of equilibrium with the final anchor directions.
    J = jacobian_rows(t, lever, loop)
    W = wrench_from_jacobian(J, rows)
    with np.errstate(all="ignore"):
        residual = np.linalg.norm(np.einsum("nij,nj->ni", W, tau) + we, axis=-1)
    final = CatenarySolution(H, V, L0, cat_code, np.zeros(N), np.zeros(N, dtype=int))
    out = _catenary_state(final, tau, e if route is None else route.horizontal, up, w, chord)
    out["residual"] = residual
    if route is not None:
        out["unstretched_lengths"] = route.lengths
    TA, t_exit = out["exit_tensions"], out["exit_directions"]
    regular = (code == Status.OK) | (code == Status.OUT_OF_BOUNDS) | (code == Status.INFEASIBLE)
    if route is not None:
        # A degenerate routed branch (the anchor on a swivel axis or inside a wheel) is
        # singular, as in the straight statics over pulleys.
        degenerate = (cat_code == Status.DEGENERATE).any(axis=-1) | route.degenerate
        code[degenerate & regular] = Status.SINGULAR
        regular &= ~degenerate
    cat_bad = regular & (cat_code != Status.OK).any(axis=-1)
    code[cat_bad] = np.where(
        (cat_code[cat_bad] == Status.NON_FINITE).any(axis=-1),
        Status.NON_FINITE,
        Status.NOT_CONVERGED,
    )
    # Out of iterations (``active``): a verdict of equilibrium is not reached.
    code[active & ~cat_bad & ((code == Status.OK) | (code == Status.OUT_OF_BOUNDS))] = (
        Status.NOT_CONVERGED
    )
    tol = bound_tolerance(lo, hi)
    exit_out = ((TA < lo - tol) | (TA > hi + tol)).any(axis=-1)
    code[(code == Status.OK) & exit_out] = Status.OUT_OF_BOUNDS
    failed = ~regular
    for arr in (tau, residual):
        arr[failed] = 0.0
    for arr in (H, V, L0, TA, t_exit, out["anchor_directions"], out["unstretched_lengths"]):
        arr[failed | no_cable] = 0.0
    return _result(robot, "catenary", method, out, code, iterations, batch)
