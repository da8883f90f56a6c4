"""Forward kinematics with stretching or sagging cables (docs/cable-models.md).

The elastico-geometric forward kinematics of a robot with elastic catenary cables
(:mod:`cablekit.kernels.catenary`): given each cable's paid-out unstretched length
``rho_i = L0_i + e_i r_p alpha`` (or the motor angles through the transmission) and the
external wrench, the pose at which the platform is in static equilibrium. The unknowns are
the pose (the robot's coordinates) and each cable's end force ``(H_i, V_i)`` at its anchor;
the equations are each catenary's two spans, from the exit point A_i to the anchor B_i of
the pose,

    x_cat(H_i, V_i, L0_i) = |B_i - A_i|_horizontal,   z_cat(H_i, V_i, L0_i) = (B_i - A_i) . up

and the platform's equilibrium on the rows of the wrench dual to its coordinates (force
along each translational coordinate, moment about each rotational one, the pulley row with
a loop)::

    w_e(R) - sum_i [f_i; (R b_i) x f_i; e_i r_p |f_i|] = 0,   f_i = H_i h_i + V_i up

(``h_i`` the unit horizontal from A_i towards B_i: the cable pulls the platform with
``-f_i``). A translational robot's moments are taken by what holds its orientation, as its
coordinates have no rotation. The system is square: ``n_q + 2 m`` equations in as many
unknowns, for any number of cables (the stretch and the sag make a redundant robot's pose
and tensions determinate).

Newton's method on it with the analytic Jacobian (the catenaries' from
:func:`cablekit.kernels.catenary.catenary_jacobian` and
:func:`~cablekit.kernels.catenary.catenary_length_derivatives`, the geometry's in the
platform's twist; rotations are updated by ``R <- exp([d omega]x) R``), on the equations
scaled by the robot's size and its largest force, with the step halved until the scaled
residual falls and no ``H_i`` falls by more than tenfold. The start is the straight-cable
forward kinematics of the same paid-out lengths (:func:`cablekit.forward_kinematics`), with
end forces from straight-cable tensions balancing the wrench there (the closed-form
distribution, along the chords, plus half each cable's weight at its anchor), or where it
has none, from each cable's catenary through that pose
(:func:`~cablekit.kernels.catenary.solve_catenary`). A pose left unsolved is retried by
continuation from the catenary statics at the start pose (:func:`cablekit.cable_statics`,
an exact solution for its own lengths), moving the lengths to the given ones in
:data:`CONTINUATION_STEPS` steps.

Several equilibria exist in general (a cable may hang in a deep loop, a platform may
balance turned over); this one finds the equilibrium that Newton's iteration reaches from
that start: the one nearest the straight-cable pose, continuous with it as the cables'
weight goes to zero and their stiffness to infinity. Other equilibria are not searched.

Statuses, per pose: ``ok``; ``slack`` (the iteration drives a cable's horizontal force to
zero: no equilibrium with every cable taut near the start; a weightless cable longer than
its chord has no tension; the platform resting on fewer cables is not modelled);
``no-equilibrium`` (the residual stops falling before it vanishes: no equilibrium near the
start; also seen for cables whose tension is within a few times their weight, where the
iteration can go astray); ``not-converged`` (the iteration limit); ``non-finite``. The
result carries the largest span residual (m) and the equilibrium residual (N, N m) of the
pose returned.

Over exit pulleys the catenaries leave from the tangent points, which follow the pose and
the catenaries' own exit-end tangents: :mod:`cablekit.sag_forward_pulleys` runs this
Newton's iteration with the tangent points held fixed inside a fixed point on them.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InputError, ShapeError
from .kernels.catenary import catenary_end_tensions
from .kernels.status import Status
from .kernels.status import labels as status_labels
from .kinematics import (
    coordinates_from_pose,
    paid_out_from_motor_angles,
    paid_out_lengths,
    pose_from_coordinates,
)
from .kinematics.forward import ForwardKinematicsResult, _solve_paid_out, _start_coordinates
from .model.robot import Robot
from .results import batch_records, jsonable
from .sag import cable_statics
from .sag_forward_newton import CONTINUATION_STEPS as CONTINUATION_STEPS
from .sag_forward_newton import EQUILIBRIUM_RTOL as EQUILIBRIUM_RTOL
from .sag_forward_newton import MAX_ITERATIONS, _newton
from .sag_forward_newton import SLACK_FRACTION as SLACK_FRACTION
from .sag_forward_newton import SLACK_UNCONVERGED as SLACK_UNCONVERGED
from .sag_forward_newton import SPAN_RTOL as SPAN_RTOL
from .sag_forward_newton import STEP_RTOL as STEP_RTOL
from .sag_forward_pulleys import pulley_newton
from .sag_forward_system import _loop_term, _model, _size, equilibrium_rows, sag_fk_system
from .spatial import planar_angle, require_finite, rpy_from_rotation

__all__ = [
    "SagForwardKinematicsResult",
    "sag_forward_kinematics",
    "sag_fk_system",
    "equilibrium_rows",
    "fk_cable_model",
    "home_paid_out",
]


@dataclass(frozen=True)
class SagForwardKinematicsResult(ForwardKinematicsResult):
    """Forward kinematics with a cable model (batch shape ``...``).

    The attributes of :class:`cablekit.ForwardKinematicsResult` (``residual`` here the
    largest span residual of the catenaries, m), and:

    Attributes
    ----------
    cable_model : str
    tensions : ndarray (..., m)
        Tension at the anchor end B_i (N).
    exit_tensions : ndarray (..., m)
        Tension at the exit end A_i (N), the winch's load.
    unstretched_lengths : ndarray (..., m)
        L0_i = rho_i - e_i r_p alpha (m).
    horizontal_forces, vertical_forces : ndarray (..., m)
        H_i, V_i at the anchor end (N).
    equilibrium_residual : ndarray (...)
        Largest |row| of the platform's equilibrium at the pose returned (N, N m).
    cable_names : tuple of str
    """

    cable_model: str = "catenary"
    tensions: np.ndarray = field(default=None)
    exit_tensions: np.ndarray = field(default=None)
    unstretched_lengths: np.ndarray = field(default=None)
    horizontal_forces: np.ndarray = field(default=None)
    vertical_forces: np.ndarray = field(default=None)
    equilibrium_residual: np.ndarray = field(default=None)
    cable_names: tuple[str, ...] = ()

    @property
    def message(self) -> str:
        n = self.success.size
        ok = int(np.count_nonzero(self.success))
        worst = float(np.max(self.residual)) if n else 0.0
        return (
            f"{ok} of {n} equilibria found ({self.cable_model} cables); worst span "
            f"residual {worst:.3g} m"
        )

    def _data(self) -> dict:
        data = super()._data()
        data.update(
            {
                "cable_model": self.cable_model,
                "tensions": self.tensions,
                "exit_tensions": self.exit_tensions,
                "unstretched_lengths": self.unstretched_lengths,
                "horizontal_forces": self.horizontal_forces,
                "vertical_forces": self.vertical_forces,
                "equilibrium_residual": self.equilibrium_residual,
            }
        )
        return data

    def to_dict(self) -> dict:
        """Batched arrays as nested lists: the keys of
        :meth:`cablekit.ForwardKinematicsResult.to_dict` and ``cable_model``,
        ``tensions``, ``exit_tensions`` (N), ``unstretched_lengths`` (m),
        ``horizontal_forces``, ``vertical_forces`` (N), ``equilibrium_residual`` (N, N m),
        ``cable_names``."""
        return jsonable({**self._data(), "cable_names": list(self.cable_names)})

    def records(self) -> list[dict]:
        """One JSON-ready dict per solve (C order), the keys of :meth:`to_dict` less the
        model and the names."""

        data = self._data()
        del data["cable_model"]
        return batch_records(data, self.success.shape)


def fk_cable_model(robot: Robot, cable_model: str | None = None) -> str:
    """The cable model of :func:`cablekit.forward_kinematics`, decided once per call.

    Parameters
    ----------
    robot : Robot
    cable_model : {'straight', 'elastic', 'catenary'}, optional
        Default: the robot's (also over exit pulleys,
        :mod:`cablekit.sag_forward_pulleys`).

    Returns
    -------
    str

    Raises
    ------
    InputError
        An unknown model.
    """
    return _model(robot, cable_model)


def home_paid_out(robot: Robot, cable_model: str | None = None) -> np.ndarray:
    """Paid-out lengths of the home pose under a cable model: the drums' zero.

    Parameters
    ----------
    robot : Robot
    cable_model : {'straight', 'elastic', 'catenary'}, optional
        Default: the robot's.

    Returns
    -------
    ndarray, shape (m,)
        ``L0 + e_i r_p alpha_home`` at the home pose's equilibrium
        (:func:`cablekit.cable_statics`), as the joint space under a cable model counts its
        drum angles (:func:`cablekit.trajectory.sag.sag_joint_space`) (m).
    """

    cm = _model(robot, cable_model)
    if cm == "straight":
        return np.array(robot.home_paid_out)
    home = cable_statics(robot, robot.home_position, rotation=robot.home_rotation, cable_model=cm)
    return paid_out_lengths(robot, home.unstretched_lengths, robot.home_alpha)


def sag_forward_kinematics(
    robot: Robot,
    paid_out=None,
    *,
    motor_angles=None,
    cable_model: str | None = None,
    gamma=0.0,
    wrench=None,
    pulley_load: str | None = None,
    initial_guess=None,
    max_iterations: int = MAX_ITERATIONS,
) -> SagForwardKinematicsResult:
    """Poses of static equilibrium with elastic or sagging cables, from their lengths.

    Parameters
    ----------
    robot : Robot
    paid_out : array_like, shape (..., m), optional
        Paid-out unstretched lengths ``rho_i = L0_i + e_i r_p alpha`` (m; ``L0_i`` without
        a loop), in branch order.
    motor_angles : array_like, shape (..., k), optional
        Instead of ``paid_out``: motor angles (rad) from the home pose, through the
        transmission and the drums, counted from the home pose's paid-out lengths under the
        same cable model (:func:`home_paid_out`).
    cable_model : {'straight', 'elastic', 'catenary'}, optional
        Default: the robot's (``statics.cable_model``). ``straight`` is the straight-cable
        forward kinematics, with the tension distribution of :func:`cablekit.cable_statics`
        at its pose.
    gamma : array_like, shape (...), optional
        Pulley moment gamma_e (N m).
    wrench : array_like, shape (..., 6), optional
        Added external force and moment about P (N, N m).
    pulley_load : {'platform', 'environment'}, optional
    initial_guess : array_like, shape (..., n_q), optional
        Start of the straight-cable forward kinematics that starts Newton's iteration.
    max_iterations : int
        Newton iterations at most.

    Returns
    -------
    SagForwardKinematicsResult
        The equilibrium reached from the straight-cable pose (module docstring).

    Examples
    --------
    >>> import numpy as np
    >>> import cablekit as ck
    >>> robot = ck.load_robot("cdsmg-b").replace(linear_density=np.full(7, 0.05))
    >>> st = ck.cable_statics(robot, [0.1, 0.0, 1.2], cable_model="catenary")
    >>> fk = ck.sag_forward_kinematics(robot, st.unstretched_lengths, cable_model="catenary")
    >>> str(fk.status), bool(np.abs(fk.position - [0.1, 0.0, 1.2]).max() < 1e-9)
    ('ok', True)
    """
    cm = _model(robot, cable_model)
    if (paid_out is None) == (motor_angles is None):
        raise InputError("give paid_out (m) or motor_angles (rad), one of them")
    m = robot.n_cables
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int | np.integer):
        raise InputError(f"max_iterations: expected an integer >= 1, got {max_iterations!r}")
    if max_iterations < 1:
        raise InputError(f"max_iterations: expected an integer >= 1, got {max_iterations}")
    if motor_angles is not None:
        th = np.asarray(motor_angles, dtype=float)
        if th.ndim == 0 or th.shape[-1] != robot.n_motors:
            raise ShapeError(
                f"motor_angles: expected shape (..., {robot.n_motors}) (motors "
                f"{', '.join(robot.motor_names)}), got {th.shape}"
            )
        require_finite(th, "motor_angles")
        rho = paid_out_from_motor_angles(robot, th) - robot.home_paid_out
        rho = rho + home_paid_out(robot, cm)
    else:
        rho = require_finite(np.asarray(paid_out, dtype=float), "paid_out")
        if rho.ndim == 0 or rho.shape[-1] != m:
            raise ShapeError(f"paid_out: expected shape (..., {m}) (branches), got {rho.shape}")
    batch = rho.shape[:-1]
    g = require_finite(np.asarray(gamma, dtype=float), "gamma")
    if wrench is not None:
        wrench = require_finite(np.asarray(wrench, dtype=float), "wrench")
        if wrench.shape[-1:] != (6,):
            raise ShapeError(f"wrench: expected shape (..., 6), got {wrench.shape}")
        batch = np.broadcast_shapes(batch, wrench.shape[:-1])
    batch = np.broadcast_shapes(batch, g.shape)
    N = int(np.prod(batch))
    flat_rho = np.broadcast_to(rho, batch + (m,)).reshape(N, m)
    flat_g = np.broadcast_to(g, batch).reshape(N)
    flat_w = None if wrench is None else np.broadcast_to(wrench, batch + (6,)).reshape(N, 6)
    q0 = _start_coordinates(robot, flat_rho, initial_guess, batch)
    # The straight-cable pose of the same lengths: a least-squares pose, whose residual is
    # the stretch and the sag (centimetres), so the retries from home and from a grid run
    # only beyond 2 % of the robot's size.
    accept = 1e-6 if cm == "straight" else 0.02 * _size(robot)
    q0, rs, it0, _ = _solve_paid_out(robot, q0, flat_rho, 1e-24, accept, 50)
    p, R, alpha = pose_from_coordinates(robot, q0)
    if R is None:
        R = np.broadcast_to(np.eye(3), (N, 3, 3)).copy()
    if cm == "straight":
        return _straight_result(robot, q0, rs, it0, flat_rho, flat_g, flat_w, pulley_load, batch)
    if robot.has_exit_pulleys:
        out = pulley_newton(
            robot, cm, flat_rho, p, R, alpha, flat_g, flat_w, pulley_load, max_iterations
        )
    else:
        out = _newton(robot, cm, flat_rho, p, R, alpha, flat_g, flat_w, pulley_load, max_iterations)
    return _result(robot, cm, out, batch)


def _pose_fields(robot: Robot, p, R, alpha):
    """Coordinates, rotation and rpy of poses (N), canonical as the straight FK's."""
    rpy = rpy_from_rotation(R)
    if robot.motion == "planar":
        k = robot.plane_normal
        angle = planar_angle(R, k)
        rpy = np.zeros_like(rpy)
        rpy[:, k] = angle
    q = coordinates_from_pose(robot, p, alpha, R if robot.motion in ("spatial", "planar") else None)
    return q, rpy


