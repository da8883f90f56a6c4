"""Wrench matrix, external wrenches and cable tensions (batched over poses).

Equilibrium of the platform and the pulley: ``W tau + w_e = 0`` with ``W = -J^T``
restricted to the rows of the static model (design section 5):

- ``full``: the platform's force and moment rows and the pulley row (7 x m for the CDSMG);
- ``translational``: the force rows and the pulley row (the orientation is assumed held).

External wrench ``w_e = [m g; m (R c) x g; gamma_e]``; with the ``environment`` pulley-load
mode, ``gamma_e R axis`` is also added to the moment rows.

Tension solvers, all with one signature and a :class:`TensionResult`:

- ``exact``: square W, ``tau = -W^-1 w_e`` (erratum 7: the paper drops the sign);
- ``closed-form``: Pott, Bruckmann, Mikelsons (2009) improved closed form,
  ``tau = tau_mean - W^+ (w_e + W tau_mean)``, for redundant W;
- ``qp``: the minimum-norm tensions within bounds, min ||tau||^2 s.t. W tau = -w_e,
  tau_min <= tau <= tau_max (unique; exact: the Goldfarb-Idnani dual active-set method in
  the compiled kernel, a primal active-set method from a HiGHS start in the NumPy
  reference);
- ``min-1-norm``, ``min-inf-norm``, ``max-margin``: the least total tension, the least
  largest tension, the largest smallest margin to the limits (LPs: a bounded simplex in the
  kernel, HiGHS in the reference), each with the minimum 2-norm tie-break on the LP's
  optimal face, so that the tensions are unique;
- ``auto``: ``exact`` for square W, ``qp`` otherwise.

The criteria are stated in :mod:`cablekit.distributions` (with their optimality checkers);
docs/tensions.md compares them.

Every per-pose solve goes through :func:`cablekit.kernels.solve.solve_one` (compiled) or its
NumPy twin here, with the statuses of :class:`cablekit.kernels.status.Status`.

Degenerate input policy: a singular W (or a degenerate branch) gives ``feasible = False``
with ``status = 'singular'`` and NaN-free tensions (zeros), never an exception; a number
that overflows (a platform of 1e308 kg) gives ``status = 'non-finite'`` and zero tensions.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .distributions import lp_reference, min_norm_reference
from .errors import InputError, ShapeError
from .kernels.reference import (
    coordinate_extent,
    coordinate_floor,
    finish_poses,
    wrench_from_jacobian,
)
from .kernels.reference import reciprocal_condition as _rcond
from .kernels.reference import wrench_matrix as core_wrench_matrix
from .kernels.status import Status
from .kernels.status import labels as status_labels
from .kernels.tolerances import (
    BOUND_ATOL,
    GRAM_PIVOT_RTOL,
    GRAM_RESIDUAL_RTOL,
    SINGULAR_RCOND,
    bound_tolerance,
)
from .kinematics.branches import _pulleys, check_position, pose_rotation
from .kinematics.inverse import _flat
from .kinematics.jacobians import jacobian
from .model.robot import Robot
from .results import Result, batch_records, jsonable, new_axes, plot_per_cable
from .spatial import as_vectors, require_finite
from .transmission import motor_torques_from_tensions, refuse_motor_limits, torque_matrix

__all__ = [
    "SINGULAR_TOLERANCE",
    "TENSION_METHODS",
    "TensionOptions",
    "TensionResult",
    "wrench_matrix",
    "external_wrench",
    "solve_tensions",
    "motor_torques",
    "tension_violations",
    "reciprocal_condition",
]

TENSION_METHODS = ("auto", "exact", "closed-form", "qp", "min-1-norm", "min-inf-norm", "max-margin")
"""The ``method`` values of :func:`solve_tensions` (criteria in :mod:`cablekit.distributions`)."""

BACKENDS = ("auto", "numba", "numpy")
"""The ``backend`` values of :func:`solve_tensions`."""

SINGULAR_TOLERANCE = SINGULAR_RCOND
"""Reciprocal condition number below which W is singular
(:data:`cablekit.kernels.tolerances.SINGULAR_RCOND`)."""


def wrench_matrix(robot: Robot, position, rotation=None, *, model: str | None = None) -> np.ndarray:
    """Wrench matrix ``W = -J^T`` on the rows of a static model.

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    rotation : array_like, shape (..., 3, 3), optional
    model : {'full', 'translational'}, optional
        Default: the robot's static model.

    Returns
    -------
    ndarray, shape (..., n, m)
        n = len(robot.wrench_rows(model)).
    """
    return wrench_from_jacobian(jacobian(robot, position, rotation), robot.wrench_rows(model))


def external_wrench(
    robot: Robot,
    rotation=None,
    *,
    gamma=0.0,
    wrench=None,
    pulley_load: str | None = None,
    model: str | None = None,
    gravity: bool = True,
) -> np.ndarray:
    """External wrench on the platform and the pulley, on the rows of a static model.

    Parameters
    ----------
    robot : Robot
    rotation : array_like, shape (..., 3, 3), optional
        Platform orientation (moves the centre of mass and the pulley axis).
    gamma : array_like, shape (...), optional
        Moment on the pulley, gamma_e (N m).
    wrench : array_like, shape (..., 6), optional
        Added force and moment about P, in F0 (N, N m).
    pulley_load : {'platform', 'environment'}, optional
        Default: the robot's mode.
    model : {'full', 'translational'}, optional
    gravity : bool
        Include the platform's weight.

    Returns
    -------
    ndarray, shape (..., n)
    """
    mode = robot.pulley_load if pulley_load is None else pulley_load
    if mode not in ("platform", "environment"):
        raise InputError(f"pulley_load: expected 'platform' or 'environment', got {mode!r}")
    g = require_finite(np.asarray(gamma, dtype=float), "gamma")
    R = None if rotation is None else require_finite(np.asarray(rotation, dtype=float), "rotation")
    if R is not None and R.shape[-2:] != (3, 3):
        raise ShapeError(f"rotation: expected shape (..., 3, 3), got {R.shape}")
    shape = g.shape
    if R is not None:
        shape = np.broadcast_shapes(shape, R.shape[:-2])
    if wrench is not None:
        wrench = require_finite(as_vectors(wrench, "wrench", 6), "wrench")
        shape = np.broadcast_shapes(shape, wrench.shape[:-1])
    w = np.zeros(shape + (7,))
    if gravity:
        w[..., 0:3] = robot.mass * robot.gravity
        c = robot.center_of_mass if R is None else R @ robot.center_of_mass
        w[..., 3:6] = robot.mass * np.cross(c, robot.gravity)
    if wrench is not None:
        w[..., 0:6] += wrench
    if robot.has_loop:
        w[..., 6] = g
        if mode == "environment":
            axis = robot.pulley.axis if R is None else R @ robot.pulley.axis
            w[..., 3:6] += g[..., None] * axis
    elif np.any(g != 0):
        raise InputError(f"gamma: {robot.name} has no pulley, so gamma must be 0")
    return w[..., list(robot.wrench_rows(model))]


@dataclass(frozen=True)
class TensionResult(Result):
    """Cable tensions for a batch of poses (batch shape ``...``).

    Follows the result protocol of :mod:`cablekit.results`.

    Attributes
    ----------
    tensions : ndarray (..., m)
        N, branch order (zeros where singular or non-finite).
    feasible : ndarray (...) of bool
        Equilibrium reached with every tension within its limits: ``status == 'ok'``.
        The protocol's ``ok`` under its statics name (``ok`` is the same array).
    status : ndarray (...) of str
        Labels of :class:`cablekit.kernels.status.Status`: ``ok``, ``out-of-bounds``
        (equilibrium only outside the limits), ``singular`` (W rank-deficient or a branch
        degenerate), ``infeasible`` (no tensions within the limits balance the wrench: QP)
        or ``non-finite`` (a number overflowed).
    margin : ndarray (...)
        Smallest distance of a tension to its limits (N); negative when violated.
    residual : ndarray (...)
        |W tau + w_e| (N, N m).
    method : str
    motor_torques : ndarray (..., k) or None
        Gamma = T^T (r_w tau) (N m); None when the robot file gives no drum radius.
    message : str
    cable_names, motor_names : tuple of str
        Branch and motor names (labels of tables and plots; empty when not known).
    """

    tensions: np.ndarray
    feasible: np.ndarray
    status: np.ndarray
    margin: np.ndarray
    residual: np.ndarray
    method: str
    motor_torques: np.ndarray | None
    message: str = field(default="")
    cable_names: tuple[str, ...] = ()
    motor_names: tuple[str, ...] = ()

    @property
    def ok(self) -> np.ndarray:
        """Per pose: equilibrium within every limit (``status == 'ok'``), shape (...)."""
        return self.feasible

    def to_dict(self) -> dict:
        """Batched arrays as nested lists: ``tensions`` (N), ``motor_torques`` (N m; null
        without a drum radius), ``feasible``, ``ok``, ``status``, ``margin`` (N),
        ``residual``, ``method``, ``message``, ``cable_names``, ``motor_names``."""
        return jsonable(self._data())

    def _data(self) -> dict:
        return {
            "tensions": self.tensions,
            "motor_torques": self.motor_torques,
            "feasible": self.feasible,
            "ok": self.ok,
            "status": self.status,
            "margin": self.margin,
            "residual": self.residual,
            "method": self.method,
            "message": self.message,
            "cable_names": list(self.cable_names),
            "motor_names": list(self.motor_names),
        }

    def records(self) -> list[dict]:
        """One JSON-ready dict per pose (C order), the keys of :meth:`to_dict` less the
        names."""
        data = self._data()
        del data["cable_names"], data["motor_names"]
        return batch_records(data, self.feasible.shape)

    def plot(self, ax=None):
        """Tensions per branch (N): bars for one pose, one line per branch over the poses.

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="TensionResult.plot")
        return plot_per_cable(
            ax,
            self.tensions,
            self.cable_names,
            ylabel="tension (N)",
            title=f"tensions ({self.method}): {self.message}",
            colors=["C0" if self.feasible.reshape(-1)[0] else "C3"],
        )


