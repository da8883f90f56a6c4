"""Set-up errors (seeded perturbations) and Monte Carlo over them on all cores.

An :class:`ErrorModel` draws independent zero-mean Gaussian errors:

- exit points a_i (frame assembly): each coordinate, standard deviation ``exit_sigma`` (m);
- anchor points b_i (platform manufacturing): each coordinate, ``anchor_sigma`` (m);
- drum radii r_w (cable winding): relative, ``drum_radius_sigma`` (-);
- initial cable-length offsets (the paper's "initial malpositioning": cable lengths set at
  homing), ``length_sigma`` (m), added to every paid-out length.

Each sample gets its own generator spawned from one ``numpy.random.SeedSequence(seed)``,
so a Monte Carlo is reproducible whatever the number of worker processes.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np
from joblib import Parallel, delayed

from .. import budget as _budget
from ..errors import InputError
from ..model.robot import Robot
from ..results import Result, jsonable, new_axes
from .result import SUMMARY_KEYS
from .simulator import SimulationOptions, run_simulation

SAMPLE_BYTES = 16 * 1024
"""Memory per Monte Carlo sample besides its robot arrays: its seed, set-up errors and
summary (bytes, a generous round figure)."""

__all__ = [
    "ErrorModel",
    "ErrorSample",
    "perturb_robot",
    "MonteCarloResult",
    "monte_carlo",
    "distribution",
]


@dataclass(frozen=True)
class ErrorModel:
    """Standard deviations of the set-up errors (SI units; see the module docstring)."""

    exit_sigma: float = 0.0
    anchor_sigma: float = 0.0
    drum_radius_sigma: float = 0.0
    length_sigma: float = 0.0

    def __post_init__(self):
        for name in ("exit_sigma", "anchor_sigma", "drum_radius_sigma", "length_sigma"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise InputError(f"{name}: expected a non-negative standard deviation, got {v!r}")

    @classmethod
    def from_sigma_mm(cls, sigma_mm: float) -> ErrorModel:
        """One knob for the CLI: ``sigma_mm`` millimetres on exit points, anchor points and
        initial lengths, and ``0.1 % x sigma_mm`` on the drum radii (0.02 mm per mm on a
        20 mm drum: winding errors are much smaller than assembly errors)."""
        s = float(sigma_mm)
        if not (np.isfinite(s) and s >= 0):
            raise InputError(f"--errors: expected a non-negative number of mm, got {sigma_mm!r}")
        return cls(s * 1e-3, s * 1e-3, s * 1e-3, s * 1e-3)

    @property
    def is_zero(self) -> bool:
        return not any(
            (self.exit_sigma, self.anchor_sigma, self.drum_radius_sigma, self.length_sigma)
        )

    def sample(self, robot: Robot, rng) -> ErrorSample:
        """Draw one set of errors for ``robot``.

        Parameters
        ----------
        robot : Robot
            The nominal robot.
        rng : int, SeedSequence or numpy.random.Generator
        """
        if rng is None:
            # An unseeded draw could not be repeated: the set-up errors must be reproducible.
            raise InputError("rng: expected a seed, a SeedSequence or a Generator, got None")
        rng = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        m = robot.n_cables
        da = rng.standard_normal((m, 3)) * self.exit_sigma
        db = rng.standard_normal((m, 3)) * self.anchor_sigma
        dr = rng.standard_normal(robot.n_drums) * self.drum_radius_sigma
        dl = rng.standard_normal(m) * self.length_sigma
        return ErrorSample(da, db, dr, dl)


@dataclass(frozen=True)
class ErrorSample:
    """One draw of set-up errors.

    Attributes
    ----------
    exit_offsets : ndarray (m, 3)
        (m), added to a_i.
    anchor_offsets : ndarray (m, 3)
        (m), added to b_i.
    drum_radius_scale : ndarray (d,)
        Relative errors: r_w -> r_w (1 + scale).
    length_offsets : ndarray (m,)
        (m), added to the paid-out lengths.
    """

    exit_offsets: np.ndarray
    anchor_offsets: np.ndarray
    drum_radius_scale: np.ndarray
    length_offsets: np.ndarray

    def apply(self, robot: Robot) -> Robot:
        """The actual robot (see :func:`perturb_robot`)."""
        return perturb_robot(
            robot,
            exit_offsets=self.exit_offsets,
            anchor_offsets=self.anchor_offsets,
            drum_radius_scale=self.drum_radius_scale,
        )


def perturb_robot(
    robot: Robot, *, exit_offsets=None, anchor_offsets=None, drum_radius_scale=None
) -> Robot:
    """A copy of ``robot`` with moved exit and anchor points and scaled drum radii.

    Parameters
    ----------
    robot : Robot
    exit_offsets, anchor_offsets : array_like, shape (m, 3), optional
        (m).
    drum_radius_scale : array_like, shape (d,), optional
        Relative radius errors (r_w (1 + scale)), each > -1.
    """
    changes = {}
    m = robot.n_cables
    for name, attr, value in (
        ("exit_offsets", "exit_points", exit_offsets),
        ("anchor_offsets", "anchors", anchor_offsets),
    ):
        if value is not None:
            v = np.asarray(value, dtype=float)
            if v.shape != (m, 3):
                raise InputError(f"{name}: expected shape ({m}, 3), got {v.shape}")
            changes[attr] = getattr(robot, attr) + v
    if drum_radius_scale is not None:
        robot.require("drum radius errors", "drum_radius")
        s = np.asarray(drum_radius_scale, dtype=float)
        if s.shape != (robot.n_drums,):
            raise InputError(f"drum_radius_scale: expected shape ({robot.n_drums},), got {s.shape}")
        if np.any(s <= -1):
            raise InputError("drum_radius_scale: expected values > -1 (positive radii)")
        changes["drum_radius"] = robot.drum_radius * (1.0 + s)
    return robot.replace(**changes) if changes else robot


def distribution(values) -> dict:
    """``{mean, p95, max}`` of samples (NaN-free: non-finite samples are dropped)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"mean": None, "p95": None, "max": None}
    return {"mean": float(v.mean()), "p95": float(np.percentile(v, 95)), "max": float(v.max())}


