"""Rotations, roll-pitch-yaw angles and skew matrices over batches.

Conventions (see docs/conventions.md): ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``, angles in
radians, batch axes first: rotations ``(..., 3, 3)``, angle triples ``(..., 3)``.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError, ShapeError

__all__ = [
    "as_vectors",
    "require_finite",
    "skew",
    "rotation_from_rpy",
    "rpy_from_rotation",
    "rotation_about_z",
    "planar_angle",
    "angular_velocity_matrix_rpy",
    "tilt_angle",
]


def as_vectors(x, name: str, dim: int = 3) -> np.ndarray:
    """Return ``x`` as a float array of shape ``(..., dim)`` or raise ShapeError naming it."""
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 or a.shape[-1] != dim:
        raise ShapeError(f"{name}: expected shape (..., {dim}), got {a.shape}")
    return a


def require_finite(a: np.ndarray, name: str) -> np.ndarray:
    """Return ``a`` unchanged, or raise InputError naming it if it holds a NaN or an inf.

    One reduction first (fast path for large batches); the element test only runs when the
    sum is not finite, so a merely huge finite value is not mistaken for an inf.
    """
    with np.errstate(all="ignore"):
        if np.isfinite(np.add.reduce(a, axis=None)):
            return a
    bad = ~np.isfinite(a)
    if bad.any():
        where = tuple(int(i) for i in np.argwhere(bad)[0])
        raise InputError(
            f"{name}: expected finite numbers, got {float(a[where])!r} at index {where}"
            if a.ndim
            else f"{name}: expected a finite number, got {float(a)!r}"
        )
    return a


def skew(v) -> np.ndarray:
    """Cross-product matrices: ``skew(v) @ w == cross(v, w)``.

    Parameters
    ----------
    v : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    v = as_vectors(v, "v")
    out = np.zeros(v.shape + (3,))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def rotation_from_rpy(rpy) -> np.ndarray:
    """Rotation matrices ``Rz(yaw) Ry(pitch) Rx(roll)``.

    Parameters
    ----------
    rpy : array_like, shape (..., 3)
        Roll, pitch, yaw (rad).

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    rpy = as_vectors(rpy, "rpy")
    r, p, y = rpy[..., 0], rpy[..., 1], rpy[..., 2]
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    out = np.empty(rpy.shape[:-1] + (3, 3))
    out[..., 0, 0] = cy * cp
    out[..., 0, 1] = cy * sp * sr - sy * cr
    out[..., 0, 2] = cy * sp * cr + sy * sr
    out[..., 1, 0] = sy * cp
    out[..., 1, 1] = sy * sp * sr + cy * cr
    out[..., 1, 2] = sy * sp * cr - cy * sr
    out[..., 2, 0] = -sp
    out[..., 2, 1] = cp * sr
    out[..., 2, 2] = cp * cr
    return out


def rpy_from_rotation(R) -> np.ndarray:
    """Roll, pitch, yaw (rad) of rotation matrices, inverse of :func:`rotation_from_rpy`.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)

    Returns
    -------
    ndarray, shape (..., 3)
        Pitch in [-pi/2, pi/2], roll and yaw in (-pi, pi]. At the singularity
        (|pitch| within :data:`GIMBAL_LOCK_TOLERANCE` of pi/2) only roll -/+ yaw is defined:
        roll is set to 0 and yaw carries the whole rotation about z, so that
        ``rotation_from_rpy(rpy_from_rotation(R))`` still gives R.
    """
    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise ShapeError(f"R: expected shape (..., 3, 3), got {R.shape}")
    cp = np.hypot(R[..., 0, 0], R[..., 1, 0])
    # atan2 rather than arcsin(-R20): accurate near pitch = +-pi/2, where arcsin is not.
    pitch = np.arctan2(-R[..., 2, 0], cp)
    roll = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    yaw = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    lock = cp < GIMBAL_LOCK_TOLERANCE
    if np.any(lock):
        # pitch = +pi/2: R01 = sin(roll - yaw), R02 = cos(roll - yaw);
        # pitch = -pi/2: R01 = -sin(roll + yaw), R02 = -cos(roll + yaw). Take roll = 0.
        up = R[..., 2, 0] < 0
        yaw_lock = np.where(
            up,
            -np.arctan2(R[..., 0, 1], R[..., 0, 2]),
            np.arctan2(-R[..., 0, 1], -R[..., 0, 2]),
        )
        roll = np.where(lock, 0.0, roll)
        yaw = np.where(lock, yaw_lock, yaw)
    return np.stack([roll, pitch, yaw], axis=-1)


GIMBAL_LOCK_TOLERANCE = 1e-9
"""cos(pitch) below which :func:`rpy_from_rotation` treats the angles as gimbal-locked."""


def rotation_about_z(angle) -> np.ndarray:
    """Rotations about z by ``angle`` (rad), shape ``(..., 3, 3)``."""
    a = np.asarray(angle, dtype=float)
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(a.shape + (3, 3))
    out[..., 0, 0] = c
    out[..., 0, 1] = -s
    out[..., 1, 0] = s
    out[..., 1, 1] = c
    out[..., 2, 2] = 1.0
    return out


def planar_angle(R, axis: int) -> np.ndarray:
    """The angle (rad, in (-pi, pi]) of rotations about a coordinate axis.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Rotations about axis ``axis`` (x, y, z = 0, 1, 2), e.g. ``Ry(theta)``.
    axis : int

    Returns
    -------
    ndarray, shape (...)
        theta with ``R = R_axis(theta)``; for the y axis, ``atan2(R[0, 2], R[2, 2])``.
    """
    R = np.asarray(R, dtype=float)
    i, j = ((1, 2), (2, 0), (0, 1))[axis]
    # R_axis(theta) maps e_i to cos e_i + sin e_j (i, j, axis cyclic).
    return np.arctan2(R[..., j, i], R[..., i, i])


def angular_velocity_matrix_rpy(rpy) -> np.ndarray:
    """Matrix E with ``omega = E(rpy) @ rpy_dot`` (omega in the base frame).

    Parameters
    ----------
    rpy : array_like, shape (..., 3)
        Roll, pitch, yaw (rad).

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    rpy = as_vectors(rpy, "rpy")
    p, y = rpy[..., 1], rpy[..., 2]
    cp, sp, cy, sy = np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    out = np.zeros(rpy.shape[:-1] + (3, 3))
    # omega = yaw_dot z + pitch_dot Rz(yaw) y + roll_dot Rz(yaw) Ry(pitch) x
    out[..., 0, 0] = cy * cp
    out[..., 1, 0] = sy * cp
    out[..., 2, 0] = -sp
    out[..., 0, 1] = -sy
    out[..., 1, 1] = cy
    out[..., 2, 2] = 1.0
    return out


def tilt_angle(R) -> np.ndarray:
    """Angle (rad) between the platform axis z1 and the base axis z0, shape ``(...)``.

    Computed as ``atan2(|z1 x z0|, z1 . z0)``, accurate for the small tilts of interest
    (arccos of R22 loses half the digits there).
    """
    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise ShapeError(f"R: expected shape (..., 3, 3), got {R.shape}")
    return np.arctan2(np.hypot(R[..., 0, 2], R[..., 1, 2]), R[..., 2, 2])
