"""Elastic-cable dynamics of a rigid platform with an embedded pulley (NumPy reference).

A point mass (motion ``point`` or ``planar-point``) is the same model with every anchor at
its centre: its rotation stays at rest and only the translation moves (:func:`body_inertia`).

The model (derived in ``docs/simulation.md``):

- State ``y`` (15,): centre-of-mass position ``x_c`` (3, F0), unit quaternion ``q`` (4,
  ``[w, x, y, z]``, body to base), centre-of-mass velocity ``v`` (3, F0), angular velocity
  ``w_b`` (3, **body frame** F1), pulley angle ``alpha`` relative to the platform and its
  rate (2). P, the platform's reference point, is ``x_c - R c``.
- Branch ``i`` runs from the exit ``a_i`` to the anchor ``x_c + R (b_i - c)``; its length is
  ``l_i``. Its free (unstretched) length is ``L_i = rho_i(t) - e_i r_p alpha``: the drums pay
  out ``rho_i`` and the pulley moves cable between the loop's branches (``e = -1, +1``;
  zero stretch gives back the rigid model ``rho_i = l_i + e_i r_p alpha`` of design §4).
- Over a swivel pulley at the exit (docs/cable-models.md), ``l_i`` is the routed length
  ``r beta + L_f`` (the cable slides over the wheel: one tension along the wrap and the free
  segment) and ``u_i`` the unit free segment from the tangent point, the gradient of ``l_i``
  in the anchor point, so that the equations below hold unchanged; a branch whose routed
  geometry is degenerate has ``u_i = 0``.
- Stretch ``s_i = l_i - L_i``. Elastic potential ``V_i = EA s_i^2 / (2 L_i)`` for
  ``s_i > 0`` and 0 otherwise (a slack branch stores nothing). Tension
  ``tau_i = max(0, EA s_i / L_i + (c_i / L_i) ds_i/dt)`` when ``s_i > 0``, else 0
  (Kelvin-Voigt, unilateral: damping cannot make a branch push). ``c_i`` is the robot's
  ``damping`` (c L, N s).
- Generalised forces, from ``-dV/dq`` and the damping: each branch pulls the platform at its
  anchor (the eyelet) with ``-tau_i u_i``; on the pulley coordinate
  ``Q_alpha = -sum_i e_i r_p (tau_i + tau_i eps_i / 2)`` with ``eps_i = s_i / L_i``, i.e.
  ``r_p (tau_1 - tau_2)`` to first order in the strain (eps ~ 2e-4). The ``eps / 2`` term is
  the strain energy carried by the cable that the pulley moves from one branch to the other;
  keeping it makes the model exactly conservative, so that the static equilibrium is the
  minimum of the potential energy and the energy test is exact. The pulley torque is internal
  between pulley and platform: it appears only in the relative coordinate alpha (Lagrange's
  equations with the relative angle), never as an external moment on the platform.
- Kinetic energy ``T = m |v|^2 / 2 + w_b^T I_b w_b / 2 + I_p (n . w_b + alpha_dot)^2 / 2``
  with ``I_b`` the platform's inertia about its centre of mass (F1) and ``I_p`` the pulley's
  axial inertia, ``n`` its axis in F1. Equations (body frame), with the rotor's spin
  ``h = I_p (n . w_b + alpha_dot)``::

      m dv/dt        = sum_i -tau_i u_i + m g
      dh/dt          = Q_alpha      (+ gamma - f alpha_dot in Q_alpha)
      I_b dw_b/dt    = M_b - n Q_alpha - w_b x (I_b w_b + h n)
      d2alpha/dt2    = Q_alpha / I_p - n . dw_b/dt
      dq/dt          = q (x) [0, w_b] / 2

  ``M_b`` is the moment of the eyelet forces about the centre of mass, in F1. A pulley load
  ``gamma`` of the ``platform`` form (design §5, exchanged between pulley and platform) enters
  ``Q_alpha`` only; of the ``environment`` form it also adds ``gamma n`` to ``M_b``.

Only this module and :mod:`cablekit.simulation.kernels` (the compiled twin, tested against
it) evaluate the right-hand side; with catenary branches (``cable_model="catenary"``) the
branch forces are those of :mod:`cablekit.simulation.catenary` and the compiled twin
:mod:`cablekit.simulation.catenary_kernels`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, ShapeError
from ..kernels.pulley import exit_pulley_geometry, reference_directions
from ..kernels.reference import coordinate_extent, coordinate_floor
from ..model.robot import Robot
from ..spatial import quaternion_from_rotation, unit_quaternion_rotation
from .catenary import cable_state as catenary_state
from .catenary import catenary_parameters, check_catenary

__all__ = [
    "STATE_SIZE",
    "DynamicsModel",
    "Drive",
    "dynamics_model",
    "body_inertia",
    "quaternion_from_rotation",
    "rotation_from_quaternion",
    "state_from_pose",
    "pose_from_state",
    "cable_state",
    "rhs",
    "energy",
]

STATE_SIZE = 15
"""x_c (3), q (4), v (3), w_b (3), alpha, alpha_dot."""


@dataclass(frozen=True, eq=False)
class DynamicsModel:
    """The arrays of one robot that the dynamics need (SI units).

    Attributes
    ----------
    robot : Robot
        The (actual, possibly perturbed) robot.
    exit_points : ndarray (m, 3)
        a_i in F0 (m).
    anchors : ndarray (m, 3)
        Anchors relative to the centre of mass, ``b_i - c`` in F1 (m).
    center_of_mass : ndarray (3,)
        c in F1 (m).
    stiffness : ndarray (m,)
        EA (N).
    damping : ndarray (m,)
        c_i = damping coefficient times length (N s).
    loop_term : ndarray (m,)
        ``e_i r_p`` (m/rad).
    mass : float
    inertia, inertia_inv : ndarray (3, 3)
        Platform inertia about the centre of mass in F1 and its inverse (kg m^2).
    pulley_inertia : float
        I_p (kg m^2); 0 without a pulley.
    pulley_friction : float
        Viscous friction of the pulley bearing (N m s/rad).
    pulley_axis : ndarray (3,)
        n in F1.
    has_pulley : bool
    gravity : ndarray (3,)
    gamma : float
        Constant pulley load (N m).
    environment_load : bool
        True for the ``environment`` pulley-load form (the load also acts on the platform).
    exit_pulleys : tuple or None
        ``(radius (m,), unit axis (m, 3), reference directions (m, 3), max_wrap (m,),
        coordinate extent)`` of the swivel pulleys at the exits
        (:func:`cablekit.kernels.routing.pulley_branch`); None for straight branches.
    catenary : tuple or None
        ``(w (m,), up (3,))``: the weight per length (N/m) and the unit vertical of catenary
        branches (:mod:`cablekit.simulation.catenary`); None for the straight spring.
    """

    robot: Robot
    exit_points: np.ndarray
    anchors: np.ndarray
    center_of_mass: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    loop_term: np.ndarray
    mass: float
    inertia: np.ndarray
    inertia_inv: np.ndarray
    pulley_inertia: float
    pulley_friction: float
    pulley_axis: np.ndarray
    has_pulley: bool
    gravity: np.ndarray
    gamma: float
    environment_load: bool
    exit_pulleys: tuple | None = None
    catenary: tuple | None = None

    @property
    def n_cables(self) -> int:
        return self.exit_points.shape[0]

    def kernel_arrays(self) -> tuple:
        """The parameters in the order the compiled kernel takes them."""
        return (
            np.ascontiguousarray(self.exit_points),
            np.ascontiguousarray(self.anchors),
            np.ascontiguousarray(self.stiffness),
            np.ascontiguousarray(self.damping),
            np.ascontiguousarray(self.loop_term),
            float(self.mass),
            np.ascontiguousarray(self.inertia),
            np.ascontiguousarray(self.inertia_inv),
            float(self.pulley_inertia),
            float(self.pulley_friction),
            np.ascontiguousarray(self.pulley_axis),
            bool(self.has_pulley),
            np.ascontiguousarray(self.gravity),
            float(self.gamma),
            bool(self.environment_load),
            self.exit_pulleys,
        )


def _check_nonnegative(values, name: str, *, strict: bool) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    bad = ~np.isfinite(a) | ((a <= 0) if strict else (a < 0))
    if np.any(bad):
        i = int(np.flatnonzero(np.atleast_1d(bad))[0])
        what = "positive" if strict else "non-negative"
        raise InputError(
            f"{name}[{i}]: expected a {what} finite number, got {np.atleast_1d(a)[i]!r}"
        )
    return a


def dynamics_model(
    robot: Robot,
    *,
    gamma: float = 0.0,
    pulley_load: str | None = None,
    cable_model: str = "straight",
):
    """Collect and validate the dynamic parameters of a robot.

    Parameters
    ----------
    robot : Robot
    gamma : float, optional
        Constant pulley load (N m).
    pulley_load : {'platform', 'environment'}, optional
        Default: the robot's ``pulley_load``.
    cable_model : {'straight', 'elastic', 'catenary'}
        The branches' model: the straight spring (``straight`` and ``elastic`` alike: the
        simulation's cables are always elastic) or the elastic catenary
        (:mod:`cablekit.simulation.catenary`); None: the robot's.

    Returns
    -------
    DynamicsModel

    Raises
    ------
    InputError
        Negative or zero stiffness, negative damping or friction, non-positive mass or a
        non-positive-definite inertia.
    """
    robot.require("the elastic simulation", "stiffness")
    catenary = None
    if cable_model != "straight":
        if check_catenary(robot, cable_model) == "catenary":
            catenary = catenary_parameters(robot)
    if robot.is_rigid_body:
        robot.require("the elastic simulation", "inertia")
    ea = _check_nonnegative(robot.stiffness, "stiffness", strict=True)
    c = _check_nonnegative(robot.damping, "damping", strict=False)
    mass = float(robot.mass)
    if not np.isfinite(mass) or mass <= 0:
        raise InputError(f"mass: expected a positive mass (kg), got {mass!r}")
    inertia = body_inertia(robot)
    if not np.all(np.isfinite(inertia)) or np.any(np.linalg.eigvalsh(inertia) <= 0):
        raise InputError("inertia: expected a symmetric positive-definite 3 x 3 matrix")
    load = robot.pulley_load if pulley_load is None else pulley_load
    if load not in ("platform", "environment"):
        raise InputError(f"pulley_load: expected 'platform' or 'environment', got {load!r}")
    gamma = float(gamma)
    if not np.isfinite(gamma):
        raise InputError(f"gamma: expected a finite pulley load (N m), got {gamma!r}")
    com = np.asarray(robot.center_of_mass, dtype=float)
    if robot.pulley is not None:
        ip = float(robot.pulley.inertia)
        if not np.isfinite(ip) or ip <= 0:
            raise InputError(f"pulley.inertia: expected a positive inertia (kg m^2), got {ip!r}")
        friction = float(
            _check_nonnegative([robot.pulley.friction], "pulley.friction", strict=False)[0]
        )
        axis = np.asarray(robot.pulley.axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
    else:
        ip, friction, axis = 0.0, 0.0, np.array([0.0, 0.0, 1.0])
    return DynamicsModel(
        robot=robot,
        exit_points=np.asarray(robot.exit_points, dtype=float),
        anchors=np.asarray(robot.anchors, dtype=float) - com,
        center_of_mass=com,
        stiffness=ea,
        damping=c,
        loop_term=np.asarray(robot.loop_sign, dtype=float) * robot.pulley_radius,
        mass=mass,
        inertia=inertia,
        inertia_inv=np.linalg.inv(inertia),
        pulley_inertia=ip,
        pulley_friction=friction,
        pulley_axis=axis,
        has_pulley=robot.pulley is not None,
        gravity=np.asarray(robot.gravity, dtype=float),
        gamma=gamma,
        environment_load=load == "environment",
        exit_pulleys=_exit_pulleys(robot, np.asarray(robot.anchors, dtype=float) - com),
        catenary=catenary,
    )


def _exit_pulleys(robot: Robot, anchors):
    """The exit pulleys' arrays of :class:`DynamicsModel` (None without pulleys)."""
    if not robot.has_exit_pulleys:
        return None

    def c(a):
        return np.ascontiguousarray(a, dtype=float)

    return (
        c(robot.exit_pulley_radius),
        c(robot.exit_pulley_axis),
        c(reference_directions(robot.exit_pulley_axis)),
        c(robot.exit_pulley_max_wrap),
        float(coordinate_extent(robot.exit_points, anchors)),
    )


