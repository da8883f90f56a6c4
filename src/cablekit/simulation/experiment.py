"""The paper's tilt experiment (Secs. 5-6, Fig. 12): the reference trajectory on the
6-cable (``cdsmg-b``) and 4-cable (``cdsmg-a``) set-ups, ideal and with set-up errors.

The default errors (:data:`DEFAULT_ERRORS`) are the size of a careful manual assembly:
2 mm on every coordinate of the exit points (a frame of 4 x 3.5 x 3 m assembled from
profiles), 1 mm on the anchors (a machined or 3D-printed platform), 0.2 % on the drum
radii (cable winding) and 3 mm on the initial cable lengths (homing by hand: the paper's
"initial malpositioning"). They are not fitted to the paper's measurements.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..fileio import atomic_path, atomic_write, output_folder, to_jsonable
from ..model.io import load_robot
from ..results import Result, jsonable, new_axes
from ..trajectory import reference_trajectory
from .errors_model import ErrorModel
from .result import SimulationResult
from .simulator import SimulationOptions, run_simulation

__all__ = ["DEFAULT_ERRORS", "PAPER_MAX_TILT_DEG", "TiltExperiment", "run_tilt_experiment"]

DEFAULT_ERRORS = ErrorModel(
    exit_sigma=2e-3, anchor_sigma=1e-3, drum_radius_sigma=2e-3, length_sigma=3e-3
)

PAPER_MAX_TILT_DEG = {"cdsmg-b": 3.0, "cdsmg-a": 10.0}
"""The paper's measured bounds on the IMU angles (Sec. 6): 6 cables <= 3 deg, 4 cables ~10."""


@dataclass(frozen=True, eq=False)
class TiltExperiment(Result):
    """Runs of the tilt experiment, keyed ``(robot name, 'ideal' | 'errors')``.

    Follows the result protocol of :mod:`cablekit.results`: ``ok`` and ``status`` per run
    (in the order of ``runs``); :meth:`to_dict` gives the :meth:`table`.

    Attributes
    ----------
    runs : dict
        ``{(robot, case): SimulationResult}``.
    errors : ErrorModel
    seed : int
    """

    runs: dict = field(repr=False)
    errors: ErrorModel
    seed: int

    @property
    def status(self) -> np.ndarray:
        """Per run: its status label, (runs,) of str."""
        return np.array([str(r.status) for r in self.runs.values()], dtype=str)

    @property
    def ok(self) -> np.ndarray:
        """Per run: completed (``status == 'ok'``), (runs,) of bool."""
        return self.status == "ok"

    @property
    def message(self) -> str:
        rows = self.table()
        worst = max((r["max_tilt_deg"] for r in rows), default=0.0)
        return f"{int(self.ok.sum())} of {len(rows)} runs completed; largest tilt {worst:.3g} deg"

    def to_dict(self) -> dict:
        """``table`` (:meth:`table`), ``seed`` and ``message``."""
        return jsonable({"table": self.table(), "seed": self.seed, "message": self.message})

    def table(self) -> list[dict]:
        """One row per run: robot, case, max |roll|, |pitch|, |yaw|, tilt (deg), status."""
        rows = []
        for (robot, case), res in self.runs.items():
            s = res.summary()
            rows.append(
                {
                    "robot": robot,
                    "case": case,
                    "max_roll_deg": s["max_roll_deg"],
                    "max_pitch_deg": s["max_pitch_deg"],
                    "max_yaw_deg": s["max_yaw_deg"],
                    "max_tilt_deg": s["max_tilt_deg"],
                    "paper_bound_deg": PAPER_MAX_TILT_DEG.get(robot),
                    "slack_events": s["slack_events"],
                    "status": s["status"],
                    "real_time_factor": s["real_time_factor"],
                }
            )
        return rows

    def format_table(self) -> str:
        head = f"{'robot':<9} {'case':<7} {'roll':>7} {'pitch':>7} {'yaw':>7} {'tilt':>7}  paper"
        lines = [head, "-" * len(head)]
        for r in self.table():
            lines.append(
                f"{r['robot']:<9} {r['case']:<7} {r['max_roll_deg']:7.3f} "
                f"{r['max_pitch_deg']:7.3f} {r['max_yaw_deg']:7.3f} {r['max_tilt_deg']:7.3f}  "
                f"<= {r['paper_bound_deg']}"
            )
        return "\n".join(lines) + "\n(max |angle| in degrees over the run)"

    def plot(self, ax=None):
        """A Fig. 12-like figure: roll, pitch, yaw (deg) against time, one column per set-up,
        ideal and with errors overlaid.

        Parameters
        ----------
        ax : array of matplotlib Axes, shape (3, robots), optional

        Returns
        -------
        matplotlib.figure.Figure
        """
        robots = list(dict.fromkeys(r for r, _ in self.runs))
        axes = new_axes(
            ax,
            feature="TiltExperiment.plot",
            nrows=3,
            ncols=len(robots),
            sharex=True,
            figsize=(5 * len(robots), 6),
            squeeze=False,
        )
        axes = np.asarray(axes, dtype=object).reshape(3, len(robots))
        fig = axes[0, 0].figure
        for j, robot in enumerate(robots):
            for (rb, case), res in self.runs.items():
                if rb == robot:
                    res.plot(axes[:, j], label=case)
            axes[0, j].set_title(
                f"{robot} ({'6' if robot == 'cdsmg-b' else '4'} cables)"
                if robot in PAPER_MAX_TILT_DEG
                else robot
            )
        return fig

    def save(self, path, *, force: bool = False) -> Path:
        """Write ``table.json``, ``<robot>_<case>/`` time series and ``fig12.png`` (when
        matplotlib is installed) into the folder ``path``.

        Parameters
        ----------
        path : path-like
            A tilt-experiment output folder (see :func:`cablekit.fileio.output_folder`).
        force : bool
            Replace such a folder written earlier by cablekit.

        Returns
        -------
        Path
            The folder.
        """
        folder = Path(path)
        with output_folder(folder, "tilt-experiment", force=force):
            for (robot, case), res in self.runs.items():
                res.save(folder / f"{robot}_{case}")
            atomic_write(
                folder / "table.json",
                __import__("json").dumps(to_jsonable(self.table()), indent=2) + "\n",
            )
            try:
                fig = self.plot()
            except ImportError:
                return folder
            with atomic_path(folder / "fig12.png", suffix=".png") as tmp:
                fig.savefig(tmp, dpi=120)
            import matplotlib.pyplot as plt

            plt.close(fig)
        return folder


