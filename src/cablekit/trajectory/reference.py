"""The reference trajectory of the paper's experiments (Sec. 5.3; design section 9).

Seven rest-to-rest quintic segments of 10 s, 0-70 s, through

- P0 = (0, 0, 1.0), P1 = (0, 0, 1.4), P2 = (0.4, 0.4, 1.4), P3 = (-0.4, 0.4, 1.4) (m):

1. P0 -> P1;  2. P1 -> P2;  3. P2 -> P1;  4. P1 -> P3;  5. P3 -> P1;
6. at P1, alpha 0 -> +2 pi (anticlockwise);
7. P1 -> P2 while alpha +2 pi -> 0 (clockwise). The paper says "from P2 to P1", but
   after segment 6 the platform is at P1 (design erratum 9).

The built-in robots' home pose is (0, 0, 1.2), alpha = 0; motor angles are measured from it,
so they are not zero at the trajectory's start P0.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from .polynomial import QuinticSegment, Trajectory

__all__ = [
    "REFERENCE_POINTS",
    "REFERENCE_SEGMENTS",
    "check_reference_robot",
    "reference_trajectory",
]

REFERENCE_POINTS = {
    "P0": (0.0, 0.0, 1.0),
    "P1": (0.0, 0.0, 1.4),
    "P2": (0.4, 0.4, 1.4),
    "P3": (-0.4, 0.4, 1.4),
}
"""The via points of the reference trajectory (m), in F0."""

REFERENCE_SEGMENTS = (
    ("P0", "P1", 0.0, 0.0),
    ("P1", "P2", 0.0, 0.0),
    ("P2", "P1", 0.0, 0.0),
    ("P1", "P3", 0.0, 0.0),
    ("P3", "P1", 0.0, 0.0),
    ("P1", "P1", 0.0, 2.0 * np.pi),
    ("P1", "P2", 2.0 * np.pi, 0.0),
)
"""(start point, end point, start alpha, end alpha) of each segment (rad)."""


def reference_trajectory(segment_duration: float = 10.0, start_time: float = 0.0) -> Trajectory:
    """The seven-segment test trajectory of design section 9.

    Parameters
    ----------
    segment_duration : float
        Duration of each segment (s); the paper's is 10 s (70 s in all).
    start_time : float
        Time of P0 (s).

    Returns
    -------
    Trajectory

    Examples
    --------
    >>> from cablekit.trajectory import reference_trajectory
    >>> traj = reference_trajectory()
    >>> traj.duration, len(traj.segments), len(traj.sample(rate=1000.0))
    (70.0, 7, 70001)
    """
    h = float(segment_duration)
    if not np.isfinite(h) or h <= 0:
        raise InputError(f"segment_duration: expected a positive time (s), got {segment_duration}")
    t0 = float(start_time)
    if not np.isfinite(t0):
        raise InputError(f"start_time: expected a finite time (s), got {start_time}")
    segs = []
    for k, (a, b, al0, al1) in enumerate(REFERENCE_SEGMENTS):
        segs.append(
            QuinticSegment.rest_to_rest(
                t0 + k * h,
                t0 + (k + 1) * h,
                REFERENCE_POINTS[a],
                REFERENCE_POINTS[b],
                al0,
                al1,
            )
        )
    return Trajectory(tuple(segs), name="reference")


def check_reference_robot(robot, option: str = "--reference") -> None:
    """Refuse a robot the reference trajectory is not for, with the reason.

    The trajectory turns the CDSMG's embedded pulley (segments 6 and 7, alpha 0 -> 2 pi)
    and moves P through points of the CDSMG's frame: it needs a robot with a pulley whose
    platform moves in space. ``cablekit trajectory``, ``simulate`` and ``view`` accept the
    same robots through this one check.

    Parameters
    ----------
    robot : Robot
    option : str
        The option named in the error.

    Raises
    ------
    InputError
    """
    if not robot.has_loop:
        raise InputError(
            f"{option}: the paper's reference trajectory turns the CDSMG's embedded pulley "
            f"(alpha 0 -> 2 pi); {robot.name} has no pulley: give a waypoint file instead"
        )
    if robot.is_planar:
        raise InputError(
            f"{option}: the paper's reference trajectory moves in space; {robot.name} is "
            f"planar ({robot.plane} plane): give a waypoint file instead"
        )
