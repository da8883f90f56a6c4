"""Calibration from the robot's own logs: read logs, identify the geometric errors
(exit points, anchors, drum radii, encoder offsets, IMU mounting) with their uncertainty,
by the rigid model (measured positions) or through the elastic static equilibrium (the IMU,
with or without positions),
write the corrected robot file, and plan the poses that reveal the errors.

See ``docs/calibration.md``.
"""

from __future__ import annotations

from .identify import CalibrationResult, identify
from .logs import RobotLog, log_columns, read_log
from .model import Noise
from .parameters import parameter_names, select
from .plan import CalibrationPlan, plan_poses
from .tilt import tilt_prediction
from .twin import SETUP_ERRORS, TwinState, twin_log, twin_reference_log, twin_states
from .write import (
    calibrated_robot_spec,
    calibrated_robot_yaml,
    write_calibrated_robot,
    write_log,
    write_report,
)

__all__ = [
    "CalibrationPlan",
    "CalibrationResult",
    "Noise",
    "RobotLog",
    "SETUP_ERRORS",
    "TwinState",
    "calibrated_robot_spec",
    "calibrated_robot_yaml",
    "identify",
    "log_columns",
    "parameter_names",
    "plan_poses",
    "read_log",
    "select",
    "tilt_prediction",
    "twin_log",
    "twin_reference_log",
    "twin_states",
    "write_calibrated_robot",
    "write_log",
    "write_report",
]
