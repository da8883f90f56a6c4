"""Drive the elastic model with a trajectory: drums from motor angles, integration, result.

The drums follow the motor angles the controller computes on the **nominal** robot:

    motor angles = inverse kinematics of the trajectory on the nominal robot (its rotation
                   for a trajectory with orientation, else its home rotation: R = I
                   for a platform whose orientation is locked),
    drum angles  = drum_from_motor @ motor angles            (the actual transmission),
    rho_i(t)     = rho_home,i + delta_i + r_w,i theta_i(t)   (the actual drum radii),

where ``rho_home`` are the actual robot's paid-out lengths at the home pose and ``delta_i``
the initial cable-length offsets (the paper's "initial malpositioning"). Set-up errors enter
here: an actual robot with perturbed exit and anchor points and drum radii, and the offsets.

The run starts at rest at the static equilibrium for the drums' first position (the
trajectory's first pose, not the robot's home), found by :func:`static_equilibrium`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, fields

import numpy as np

from .. import budget as _budget
from ..errors import InputError, ShapeError
from ..kernels.status import Status
from ..kinematics import inverse_kinematics, radius_for_reachability
from ..model.robot import Robot
from ..orientation import held_rotation, robot_rotates
from ..sag import CABLE_MODELS
from ..spatial import rpy_from_rotation
from ..statics import solve_tensions
from ..trajectory import TrajectorySample, joint_space_profile
from ..trajectory.joint_space import NO_EQUILIBRIUM
from .catenary import catenary_set_points, first_failure
from .dynamics import Drive, cable_state, dynamics_model, pose_from_state, rhs, state_from_pose
from .equilibrium import static_equilibrium
from .kernels import integrate_kernel
from .result import SimulationResult
from .stiffness import _catenary, modal_analysis

__all__ = [
    "SimulationOptions",
    "drive_from_trajectory",
    "simulate",
    "run_simulation",
    "default_step",
]

FREE_FALL_LIMIT = 0.2
"""Seconds with every branch slack after which a run is stopped as a free fall."""

STEP_FACTOR = 0.25
"""Default step: ``h = STEP_FACTOR / omega_max`` (RK4 is stable up to about 2.8)."""


@dataclass(frozen=True)
class SimulationOptions:
    """The settings of :func:`simulate` that do not depend on the set-up, as one value.

    :func:`cablekit.simulation.run_tilt_experiment` and
    :func:`cablekit.simulation.monte_carlo` build one from their keywords and pass it to every
    run (and to the worker processes). The fields are those of :func:`simulate`, with the
    same defaults, and are checked on construction.

    Attributes
    ----------
    duration : float or None
        Simulate only the first ``duration`` seconds (s); None: the whole trajectory.
    dt : float or None
        Integration step (s); None: from the highest natural frequency.
    output_rate : float
        Recording rate (Hz).
    drive_rate : float
        Sampling rate of the drum commands (Hz).
    gamma : float
        Constant pulley load (N m).
    pulley_load : {'platform', 'environment'} or None
    engine : {'numba', 'scipy'}
    rtol : float
        Relative tolerance of the ``scipy`` engine.
    budget : Budget or None
        Limits of the work (:mod:`cablekit.budget`); None: from the environment.
    pretension : bool
        Command the free lengths that give the planned tensions (the rigid lengths less
        the stretch, :func:`drive_from_trajectory`); False: the rigid lengths.
    cable_model : {'straight', 'elastic', 'catenary'} or None
        The cables: the straight spring (``straight`` and ``elastic``) or the elastic
        catenary (:mod:`cablekit.simulation.catenary`); None: the robot file's
        (``statics.cable_model``), as for the statics and inverse kinematics.
    """

    duration: float | None = None
    dt: float | None = None
    output_rate: float = 500.0
    drive_rate: float = 1000.0
    gamma: float = 0.0
    pulley_load: str | None = None
    engine: str = "numba"
    rtol: float = 1e-9
    budget: _budget.Budget | None = None
    pretension: bool = True
    cable_model: str | None = None

    def __post_init__(self):
        _check_options(
            self.duration, self.dt, self.output_rate, self.drive_rate, self.gamma,
            self.pulley_load, self.engine, self.rtol,
        )  # fmt: skip
        _budget.as_budget(self.budget)
        if not isinstance(self.pretension, (bool, np.bool_)):
            raise InputError(f"pretension: expected True or False, got {self.pretension!r}")
        if self.cable_model is not None and self.cable_model not in CABLE_MODELS:
            raise InputError(
                f"cable_model: expected one of {list(CABLE_MODELS)} or None, got "
                f"{self.cable_model!r}"
            )

    def as_kwargs(self) -> dict:
        """The fields as keyword arguments of :func:`simulate`."""
        return {f.name: getattr(self, f.name) for f in fields(self)}

    @classmethod
    def resolve(cls, options: SimulationOptions | None, **keywords) -> SimulationOptions:
        """The options of one call: ``options``, or one built from the call's keywords.

        The one place where :func:`simulate`, :func:`~cablekit.simulation.monte_carlo` and
        :func:`~cablekit.simulation.run_tilt_experiment` turn their keywords into options.
        A keyword away from its default together with ``options`` would be ignored, so it
        is refused.
        """
        if options is None:
            return cls(**keywords)
        if not isinstance(options, cls):
            raise InputError(f"options: expected a SimulationOptions, got {type(options).__name__}")
        defaults = cls()
        given = [k for k, v in keywords.items() if v != getattr(defaults, k)]
        if given:
            raise InputError(
                f"options: given together with {', '.join(given)}; set them in the "
                "SimulationOptions instead"
            )
        return options


def _check_options(duration, dt, output_rate, drive_rate, gamma, pulley_load, engine, rtol):
    """Refuse bad settings of :func:`simulate` with the argument's name."""
    if engine not in ("numba", "scipy"):
        raise InputError(f"engine: expected 'numba' or 'scipy', got {engine!r}")
    if pulley_load not in (None, "platform", "environment"):
        raise InputError(
            f"pulley_load: expected 'platform', 'environment' or None, got {pulley_load!r}"
        )
    for name, v in (("output_rate", output_rate), ("drive_rate", drive_rate)):
        if not (isinstance(v, (int, float, np.number)) and np.isfinite(v) and v > 0):
            raise InputError(f"{name}: expected a positive rate (Hz), got {v!r}")
    if dt is not None:
        _budget.positive(dt, "dt", "s", what="a positive step")
    if duration is not None:
        _budget.positive(duration, "duration", "s", what="a positive time")
    if not (isinstance(gamma, (int, float, np.number)) and np.isfinite(gamma)):
        raise InputError(f"gamma: expected a finite pulley load (N m), got {gamma!r}")
    if not (isinstance(rtol, (int, float, np.number)) and 0 < rtol < 1):
        raise InputError(f"rtol: expected a relative tolerance in (0, 1), got {rtol!r}")


