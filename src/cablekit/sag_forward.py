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
from .kernels.catenary import (
    catenary_end_tensions,
    catenary_jacobian,
    catenary_length_derivatives,
    catenary_spans,
    solve_catenary,
)
from .kernels.catenary_pulley import free_spans
from .kernels.reference import lever_arms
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
from .sag import cable_model_of, cable_statics
from .spatial import planar_angle, require_finite, rotation_from_vector, rpy_from_rotation, skew
from .statics import external_wrench, solve_tensions

__all__ = [
    "SagForwardKinematicsResult",
    "sag_forward_kinematics",
    "sag_fk_system",
    "equilibrium_rows",
    "fk_cable_model",
    "home_paid_out",
]

SPAN_RTOL = 1e-13
"""Converged when every span residual is within this fraction of the cable's scale
``max(L0, chord, 1 m)`` (m/m)."""

EQUILIBRIUM_RTOL = 1e-12
"""... and every equilibrium row within this fraction of the force scale (the platform's
weight, the added wrench and the tensions; moments per metre of the robot's size)."""

SLACK_FRACTION = 1e-9
"""A cable whose horizontal force ends below this fraction of the force scale is slack ..."""

SLACK_UNCONVERGED = 1e-5
"""... or below this fraction when the iteration did not converge."""

MAX_ITERATIONS = 50
"""Newton iterations at most (converged runs take 3 to 10 from the straight-cable pose)."""

CONTINUATION_STEPS = 8
"""Steps of the retry from the statics' equilibrium at the straight-cable pose."""

STEP_RTOL = 1e-13
"""... or when Newton's step moves the pose and forces by less than this fraction of their
scales (the round-off floor of stiff cables, whose equilibrium rows cannot fall below
``EA / L`` times the round-off of the pose)."""


def equilibrium_rows(robot: Robot) -> tuple[int, ...]:
    """Rows of the full 7-wrench dual to the robot's coordinates.

    Parameters
    ----------
    robot : Robot

    Returns
    -------
    tuple of int
        0-2 for x, y, z; 3-5 for the moments of roll, pitch, yaw (the twist's angular
        velocity) or of a planar body's angle about its normal; 6 for alpha. In the order
        of ``robot.coordinates``.
    """
    rows = []
    for c in robot.coordinates:
        if c in "xyz":
            rows.append("xyz".index(c))
        elif c == "alpha":
            rows.append(6)
        elif robot.motion == "planar":
            rows.append(3 + robot.plane_normal)
        else:
            rows.append(3 + ("roll", "pitch", "yaw").index(c))
    return tuple(rows)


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


def _model(robot: Robot, cable_model: str | None) -> str:

    return cable_model_of(robot, cable_model)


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


def _weights(robot: Robot, cm: str) -> tuple[np.ndarray, np.ndarray]:
    """w (N/m) and EA (N) per cable; ``elastic`` is the weightless catenary."""
    m = robot.n_cables
    if cm == "elastic":
        w = np.zeros(m)
    else:
        w = robot.linear_density * float(np.linalg.norm(robot.gravity))
    return np.asarray(w, dtype=float), np.asarray(robot.stiffness, dtype=float)


def _up(robot: Robot) -> np.ndarray:
    g = np.asarray(robot.gravity, dtype=float)
    n = float(np.linalg.norm(g))
    return np.array([0.0, 0.0, 1.0]) if n == 0.0 else -g / n


def _loop_term(robot: Robot) -> np.ndarray:
    """``e_i r_p`` per branch (m/rad); zeros without a loop."""
    if not robot.has_loop:
        return np.zeros(robot.n_cables)
    return robot.loop_sign * robot.pulley_radius


def _size(robot: Robot) -> float:
    """The robot's size: the largest extent of its exit points, at least 1 m (m)."""
    return max(float(np.ptp(robot.exit_points, axis=0).max()), 1.0)


