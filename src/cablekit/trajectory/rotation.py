"""The rotation part of quintic segments: boundary values of the rotation vector on SO(3).

See :mod:`cablekit.trajectory.polynomial` for the method: per segment
``R(t) = R_a exp([theta(t)]x)`` with ``theta`` a quintic whose boundary derivatives follow
from the given angular velocities and accelerations through the right Jacobian of SO(3),
exact at both ends.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError, ShapeError
from ..spatial import (
    check_rotation,
    right_jacobian_apply,
    right_jacobian_rate_apply,
    rotation_from_vector,
    vector_from_rotation,
)

__all__ = ["rotation_boundary", "waypoint_rotations"]


def _vec3(value, name: str) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.shape != (3,):
        raise ShapeError(f"{name}: expected shape (3,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite numbers, got {a.tolist()}")
    return a


def _solve_right_jacobian(theta, v) -> np.ndarray:
    """``J_r(theta)^-1 v``; for ``v`` along ``theta`` (a turn about a fixed axis, where
    ``J_r v = v`` even when ``|theta|`` is a multiple of 2 pi) ``v`` itself."""
    t = float(np.linalg.norm(theta))
    if not np.any(v):
        return np.zeros(3)
    if np.linalg.norm(np.cross(theta, v)) <= 1e-12 * max(t, 1.0) * np.linalg.norm(v):
        return np.array(v, dtype=float)
    J = np.column_stack([right_jacobian_apply(theta, e) for e in np.eye(3)])
    return np.linalg.solve(J, v)


def rotation_boundary(h, Ra, Rb, rates, accelerations, change, times):
    """(R_a, R_b, theta coefficients (6, 3)) of a segment, or three None without rotation.

    Parameters
    ----------
    h : float
        Duration (s).
    Ra, Rb : array_like, shape (3, 3), or None
        Rotations at both ends.
    rates, accelerations : pair of array_like, shape (3,), or None
        omega (rad/s) and omega_dot (rad/s^2) in F0 at both ends; None for zero.
    change : array_like, shape (3,), or None
        The rotation vector theta_1 (rad); default ``log(R_a^T R_b)``.
    times : pair of float
        (t0, t1) (s), for messages.
    """
    # trajectory.polynomial imports this module at its top.
    from .polynomial import SegmentError, quintic_coefficients

    given = [x is not None for x in (*rates, *accelerations, change)]
    if Ra is None and Rb is None:
        if any(given):
            raise InputError(
                "start_rotation: angular velocities, accelerations or a rotation change need "
                "start_rotation and end_rotation"
            )
        return None, None, None
    if Ra is None or Rb is None:
        which = "start_rotation" if Ra is None else "end_rotation"
        raise InputError(f"{which}: expected both rotations of the segment or neither")
    Ra = check_rotation(Ra, "start_rotation")
    Rb = check_rotation(Rb, "end_rotation")
    for nm, R in (("start_rotation", Ra), ("end_rotation", Rb)):
        if R.shape != (3, 3):
            raise ShapeError(f"{nm}: expected shape (3, 3), got {R.shape}")
    zero = np.zeros(3)
    w0, w1 = (zero if w is None else _vec3(w, nm) for w, nm in zip(
        rates, ("start_angular_velocity", "end_angular_velocity"), strict=True))  # fmt: skip
    d0, d1 = (zero if w is None else _vec3(w, nm) for w, nm in zip(
        accelerations, ("start_angular_acceleration", "end_angular_acceleration"),
        strict=True))  # fmt: skip
    rel = Ra.T @ Rb
    if change is None:
        th1 = vector_from_rotation(rel)
    else:
        th1 = _vec3(change, "rotation_change")
        gap = np.abs(rotation_from_vector(th1) - rel).max()
        if gap > 1e-6:
            raise InputError(
                "rotation_change: exp([theta]x) must equal start_rotation^T end_rotation, "
                f"differs by {gap:.3g}"
            )
    # Boundary derivatives of theta (module docstring): exact at both ends.
    thd0 = Ra.T @ w0
    thdd0 = Ra.T @ d0
    thd1 = _solve_right_jacobian(th1, Rb.T @ w1)
    thdd1 = _solve_right_jacobian(th1, Rb.T @ d1 - right_jacobian_rate_apply(th1, thd1, thd1))
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        coef = quintic_coefficients(zero, th1, thd0, thd1, thdd0, thdd1, h)
    if not np.all(np.isfinite(coef)):
        raise SegmentError(
            f"the segment from t = {times[0]:.6g} s to {times[1]:.6g} s is too short for its "
            f"rotation: its quintic's coefficients overflow (over {h:.3g} s)"
        )
    return Ra, Rb, coef


def waypoint_rotations(n, rotations, rates, accelerations, changes):
    """Checked waypoint rotations, or None without them.

    Parameters
    ----------
    n : int
        Waypoints.
    rotations : array_like, shape (n, 3, 3), or None
    rates, accelerations : array_like, shape (n, 3), or None
        omega (rad/s) and omega_dot (rad/s^2) in F0; None for zero.
    changes : array_like, shape (n - 1, 3), or None
        Rotation vectors of the segments (rad).

    Returns
    -------
    tuple (R, omega, omega_dot, changes) or None
    """
    if rotations is None:
        for nm, x in (
            ("angular_velocities", rates),
            ("angular_accelerations", accelerations),
            ("rotation_changes", changes),
        ):
            if x is not None:
                raise InputError(f"{nm}: given without rotations")
        return None
    R = np.asarray(rotations, dtype=float)
    if R.shape != (n, 3, 3):
        raise ShapeError(f"rotations: expected shape ({n}, 3, 3), got {R.shape}")
    R = check_rotation(R, "rotations")
    out = [R]
    for nm, x, shape in (
        ("angular_velocities", rates, (n, 3)),
        ("angular_accelerations", accelerations, (n, 3)),
        ("rotation_changes", changes, (n - 1, 3)),
    ):
        if x is None:
            out.append(None if nm == "rotation_changes" else np.zeros((n, 3)))
            continue
        x = np.asarray(x, dtype=float)
        if x.shape != shape:
            raise ShapeError(f"{nm}: expected shape {shape}, got {x.shape}")
        if not np.all(np.isfinite(x)):
            idx = np.argwhere(~np.isfinite(x))[0]
            raise InputError(f"{nm}[{', '.join(map(str, idx))}]: expected a finite number")
        out.append(x)
    return tuple(out)