def body_inertia(robot: Robot) -> np.ndarray:
    """The inertia (3, 3) the equations of motion use (kg m^2, about the centre of mass, F1).

    A rigid platform's own. A point mass (motion ``point`` or ``planar-point``) has every
    anchor at its centre, so no cable exerts a moment on it: started without spin, its
    rotational coordinates stay at rest (the equations are exactly those of a translating
    mass, in its plane for a planar point), whatever inertia they are given. A unit inertia
    keeps the 6-DOF equations regular; no result depends on its value, and no inertia is
    asked of a point robot's file.

    Parameters
    ----------
    robot : Robot
    """
    if robot.is_rigid_body:
        return np.asarray(robot.inertia, dtype=float)
    return np.eye(3)


# ---------------------------------------------------------------------------- quaternions
def rotation_from_quaternion(q) -> np.ndarray:
    """Rotation matrices of quaternions ``[w, x, y, z]`` (normalised first).

    Parameters
    ----------
    q : array_like, shape (..., 4)

    Returns
    -------
    ndarray, shape (..., 3, 3)
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (4,):
        raise ShapeError(f"q: expected shape (..., 4), got {q.shape}")
    # Unchecked beyond the shape: states of a diverged run give non-finite matrices,
    # which the simulation reports by its status.
    return unit_quaternion_rotation(q / np.linalg.norm(q, axis=-1, keepdims=True))


def state_from_pose(
    model: DynamicsModel,
    position,
    rotation=None,
    alpha=0.0,
    *,
    velocity=None,
    angular_velocity=None,
    alpha_rate=0.0,
) -> np.ndarray:
    """A state vector from the pose of P (and optional rates).

    Parameters
    ----------
    position : array_like, shape (3,)
        P in F0 (m).
    rotation : array_like, shape (3, 3), optional
        Identity when omitted.
    alpha : float
    velocity : array_like, shape (3,), optional
        Velocity of the centre of mass in F0 (m/s).
    angular_velocity : array_like, shape (3,), optional
        In the **body** frame (rad/s).
    alpha_rate : float

    Returns
    -------
    ndarray, shape (15,)
    """
    p = np.asarray(position, dtype=float)
    if p.shape != (3,):
        raise ShapeError(f"position: expected shape (3,), got {p.shape}")
    R = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    y = np.zeros(STATE_SIZE)
    y[0:3] = p + R @ model.center_of_mass
    y[3:7] = quaternion_from_rotation(R)
    if velocity is not None:
        y[7:10] = velocity
    if angular_velocity is not None:
        y[10:13] = angular_velocity
    y[13] = alpha
    y[14] = alpha_rate
    return y


def pose_from_state(model: DynamicsModel, y) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position of P, rotation and alpha of states.

    Parameters
    ----------
    y : array_like, shape (..., 15)

    Returns
    -------
    position : ndarray (..., 3)
    rotation : ndarray (..., 3, 3)
    alpha : ndarray (...)
    """
    y = np.asarray(y, dtype=float)
    R = rotation_from_quaternion(y[..., 3:7])
    p = y[..., 0:3] - R @ model.center_of_mass
    return p, R, y[..., 13]


