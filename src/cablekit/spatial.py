"""Rotations, roll-pitch-yaw angles and skew matrices over batches.

Conventions (see docs/conventions.md): ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``, angles in
radians, batch axes first: rotations ``(..., 3, 3)``, angle triples ``(..., 3)``.
"""

from __future__ import annotations

import warnings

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
    "EULER_SEQUENCES",
    "check_euler_sequence",
    "rotation_from_euler",
    "euler_from_rotation",
    "rotation_from_quaternion",
    "quaternion_from_rotation",
    "rotation_from_vector",
    "vector_from_rotation",
    "check_rotation",
    "right_jacobian_apply",
    "right_jacobian_rate_apply",
]


def as_vectors(x, name: str, dim: int = 3) -> np.ndarray:
    """Return ``x`` as a float array of shape ``(..., dim)`` or raise ShapeError naming it.

    Parameters
    ----------
    x : array_like, shape (..., dim)
        The vectors.
    name : str
        The argument's name in the error.
    dim : int
        The length of the last axis.

    Returns
    -------
    ndarray, shape (..., dim)
    """
    a = np.asarray(x, dtype=float)
    if a.ndim == 0 or a.shape[-1] != dim:
        raise ShapeError(f"{name}: expected shape (..., {dim}), got {a.shape}")
    return a


def require_finite(a: np.ndarray, name: str) -> np.ndarray:
    """Return ``a`` unchanged, or raise InputError naming it if it holds a NaN or an inf.

    One reduction first (fast path for large batches); the element test only runs when the
    sum is not finite, so a merely huge finite value is not mistaken for an inf.

    Parameters
    ----------
    a : ndarray, any shape
        The numbers to check.
    name : str
        The argument's name in the error.

    Returns
    -------
    ndarray
        ``a`` itself.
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
    """Rotations about z by ``angle`` (rad), shape ``(..., 3, 3)``.

    Parameters
    ----------
    angle : array_like, shape (...)
        Angle about z (rad), counter-clockwise seen from +z.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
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

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
        Platform orientations (F1 in F0).
    """
    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise ShapeError(f"R: expected shape (..., 3, 3), got {R.shape}")
    return np.arctan2(np.hypot(R[..., 0, 2], R[..., 1, 2]), R[..., 2, 2])


# ---------------------------------------------------------------------------- conventions
EULER_SEQUENCES = tuple(
    a + b + c for a in "xyz" for b in "xyz" for c in "xyz" if a != b and b != c
) + tuple(a + b + c for a in "XYZ" for b in "XYZ" for c in "XYZ" if a != b and b != c)
"""The Euler sequences: three axes, no axis twice in a row. Lower case: extrinsic (about the
fixed axes of F0, first letter first: ``xyz`` gives ``R = Rz(c) Ry(b) Rx(a)``, the
roll-pitch-yaw of :func:`rotation_from_rpy`); upper case: intrinsic (about the turning
axes: ``ZYX`` gives ``R = Rz(a) Ry(b) Rx(c)``). The convention of
:class:`scipy.spatial.transform.Rotation`."""


def check_euler_sequence(sequence, name: str = "euler") -> str:
    """``sequence`` if it is one of :data:`EULER_SEQUENCES`, else an InputError.

    Parameters
    ----------
    sequence : str
    name : str
        The argument named in the error (``--euler``).
    """
    if not isinstance(sequence, str) or sequence not in EULER_SEQUENCES:
        raise InputError(
            f"{name}: expected an Euler sequence of three axes x, y, z with no axis twice in a "
            "row, lower case for extrinsic (about F0's axes, e.g. xyz = roll-pitch-yaw) or "
            f"upper case for intrinsic (e.g. ZYX), got {sequence!r}"
        )
    return sequence


def rotation_from_euler(angles, sequence: str = "xyz") -> np.ndarray:
    """Rotation matrices from Euler angles.

    Parameters
    ----------
    angles : array_like, shape (..., 3)
        The angles (rad), the k-th about the k-th axis of ``sequence``.
    sequence : str
        One of :data:`EULER_SEQUENCES`. Extrinsic ``abc`` (lower case):
        ``R = R_c(angles[2]) R_b(angles[1]) R_a(angles[0])``; intrinsic ``ABC``:
        ``R = R_A(angles[0]) R_B(angles[1]) R_C(angles[2])``. ``xyz`` is roll-pitch-yaw.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    from scipy.spatial.transform import Rotation

    sequence = check_euler_sequence(sequence, "sequence")
    a = require_finite(as_vectors(angles, "angles"), "angles")
    if sequence == "xyz":
        # The closed form: bit-identical to rotation_from_rpy.
        return rotation_from_rpy(a)
    flat = a.reshape(-1, 3)
    R = Rotation.from_euler(sequence, flat).as_matrix()
    return R.reshape(a.shape[:-1] + (3, 3))


