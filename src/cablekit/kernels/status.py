"""One status code for every pose verdict of cablekit, as an integer and as a label.

Kernels write :class:`Status` values into int8 arrays; results and JSON carry the labels
(``Status.OUT_OF_BOUNDS.label == "out-of-bounds"``). The integers are stable: workspace
stores keep them on disk (``reason``), trajectory exports write them (``equilibrium``), so
a member is never renumbered, only added.

Which engine gives which status:

- statics (:func:`cablekit.solve_tensions`) and trajectories
  (:func:`cablekit.trajectory.joint_space_profile`): ``ok``, ``singular``, ``out-of-bounds``
  (``exact`` / ``closed-form``: the equilibrium found leaves the tension limits, or a motor
  torque exceeds its limit), ``infeasible`` (``qp``: no tensions within the limits balance
  the wrench; also the LP distributions), ``not-converged`` (a QP or LP solve reached its
  iteration limit), ``non-finite``;
- workspaces (:func:`cablekit.workspace.evaluate_workspace`, the ``reason`` array): ``ok``,
  ``singular``, ``tension-limits`` (no tensions within the limits balance every wrench of
  the set), ``motor-torque``, ``interference``, ``non-finite``, and for the ``closure``
  condition ``no-closure`` (no strictly positive tensions balance the zero wrench: the
  cables do not positively span the wrench space);
- inverse kinematics: ``ok``, ``unreachable``, ``degenerate``, ``non-finite``;
- forward kinematics and reconstructions from motor logs: ``ok``, ``not-converged``
  (iteration limit), ``inconsistent`` (the least-squares pose leaves a residual: motor
  angles the transmission and geometry cannot produce together); with elastic or
  catenary cables (:func:`cablekit.sag_forward_kinematics`) also ``slack`` (a cable's
  horizontal force goes to zero: no equilibrium with every cable taut near the start) and
  ``no-equilibrium`` (the residual stops falling);
- equilibria: ``ok``, ``not-converged``; vibration modes: ``ok``, ``unstable`` (a
  direction of negative stiffness);
- simulations: ``ok``, ``non-finite``, ``constraint-drift``, ``energy``, ``free-fall``,
  ``no-equilibrium``;
- collections of runs (tilt experiment, workspace comparison, design study,
  reproduction): ``ok``, ``failed`` (a run or stage raised, or none succeeded),
  ``unsupported`` (a robot without the asked-for static model).

``singular`` and ``non-finite`` mean the same everywhere (see
:mod:`cablekit.kernels.tolerances` for the singularity test); a pose is feasible exactly
when its status is ``ok``.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from ..errors import InputError

__all__ = ["Status", "LABELS", "labels", "codes", "TENSION_LIMIT_STATUSES"]


class Status(IntEnum):
    """Verdict of one pose (or one run); ``int(s)`` in arrays, ``s.label`` in results."""

    OK = 0
    SINGULAR = 1
    TENSION_LIMITS = 2
    MOTOR_TORQUE = 3
    INTERFERENCE = 4
    OUT_OF_BOUNDS = 5
    INFEASIBLE = 6
    NON_FINITE = 7
    UNREACHABLE = 8
    DEGENERATE = 9
    CONSTRAINT_DRIFT = 10
    ENERGY = 11
    FREE_FALL = 12
    NO_EQUILIBRIUM = 13
    NOT_CONVERGED = 14
    INCONSISTENT = 15
    FAILED = 16
    UNSUPPORTED = 17
    UNSTABLE = 18
    NO_CLOSURE = 19
    SLACK = 20

    @property
    def label(self) -> str:
        """The label used in results, JSON and files (``"out-of-bounds"``)."""
        return self.name.lower().replace("_", "-")

    @classmethod
    def from_label(cls, label: str) -> Status:
        """The member of a label; an :class:`~cablekit.errors.InputError` if unknown."""
        try:
            return _BY_LABEL[label]
        except (KeyError, TypeError):
            raise InputError(
                f"status: expected one of {[s.label for s in cls]}, got {label!r}"
            ) from None

    def __str__(self) -> str:
        return self.label


_BY_LABEL = {s.label: s for s in Status}

LABELS = np.array([s.label for s in Status])
"""Labels indexed by code: ``LABELS[int(Status.SINGULAR)] == "singular"``."""

TENSION_LIMIT_STATUSES = frozenset(
    {Status.TENSION_LIMITS, Status.MOTOR_TORQUE, Status.OUT_OF_BOUNDS, Status.INFEASIBLE}
)
"""The statuses of a regular pose whose limits cannot be met (neither ``ok`` nor
``singular`` nor ``non-finite``). A tension solve says *which* solution broke a limit
(``out-of-bounds``) or that none exists (``infeasible``); a workspace says which limit
(``tension-limits``, ``motor-torque``); they agree on the pose being in this set."""


def labels(code) -> np.ndarray:
    """Labels of an array of codes, same shape (str).

    Parameters
    ----------
    code : array_like of int, any shape
        :class:`Status` codes.

    Returns
    -------
    ndarray of str, the same shape

    Raises
    ------
    InputError
        A value that is not a :class:`Status` code.
    """
    c = np.asarray(code)
    if c.size and (c.min() < 0 or c.max() >= len(LABELS)):
        bad = c[(c < 0) | (c >= len(LABELS))].flat[0]
        raise InputError(f"status: {int(bad)} is not a status code (0 to {len(LABELS) - 1})")
    return LABELS[c.astype(np.intp)]


def codes(label) -> np.ndarray:
    """Codes (int8) of an array of labels, same shape.

    Parameters
    ----------
    label : array_like of str, any shape
        Status labels (``ok``, ``unreachable``, ...).

    Returns
    -------
    ndarray of int8, the same shape
    """
    a = np.asarray(label)
    out = np.empty(a.shape, dtype=np.int8)
    flat = out.reshape(-1)
    for i, s in enumerate(a.reshape(-1).tolist()):
        flat[i] = int(Status.from_label(s))
    return out
