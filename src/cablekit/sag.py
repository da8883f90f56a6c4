"""Cable models with stretch and sag: statics and inverse kinematics (docs/cable-models.md).

Three cable models (``statics.cable_model`` in the robot file, ``cable_model=`` per call):

- ``straight``: rigid, massless straight segments (every other analysis of cablekit);
- ``elastic``: straight segments stretched by their tension, ``L0 = l / (1 + tau / EA)``;
- ``catenary``: the elastic catenary (Irvine 1981; :mod:`cablekit.kernels.catenary`) of a
  cable of weight ``w = rho g`` per unstretched length and stiffness ``EA``, hanging in
  the vertical plane through its exit point A and its anchor B.

Statics with catenary cables (:func:`cable_statics`): the unknowns are the end forces
``(H_i, V_i)`` of every cable and the platform's equilibrium ``W(t) tau + w_e = 0``, where
``tau_i`` is the tension at the anchor end and ``t_i`` the cable's unit tangent there. The
redundancy is resolved by the chosen tension distribution (the ``method`` of
:func:`cablekit.solve_tensions`) applied to the catenaries' anchor-end directions, iterated
to a fixed point: start from the straight directions; solve the distribution with ``W(t)``;
find each cable's catenary through A and B with that anchor tension (which gives ``L0``);
take its tangent at B as the new ``t``; stop when ``t`` moves by less than
:data:`DIRECTION_TOLERANCE`. The anchor tensions are bounded by the tension limits in the
distribution, shifted per pose and cable by the exit-end tension minus the anchor-end one
(``-w z`` to first order, then exactly from the current catenary, updated with the
directions), so that at the fixed point the exit-end tensions, at the winches where the
limits are stated, meet the limits; they are checked at the end (``out-of-bounds``).
The compiled tension solvers take these per-pose limits as rows, all poses in one call;
the NumPy reference solves one pose per call.

Inverse kinematics with sag (:func:`sag_inverse_kinematics`): for a pose and the anchor
tensions (given, or those of the fixed point above), the unstretched length ``L0`` of each
cable, its tangent at the anchor and at the exit, and the paid-out length
``L0 + e_i r_p alpha``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .kernels.catenary import (
    CatenarySolution,
    catenary_end_tensions,
    solve_catenary_for_tension,
)
from .kernels.catenary_pulley import RoutedCatenary, free_spans, solve_routed_catenary
from .kernels.pulley import exit_pulley_geometry
from .kernels.reference import finish_poses, jacobian_rows, lever_arms, wrench_from_jacobian
from .kernels.status import Status
from .kernels.status import labels as status_labels
from .kernels.tolerances import SINGULAR_RCOND, bound_tolerance
from .kinematics.branches import _routed, check_position, pose_rotation
from .kinematics.inverse import _flat
from .model.robot import Robot
from .results import Result, batch_records, jsonable, new_axes, plot_per_cable
from .spatial import require_finite
from .statics import (
    NUMBA_MIN_BATCH,
    TENSION_METHODS,
    _numpy_tensions,
    external_wrench,
    solve_tensions,
)
from .statics import reciprocal_condition as _rcond
from .transmission import torque_matrix

__all__ = [
    "CABLE_MODELS",
    "DIRECTION_TOLERANCE",
    "CableStaticsResult",
    "cable_model_of",
    "cable_geometry",
    "cable_statics",
    "sag_inverse_kinematics",
]

CABLE_MODELS = ("straight", "elastic", "catenary")
"""The values of ``cable_model`` (``statics.cable_model`` in a robot file)."""

DIRECTION_TOLERANCE = 1e-10
"""The fixed point of the catenary statics stops when no anchor-end unit tangent moves by
more than this (rad, about): the equilibrium residual is then below ``tau_max`` times it."""

MAX_FIXED_POINT_ITERATIONS = 50
"""Fixed-point iterations at most (taut cables take 3 to 6: the sag angle is about
``w L0 / (2 tau)`` and changes little with the tensions)."""

G_STANDARD = 9.81


def cable_model_of(robot: Robot, cable_model: str | None = None) -> str:
    """The cable model of a call, checked against the robot.

    Parameters
    ----------
    robot : Robot
    cable_model : {'straight', 'elastic', 'catenary'}, optional
        Default: the robot's (``statics.cable_model``).

    Returns
    -------
    str

    Raises
    ------
    InputError
        An unknown model; ``elastic`` or ``catenary`` for cables without stiffness.
    """
    model = robot.cable_model if cable_model is None else cable_model
    if not isinstance(model, str) or model not in CABLE_MODELS:
        raise InputError(f"cable_model: expected one of {list(CABLE_MODELS)}, got {model!r}")
    if model != "straight":
        missing = np.flatnonzero(~np.isfinite(robot.stiffness))
        if missing.size:
            names = ", ".join(robot.cable_names[i] for i in missing[:5])
            raise InputError(
                f"cable_model: {model!r} needs the cables' stiffness EA (N), which "
                f"{robot.name} does not give for cable(s) {names}: add "
                "cable_defaults.stiffness (or stiffness per cable)"
            )
    return model


def _vertical_axis(robot: Robot) -> np.ndarray:
    g = np.asarray(robot.gravity, dtype=float)
    n = float(np.linalg.norm(g))
    if n == 0.0:
        return np.array([0.0, 0.0, 1.0])
    return -g / n


def cable_geometry(robot: Robot, position, rotation=None):
    """Each cable's vertical plane: spans and the plane's horizontal direction.

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    rotation : array_like, shape (..., 3, 3), optional

    Returns
    -------
    x : ndarray (..., m)
        Horizontal span from A_i to B_i (m), >= 0.
    z : ndarray (..., m)
        Span against gravity (m).
    horizontal : ndarray (..., m, 3)
        Unit horizontal direction from A_i towards B_i (any horizontal unit where x = 0).
    up : ndarray (3,)
        The unit vertical ``-g / |g|`` (``z`` of F0 without gravity).
    """
    p = np.asarray(position, dtype=float)
    up = _vertical_axis(robot)
    x, z, e = free_spans(
        robot.exit_points, p[..., None, :] + lever_arms(rotation, robot.anchors), up
    )
    return x, z, e, up


@dataclass(frozen=True)
class CableStaticsResult(Result):
    """Platform equilibrium with a cable model, per pose (batch shape ``...``).

    Attributes
    ----------
    cable_model : str
    method : str
        The tension distribution.
    tensions : ndarray (..., m)
        Tension at the anchor end B_i (N); zeros where the pose failed.
    exit_tensions : ndarray (..., m)
        Tension at the exit end A_i (N): the winch's load (equal to ``tensions`` for the
        straight and elastic models).
    unstretched_lengths : ndarray (..., m)
        L0 (m): the straight length for ``straight``, ``l / (1 + tau / EA)`` for
        ``elastic``, the catenary's for ``catenary``.
    straight_lengths : ndarray (..., m)
        The chords |B_i - A_i| (m).
    anchor_directions, exit_directions : ndarray (..., m, 3)
        Unit tangents of the cable at B_i and at A_i, pointing from A_i towards B_i: the
        cable pulls the platform with ``-tensions * anchor_directions``.
    horizontal_forces, vertical_forces : ndarray (..., m)
        H_i and V_i at the anchor end (N) (module :mod:`cablekit.kernels.catenary`).
    feasible : ndarray (...) of bool
        ``status == 'ok'``.
    status : ndarray (...) of str
        The tension solve's (``ok``, ``infeasible``, ``out-of-bounds``, ``singular``,
        ``non-finite``), ``out-of-bounds`` also when an exit tension leaves the limits,
        ``not-converged`` when the fixed point or a catenary solve did not converge.
    residual : ndarray (...)
        |W(t) tau + w_e| with the final anchor directions (N, N m).
    iterations : ndarray (...) of int
        Fixed-point iterations.
    message : str
    cable_names : tuple of str
    """

    cable_model: str
    method: str
    tensions: np.ndarray
    exit_tensions: np.ndarray
    unstretched_lengths: np.ndarray
    straight_lengths: np.ndarray
    anchor_directions: np.ndarray
    exit_directions: np.ndarray
    horizontal_forces: np.ndarray
    vertical_forces: np.ndarray
    feasible: np.ndarray
    status: np.ndarray
    residual: np.ndarray
    iterations: np.ndarray
    message: str = field(default="")
    cable_names: tuple[str, ...] = ()

    @property
    def ok(self) -> np.ndarray:
        """Per pose: equilibrium within every limit (``status == 'ok'``), shape (...)."""
        return self.feasible

    @property
    def length_change(self) -> np.ndarray:
        """``unstretched_lengths - straight_lengths`` (m), shape (..., m)."""
        return self.unstretched_lengths - self.straight_lengths

    def _data(self) -> dict:
        return {
            "cable_model": self.cable_model,
            "method": self.method,
            "tensions": self.tensions,
            "exit_tensions": self.exit_tensions,
            "unstretched_lengths": self.unstretched_lengths,
            "straight_lengths": self.straight_lengths,
            "anchor_directions": self.anchor_directions,
            "exit_directions": self.exit_directions,
            "horizontal_forces": self.horizontal_forces,
            "vertical_forces": self.vertical_forces,
            "feasible": self.feasible,
            "ok": self.ok,
            "status": self.status,
            "residual": self.residual,
            "iterations": self.iterations,
            "message": self.message,
            "cable_names": list(self.cable_names),
        }

    def to_dict(self) -> dict:
        """Batched arrays as nested lists (the attributes; lengths m, forces N)."""
        return jsonable(self._data())

    def records(self) -> list[dict]:
        """One JSON-ready dict per pose (C order), the keys of :meth:`to_dict` less the
        names and the model."""
        data = self._data()
        for k in ("cable_names", "cable_model", "method"):
            del data[k]
        return batch_records(data, self.feasible.shape)

    def plot(self, ax=None):
        """The length change ``L0 - chord`` per cable (mm): bars for one pose, lines over
        the poses.

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="CableStaticsResult.plot")
        d = 1e3 * self.length_change.reshape(-1, self.tensions.shape[-1])
        return plot_per_cable(
            ax,
            d,
            self.cable_names,
            ylabel="L0 - straight length (mm)",
            title=f"{self.cable_model} cables: {self.message}",
        )


