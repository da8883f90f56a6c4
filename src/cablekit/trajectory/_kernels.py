"""Compiled kernels for joint-space profiles (one pass per sample, parallel over samples).

The kernel is tested against the NumPy/core reference path in
``tests/test_trajectory_joint_space.py`` on random robots and trajectories.

For each sample it computes, with the orientation locked (R = I, twist
``t = [p_dot; 0; alpha_dot]``):

- ``l_i = |p + b_i - a_i|``, ``u_i``; ``l_dot_i = u_i . p_dot``;
- ``l_ddot_i = u_i . p_ddot + (|p_dot|^2 - (u_i . p_dot)^2) / l_i`` (the exact second
  derivative of the norm: the ``J_dot t`` term of ``rho_ddot = J t_dot + J_dot t``);
- the wrench matrix ``W = -J^T`` on the rows of the static model and the tensions:
  a square W is solved by Gaussian elimination with partial pivoting; a W with one
  redundant branch gives the minimum-norm tensions within bounds exactly, by moving along
  the one-dimensional null space of W.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

STATUS_OK = 0
STATUS_SINGULAR = 1
STATUS_INFEASIBLE = 2
STATUS_OUT_OF_BOUNDS = 3

BOUND_TOLERANCE = 1e-9
"""Tensions and torques within this of a limit count as within it (N, N m)."""

PIVOT_TOLERANCE = 1e-10
"""A pivot below this fraction of the largest |W| entry marks W as singular."""


@njit(cache=True)
def _solve_inplace(A, b, n):
    """Solve A x = b (n x n) by Gaussian elimination with partial pivoting, in place.

    Returns False when a pivot is below PIVOT_TOLERANCE * max|A| (singular).
    """
    scale = 0.0
    for i in range(n):
        for j in range(n):
            if abs(A[i, j]) > scale:
                scale = abs(A[i, j])
    if scale == 0.0:
        return False
    tol = PIVOT_TOLERANCE * scale
    for k in range(n):
        piv = k
        best = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > best:
                best = abs(A[i, k])
                piv = i
        if best < tol:
            return False
        if piv != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[piv, j]
                A[piv, j] = tmp
            tmp = b[k]
            b[k] = b[piv]
            b[piv] = tmp
        for i in range(k + 1, n):
            f = A[i, k] / A[k, k]
            if f != 0.0:
                for j in range(k, n):
                    A[i, j] -= f * A[k, j]
                b[i] -= f * b[k]
    for k in range(n - 1, -1, -1):
        s = b[k]
        for j in range(k + 1, n):
            s -= A[k, j] * b[j]
        b[k] = s / A[k, k]
    return True


@njit(cache=True)
def _tensions_one(W, w, lo, hi, tau, A, b, N):
    """Tensions for one pose: W (n, m), w (n,) external wrench; result into tau (m,).

    A (n, n), b (n,) and N (m,) are scratch arrays. Returns a status code.
    """
    n, m = W.shape
    if n == m:
        for i in range(n):
            b[i] = -w[i]
            for j in range(n):
                A[i, j] = W[i, j]
        if not _solve_inplace(A, b, n):
            for i in range(m):
                tau[i] = 0.0
            return STATUS_SINGULAR
        for i in range(m):
            tau[i] = b[i]
        return STATUS_OK
    # One redundant branch (n = m - 1): tau = tau_p + z N, tau_p = W^T (W W^T)^-1 (-w) the
    # least-norm equilibrium, N the unit null vector of W. Minimising |tau|^2 within bounds
    # is then a one-dimensional convex problem: clip the unconstrained minimiser (z = 0, as
    # tau_p is orthogonal to N) to the interval the bounds allow.
    for i in range(n):
        b[i] = -w[i]
        for j in range(n):
            acc = 0.0
            for c in range(m):
                acc += W[i, c] * W[j, c]
            A[i, j] = acc
    if not _solve_inplace(A, b, n):
        for i in range(m):
            tau[i] = 0.0
        return STATUS_SINGULAR
    for c in range(m):
        acc = 0.0
        for i in range(n):
            acc += W[i, c] * b[i]
        tau[c] = acc
    # Null vector: fix one component to 1 and solve for the others (the first dropped
    # column, from the last, whose complement is non-singular).
    found = False
    for drop in range(m - 1, -1, -1):
        for i in range(n):
            b[i] = -W[i, drop]
            col = 0
            for c in range(m):
                if c != drop:
                    A[i, col] = W[i, c]
                    col += 1
        if _solve_inplace(A, b, n):
            col = 0
            for c in range(m):
                if c == drop:
                    N[c] = 1.0
                else:
                    N[c] = b[col]
                    col += 1
            found = True
            break
    if not found:
        return STATUS_SINGULAR
    norm = 0.0
    for c in range(m):
        norm += N[c] * N[c]
    norm = np.sqrt(norm)
    z_star = 0.0
    for c in range(m):
        N[c] /= norm
        z_star -= N[c] * tau[c]
    zlo = -np.inf
    zhi = np.inf
    fixed_bad = False
    for i in range(m):
        if abs(N[i]) < 1e-12:
            if tau[i] < lo[i] - 1e-9 or tau[i] > hi[i] + 1e-9:
                fixed_bad = True
            continue
        z1 = (lo[i] - tau[i]) / N[i]
        z2 = (hi[i] - tau[i]) / N[i]
        if z1 > z2:
            z1, z2 = z2, z1
        if z1 > zlo:
            zlo = z1
        if z2 < zhi:
            zhi = z2
    status = STATUS_OK
    if zlo <= zhi and not fixed_bad:
        z = min(max(z_star, zlo), zhi)
    else:
        # No tensions within bounds: report the point of the null line midway between the
        # crossed bounds (it spreads the violation), flagged infeasible.
        z = 0.5 * (zlo + zhi) if np.isfinite(zlo) and np.isfinite(zhi) else z_star
        status = STATUS_INFEASIBLE
    for i in range(m):
        tau[i] += z * N[i]
    return status


@njit(cache=True, parallel=True)
def joint_space_kernel(
    p,
    v,
    a,
    alpha,
    alpha_rate,
    alpha_acc,
    anchors,
    exits,
    loop_coef,
    rows,
    wrench,
    lo,
    hi,
    solve,
    branch_of_drum,
    drum_radius,
    home_paid_out,
    motor_from_drum,
    drum_from_motor,
    torque_limit,
):
    """Branch kinematics and tensions for T samples.

    Parameters
    ----------
    p, v, a : (T, 3) position, velocity, acceleration of P (m, m/s, m/s^2).
    alpha, alpha_rate, alpha_acc : (T,) pulley angle and derivatives.
    anchors, exits : (m, 3) b_i in F1, a_i in F0.
    loop_coef : (m,) e_i r_p.
    rows : (n,) int, rows of the full 7-wrench kept by the static model.
    wrench : (T, n) external wrench on those rows.
    lo, hi : (m,) tension bounds (N).
    solve : bool, compute tensions.
    branch_of_drum : (d,) int; drum_radius : (d,) (m); home_paid_out : (m,) (m).
    motor_from_drum : (k, d); drum_from_motor : (d, k).
    torque_limit : (k,) motor torque limits (N m), inf when none.

    Returns
    -------
    l, rho, rhodot, rhoddot : (T, m)
    tau : (T, m)
    status : (T,) int8
        STATUS_OK, STATUS_SINGULAR, STATUS_INFEASIBLE, or STATUS_OUT_OF_BOUNDS (equilibrium
        only with a tension or a motor torque outside its limits).
    degenerate : (T,) bool
    residual : (T, d)
    motor, motor_rate, motor_acc, torque : (T, k)
    """
    T = p.shape[0]
    m = anchors.shape[0]
    n = rows.shape[0]
    l = np.empty((T, m))
    rho = np.empty((T, m))
    rhod = np.empty((T, m))
    rhodd = np.empty((T, m))
    tau = np.zeros((T, m))
    status = np.zeros(T, dtype=np.int8)
    degenerate = np.zeros(T, dtype=np.bool_)
    d = branch_of_drum.shape[0]
    k = motor_from_drum.shape[0]
    residual = np.empty((T, d))
    motor = np.zeros((T, k))
    motor_rate = np.zeros((T, k))
    motor_acc = np.zeros((T, k))
    torque = np.zeros((T, k))
    # Scratch arrays are allocated once per chunk of samples, not per sample.
    chunk = 256
    n_chunks = (T + chunk - 1) // chunk
    for ci in prange(n_chunks):
        J = np.empty((m, 7))
        W = np.empty((n, m))
        A = np.empty((n, n))
        bb = np.empty(n)
        N = np.empty(m)
        drum = np.empty(d)
        drum_rate = np.empty(d)
        drum_acc = np.empty(d)
        for t in range(ci * chunk, min(T, (ci + 1) * chunk)):
            vv = v[t, 0] ** 2 + v[t, 1] ** 2 + v[t, 2] ** 2
            bad = False
            for i in range(m):
                x0 = p[t, 0] + anchors[i, 0] - exits[i, 0]
                x1 = p[t, 1] + anchors[i, 1] - exits[i, 1]
                x2 = p[t, 2] + anchors[i, 2] - exits[i, 2]
                li = np.sqrt(x0 * x0 + x1 * x1 + x2 * x2)
                if li < 1e-9:
                    bad = True
                    u0 = 0.0
                    u1 = 0.0
                    u2 = 0.0
                    curv = 0.0
                else:
                    u0 = x0 / li
                    u1 = x1 / li
                    u2 = x2 / li
                ud = u0 * v[t, 0] + u1 * v[t, 1] + u2 * v[t, 2]
                ua = u0 * a[t, 0] + u1 * a[t, 1] + u2 * a[t, 2]
                if li >= 1e-9:
                    curv = (vv - ud * ud) / li
                l[t, i] = li
                rho[t, i] = li + loop_coef[i] * alpha[t]
                rhod[t, i] = ud + loop_coef[i] * alpha_rate[t]
                rhodd[t, i] = ua + curv + loop_coef[i] * alpha_acc[t]
                b0, b1, b2 = anchors[i, 0], anchors[i, 1], anchors[i, 2]
                J[i, 0] = u0
                J[i, 1] = u1
                J[i, 2] = u2
                J[i, 3] = b1 * u2 - b2 * u1
                J[i, 4] = b2 * u0 - b0 * u2
                J[i, 5] = b0 * u1 - b1 * u0
                J[i, 6] = loop_coef[i]
            degenerate[t] = bad
            # Transmission: drums (drum order) from branches, motors read through L.
            for j in range(d):
                i = branch_of_drum[j]
                drum[j] = (rho[t, i] - home_paid_out[i]) / drum_radius[j]
                drum_rate[j] = rhod[t, i] / drum_radius[j]
                drum_acc[j] = rhodd[t, i] / drum_radius[j]
            for q in range(k):
                s0 = 0.0
                s1 = 0.0
                s2 = 0.0
                for j in range(d):
                    c = motor_from_drum[q, j]
                    if c != 0.0:
                        s0 += c * drum[j]
                        s1 += c * drum_rate[j]
                        s2 += c * drum_acc[j]
                motor[t, q] = s0
                motor_rate[t, q] = s1
                motor_acc[t, q] = s2
            for j in range(d):
                back = 0.0
                for q in range(k):
                    back += drum_from_motor[j, q] * motor[t, q]
                residual[t, j] = (drum[j] - back) * drum_radius[j]
            if not solve:
                continue
            if bad:
                status[t] = STATUS_SINGULAR
                continue
            for r in range(n):
                for i in range(m):
                    W[r, i] = -J[i, rows[r]]
            status[t] = _tensions_one(W, wrench[t], lo, hi, tau[t], A, bb, N)
            # Motor torques of the ideal transmission: Gamma = T^T (r_w tau_drum).
            for q in range(k):
                acc = 0.0
                for j in range(d):
                    c = drum_from_motor[j, q]
                    if c != 0.0:
                        acc += c * drum_radius[j] * tau[t, branch_of_drum[j]]
                torque[t, q] = acc
            if status[t] == STATUS_OK:
                out = False
                for i in range(m):
                    if tau[t, i] < lo[i] - BOUND_TOLERANCE or tau[t, i] > hi[i] + BOUND_TOLERANCE:
                        out = True
                for q in range(k):
                    if abs(torque[t, q]) > torque_limit[q] + BOUND_TOLERANCE:
                        out = True
                if out:
                    status[t] = STATUS_OUT_OF_BOUNDS
    return (
        l,
        rho,
        rhod,
        rhodd,
        tau,
        status,
        degenerate,
        residual,
        motor,
        motor_rate,
        motor_acc,
        torque,
    )
