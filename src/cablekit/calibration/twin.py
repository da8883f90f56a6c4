"""Calibration logs of the digital twin: a robot with seeded set-up errors, measured by noisy
sensors, for validating the identification against known errors.

Two generators:

- ``kinematic``: the platform is put at each pose and the motors read the paid-out lengths
  of the actual geometry (exact for a robot with one drum per motor);
- ``equilibrium``: the motors are driven to the nominal inverse kinematics of each pose and
  the platform settles in the elastic static equilibrium of the actual robot
  (:func:`cablekit.simulation.equilibrium.static_equilibrium`), with its tilt and tensions:
  the case of a robot whose drums outnumber its motors (the CDSMG's parallelograms).

The commanded motor angles are those of the nominal robot's rigid inverse kinematics
(:func:`cablekit.kinematics.inverse_kinematics`): no compensation of the cables' stretch.
:func:`twin_states` gives the actual poses without sensor noise (the "measured" truth of a
validation); :func:`twin_reference_log` logs the paper's reference trajectory
(:func:`cablekit.trajectory.reference_trajectory`) with the same seeded errors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..kinematics import branch_lengths, inverse_kinematics, paid_out_lengths
from ..model.robot import Robot
from ..simulation.equilibrium import static_equilibrium
from ..simulation.errors_model import ErrorModel
from ..spatial import rotation_from_rpy
from ..trajectory import reference_trajectory
from .logs import RobotLog
from .model import Noise, exp_so3

__all__ = ["SETUP_ERRORS", "TwinState", "twin_log", "twin_reference_log", "twin_states"]

SETUP_ERRORS = ErrorModel(
    exit_sigma=2e-3, anchor_sigma=1e-3, drum_radius_sigma=2e-3, length_sigma=3e-3
)
"""The set-up errors of the validation: 2 mm exits, 1 mm anchors, 0.2 % drum radii, 3 mm
initial lengths."""


@dataclass(frozen=True)
class TwinState:
    """The actual robot of a twin and its poses, without sensor noise.

    Attributes
    ----------
    robot : Robot
        The actual robot (moved exit points and anchors, scaled drum radii).
    truth : ndarray (n,)
        The injected errors, in the order of
        :func:`cablekit.calibration.parameters.parameter_names`.
    motor_angles : ndarray (N, k)
        The motors' angles (rad, from the home pose).
    position : ndarray (N, 3)
        P (m).
    rotation : ndarray (N, 3, 3)
        The platform's orientation.
    imu_rotation : ndarray (N, 3, 3)
        What a noiseless IMU with the drawn mounting reads.
    tensions : ndarray (N, m) or None
        At the equilibrium (N); None for the kinematic method.
    """

    robot: Robot
    truth: np.ndarray
    motor_angles: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    imu_rotation: np.ndarray
    tensions: np.ndarray | None

    @property
    def tilt_deg(self) -> np.ndarray:
        """The platform's tilt (angle of its z axis from the vertical), (N,) (deg)."""
        return np.rad2deg(np.arccos(np.clip(self.rotation[:, 2, 2], -1.0, 1.0)))


def _states(robot, P, rpy, al, errors, imu_mount_sigma, rng, method) -> TwinState:
    if method == "auto":
        method = "equilibrium" if robot.n_motors < robot.n_drums else "kinematic"
    if method not in ("kinematic", "equilibrium"):
        raise InputError(f"method: expected auto, kinematic or equilibrium, got {method!r}")
    N = P.shape[0]
    sample = errors.sample(robot, rng)
    true = sample.apply(robot)
    phi = rng.standard_normal(3) * imu_mount_sigma
    dl = sample.length_offsets
    truth = np.concatenate(
        [
            sample.exit_offsets.ravel(),
            sample.anchor_offsets.ravel(),
            robot.drum_radius * sample.drum_radius_scale,
            dl,
            phi,
        ]
    )
    tensions = None
    if method == "kinematic":
        R = np.broadcast_to(np.eye(3), (N, 3, 3)) if rpy is None else rotation_from_rpy(rpy)
        rho = paid_out_lengths(true, branch_lengths(true, P, R), al)
        drum = (rho - true.home_paid_out - dl)[:, true.branch_of_drum] / true.drum_radius
        motors = drum @ true.motor_from_drum.T
        pos = P
    else:
        if rpy is not None:
            raise InputError("rpy: the equilibrium method sets the orientation itself")
        motors = inverse_kinematics(robot, P, alpha=al).motor_angles
        drum = motors @ true.drum_from_motor.T
        rho = true.home_paid_out + dl + (drum * true.drum_radius)[:, true.drum_of_branch]
        pos, R, tensions = np.empty((N, 3)), np.empty((N, 3, 3)), np.empty((N, robot.n_cables))
        for k in range(N):
            eq = static_equilibrium(true, rho[k], initial_position=P[k], initial_alpha=al[k])
            if not eq.success or eq.slack.any():
                raise InputError(
                    f"positions[{k}]: the actual robot has no taut equilibrium there "
                    f"({eq.status}); choose poses inside the wrench-feasible workspace"
                )
            pos[k], R[k], tensions[k] = eq.position, eq.rotation, eq.tensions
    R = np.asarray(R)
    return TwinState(true, truth, motors, pos, R, R @ exp_so3(phi).T, tensions)


