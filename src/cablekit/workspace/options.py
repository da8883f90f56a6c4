"""Option objects of a workspace evaluation: the added wrenches and the solver's settings.

Each default is decided here once: :data:`PAPER_GAMMA` (the pulley moments of the paper's
wrench set, used for robots with a cable loop) and the fields' defaults below.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from ..budget import label
from ..errors import InputError
from ..sag import CABLE_MODELS

__all__ = ["PAPER_GAMMA", "WorkspaceOptions", "WrenchSet", "default_gamma"]

PAPER_GAMMA = (-0.5, 0.5)
"""Pulley moment interval of the paper's wrench set (N m), for robots with a cable loop."""

CONDITIONS = ("feasible", "static", "closure")

SAG_SOLVES = ("approximate", "exact")
"""The tests with catenary cables (``solve`` of :func:`cablekit.workspace.sag.sag_feasibility`,
``sag_solve`` of :class:`WorkspaceOptions`)."""


def default_gamma(robot) -> tuple[float, float]:
    """The pulley moment interval used when none is given: :data:`PAPER_GAMMA` for a robot
    with a cable loop, ``(0, 0)`` without one (N m).

    Parameters
    ----------
    robot : Robot
        With or without a cable loop.

    Returns
    -------
    tuple of float
        ``(gamma_min, gamma_max)`` (N m).
    """
    return PAPER_GAMMA if robot.has_loop else (0.0, 0.0)


def _frozen_array(value):
    """A read-only float copy of ``value`` (as given when it is not numeric: the problem's
    builder names what is wrong)."""
    if value is None:
        return None
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        return value
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class WrenchSet:
    """The added wrenches a wrench-feasible workspace must balance (with the weight).

    Attributes
    ----------
    gamma : ndarray, shape (2,), or None
        Pulley moment interval (N m); None: :func:`default_gamma` of the robot.
    box : ndarray, shape (2, 6), or None
        Bounds of an added wrench [fx, fy, fz, mx, my, mz] in F0 (N, N m).
    vertices : ndarray, shape (K, 6), or None
        Vertices of an added wrench polytope (N, N m).
    pulley_load : {'platform', 'environment'} or None
        How the pulley's load acts; None: the robot's.
    gravity : bool
        Include the platform's weight (default); False balances the added wrenches alone.

    The values are checked against the robot by
    :func:`cablekit.workspace.conditions.build_problem`.
    """

    gamma: np.ndarray | None = None
    box: np.ndarray | None = None
    vertices: np.ndarray | None = None
    pulley_load: str | None = None
    gravity: bool = True

    def __post_init__(self):
        for name in ("gamma", "box", "vertices"):
            object.__setattr__(self, name, _frozen_array(getattr(self, name)))
        if self.pulley_load not in (None, "platform", "environment"):
            raise InputError(
                f"pulley_load: expected 'platform', 'environment' or None, got {self.pulley_load!r}"
            )
        if not isinstance(self.gravity, bool | np.bool_):
            raise InputError(f"gravity: expected True or False, got {self.gravity!r}")
        object.__setattr__(self, "gravity", bool(self.gravity))

    @property
    def is_default(self) -> bool:
        """No added wrench given (the robot's defaults apply)."""
        return self.gravity and all(
            getattr(self, f.name) is None for f in fields(self) if f.name != "gravity"
        )

    def gamma_interval(self, robot) -> list[float]:
        """The pulley moment interval this set uses for ``robot`` (N m)."""
        if self.gamma is None:
            return list(default_gamma(robot))
        return np.asarray(self.gamma, dtype=float).ravel().tolist()

    def problem_keywords(self) -> dict:
        """The keywords of :func:`cablekit.workspace.conditions.build_problem`."""
        return {
            "gamma": self.gamma,
            "wrench_box": self.box,
            "wrench_vertices": self.vertices,
            "pulley_load": self.pulley_load,
            "gravity": self.gravity,
        }


@dataclass(frozen=True)
class WorkspaceOptions:
    """What a workspace evaluation computes at each grid point.

    Attributes
    ----------
    condition : {'feasible', 'static', 'closure'}
    model : {'full', 'translational'} or None
        Static model; None: the robot's.
    characteristic_length : float
        L (m) of the capacity margin's metric ``|f|^2 + (|m| / L)^2``.
    margins : bool
        Compute the capacity margins. The tension margin is always computed; without the
        margins it may be a bound with the verdict's sign where the verdict was settled
        early (:func:`~cablekit.workspace.backends.evaluate_positions`).
    condition_number : bool
        Also compute the condition number of W.
    interference : bool
        Also check cable-cable and cable-platform interference.
    exclude_interference : bool
        Remove interfering positions from the mask (reason 4); implies ``interference``.
    lock_rank : bool
        Also compute the orientation-lock rank of the parallelograms.
    cable_model : {'straight', 'elastic', 'catenary'} or None
        The cables (docs/cable-models.md); None: the robot's (``statics.cable_model``, as
        :func:`cablekit.sag.cable_model_of` decides it). ``straight`` and ``elastic`` (the
        straight directions, one tension along each cable) are the compiled straight test;
        ``catenary`` is the test with sag (:mod:`cablekit.workspace.sag`), which gives the
        reason and the tension margin only.
    sag_solve : {'approximate', 'exact'} or None
        The catenary test (:func:`cablekit.workspace.sag.sag_feasibility`); None:
        ``approximate``. Only with catenary cables.
    """

    condition: str = "feasible"
    model: str | None = None
    characteristic_length: float = 1.0
    margins: bool = True
    condition_number: bool = False
    interference: bool = False
    exclude_interference: bool = False
    lock_rank: bool = False
    cable_model: str | None = None
    sag_solve: str | None = None
    _flags: tuple = field(default=(), init=False, repr=False, compare=False)

    def __post_init__(self):
        if self.condition not in CONDITIONS:
            raise InputError(
                f"condition: expected one of {list(CONDITIONS)}, got {self.condition!r}"
            )
        for name in ("margins", "condition_number", "interference", "exclude_interference",
                     "lock_rank"):  # fmt: skip
            v = getattr(self, name)
            if not isinstance(v, bool | np.bool_):
                raise InputError(f"{name}: expected True or False, got {v!r}")
            object.__setattr__(self, name, bool(v))
        if self.exclude_interference:
            object.__setattr__(self, "interference", True)
        if self.cable_model is not None and self.cable_model not in CABLE_MODELS:
            raise InputError(
                f"{label('cable_model')}: expected one of {list(CABLE_MODELS)}, "
                f"got {self.cable_model!r}"
            )
        if self.sag_solve is not None and self.sag_solve not in SAG_SOLVES:
            raise InputError(
                f"{label('sag_solve')}: expected one of {list(SAG_SOLVES)}, got {self.sag_solve!r}"
            )
