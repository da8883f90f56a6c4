"""Fifth-order polynomial segments in (x, y, z, alpha) and piecewise trajectories.

A :class:`QuinticSegment` interpolates the four task coordinates ``q = (x, y, z, alpha)``
between two instants with prescribed positions, velocities and accelerations at both ends
(six conditions per coordinate, hence degree five). With zero boundary velocities and
accelerations it is the rest-to-rest profile of the paper's experiments (Sec. 5.3)::

    q(s) = q0 + (q1 - q0) (10 s^3 - 15 s^4 + 6 s^5),   s = (t - t0) / (t1 - t0).

A :class:`Trajectory` is a contiguous sequence of segments. It is evaluated, vectorised
over time, as a SciPy :class:`~scipy.interpolate.PPoly` built from the closed-form
coefficients (with its exact derivatives), so an instant at a junction belongs to the later
segment.

Orientation (platforms that rotate). A segment may also carry the platform's rotation,
interpolated on SO(3) with the same quintic time law. Per segment, from ``R_a`` at t0 to
``R_b`` at t1::

    R(t) = R_a exp([theta(t)]x),   theta(t0) = 0,   theta(t1) = theta_1 = log(R_a^T R_b),

where ``theta`` (3,) is a quintic in time meeting six conditions per component. At rest
(zero angular velocity and acceleration at both ends) ``theta(t) = s(t) theta_1`` with
``s = 10 u^3 - 15 u^4 + 6 u^5`` the translation's time law: the platform turns about the
fixed axis ``R_a theta_1`` by the smaller angle (at most pi). With angular velocities
``omega`` and accelerations ``omega_dot`` at a via point (F0), the boundary values of
``theta`` are the exact ones: ``theta_dot(t0) = R_a^T omega_a``,
``theta_ddot(t0) = R_a^T omega_dot_a`` (``J_r(0) = I``) and
``theta_dot(t1) = J_r(theta_1)^-1 R_b^T omega_b``,
``theta_ddot(t1) = J_r(theta_1)^-1 (R_b^T omega_dot_b - J_r_dot theta_dot)``, with ``J_r``
the right Jacobian of SO(3) (:func:`cablekit.spatial.right_jacobian_apply`). So rotation,
angular velocity and angular acceleration are exactly those given at every waypoint, and
continuous across them. Angular velocity and acceleration are analytic:
``omega = R J_r(theta) theta_dot``, ``omega_dot = R (J_r theta_ddot + J_r_dot theta_dot)``.
A planar body turns about its plane's normal, by the angle given (a turn of more than pi
between two waypoints is kept, not taken the short way).

Units: m for x, y, z; rad for alpha and angles; s for time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PPoly

from .. import budget as _budget
from ..errors import InputError, ShapeError
from ..spatial import right_jacobian_apply, right_jacobian_rate_apply, rotation_from_vector
from .rotation import rotation_boundary as _rotation_boundary
from .rotation import waypoint_rotations as _waypoint_rotations

__all__ = [
    "COORDINATES",
    "QuinticSegment",
    "SegmentError",
    "Trajectory",
    "TrajectorySample",
    "quintic_coefficients",
]

COORDINATES = ("x", "y", "z", "alpha")
"""Task coordinates of a trajectory, in column order."""

CONTINUITY_TOLERANCE = 1e-9
"""Largest jump (m, rad) of position allowed between consecutive segments."""

SAMPLE_BYTES = 13 * 8
"""Memory of one sample of a :class:`TrajectorySample` (13 float64)."""

ORIENTED_SAMPLE_BYTES = (13 + 9 + 6) * 8
"""Memory of one sample of a :class:`TrajectorySample` with orientation."""


class SegmentError(InputError):
    """A segment that cannot be represented (its coefficients overflow).

    Attributes
    ----------
    index : int or None
        The segment's index in its trajectory (None for a lone segment).
    reason : str
        What is wrong, without the place.
    """

    def __init__(self, reason: str, index: int | None = None):
        self.reason = reason
        self.index = index
        where = "segment times" if index is None else f"times[{index + 1}]"
        super().__init__(f"{where}: {reason}")


def _vec4(value, name: str) -> np.ndarray:
    a = np.asarray(value, dtype=float)
    if a.shape == (3,):
        raise ShapeError(
            f"{name}: expected shape (4,) = (x, y, z, alpha), got (3,); "
            "give alpha too (use the *_position/*_alpha arguments to pass them apart)"
        )
    if a.shape != (4,):
        raise ShapeError(f"{name}: expected shape (4,) = (x, y, z, alpha), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: expected finite numbers, got {a.tolist()}")
    return a


def quintic_coefficients(q0, q1, v0, v1, a0, a1, duration) -> np.ndarray:
    """Coefficients of the quintic with given boundary values, in powers of ``tau = t - t0``.

    Parameters
    ----------
    q0, q1, v0, v1, a0, a1 : array_like, shape (...)
        Positions, velocities and accelerations at the start and the end.
    duration : float
        ``t1 - t0`` (s), > 0.

    Returns
    -------
    ndarray, shape (6, ...)
        ``c[k]`` multiplies ``tau**k``.
    """
    h = float(duration)
    q0, q1, v0, v1, a0, a1 = np.broadcast_arrays(
        *(np.asarray(x, dtype=float) for x in (q0, q1, v0, v1, a0, a1))
    )
    dq = q1 - q0
    # Solution of the 3x3 system for c3, c4, c5 from q, q', q'' at tau = h.
    c3 = (20 * dq - (8 * v1 + 12 * v0) * h - (3 * a0 - a1) * h**2) / (2 * h**3)
    c4 = (-30 * dq + (14 * v1 + 16 * v0) * h + (3 * a0 - 2 * a1) * h**2) / (2 * h**4)
    c5 = (12 * dq - 6 * (v1 + v0) * h + (a1 - a0) * h**2) / (2 * h**5)
    return np.stack([q0, v0, 0.5 * a0, c3, c4, c5])


@dataclass(frozen=True)
class QuinticSegment:
    """One fifth-order polynomial segment in (x, y, z, alpha).

    Attributes
    ----------
    t0, t1 : float
        Start and end time (s), ``t1 > t0``.
    start, end : ndarray, shape (4,)
        (x, y, z, alpha) at t0 and t1 (m, rad).
    start_velocity, end_velocity : ndarray, shape (4,)
        (m/s, rad/s); zero for rest-to-rest.
    start_acceleration, end_acceleration : ndarray, shape (4,)
        (m/s^2, rad/s^2); zero for rest-to-rest.
    coefficients : ndarray, shape (6, 4)
        ``q(t) = sum_k coefficients[k] (t - t0)**k``.
    start_rotation, end_rotation : ndarray, shape (3, 3), or None
        The platform's orientation at t0 and t1 (F1 in F0); None for a segment without
        orientation.
    rotation_coefficients : ndarray, shape (6, 3), or None
        ``theta(t) = sum_k rotation_coefficients[k] (t - t0)**k`` with
        ``R(t) = start_rotation @ exp([theta(t)]x)`` (module docstring).
    """

    t0: float
    t1: float
    start: np.ndarray
    end: np.ndarray
    start_velocity: np.ndarray
    end_velocity: np.ndarray
    start_acceleration: np.ndarray
    end_acceleration: np.ndarray
    coefficients: np.ndarray = field(repr=False)
    start_rotation: np.ndarray | None = field(default=None, repr=False)
    end_rotation: np.ndarray | None = field(default=None, repr=False)
    rotation_coefficients: np.ndarray | None = field(default=None, repr=False)

    @classmethod
    def from_boundary(
        cls,
        t0: float,
        t1: float,
        start,
        end,
        *,
        start_velocity=None,
        end_velocity=None,
        start_acceleration=None,
        end_acceleration=None,
        start_rotation=None,
        end_rotation=None,
        start_angular_velocity=None,
        end_angular_velocity=None,
        start_angular_acceleration=None,
        end_angular_acceleration=None,
        rotation_change=None,
    ) -> QuinticSegment:
        """A segment meeting positions, velocities and accelerations at both ends.

        Parameters
        ----------
        t0, t1 : float
            Start and end time (s), ``t1 > t0``.
        start, end : array_like, shape (4,)
            (x, y, z, alpha) (m, rad).
        start_velocity, end_velocity : array_like, shape (4,), optional
            Default zero (m/s, rad/s).
        start_acceleration, end_acceleration : array_like, shape (4,), optional
            Default zero (m/s^2, rad/s^2).
        start_rotation, end_rotation : array_like, shape (3, 3), optional
            The platform's orientation at both ends (both or neither).
        start_angular_velocity, end_angular_velocity : array_like, shape (3,), optional
            omega in F0 (rad/s); default zero.
        start_angular_acceleration, end_angular_acceleration : array_like, shape (3,), optional
            omega_dot in F0 (rad/s^2); default zero.
        rotation_change : array_like, shape (3,), optional
            theta_1, the rotation vector from ``start_rotation`` to ``end_rotation`` in the
            start frame (``exp([theta_1]x) = R_a^T R_b``); default ``log(R_a^T R_b)``, the
            smaller turn. Give it for a turn of more than pi about a fixed axis.
        """
        t0, t1 = float(t0), float(t1)
        if not (np.isfinite(t0) and np.isfinite(t1)):
            raise InputError(f"segment times: expected finite numbers, got t0={t0}, t1={t1}")
        if not t1 > t0:
            raise InputError(f"segment times: expected t1 > t0, got t0={t0}, t1={t1}")
        zero = np.zeros(4)
        s, e = _vec4(start, "start"), _vec4(end, "end")
        v0 = zero if start_velocity is None else _vec4(start_velocity, "start_velocity")
        v1 = zero if end_velocity is None else _vec4(end_velocity, "end_velocity")
        a0 = zero if start_acceleration is None else _vec4(start_acceleration, "start_acceleration")
        a1 = zero if end_acceleration is None else _vec4(end_acceleration, "end_acceleration")
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            coef = quintic_coefficients(s, e, v0, v1, a0, a1, t1 - t0)
        if not np.all(np.isfinite(coef)):
            raise SegmentError(
                f"the segment from t = {t0:.6g} s to {t1:.6g} s is too short for its motion: "
                f"its quintic's coefficients overflow (over {t1 - t0:.3g} s)"
            )
        rot = _rotation_boundary(
            t1 - t0,
            start_rotation,
            end_rotation,
            (start_angular_velocity, end_angular_velocity),
            (start_angular_acceleration, end_angular_acceleration),
            rotation_change,
            (t0, t1),
        )
        for a in (s, e, v0, v1, a0, a1, coef) + tuple(x for x in rot if x is not None):
            a.setflags(write=False)
        return cls(t0, t1, s, e, v0, v1, a0, a1, coef, *rot)

    @property
    def has_orientation(self) -> bool:
        """True when the segment carries the platform's rotation."""
        return self.rotation_coefficients is not None

    @classmethod
    def rest_to_rest(
        cls,
        t0: float,
        t1: float,
        start_position,
        end_position,
        start_alpha=0.0,
        end_alpha=None,
        *,
        start_rotation=None,
        end_rotation=None,
    ) -> QuinticSegment:
        """A rest-to-rest segment (zero velocity and acceleration at both ends).

        Parameters
        ----------
        t0, t1 : float
            (s).
        start_position, end_position : array_like, shape (3,)
            (m).
        start_alpha : float
            (rad).
        end_alpha : float, optional
            (rad). Default: ``start_alpha`` (no rotation).
        start_rotation, end_rotation : array_like, shape (3, 3), optional
            The platform's orientation; ``R(t) = R_a exp(s(t) log(R_a^T R_b))`` with ``s`` the
            quintic time law. ``end_rotation`` defaults to ``start_rotation``.
        """
        p0 = np.asarray(start_position, dtype=float)
        p1 = np.asarray(end_position, dtype=float)
        for name, p in (("start_position", p0), ("end_position", p1)):
            if p.shape != (3,):
                raise ShapeError(f"{name}: expected shape (3,), got {p.shape}")
        a1 = start_alpha if end_alpha is None else end_alpha
        if end_rotation is not None and start_rotation is None:
            raise InputError("start_rotation: expected a rotation with end_rotation, got none")
        if start_rotation is not None and end_rotation is None:
            end_rotation = start_rotation
        return cls.from_boundary(
            t0,
            t1,
            np.append(p0, start_alpha),
            np.append(p1, a1),
            start_rotation=start_rotation,
            end_rotation=end_rotation,
        )

    @property
    def duration(self) -> float:
        """``t1 - t0`` (s)."""
        return self.t1 - self.t0

    @property
    def start_position(self) -> np.ndarray:
        """(x, y, z) at t0, shape (3,) (m)."""
        return self.start[:3]

    @property
    def end_position(self) -> np.ndarray:
        """(x, y, z) at t1, shape (3,) (m)."""
        return self.end[:3]

    @property
    def start_alpha(self) -> float:
        """alpha at t0 (rad)."""
        return float(self.start[3])

    @property
    def end_alpha(self) -> float:
        """alpha at t1 (rad)."""
        return float(self.end[3])

    def evaluate(self, t) -> TrajectorySample:
        """Positions, velocities and accelerations at times within [t0, t1].

        Parameters
        ----------
        t : float or array_like, shape (T,)
            (s).

        Returns
        -------
        TrajectorySample
        """
        return Trajectory((self,)).evaluate(t)