def solve_distribution(W, w, lo, hi, method, G, tlim, *, compiled: bool):
    """Tensions of N poses from their wrench matrices, by the statics' engines.

    Parameters
    ----------
    W : ndarray, shape (N, n, m)
    w : ndarray, shape (N, n)
        External wrenches (N, N m).
    lo, hi : ndarray, shape (m,) or (N, m)
        Tension limits (N), for every pose or per pose (the compiled kernels take rows of
        limits in one call; the NumPy reference solves one pose per call).
    method : str
        A concrete method of :data:`cablekit.statics.TENSION_METHODS` (not ``auto``).
    G : ndarray, shape (k, m)
        Motor torque per tension (N m / N).
    tlim : ndarray, shape (k,)
        Motor torque limits (N m).
    compiled : bool
        The compiled batch kernels (:func:`cablekit.kernels.batch.solve_batch`) or the
        NumPy reference.

    Returns
    -------
    tau : ndarray, shape (N, m)
        N.
    code : ndarray, shape (N,) of int8
        :class:`~cablekit.kernels.status.Status` codes.
    """
    N, n, m = W.shape
    if compiled:
        lo = np.ascontiguousarray(lo if np.ndim(lo) == 1 else np.broadcast_to(lo, (N, m)))
        hi = np.ascontiguousarray(hi if np.ndim(hi) == 1 else np.broadcast_to(hi, (N, m)))
    elif np.ndim(lo) == 2 or np.ndim(hi) == 2:
        # Limits per pose in the NumPy reference: one call per pose.
        lo2 = np.broadcast_to(lo, (N, m))
        hi2 = np.broadcast_to(hi, (N, m))
        tau = np.zeros((N, m))
        code = np.empty(N, dtype=np.int8)
        for k in range(N):
            tau[k : k + 1], code[k : k + 1] = solve_distribution(
                W[k : k + 1],
                w[k : k + 1],
                np.ascontiguousarray(lo2[k]),
                np.ascontiguousarray(hi2[k]),
                method,
                G,
                tlim,
                compiled=compiled,
            )
        return tau, code
    if compiled:
        # The kernels test each pose for non-finite numbers and singularity themselves.
        from .kernels.batch import SOLVE, solve_batch
        from .kernels.solve import METHODS

        pre = np.full(N, SOLVE, dtype=np.int8)
        Wc = np.ascontiguousarray(W)
        wc = np.ascontiguousarray(w)
        tau = np.zeros((N, m))
        code = np.empty(N, dtype=np.int8)
        residual = np.empty(N)
        margin = np.empty(N)
        torque = np.empty((N, G.shape[0]))
        solve_batch(
            METHODS[method],
            Wc,
            wc,
            pre,
            lo,
            hi,
            np.ascontiguousarray(G),
            tlim,
            64,
            tau,
            code,
            residual,
            margin,
            torque,
        )
        return tau, code
    finite = np.isfinite(W).all(axis=(-1, -2)) & np.isfinite(w).all(axis=-1)
    singular = finite & (_rcond(W) < SINGULAR_RCOND)
    tau, code = _numpy_tensions(W, w, lo, hi, method, finite & ~singular)
    code[singular] = Status.SINGULAR
    code[~finite] = Status.NON_FINITE
    tau, code, _, _, _ = finish_poses(W, w, tau, code, lo, hi, G, tlim)
    return tau, code


