"""Compiled kernels for joint-space profiles (one pass per sample, parallel over samples).

The kernel is tested against the NumPy/core reference path in
``tests/test_trajectory_joint_space.py`` on random robots and trajectories.

For each sample it computes, with the orientation locked (R = I, twist
``t = [p_dot; 0; alpha_dot]``):

- ``l_i = |p + b_i - a_i|``, ``u_i``; ``l_dot_i = u_i . p_dot``;
- ``l_ddot_i = u_i . p_ddot + (|p_dot|^2 - (u_i . p_dot)^2) / l_i`` (the exact second
  derivative of the norm: the ``J_dot t`` term of ``rho_ddot = J t_dot + J_dot t``);
- the wrench matrix ``W = -J^T`` on the rows of the static model (the core geometry,
  :mod:`cablekit.kernels.geometry`) and the tensions by the per-pose dispatch of the core
  (:func:`cablekit.kernels.solve.solve_one`, any method), so that a trajectory's verdicts
  are those of :func:`cablekit.solve_tensions` pose by pose.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..kernels.geometry import branch, jacobian_row, length_floor, wrench_column
from ..kernels.solve import finish_pose, iwork_size, reset_state, solve_one, work_size
from ..kernels.status import Status

SINGULAR = int(Status.SINGULAR)
NON_FINITE = int(Status.NON_FINITE)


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
    extent,
    rows,
    wrench,
    lo,
    hi,
    solve,
    method,
    branch_of_drum,
    drum_radius,
    home_paid_out,
    motor_from_drum,
    drum_from_motor,
    G,
    torque_limit,
):
    """Branch kinematics and tensions for T samples.

    Parameters
    ----------
    p, v, a : (T, 3) position, velocity, acceleration of P (m, m/s, m/s^2).
    alpha, alpha_rate, alpha_acc : (T,) pulley angle and derivatives.
    anchors, exits : (m, 3) b_i in F1, a_i in F0.
    loop_coef : (m,) e_i r_p.
    extent : float, the robot's coordinate extent (degenerate-branch floor).
    rows : (n,) int, rows of the full 7-wrench kept by the static model.
    wrench : (T, n) external wrench on those rows.
    lo, hi : (m,) tension bounds (N).
    solve : bool, compute tensions; method: as :func:`~cablekit.kernels.solve.solve_one` (the
      QP is warm-started from the previous sample's active set).
    branch_of_drum : (d,) int; drum_radius : (d,) (m); home_paid_out : (m,) (m).
    motor_from_drum : (k, d); drum_from_motor : (d, k).
    G : (k, m) motor torque per tension; torque_limit : (k,) (N m), inf when none.

    Returns
    -------
    l, rho, rhodot, rhoddot : (T, m)
    tau : (T, m)
    status : (T,) int8
        :class:`~cablekit.kernels.status.Status` codes.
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
    # Scratch arrays are allocated once per chunk of samples, not per sample; the solver's
    # state (the QP's active set) is carried along the samples of a chunk.
    chunk = 256
    n_chunks = (T + chunk - 1) // chunk
    for ci in prange(n_chunks):
        J = np.empty(7)
        W = np.empty((n, m))
        work = np.empty(work_size(n, m))
        iwork = np.empty(iwork_size(n, m), dtype=np.int64)
        reset_state(iwork, n, m)
        drum = np.empty(d)
        drum_rate = np.empty(d)
        drum_acc = np.empty(d)
        for t in range(ci * chunk, min(T, (ci + 1) * chunk)):
            vv = v[t, 0] ** 2 + v[t, 1] ** 2 + v[t, 2] ** 2
            floor = length_floor(p[t, 0], p[t, 1], p[t, 2], extent)
            bad = False
            overflow = False
            for i in range(m):
                b0, b1, b2 = anchors[i, 0], anchors[i, 1], anchors[i, 2]
                li, u0, u1, u2, deg = branch(
                    p[t, 0],
                    p[t, 1],
                    p[t, 2],
                    b0,
                    b1,
                    b2,
                    exits[i, 0],
                    exits[i, 1],
                    exits[i, 2],
                    floor,
                )
                bad = bad or deg
                overflow = overflow or not li < np.inf
                ud = u0 * v[t, 0] + u1 * v[t, 1] + u2 * v[t, 2]
                ua = u0 * a[t, 0] + u1 * a[t, 1] + u2 * a[t, 2]
                curv = 0.0 if deg else (vv - ud * ud) / li
                l[t, i] = li
                rho[t, i] = li + loop_coef[i] * alpha[t]
                rhod[t, i] = ud + loop_coef[i] * alpha_rate[t]
                rhodd[t, i] = ua + curv + loop_coef[i] * alpha_acc[t]
                jacobian_row(b0, b1, b2, u0, u1, u2, loop_coef[i], J)
                wrench_column(W, i, rows, J)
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
            if overflow:
                st = NON_FINITE
            elif bad:
                st = SINGULAR
            else:
                st = solve_one(W, wrench[t], lo, hi, method, tau[t], work, iwork)
            st, _, _ = finish_pose(W, wrench[t], tau[t], lo, hi, G, torque_limit, st, torque[t])
            status[t] = st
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