@dataclass(frozen=True)
class TrajectorySample:
    """A trajectory evaluated at times (time axis first).

    Attributes
    ----------
    t : ndarray (T,)
        Time (s).
    position, velocity, acceleration : ndarray (T, 3)
        P in F0 and its derivatives (m, m/s, m/s^2).
    alpha, alpha_rate, alpha_acceleration : ndarray (T,)
        Pulley angle and its derivatives (rad, rad/s, rad/s^2).
    rotation : ndarray (T, 3, 3) or None
        The platform's orientation (F1 in F0); None when the trajectory has none (the
        orientation is the robot's fixed one, R = I).
    angular_velocity, angular_acceleration : ndarray (T, 3) or None
        omega and omega_dot of the platform in F0 (rad/s, rad/s^2), with ``rotation``.

    For a scalar time every array loses its leading axis.
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    alpha: np.ndarray
    alpha_rate: np.ndarray
    alpha_acceleration: np.ndarray
    rotation: np.ndarray | None = None
    angular_velocity: np.ndarray | None = None
    angular_acceleration: np.ndarray | None = None

    @property
    def has_orientation(self) -> bool:
        """True when the sample carries the platform's rotation."""
        return self.rotation is not None

    @property
    def coordinates(self) -> np.ndarray:
        """(x, y, z, alpha), shape (T, 4) (m, rad)."""
        return np.concatenate([self.position, self.alpha[..., None]], axis=-1)

    @property
    def coordinate_rates(self) -> np.ndarray:
        """Time derivative of (x, y, z, alpha), shape (T, 4)."""
        return np.concatenate([self.velocity, self.alpha_rate[..., None]], axis=-1)

    @property
    def coordinate_accelerations(self) -> np.ndarray:
        """Second time derivative of (x, y, z, alpha), shape (T, 4)."""
        return np.concatenate([self.acceleration, self.alpha_acceleration[..., None]], axis=-1)

    def __len__(self) -> int:
        return int(np.size(self.t))