def _geometry(robot: Robot, p, R, up, exits=None):
    """Lever arms r_i = R b_i, spans x_i, z_i and the horizontal units h_i (N, m), from
    the exit points, or from ``exits`` (N, m, 3) (the tangent points over exit pulleys)."""
    r = lever_arms(R, robot.anchors)
    x, z, h = free_spans(robot.exit_points if exits is None else exits, p[:, None, :] + r, up)
    return r, x, z, h


def _external(robot: Robot, R, gamma, wrench, pulley_load):
    """The external wrench on the 7 rows (N, 7) and its derivative in the platform's
    rotation (N, 7, 3): the weight's moment ``m (R c) x g`` and, with the pulley load on
    the environment, ``gamma R a``, both turn with R."""
    rows = list(robot.wrench_rows("full" if "full" in robot.static_models else None))
    we_rows = external_wrench(
        robot,
        R,
        gamma=gamma,
        wrench=wrench,
        pulley_load=pulley_load,
        model="full" if "full" in robot.static_models else None,
    )
    N = R.shape[0]
    we = np.zeros((N, 7))
    we[:, rows] = np.broadcast_to(we_rows, (N, len(rows)))
    dwe = np.zeros((N, 7, 3))
    F = robot.mass * np.asarray(robot.gravity, dtype=float)
    c = R @ robot.center_of_mass
    # d((R c) x F) / d omega = [F]x [R c]x  (d(R c) = omega x R c).
    dwe[:, 3:6, :] = skew(F) @ skew(c)
    mode = robot.pulley_load if pulley_load is None else pulley_load
    if robot.has_loop and mode == "environment":
        a = R @ robot.pulley.axis
        g = np.broadcast_to(np.asarray(gamma, dtype=float), (N,))
        dwe[:, 3:6, :] -= g[:, None, None] * skew(a)
    return we, dwe


def sag_fk_system(
    robot: Robot,
    paid_out,
    position,
    rotation,
    alpha,
    horizontal_forces,
    vertical_forces,
    *,
    cable_model: str | None = None,
    gamma=0.0,
    wrench=None,
    pulley_load: str | None = None,
    tangent_points=None,
):
    """The equations of the forward kinematics with sag and their Jacobian, unscaled.

    Parameters
    ----------
    robot : Robot
    paid_out : array_like, shape (N, m)
        Paid-out unstretched lengths rho_i (m).
    position : array_like, shape (N, 3)
        P (m).
    rotation : array_like, shape (N, 3, 3)
    alpha : array_like, shape (N,)
        Pulley angle (rad).
    horizontal_forces, vertical_forces : array_like, shape (N, m)
        H_i, V_i at the anchors (N).
    cable_model : {'elastic', 'catenary'}, optional
    gamma : array_like, shape (N,), optional
        Pulley moment (N m).
    wrench : array_like, shape (N, 6), optional
        Added force and moment about P (N, N m).
    pulley_load : {'platform', 'environment'}, optional
    tangent_points : array_like, shape (N, m, 3), optional
        The catenaries' upper ends, held fixed, instead of the exit points (the tangent
        points over exit pulleys, :mod:`cablekit.sag_forward_pulleys`; then ``paid_out``
        are the free catenaries' lengths) (m).

    Returns
    -------
    residual : ndarray, shape (N, 2 m + n_q)
        The span errors ``x_cat - x`` (m rows), ``z_cat - z`` (m rows) (m), then the
        equilibrium rows of :func:`equilibrium_rows` (N, N m).
    jacobian : ndarray, shape (N, 2 m + n_q, n_q + 2 m)
        Its derivative in ``[twist on the equilibrium rows, H_1..H_m, V_1..V_m]``: the
        twist is ``dp`` (m), ``d omega`` (rad, ``R <- exp([d omega]x) R``) and ``d alpha``
        (rad), each where the robot's coordinates move.
    """
    cm = _model(robot, cable_model)
    p = np.asarray(position, dtype=float)
    R = np.asarray(rotation, dtype=float)
    N = p.shape[0]
    rho = np.broadcast_to(np.asarray(paid_out, dtype=float), (N, robot.n_cables))
    a = np.broadcast_to(np.asarray(alpha, dtype=float), (N,))
    H = np.asarray(horizontal_forces, dtype=float)
    V = np.asarray(vertical_forces, dtype=float)
    w, EA = _weights(robot, "catenary" if cm == "straight" else cm)
    we, dwe = _external(robot, R, gamma, wrench, pulley_load)
    ex = None if tangent_points is None else np.asarray(tangent_points, dtype=float)
    up, rows = _up(robot), equilibrium_rows(robot)
    return _system(robot, rho, p, R, a, H, V, w, EA, we, dwe, up, rows, ex)


