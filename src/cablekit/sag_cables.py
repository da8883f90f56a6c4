"""The cables of the statics with stretch and sag (:mod:`cablekit.sag`): the cable models and
the model of a call, each cable's vertical plane, the catenaries with given anchor tensions
(the NumPy reference or the compiled twin), the tangent points over exit pulleys carried from
one iteration to the next, and the result (:class:`CableStaticsResult`) built from the arrays
of straight, elastic or catenary cables.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import InputError
from .kernels.catenary import CatenarySolution, catenary_end_tensions, solve_catenary_for_tension
from .kernels.catenary_pulley import RoutedCatenary, free_spans, solve_routed_catenary
from .kernels.pulley import exit_pulley_geometry
from .kernels.reference import lever_arms
from .kernels.status import Status
from .kernels.status import labels as status_labels
from .kinematics.branches import _routed
from .model.robot import Robot
from .results import Result, batch_records, jsonable, new_axes, plot_per_cable

__all__ = [
    "CABLE_MODELS",
    "DIRECTION_TOLERANCE",
    "CableStaticsResult",
    "cable_model_of",
    "cable_geometry",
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