# ---------------------------------------------------------------------------- drive
@dataclass(frozen=True)
class Drive:
    """Paid-out lengths commanded by the drums, sampled uniformly in time.

    Between samples the lengths follow a cubic Hermite interpolant of ``rho`` and
    ``rho_rate`` (C1, exact for cubics), so the damping sees a continuous cable speed.
    Outside ``[t0, t0 + (T - 1) dt]`` the drums hold their end values (rate 0); at the first
    and the last sample the rate is the sample's (a pre-tensioned drive's first rate is not
    0: holding it at 0 there would make the first step's damping wrong by an error
    proportional to the step).

    Attributes
    ----------
    t0 : float
        Time of the first sample (s).
    dt : float
        Sample spacing (s).
    rho : ndarray (T, m)
        Paid-out lengths (m), branch order.
    rho_rate : ndarray (T, m)
        Their time derivatives (m/s).
    """

    t0: float
    dt: float
    rho: np.ndarray
    rho_rate: np.ndarray

    def __post_init__(self):
        rho = np.ascontiguousarray(np.atleast_2d(np.asarray(self.rho, dtype=float)))
        rate = np.ascontiguousarray(np.atleast_2d(np.asarray(self.rho_rate, dtype=float)))
        if rho.shape != rate.shape:
            raise ShapeError(f"rho_rate: expected shape {rho.shape}, got {rate.shape}")
        if not (np.all(np.isfinite(rho)) and np.all(np.isfinite(rate))):
            raise InputError("drive: expected finite cable lengths and rates")
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise InputError(f"drive.dt: expected a positive sample spacing (s), got {self.dt}")
        object.__setattr__(self, "rho", rho)
        object.__setattr__(self, "rho_rate", rate)

    @classmethod
    def constant(cls, rho) -> Drive:
        """Drums held still at paid-out lengths ``rho`` (m,)."""
        rho = np.asarray(rho, dtype=float)[None]
        return cls(0.0, 1.0, rho, np.zeros_like(rho))

    @property
    def end_time(self) -> float:
        return self.t0 + (self.rho.shape[0] - 1) * self.dt

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray]:
        """``rho(t)`` and ``rho_dot(t)``, each of shape (..., m) for times of shape (...)."""
        t = np.asarray(t, dtype=float)
        n = self.rho.shape[0]
        if n == 1:
            shape = t.shape + self.rho.shape[1:]
            return np.broadcast_to(self.rho[0], shape).copy(), np.zeros(shape)
        x = (t - self.t0) / self.dt
        before, after = x < 0, x > n - 1  # the samples themselves: their rates
        k = np.clip(np.floor(x).astype(int), 0, n - 2)
        u = np.clip(x - k, 0.0, 1.0)[..., None]
        h = self.dt
        p0, p1 = self.rho[k], self.rho[k + 1]
        m0, m1 = self.rho_rate[k] * h, self.rho_rate[k + 1] * h
        u2, u3 = u * u, u * u * u
        rho = (2 * u3 - 3 * u2 + 1) * p0 + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * p1
        rho = rho + (u3 - u2) * m1
        rate = (
            (6 * u2 - 6 * u) * p0
            + (3 * u2 - 4 * u + 1) * m0
            + (6 * u - 6 * u2) * p1
            + (3 * u2 - 2 * u) * m1
        ) / h
        rho = np.where(
            before[..., None], self.rho[0], np.where(after[..., None], self.rho[-1], rho)
        )
        rate = np.where((before | after)[..., None], 0.0, rate)
        return rho, rate