def euler_from_rotation(R, sequence: str = "xyz") -> np.ndarray:
    """Euler angles (rad) of rotation matrices, the inverse of :func:`rotation_from_euler`.

    The first and last angles are in (-pi, pi]; the middle one in [-pi/2, pi/2] for a
    sequence of three different axes (``xyz``), in [0, pi] for a repeated axis (``zxz``).
    At gimbal lock the first angle is set to 0 and the last carries the turn, so the
    angles still give back R.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
    sequence : str
        One of :data:`EULER_SEQUENCES`.

    Returns
    -------
    ndarray, shape (..., 3)
    """
    from scipy.spatial.transform import Rotation

    sequence = check_euler_sequence(sequence, "sequence")
    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise ShapeError(f"R: expected shape (..., 3, 3), got {R.shape}")
    if sequence == "xyz":
        return rpy_from_rotation(R)
    flat = R.reshape(-1, 3, 3)
    rot = Rotation.from_matrix(flat)
    with warnings.catch_warnings():
        # At gimbal lock SciPy sets the third angle to 0 (and says so); the rotation is
        # still given back exactly, which is what the convention page promises.
        warnings.simplefilter("ignore", UserWarning)
        out = rot.as_euler(sequence)
    # SciPy returns angles in [-pi, pi]; the convention is (-pi, pi].
    out = np.where(out <= -np.pi, out + 2 * np.pi, out)
    return out.reshape(R.shape[:-2] + (3,))


def rotation_from_quaternion(q) -> np.ndarray:
    """Rotation matrices of unit quaternions ``[w, x, y, z]`` (scalar first).

    Parameters
    ----------
    q : array_like, shape (..., 4)
        Normalised here; a zero quaternion is an error.

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    q = require_finite(as_vectors(q, "quaternion", 4), "quaternion")
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n == 0):
        raise InputError("quaternion: expected a non-zero quaternion [w, x, y, z], got zeros")
    return unit_quaternion_rotation(q / n)


def unit_quaternion_rotation(q) -> np.ndarray:
    """Rotation matrices of unit quaternions ``[w, x, y, z]``, unchecked (for callers that
    have checked and normalised them; non-finite entries give non-finite matrices).

    Parameters
    ----------
    q : ndarray, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    w, x, y, z = np.moveaxis(q, -1, 0)
    out = np.empty(q.shape[:-1] + (3, 3))
    out[..., 0, 0] = 1 - 2 * (y * y + z * z)
    out[..., 0, 1] = 2 * (x * y - w * z)
    out[..., 0, 2] = 2 * (x * z + w * y)
    out[..., 1, 0] = 2 * (x * y + w * z)
    out[..., 1, 1] = 1 - 2 * (x * x + z * z)
    out[..., 1, 2] = 2 * (y * z - w * x)
    out[..., 2, 0] = 2 * (x * z - w * y)
    out[..., 2, 1] = 2 * (y * z + w * x)
    out[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return out


def quaternion_from_rotation(R) -> np.ndarray:
    """Unit quaternions ``[w, x, y, z]`` of rotation matrices, with ``w >= 0``.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)

    Returns
    -------
    ndarray, shape (..., 4)
    """
    from scipy.spatial.transform import Rotation

    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise ShapeError(f"R: expected shape (..., 3, 3), got {R.shape}")
    xyzw = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_quat()
    q = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=-1)
    q = np.where(q[:, :1] < 0, -q, q)
    return q.reshape(R.shape[:-2] + (4,))