@dataclass(frozen=True)
class Trajectory:
    """A contiguous sequence of quintic segments.

    Parameters
    ----------
    segments : sequence of QuinticSegment
        Each starting when and where the previous one ends (time exactly, position within
        :data:`CONTINUITY_TOLERANCE`). Velocities and accelerations may jump between
        segments (then the later segment's value is used at the junction).
    name : str, optional

    Examples
    --------
    >>> from cablekit.trajectory import QuinticSegment, Trajectory
    >>> seg = QuinticSegment.rest_to_rest(0.0, 2.0, [0, 0, 1.0], [0, 0, 1.4])
    >>> traj = Trajectory([seg])
    >>> round(float(traj.evaluate(1.0).position[2]), 6)
    1.2
    """

    segments: tuple[QuinticSegment, ...]
    name: str = ""
    _breaks: np.ndarray = field(init=False, repr=False, compare=False)
    _coef: np.ndarray = field(init=False, repr=False, compare=False)
    _pp: tuple[PPoly, PPoly, PPoly] = field(init=False, repr=False, compare=False)
    _rot_pp: tuple | None = field(init=False, repr=False, compare=False, default=None)
    _rot_start: np.ndarray | None = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self):
        segs = tuple(self.segments)
        if not segs:
            raise InputError("segments: expected at least one segment, got none")
        for k, s in enumerate(segs):
            if not isinstance(s, QuinticSegment):
                raise InputError(
                    f"segments[{k}]: expected a QuinticSegment, got {type(s).__name__}"
                )
        for k in range(1, len(segs)):
            a, b = segs[k - 1], segs[k]
            if b.t0 != a.t1:
                raise InputError(
                    f"segments[{k}].t0: expected {a.t1} (the end of segment {k - 1}), got {b.t0}"
                )
            jump = np.abs(b.start - a.end).max()
            if jump > CONTINUITY_TOLERANCE:
                raise InputError(
                    f"segments[{k}].start: expected {a.end.tolist()} (the end of segment "
                    f"{k - 1}), got {b.start.tolist()}"
                )
        oriented = [s.has_orientation for s in segs]
        if any(oriented) and not all(oriented):
            k = oriented.index(not oriented[0])
            raise InputError(
                f"segments[{k}]: every segment must carry a rotation, or none; segment 0 "
                f"{'does' if oriented[0] else 'does not'}, segment {k} "
                f"{'does' if oriented[k] else 'does not'}"
            )
        for k in range(1, len(segs) if all(oriented) else 0):
            jump = np.abs(segs[k].start_rotation - segs[k - 1].end_rotation).max()
            if jump > CONTINUITY_TOLERANCE:
                raise InputError(
                    f"segments[{k}].start_rotation: expected the end rotation of segment "
                    f"{k - 1}, differs by {jump:.3g}"
                )
        object.__setattr__(self, "segments", segs)
        breaks = np.array([s.t0 for s in segs] + [segs[-1].t1])
        coef = np.stack([s.coefficients for s in segs])  # (S, 6, 4)
        breaks.setflags(write=False)
        coef.setflags(write=False)
        object.__setattr__(self, "_breaks", breaks)
        object.__setattr__(self, "_coef", coef)
        # PPoly wants the highest power first: c[k, i, j] multiplies (t - t_i)**(5 - k).
        pp = PPoly(np.ascontiguousarray(coef[:, ::-1, :].transpose(1, 0, 2)), breaks)
        object.__setattr__(self, "_pp", (pp, pp.derivative(1), pp.derivative(2)))
        if all(oriented):
            rc = np.stack([s.rotation_coefficients for s in segs])  # (S, 6, 3)
            rpp = PPoly(np.ascontiguousarray(rc[:, ::-1, :].transpose(1, 0, 2)), breaks)
            object.__setattr__(self, "_rot_pp", (rpp, rpp.derivative(1), rpp.derivative(2)))
            starts = np.stack([s.start_rotation for s in segs])
            starts.setflags(write=False)
            object.__setattr__(self, "_rot_start", starts)

    @property
    def has_orientation(self) -> bool:
        """True when the trajectory carries the platform's rotation."""
        return self._rot_pp is not None

    @classmethod
    def from_waypoints(
        cls,
        times,
        coordinates,
        *,
        velocities=None,
        accelerations=None,
        rotations=None,
        angular_velocities=None,
        angular_accelerations=None,
        rotation_changes=None,
        name: str = "",
    ) -> Trajectory:
        """Quintic segments through waypoints.

        Parameters
        ----------
        times : array_like, shape (N,)
            Strictly increasing (s), N >= 2.
        coordinates : array_like, shape (N, 4)
            (x, y, z, alpha) at each waypoint (m, rad).
        velocities, accelerations : array_like, shape (N, 4), optional
            At each waypoint; default zero (the robot stops at every waypoint).
        rotations : array_like, shape (N, 3, 3), optional
            The platform's orientation at each waypoint (interpolated on SO(3), see the
            module docstring).
        angular_velocities, angular_accelerations : array_like, shape (N, 3), optional
            omega, omega_dot in F0 at each waypoint (rad/s, rad/s^2); default zero.
        rotation_changes : array_like, shape (N - 1, 3), optional
            The rotation vector of each segment (see :meth:`QuinticSegment.from_boundary`);
            default the smaller turn between consecutive rotations.
        name : str, optional
        """
        t = np.asarray(times, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ShapeError(f"times: expected shape (N,) with N >= 2, got {t.shape}")
        q = np.asarray(coordinates, dtype=float)
        if q.shape != (t.size, 4):
            raise ShapeError(f"coordinates: expected shape ({t.size}, 4), got {q.shape}")
        arrays = {"times": t, "coordinates": q}
        for nm, a in (("velocities", velocities), ("accelerations", accelerations)):
            if a is not None:
                a = np.asarray(a, dtype=float)
                if a.shape != (t.size, 4):
                    raise ShapeError(f"{nm}: expected shape ({t.size}, 4), got {a.shape}")
            arrays[nm] = a
        for nm, a in arrays.items():
            if a is not None and not np.all(np.isfinite(a)):
                idx = np.argwhere(~np.isfinite(a))[0]
                raise InputError(f"{nm}[{', '.join(map(str, idx))}]: expected a finite number")
        steps = np.diff(t)
        if np.any(steps <= 0):
            k = int(np.argmax(steps <= 0)) + 1
            raise InputError(
                f"times[{k}]: expected times strictly increasing, got {t[k]} after {t[k - 1]}"
            )
        v = np.zeros_like(q) if arrays["velocities"] is None else arrays["velocities"]
        a = np.zeros_like(q) if arrays["accelerations"] is None else arrays["accelerations"]
        rot = _waypoint_rotations(
            t.size, rotations, angular_velocities, angular_accelerations, rotation_changes
        )
        segs = []
        for k in range(t.size - 1):
            extra = {}
            if rot is not None:
                R, w, dw, ch = rot
                extra = dict(
                    start_rotation=R[k],
                    end_rotation=R[k + 1],
                    start_angular_velocity=w[k],
                    end_angular_velocity=w[k + 1],
                    start_angular_acceleration=dw[k],
                    end_angular_acceleration=dw[k + 1],
                    rotation_change=None if ch is None else ch[k],
                )
            try:
                seg = QuinticSegment.from_boundary(
                    t[k],
                    t[k + 1],
                    q[k],
                    q[k + 1],
                    start_velocity=v[k],
                    end_velocity=v[k + 1],
                    start_acceleration=a[k],
                    end_acceleration=a[k + 1],
                    **extra,
                )
            except SegmentError as exc:
                raise SegmentError(exc.reason, k) from None
            segs.append(seg)
        return cls(tuple(segs), name=name)

    @property
    def start_time(self) -> float:
        """(s)."""
        return float(self._breaks[0])

    @property
    def end_time(self) -> float:
        """(s)."""
        return float(self._breaks[-1])

    @property
    def duration(self) -> float:
        """``end_time - start_time`` (s)."""
        return self.end_time - self.start_time

    @property
    def breakpoints(self) -> np.ndarray:
        """Segment boundaries, shape (S + 1,) (s)."""
        return self._breaks

    def then(self, *segments: QuinticSegment) -> Trajectory:
        """This trajectory followed by more segments."""
        return Trajectory(self.segments + tuple(segments), name=self.name)

    def segment_index(self, t) -> np.ndarray:
        """Index of the segment that holds each time (the later one at a junction)."""
        t = np.asarray(t, dtype=float)
        idx = np.searchsorted(self._breaks, t, side="right") - 1
        return np.clip(idx, 0, len(self.segments) - 1)

    def evaluate(self, t) -> TrajectorySample:
        """Positions, velocities and accelerations at times.

        Parameters
        ----------
        t : float or array_like, shape (T,)
            Times within [start_time, end_time] (s).

        Returns
        -------
        TrajectorySample
            Arrays (T, 3) and (T,), or (3,) and () for a scalar time.

        Raises
        ------
        InputError
            A time outside the trajectory, or not finite.
        """
        t = np.asarray(t, dtype=float)
        if t.ndim > 1:
            raise ShapeError(f"t: expected a number or shape (T,), got {t.shape}")
        if not np.all(np.isfinite(t)):
            raise InputError("t: expected finite times, got NaN or infinity")
        lo, hi = self._breaks[0], self._breaks[-1]
        if t.size and (t.min() < lo or t.max() > hi):
            bad = t[(t < lo) | (t > hi)].flat[0]
            raise InputError(f"t: {bad} s is outside the trajectory's time span [{lo}, {hi}] s")
        scalar = t.ndim == 0
        tt = np.atleast_1d(t)
        q, dq, ddq = (f(tt) for f in self._pp)
        rot = self._rotations(tt) if self.has_orientation else (None, None, None)
        if scalar:
            tt, q, dq, ddq = tt[0], q[0], dq[0], ddq[0]
            rot = tuple(None if x is None else x[0] for x in rot)
        return TrajectorySample(
            t=tt,
            position=q[..., :3],
            velocity=dq[..., :3],
            acceleration=ddq[..., :3],
            alpha=q[..., 3],
            alpha_rate=dq[..., 3],
            alpha_acceleration=ddq[..., 3],
            rotation=rot[0],
            angular_velocity=rot[1],
            angular_acceleration=rot[2],
        )

    def _rotations(self, t):
        """R (T, 3, 3), omega and omega_dot (T, 3) in F0 at times ``t`` (T,)."""
        th, thd, thdd = (f(t) for f in self._rot_pp)
        Rs = self._rot_start[self.segment_index(t)] @ rotation_from_vector(th)
        wb = right_jacobian_apply(th, thd)
        dwb = right_jacobian_apply(th, thdd) + right_jacobian_rate_apply(th, thd, thd)
        # omega = R omega_body; omega_dot = R omega_body_dot (the omega x omega term is 0).
        return Rs, np.einsum("tij,tj->ti", Rs, wb), np.einsum("tij,tj->ti", Rs, dwb)

    def sample_count(
        self,
        rate: float = 1000.0,
        *,
        bytes_each: float = SAMPLE_BYTES,
        budget=None,
        name: str = "rate",
    ) -> int:
        """The number of samples at ``rate`` (Hz), checked against the work budget.

        Parameters
        ----------
        rate : float
            Samples per second (Hz), > 0.
        bytes_each : float
            Memory the caller needs per sample (bytes), for the budget.
        budget : Budget, optional
            See :mod:`cablekit.budget`.
        name : str
            The rate's argument name in messages (``drive_rate`` for a simulation).

        Raises
        ------
        InputError
            A rate that is not a positive number, or one that puts no sample inside a
            moving segment (a segment shorter than two periods: its motion would go
            unchecked between two samples).
        BudgetError
            More samples, or more memory, than the budget allows.
        """
        rate = _budget.positive(rate, name, "Hz", what="a positive sampling rate")
        if not math.isfinite(1.0 / rate):
            raise InputError(
                f"{_budget.label(name)}: {rate:.3g} Hz is too small: its period overflows"
            )
        durations = np.diff(self._breaks)
        moving = np.any(self._coef[:, 1:, :] != 0, axis=(1, 2))
        with np.errstate(over="ignore"):  # inf periods per segment: not short
            short = moving & (durations * rate < 2.0 - 1e-9)
        if short.any():
            k = int(np.argmax(short))
            s = self.segments[k]
            raise InputError(
                f"{_budget.label(name)}: {rate:g} Hz puts no sample inside segment {k} "
                f"(t = {s.t0:.6g} .. {s.t1:.6g} s, {s.duration:.3g} s), so its motion would go "
                f"unchecked; give a rate of at least {2.0 / s.duration:.3g} Hz or a "
                "longer segment"
            )
        # The tolerance absorbs round-off in duration * rate (e.g. 70 * 1000.0000000001).
        n = (
            math.floor(self.duration * rate + 1e-6) + 1
            if math.isfinite(self.duration * rate)
            else math.inf
        )
        return _budget.check(
            n,
            what="samples",
            given=f"{_budget.given(**{name: rate})} over {self.duration:.6g} s",
            bytes_each=bytes_each,
            budget=budget,
        )

    def sample_times(self, rate: float = 1000.0, *, budget=None) -> np.ndarray:
        """Uniform sample times ``start_time + k / rate`` up to ``end_time``, shape (T,).

        When the duration is a whole number of periods the last time is exactly
        ``end_time`` (70 s at 1 kHz: 70,001 samples). The count is checked first
        (:meth:`sample_count`).
        """
        n = self.sample_count(rate, budget=budget) - 1
        rate = float(rate)
        t = self.start_time + np.arange(n + 1) / rate
        if abs(t[-1] - self.end_time) <= 1e-6 / rate:
            t[-1] = self.end_time
        return t

    def sample(self, rate: float = 1000.0, *, budget=None) -> TrajectorySample:
        """Evaluate at a control rate (Hz), see :meth:`sample_times`."""
        return self.evaluate(self.sample_times(rate, budget=budget))
