"""Branch, drum and motor positions, rates and accelerations along a trajectory sample,
through the core functions (the NumPy reference of the compiled joint-space pass): a
platform held at its orientation, a rotating platform, and branches over exit pulleys (the
formulas of :mod:`cablekit.trajectory.joint_space`'s docstring).
"""

from __future__ import annotations

import numpy as np

from ..kernels.pulley import exit_pulley_geometry
from ..kernels.reference import coordinate_extent, coordinate_floor
from ..kernels.status import Status
from ..kinematics import inverse_kinematics, jacobian, radius_for_reachability


def _without_motors(robot, arrays):
    """Drop the motor profiles of a robot without a drum radius (computed with r_w = 1)."""
    if not robot.has_drum_radius:
        for k in ("motor_angles", "motor_rates", "motor_accelerations", "motor_torques"):
            if k in arrays:
                arrays[k] = None
    return arrays


def _rate_arrays(robot, ik, rhod, rhodd):
    """The profile's arrays from the inverse kinematics and the paid-out rates (T, m): the
    motors' rates through the drums (r_w = 1 without a drum radius, then dropped)."""
    bod = robot.branch_of_drum
    rw = radius_for_reachability(robot)
    L = robot.motor_from_drum.T
    return _without_motors(
        robot,
        {
            "branch_lengths": ik.branch_lengths,
            "cable_lengths": ik.cable_lengths,
            "cable_speeds": rhod,
            "cable_accelerations": rhodd,
            "degenerate": ik.degenerate,
            "reachability_residual": ik.reachability_residual,
            "motor_angles": ik.motor_angles,
            "motor_rates": (rhod[:, bod] / rw) @ L,
            "motor_accelerations": (rhodd[:, bod] / rw) @ L,
        },
    )


def _profile_numpy(robot, s):
    """Branch, drum and motor profiles through the core functions (the reference path)."""

    ik = inverse_kinematics(robot, s.position, alpha=s.alpha)
    J = jacobian(robot, s.position, unit_vectors=ik.unit_vectors)
    T = len(s.t)
    tw = np.zeros((T, 7))
    tw[:, 0:3] = s.velocity
    tw[:, 6] = s.alpha_rate
    twd = np.zeros((T, 7))
    twd[:, 0:3] = s.acceleration
    twd[:, 6] = s.alpha_acceleration
    rhod = np.einsum("tij,tj->ti", J, tw)
    ud = np.einsum("tij,tj->ti", ik.unit_vectors, s.velocity)
    vv = np.einsum("ti,ti->t", s.velocity, s.velocity)
    safe = np.where(ik.branch_lengths > 0, ik.branch_lengths, 1.0)
    jdot_t = np.where(ik.branch_lengths > 0, (vv[:, None] - ud**2) / safe, 0.0)
    rhodd = np.einsum("tij,tj->ti", J, twd) + jdot_t
    return _rate_arrays(robot, ik, rhod, rhodd)


def _profile_rotating(robot, s):
    """Branch, drum and motor profiles of a rotating platform (module docstring)."""

    R = np.asarray(s.rotation, dtype=float)
    w = np.asarray(s.angular_velocity, dtype=float)
    dw = np.asarray(s.angular_acceleration, dtype=float)
    ik = inverse_kinematics(robot, s.position, alpha=s.alpha, rotation=R)
    u = ik.unit_vectors
    r = np.einsum("tij,mj->tmi", R, robot.anchors)  # R b_i, (T, m, 3)
    wv = np.asarray(s.velocity)[:, None, :] + np.cross(w[:, None, :], r)
    acc = (
        np.asarray(s.acceleration)[:, None, :]
        + np.cross(dw[:, None, :], r)
        + np.cross(w[:, None, :], np.cross(w[:, None, :], r))
    )
    ud = np.einsum("tmi,tmi->tm", u, wv)
    vv = np.einsum("tmi,tmi->tm", wv, wv)
    length = ik.branch_lengths
    safe = np.where(length > 0, length, 1.0)
    curv = np.where(ik.degenerate[:, None] | (length <= 0), 0.0, (vv - ud**2) / safe)
    e = robot.loop_sign * robot.pulley_radius
    rhod = ud + e * np.asarray(s.alpha_rate)[:, None]
    rhodd = np.einsum("tmi,tmi->tm", u, acc) + curv + e * np.asarray(s.alpha_acceleration)[:, None]
    return _rate_arrays(robot, ik, rhod, rhodd)


def _profile_routed(robot, s, backend):
    """Branch, drum and motor profiles over exit pulleys, fixed or rotating platform (module
    docstring)."""
    T = len(s.t)
    m = robot.n_cables
    R = None if s.rotation is None else np.asarray(s.rotation, dtype=float)
    p = np.asarray(s.position, dtype=float)
    ik = inverse_kinematics(robot, p, alpha=s.alpha, rotation=R, backend=backend)
    if R is None:
        r = np.broadcast_to(robot.anchors, (T, m, 3))
        wv = np.broadcast_to(np.asarray(s.velocity, dtype=float)[:, None, :], (T, m, 3))
        acc = np.broadcast_to(np.asarray(s.acceleration, dtype=float)[:, None, :], (T, m, 3))
    else:
        w = np.asarray(s.angular_velocity, dtype=float)[:, None, :]
        dw = np.asarray(s.angular_acceleration, dtype=float)[:, None, :]
        r = np.einsum("tij,mj->tmi", R, robot.anchors)
        wv = np.asarray(s.velocity)[:, None, :] + np.cross(w, r)
        acc = np.asarray(s.acceleration)[:, None, :] + np.cross(dw, r) + np.cross(w, np.cross(w, r))
    B = p[:, None, :] + r
    g = exit_pulley_geometry(
        B,
        robot.exit_points,
        robot.exit_pulley_axis,
        robot.exit_pulley_radius,
        robot.exit_pulley_max_wrap,
        floor=coordinate_floor(p, coordinate_extent(robot.exit_points, robot.anchors)),
    )
    t, e_dir, lf = g.free_unit, g.swivel_direction, g.free_lengths
    axis = robot.exit_pulley_axis
    d = B - robot.exit_points
    h = np.linalg.norm(d - np.einsum("tmi,mi->tm", d, axis)[..., None] * axis, axis=-1)
    n = np.cross(axis, e_dir)
    wt = np.einsum("tmi,tmi->tm", t, wv)
    wn = np.einsum("tmi,tmi->tm", n, wv)
    vv = np.einsum("tmi,tmi->tm", wv, wv)
    pulley = robot.exit_pulley_radius > 0
    live = (g.status != Status.DEGENERATE) & (g.status != Status.NON_FINITE) & (lf > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        # Straight branches (no pulley): the straight formula (h may vanish there).
        curv = np.where(
            pulley,
            (vv - wn**2 - wt**2) / lf + np.einsum("tmi,tmi->tm", t, e_dir) / h * wn**2,
            (vv - wt**2) / lf,
        )
    curv = np.where(live, curv, 0.0)
    e = robot.loop_sign * robot.pulley_radius
    rhod = wt + e * np.asarray(s.alpha_rate)[:, None]
    rhodd = np.einsum("tmi,tmi->tm", t, acc) + curv + e * np.asarray(s.alpha_acceleration)[:, None]
    return _rate_arrays(robot, ik, rhod, rhodd)