def _system(robot, rho, p, R, alpha, H, V, w, EA, we, dwe, up, rows, exits=None):
    """Residual (N, 2m + n) and Jacobian (N, 2m + n, n + 2m) (module docstring); the
    catenaries from ``exits`` (N, m, 3) where given, held fixed."""
    N, m = H.shape
    n = len(rows)
    s = _loop_term(robot)
    L0 = rho - s * alpha[:, None]
    r, x, z, h = _geometry(robot, p, R, up, exits)
    xc, zc = catenary_spans(H, V, L0, w, EA)
    Jc = catenary_jacobian(H, V, L0, w, EA)
    dxL, dzL = catenary_length_derivatives(H, V, L0, w, EA)
    f = H[..., None] * h + V[..., None] * up
    tau = np.hypot(H, V)
    g7 = we - np.concatenate(
        [f.sum(axis=1), np.cross(r, f).sum(axis=1), (s * tau).sum(axis=1)[:, None]], axis=-1
    )
    res = np.concatenate([xc - x, zc - z, g7[:, rows]], axis=-1)

    # Spans in the twist (7 columns): dd_i = dp - [r_i]x d omega; L0 in alpha.
    upb = np.broadcast_to(up, h.shape)
    Dx = np.zeros((N, m, 7))
    Dx[..., 0:3] = -h
    Dx[..., 3:6] = -np.cross(r, h)
    Dx[..., 6] = -dxL * s
    Dz = np.zeros((N, m, 7))
    Dz[..., 0:3] = -upb
    Dz[..., 3:6] = -np.cross(r, upb)
    Dz[..., 6] = -dzL * s
    # Equilibrium in the twist: dh_i = M_i dd_i with M_i = (P_h - h h^T) / x_i.
    Ph = np.eye(3) - np.outer(up, up)
    with np.errstate(divide="ignore", invalid="ignore"):
        M = (Ph - h[..., :, None] * h[..., None, :]) / np.where(x > 0, x, np.inf)[..., None, None]
    HM = H[..., None, None] * M  # d f_i / d d_i
    Sr = skew(r)  # [r_i]x
    Dg = np.zeros((N, 7, 7))
    Dg[:, 0:3, 0:3] = -HM.sum(axis=1)
    Dg[:, 0:3, 3:6] = (HM @ Sr).sum(axis=1)
    Dg[:, 3:6, 0:3] = -(Sr @ HM).sum(axis=1)
    Dg[:, 3:6, 3:6] = (Sr @ HM @ Sr).sum(axis=1) - (skew(f) @ Sr).sum(axis=1)
    Dg[:, :, 3:6] += dwe
    # Equilibrium in the end forces.
    with np.errstate(divide="ignore", invalid="ignore"):
        cos = np.where(tau > 0, H / tau, 0.0)
        sin = np.where(tau > 0, V / tau, 0.0)
    GH = -np.concatenate([h, np.cross(r, h), (s * cos)[..., None]], axis=-1)  # (N, m, 7)
    GV = -np.concatenate([upb, np.cross(r, upb), (s * sin)[..., None]], axis=-1)
    K = 2 * m + n
    J = np.zeros((N, K, K))
    idx = np.arange(m)
    J[:, :m, :n] = Dx[..., rows]
    J[:, m : 2 * m, :n] = Dz[..., rows]
    J[:, idx, n + idx] = Jc[..., 0, 0]
    J[:, idx, n + m + idx] = Jc[..., 0, 1]
    J[:, m + idx, n + idx] = Jc[..., 1, 0]
    J[:, m + idx, n + m + idx] = Jc[..., 1, 1]
    J[:, 2 * m :, :n] = Dg[:, rows][:, :, rows]
    J[:, 2 * m :, n : n + m] = np.swapaxes(GH[..., rows], -1, -2)
    J[:, 2 * m :, n + m :] = np.swapaxes(GV[..., rows], -1, -2)
    return res, J


