"""A simulated inertial measurement unit (IMU) on the platform.

The IMU reports roll, pitch and yaw of the platform frame F1 with respect to F0 in the
convention of design §2: ``R = Rz(yaw) Ry(pitch) Rx(roll)``. Optional white noise and a
constant bias (per angle) are added; the noise is drawn from a seeded generator so that a
reading is reproducible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, ShapeError
from ..spatial import rpy_from_rotation

__all__ = ["ImuReading", "imu_angles"]


@dataclass(frozen=True)
class ImuReading:
    """IMU angles over time.

    Attributes
    ----------
    t : ndarray (T,)
        (s).
    rpy : ndarray (T, 3)
        Roll, pitch, yaw (rad).
    """

    t: np.ndarray
    rpy: np.ndarray

    @property
    def rpy_deg(self) -> np.ndarray:
        """Roll, pitch, yaw in degrees, shape (T, 3)."""
        return np.degrees(self.rpy)


def _triple(value, name: str) -> np.ndarray:
    a = (
        np.broadcast_to(np.asarray(value, dtype=float), (3,))
        if np.ndim(value) == 0
        else (np.asarray(value, dtype=float))
    )
    if a.shape != (3,):
        raise ShapeError(f"{name}: expected a number or shape (3,), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite numbers")
    return a


def imu_angles(t, rotation, *, noise_std=0.0, bias=0.0, seed=None) -> ImuReading:
    """Roll, pitch, yaw as an IMU reports them.

    Parameters
    ----------
    t : array_like, shape (T,)
        Sample times (s).
    rotation : array_like, shape (T, 3, 3)
        Platform orientation.
    noise_std : float or array_like, shape (3,)
        Standard deviation of the white noise on each angle (rad), >= 0.
    bias : float or array_like, shape (3,)
        Constant offset of each angle (rad).
    seed : int or numpy.random.Generator, optional
        For the noise.

    Returns
    -------
    ImuReading
    """
    t = np.asarray(t, dtype=float)
    R = np.asarray(rotation, dtype=float)
    if R.shape != t.shape + (3, 3):
        raise ShapeError(f"rotation: expected shape {t.shape + (3, 3)}, got {R.shape}")
    sd = _triple(noise_std, "noise_std")
    if np.any(sd < 0):
        raise InputError(f"noise_std: expected non-negative values (rad), got {sd.tolist()}")
    b = _triple(bias, "bias")
    rpy = rpy_from_rotation(R) + b
    if np.any(sd > 0):
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        rpy = rpy + rng.standard_normal(rpy.shape) * sd
    return ImuReading(t, rpy)