@dataclass(frozen=True)
class MonteCarloResult(Result):
    """Summaries of N perturbed runs.

    Follows the result protocol of :mod:`cablekit.results`: ``ok`` and ``status`` per
    sample; :meth:`to_dict` is :meth:`summary` with ``message``.

    Attributes
    ----------
    summaries : tuple of dict
        :meth:`SimulationResult.summary` of each sample, in sample order.
    errors : ErrorModel
    seed : int
        The seed used (the fresh entropy when ``monte_carlo`` was given ``seed=None``).
    wall_s : float
        Wall-clock time of the whole Monte Carlo (s).
    workers : int
    """

    summaries: list
    errors: ErrorModel
    seed: int
    wall_s: float
    workers: int

    @property
    def status(self) -> np.ndarray:
        """Per sample: the run's status label, (N,) of str."""
        return np.array([str(s["status"]) for s in self.summaries], dtype=str)

    @property
    def ok(self) -> np.ndarray:
        """Per sample: the run completed (``status == 'ok'``), (N,) of bool."""
        return self.status == "ok"

    @property
    def message(self) -> str:
        n = len(self.summaries)
        tilt = distribution(self.values("max_tilt_deg"))["max"]
        worst = "" if tilt is None else f"; worst tilt {tilt:.3g} deg"
        return f"{int(self.ok.sum())} of {n} perturbed runs completed{worst}"

    def to_dict(self) -> dict:
        """:meth:`summary` with ``status`` (per sample) and ``message``."""
        return jsonable({**self.summary(), "status": self.status, "message": self.message})

    def plot(self, ax=None, *, key: str = "max_tilt_deg"):
        """Histogram of one summary key over the samples (default the largest tilt, deg).

        Parameters
        ----------
        ax : matplotlib Axes, optional
        key : str
            One of :data:`cablekit.simulation.result.SUMMARY_KEYS`.

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="MonteCarloResult.plot")
        v = self.values(key)
        ax.hist(v[np.isfinite(v)], bins=max(5, min(50, len(v) // 4)))
        ax.set_xlabel(key)
        ax.set_ylabel("samples")
        ax.set_title(self.message)
        return ax

    def values(self, key: str) -> np.ndarray:
        """One summary key over the samples, (N,) (NaN where a run gave none)."""
        return np.array(
            [s[key] if s[key] is not None else np.nan for s in self.summaries], dtype=float
        )

    def summary(self, keys=None) -> dict:
        """Each key as ``{mean, p95, max}``; ``samples``, ``failed`` and ``workers`` added."""

        keys = SUMMARY_KEYS if keys is None else keys
        out = {k: distribution(self.values(k)) for k in keys}
        out["samples"] = len(self.summaries)
        out["failed"] = int(sum(s["status"] != "ok" for s in self.summaries))
        out["workers"] = self.workers
        out["total_wall_s"] = self.wall_s
        return out


def _run_one(args):
    nominal, trajectory, sample, options = args
    res = run_simulation(
        nominal,
        trajectory,
        options,
        actual=sample.apply(nominal),
        length_offsets=sample.length_offsets,
    )
    return res.summary()


def monte_carlo(
    nominal: Robot,
    trajectory,
    errors: ErrorModel,
    n_samples: int,
    *,
    seed: int | None = 0,
    workers: int | None = None,
    duration: float | None = None,
    dt: float | None = None,
    output_rate: float = 500.0,
    drive_rate: float = 1000.0,
    engine: str = "numba",
    pretension: bool | None = None,
    options=None,
) -> MonteCarloResult:
    """Simulate ``n_samples`` perturbed set-ups in parallel processes.

    Parameters
    ----------
    nominal : Robot
    trajectory : Trajectory
    errors : ErrorModel
    n_samples : int
        >= 1.
    seed : int or None
        Seed of the SeedSequence the samples' generators are spawned from; None draws fresh
        entropy, which the result records as its ``seed`` (so the run can be repeated).
    workers : int, optional
        Worker processes; default ``os.cpu_count()``. 1 runs in this process.
    duration, dt, output_rate, drive_rate, engine
        As in :func:`cablekit.simulation.simulate` (s, s, Hz, Hz, ``'numba'|'scipy'``).
    pretension : bool, optional
        Compensate the cables' stretch (:func:`simulate`). Default False here: a study of
        set-up errors is one of the paper's set-up, whose drums follow the rigid inverse
        kinematics (as :func:`run_tilt_experiment`).
    options : SimulationOptions, optional
        All the settings of :func:`simulate` as one value (its ``pretension`` included);
        when given, ``duration``, ``dt``, ``output_rate``, ``drive_rate``, ``engine`` and
        ``pretension`` must be left at their defaults.

    Returns
    -------
    MonteCarloResult
    """
    keywords = dict(
        duration=duration, dt=dt, output_rate=output_rate, drive_rate=drive_rate, engine=engine
    )
    if options is None:
        opts = SimulationOptions(**keywords, pretension=bool(pretension))
    else:
        pre = {} if pretension is None else {"pretension": pretension}
        opts = SimulationOptions.resolve(options, **keywords, **pre)
    if not isinstance(errors, ErrorModel):
        raise InputError(f"errors: expected an ErrorModel, got {type(errors).__name__}")
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)):
        raise InputError(f"n_samples: expected an integer >= 1, got {n_samples!r}")
    n = int(n_samples)
    if n < 1:
        raise InputError(f"n_samples: expected at least 1, got {n_samples!r}")
    # Each sample holds a perturbed robot and its summary while the samples run.
    _budget.check(
        n,
        what="samples",
        given=_budget.given(n_samples=n),
        bytes_each=SAMPLE_BYTES + 64 * nominal.n_cables * 8,
        budget=opts.budget,
    )
    if workers is not None and (
        isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1
    ):
        raise InputError(f"workers: expected an integer >= 1 or None, got {workers!r}")
    root = np.random.SeedSequence(seed)
    children = root.spawn(n)
    samples = [errors.sample(nominal, np.random.default_rng(c)) for c in children]
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    workers = max(1, min(workers, n))
    jobs = [(nominal, trajectory, s, opts) for s in samples]
    start = time.perf_counter()
    if workers == 1:
        summaries = [_run_one(j) for j in jobs]
    else:
        # joblib's loky processes do not re-import the caller's __main__ (as the 'spawn'
        # start method of multiprocessing does), so a plain script without a main guard
        # works; they are fresh processes, not forks of one that runs OpenMP threads, and
        # load the compiled kernel from Numba's cache.
        summaries = Parallel(n_jobs=workers, backend="loky")(delayed(_run_one)(j) for j in jobs)
    # With seed=None, the fresh entropy drawn is recorded: the run can still be repeated.
    used = seed if seed is not None else int(root.entropy)
    return MonteCarloResult(tuple(summaries), errors, used, time.perf_counter() - start, workers)
