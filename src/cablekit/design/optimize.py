"""``optimize_design``: a persistent design study over a base robot, and its results.

The output folder holds::

    OUT/design.json     what the study is (base robot, storage, study name, problem); written first
    OUT/study.journal   the default storage (an Optuna journal file; OUT/study.db, an SQLite
                        file, in folders made by earlier versions, which resume there)
    OUT/best.yaml       the best feasible design as a robot file (reloads as a valid robot)
    OUT/pareto/trial-N.yaml   the feasible Pareto front's designs (several objectives)
    OUT/summary.json    the result (the CLI's --json output)
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import budget as _budget
from ..errors import CablekitError, InputError
from ..fileio import atomic_write, check_output, output_folder, to_jsonable
from ..kernels.status import Status
from ..model.io import builtin_text, load_robot, parse_spec, spec_to_yaml, yaml_load
from ..model.robot import Robot
from ..results import Result, jsonable
from .objectives import DaskClient, DesignProblem, evaluate_design, make_problem
from .space import DesignSpace, compile_space, default_space, load_space
from .storage import (
    GRACE_PERIOD,
    HEARTBEAT_INTERVAL,
    absolute_storage,
    default_storage,
    load_stored_study,
)
from .study import SAMPLERS, StudyConfig, counted, create_or_load
from .workers import run_study

__all__ = [
    "DesignResult",
    "design_robot_yaml",
    "design_spec",
    "load_result",
    "optimize_design",
    "pareto_front",
]

MANIFEST = "design.json"
SUMMARY = "summary.json"


@dataclass(frozen=True)
class DesignResult(Result):
    """The state of a design study after a run.

    Follows the result protocol of :mod:`cablekit.results`: ``ok`` when some trial is
    feasible (``status`` ``ok``, else ``infeasible``); :meth:`to_dict` is :meth:`summary`.

    Attributes
    ----------
    out : Path
        The output folder.
    objectives : tuple of str
    best_value : float, list of float or None
        The best feasible value (one objective), or the chosen Pareto design's values
        (several: the front's member with the largest sum of range-normalised values);
        None when no trial is feasible.
    best_trial : int or None
    best_robot : Path or None
        The robot file of the best design.
    base_values : dict
        The base design's objective values (trial 0 of the study).
    trials : list of dict
        Every trial: number, state, values, feasible, constraints, metrics, failure.
    pareto : list of dict
        The feasible Pareto front (several objectives): trial, values, robot.
    counts : dict
        complete, failed, running, feasible.
    """

    out: Path
    objectives: tuple[str, ...]
    best_value: float | list | None
    best_values: dict
    best_trial: int | None
    best_robot: Path | None
    base_values: dict
    base_metrics: dict
    best_metrics: dict
    trials: list
    pareto: list
    counts: dict
    storage: str
    study: str
    lock_measure: str = "stiffness"

    def summary(self) -> dict:
        """Plain data (the CLI's ``--json``)."""
        return to_jsonable(
            {
                "best_value": self.best_value,
                "best_values": self.best_values,
                "trials": self.counts["complete"] + self.counts["failed"],
                "best_robot": None if self.best_robot is None else str(self.best_robot),
                "best_trial": self.best_trial,
                "objectives": list(self.objectives),
                "base_values": self.base_values,
                "base_metrics": self.base_metrics,
                "best_metrics": self.best_metrics,
                "pareto": self.pareto,
                "counts": self.counts,
                "storage": self.storage,
                "study": self.study,
                "out": str(self.out),
            }
        )

    @property
    def ok(self) -> bool:
        """Some trial is feasible (there is a best design)."""
        return self.best_trial is not None

    @property
    def status(self) -> str:
        """``ok``, or ``infeasible`` when no trial satisfies the constraints."""
        return Status.OK.label if self.ok else Status.INFEASIBLE.label

    @property
    def message(self) -> str:
        c = self.counts
        head = f"{c.get('complete', 0)} trials complete, {c.get('feasible', 0)} feasible"
        if not self.ok:
            return head + "; no feasible design"
        return head + f"; best trial {self.best_trial}: {self.best_robot}"

    def to_dict(self) -> dict:
        """:meth:`summary` with ``ok``, ``status`` and ``message``."""
        return jsonable(
            {**self.summary(), "ok": self.ok, "status": self.status, "message": self.message}
        )

    def plot(self, ax=None):
        """Objective value per trial with the running best (first objective).

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        # design.report imports this module at its top, so this one import stays here.
        from .report import plot_history

        return plot_history(self, ax=ax)


def _base_yaml(robot: Robot) -> tuple[str, str]:
    """The base robot's file text and its source (``builtin:NAME`` or a path)."""

    src = robot.source
    if src is None:
        raise InputError(
            f"base: {robot.name} was not loaded from a file; give a robot file or built-in name"
        )
    if src.startswith("builtin:"):
        return builtin_text(src.removeprefix("builtin:")), src
    return Path(src).read_text(encoding="utf-8"), src


def design_spec(base_yaml: str, exit_points, anchors, *, name: str, note: str):
    """The base robot's spec with new exit points and anchors, a name and a note.

    Parameters
    ----------
    base_yaml : str
        The base robot file.
    exit_points, anchors : array_like, shape (m, 3)
        The design's points (m), rounded to 1e-9 m.
    name : str
        The design's name.
    note : str
        Appended to the base's description.

    Returns
    -------
    RobotSpec
    """

    spec = parse_spec(yaml_load(base_yaml), "base")
    A = np.asarray(exit_points, dtype=float)
    B = np.asarray(anchors, dtype=float)
    cables = [
        c.model_copy(
            update={
                "exit": [float(round(v, 9)) for v in A[i]],
                "anchor": [float(round(v, 9)) for v in B[i]],
            }
        )
        for i, c in enumerate(spec.cables)
    ]
    desc = (spec.description + " " if spec.description else "") + note
    return spec.model_copy(update={"cables": cables, "name": name, "description": desc})


def design_robot_yaml(base_yaml: str, exit_points, anchors, *, name: str, note: str) -> str:
    """A robot file: the base robot's with new exit points and anchors (see
    :func:`design_spec`).

    Every text the user gave (names, descriptions) goes through the YAML writer's own
    quoting; the file has no comments. It is reloaded through the full validation
    (parallelogram conditions included) and must give back the spec it was written from.

    Parameters
    ----------
    base_yaml : str
        The base robot's file (YAML text).
    exit_points : array_like, shape (m, 3)
        The design's exit points A_i in F0 (m).
    anchors : array_like, shape (m, 3)
        The design's anchors b_i in F1 (m).
    name : str
        The new robot's name.
    note : str
        Its description.

    Returns
    -------
    str
        The robot file (YAML).

    Raises
    ------
    CablekitError
        The written file would not reload to the same spec.
    """

    spec = design_spec(base_yaml, exit_points, anchors, name=name, note=note)
    text = spec_to_yaml(spec)
    again = parse_spec(yaml_load(text), "design")
    if again != spec:
        raise CablekitError(
            "design: the robot file written for a design does not reload to the same "
            "robot; nothing written"
        )
    Robot.from_spec(again, source="design")
    return text


def pareto_front(values: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of ``values`` (n, k), all maximised.

    Parameters
    ----------
    values : array_like, shape (n, k)
        One row of objective values per trial, all maximised.

    Returns
    -------
    ndarray of int, shape (p,)
        Row indices, in order.
    """
    V = np.asarray(values, dtype=float)
    keep = []
    for i in range(len(V)):
        dominated = np.any(np.all(V >= V[i], axis=1) & np.any(V > V[i], axis=1))
        if not dominated:
            keep.append(i)
    return np.array(keep, dtype=int)


def _default_study_name(base: str, objectives) -> str:
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "-", Path(base).stem if "/" in base else base)
    return f"{stem}-{'-'.join(objectives)}"


def optimize_design(
    base,
    *,
    out,
    space=None,
    objectives=("volume",),
    trials: int = 100,
    workers: int = 1,
    storage: str | None = None,
    study: str | None = None,
    sampler: str | None = None,
    seed: int = 0,
    task_box=None,
    task_step: float = 0.1,
    bounds=None,
    step: float = 0.1,
    gamma=None,
    model: str | None = None,
    lock_measure: str = "stiffness",
    interference: bool = True,
    characteristic_length: float = 1.0,
    scheduler: str | None = None,
    progress: bool = False,
    heartbeat_interval: int | None = None,
    grace_period: int | None = None,
    budget=None,
) -> DesignResult:
    """Optimise the cable arrangement of a robot: a persistent, resumable Optuna study.

    Parameters
    ----------
    base : str, path or Robot
        The base robot (built-in name or file).
    out : path-like
        Output folder (created). Running again with the same folder and options resumes
        the study.
    space : DesignSpace, DesignSpaceSpec, mapping or path, optional
        Default :func:`cablekit.design.space.default_space` of the base robot.
    objectives : str or sequence of str
        ``volume``, ``margin``, ``lock`` (see :mod:`cablekit.design.objectives`).
    trials : int
        Size of the study (see :mod:`cablekit.design.study`).
    workers : int
        Worker processes on this machine.
    storage : str, optional
        Storage URL (:mod:`cablekit.design.storage`): default the journal file
        ``journal:///OUT/study.journal`` (or ``OUT/study.db`` where an earlier version made
        one); ``postgresql+psycopg://...`` to share the study between machines.
    study : str, optional
        Study name; default ``BASE-OBJECTIVES``.
    sampler : {'cmaes', 'tpe', 'nsga2', 'random'}, optional
        Default ``cmaes`` for one objective, ``tpe`` for several (on cdsmg-b volume + lock,
        TPE's front after 600 trials dominated NSGA-II's after 1,000).
    seed : int
    task_box, task_step, bounds, step, gamma, model, lock_measure, interference
        The problem (:func:`cablekit.design.objectives.make_problem`).
    characteristic_length, scheduler
        The problem (:func:`cablekit.design.objectives.make_problem`).
    progress : bool
        Progress bar on stderr.
    heartbeat_interval, grace_period : int, optional
        Seconds between a running trial's heartbeats, and without one before the trial is
        stale and queued again (RDB storages; default 10 and 60).
    budget : Budget, optional
        Limits of the work (:mod:`cablekit.budget`): the trials and the points of the WFW and
        task grids, checked before any trial runs. Default from the environment.

    Returns
    -------
    DesignResult

    Raises
    ------
    InputError
        Bad space, objective, sampler, storage, boxes or counts (before any trial runs).
    """

    robot = load_robot(base)
    base_yaml, base_source = _base_yaml(robot)
    if isinstance(space, DesignSpace):
        if space.robot is not robot and space.robot != robot:
            raise InputError("space: compiled over another robot than base")
    elif space is None:
        space = default_space(robot)
    elif isinstance(space, str | Path):
        space = compile_space(robot, load_space(space))
    else:
        space = compile_space(robot, space)
    if space.dimension == 0:
        raise InputError("space: nothing to vary (every part is fixed)")
    problem = make_problem(
        space,
        objectives,
        bounds=bounds,
        step=step,
        task_box=task_box,
        task_step=task_step,
        gamma=gamma,
        model=model,
        lock_measure=lock_measure,
        interference=interference,
        characteristic_length=characteristic_length,
        scheduler=scheduler,
        budget=budget,
    )
    if not isinstance(trials, int | np.integer) or isinstance(trials, bool) or trials < 1:
        raise InputError(f"{_budget.label('trials')}: expected an integer >= 1, got {trials!r}")
    _budget.check(
        int(trials), what="trials", given=_budget.given(trials=int(trials)), budget=budget
    )
    if not isinstance(workers, int | np.integer) or isinstance(workers, bool) or workers < 1:
        raise InputError(f"workers: expected an integer >= 1, got {workers!r}")
    _budget.check_workers(int(workers), "workers", budget=budget)
    # Worker w seeds its sampler with seed + 7919 w; NumPy takes seeds in [0, 2**32).
    top = 2**32 - 1 - 7919 * (int(workers) - 1)
    if not isinstance(seed, int | np.integer) or isinstance(seed, bool) or not 0 <= seed <= top:
        raise InputError(f"seed: expected an integer from 0 to {top}, got {seed!r}")
    if sampler is None:
        sampler = "cmaes" if len(problem.objectives) == 1 else "tpe"
    if sampler not in SAMPLERS:
        raise InputError(f"sampler: expected one of {list(SAMPLERS)}, got {sampler!r}")
    if sampler == "cmaes" and len(problem.objectives) > 1:
        raise InputError("sampler: cmaes optimises one objective; use tpe or nsga2 for several")
    out = Path(out)
    # A study folder is continued, never replaced; a folder of anything else is refused.
    check_output(out, "design-study", resume=True, label="out")
    for what, value in (("heartbeat_interval", heartbeat_interval), ("grace_period", grace_period)):
        if value is not None and (
            not isinstance(value, int | np.integer) or isinstance(value, bool) or value < 1
        ):
            raise InputError(f"{what}: expected an integer >= 1 (s), got {value!r}")
    storage = absolute_storage(default_storage(out) if storage is None else storage)
    name = study or _default_study_name(robot.name, problem.objectives)
    config = StudyConfig(
        problem=problem,
        storage=storage,
        study=name,
        trials=int(trials),
        sampler=sampler,
        seed=int(seed),
        heartbeat_interval=heartbeat_interval or HEARTBEAT_INTERVAL,
        grace_period=grace_period or GRACE_PERIOD,
    )
    with output_folder(out, "design-study", resume=True, label="out"):
        with DaskClient(problem.scheduler) as dask:
            _run(config, out, base_yaml, base_source, sampler, int(workers), progress, dask.client)
        return collect(out, config=config, base_yaml=base_yaml)


def _run(config, out, base_yaml, base_source, sampler, workers, progress, client) -> None:
    create_or_load(config, base_yaml=base_yaml, base_source=base_source, client=client)
    atomic_write(
        out / MANIFEST,
        json.dumps(
            to_jsonable(
                {
                    "base_source": base_source,
                    "storage": config.storage,
                    "study": config.study,
                    "sampler": sampler,
                    "problem": config.problem.settings(),
                }
            ),
            indent=2,
        ),
    )
    run_study(config, workers=workers, progress=progress, client=client)


def _trial_rows(study) -> list[dict]:
    rows = []
    for t in study.get_trials(deepcopy=False):
        ua = dict(t.user_attrs)
        ua.update(ua.pop("result", {}))
        rows.append(
            {
                "number": t.number,
                "state": t.state.name.lower(),
                "values": ua.get("values"),
                "feasible": bool(ua.get("feasible", False)),
                "constraints": ua.get("constraint_values"),
                "metrics": ua.get("metrics"),
                "failure": ua.get("failure"),
                "worker": ua.get("worker"),
                "base": bool(ua.get("base", False)),
                "duplicate_of": ua.get("duplicate_of"),
                "params": dict(t.params),
                "exit_points": ua.get("exit_points"),
                "anchors": ua.get("anchors"),
                "seconds": None if t.duration is None else t.duration.total_seconds(),
            }
        )
    return rows


def collect(
    out, *, config: StudyConfig | None = None, base_yaml: str | None = None, write: bool = True
) -> DesignResult:
    """Read a study's trials, write the best design(s) and ``summary.json``."""
    if not write:
        return _collect(out, config, base_yaml, write)
    with output_folder(out, "design-study", resume=True, label="out"):
        return _collect(out, config, base_yaml, write)


def _collect(out, config, base_yaml, write) -> DesignResult:

    out = Path(out)
    if config is None:
        man = read_manifest(out)
        storage_url, name = man["storage"], man["study"]
    else:
        storage_url, name = config.storage, config.study
    st = load_stored_study(storage_url, name)
    meta = st.user_attrs.get("cablekit", {})
    base_yaml = base_yaml or meta.get("base_yaml")
    objectives = tuple(meta.get("settings", {}).get("objectives", ()))
    rows = _trial_rows(st)
    done = [r for r in rows if r["state"] == "complete" and r["values"] is not None]
    feas = [r for r in done if r["feasible"]]
    counts = {
        "complete": len(done),
        "failed": sum(r["state"] == "fail" and r["failure"] is not None for r in rows),
        "interrupted": sum(r["state"] == "fail" and r["failure"] is None for r in rows),
        "running": sum(r["state"] == "running" for r in rows),
        "waiting": sum(r["state"] == "waiting" for r in rows),
        "feasible": len(feas),
        "counted": sum(counted(t) for t in st.get_trials(deepcopy=False)),
    }
    base = meta.get("base_evaluation") or next((r for r in done if r["base"]), None)
    best = None
    pareto = []
    if feas:
        V = np.array([[r["values"][o] for o in objectives] for r in feas])
        if len(objectives) == 1:
            best = feas[int(np.argmax(V[:, 0]))]
        else:
            # A repeated design (or an equal score) appears once on the front.
            uniq = [
                i
                for i, r in enumerate(feas)
                if r["duplicate_of"] is None
                and not any(np.array_equal(V[i], V[j]) for j in range(i))
            ]
            idx = np.array(uniq)[pareto_front(V[uniq])]
            F = V[idx]
            span = np.where(np.ptp(F, axis=0) > 0, np.ptp(F, axis=0), 1.0)
            score = ((F - F.min(axis=0)) / span).sum(axis=1)
            best = feas[int(idx[int(np.argmax(score))])]
            order = np.argsort(-F[:, 0])
            pareto = [
                {"trial": feas[int(idx[k])]["number"], "values": feas[int(idx[k])]["values"]}
                for k in order
            ]
    best_robot = None
    if write and best is not None and base_yaml is not None:
        best_robot = _write_design(out / "best.yaml", base_yaml, best, objectives, meta)
        for p in pareto:
            row = next(r for r in feas if r["number"] == p["trial"])
            path = out / "pareto" / f"trial-{row['number']:05d}.yaml"
            p["robot"] = str(_write_design(path, base_yaml, row, objectives, meta))
        # A resumed study's front moves on: designs no longer on it leave the folder, so
        # that OUT/pareto/ is the front of summary.json.
        keep = {Path(p["robot"]).name for p in pareto}
        for old in (out / "pareto").glob("trial-*.yaml") if (out / "pareto").is_dir() else ():
            if old.name not in keep and re.fullmatch(r"trial-\d+\.yaml", old.name):
                old.unlink(missing_ok=True)
    if not write and best is not None and (out / "best.yaml").is_file():
        best_robot = out / "best.yaml"
    if best is None:
        best_value = None
    elif len(objectives) == 1:
        best_value = float(best["values"][objectives[0]])
    else:
        best_value = [float(best["values"][o]) for o in objectives]
    result = DesignResult(
        out=out,
        objectives=objectives,
        best_value=best_value,
        best_values={} if best is None else dict(best["values"]),
        best_trial=None if best is None else best["number"],
        best_robot=best_robot,
        base_values={} if base is None else base["values"],
        base_metrics={} if base is None else base["metrics"],
        best_metrics={} if best is None else best["metrics"],
        trials=rows,
        pareto=pareto,
        counts=counts,
        storage=storage_url,
        study=name,
        lock_measure=meta.get("settings", {}).get("lock_measure", "stiffness"),
    )
    if write:
        atomic_write(out / SUMMARY, json.dumps(result.summary(), indent=2))
    return result


def _write_design(path: Path, base_yaml: str, row: dict, objectives, meta) -> Path:

    stem = parse_spec(yaml_load(base_yaml), "base").name
    vals = ", ".join(f"{o} {row['values'][o]:.6g}" for o in objectives)
    note = f"optimised design (trial {row['number']}: {vals})."
    text = design_robot_yaml(
        base_yaml,
        row["exit_points"],
        row["anchors"],
        name=f"{stem}-opt-{row['number']}",
        note=note,
    )
    atomic_write(path, text)
    return path


def read_manifest(out) -> dict:
    """``OUT/design.json``; an error naming the folder when it is not a design study."""
    p = Path(out) / MANIFEST
    if not p.is_file():
        raise InputError(f"{out}: not a design-study folder (no {MANIFEST}); run `design optimize`")
    try:
        return json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError(f"{p}: cannot read: {exc}") from None


def load_result(out) -> DesignResult:
    """The result of a study folder (reads the storage; writes nothing).

    Parameters
    ----------
    out : path-like
        A study folder (:func:`optimize_design`).
    """
    return collect(out, write=False)


def evaluate_base(problem: DesignProblem):
    """The base design's evaluation (for comparisons)."""
    return evaluate_design(problem)
