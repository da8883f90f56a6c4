"""Motion: quintic trajectories, the paper's reference trajectory, joint-space profiles,
limit checks, export for a controller, and reconstruction from measured motor angles.

Submodules: :mod:`.polynomial` (segments, piecewise trajectories), :mod:`.reference`
(design section 9), :mod:`.waypoints` (CSV/YAML waypoint files), :mod:`.joint_space`
(cables, drums, motors, tensions, limits along a trajectory), :mod:`.export` (CSV, .mat,
JSON), :mod:`.plot` (matplotlib figures) and :mod:`.reconstruct` (batched forward
kinematics of a motor-angle log).
"""

from __future__ import annotations

from .joint_space import JointSpaceProfile, joint_space_profile
from .polynomial import COORDINATES, QuinticSegment, Trajectory, TrajectorySample
from .reconstruct import Reconstruction, read_motor_log, reconstruct_trajectory
from .reference import REFERENCE_POINTS, reference_trajectory
from .waypoints import load_waypoints

__all__ = [
    "COORDINATES",
    "JointSpaceProfile",
    "QuinticSegment",
    "REFERENCE_POINTS",
    "Reconstruction",
    "Trajectory",
    "TrajectorySample",
    "joint_space_profile",
    "load_waypoints",
    "read_motor_log",
    "reconstruct_trajectory",
    "reference_trajectory",
]