def tension_violations(robot: Robot, tensions, *, atol: float = BOUND_ATOL) -> list[dict]:
    """The violated tension and motor-torque bounds of one pose.

    Parameters
    ----------
    robot : Robot
    tensions : array_like, shape (m,)
        Branch tensions (N).
    atol : float
        Tolerance (N, N m) within which a bound counts as met.

    Returns
    -------
    list of dict
        Each with ``kind`` (``tension_min``, ``tension_max``, ``motor_torque``), ``name``,
        ``value`` and ``limit``.
    """
    t = np.asarray(tensions, dtype=float)
    if t.shape != (robot.n_cables,):
        raise ShapeError(f"tensions: expected shape ({robot.n_cables},), got {t.shape}")
    out = []
    lo, hi = robot.tension_limits[:, 0], robot.tension_limits[:, 1]
    for i, name in enumerate(robot.cable_names):
        if t[i] < lo[i] - atol:
            out.append(
                {"kind": "tension_min", "name": name, "value": float(t[i]), "limit": float(lo[i])}
            )
        if t[i] > hi[i] + atol:
            out.append(
                {"kind": "tension_max", "name": name, "value": float(t[i]), "limit": float(hi[i])}
            )
    if not robot.has_drum_radius:
        # No radius, no torques; solve_tensions refuses motor torque limits without one.
        return out
    torque = motor_torques_from_tensions(robot, t)
    for k, name in enumerate(robot.motor_names):
        lim = robot.motor_torque_limit[k]
        if abs(torque[k]) > lim + atol:
            out.append(
                {
                    "kind": "motor_torque",
                    "name": name,
                    "value": float(torque[k]),
                    "limit": float(lim),
                }
            )
    return out