def rotation_from_vector(theta) -> np.ndarray:
    """``exp([theta]x)``: the rotation by ``|theta|`` (rad) about ``theta``.

    Parameters
    ----------
    theta : array_like, shape (..., 3)

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    from scipy.spatial.transform import Rotation

    theta = as_vectors(theta, "theta")
    R = Rotation.from_rotvec(theta.reshape(-1, 3)).as_matrix()
    return R.reshape(theta.shape[:-1] + (3, 3))


def vector_from_rotation(R) -> np.ndarray:
    """``log(R)``: the rotation vector, of angle in [0, pi].

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)

    Returns
    -------
    ndarray, shape (..., 3)
    """
    from scipy.spatial.transform import Rotation

    R = np.asarray(R, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise ShapeError(f"R: expected shape (..., 3, 3), got {R.shape}")
    return Rotation.from_matrix(R.reshape(-1, 3, 3)).as_rotvec().reshape(R.shape[:-2] + (3,))


ROTATION_TOLERANCE = 1e-6
"""Largest deviation of ``R^T R`` from the identity accepted for a given rotation matrix
(a matrix written with 7 significant digits passes)."""


def check_rotation(R, name: str = "rotation") -> np.ndarray:
    """``R`` as rotation matrices, re-orthonormalised.

    Parameters
    ----------
    R : array_like, shape (..., 3, 3)
    name : str
        Named in the error.

    Raises
    ------
    InputError
        A matrix that is not a rotation (``|R^T R - I| > ROTATION_TOLERANCE``, or a
        reflection).
    """
    R = require_finite(np.asarray(R, dtype=float), name)
    if R.shape[-2:] != (3, 3):
        raise ShapeError(f"{name}: expected shape (..., 3, 3), got {R.shape}")
    with np.errstate(over="ignore", invalid="ignore"):
        # Entries of 1e308 overflow R^T R: the error is inf (or NaN), refused below.
        err = np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max(axis=(-2, -1))
        err = np.where(np.isnan(err), np.inf, err)
        det = np.linalg.det(R)
    bad = (err > ROTATION_TOLERANCE) | (det <= 0)
    if np.any(bad):
        k = tuple(int(i) for i in np.argwhere(np.atleast_1d(bad))[0]) if R.ndim > 2 else ()
        what = (
            "a reflection (det < 0)"
            if np.atleast_1d(det)[k or 0] <= 0
            else (f"not orthonormal (|R^T R - I| = {float(np.atleast_1d(err)[k or 0]):.3g})")
        )
        at = f" at index {k}" if k else ""
        raise InputError(f"{name}: expected a rotation matrix, got one that is {what}{at}")
    U, _, Vt = np.linalg.svd(R)
    return U @ Vt


# ------------------------------------------------------------ SO(3) Jacobians (interpolation)
def _jacobian_coefficients(theta):
    """a = (1 - cos t) / t^2, b = (t - sin t) / t^3 and their derivatives in t^2 (series
    below t = 0.1, where the closed forms lose digits)."""
    x = np.einsum("...i,...i->...", theta, theta)
    t = np.sqrt(x)
    small = t < 0.1
    ts = np.where(small, 1.0, t)
    with np.errstate(invalid="ignore", divide="ignore"):
        a = (1 - np.cos(ts)) / ts**2
        b = (ts - np.sin(ts)) / ts**3
        da = (ts * np.sin(ts) - 2 * (1 - np.cos(ts))) / (2 * ts**4)
        db = (3 * np.sin(ts) - ts * np.cos(ts) - 2 * ts) / (2 * ts**5)
    if np.any(small):
        # a = sum (-x)^k / (2k + 2)!, b = sum (-x)^k / (2k + 3)!, five terms.
        fa = [1 / 2, -1 / 24, 1 / 720, -1 / 40320, 1 / 3628800]
        fb = [1 / 6, -1 / 120, 1 / 5040, -1 / 362880, 1 / 39916800]
        sa = sum(c * x**k for k, c in enumerate(fa))
        sb = sum(c * x**k for k, c in enumerate(fb))
        sda = sum(k * c * x ** (k - 1) for k, c in enumerate(fa) if k)
        sdb = sum(k * c * x ** (k - 1) for k, c in enumerate(fb) if k)
        a, b = np.where(small, sa, a), np.where(small, sb, b)
        da, db = np.where(small, sda, da), np.where(small, sdb, db)
    return a, b, da, db


def right_jacobian_apply(theta, v) -> np.ndarray:
    """``J_r(theta) v`` for the right Jacobian of SO(3), shape (..., 3).

    With ``R = exp([theta]x)``, the body angular velocity is ``R^T R_dot = [J_r theta_dot]x``,
    ``J_r = I - a [theta]x + b [theta]x^2``, ``a = (1 - cos t)/t^2``,
    ``b = (t - sin t)/t^3``, ``t = |theta|``.

    Parameters
    ----------
    theta : array_like, shape (..., 3)
        Rotation vector (rad).
    v : array_like, shape (..., 3)
    """
    theta = np.asarray(theta, dtype=float)
    v = np.asarray(v, dtype=float)
    a, b, _, _ = _jacobian_coefficients(theta)
    tv = np.cross(theta, v)
    return v - a[..., None] * tv + b[..., None] * np.cross(theta, tv)


def right_jacobian_rate_apply(theta, theta_dot, v) -> np.ndarray:
    """``(d/dt J_r(theta)) v`` along ``theta_dot``, shape (..., 3).

    The body angular acceleration of ``R = exp([theta]x)`` is
    ``J_r theta_ddot + (d/dt J_r) theta_dot``.

    Parameters
    ----------
    theta, theta_dot : array_like, shape (..., 3)
        Rotation vector (rad) and its rate (rad/s).
    v : array_like, shape (..., 3)
    """
    theta = np.asarray(theta, dtype=float)
    td = np.asarray(theta_dot, dtype=float)
    v = np.asarray(v, dtype=float)
    a, b, da, db = _jacobian_coefficients(theta)
    dx = 2 * np.einsum("...i,...i->...", theta, td)  # d(t^2)/dt
    tv = np.cross(theta, v)
    dv = np.cross(td, v)
    out = -(da * dx)[..., None] * tv - a[..., None] * dv
    out += (db * dx)[..., None] * np.cross(theta, tv)
    out += b[..., None] * (np.cross(td, tv) + np.cross(theta, dv))
    return out