def cable_statics(
    robot: Robot,
    position,
    *,
    rotation=None,
    rpy=None,
    gamma=0.0,
    wrench=None,
    cable_model: str | None = None,
    method: str = "auto",
    backend: str = "auto",
    model: str | None = None,
    pulley_load: str | None = None,
    max_iterations: int = MAX_FIXED_POINT_ITERATIONS,
) -> CableStaticsResult:
    """Platform equilibrium with straight, elastic or catenary cables.

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    rotation : array_like, shape (..., 3, 3), optional
    rpy : array_like, shape (..., 3), optional
        Roll, pitch, yaw (rad).
    gamma : array_like, shape (...), optional
        Pulley moment gamma_e (N m).
    wrench : array_like, shape (..., 6), optional
        Added external force and moment about P (N, N m).
    cable_model : {'straight', 'elastic', 'catenary'}, optional
        Default: the robot's (``statics.cable_model``).
    method : str
        The tension distribution (:data:`cablekit.statics.TENSION_METHODS`).
    backend : {'auto', 'numba', 'numpy'}
        Engine of the tension solves, as in :func:`cablekit.solve_tensions`.
    model : {'full', 'translational'}, optional
        Static model; default: the robot's.
    pulley_load : {'platform', 'environment'}, optional
    max_iterations : int
        Fixed-point iterations at most (catenary).

    Returns
    -------
    CableStaticsResult

    Examples
    --------
    >>> import cablekit as ck
    >>> import numpy as np
    >>> robot = ck.load_robot("cdsmg-b").replace(linear_density=np.full(7, 0.05))
    >>> res = ck.cable_statics(robot, [0.0, 0.0, 1.2], cable_model="catenary")
    >>> str(res.status), res.length_change.shape
    ('ok', (7,))
    """
    cm = cable_model_of(robot, cable_model)
    if method not in TENSION_METHODS:
        raise InputError(f"method: expected one of {list(TENSION_METHODS)}, got {method!r}")
    if backend not in ("auto", "numba", "numpy"):
        raise InputError(f"backend: expected 'auto', 'numba' or 'numpy', got {backend!r}")
    if int(max_iterations) < 1:
        raise InputError(f"max_iterations: expected at least 1, got {max_iterations}")
    base = solve_tensions(
        robot,
        position,
        rotation=rotation,
        rpy=rpy,
        gamma=gamma,
        wrench=wrench,
        pulley_load=pulley_load,
        model=model,
        method=method,
        backend=backend,
    )
    p = check_position(robot, position)
    R = pose_rotation(robot, rotation, rpy)
    batch = base.feasible.shape
    m = robot.n_cables
    N = int(np.prod(batch))
    flatp = _flat(p, batch + (3,)).reshape(N, 3)
    flatR = None if R is None else _flat(R, batch + (3, 3)).reshape(N, 3, 3)
    with np.errstate(over="ignore", invalid="ignore"):
        d = flatp[:, None, :] + lever_arms(flatR, robot.anchors) - robot.exit_points
        chord = np.linalg.norm(d, axis=-1)
    tau = np.array(base.tensions.reshape(N, m))
    code = np.array([int(Status.from_label(s)) for s in base.status.reshape(-1)], dtype=np.int8)
    iterations = np.zeros(N, dtype=int)
    if cm != "catenary":
        # The statics' own directions and tensions (over the exit pulleys where there are).
        out = _straight_state(robot, cm, flatp, flatR, tau, np.array(base.residual.reshape(N)))
        return _result(robot, cm, base.method, out, code, iterations, batch)
    return _catenary_statics(
        robot,
        flatp,
        flatR,
        d,
        chord,
        batch,
        gamma,
        wrench,
        model,
        pulley_load,
        base.method,
        backend,
        int(max_iterations),
    )


