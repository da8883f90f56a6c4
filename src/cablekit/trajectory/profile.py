"""The joint-space profile of a trajectory (:func:`cablekit.trajectory.joint_space_profile`):
the result, with the branch, drum and motor profiles, the tensions and torques, and every
limit the profile breaks (:func:`check_limits`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..kernels.tolerances import reachability_tolerance
from ..model.robot import Robot
from ..results import Result, jsonable, readonly
from . import limits as _limits
from .export import profile_columns, save_profile
from .plot import plot_panels
from .polynomial import TrajectorySample

__all__ = ["JointSpaceProfile"]

NO_EQUILIBRIUM = ("singular", "infeasible", "non-finite")
"""Tension statuses of samples without an equilibrium (their tensions are placeholder zeros,
or for ``infeasible`` the least-norm equilibrium outside the limits)."""


@dataclass(frozen=True, eq=False)
class JointSpaceProfile(Result):
    """A trajectory mapped to every branch, drum and motor, with tensions and limit checks.

    Follows the result protocol of :mod:`cablekit.results`: ``ok`` and ``status`` per
    sample (the pose-wise verdict: reachable, not degenerate, an equilibrium within the
    tension limits); ``feasible`` is the whole trajectory's verdict (no limit broken
    anywhere, speeds and torques included), and :meth:`to_dict` gives it as ``ok``.

    Shapes: T samples, m branches (``robot.cable_names``), d drums, k motors. Time first.

    Attributes
    ----------
    robot : Robot
    sample : TrajectorySample
        t (T,) s; position, velocity, acceleration (T, 3); alpha and its rates (T,).
    branch_lengths, branch_rates, branch_accelerations : ndarray (T, m)
        l_i and its derivatives (m, m/s, m/s^2).
    cable_lengths, cable_speeds, cable_accelerations : ndarray (T, m)
        Paid-out lengths rho_i and derivatives (m, m/s, m/s^2), positive paying out.
    drum_angles, drum_rates, drum_accelerations : ndarray (T, d)
        From the home pose (rad, rad/s, rad/s^2); reading them without a drum radius in
        the robot file is an error naming the field (:meth:`Robot.require`).
    motor_angles, motor_rates, motor_accelerations : ndarray (T, k) or None
        (rad, rad/s, rad/s^2), from the home pose; None when the robot file gives no drum
        radius (``robot.has_drum_radius``): the cable profiles, tensions and limits are
        computed all the same.
    reachability_residual : ndarray (T, d)
        Drum slip the transmission would need (m); zero on a reachable trajectory.
    tensions : ndarray (T, m) or None
        (N); None when tensions were not asked for. Zeros at poses without an equilibrium
        (``tension_status`` ``singular`` or ``non-finite``), the least-norm equilibrium
        (outside the limits) where ``infeasible``; never NaN.
    tension_status : ndarray (T,) of str or None
        ``ok``, ``out-of-bounds``, ``singular``, ``infeasible`` or ``non-finite``: the
        statuses of :func:`cablekit.solve_tensions` (:class:`cablekit.kernels.status.Status`).
    motor_torques : ndarray (T, k) or None
        (N m), ideal lossless transmission; None without tensions or without a drum radius.
    external_wrench : ndarray (T, n) or None
        w_e on the static model's rows, d'Alembert loads included when quasi-static.
    violations : tuple of dict
        See :mod:`cablekit.trajectory.limits`.
    dynamics : str
    static_model : str
    """

    robot: Robot
    sample: TrajectorySample
    branch_lengths: np.ndarray
    cable_lengths: np.ndarray
    cable_speeds: np.ndarray
    cable_accelerations: np.ndarray
    motor_angles: np.ndarray | None
    motor_rates: np.ndarray | None
    motor_accelerations: np.ndarray | None
    reachability_residual: np.ndarray
    tensions: np.ndarray | None
    tension_status: np.ndarray | None
    motor_torques: np.ndarray | None
    external_wrench: np.ndarray | None
    violations: tuple[dict, ...]
    dynamics: str
    static_model: str
    degenerate: np.ndarray = field(repr=False, default=None)

    # Derived arrays, computed on first use (they are cheap, and most callers need only
    # the cable and motor profiles).
    @cached_property
    def branch_rates(self) -> np.ndarray:
        """l_dot (T, m) (m/s): cable speeds without the pulley's share."""
        return self.cable_speeds - self._loop_coef * self.sample.alpha_rate[:, None]

    @cached_property
    def branch_accelerations(self) -> np.ndarray:
        """l_ddot (T, m) (m/s^2)."""
        return self.cable_accelerations - self._loop_coef * self.sample.alpha_acceleration[:, None]

    @cached_property
    def drum_angles(self) -> np.ndarray:
        """(T, d) (rad), from the home pose, positive paying out."""
        r = self.robot
        r.require("drum angles", "drum_radius")
        bod = r.branch_of_drum
        return (self.cable_lengths[:, bod] - r.home_paid_out[bod]) / r.drum_radius

    @cached_property
    def drum_rates(self) -> np.ndarray:
        """(T, d) (rad/s)."""
        self.robot.require("drum rates", "drum_radius")
        return self.cable_speeds[:, self.robot.branch_of_drum] / self.robot.drum_radius

    @cached_property
    def drum_accelerations(self) -> np.ndarray:
        """(T, d) (rad/s^2)."""
        self.robot.require("drum accelerations", "drum_radius")
        return self.cable_accelerations[:, self.robot.branch_of_drum] / self.robot.drum_radius

    @property
    def _loop_coef(self) -> np.ndarray:
        return self.robot.loop_sign * self.robot.pulley_radius

    @property
    def t(self) -> np.ndarray:
        """Sample times (T,) (s)."""
        return self.sample.t

    @property
    def feasible(self) -> bool:
        """No limit is broken anywhere along the trajectory."""
        return not self.violations

    @cached_property
    def status(self) -> np.ndarray:
        """Per sample (T,) of str: ``degenerate``, ``unreachable``, else the tension status
        (``ok`` without tensions)."""
        T = len(self.sample.t)
        st = np.full(T, "ok", dtype=object)
        if self.tension_status is not None:
            st[:] = self.tension_status
        st[~self.reachable] = "unreachable"
        if self.degenerate is not None:
            st[np.asarray(self.degenerate, dtype=bool).reshape(T, -1).any(axis=-1)] = "degenerate"
        return readonly(st.astype(str))

    @property
    def ok(self) -> np.ndarray:
        """Per sample: ``status == 'ok'``, (T,) of bool."""
        return self.status == "ok"

    @property
    def message(self) -> str:
        n = len(self.sample.t)
        if self.feasible:
            return f"{self.robot.name}: every limit held over {n} samples"
        names = sorted({v["quantity"] for v in self.violations})
        first = min(v["first_time"] for v in self.violations)
        return (
            f"{self.robot.name}: {len(self.violations)} limits broken "
            f"({', '.join(names)}), first at t = {first:.6g} s"
        )

    def to_dict(self) -> dict:
        """:meth:`summary` with ``ok`` (the trajectory's ``feasible``), ``status`` (the first
        broken pose-wise status, ``out-of-bounds`` for a broken speed or torque limit, or
        ``ok``) and ``message``."""
        bad = self.status[self.status != "ok"]
        status = str(bad[0]) if bad.size else ("ok" if self.feasible else "out-of-bounds")
        return jsonable(
            {**self.summary(), "ok": self.feasible, "status": status, "message": self.message}
        )

    @property
    def reachable(self) -> np.ndarray:
        """Per sample: the transmission reaches the pose (T,) of bool."""
        tol = reachability_tolerance(self.cable_lengths)
        return np.abs(self.reachability_residual).max(axis=-1) <= tol

    def summary(self) -> dict:
        """The headline figures (the ``cablekit trajectory --json`` output).

        Keys: ``robot``, ``duration_s``, ``samples``, ``max_cable_speed`` (m/s, max |rho_dot|),
        ``min_tension``, ``max_tension`` (N, over the poses with an equilibrium; None without
        tensions or without any such pose), ``max_motor_torque``
        (N m, max |Gamma|), ``max_motor_speed`` (rad/s; both None without a drum radius),
        ``max_reachability_residual`` (m),
        ``dynamics``, ``static_model``, ``feasible`` and ``violations``.
        """
        t = self.sample.t
        tens = self.tensions
        if tens is not None:
            # Poses without an equilibrium carry placeholder zeros (see tension_status): the
            # range is over the poses that have one, None when none has.
            no_eq = np.isin(self.tension_status, NO_EQUILIBRIUM)
            if no_eq.any():
                tens = None if no_eq.all() else tens[~no_eq]
        return {
            "robot": self.robot.name,
            "duration_s": float(t[-1] - t[0]) if len(t) else 0.0,
            "samples": int(len(t)),
            "max_cable_speed": float(np.abs(self.cable_speeds).max()),
            "min_tension": None if tens is None else float(tens.min()),
            "max_tension": None if tens is None else float(tens.max()),
            "max_motor_torque": None
            if self.motor_torques is None
            else float(np.abs(self.motor_torques).max()),
            "max_motor_speed": None
            if self.motor_rates is None
            else float(np.abs(self.motor_rates).max()),
            "max_reachability_residual": float(np.abs(self.reachability_residual).max()),
            "dynamics": self.dynamics,
            "static_model": self.static_model,
            "feasible": self.feasible,
            "violations": [dict(v) for v in self.violations],
        }

    def columns(self, *, rates: bool = False) -> dict[str, np.ndarray]:
        """The export table, one (T,) column per entry (see :mod:`.export`)."""

        return profile_columns(self, rates=rates)

    def save(self, path, *, format: str | None = None, rates: bool = False, force: bool = False):
        """Write the table to ``path`` (CSV, .mat or JSON, from the suffix or ``format``);
        see :func:`cablekit.trajectory.export.save_profile`."""

        return save_profile(self, path, format=format, rates=rates, force=force)

    def plot(self, ax=None):
        """Position, motor angles, paid-out lengths and (when computed) tensions against
        time, one panel each. The separate figures, saved as PNG files, come from
        :func:`cablekit.trajectory.plot.plot_profile`.

        Parameters
        ----------
        ax : sequence of 4 matplotlib Axes, optional

        Returns
        -------
        matplotlib.figure.Figure
        """

        return plot_panels(self, ax)


