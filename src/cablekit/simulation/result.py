"""The result of a simulation run: time series, status, summary, plot and files."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..fileio import atomic_path, atomic_write, output_folder, to_jsonable
from ..results import Result, jsonable, new_axes
from .sensors import imu_angles

__all__ = ["SimulationResult", "SUMMARY_KEYS"]

SUMMARY_KEYS = (
    "max_roll_deg",
    "max_pitch_deg",
    "max_yaw_deg",
    "max_tilt_deg",
    "slack_events",
    "simulated_s",
    "wall_s",
    "real_time_factor",
)
"""The keys of :meth:`SimulationResult.summary` (and of ``cablekit simulate --json``)."""


@dataclass(frozen=True, eq=False)
class SimulationResult(Result):
    """A simulated run (time axis first).

    Follows the result protocol of :mod:`cablekit.results`: one ``status`` for the run,
    ``ok`` (alias ``success``) when it is ``ok``; :meth:`to_dict` is :meth:`summary`.

    Attributes
    ----------
    robot_name : str
    cable_names : tuple of str
    t : ndarray (T,)
        (s).
    states : ndarray (T, 15)
        See :mod:`cablekit.simulation.dynamics`.
    position : ndarray (T, 3)
        P (m).
    rotation : ndarray (T, 3, 3)
    rpy : ndarray (T, 3)
        Simulated IMU roll, pitch, yaw (rad), noise-free.
    alpha : ndarray (T,)
        Pulley angle relative to the platform (rad).
    tensions : ndarray (T, m)
        (N).
    slack : ndarray (T, m) of bool
    reference_position : ndarray (T, 3) or None
        The commanded (nominal) position at the same times.
    reference_alpha : ndarray (T,) or None
    status : str
        ``ok``, ``non-finite``, ``constraint-drift``, ``energy`` (the three blow-ups),
        ``free-fall`` or ``no-equilibrium``.
    message : str
        What happened and, for a blow-up, what to do.
    slack_events : ndarray (m,) of int
        Taut-to-slack transitions per branch (counted at every step).
    free_fall_time : float
        Time with every branch slack (s).
    dt : float
        Integration step (s).
    steps : int
    wall_s : float
        Wall-clock time of the integration (s).
    highest_frequency_hz : float
        Of the initial equilibrium (the step was chosen from it).
    engine : str
        ``numba`` (fixed-step RK4) or ``scipy`` (adaptive DOP853).
    initial_equilibrium : object
        The :class:`~cablekit.simulation.equilibrium.EquilibriumResult` the run started from.
    reference_rotation : ndarray (T, 3, 3) or None
        The commanded orientation at the same times (a trajectory with orientation).
    has_pulley : bool
        The robot has a pulley (else ``alpha`` is 0 and left out of the tables).
    """

    robot_name: str
    cable_names: tuple
    t: np.ndarray
    states: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    rpy: np.ndarray
    alpha: np.ndarray
    tensions: np.ndarray
    slack: np.ndarray
    reference_position: np.ndarray | None
    reference_alpha: np.ndarray | None
    status: str
    message: str
    slack_events: np.ndarray
    free_fall_time: float
    dt: float
    steps: int
    wall_s: float
    highest_frequency_hz: float
    engine: str
    initial_equilibrium: object = field(default=None, repr=False)
    reference_rotation: np.ndarray | None = field(default=None, repr=False)
    has_pulley: bool = True

    # ------------------------------------------------------------------ metrics
    @property
    def ok(self) -> bool:
        """The run completed without a blow-up (``status == 'ok'``)."""
        return self.status == "ok"

    @property
    def success(self) -> bool:
        """``ok`` under its earlier name."""
        return self.ok

    @property
    def simulated_s(self) -> float:
        return float(self.t[-1] - self.t[0]) if self.t.size else 0.0

    @property
    def real_time_factor(self) -> float:
        """Simulated time per wall-clock time."""
        return self.simulated_s / self.wall_s if self.wall_s > 0 else float("inf")

    @property
    def tilt(self) -> np.ndarray:
        """Angle of the platform's z axis from the vertical (rad), shape (T,)."""
        return np.arccos(np.clip(self.rotation[:, 2, 2], -1.0, 1.0))

    @property
    def max_abs_rpy_deg(self) -> np.ndarray:
        """max |roll|, |pitch|, |yaw| over the run (degrees), shape (3,)."""
        return np.degrees(np.abs(self.rpy).max(axis=0))

    @property
    def max_tilt_deg(self) -> float:
        return float(np.degrees(self.tilt.max()))

    @property
    def tracking_error(self) -> np.ndarray | None:
        """|P - P_reference| (m), shape (T,), or None without a reference."""
        if self.reference_position is None:
            return None
        return np.linalg.norm(self.position - self.reference_position, axis=-1)

    def imu(self, *, noise_std=0.0, bias=0.0, seed=None):
        """The simulated IMU's reading (see :func:`cablekit.simulation.imu_angles`).

        Parameters
        ----------
        noise_std : float or array_like, shape (3,)
            White noise on roll, pitch, yaw (rad).
        bias : float or array_like, shape (3,)
            (rad).
        seed : int or numpy.random.Generator, optional
        """

        return imu_angles(self.t, self.rotation, noise_std=noise_std, bias=bias, seed=seed)

    def summary(self) -> dict:
        """The headline figures (keys :data:`SUMMARY_KEYS`, plus status and message)."""
        r, p, y = self.max_abs_rpy_deg
        out = {
            "robot": self.robot_name,
            "status": self.status,
            "message": self.message,
            "max_roll_deg": float(r),
            "max_pitch_deg": float(p),
            "max_yaw_deg": float(y),
            "max_tilt_deg": self.max_tilt_deg,
            "slack_events": int(self.slack_events.sum()),
            "simulated_s": self.simulated_s,
            "wall_s": float(self.wall_s),
            "real_time_factor": float(self.real_time_factor),
            "dt": float(self.dt),
            "highest_frequency_hz": float(self.highest_frequency_hz),
            "free_fall_s": float(self.free_fall_time),
        }
        err = self.tracking_error
        if err is not None:
            out["max_tracking_error_m"] = float(err.max())
        return out

    def to_dict(self) -> dict:
        """:meth:`summary`, JSON-ready."""
        return jsonable(self.summary())

    # ------------------------------------------------------------------ output
    def plot(self, ax=None, *, label: str | None = None):
        """Roll, pitch, yaw (degrees) against time, one panel each (like the paper's Fig. 12).

        Parameters
        ----------
        ax : sequence of 3 matplotlib Axes, optional
            Draw into these (e.g. to overlay several runs); a new figure otherwise.
        label : str, optional
            Legend label (default: the robot name).

        Returns
        -------
        matplotlib.figure.Figure
        """
        axes = new_axes(ax, feature="SimulationResult.plot", nrows=3, sharex=True, figsize=(8, 6))
        fig = axes[0].figure
        deg = np.degrees(self.rpy)
        for k, name in enumerate(("roll", "pitch", "yaw")):
            axes[k].plot(self.t, deg[:, k], lw=1.0, label=label or self.robot_name)
            axes[k].set_ylabel(f"{name} (deg)")
            axes[k].grid(True, alpha=0.3)
        axes[-1].set_xlabel("time (s)")
        axes[0].legend(loc="upper right", fontsize="small")
        return fig

    def to_columns(self) -> dict[str, np.ndarray]:
        """Flat time series (for CSV): t, x, y, z, roll, pitch, yaw, alpha, tension_*, slack_*."""
        cols = {"t": self.t}
        for k, n in enumerate("xyz"):
            cols[n] = self.position[:, k]
        for k, n in enumerate(("roll", "pitch", "yaw")):
            cols[n] = self.rpy[:, k]
        if self.has_pulley:
            cols["alpha"] = self.alpha
        for i, n in enumerate(self.cable_names):
            cols[f"tension_{n}"] = self.tensions[:, i]
        for i, n in enumerate(self.cable_names):
            cols[f"slack_{n}"] = self.slack[:, i].astype(int)
        return cols

    def save(self, path, *, force: bool = False) -> Path:
        """Write ``<path>/timeseries.csv`` and ``<path>/summary.json`` atomically.

        Parameters
        ----------
        path : path-like
            A simulation output folder (created if needed; see
            :func:`cablekit.fileio.output_folder`).
        force : bool
            Replace a simulation folder written earlier by cablekit.

        Returns
        -------
        Path
            The folder.
        """
        folder = Path(path)
        cols = self.to_columns()
        header = ",".join(cols)
        data = np.column_stack(list(cols.values()))
        with output_folder(folder, "simulation", force=force):
            with atomic_path(folder / "timeseries.csv") as tmp:
                np.savetxt(tmp, data, delimiter=",", header=header, comments="", fmt="%.9g")
            atomic_write(
                folder / "summary.json",
                json.dumps(to_jsonable(self.summary()), indent=2, allow_nan=False) + "\n",
            )
        return folder