# ---------------------------------------------------------------------------- cables
@dataclass(frozen=True)
class CableState:
    """Per-branch quantities of states (batch shape ``...``, m branches).

    Attributes
    ----------
    unit_vectors : (..., m, 3)   u_i, from exit to anchor.
    lengths : (..., m)           l_i (m).
    free_lengths : (..., m)      L_i (m).
    stretch : (..., m)           s_i = l_i - L_i (m).
    stretch_rate : (..., m)      ds_i/dt (m/s).
    tensions : (..., m)          tau_i >= 0 (N).
    transport : (..., m)         tau_e eps / 2, the strain-energy transport term (N).
    lever : (..., m, 3)          R (b_i - c), anchor relative to the centre of mass in F0 (m).
    slack : (..., m) bool        tau_i == 0.
    """

    unit_vectors: np.ndarray
    lengths: np.ndarray
    free_lengths: np.ndarray
    stretch: np.ndarray
    stretch_rate: np.ndarray
    tensions: np.ndarray
    transport: np.ndarray
    lever: np.ndarray
    slack: np.ndarray


def cable_state(model: DynamicsModel, y, rho, rho_rate) -> CableState:
    """Branch lengths, stretches and tensions (vectorised over states).

    Parameters
    ----------
    y : array_like, shape (..., 15)
    rho, rho_rate : array_like, shape (..., m)
        Paid-out lengths and their rates (m, m/s).
    """
    if model.catenary is not None:
        return catenary_state(model, y, rho, rho_rate)[0]
    y = np.asarray(y, dtype=float)
    R = rotation_from_quaternion(y[..., 3:7])
    w = np.einsum("...ij,...j->...i", R, y[..., 10:13])  # angular velocity in F0
    lever = np.einsum("...ij,mj->...mi", R, model.anchors)
    if model.exit_pulleys is None:
        d = y[..., None, 0:3] + lever - model.exit_points
        length = np.linalg.norm(d, axis=-1)
        u = d / length[..., None]
    else:
        radius, axis, _, max_wrap, extent = model.exit_pulleys
        g = exit_pulley_geometry(
            y[..., None, 0:3] + lever,
            model.exit_points,
            axis,
            radius,
            max_wrap,
            floor=coordinate_floor(y[..., 0:3], extent),
        )
        length, u = g.lengths, g.free_unit
    vb = y[..., None, 7:10] + np.cross(w[..., None, :], lever)
    ldot = np.einsum("...mi,...mi->...m", u, vb)
    L = np.asarray(rho, dtype=float) - model.loop_term * y[..., None, 13]
    Ldot = np.asarray(rho_rate, dtype=float) - model.loop_term * y[..., None, 14]
    s = length - L
    sdot = ldot - Ldot
    taut = s > 0
    te = np.where(taut, model.stiffness * s / L, 0.0)
    tau = np.where(taut, np.maximum(0.0, te + model.damping * sdot / L), 0.0)
    transport = np.where(taut, 0.5 * te * s / L, 0.0)
    return CableState(u, length, L, s, sdot, tau, transport, lever, tau <= 0.0)