def reciprocal_condition(W) -> np.ndarray:
    """Reciprocal condition number of wrench matrices, as the singularity test uses it.

    ``1 / (|R|_1 |R^-1|_1)`` with R the triangular factor of the QR factorisation
    ``W^T = Q R`` (for square and redundant W alike, so that the condition number is not
    squared, as it would be in ``W W^T``). Within a factor n of the 2-norm value
    ``s_min / s_max``; 0 when singular or not finite. The compiled kernels compute the same
    quantity (:mod:`cablekit.kernels.tolerances`).

    Parameters
    ----------
    W : array_like, shape (..., n, m), n <= m

    Returns
    -------
    ndarray, shape (...)
    """
    return _rcond(W)


def _closed_form_one(W, w, lo, hi, tol):
    """Improved closed-form method (Pott, Bruckmann, Mikelsons 2009), one pose.

    Returns (tau, in_bounds); ``tol`` the bound tolerance. NumPy reference of the compiled
    kernel (:func:`cablekit.kernels.solve.solve_one`).
    """
    n, m = W.shape
    free = np.ones(m, dtype=bool)
    tau = 0.5 * (lo + hi)
    best = tau.copy()
    w_eff = np.array(w, dtype=float)
    while True:
        Wf = W[:, free]
        tm = 0.5 * (lo[free] + hi[free])
        G = Wf @ Wf.T
        ev = np.linalg.eigvalsh(G)
        if ev[0] <= GRAM_PIVOT_RTOL * max(ev[-1], 1e-300):
            return best, False
        rhs = w_eff + Wf @ tm
        lam = np.linalg.solve(G, rhs)
        # Same rank test as the kernel: the normal equations' residual.
        if np.abs(G @ lam - rhs).max() > GRAM_RESIDUAL_RTOL * max(1.0, np.abs(rhs).max()):
            return best, False
        tau[free] = tm - Wf.T @ lam
        viol = np.where(free, np.maximum(lo - tau, tau - hi), -np.inf)
        i = int(np.argmax(viol))
        if viol[i] <= tol:
            return tau, True
        if free.sum() == n:
            return tau, False
        best = tau.copy()
        bound = lo[i] if tau[i] < lo[i] else hi[i]
        free[i] = False
        tau[i] = bound
        w_eff = w_eff + W[:, i] * bound


