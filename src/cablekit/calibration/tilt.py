"""The platform tilt predicted by the elastic static equilibrium, before and after
calibration, against the tilt the IMU measured.

For each sample of a log, the paid-out lengths follow from the motor angles through the
transmission of the nominal robot, or of the calibrated one with its encoder offsets; the
platform's equilibrium on its elastic cables
(:func:`cablekit.simulation.equilibrium.static_equilibrium`) gives its tilt (the angle of its
z axis from the vertical). The measured tilt is the IMU's, with the identified mounting.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..model.robot import Robot
from ..simulation.equilibrium import static_equilibrium
from .identify import CalibrationResult
from .logs import RobotLog

__all__ = ["tilt_prediction"]


def _tilt_deg(R) -> np.ndarray:
    return np.rad2deg(np.arccos(np.clip(np.asarray(R)[..., 2, 2], -1.0, 1.0)))


def tilt_prediction(base: Robot, result: CalibrationResult, log: RobotLog) -> dict:
    """Measured and predicted tilt along ``log`` (degrees).

    Parameters
    ----------
    base : Robot
        The nominal robot.
    result : CalibrationResult
        Its calibration.
    log : RobotLog
        With the IMU orientation; positions, when logged, start each equilibrium search.

    Returns
    -------
    dict
        ``measured``, ``nominal``, ``calibrated``: arrays (T,) (deg); ``max_error_nominal``,
        ``max_error_calibrated``, ``rms_error_nominal``, ``rms_error_calibrated`` (deg);
        ``converged`` (bool, every equilibrium found).

    Raises
    ------
    InputError
        A log without the IMU.
    """

    if log.imu_rotation is None:
        raise InputError(f"{log.source}: the tilt check needs the IMU orientation")
    names = result.names
    dl = np.array(
        [result.estimate[names.index(f"initial_length[{i}]")] for i in range(base.n_cables)]
    )
    cal = result.robot
    drum = log.motor_angles @ base.drum_from_motor.T
    start = (
        log.position
        if log.position is not None
        else np.broadcast_to(base.home_position, (log.n_samples, 3))
    )
    measured = _tilt_deg(log.imu_rotation @ result.imu_mount)
    out = {"nominal": [], "calibrated": []}
    ok = True
    for k in range(log.n_samples):
        for key, robot, offset in (("nominal", base, 0.0), ("calibrated", cal, dl)):
            rho = robot.home_paid_out + offset + (drum[k] * robot.drum_radius)[robot.drum_of_branch]
            eq = static_equilibrium(robot, rho, initial_position=start[k])
            ok &= bool(eq.success)
            out[key].append(np.rad2deg(eq.tilt))
    nom, calib = np.asarray(out["nominal"]), np.asarray(out["calibrated"])
    e0, e1 = nom - measured, calib - measured
    return {
        "measured": measured,
        "nominal": nom,
        "calibrated": calib,
        "max_error_nominal": float(np.abs(e0).max()),
        "max_error_calibrated": float(np.abs(e1).max()),
        "rms_error_nominal": float(np.sqrt(np.mean(e0**2))),
        "rms_error_calibrated": float(np.sqrt(np.mean(e1**2))),
        "converged": ok,
    }