def _straight_state(robot: Robot, cm: str, flatp, flatR, tau, residual) -> dict:
    """The arrays of straight or elastic cables (N poses): the routed directions and
    lengths (over the exit pulleys where there are), one tension along each cable."""
    _, u, length, _, _ = _routed(robot, flatp, flatR)
    out = {
        "tensions": tau,
        "exit_tensions": tau,
        "unstretched_lengths": length if cm == "straight" else _elastic_lengths(robot, length, tau),
        "straight_lengths": length,
        "anchor_directions": u,
        "exit_directions": u,
        "residual": residual,
    }
    out.update(_forces(u, tau, _vertical_axis(robot)))
    return out


def _catenary_state(sol, tau, horizontal, up, w, chord) -> dict:
    """The arrays of catenaries with anchor tensions ``tau`` (N, m): tangents at both ends
    (pointing from A towards B), the exit tensions, the forces and lengths."""
    TA, _ = catenary_end_tensions(sol.H, sol.V, sol.L0, w)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (sol.H[..., None] * horizontal + sol.V[..., None] * up) / np.where(tau > 0, tau, 1.0)[
            ..., None
        ]
        t_exit = (sol.H[..., None] * horizontal + (sol.V - w * sol.L0)[..., None] * up) / (
            np.where(TA > 0, TA, 1.0)[..., None]
        )
    return {
        "tensions": tau,
        "exit_tensions": TA,
        "unstretched_lengths": sol.L0,
        "straight_lengths": chord,
        "anchor_directions": t,
        "exit_directions": t_exit,
        "horizontal_forces": sol.H,
        "vertical_forces": sol.V,
    }