_BACKENDS = BACKENDS
NUMBA_MIN_BATCH = 64
"""Batches at least this large use the compiled kernels when ``backend='auto'``."""


def _c(a, dtype=float) -> np.ndarray:
    """A writable C-contiguous array (one array type per kernel argument: no recompiles)."""
    return np.require(a, dtype=dtype, requirements=["C", "W"])


def _numpy_tensions(flatW, flatw, lo, hi, method, todo):
    """Tensions and statuses of the poses ``todo`` (the NumPy reference of solve_one)."""
    N, n, m = flatW.shape
    tau = np.zeros((N, m))
    status = np.zeros(N, dtype=np.int8)
    tol = bound_tolerance(lo, hi)
    if method == "exact":
        if todo.any():
            with np.errstate(all="ignore"):
                tau[todo] = -np.linalg.solve(flatW[todo], flatw[todo][..., None])[..., 0]
        inb = np.all((tau >= lo - tol) & (tau <= hi + tol), axis=-1)
        status[todo & ~inb] = Status.OUT_OF_BOUNDS
    elif method == "closed-form":
        for k in np.flatnonzero(todo):
            tau[k], good = _closed_form_one(flatW[k], flatw[k], lo, hi, tol)
            if not good:
                status[k] = Status.OUT_OF_BOUNDS
    else:
        # The QP and the LP distributions: statuses 0 ok, 1 infeasible, 2 singular, 3 the
        # iteration limit (cablekit.distributions).
        verdict = (Status.OK, Status.INFEASIBLE, Status.SINGULAR, Status.NOT_CONVERGED)
        for k in np.flatnonzero(todo):
            if method == "qp":
                t, _, _, code = min_norm_reference(flatW[k], flatw[k], lo, hi)
            else:
                t, _, code = lp_reference(method, flatW[k], flatw[k], lo, hi)
            tau[k] = t
            status[k] = verdict[code]
    bad = todo & ~np.isfinite(tau).all(axis=-1)
    status[bad] = Status.NON_FINITE
    tau[bad] = 0.0
    return tau, status