DRIVE_SAMPLE_FLOATS = 13 + 2
"""float64 per drive sample besides the 12 per cable (the sample, the drum commands)."""


def _as_sample(trajectory, rate: float, n_cables: int, budget=None):
    """A uniformly sampled trajectory (t, position, velocity, alpha, alpha_rate)."""
    if hasattr(trajectory, "sample_count") and callable(trajectory.sample_count):
        # A Trajectory: count the samples and their memory (the inverse kinematics and the
        # drum commands: about 12 numbers per cable) before sampling.
        trajectory.sample_count(
            rate,
            bytes_each=8 * (DRIVE_SAMPLE_FLOATS + 12 * n_cables),
            budget=budget,
            name="drive_rate",
        )
        return trajectory.sample(rate=rate, budget=budget)
    if hasattr(trajectory, "sample") and callable(trajectory.sample):
        return trajectory.sample(rate=rate)
    for attr in ("t", "position", "velocity", "alpha", "alpha_rate"):
        if not hasattr(trajectory, attr):
            raise InputError(
                f"trajectory: expected a Trajectory or a sample with t, position, velocity, "
                f"alpha, alpha_rate; {type(trajectory).__name__} has no {attr!r}"
            )
    return trajectory


def _sample_rotation(robot: Robot, s, T: int):
    """The sample's rotations (T, 3, 3), checked, or None without orientation."""
    R = getattr(s, "rotation", None)
    if R is None:
        return None

    if not robot_rotates(robot):
        raise InputError(
            f"trajectory: {robot.name} has a fixed orientation (motion {robot.motion!r}), "
            "but the trajectory gives the platform's rotation"
        )
    R = np.asarray(R, dtype=float)
    w = getattr(s, "angular_velocity", None)
    if R.shape != (T, 3, 3) or w is None or np.shape(w) != (T, 3):
        raise ShapeError(
            f"trajectory: expected rotation ({T}, 3, 3) and angular_velocity ({T}, 3), got "
            f"{R.shape} and {np.shape(w)}"
        )
    return R


