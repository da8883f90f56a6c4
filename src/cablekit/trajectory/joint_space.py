"""Joint space along a trajectory: cables, drums, motors, tensions, torques and limits.

For a platform whose orientation is held at R = I (the CDSMG's parallelograms), the twist
is ``t = [p_dot; 0; alpha_dot]`` and (design section 5)

- ``rho_dot = J t`` with ``J_i = [u_i, b_i x u_i, e_i r_p]``: ``rho_dot_i = u_i . p_dot +
  e_i r_p alpha_dot``;
- ``rho_ddot = J t_dot + J_dot t`` with ``J_dot t`` = ``(|p_dot|^2 - (u_i . p_dot)^2) / l_i``
  (the exact second derivative of ``l_i = |p + b_i - a_i|``; ``u_i`` turns as the
  platform moves);
- drum rates ``theta_dot = rho_dot / r_w`` (drum order), motor rates through
  ``robot.motor_from_drum`` (the encoder reading of each motor).

Tensions solve ``W tau + w_e = 0`` on the rows of the robot's static model. With
``dynamics='quasi-static'`` the d'Alembert loads of the accelerating platform and pulley are
added to the external wrench (sign convention: a load is a force *on* the body, so the
inertial load opposes the acceleration):

- force rows: ``- m a`` (a = p_ddot; the orientation is locked, so there is no rotational
  term of the platform itself);
- moment rows (about P, F0): ``- m c x a`` (c the centre of mass) and ``- I_p alpha_ddot``
  about the pulley axis, because the pulley rides on the platform and the whole assembly's
  angular momentum changes by ``I_p alpha_ddot``;
- pulley row: ``- I_p alpha_ddot - f alpha_dot`` (f the bearing's viscous friction, an
  internal moment between pulley and platform, so it is on the pulley row only).

With ``dynamics='static'`` only gravity and the given pulley moment ``gamma`` act.

Platforms that rotate (motion ``spatial`` or ``planar``, a trajectory with orientation):
the twist is ``t = [p_dot; omega; alpha_dot]`` with ``omega`` the angular velocity in F0.
With ``r_i = R b_i`` and the anchor's velocity ``w_i = p_dot + omega x r_i``:

- ``rho_dot_i = u_i . w_i + e_i r_p alpha_dot`` (``= J_i t``);
- ``rho_ddot_i = u_i . (p_ddot + omega_dot x r_i + omega x (omega x r_i))
  + (|w_i|^2 - (u_i . w_i)^2) / l_i + e_i r_p alpha_ddot`` (the exact second derivative);
- d'Alembert loads with ``r_c = R c`` and ``a_c = p_ddot + omega_dot x r_c +
  omega x (omega x r_c)`` the acceleration of the centre of mass: force ``- m a_c``; moment
  about P ``- r_c x m a_c - (I_w omega_dot + omega x I_w omega)`` with ``I_w = R I R^T`` the
  platform's inertia about its centre of mass in F0; a pulley of axis ``n = R n_1`` adds
  ``- d/dt [I_p (n . omega + alpha_dot) n]`` to the moment and
  ``- I_p (n . omega_dot + alpha_ddot) - f alpha_dot`` to its row.

These run through the core functions (:func:`cablekit.inverse_kinematics` with the
rotations, :func:`cablekit.solve_tensions` with the d'Alembert wrench), both compiled.

Over swivel pulleys at the exits (docs/cable-models.md) the lengths are the routed
``r beta + L_f`` and ``u_i`` is the unit free segment ``t_i`` (the gradient of the length in
the anchor point), so ``rho_dot_i = t_i . w_i`` as above. The second derivative takes the
Hessian of the routed length: ``H = p p^T / L_f + (t . e / h) n n^T``, with ``n`` the normal
of the wheel's plane, ``p`` the unit in that plane perpendicular to ``t``, ``e`` the swivel
direction and ``h`` the anchor's distance from the swivel axis (the free segment turns about
its tangent point in the plane, and with the plane about the axis out of it), so
``rho_ddot_i = t_i . a_i + (|w_i|^2 - (n . w_i)^2 - (t_i . w_i)^2) / L_f
+ (t_i . e_i / h_i) (n . w_i)^2 + e_i r_p alpha_ddot`` (``a_i`` the anchor's acceleration).
For a straight branch (``r = 0``) this is the formula above. These profiles run through
the core functions (compiled inverse kinematics and tensions) for either orientation.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import InputError, ShapeError
from ..kernels.reference import coordinate_extent
from ..kernels.solve import METHODS
from ..kernels.status import codes, labels
from ..kinematics import radius_for_reachability
from ..model.robot import Robot
from ..orientation import held_rotation, robot_rotates
from ..statics import TENSION_METHODS, external_wrench, solve_tensions
from ..transmission import refuse_motor_limits, torque_matrix
from ._kernels import joint_space_kernel
from .joint_rates import _profile_numpy, _profile_rotating, _profile_routed, _without_motors
from .polynomial import Trajectory, TrajectorySample
from .profile import NO_EQUILIBRIUM as NO_EQUILIBRIUM
from .profile import JointSpaceProfile, check_limits

__all__ = ["DYNAMICS", "JointSpaceProfile", "joint_space_profile", "inertial_wrench"]

DYNAMICS = ("quasi-static", "static")
BACKENDS = ("numba", "numpy")


def profile_bytes(robot: Robot) -> int:
    """Memory of one sample of a :class:`JointSpaceProfile` (the sample, the branch, drum
    and motor profiles, tensions, torques, the external wrench; bytes).

    Parameters
    ----------
    robot : Robot
        Its numbers of cables and motors and its motion.

    Returns
    -------
    int
    """
    m, k, n = robot.n_cables, robot.n_motors, 6
    # A rotating platform: the rotation and its rates, and the (T, m, 3) anchor motions.
    rotating = 15 + 9 * m if robot.motion in ("spatial", "planar") else 0
    return 8 * (13 + 6 * m + 4 * k + 2 * n + 4 + rotating)


def _as_sample(trajectory, rate, times, budget=None) -> TrajectorySample:
    if isinstance(trajectory, TrajectorySample):
        if times is not None:
            raise InputError("times: give times only with a Trajectory, not with a sample")
        s = trajectory
        T = np.size(s.t)
        if np.ndim(s.t) != 1:
            raise ShapeError(f"sample.t: expected shape (T,), got {np.shape(s.t)}")
        for name in ("position", "velocity", "acceleration"):
            if np.shape(getattr(s, name)) != (T, 3):
                raise ShapeError(
                    f"sample.{name}: expected shape ({T}, 3), got {np.shape(getattr(s, name))}"
                )
        for name in ("t", "alpha", "alpha_rate", "alpha_acceleration"):
            if np.shape(getattr(s, name)) != (T,):
                raise ShapeError(
                    f"sample.{name}: expected shape ({T},), got {np.shape(getattr(s, name))}"
                )
        for name in ("t", "position", "velocity", "acceleration", "alpha", "alpha_rate"):
            if not np.all(np.isfinite(getattr(s, name))):
                raise InputError(f"sample.{name}: expected finite numbers, got NaN or infinity")
        if not np.all(np.isfinite(s.alpha_acceleration)):
            raise InputError("sample.alpha_acceleration: expected finite numbers")
        return s
    if isinstance(trajectory, Trajectory):
        if times is not None:
            return trajectory.evaluate(times)
        return trajectory.sample(rate, budget=budget)
    raise InputError(
        f"trajectory: expected a Trajectory or a TrajectorySample, got {type(trajectory).__name__}"
    )


def inertial_wrench(robot: Robot, sample: TrajectorySample) -> np.ndarray:
    """d'Alembert loads of the platform and the pulley on the full 7-wrench, shape (T, 7).

    ``[-m a; -m c x a - I_p alpha_ddot axis; -I_p alpha_ddot - f alpha_dot]`` (N, N m),
    with the orientation locked at R = I (see the module docstring for the signs); with
    the sample's rotation, angular velocity and acceleration when it has them (the rotating
    platform's force and moment, module docstring).

    Parameters
    ----------
    robot : Robot
        Its mass, centre of mass, inertia (for a turning platform) and pulley.
    sample : TrajectorySample
        Positions and accelerations (m, m/s^2), the pulley's angle rates (rad/s, rad/s^2) and,
        for a rotating platform, the rotations, angular velocities and accelerations, over T
        samples.

    Returns
    -------
    ndarray, shape (T, 7)
        N, N m.
    """
    if sample.rotation is not None:
        return _rotating_inertial_wrench(robot, sample)
    a = np.asarray(sample.acceleration, dtype=float)
    out = np.zeros(a.shape[:-1] + (7,))
    out[..., 0:3] = -robot.mass * a
    out[..., 3:6] = -robot.mass * np.cross(robot.center_of_mass, a)
    if robot.has_loop:
        ip = robot.pulley.inertia * np.asarray(sample.alpha_acceleration, dtype=float)
        out[..., 3:6] -= ip[..., None] * robot.pulley.axis
        out[..., 6] = -ip - robot.pulley.friction * np.asarray(sample.alpha_rate, dtype=float)
    return out


def _rotating_inertial_wrench(robot: Robot, sample: TrajectorySample) -> np.ndarray:
    R = np.asarray(sample.rotation, dtype=float)
    w = np.asarray(sample.angular_velocity, dtype=float)
    dw = np.asarray(sample.angular_acceleration, dtype=float)
    turning = bool(np.any(w) or np.any(dw))
    if turning:
        # A platform held at one rotation (omega = 0) has no rotational inertial load.
        robot.require("the quasi-static tensions of a rotating platform", "inertia")
    rc = R @ robot.center_of_mass
    ac = (
        np.asarray(sample.acceleration, dtype=float)
        + np.cross(dw, rc)
        + np.cross(w, np.cross(w, rc))
    )
    out = np.zeros(ac.shape[:-1] + (7,))
    out[..., 0:3] = -robot.mass * ac
    out[..., 3:6] = np.cross(rc, out[..., 0:3])
    if turning:
        Iw = R @ robot.inertia @ np.swapaxes(R, -1, -2)
        out[..., 3:6] -= np.einsum("...ij,...j->...i", Iw, dw) + np.cross(
            w, np.einsum("...ij,...j->...i", Iw, w)
        )
    if robot.has_loop:
        n = R @ robot.pulley.axis
        ad = np.asarray(sample.alpha_rate, dtype=float)
        add = np.asarray(sample.alpha_acceleration, dtype=float)
        ip = robot.pulley.inertia
        spin = np.einsum("...i,...i->...", n, w) + ad
        spin_rate = np.einsum("...i,...i->...", n, dw) + add
        # d/dt [I_p spin n] = I_p (spin_rate n + spin omega x n)
        out[..., 3:6] -= ip * (spin_rate[..., None] * n + spin[..., None] * np.cross(w, n))
        out[..., 6] = -ip * spin_rate - robot.pulley.friction * ad
    return out


def _hold_home_rotation(robot: Robot, s: TrajectorySample) -> TrajectorySample:
    """A sample without orientation, for a turning robot whose home is turned: the
    platform holds its home rotation (:func:`cablekit.orientation.held_rotation`)."""
    R = held_rotation(robot) if s.rotation is None else None
    if R is None:
        return s
    T = len(s.t)
    return replace(
        s,
        rotation=np.broadcast_to(R, (T, 3, 3)).copy(),
        angular_velocity=np.zeros((T, 3)),
        angular_acceleration=np.zeros((T, 3)),
    )


def _check_orientation(robot: Robot, s: TrajectorySample) -> None:
    if s.rotation is None:
        return

    if not robot_rotates(robot):
        raise InputError(
            f"trajectory: {robot.name} has a fixed orientation (motion {robot.motion!r}), "
            "but the trajectory gives the platform's rotation"
        )
    T = len(s.t)
    for name, shape in (
        ("rotation", (T, 3, 3)),
        ("angular_velocity", (T, 3)),
        ("angular_acceleration", (T, 3)),
    ):
        a = getattr(s, name)
        if a is None or np.shape(a) != shape:
            raise ShapeError(f"sample.{name}: expected shape {shape}, got {np.shape(a)}")
        if not np.all(np.isfinite(a)):
            raise InputError(f"sample.{name}: expected finite numbers, got NaN or infinity")
    if robot.motion == "planar":
        k = robot.plane_normal
        off = [j for j in range(3) if j != k]
        axis = np.asarray(s.rotation)[:, :, k]
        tilt = np.abs(axis[:, off]).max() if T else 0.0
        rates = np.abs(np.asarray(s.angular_velocity)[:, off]).max() if T else 0.0
        if tilt > 1e-9 or rates > 1e-9:
            raise InputError(
                f"trajectory: {robot.name} is planar ({robot.plane} plane) and turns about "
                f"{'xyz'[k]} only; the trajectory turns it about another axis"
            )


def joint_space_profile(
    robot: Robot,
    trajectory: Trajectory | TrajectorySample,
    *,
    rate: float = 1000.0,
    times=None,
    dynamics: str = "quasi-static",
    gamma=0.0,
    tensions: bool = True,
    model: str | None = None,
    method: str = "auto",
    backend: str = "numba",
    budget=None,
) -> JointSpaceProfile:
    """Map a trajectory to branches, drums and motors; tensions, torques, limit checks.

    Parameters
    ----------
    robot : Robot
        Without an orientation in the trajectory, the platform's is taken as locked
        (R = I), or for a platform that turns, held at its home rotation.
    trajectory : Trajectory or TrajectorySample
        A trajectory is sampled at ``rate`` (or at ``times``). With orientation (a robot
        whose platform rotates), its rotation, angular velocity and acceleration enter the
        kinematics and the d'Alembert wrench.
    rate : float
        Samples per second (Hz), > 0.
    times : array_like, shape (T,), optional
        Explicit sample times (s) instead of ``rate``.
    dynamics : {'quasi-static', 'static'}
        Add the platform's and the pulley's inertial loads (m a, I_p alpha_ddot) to the
        external wrench, or not.
    gamma : float or array_like, shape (T,)
        Pulley moment gamma_e (N m), as in :func:`cablekit.statics.external_wrench`.
    tensions : bool
        Solve tensions (and motor torques); without them only kinematic limits are checked.
    model : {'full', 'translational'}, optional
        Static model; default the robot's (cdsmg-b: full 7 x 7, cdsmg-a: translational).
    method : {'auto', 'exact', 'qp', 'closed-form', 'min-1-norm', 'min-inf-norm', 'max-margin'}
        As :func:`cablekit.solve_tensions` (``auto``: ``exact`` for a square W, ``qp``
        otherwise; the criteria in :mod:`cablekit.distributions`), solved in the compiled
        pass by the same per-pose dispatch; the QP is warm-started along time from the
        previous sample's active set.
    backend : {'numba', 'numpy'}
        ``numpy`` uses the core functions throughout (the reference the kernel is tested
        against).
    budget : Budget, optional
        Limits of the work (:mod:`cablekit.budget`): the number of samples at ``rate`` and
        the memory of the profile are checked before sampling. Default from the environment.

    Returns
    -------
    JointSpaceProfile

    Examples
    --------
    >>> import cablekit as ck
    >>> from cablekit.trajectory import reference_trajectory, joint_space_profile
    >>> prof = joint_space_profile(ck.load_robot("cdsmg-b"), reference_trajectory(), rate=100)
    >>> prof.feasible, prof.cable_speeds.shape
    (True, (7001, 7))
    """
    refuse_motor_limits(robot, "the joint-space profile of a trajectory", speed=True)
    if dynamics not in DYNAMICS:
        raise InputError(f"dynamics: expected one of {list(DYNAMICS)}, got {dynamics!r}")
    if backend not in BACKENDS:
        raise InputError(f"backend: expected one of {list(BACKENDS)}, got {backend!r}")
    if method not in TENSION_METHODS:
        raise InputError(f"method: expected one of {list(TENSION_METHODS)}, got {method!r}")
    if isinstance(trajectory, Trajectory) and times is None:
        trajectory.sample_count(rate, bytes_each=profile_bytes(robot), budget=budget)
    s = _hold_home_rotation(robot, _as_sample(trajectory, rate, times, budget))
    T = len(s.t)
    if T == 0:
        raise InputError("trajectory: no samples to evaluate")
    if not robot.has_loop and np.any(np.asarray(s.alpha) != 0):
        raise InputError(
            f"trajectory: {robot.name} has no pulley, so alpha must stay 0 along the trajectory"
        )
    _check_orientation(robot, s)
    R = None if s.rotation is None else np.asarray(s.rotation, dtype=float)
    model = robot.static_model if model is None else model
    rows = np.array(robot.wrench_rows(model), dtype=np.int64)
    g = np.asarray(gamma, dtype=float)
    if g.shape not in ((), (T,)):
        raise ShapeError(f"gamma: expected a number or shape ({T},), got {g.shape}")
    if not np.all(np.isfinite(g)):
        raise InputError("gamma: expected finite pulley moments (N m)")
    we = None
    inert = None
    if tensions:
        we = np.broadcast_to(external_wrench(robot, R, gamma=g, model=model), (T, rows.size)).copy()
        if dynamics == "quasi-static":
            inert = inertial_wrench(robot, s)
            we += inert[:, rows]
    n, m = rows.size, robot.n_cables
    if method == "exact" and m != n:
        raise InputError(
            f"method 'exact' needs a square wrench matrix; {robot.name} has {n} x {m} under "
            f"this static model: use 'qp' or 'closed-form'"
        )
    if method == "auto":
        method = "exact" if n == m else "qp"
    if robot.has_exit_pulleys:
        arrays = _profile_routed(robot, s, "numpy" if backend == "numpy" else "auto")
    elif R is not None:
        # A rotating platform: the core functions (compiled IK and tension solves).
        arrays = _profile_rotating(robot, s)
    elif backend == "numba":
        arrays = _profile_kernel(robot, s, rows, we, bool(tensions), method)
    else:
        arrays = _profile_numpy(robot, s)
    if tensions and "tensions" not in arrays:
        arrays.update(_tensions_core(robot, s, g, inert, model, method))
    return _assemble(robot, s, arrays, we, dynamics, model)


def _profile_kernel(robot, s, rows, we, solve, method):
    """Everything in compiled passes over the samples (:func:`._kernels.joint_space_kernel`)."""
    f64 = np.ascontiguousarray
    T = len(s.t)
    out = joint_space_kernel(
        f64(s.position, dtype=float),
        f64(s.velocity, dtype=float),
        f64(s.acceleration, dtype=float),
        f64(s.alpha, dtype=float),
        f64(s.alpha_rate, dtype=float),
        f64(s.alpha_acceleration, dtype=float),
        f64(robot.anchors),
        f64(robot.exit_points),
        f64(robot.loop_sign * robot.pulley_radius),
        coordinate_extent(robot.exit_points, robot.anchors),
        rows,
        we if we is not None else np.zeros((T, rows.size)),
        f64(robot.tension_limits[:, 0]),
        f64(robot.tension_limits[:, 1]),
        solve,
        METHODS[method],
        f64(robot.branch_of_drum, dtype=np.int64),
        f64(radius_for_reachability(robot)),
        f64(robot.home_paid_out),
        f64(robot.motor_from_drum),
        f64(robot.drum_from_motor),
        f64(torque_matrix(robot)),
        f64(robot.motor_torque_limit),
    )
    keys = (
        "branch_lengths",
        "cable_lengths",
        "cable_speeds",
        "cable_accelerations",
        "tensions",
        "status",
        "degenerate",
        "reachability_residual",
        "motor_angles",
        "motor_rates",
        "motor_accelerations",
        "motor_torques",
    )
    arrays = dict(zip(keys, out, strict=True))
    if not solve:
        for k in ("tensions", "status", "motor_torques"):
            del arrays[k]
    return _without_motors(robot, arrays)


def _tensions_core(robot, s, gamma, inert, model, method):
    """Tensions through :func:`cablekit.statics.solve_tensions` (reference and general path)."""
    T = len(s.t)
    g = np.broadcast_to(gamma, (T,)).astype(float)
    wrench = None
    if inert is not None:
        wrench = inert[:, 0:6].copy()
        g = g + inert[:, 6]
        if robot.pulley_load == "environment" and robot.has_loop:
            # solve_tensions adds gamma along the pulley axis to the moment rows in this
            # mode; the pulley-row inertial terms must stay on the pulley row only.
            axis = robot.pulley.axis if s.rotation is None else s.rotation @ robot.pulley.axis
            wrench[:, 3:6] -= inert[:, 6, None] * axis
    res = solve_tensions(
        robot,
        s.position,
        rotation=s.rotation,
        gamma=g if robot.has_loop else 0.0,
        wrench=wrench,
        model=model,
        method=method,
    )
    return {
        "tensions": res.tensions,
        "status": codes(res.status),
        "motor_torques": res.motor_torques,
    }


def _assemble(robot, s, arrays, we, dynamics, model):
    tau = arrays.get("tensions")
    status_str = None if tau is None else labels(arrays["status"])
    prof = JointSpaceProfile(
        robot=robot,
        sample=s,
        branch_lengths=arrays["branch_lengths"],
        cable_lengths=arrays["cable_lengths"],
        cable_speeds=arrays["cable_speeds"],
        cable_accelerations=arrays["cable_accelerations"],
        motor_angles=arrays["motor_angles"],
        motor_rates=arrays["motor_rates"],
        motor_accelerations=arrays["motor_accelerations"],
        reachability_residual=arrays["reachability_residual"],
        tensions=tau,
        tension_status=status_str,
        motor_torques=arrays.get("motor_torques"),
        external_wrench=we,
        violations=(),
        dynamics=dynamics,
        static_model=model,
        degenerate=np.asarray(arrays["degenerate"]),
    )
    object.__setattr__(prof, "violations", tuple(check_limits(prof)))
    return prof