@dataclass(frozen=True)
class TensionOptions:
    """How :func:`solve_tensions` distributes the tensions: the settings of one solve,
    checked once when made and passed as one object.

    Attributes
    ----------
    method : str
        One of :data:`TENSION_METHODS`: ``auto`` (``exact`` for a square wrench matrix, the
        minimum-norm ``qp`` otherwise), ``exact``, ``closed-form``, ``qp``, ``min-1-norm``,
        ``min-inf-norm``, ``max-margin`` (criteria in :mod:`cablekit.distributions`).
    backend : {'auto', 'numba', 'numpy'}
        The compiled kernel, the NumPy reference, or the compiled one for batches of at
        least :data:`NUMBA_MIN_BATCH` poses.
    model : {'full', 'translational'} or None
        Static model; None: the robot's.
    pulley_load : {'platform', 'environment'} or None
        How the pulley's load acts; None: the robot's.
    """

    method: str = "auto"
    backend: str = "auto"
    model: str | None = None
    pulley_load: str | None = None

    def __post_init__(self):
        checks = (
            ("method", TENSION_METHODS),
            ("backend", BACKENDS),
            ("model", (None, "full", "translational")),
            ("pulley_load", (None, "platform", "environment")),
        )
        for name, allowed in checks:
            value = getattr(self, name)
            if not isinstance(value, str | None) or value not in allowed:
                raise InputError(f"{name}: expected one of {list(allowed)}, got {value!r}")