def _result(robot: Robot, cm: str, out: dict, batch) -> SagForwardKinematicsResult:
    m = robot.n_cables
    code = out["status"]
    bad = code == Status.NON_FINITE
    H, V, L0 = out["H"], out["V"], out["L0"]
    for arr in (H, V):
        arr[bad] = 0.0
    if "tensions" in out:
        TA = TB = out["tensions"]  # straight: one tension along each cable
    else:
        # Over exit pulleys the tensions are the free catenaries'.
        TA, TB = catenary_end_tensions(H, V, out.get("free_lengths", L0), out["w"])
    q, rpy = _pose_fields(robot, out["p"], out["R"], out["alpha"])
    ok = code == Status.OK

    def shape(a, tail=()):
        return np.asarray(a).reshape(batch + tail)

    return SagForwardKinematicsResult(
        coordinates=shape(q, (q.shape[-1],)),
        position=shape(out["p"], (3,)),
        alpha=shape(out["alpha"]),
        rotation=shape(out["R"], (3, 3)),
        rpy=shape(rpy, (3,)),
        success=shape(ok),
        status=shape(status_labels(code)),
        iterations=shape(out["iterations"]),
        residual=shape(np.where(bad, 0.0, out["span_residual"])),
        cable_model=cm,
        tensions=shape(TB, (m,)),
        exit_tensions=shape(TA, (m,)),
        unstretched_lengths=shape(L0, (m,)),
        horizontal_forces=shape(H, (m,)),
        vertical_forces=shape(V, (m,)),
        equilibrium_residual=shape(np.where(bad, 0.0, out["equilibrium_residual"])),
        cable_names=robot.cable_names,
    )


def _straight_result(robot, q, r, iterations, rho, gamma, wrench, pulley_load, batch):
    """The straight-cable forward kinematics with the statics' tensions at its pose."""

    N = q.shape[0]
    p, R, alpha = pose_from_coordinates(robot, q)
    if R is None:
        R = np.broadcast_to(np.eye(3), (N, 3, 3)).copy()
    residual = np.abs(r).max(axis=1)
    st = cable_statics(
        robot, p, rotation=R, gamma=gamma, wrench=wrench, pulley_load=pulley_load,
        cable_model="straight",
    )  # fmt: skip
    out = dict(
        p=p,
        R=R,
        alpha=alpha,
        H=np.array(st.horizontal_forces),
        V=np.array(st.vertical_forces),
        L0=rho - _loop_term(robot) * alpha[:, None],
        tensions=np.asarray(st.tensions),
        status=np.where(residual <= 1e-6, Status.OK, Status.INCONSISTENT).astype(np.int8),
        iterations=iterations,
        span_residual=residual,
        equilibrium_residual=np.asarray(st.residual),
    )
    return _result(robot, "straight", out, batch)