def drive_from_trajectory(
    nominal: Robot,
    trajectory,
    *,
    actual: Robot | None = None,
    length_offsets=None,
    rate: float = 1000.0,
    budget: _budget.Budget | None = None,
    pretension: bool = False,
    gamma: float = 0.0,
    pulley_load: str | None = None,
    cable_model: str = "straight",
):
    """Drum commands (paid-out lengths of the actual robot) for a trajectory.

    With ``pretension``, the commanded free lengths are the rigid ones less each branch's
    elastic stretch under the planned tensions: ``L_i = l_i / (1 + tau_i / EA_i)``, i.e.
    ``rho_i`` less ``l_i tau_i / (EA_i + tau_i)`` (and its rate), with ``tau`` the
    quasi-static tensions of :func:`cablekit.trajectory.joint_space_profile` on the nominal
    robot (the robot's tension method; gravity, ``gamma`` and the inertial loads). The
    elastic platform then sits where it was commanded, carrying the planned tensions, and
    the branches that hold it down stay taut. Poses without an equilibrium, and negative
    tensions, get no compensation.

    Parameters
    ----------
    nominal : Robot
        The robot the controller believes in (its inverse kinematics give the motor angles).
    trajectory : Trajectory or TrajectorySample
        A :class:`cablekit.trajectory.Trajectory` (sampled at ``rate``) or a sample with
        uniform times and attributes t, position, velocity, alpha, alpha_rate, and for a
        trajectory with orientation (a platform that rotates) rotation (T, 3, 3) and
        angular_velocity (T, 3) in F0.
    actual : Robot, optional
        The robot that is driven (perturbed geometry, drum radii); default ``nominal``.
    length_offsets : array_like, shape (m,), optional
        Initial cable-length offsets (m), added to every paid-out length.
    rate : float
        Sampling rate of the drum commands (Hz).
    budget : Budget, optional
        Limits of the work (:mod:`cablekit.budget`): the samples at ``rate`` and their
        memory are checked before sampling.
    pretension : bool
        Compensate the cables' stretch (above); default: the rigid lengths.
    gamma : float
        Constant pulley load (N m) of the planned tensions.
    pulley_load : {'platform', 'environment'}, optional
        Its form; default the robot's.
    cable_model : {'straight', 'elastic', 'catenary'}
        The model of the compensation: with ``catenary``, the commanded free lengths are
        the catenaries' unstretched lengths at the planned equilibrium
        (:func:`cablekit.simulation.catenary.catenary_set_points`: the static equilibrium
        of :func:`cablekit.cable_statics` with the d'Alembert loads, whose lengths are
        those of :func:`cablekit.sag_inverse_kinematics` at its tensions), their rates by
        central differences; None: the robot's.

    Returns
    -------
    drive : Drive
    sample : the trajectory sample used (nominal poses)
    motor_angles : ndarray (T, k) or None
        None when the robot file gives no drum radius (the drive does not need it).
    """
    actual = nominal if actual is None else actual
    if actual.n_cables != nominal.n_cables or actual.n_motors != nominal.n_motors:
        raise InputError("actual: expected the same cables and motors as the nominal robot")
    s = _as_sample(trajectory, rate, actual.n_cables, budget)
    t = np.asarray(s.t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ShapeError(f"trajectory times: expected shape (T,) with T >= 2, got {t.shape}")
    steps = np.diff(t)
    if np.any(steps <= 0) or np.ptp(steps) > 1e-6 * steps.mean():
        raise InputError("trajectory times: expected uniform, increasing sample times")
    pos = np.asarray(s.position, dtype=float)
    if not nominal.has_loop and np.any(np.asarray(s.alpha, dtype=float) != 0):
        k = int(np.argmax(np.asarray(s.alpha, dtype=float) != 0))
        raise InputError(
            f"trajectory: {nominal.name} has no pulley, so alpha must stay 0; it is "
            f"{float(s.alpha[k]):.6g} rad at t = {float(t[k]):.6g} s"
        )
    R = _sample_rotation(nominal, s, t.size)
    w = None if R is None else np.asarray(s.angular_velocity, dtype=float)
    if R is None and (held := held_rotation(nominal)) is not None:
        # Positions only, for a turning platform whose home is turned: it holds that turn.
        R, w = np.broadcast_to(held, (t.size, 3, 3)).copy(), np.zeros((t.size, 3))
    catenary = pretension and cable_model != "straight" and _catenary(nominal, cable_model)
    if pretension and not catenary and R is None and isinstance(s, TrajectorySample):
        # One compiled joint-space pass gives the lengths, their rates and the planned
        # tensions (for straight branches, the pass and the tension kernel of `cablekit
        # trajectory`: the simulation compiles no kernel of its own for them).
        prof = _planned_profile(nominal, s, gamma=gamma, pulley_load=pulley_load)
        degenerate, branch_lengths = prof.degenerate, prof.branch_lengths
        rho_cmd, rho_dot, motor_angles = prof.cable_lengths, prof.cable_speeds, None
        tau = _clipped(prof.tensions, prof.tension_status)
    else:
        ik = inverse_kinematics(nominal, pos, alpha=s.alpha, rotation=R)
        degenerate, branch_lengths = ik.degenerate, ik.branch_lengths
        rho_cmd, motor_angles = ik.cable_lengths, ik.motor_angles
        rho_dot = _rates(nominal, s, R, w, ik)
        if pretension and not catenary:
            tau = planned_tensions(nominal, s, R, gamma=gamma, pulley_load=pulley_load)
    if np.any(degenerate):
        raise InputError("trajectory: a pose puts an anchor on its exit point")
    if catenary:
        cat = catenary_set_points(nominal, s, R, rho_cmd, gamma=gamma, pulley_load=pulley_load)
        rho_dot = rho_dot + np.gradient(cat - rho_cmd, t, axis=0, edge_order=2)
        rho_cmd = cat
    elif pretension:
        ea = nominal.stiffness
        stretch = branch_lengths * tau / (ea + tau)
        rho_cmd = rho_cmd - stretch
        rho_dot = rho_dot - np.gradient(stretch, t, axis=0, edge_order=2)
    # Without a drum radius in the robot file (every drum the same unknown r_w), the
    # commands are computed with r_w = 1: the paid-out lengths rho = rho_home + r_w theta do
    # not depend on it (relative drum-radius errors need a radius: perturb_robot says so).
    rw_n, rw_a = radius_for_reachability(nominal), radius_for_reachability(actual)
    bod = nominal.branch_of_drum
    drum_rate = rho_dot[:, bod] / rw_n
    if pretension or not nominal.has_drum_radius:
        drum = (rho_cmd[:, bod] - nominal.home_paid_out[bod]) / rw_n
        motors = drum @ nominal.motor_from_drum.T
    else:
        motors = motor_angles  # the rigid lengths: the inverse kinematics' own angles
    motor_rate = drum_rate @ nominal.motor_from_drum.T
    theta = motors @ actual.drum_from_motor.T
    theta_dot = motor_rate @ actual.drum_from_motor.T
    offsets = (
        np.zeros(actual.n_cables)
        if length_offsets is None
        else np.asarray(length_offsets, dtype=float)
    )
    if offsets.shape != (actual.n_cables,):
        raise ShapeError(
            f"length_offsets: expected shape ({actual.n_cables},), got {offsets.shape}"
        )
    rho = actual.home_paid_out + offsets + (theta * rw_a)[:, actual.drum_of_branch]
    rho_rate = (theta_dot * rw_a)[:, actual.drum_of_branch]
    drive = Drive(float(t[0]), float(steps.mean()), rho, rho_rate)
    return drive, s, motors if nominal.has_drum_radius else None


def _rates(robot: Robot, s, R, w, ik):
    """Paid-out rates (T, m): ``rho_dot = J [v; omega; alpha_dot]``, i.e.
    ``u_i . (v + omega x R b_i) + e_i r_p alpha_dot`` (omega = 0 without orientation)."""
    vel = np.asarray(s.velocity, dtype=float)
    if R is not None:
        r = np.einsum("tij,mj->tmi", R, robot.anchors)
        vel = vel[:, None, :] + np.cross(w[:, None, :], r)
        rho_dot = np.einsum("tmi,tmi->tm", ik.unit_vectors, vel)
    else:
        rho_dot = np.einsum("tmi,ti->tm", ik.unit_vectors, vel)
    return (
        rho_dot
        + (robot.loop_sign * robot.pulley_radius) * np.asarray(s.alpha_rate, dtype=float)[:, None]
    )


def _planning_robot(robot: Robot, pulley_load):
    """The robot whose tensions are planned: with stiffness, under ``pulley_load``."""
    robot.require("the pre-tension compensation", "stiffness")
    if pulley_load is not None and pulley_load != robot.pulley_load:
        robot = robot.replace(pulley_load=pulley_load)
    return robot


def _planned_profile(robot: Robot, sample, *, gamma, pulley_load):
    """The joint-space profile (quasi-static tensions) a controller plans along a
    trajectory sample (:func:`planned_tensions`)."""
    robot = _planning_robot(robot, pulley_load)
    return joint_space_profile(robot, sample, gamma=float(gamma) if robot.has_loop else 0.0)


def _clipped(tau, status):
    """Planned tensions: clipped at 0, and 0 at samples without an equilibrium."""
    bad = np.isin(status, NO_EQUILIBRIUM)
    return np.where(bad[:, None], 0.0, np.clip(tau, 0.0, None))


def planned_tensions(robot: Robot, sample, rotation=None, *, gamma=0.0, pulley_load=None):
    """The tensions (T, m) (N) a controller plans along a sample: the quasi-static ones of
    :func:`cablekit.trajectory.joint_space_profile` for a trajectory sample (the static ones,
    gravity and ``gamma``, for a bare sample of poses), clipped at 0, and 0 at poses without
    an equilibrium.

    Parameters
    ----------
    robot : Robot
    sample : TrajectorySample or a sample with t, position, alpha
    rotation : ndarray (T, 3, 3), optional
        The platform's rotations when the sample's own are not given (a held home rotation).
    gamma : float
        Pulley load (N m).
    pulley_load : {'platform', 'environment'}, optional
    """
    if isinstance(sample, TrajectorySample):
        prof = _planned_profile(robot, sample, gamma=gamma, pulley_load=pulley_load)
        return _clipped(prof.tensions, prof.tension_status)
    robot = _planning_robot(robot, pulley_load)
    g = float(gamma) if robot.has_loop else 0.0
    p = np.asarray(sample.position, dtype=float)
    res = solve_tensions(robot, p, rotation=rotation, gamma=g)
    return _clipped(res.tensions, res.status)


RECORD_FLOATS = 16 + 9 + 3 + 1 + 4
"""float64 per recorded sample besides 2 per cable (state, time, rotation, rpy, alpha,
reference; tensions and slack flags)."""


def _check_step(span, dt, output_rate, n_cables, budget, duration) -> None:
    """Refuse a given step longer than the simulated time, or one that does not fit."""
    if dt > span:
        raise InputError(
            f"{_budget.label('dt')}: {dt:g} s is longer than the simulated time "
            f"({span:.6g} s); expected a step that fits in it"
        )
    _check_run(span, dt, output_rate, n_cables, budget, duration)


def _check_run(span, h, output_rate, n_cables, budget, duration) -> None:
    """Refuse a run whose integration steps or recorded samples do not fit the budget."""
    over = f"{span:.6g} s" if duration is None else _budget.given(duration=float(duration))
    given = f"{_budget.given(dt=float(h))} over {over}"
    with np.errstate(over="ignore"):
        steps = span / h
    _budget.check(steps, what="integration steps", given=given, budget=budget)
    record_every = (
        max(1.0, round(1.0 / (output_rate * h))) if np.isfinite(1.0 / (output_rate * h)) else 1.0
    )
    _budget.check(
        steps / record_every + 2,
        what="recorded samples",
        given=given,
        bytes_each=8 * (RECORD_FLOATS + 2 * n_cables),
        budget=budget,
    )


def default_step(highest_angular_frequency: float, stiffening: float = 1.0) -> float:
    """The default RK4 step (s) for a highest natural frequency omega (rad/s).

    ``stiffening`` is how much faster the fastest mode may get along the run (the cables
    shorten: k = EA / L).
    """
    w = max(highest_angular_frequency * stiffening, 1.0)
    return min(STEP_FACTOR / w, 1e-3)


def _stop_message(code: int, t_stop: float, dt: float, f_max: float, stiffening: float) -> str:
    """The message of a run stopped by the kernel's check ``code`` at ``t_stop``."""
    if code == Status.FREE_FALL:
        return (
            f"free fall from t = {t_stop - FREE_FALL_LIMIT:.4g} s: every cable slack for "
            f"more than {FREE_FALL_LIMIT} s (the drums pay out more cable than the pose "
            "needs); the run was stopped"
        )
    return _advice(Status(code).label, t_stop, dt, f_max, stiffening)


def _advice(status: str, t_stop: float, dt: float, f_max: float, stiffening: float) -> str:
    safe = default_step(2 * np.pi * f_max, stiffening)
    return (
        f"integration unstable at t = {t_stop:.4g} s ({status}): the step dt = {dt:.3g} s is too "
        f"large for the stiffest mode ({f_max:.4g} Hz at the start); use dt <= {safe:.3g} s "
        f"(the default), or check the stiffness and damping of the robot file"
    )


def simulate(
    nominal: Robot,
    trajectory,
    *,
    actual: Robot | None = None,
    length_offsets=None,
    duration: float | None = None,
    dt: float | None = None,
    output_rate: float = 500.0,
    drive_rate: float = 1000.0,
    gamma: float = 0.0,
    pulley_load: str | None = None,
    engine: str = "numba",
    rtol: float = 1e-9,
    budget: _budget.Budget | None = None,
    pretension: bool = True,
    cable_model: str | None = None,
    options: SimulationOptions | None = None,
) -> SimulationResult:
    """Simulate the elastic robot along a trajectory.

    Parameters
    ----------
    nominal : Robot
        The robot the motor angles are computed for.
    trajectory : Trajectory or TrajectorySample
        The commanded motion (x, y, z, alpha, and the orientation when it has one), see
        :func:`drive_from_trajectory`.
    actual : Robot, optional
        The robot that is driven (default ``nominal``), e.g. from
        :func:`cablekit.simulation.perturb_robot`.
    length_offsets : array_like, shape (m,), optional
        Initial cable-length offsets (m).
    duration : float, optional
        Simulate only the first ``duration`` seconds of the trajectory (s).
    dt : float, optional
        Integration step (s) of the ``numba`` engine; default from the highest natural
        frequency (:func:`default_step`).
    output_rate : float
        Recording rate (Hz).
    drive_rate : float
        Sampling rate of the drum commands (Hz).
    gamma : float
        Constant pulley load (N m).
    pulley_load : {'platform', 'environment'}, optional
    engine : {'numba', 'scipy'}
        Fixed-step compiled RK4, or SciPy's adaptive DOP853 on the NumPy right-hand side (the
        reference; slow).
    rtol : float
        Relative tolerance of the ``scipy`` engine.
    budget : Budget, optional
        Limits of the work (:mod:`cablekit.budget`): the drive samples, the integration
        steps and the recorded samples with their memory are checked before they are made.
        Default from the environment.
    pretension : bool
        Compensate the cables' stretch: the drums pay out the free lengths that carry the
        planned (quasi-static) tensions, ``L = l / (1 + tau / EA)``, so the platform tracks
        the command and no branch that the plan keeps taut goes slack (see
        :func:`drive_from_trajectory`). False: the rigid lengths (the platform sinks by the
        stretch; on a redundant robot the branches that hold it down may go slack).
    cable_model : {'straight', 'elastic', 'catenary'}, optional
        The cables' model (:class:`SimulationOptions`); default the robot file's. With
        ``catenary`` the pre-tension compensation is the catenary's too.
    options : SimulationOptions, optional
        All the settings above (from ``duration`` to ``cable_model``) as one value; the
        keywords are then left at their defaults (see :meth:`SimulationOptions.resolve`).

    Returns
    -------
    SimulationResult
        With ``status`` ``ok``, a blow-up status and advice, ``free-fall`` or
        ``no-equilibrium``.
    """
    opts = SimulationOptions.resolve(
        options, duration=duration, dt=dt, output_rate=output_rate, drive_rate=drive_rate,
        gamma=gamma, pulley_load=pulley_load, engine=engine, rtol=rtol, budget=budget,
        pretension=pretension, cable_model=cable_model,
    )  # fmt: skip
    return run_simulation(nominal, trajectory, opts, actual=actual, length_offsets=length_offsets)


def run_simulation(
    nominal: Robot,
    trajectory,
    options: SimulationOptions,
    *,
    actual: Robot | None = None,
    length_offsets=None,
) -> SimulationResult:
    """:func:`simulate` with its settings as one :class:`SimulationOptions` (checked on
    construction): the path every simulation takes."""
    if not isinstance(options, SimulationOptions):
        raise InputError(f"options: expected a SimulationOptions, got {options!r}")
    actual = nominal if actual is None else actual
    duration, dt, output_rate = options.duration, options.dt, options.output_rate
    drive_rate, gamma, pulley_load = options.drive_rate, options.gamma, options.pulley_load
    engine, rtol = options.engine, options.rtol
    budget = _budget.as_budget(options.budget)
    span = getattr(trajectory, "duration", None)
    if dt is not None and isinstance(span, float):
        # A Trajectory: the step is checked before the drive is sampled.
        span = span if duration is None else min(span, float(duration))
        _check_step(span, float(dt), output_rate, actual.n_cables, budget, duration)
    cm = "catenary" if _catenary(actual, options.cable_model) else "straight"
    if cm == "catenary":
        _catenary(nominal, options.cable_model)
    model = dynamics_model(actual, gamma=gamma, pulley_load=pulley_load, cable_model=cm)
    drive, sample, _ = drive_from_trajectory(
        nominal,
        trajectory,
        actual=actual,
        length_offsets=length_offsets,
        rate=drive_rate,
        budget=budget,
        pretension=options.pretension,
        gamma=gamma,
        pulley_load=pulley_load,
        cable_model=cm,
    )
    t0 = drive.t0
    t_end = drive.end_time
    if duration is not None:
        t_end = min(t_end, t0 + float(duration))
    if dt is not None:
        # Before the equilibrium and the modes: a step that cannot fit is refused at once.
        _check_step(t_end - t0, float(dt), output_rate, actual.n_cables, budget, duration)
    # Start at rest at the equilibrium for the drums' first position.
    rho0 = drive.rho[0]
    ref_rot = getattr(sample, "rotation", None)
    if ref_rot is None and (held := held_rotation(nominal)) is not None:
        ref_rot = np.broadcast_to(held, (np.size(sample.t), 3, 3))
    eq = static_equilibrium(
        actual,
        rho0,
        initial_position=np.asarray(sample.position[0]),
        initial_rotation=None if ref_rot is None else np.asarray(ref_rot[0]),
        initial_alpha=float(sample.alpha[0]),
        gamma=gamma,
        pulley_load=pulley_load,
        cable_model=cm,
    )
    y0 = state_from_pose(model, eq.position, eq.rotation, eq.alpha)
    modes = modal_analysis(
        actual, eq.position, eq.rotation, eq.alpha, paid_out=rho0, cable_model=cm
    )
    w_max = modes.highest_angular_frequency
    f_max = w_max / (2 * np.pi)
    k_end = int(round((t_end - t0) / drive.dt))
    # k = EA / L: the fastest mode stiffens as the cables shorten along the run
    shortest = np.clip(drive.rho[: k_end + 1].min(axis=0), 1e-6, None)
    stiffening = float(np.sqrt(np.max(rho0 / shortest)))
    h = default_step(w_max, stiffening) if dt is None else float(dt)
    record_every = max(1, int(round(1.0 / (output_rate * h))))
    if dt is None:
        # make the output period a whole number of steps
        h = 1.0 / (output_rate * record_every)
        if h * w_max * stiffening > STEP_FACTOR * 1.0001:
            record_every += 1
            h = 1.0 / (output_rate * record_every)
    _check_run(t_end - t0, h, output_rate, actual.n_cables, budget, duration)
    n_steps = int(np.ceil((t_end - t0) / h - 1e-9))
    status_name = Status.OK.label
    message = ""
    fall = 0.0
    slack_events = np.zeros(actual.n_cables, dtype=np.int64)
    if not eq.success:
        status_name = Status.NO_EQUILIBRIUM.label
        message = (
            f"no static equilibrium found for the first drum position ({eq.status}); the run "
            "starts from the best pose found"
        )
    slack_out = None  # the straight spring's slack flags are its zero tensions
    if engine == "numba" and cm == "catenary":
        # The catenary's own kernels (compiled only here), first with zero steps.
        from .catenary import run_compiled

        run_compiled(model, y0, t0, h, 0, 1, drive, FREE_FALL_LIMIT)
    elif engine == "numba":
        # Compile (or load from Numba's cache) outside the timing: a zero-step call.
        integrate_kernel(
            y0, t0, h, 0, 1, drive.t0, drive.dt, drive.rho, drive.rho_rate,
            *model.kernel_arrays(), FREE_FALL_LIMIT, np.zeros(2), np.zeros((2, 15)),
            np.zeros((2, actual.n_cables)), np.zeros(actual.n_cables, dtype=np.int64),
        )  # fmt: skip
    start = time.perf_counter()
    if engine == "numba" and cm == "catenary":
        code, t_out, y_out, tau_out, slack_out, slack_events, steps, fall, fail = run_compiled(
            model, y0, t0, h, n_steps, record_every, drive, FREE_FALL_LIMIT
        )
        if code != Status.OK:
            status_name = Status(code).label
            message = fail or _stop_message(code, t0 + steps * h, h, f_max, stiffening)
    elif engine == "numba":
        n_out = n_steps // record_every + 2
        out_t = np.zeros(n_out)
        out_y = np.zeros((n_out, 15))
        out_tau = np.zeros((n_out, actual.n_cables))
        code, rec, done, fall = integrate_kernel(
            y0,
            t0,
            h,
            n_steps,
            record_every,
            drive.t0,
            drive.dt,
            drive.rho,
            drive.rho_rate,
            *model.kernel_arrays(),
            FREE_FALL_LIMIT,
            out_t,
            out_y,
            out_tau,
            slack_events,
        )
        t_out, y_out, tau_out = out_t[:rec], out_y[:rec], out_tau[:rec]
        steps = int(done)
        code = int(code)
        if code != Status.OK:
            status_name = Status(code).label
            message = _stop_message(code, t0 + done * h, h, f_max, stiffening)
    else:
        from scipy.integrate import solve_ivp

        t_eval = t0 + np.arange(0, n_steps + 1, record_every) * h
        t_eval = t_eval[t_eval <= t_end + 1e-12]
        sol = solve_ivp(
            lambda t, y: rhs(model, t, y, drive),
            (t0, t_eval[-1]),
            y0,
            method="DOP853",
            t_eval=t_eval,
            rtol=rtol,
            atol=rtol * 1e-3,
            max_step=drive.dt,
        )
        t_out, y_out = sol.t, sol.y.T
        y_out[:, 3:7] /= np.linalg.norm(y_out[:, 3:7], axis=-1, keepdims=True)
        rho_o, rate_o = drive.evaluate(t_out)

        cs_out = cable_state(model, y_out, rho_o, rate_o)
        tau_out = cs_out.tensions
        failed = ""
        if cm == "catenary":
            slack_out = cs_out.slack
            failed, k = first_failure(model, t_out, y_out, rho_o)
            if failed:
                t_out, y_out, tau_out, slack_out = t_out[:k], y_out[:k], tau_out[:k], slack_out[:k]
        steps = int(sol.nfev)
        h = float("nan")
        if not sol.success:
            status_name, message = Status.NON_FINITE.label, f"solve_ivp failed: {sol.message}"
        elif failed:
            status_name, message = failed
        sl = tau_out <= 0 if slack_out is None else slack_out
        slack_events = np.sum(sl[1:] & ~sl[:-1], axis=0)
    wall = time.perf_counter() - start
    p, R, alpha = pose_from_state(model, y_out)
    ref = sample.position
    t_s = np.asarray(sample.t, dtype=float)
    ref_pos = np.stack([np.interp(t_out, t_s, ref[:, k]) for k in range(3)], axis=-1)
    ref_alpha = np.interp(t_out, t_s, np.asarray(sample.alpha, dtype=float))
    ref_R = None
    if ref_rot is not None:
        # The commanded orientation at the recorded times (nearest drive sample: the drive
        # rate is at least the output rate).
        k = np.clip(np.searchsorted(t_s, t_out - 0.5 * drive.dt), 0, t_s.size - 1)
        ref_R = np.asarray(ref_rot, dtype=float)[k]
    if status_name == Status.OK.label:
        message = f"simulated {t_out[-1] - t0:.4g} s in {wall:.3g} s"
        if cm == "catenary":
            message += " on catenary cables"
        if eq.slack.any():
            names = [actual.cable_names[i] for i in np.flatnonzero(eq.slack)]
            message += f"; slack at the start: {names}"
    return SimulationResult(
        robot_name=actual.name,
        cable_names=tuple(actual.cable_names),
        t=t_out,
        states=y_out,
        position=p,
        rotation=R,
        rpy=rpy_from_rotation(R),
        alpha=alpha,
        tensions=tau_out,
        slack=tau_out <= 0.0 if slack_out is None else slack_out,
        reference_position=ref_pos,
        reference_alpha=ref_alpha,
        status=status_name,
        message=message,
        slack_events=np.asarray(slack_events),
        free_fall_time=float(fall),
        dt=float(h),
        steps=steps,
        wall_s=wall,
        highest_frequency_hz=float(f_max),
        engine=engine,
        initial_equilibrium=eq,
        reference_rotation=ref_R,
        has_pulley=actual.has_loop,
    )