def _forces(u, tau, up) -> dict:
    """H and V of straight cables: the tension's horizontal and vertical parts (N)."""
    vertical = u @ up
    horizontal = np.linalg.norm(u - vertical[..., None] * up, axis=-1)
    return {"horizontal_forces": tau * horizontal, "vertical_forces": tau * vertical}


def _for_tension(x, z, T, w, EA, compiled: bool) -> CatenarySolution:
    """Catenaries with given anchor tensions, shape (..., m): the compiled twin
    (:mod:`cablekit.kernels.catenary_compiled`) or the NumPy reference."""
    if not compiled:
        return solve_catenary_for_tension(x, z, T, w, EA)
    # Imported here: Numba's import is paid by the first compiled call.
    from .kernels.catenary_compiled import solve_for_tension_batch

    shape = np.shape(x)
    out = solve_for_tension_batch(x, z, T, np.broadcast_to(w, shape), np.broadcast_to(EA, shape))
    H, V, L0, st, residual, iterations = (a.reshape(shape) for a in out)
    return CatenarySolution(H, V, L0, st, residual, iterations)


def _worst(codes) -> np.ndarray:
    """One status per pose from per-cable catenary statuses (N, m): ``non-finite`` before
    any other failure, then the first failing cable's."""
    codes = np.asarray(codes, dtype=np.int8)
    first = codes[np.arange(len(codes)), np.argmax(codes != Status.OK, axis=-1)]
    return np.where((codes == Status.NON_FINITE).any(axis=-1), Status.NON_FINITE, first).astype(
        np.int8
    )


def _elastic_lengths(robot: Robot, length, tau):
    return length / (1.0 + tau / robot.stiffness)


def _result(robot, cm, method, out, code, iterations, batch) -> CableStaticsResult:
    m = robot.n_cables
    ok = code == Status.OK
    N = code.size
    return CableStaticsResult(
        cable_model=cm,
        method=method,
        tensions=out["tensions"].reshape(batch + (m,)),
        exit_tensions=out["exit_tensions"].reshape(batch + (m,)),
        unstretched_lengths=out["unstretched_lengths"].reshape(batch + (m,)),
        straight_lengths=out["straight_lengths"].reshape(batch + (m,)),
        anchor_directions=out["anchor_directions"].reshape(batch + (m, 3)),
        exit_directions=out["exit_directions"].reshape(batch + (m, 3)),
        horizontal_forces=out["horizontal_forces"].reshape(batch + (m,)),
        vertical_forces=out["vertical_forces"].reshape(batch + (m,)),
        feasible=ok.reshape(batch),
        status=status_labels(code).reshape(batch),
        residual=out["residual"].reshape(batch),
        iterations=iterations.reshape(batch),
        message=f"{int(ok.sum())} of {N} poses feasible ({cm} cables)",
        cable_names=robot.cable_names,
    )


