"""Compiled kernels for joint-space profiles (one pass per sample, parallel over samples).

The kernel is tested against the NumPy/core reference path in
``tests/test_trajectory_joint_space.py`` on random robots and trajectories.

For each sample it computes, with the orientation locked (R = I, twist
``t = [p_dot; 0; alpha_dot]``):

- ``l_i = |p + b_i - a_i|``, ``u_i``; ``l_dot_i = u_i . p_dot``;
- ``l_ddot_i = u_i . p_ddot + (|p_dot|^2 - (u_i . p_dot)^2) / l_i`` (the exact second
  derivative of the norm: the ``J_dot t`` term of ``rho_ddot = J t_dot + J_dot t``);
- the wrench matrix ``W = -J^T`` on the rows of the static model (the core geometry,
  :mod:`cablekit.kernels.geometry`) and the tensions by the method's batch solve of the
  core (:func:`cablekit.kernels.batch.solve_batch`, the per-pose functions of
  :mod:`cablekit.kernels.solve`), so that a trajectory's verdicts are those of
  :func:`cablekit.solve_tensions` pose by pose and only the method used is compiled.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..kernels.batch import SOLVE, run_threads, solve_batch
from ..kernels.geometry import branch, jacobian_row, length_floor, wrench_column
from ..kernels.status import Status

SINGULAR = int(Status.SINGULAR)
NON_FINITE = int(Status.NON_FINITE)


CHUNK = 256
"""Samples along which the QP's active set is carried (the warm start)."""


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
    d = branch_of_drum.shape[0]
    k = motor_from_drum.shape[0]
    l = np.empty((T, m))
    rho = np.empty((T, m))
    rhod = np.empty((T, m))
    rhodd = np.empty((T, m))
    tau = np.zeros((T, m))
    status = np.zeros(T, dtype=np.int8)
    degenerate = np.zeros(T, dtype=np.bool_)
    residual = np.empty((T, d))
    motor = np.zeros((T, k))
    motor_rate = np.zeros((T, k))
    motor_acc = np.zeros((T, k))
    torque = np.zeros((T, k))
    W = np.empty((T if solve else 1, n, m))
    pre = np.empty(T if solve else 1, dtype=np.int8)
    kin = (l, rho, rhod, rhodd, degenerate, residual, motor, motor_rate, motor_acc, W, pre)

    def run(start, stop):
        joint_space_geometry(
            p, v, a, alpha, alpha_rate, alpha_acc, anchors, exits, loop_coef, extent, rows,
            branch_of_drum, drum_radius, home_paid_out, motor_from_drum, drum_from_motor,
            solve, start, stop, *kin,
        )  # fmt: skip
        if solve:
            sl = slice(start, stop)
            solve_batch(
                method, W[sl], wrench[sl], pre[sl], lo, hi, G, torque_limit, CHUNK, tau[sl],
                status[sl], np.empty(stop - start), np.empty(stop - start), torque[sl],
            )  # fmt: skip

    run_threads(run, T, align=CHUNK, min_items=CHUNK)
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


@njit(cache=True, nogil=True)
def joint_space_geometry(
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
    branch_of_drum,
    drum_radius,
    home_paid_out,
    motor_from_drum,
    drum_from_motor,
    solve,
    start,
    stop,
    l,
    rho,
    rhod,
    rhodd,
    degenerate,
    residual,
    motor,
    motor_rate,
    motor_acc,
    W,
    pre,
):
    """The kinematic part of :func:`joint_space_kernel` for the samples ``start .. stop - 1``,
    written into its outputs, with the wrench matrices W (T, n, m) and the geometry's
    verdicts pre (T,) int8 (:data:`cablekit.kernels.batch.SOLVE`, SINGULAR or NON_FINITE)
    when ``solve`` (W and pre are then not read)."""
    m = anchors.shape[0]
    d = branch_of_drum.shape[0]
    k = motor_from_drum.shape[0]
    J = np.empty(7)
    drum = np.empty(d)
    drum_rate = np.empty(d)
    drum_acc = np.empty(d)
    for t in range(start, stop):
        Wt = W[t if solve else 0]
        # The sample read once (each array read is compiled code of its own).
        px, py, pz = p[t, 0], p[t, 1], p[t, 2]
        vx, vy, vz = v[t, 0], v[t, 1], v[t, 2]
        ax, ay, az = a[t, 0], a[t, 1], a[t, 2]
        al, al_rate, al_acc = alpha[t], alpha_rate[t], alpha_acc[t]
        vv = vx * vx + vy * vy + vz * vz
        floor = length_floor(px, py, pz, extent)
        bad = False
        overflow = False
        for i in range(m):
            b0, b1, b2 = anchors[i, 0], anchors[i, 1], anchors[i, 2]
            li, u0, u1, u2, deg = branch(
                px, py, pz, b0, b1, b2, exits[i, 0], exits[i, 1], exits[i, 2], floor
            )
            bad = bad or deg
            overflow = overflow or not li < np.inf
            ud = u0 * vx + u1 * vy + u2 * vz
            ua = u0 * ax + u1 * ay + u2 * az
            curv = 0.0 if deg else (vv - ud * ud) / li
            e = loop_coef[i]
            l[t, i] = li
            rho[t, i] = li + e * al
            rhod[t, i] = ud + e * al_rate
            rhodd[t, i] = ua + curv + e * al_acc
            jacobian_row(b0, b1, b2, u0, u1, u2, e, J)
            wrench_column(Wt, i, rows, J)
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
        if solve:
            if overflow:
                pre[t] = NON_FINITE
            elif bad:
                pre[t] = SINGULAR
            else:
                pre[t] = SOLVE