def run_tilt_experiment(
    robots=("cdsmg-b", "cdsmg-a"),
    *,
    errors: ErrorModel = DEFAULT_ERRORS,
    seed: int = 0,
    trajectory=None,
    duration: float | None = None,
    dt: float | None = None,
    output_rate: float = 500.0,
    drive_rate: float = 1000.0,
    engine: str = "numba",
    pretension: bool | None = None,
    options: SimulationOptions | None = None,
) -> TiltExperiment:
    """Simulate the reference trajectory on each robot, ideal and with one draw of errors.

    Parameters
    ----------
    robots : sequence of str or Robot
    errors : ErrorModel
        The errors of the ``errors`` case (one draw per robot, seeded).
    seed : int
        Robot ``k``'s errors are drawn from ``SeedSequence([seed, k])``.
    trajectory : Trajectory, optional
        Default the reference trajectory (design §9).
    duration, dt, output_rate, drive_rate, engine
        As in :func:`cablekit.simulation.simulate` (s, s, Hz, Hz, ``'numba'|'scipy'``).
    pretension : bool, optional
        Compensate the cables' stretch (:func:`simulate`). Default False here: the paper's
        experiment drives the drums to the rigid inverse kinematics, and so does its twin
        (the reproduction's numbers are those of that set-up).
    options : SimulationOptions, optional
        All the settings of :func:`simulate` as one value (its ``pretension`` included);
        when given, ``duration``, ``dt``, ``output_rate``, ``drive_rate``, ``engine`` and
        ``pretension`` must be left at their defaults.

    Returns
    -------
    TiltExperiment
    """

    keywords = dict(
        duration=duration, dt=dt, output_rate=output_rate, drive_rate=drive_rate, engine=engine
    )
    if options is None:
        opts = SimulationOptions(**keywords, pretension=bool(pretension))
    else:
        pre = {} if pretension is None else {"pretension": pretension}
        opts = SimulationOptions.resolve(options, **keywords, **pre)
    traj = reference_trajectory() if trajectory is None else trajectory
    runs: dict[tuple[str, str], SimulationResult] = {}
    for k, r in enumerate(robots):
        robot = load_robot(r) if isinstance(r, str) else r
        runs[(robot.name, "ideal")] = run_simulation(robot, traj, opts)
        if not errors.is_zero:
            rng = np.random.default_rng(np.random.SeedSequence([seed, k]))
            sample = errors.sample(robot, rng)
            runs[(robot.name, "errors")] = run_simulation(
                robot,
                traj,
                opts,
                actual=sample.apply(robot),
                length_offsets=sample.length_offsets,
            )
    return TiltExperiment(runs, errors, seed)