def rhs(model: DynamicsModel, t, y, drive: Drive) -> np.ndarray:
    """Time derivative of states, shape (..., 15) (see the module docstring).

    Parameters
    ----------
    t : float or array_like, shape (...)
    y : array_like, shape (..., 15)
    drive : Drive
    """
    y = np.asarray(y, dtype=float)
    if y.shape[-1:] != (STATE_SIZE,):
        raise ShapeError(f"y: expected shape (..., {STATE_SIZE}), got {y.shape}")
    rho, rate = drive.evaluate(np.broadcast_to(np.asarray(t, dtype=float), y.shape[:-1]))
    cs = cable_state(model, y, rho, rate)
    q = y[..., 3:7] / np.linalg.norm(y[..., 3:7], axis=-1, keepdims=True)
    R = rotation_from_quaternion(q)
    wb = y[..., 10:13]
    f_i = -cs.tensions[..., None] * cs.unit_vectors
    force = f_i.sum(axis=-2) + model.mass * model.gravity
    moment_w = np.cross(cs.lever, f_i).sum(axis=-2)
    n = model.pulley_axis
    if model.has_pulley:
        q_alpha = -np.einsum("m,...m->...", model.loop_term, cs.tensions + cs.transport)
        q_alpha = q_alpha + model.gamma - model.pulley_friction * y[..., 14]
        if model.environment_load:
            moment_w = moment_w + model.gamma * np.einsum("...ij,j->...i", R, n)
        h = model.pulley_inertia * (wb @ n + y[..., 14])
    else:
        q_alpha = np.zeros(y.shape[:-1])
        h = np.zeros(y.shape[:-1])
    moment_b = np.einsum("...ji,...j->...i", R, moment_w)
    Iw = wb @ model.inertia.T
    gyro = np.cross(wb, Iw + h[..., None] * n)
    wdot = (moment_b - q_alpha[..., None] * n - gyro) @ model.inertia_inv.T
    out = np.empty_like(y)
    out[..., 0:3] = y[..., 7:10]
    w0, x, yy, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    a, b, c = wb[..., 0], wb[..., 1], wb[..., 2]
    out[..., 3] = 0.5 * (-x * a - yy * b - z * c)
    out[..., 4] = 0.5 * (w0 * a + yy * c - z * b)
    out[..., 5] = 0.5 * (w0 * b + z * a - x * c)
    out[..., 6] = 0.5 * (w0 * c + x * b - yy * a)
    out[..., 7:10] = force / model.mass
    out[..., 10:13] = wdot
    out[..., 13] = y[..., 14]
    if model.has_pulley:
        out[..., 14] = q_alpha / model.pulley_inertia - wdot @ n
    else:
        out[..., 14] = 0.0
    return out


