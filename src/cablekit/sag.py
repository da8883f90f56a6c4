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

import numpy as np

from .errors import InputError
from .kernels.reference import lever_arms
from .kernels.status import Status
from .kinematics.branches import check_position, pose_rotation
from .kinematics.inverse import _flat
from .model.robot import Robot
from .sag_cables import (
    CABLE_MODELS,
    DIRECTION_TOLERANCE,
    MAX_FIXED_POINT_ITERATIONS,
    CableStaticsResult,
    _catenary_state,
    _for_tension,
    _result,
    _Routing,
    _straight_state,
    _vertical_axis,
    _worst,
    cable_geometry,
    cable_model_of,
)
from .sag_cables import G_STANDARD as G_STANDARD
from .sag_statics import _catenary_statics
from .sag_statics import solve_distribution as solve_distribution
from .spatial import require_finite
from .statics import NUMBA_MIN_BATCH, TENSION_METHODS, solve_tensions

__all__ = [
    "CABLE_MODELS",
    "DIRECTION_TOLERANCE",
    "CableStaticsResult",
    "cable_model_of",
    "cable_geometry",
    "cable_statics",
    "sag_inverse_kinematics",
]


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