def _checked(positions, alpha):
    P = np.asarray(positions, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3:
        raise InputError(f"positions: expected shape (N, 3), got {P.shape}")
    al = np.zeros(P.shape[0]) if alpha is None else np.asarray(alpha, dtype=float)
    if al.shape != (P.shape[0],):
        raise InputError(f"alpha: expected shape ({P.shape[0]},), got {al.shape}")
    return P, al


def twin_states(
    robot: Robot,
    positions,
    *,
    rpy=None,
    alpha=None,
    errors: ErrorModel = SETUP_ERRORS,
    imu_mount_sigma: float = np.deg2rad(0.5),
    seed: int = 0,
    method: str = "auto",
) -> TwinState:
    """The actual robot of seed ``seed`` at ``positions``, without sensor noise.

    The errors (and the IMU mounting) are those :func:`twin_log` draws from the same seed.

    Parameters
    ----------
    robot : Robot
        The nominal robot.
    positions : array_like, shape (N, 3)
        Poses of P (m): the platform's (kinematic) or the commanded (equilibrium).
    rpy : array_like, shape (N, 3), optional
        Platform orientations (kinematic method only; rad).
    alpha : array_like, shape (N,), optional
        Pulley angles (rad).
    errors : ErrorModel
        Set-up errors drawn from ``seed``.
    imu_mount_sigma : float
        Standard deviation of each component of the IMU mounting rotation (rad).
    seed : int
    method : {'auto', 'kinematic', 'equilibrium'}
        ``auto``: equilibrium when the robot has fewer motors than drums.

    Returns
    -------
    TwinState
    """
    P, al = _checked(positions, alpha)
    rng = np.random.default_rng(seed)
    return _states(robot, P, rpy, al, errors, imu_mount_sigma, rng, method)


def twin_log(
    robot: Robot,
    positions,
    *,
    rpy=None,
    alpha=None,
    errors: ErrorModel = SETUP_ERRORS,
    imu_mount_sigma: float = np.deg2rad(0.5),
    noise: Noise | None = None,
    seed: int = 0,
    method: str = "auto",
    dt: float = 1.0,
) -> tuple[RobotLog, np.ndarray]:
    """A seeded log of the actual robot and the injected errors.

    Parameters
    ----------
    robot : Robot
        The nominal robot.
    positions : array_like, shape (N, 3)
        Poses of P (m): the platform's (kinematic) or the commanded (equilibrium).
    rpy : array_like, shape (N, 3), optional
        Platform orientations (kinematic method only; rad).
    alpha : array_like, shape (N,), optional
        Pulley angles (rad).
    errors : ErrorModel
        Set-up errors drawn from ``seed``.
    imu_mount_sigma : float
        Standard deviation of each component of the IMU mounting rotation (rad).
    noise : Noise, optional
        Sensor noise added to the log (default :class:`Noise`).
    seed : int
    method : {'auto', 'kinematic', 'equilibrium'}
        ``auto``: equilibrium when the robot has fewer motors than drums.
    dt : float
        Time between samples (s).

    Returns
    -------
    log : RobotLog
    truth : ndarray (n,)
        The injected errors in the order of
        :func:`cablekit.calibration.parameters.parameter_names`.
    """
    noise = Noise() if noise is None else noise
    rng = np.random.default_rng(seed)
    P, al = _checked(positions, alpha)
    st = _states(robot, P, rpy, al, errors, imu_mount_sigma, rng, method)
    N = P.shape[0]
    tensions = st.tensions
    if tensions is not None:
        tensions = tensions + rng.standard_normal(tensions.shape) * noise.tension
    imu = st.imu_rotation @ np.stack([exp_so3(w) for w in rng.standard_normal((N, 3)) * noise.imu])
    motors = st.motor_angles
    return (
        RobotLog(
            t=dt * np.arange(N),
            motor_angles=motors + rng.standard_normal(motors.shape) * noise.encoder,
            imu_rotation=imu,
            position=st.position + rng.standard_normal((N, 3)) * noise.position,
            tensions=tensions,
            source="twin",
        ),
        st.truth,
    )


def twin_reference_log(
    robot: Robot,
    *,
    samples: int = 141,
    errors: ErrorModel = SETUP_ERRORS,
    imu_mount_sigma: float = np.deg2rad(0.5),
    seed: int = 0,
) -> tuple[RobotLog, TwinState]:
    """A noiseless log of the paper's reference trajectory on the twin of seed ``seed``.

    The trajectory (design section 9, 70 s) is sampled at ``samples`` equally spaced times;
    at each, the motors take the nominal inverse kinematics and the platform its elastic
    static equilibrium (the trajectory is slow: its dynamic part tilts the platform by
    about 0.001 deg). The log has the motor angles and the IMU (no positions), without
    noise: what the calibrated model's prediction is compared with.

    Parameters
    ----------
    robot : Robot
        The nominal robot.
    samples : int
        Number of samples (>= 2).
    errors, imu_mount_sigma, seed
        As for :func:`twin_log`.

    Returns
    -------
    log : RobotLog
    state : TwinState
    """
    if int(samples) < 2:
        raise InputError(f"samples: expected at least 2, got {samples!r}")
    traj = reference_trajectory()
    t = np.linspace(traj.start_time, traj.end_time, int(samples))
    ev = traj.evaluate(t)
    st = twin_states(
        robot,
        ev.position,
        alpha=ev.alpha,
        errors=errors,
        imu_mount_sigma=imu_mount_sigma,
        seed=seed,
        method="equilibrium",
    )
    log = RobotLog(
        t=t, motor_angles=st.motor_angles, imu_rotation=st.imu_rotation, source="reference"
    )
    return log, st