def solve_tensions(
    robot: Robot,
    position,
    *,
    rotation=None,
    rpy=None,
    gamma=0.0,
    wrench=None,
    pulley_load: str | None = None,
    model: str | None = None,
    method: str = "auto",
    backend: str = "auto",
    options: TensionOptions | None = None,
) -> TensionResult:
    """Cable tensions balancing the external wrench at poses.

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3) (m)
    rotation : array_like, shape (..., 3, 3), optional
    rpy : array_like, shape (..., 3), optional
        Roll, pitch, yaw (rad).
    gamma : array_like, shape (...), optional
        Pulley moment gamma_e (N m).
    wrench : array_like, shape (..., 6), optional
        Added external force and moment about P (N, N m).
    pulley_load : {'platform', 'environment'}, optional
    model : {'full', 'translational'}, optional
    method : {'auto', 'exact', 'closed-form', 'qp', 'min-1-norm', 'min-inf-norm', 'max-margin'}
        The tension distribution (module docstring; criteria in
        :mod:`cablekit.distributions`). ``auto``: ``exact`` for a square W, ``qp`` (the
        unique minimum-norm tensions within the limits) otherwise.
    backend : {'auto', 'numba', 'numpy'}
        ``numba``: the compiled kernel (:mod:`cablekit.kernels.tensions`), parallel over
        poses (the QP of each pose warm-started from the previous pose's active set);
        ``numpy``: the reference implementation (per pose: HiGHS and a primal active-set
        QP for ``qp`` and the LP distributions); ``auto``: numba for batches of at least
        :data:`NUMBA_MIN_BATCH` poses.
    options : TensionOptions, optional
        ``pulley_load``, ``model``, ``method`` and ``backend`` as one object (instead of
        the keywords: giving both is an error).

    Returns
    -------
    TensionResult
        ``status`` is ``ok``, ``out-of-bounds`` (exact / closed-form: the equilibrium
        tensions leave the limits, or a motor torque exceeds its limit), ``infeasible``
        (qp and the LP distributions: no tensions within the limits balance the wrench; the
        least-norm equilibrium is returned), ``singular`` or ``non-finite`` (a number
        overflowed: zero tensions), ``not-converged`` (an iteration limit; not seen);
        ``feasible`` is ``status == 'ok'`` (see :class:`cablekit.kernels.status.Status`).

    Notes
    -----
    There is no ``alpha`` parameter: W does not depend on the pulley angle (design section
    6), and a keyword that would be ignored is refused (``TypeError``) rather than accepted.

    Examples
    --------
    >>> import cablekit as ck
    >>> robot = ck.load_robot("cdsmg-b")
    >>> res = ck.solve_tensions(robot, [0.0, 0.0, 1.2], gamma=0.5)
    >>> [round(t, 2) for t in res.tensions]
    [6.26, 18.76, 27.14, 18.12, 14.21, 19.14, 20.11]
    """
    given = {"pulley_load": pulley_load, "model": model, "method": method, "backend": backend}
    if options is None:
        options = TensionOptions(**given)
    elif not isinstance(options, TensionOptions):
        raise InputError(f"options: expected a TensionOptions, got {type(options).__name__}")
    else:
        defaults = TensionOptions()
        both = [k for k, v in given.items() if v != getattr(defaults, k)]
        if both:
            raise InputError(
                f"options: give {', '.join(both)} in the TensionOptions or as keywords, not both"
            )
    pulley_load, model = options.pulley_load, options.model
    method, backend = options.method, options.backend
    p = check_position(robot, position)
    R = pose_rotation(robot, rotation, rpy)
    rows = list(robot.wrench_rows(model))
    n, m = len(rows), robot.n_cables
    gam = require_finite(np.asarray(gamma, dtype=float), "gamma")
    with np.errstate(over="ignore", invalid="ignore"):
        if R is None and wrench is None:
            # w_e = w_0 + gamma g: the kernel adds the pulley load pose by pose, so a batch
            # of pulley loads needs no (N, n) wrench array.
            we = external_wrench(robot, None, gamma=0.0, pulley_load=pulley_load, model=model)
            if robot.has_loop:
                gvec = external_wrench(
                    robot, None, gamma=1.0, pulley_load=pulley_load, model=model, gravity=False
                )
            else:
                if np.any(gam != 0):
                    raise InputError(f"gamma: {robot.name} has no pulley, so gamma must be 0")
                gvec = np.zeros(n)
            batch = np.broadcast_shapes(p.shape[:-1], gam.shape)
        else:
            we = external_wrench(
                robot, R, gamma=gamma, wrench=wrench, pulley_load=pulley_load, model=model
            )
            gam, gvec = np.zeros(()), np.zeros(n)
            batch = np.broadcast_shapes(
                p.shape[:-1], we.shape[:-1], () if R is None else R.shape[:-2]
            )
    if method == "auto":
        method = "exact" if n == m else "qp"
    if method == "exact" and n != m:
        raise InputError(
            f"method 'exact' needs a square wrench matrix; {robot.name} has {n} x {m} under "
            f"this static model: use 'qp' or 'closed-form'"
        )
    lo, hi = robot.tension_limits[:, 0], robot.tension_limits[:, 1]
    refuse_motor_limits(robot, "statics")
    G = torque_matrix(robot)
    N = int(np.prod(batch))
    use_numba = backend == "numba" or (backend == "auto" and N >= NUMBA_MIN_BATCH)
    flatp = _flat(p, batch + (3,)).reshape(N, 3)
    flatR = None if R is None else _flat(R, batch + (3, 3)).reshape(N, 3, 3)
    if use_numba:
        # Imported here: Numba's import (~0.5 s) is paid by the first compiled call, not by
        # `import cablekit`.
        from .kernels.solve import METHODS
        from .kernels.tensions import tensions_kernel

        tau = np.empty((N, m))
        code = np.empty(N, dtype=np.int8)
        residual = np.empty(N)
        margin = np.empty(N)
        torques = np.empty((N, robot.n_motors))
        routed = None
        if robot.has_exit_pulleys:
            # Imported here, as the kernel above: a compiled module (Numba's import).
            from .kernels.routing import pose_flags, routed_branches

            *_, unit, branch_status = routed_branches(
                flatp,
                flatR,
                robot.anchors,
                robot.exit_points,
                _pulleys(robot),
                coordinate_extent(robot.exit_points, robot.anchors),
            )
            routed = (unit, pose_flags(branch_status))
        tensions_kernel(
            flatp,
            np.zeros((1, 3, 3)) if flatR is None else flatR,
            flatR is not None,
            _c(robot.anchors),
            _c(robot.exit_points),
            _c(robot.loop_sign * robot.pulley_radius),
            coordinate_extent(robot.exit_points, robot.anchors),
            np.asarray(rows, dtype=np.int64),
            _c(we.reshape(1, n)) if we.ndim == 1 else _flat(we, batch + (n,)).reshape(N, n),
            _c(gam.reshape(1)) if gam.ndim == 0 else _flat(gam, batch).reshape(N),
            _c(gvec),
            _c(lo),
            _c(hi),
            METHODS[method],
            max(1, min(4096, -(-N // 16))),
            _c(G),
            _c(robot.motor_torque_limit),
            tau,
            code,
            residual,
            margin,
            torques,
            routed=routed,
        )
    else:
        with np.errstate(over="ignore", invalid="ignore"):
            if gam.ndim or np.any(gam != 0):
                we = we + gam[..., None] * gvec
            flatw = _flat(we, batch + (n,)).reshape(N, n)
        floor = coordinate_floor(flatp, coordinate_extent(robot.exit_points, robot.anchors))
        W, length, degenerate = core_wrench_matrix(
            flatp,
            flatR,
            robot.anchors,
            robot.exit_points,
            robot.loop_sign * robot.pulley_radius,
            rows,
            floor,
            _pulleys(robot),
        )
        W = np.broadcast_to(W, (N, n, m))
        finite = (
            np.isfinite(length).all(axis=-1)
            & np.isfinite(W).all(axis=(-1, -2))
            & np.isfinite(flatw).all(axis=-1)
        )
        singular = finite & (
            degenerate.any(axis=-1) | (reciprocal_condition(W) < SINGULAR_TOLERANCE)
        )
        tau, code = _numpy_tensions(W, flatw, lo, hi, method, finite & ~singular)
        code[singular] = Status.SINGULAR
        code[~finite] = Status.NON_FINITE
        tau, code, residual, margin, torques = finish_poses(
            W, flatw, tau, code, lo, hi, G, robot.motor_torque_limit
        )
    feasible = code == Status.OK
    nfeas = int(feasible.sum())
    return TensionResult(
        tensions=tau.reshape(batch + (m,)),
        feasible=feasible.reshape(batch),
        status=status_labels(code).reshape(batch),
        margin=margin.reshape(batch),
        residual=residual.reshape(batch),
        method=method,
        motor_torques=torques.reshape(batch + (robot.n_motors,)) if robot.has_drum_radius else None,
        message=f"{nfeas} of {N} poses feasible",
        cable_names=robot.cable_names,
        motor_names=robot.motor_names,
    )


def motor_torques(robot: Robot, tensions) -> np.ndarray:
    """Motor torques of the ideal transmission, shape (..., k) (N m).

    See :func:`cablekit.transmission.motor_torques_from_tensions`.

    Parameters
    ----------
    robot : Robot
    tensions : array_like, shape (..., m)
        Branch tensions (N).
    """
    return motor_torques_from_tensions(robot, tensions)