def check_limits(profile: JointSpaceProfile) -> list[dict]:
    """Every limit the profile breaks, as violation records (see :mod:`.limits`).

    Checked: workspace bounds of the position (``robot.workspace_bounds``, else
    ``robot.frame_bounds``), degenerate branches, cable speeds, the
    transmission's reachability, motor speeds and, with tensions, equilibrium, tension
    bounds and motor torques.

    Parameters
    ----------
    profile : JointSpaceProfile
        The profile to check (its robot gives the limits).

    Returns
    -------
    list of dict
        Violation records (:mod:`.limits`), by first time, quantity and name.
    """
    r = profile.robot
    t = profile.sample.t
    lim = _limits
    out: list[dict] = []
    # The robot file's workspace box, else its frame's: a path outside the frame is always
    # reported, whatever the tensions say.
    box = r.workspace_bounds if r.workspace_bounds is not None else r.frame_bounds
    if box is not None:
        p = profile.sample.position
        out += lim.violations_below("workspace", "xyz", t, p, box[:, 0])
        out += lim.violations_above("workspace", "xyz", t, p, box[:, 1])
    out += lim.flag("degenerate", "", t, profile.degenerate)
    out += lim.violations_above(
        "cable_speed", r.cable_names, t, profile.cable_speeds, r.max_cable_speed, absolute=True
    )
    out += lim.violations_above(
        "reachability",
        r.drum_names,
        t,
        profile.reachability_residual,
        np.broadcast_to(
            reachability_tolerance(profile.cable_lengths)[:, None],
            profile.reachability_residual.shape,
        ),
        absolute=True,
    )
    if profile.motor_rates is not None:
        out += lim.violations_above(
            "motor_speed", r.motor_names, t, profile.motor_rates, r.motor_speed_limit,
            absolute=True,
        )  # fmt: skip
    if profile.tensions is not None:
        bad = np.isin(profile.tension_status, NO_EQUILIBRIUM)
        out += lim.flag("equilibrium", "", t, bad)
        tau, torques, tt = profile.tensions, profile.motor_torques, t
        if bad.any():
            # Tensions of poses without equilibrium are not meaningful: leave them out.
            ok = ~bad
            tau, tt = tau[ok], t[ok]
            torques = None if torques is None else torques[ok]
        out += lim.violations_below("tension_min", r.cable_names, tt, tau, r.tension_limits[:, 0])
        out += lim.violations_above("tension_max", r.cable_names, tt, tau, r.tension_limits[:, 1])
        if torques is not None:
            out += lim.violations_above(
                "motor_torque", r.motor_names, tt, torques, r.motor_torque_limit, absolute=True
            )
    out.sort(key=lambda v: (v["first_time"], v["quantity"], v["name"]))
    return out