def _apply(p, R, alpha, H, V, step, rows, m):
    """The state moved by a step ``[twist on rows, dH, dV]`` (N, n + 2m)."""
    n = len(rows)
    tw = np.zeros((step.shape[0], 7))
    tw[:, list(rows)] = step[:, :n]
    Rn = rotation_from_vector(tw[:, 3:6]) @ R
    return p + tw[:, 0:3], Rn, alpha + tw[:, 6], H + step[:, n : n + m], V + step[:, n + m :]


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
        # sag_forward_pulleys imports this module at its top (a cycle).
        from .sag_forward_pulleys import pulley_newton

        out = pulley_newton(
            robot, cm, flat_rho, p, R, alpha, flat_g, flat_w, pulley_load, max_iterations
        )
    else:
        out = _newton(robot, cm, flat_rho, p, R, alpha, flat_g, flat_w, pulley_load, max_iterations)
    return _result(robot, cm, out, batch)


def _newton(
    robot, cm, rho, p, R, alpha, gamma, wrench, pulley_load, max_iterations, exits=None,
    start=None,
):  # fmt: skip
    """Newton's iteration from the pose ``p, R, alpha`` (N) towards the paid-out lengths
    ``rho`` (N, m). ``exits`` (N, m, 3): the catenaries' fixed upper ends instead of the exit
    points (then ``rho`` are the free catenaries' lengths and the continuation retry is
    not run: its statics' catenaries leave from their own tangent points); ``start``:
    the end forces ``(H, V)`` (N, m) to start from instead of the straight-cable ones."""

    N, m = rho.shape
    rows = equilibrium_rows(robot)
    n = len(rows)
    up = _up(robot)
    w, EA = _weights(robot, cm)
    s = _loop_term(robot)
    # Starting end forces: each cable's catenary through the straight-cable pose.
    _, x, z, _ = _geometry(robot, p, R, up, exits)
    L0 = rho - s * alpha[:, None]
    sol = solve_catenary(x, z, L0, w, EA)
    weight = robot.mass * float(np.linalg.norm(robot.gravity))
    added = 0.0 if wrench is None else np.abs(wrench[:, :3]).max(initial=0.0)
    F0 = max(weight, added, 1.0)
    good = (sol.status == Status.OK) & (sol.H > 0)
    # Where no catenary joins the ends (a weightless cable longer than its chord), a small
    # tension along the chord; Newton takes it from there.
    chord = np.hypot(x, z)
    t0 = 1e-3 * F0
    H = np.where(good, sol.H, t0 * x / np.where(chord > 0, chord, 1.0) + 1e-6 * F0)
    V = np.where(good, sol.V, t0 * z / np.where(chord > 0, chord, 1.0) + 0.5 * w * L0)
    # Better where there is one: straight-cable tensions balancing the wrench at that pose
    # (the closed-form distribution: a tenth of a millisecond per pose, where a QP takes
    # milliseconds without the compiled kernels), along the chords plus half each cable's
    # weight at its anchor, as the parabolic sag; Newton then fits the lengths. From it,
    # cables that sag much converge where the catenaries through the pose alone can lead
    # the iteration astray.
    if start is not None:
        H, V = (np.array(a, dtype=float) for a in start)
    else:
        base = solve_tensions(
            robot,
            p,
            rotation=R,
            gamma=gamma,
            wrench=wrench,
            pulley_load=pulley_load,
            method="closed-form",
        )
        tau = base.tensions
        usable = np.isin(base.status, ("ok", "out-of-bounds")) & (tau > 0).all(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            c = np.where(chord > 0, chord, 1.0)
            H = np.where(usable[:, None], tau * x / c, H)
            V = np.where(usable[:, None], tau * z / c + 0.5 * w * L0, V)
    # Scales: the robot's size (m) and the forces (N); the pulley row per pulley radius.
    size = _size(robot)
    F = np.maximum(F0, np.hypot(H, V).sum(axis=1))  # (N,)
    rp = float(robot.pulley_radius) if robot.has_loop else 1.0
    row_len = np.array([1.0 if k < 3 else (size if k < 6 else rp) for k in rows])
    col_len = np.array([size if k < 3 else (1.0 if k < 6 else size / rp) for k in rows])
    lscale = np.maximum(np.maximum(L0, chord), 1.0)  # (N, m)

    def iterate(sel, target, p, R, alpha, H, V):
        """Damped Newton for the poses ``sel`` towards the lengths ``target``; returns the
        state, the status codes, iterations and the residual vectors."""
        K = sel.size
        g_sel = gamma[sel]
        w_sel = None if wrench is None else wrench[sel]
        dr_all = np.concatenate(
            [1.0 / lscale[sel], 1.0 / lscale[sel], 1.0 / (F[sel, None] * row_len)], axis=-1
        )
        du_all = np.concatenate(
            [np.broadcast_to(col_len, (K, n)), np.repeat(F[sel, None], 2 * m, axis=1)], axis=-1
        )

        def system(k, p, R, alpha, H, V):
            we, dwe = _external(
                robot, R, g_sel[k], None if w_sel is None else w_sel[k], pulley_load
            )
            ex = None if exits is None else exits[sel][k]
            return _system(robot, target[k], p, R, alpha, H, V, w, EA, we, dwe, up, rows, ex)

        def converged(res, k):
            r = np.abs(res) * dr_all[k]
            return (r[:, : 2 * m].max(axis=1) <= SPAN_RTOL) & (
                r[:, 2 * m :].max(axis=1) <= EQUILIBRIUM_RTOL
            )

        every = np.arange(K)
        res, J = system(every, p, R, alpha, H, V)
        merit = np.linalg.norm(res * dr_all, axis=1)
        iterations = np.zeros(K, dtype=int)
        status = np.full(K, int(Status.NOT_CONVERGED), dtype=np.int8)
        finite = np.isfinite(res).all(axis=1)
        done = converged(res, every) & finite
        status[done] = Status.OK
        status[~finite] = Status.NON_FINITE
        active = ~done & finite
        for _ in range(max_iterations):
            a = np.flatnonzero(active)
            if a.size == 0:
                break
            dr, du = dr_all[a], du_all[a]
            Js = dr[:, :, None] * J[a] * du[:, None, :]
            with np.errstate(all="ignore"):
                try:
                    d_s = -np.linalg.solve(Js, (res[a] * dr)[..., None])[..., 0]
                except np.linalg.LinAlgError:
                    d_s = -np.stack(
                        [np.linalg.lstsq(Js[i], res[a][i] * dr[i], rcond=None)[0]
                         for i in range(a.size)]
                    )  # fmt: skip
            d_s = np.where(np.isfinite(d_s), d_s, 0.0)
            step = d_s * du
            # At the round-off floor: a step below it is convergence.
            tiny = np.abs(d_s).max(axis=1) <= STEP_RTOL
            # H stays positive: at most a tenfold fall per step.
            dH = step[:, n : n + m]
            with np.errstate(divide="ignore", invalid="ignore"):
                lim = np.where(dH < -0.9 * H[a], 0.9 * H[a] / np.abs(dH), 1.0).min(axis=1)
            t = np.minimum(1.0, lim)
            old = merit[a]
            for _ in range(40):
                pn, Rn, an, Hn, Vn = _apply(
                    p[a], R[a], alpha[a], H[a], V[a], t[:, None] * step, rows, m
                )
                with np.errstate(all="ignore"):
                    rn, Jn = system(a, pn, Rn, an, Hn, Vn)
                mn = np.linalg.norm(rn * dr, axis=1)
                ok_n = converged(rn, a)
                worse = ~(mn < old) & ~ok_n & ~tiny
                if not worse.any():
                    break
                t = np.where(worse, 0.5 * t, t)
            ok_n |= tiny
            stuck = ~(mn < old) & ~ok_n
            move = ~stuck & ~tiny
            k = a[move]
            p[k], R[k], alpha[k], H[k], V[k] = pn[move], Rn[move], an[move], Hn[move], Vn[move]
            res[k], J[k], merit[k] = rn[move], Jn[move], mn[move]
            iterations[a] += 1
            status[a[ok_n]] = Status.OK
            status[a[stuck]] = Status.NO_EQUILIBRIUM
            lost = ~np.isfinite(rn).all(axis=1) & move
            status[a[lost]] = Status.NON_FINITE
            active[a[ok_n | stuck | lost]] = False
        return p, R, alpha, H, V, status, iterations, res

    every = np.arange(N)
    p0, R0, a0 = p.copy(), R.copy(), alpha.copy()
    p, R, alpha, H, V, status, iterations, res = iterate(every, rho, p, R, alpha, H, V)
    # Retry the others by continuation from the statics' equilibrium at the start pose (an
    # exact solution for its own lengths), moving the lengths to theirs in steps.
    retry = np.flatnonzero(status != Status.OK) if exits is None else np.zeros(0, dtype=int)
    if retry.size:
        st = cable_statics(
            robot,
            p0[retry],
            rotation=R0[retry],
            gamma=gamma[retry],
            wrench=None if wrench is None else wrench[retry],
            pulley_load=pulley_load,
            cable_model=cm,
        )
        good = np.isin(st.status, ("ok", "out-of-bounds")) & (st.horizontal_forces > 0).all(axis=1)
        retry = retry[good]
    if retry.size:
        s0 = st.unstretched_lengths[good] + s * a0[retry, None]
        state = (
            p0[retry].copy(),
            R0[retry].copy(),
            a0[retry].copy(),
            st.horizontal_forces[good].copy(),
            st.vertical_forces[good].copy(),
        )
        total = np.zeros(retry.size, dtype=int)
        for frac in np.linspace(0.0, 1.0, CONTINUATION_STEPS + 1)[1:]:
            tgt = s0 + frac * (rho[retry] - s0)
            *state, st_k, it_k, res_k = iterate(retry, tgt, *state)
            total += it_k
        better = st_k == Status.OK
        k = retry[better]
        p[k], R[k], alpha[k], H[k], V[k] = (a_[better] for a_ in state)
        status[k], res[k] = st_k[better], res_k[better]
        iterations[retry] += total
    # Slack: a cable without tension at the end, or one heading there when the iteration
    # stopped short (its H falls at most tenfold a step and the line search slows it).
    low = np.where(status == Status.OK, SLACK_FRACTION, SLACK_UNCONVERGED)[:, None] * F[:, None]
    slack = (H <= low).any(axis=1) & (status != Status.NON_FINITE)
    status[slack] = Status.SLACK
    L0 = rho - s * alpha[:, None]
    return dict(
        p=p,
        R=R,
        alpha=alpha,
        H=H,
        V=V,
        L0=L0,
        w=w,
        status=status,
        iterations=iterations,
        span_residual=np.abs(res[:, : 2 * m]).max(axis=1),
        equilibrium_residual=np.abs(res[:, 2 * m :]).max(axis=1),
    )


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