def energy(model: DynamicsModel, y, rho) -> np.ndarray:
    """Total mechanical energy (kinetic + gravity + elastic) of states (J), shape (...).

    With catenary branches the elastic part is the catenaries' potential, their strain and
    their weight at absolute heights (:mod:`cablekit.simulation.catenary`).

    Parameters
    ----------
    y : array_like, shape (..., 15)
    rho : array_like, shape (..., m)
        Paid-out lengths (m).
    """
    y = np.asarray(y, dtype=float)
    cs = cable_state(model, y, rho, np.zeros_like(np.asarray(rho, dtype=float)))
    wb = y[..., 10:13]
    kin = 0.5 * model.mass * np.einsum("...i,...i->...", y[..., 7:10], y[..., 7:10])
    kin = kin + 0.5 * np.einsum("...i,ij,...j->...", wb, model.inertia, wb)
    if model.has_pulley:
        kin = kin + 0.5 * model.pulley_inertia * (wb @ model.pulley_axis + y[..., 14]) ** 2
    grav = -model.mass * (y[..., 0:3] @ model.gravity)
    if model.catenary is not None:
        # The catenaries' strain and weight (absolute heights), cablekit.simulation.catenary.
        from .catenary import cable_state as catenary_state

        elastic = catenary_state(model, y, rho, np.zeros_like(cs.free_lengths))[1].energy.sum(-1)
    else:
        s = np.maximum(cs.stretch, 0.0)
        elastic = (0.5 * model.stiffness * s * s / cs.free_lengths).sum(axis=-1)
    work = 0.0
    if model.has_pulley and model.gamma != 0.0 and not model.environment_load:
        # A constant pulley load of the platform form is conservative: potential -gamma alpha.
        work = -model.gamma * y[..., 13]
    return kin + grav + elastic + work