def _catenary_statics(
    robot,
    flatp,
    flatR,
    d,
    chord,
    batch,
    gamma,
    wrench,
    model,
    pulley_load,
    method,
    backend,
    max_iterations,
):
    N, m = chord.shape
    rows = list(robot.wrench_rows(model))
    n = len(rows)
    gam = np.broadcast_to(require_finite(np.asarray(gamma, dtype=float), "gamma"), batch)
    extra = None
    if wrench is not None:
        extra = _flat(np.asarray(wrench, dtype=float), batch + (6,)).reshape(N, 6)
    we = external_wrench(
        robot, flatR, gamma=gam.reshape(N), wrench=extra, pulley_load=pulley_load, model=model
    )
    we = np.broadcast_to(we, (N, n))
    x, z, e, up = cable_geometry(robot, flatp, flatR)
    w = np.broadcast_to(robot.linear_density * float(np.linalg.norm(robot.gravity)), (N, m))
    EA = np.broadcast_to(robot.stiffness, (N, m))
    lever = lever_arms(flatR, robot.anchors)
    loop = robot.loop_sign * robot.pulley_radius
    lo, hi = robot.tension_limits[:, 0], robot.tension_limits[:, 1]
    G = torque_matrix(robot)
    tlim = np.asarray(robot.motor_torque_limit, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = d / np.where(chord > 0, chord, 1.0)[..., None]
    route = _Routing.start(robot, flatp, lever) if robot.has_exit_pulleys else None
    if route is not None:
        # Over exit pulleys: the straight pulleys' free directions and routed lengths.
        t, chord = np.array(route.geometry.free_unit), route.geometry.lengths
    tau = np.zeros((N, m))
    code = np.zeros(N, dtype=np.int8)
    H = np.zeros((N, m))
    V = np.zeros((N, m))
    L0 = np.zeros((N, m))
    cat_code = np.zeros((N, m), dtype=np.int8)
    iterations = np.zeros(N, dtype=int)
    active = np.ones(N, dtype=bool)
    no_cable = np.zeros(N, dtype=bool)
    # The exit tension minus the anchor's, per cable: -w z to first order (T_B - T_A =
    # w (z_B - z_A) for an inextensible cable), then exactly from the current catenary.
    # The distribution bounds the anchor tensions by the limits shifted by it, so that the
    # exit tensions (at the winches, where the limits are stated) meet the limits.
    shift = -w * z
    scale = max(
        1.0, float(np.abs(robot.tension_limits[np.isfinite(robot.tension_limits)]).max(initial=1.0))
    )
    # One engine for every iteration (the active poses dwindle), as solve_tensions picks it.
    compiled = backend == "numba" or (backend == "auto" and N >= NUMBA_MIN_BATCH)
    for _ in range(max_iterations):
        a = np.flatnonzero(active)
        if a.size == 0:
            break
        J = jacobian_rows(t[a], lever if flatR is None else lever[a], loop)
        W = wrench_from_jacobian(J, rows)
        ta, ca = solve_distribution(
            np.ascontiguousarray(W),
            np.ascontiguousarray(we[a]),
            lo[None, :] - shift[a],
            hi[None, :] - shift[a],
            method,
            G,
            tlim,
            compiled=compiled,
        )
        tau[a], code[a] = ta, ca
        iterations[a] += 1
        # Poses without positive equilibrium tensions (singular, non-finite, or infeasible
        # with a cable pushing) have no catenaries: they stop with the distribution's status.
        go = (ca == Status.OK) | (ca == Status.OUT_OF_BOUNDS) | (ca == Status.INFEASIBLE)
        go &= np.all(ta > 0, axis=-1)
        stop = a[~go]
        active[stop] = False
        no_cable[stop] = True
        a = a[go]
        if a.size == 0:
            continue
        if route is None:
            sol = _for_tension(x[a], z[a], tau[a], w[a], EA[a], compiled)
            st, ea = sol.status, e[a]
        else:
            sol, st, ea = route.solve(a, tau[a], w[a], EA[a], compiled, up)
        h, v = sol.H, sol.V
        H[a], V[a], L0[a], cat_code[a] = h, v, sol.L0, st
        t_new = (h[..., None] * ea + v[..., None] * up) / tau[a][..., None]
        with np.errstate(invalid="ignore"):
            shift_new = catenary_end_tensions(h, v, sol.L0, w[a])[0] - tau[a]
        change = np.maximum(
            np.abs(t_new - t[a]).max(axis=(-1, -2)),
            np.abs(shift_new - shift[a]).max(axis=-1) / scale,
        )
        t[a] = t_new
        shift[a] = np.where(np.isfinite(shift_new), shift_new, shift[a])
        bad = (st != Status.OK).any(axis=-1)
        active[a[(change <= DIRECTION_TOLERANCE) | bad]] = False
    # Residual of equilibrium with the final anchor directions.
    J = jacobian_rows(t, lever, loop)
    W = wrench_from_jacobian(J, rows)
    with np.errstate(all="ignore"):
        residual = np.linalg.norm(np.einsum("nij,nj->ni", W, tau) + we, axis=-1)
    final = CatenarySolution(H, V, L0, cat_code, np.zeros(N), np.zeros(N, dtype=int))
    out = _catenary_state(final, tau, e if route is None else route.horizontal, up, w, chord)
    out["residual"] = residual
    if route is not None:
        out["unstretched_lengths"] = route.lengths
    TA, t_exit = out["exit_tensions"], out["exit_directions"]
    regular = (code == Status.OK) | (code == Status.OUT_OF_BOUNDS) | (code == Status.INFEASIBLE)
    if route is not None:
        # A degenerate routed branch (the anchor on a swivel axis or inside a wheel) is
        # singular, as in the straight statics over pulleys.
        degenerate = (cat_code == Status.DEGENERATE).any(axis=-1) | route.degenerate
        code[degenerate & regular] = Status.SINGULAR
        regular &= ~degenerate
    cat_bad = regular & (cat_code != Status.OK).any(axis=-1)
    code[cat_bad] = np.where(
        (cat_code[cat_bad] == Status.NON_FINITE).any(axis=-1),
        Status.NON_FINITE,
        Status.NOT_CONVERGED,
    )
    # Out of iterations (``active``): a verdict of equilibrium is not reached.
    code[active & ~cat_bad & ((code == Status.OK) | (code == Status.OUT_OF_BOUNDS))] = (
        Status.NOT_CONVERGED
    )
    tol = bound_tolerance(lo, hi)
    exit_out = ((TA < lo - tol) | (TA > hi + tol)).any(axis=-1)
    code[(code == Status.OK) & exit_out] = Status.OUT_OF_BOUNDS
    failed = ~regular
    for arr in (tau, residual):
        arr[failed] = 0.0
    for arr in (H, V, L0, TA, t_exit, out["anchor_directions"], out["unstretched_lengths"]):
        arr[failed | no_cable] = 0.0
    return _result(robot, "catenary", method, out, code, iterations, batch)


class _Routing:
    """The tangent points of the catenary statics over exit pulleys (N poses), carried from
    one fixed-point iteration to the next (each solve starts from the last one's)."""

    def __init__(self, robot: Robot, B: np.ndarray):
        self.robot = robot
        self.B = B
        self.geometry = g = exit_pulley_geometry(
            B, robot.exit_points, robot.exit_pulley_axis, robot.exit_pulley_radius
        )
        pulley = robot.exit_pulley_radius > 0
        self.degenerate = (pulley & (g.status == Status.DEGENERATE)).any(axis=-1)
        self.T = np.array(g.tangent_points)
        self.e = np.array(g.swivel_direction)
        self.wrap = np.array(g.wrap)
        N, m = g.lengths.shape
        self.horizontal = np.zeros((N, m, 3))
        self.lengths = np.zeros((N, m))

    @classmethod
    def start(cls, robot: Robot, flatp, lever) -> _Routing:
        return cls(robot, flatp[:, None, :] + lever)

    def solve(self, a, tau, w, EA, compiled: bool, up):
        """The routed catenaries of poses ``a`` with anchor tensions ``tau``: the free
        catenaries, per-cable statuses and the free spans' horizontal directions."""
        r = self.robot
        rc: RoutedCatenary = solve_routed_catenary(
            self.B[a],
            r.exit_points,
            r.exit_pulley_axis,
            r.exit_pulley_radius,
            up,
            tau,
            w,
            EA,
            start=(self.T[a], self.e[a], self.wrap[a]),
            solver=lambda x, z, T, w_, EA_: _for_tension(x, z, T, w_, EA_, compiled),
        )
        self.T[a], self.e[a], self.wrap[a] = rc.tangent_points, rc.swivel_direction, rc.wrap
        self.horizontal[a], self.lengths[a] = rc.horizontal, rc.unstretched_lengths
        return rc.free, rc.status, rc.horizontal


def sag_inverse_kinematics(
    robot: Robot,
    position,
    *,
    tensions=None,
    rotation=None,
    rpy=None,
    cable_model: str | None = None,
    method: str = "auto",
    gamma=0.0,
) -> CableStaticsResult:
    """Unstretched cable lengths of poses under their tensions (inverse kinematics with sag).

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    tensions : array_like, shape (..., m), optional
        Anchor-end tensions (N). Default: the equilibrium tensions of :func:`cable_statics`
        (the chosen distribution, with the catenaries' directions at their fixed point).
    rotation : array_like, shape (..., 3, 3), optional
    rpy : array_like, shape (..., 3), optional
        Roll, pitch, yaw (rad).
    cable_model : {'straight', 'elastic', 'catenary'}, optional
        Default: the robot's.
    method : str
        Tension distribution when ``tensions`` is not given.
    gamma : array_like, shape (...), optional
        Pulley moment (N m) when ``tensions`` is not given.

    Returns
    -------
    CableStaticsResult
        With given tensions, ``status`` is the catenary solves' (``ok``,
        ``not-converged``, ``infeasible``, ``non-finite``) and ``residual`` the largest
        span error (m). The paid-out lengths are
        ``unstretched_lengths + robot.loop_sign * robot.pulley_radius * alpha``.
    """
    cm = cable_model_of(robot, cable_model)
    if tensions is None:
        return cable_statics(
            robot,
            position,
            rotation=rotation,
            rpy=rpy,
            gamma=gamma,
            cable_model=cm,
            method=method,
        )
    p = check_position(robot, position)
    R = pose_rotation(robot, rotation, rpy)
    T = require_finite(np.asarray(tensions, dtype=float), "tensions")
    m = robot.n_cables
    if T.shape[-1:] != (m,):
        raise InputError(f"tensions: expected shape (..., {m}), got {T.shape}")
    if np.any(T <= 0):
        raise InputError("tensions: expected positive tensions (N), got some <= 0")
    batch = np.broadcast_shapes(p.shape[:-1], T.shape[:-1], () if R is None else R.shape[:-2])
    N = int(np.prod(batch))
    flatp = _flat(p, batch + (3,)).reshape(N, 3)
    flatR = None if R is None else _flat(R, batch + (3, 3)).reshape(N, 3, 3)
    flatT = _flat(T, batch + (m,)).reshape(N, m)
    d = flatp[:, None, :] + lever_arms(flatR, robot.anchors) - robot.exit_points
    chord = np.linalg.norm(d, axis=-1)
    up = _vertical_axis(robot)
    x, z, e, _ = cable_geometry(robot, flatp, flatR)
    if cm != "catenary":
        out = _straight_state(robot, cm, flatp, flatR, flatT, np.zeros(N))
        code = np.zeros(N, dtype=np.int8)
        return _result(robot, cm, "given", out, code, np.zeros(N, dtype=int), batch)
    w = np.broadcast_to(robot.linear_density * float(np.linalg.norm(robot.gravity)), (N, m))
    EA = np.broadcast_to(robot.stiffness, (N, m))
    compiled = N >= NUMBA_MIN_BATCH
    if robot.has_exit_pulleys:
        # Over exit pulleys: the tangent points where the catenaries leave the wheels
        # (cablekit.kernels.catenary_pulley); a wrap beyond the pulley's range is
        # unreachable, as in the straight inverse kinematics.
        route = _Routing.start(robot, flatp, lever_arms(flatR, robot.anchors))
        sol, st, e = route.solve(slice(None), flatT, w, EA, compiled, up)
        out = _catenary_state(sol, flatT, e, up, w, route.geometry.lengths)
        out["unstretched_lengths"] = route.lengths
        st = np.array(st)
        beyond = (route.wrap > robot.exit_pulley_max_wrap) & (robot.exit_pulley_radius > 0)
        st[(st == Status.OK) & beyond] = Status.UNREACHABLE
    else:
        sol = _for_tension(x, z, flatT, w, EA, compiled)
        out = _catenary_state(sol, flatT, e, up, w, chord)
        st = sol.status
    out["residual"] = sol.residual.max(axis=-1)
    code = _worst(st)
    return _result(robot, cm, "given", out, code, sol.iterations.max(axis=-1), batch)
