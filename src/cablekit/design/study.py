"""Persistent, parallel design studies on Optuna (public API only).

A study lives in an Optuna storage (:mod:`cablekit.design.storage`): by default the journal
file ``OUT/study.journal``, so an interrupted run continues where it stopped when the same
command runs again, and no finished trial is lost. Several worker processes on one machine
share that file (``workers=K``, :func:`cablekit.design.workers.run_study`); workers on
several machines share one database URL (PostgreSQL, MySQL): run the same command, with the
same ``storage`` and ``study``, on each machine.

``trials=N`` is the size of the study: a run stops once the study holds N *counted* trials:
finished (complete, or failed in their evaluation) or running under a worker's tag. Each
worker writes its tag ``HOST:PID:W`` (user attribute ``worker``) as the first thing a trial
does, before any parameter is drawn. A trial interrupted by Ctrl-C is failed without a
reason (not counted: a new trial takes its place); a trial left running by a worker that
died is failed the same way and queued again with its parameters (:func:`retry_orphans`,
:func:`cablekit.design.storage.retry_trial`).

A worker reads the count before its first trial and after each of its trials, and starts
another trial only while the count is below N. With K workers (every process running trials
of the study at the same time, on every machine) a study ends with at most N + K - 1
counted trials. Take the latest of the reads after which a trial was started that counts
in the end: it saw at most N - 1 counted trials. A trial that counts in the end and that
read did not see had not been tagged by then (a trial is tagged before it finishes), so it
is the one trial its worker started after its own last read up to then: at most one per
worker, the reader's included, N - 1 + K in all (fewer where a counted trial is failed
later, interrupted or stale). The K - 1 extra trials do happen: a read cannot see a trial
that another worker has just created but not yet tagged.

Samplers: ``cmaes`` (default for one objective; starts from the base design), ``tpe``
(multivariate; default for several objectives), ``nsga2``, ``random``. TPE and NSGA-II take the
constraints as constraints; CMA-ES and random search see an infeasible design as the value
``-violation`` (below every feasible design: every objective of a feasible design is >= 0
except a margin, which is >= 0 whenever its task box is feasible).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import signal
import socket
import threading
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import CablekitError, InputError, require
from . import objectives
from .objectives import DaskClient, DesignProblem, evaluate_design
from .storage import GRACE_PERIOD, HEARTBEAT_INTERVAL, open_storage, redact, retry_trial

__all__ = [
    "SAMPLERS",
    "StudyConfig",
    "counted",
    "create_or_load",
    "retry_orphans",
    "run_worker",
    "study_fingerprint",
    "worker_tag",
]

log = logging.getLogger("cablekit.design")

SAMPLERS = ("cmaes", "tpe", "nsga2", "random")
ATTR = "cablekit"  # study user attribute holding the settings
PROCESS_ATTR = "process "  # + worker tag: study user attribute naming that worker's process
POPULATION = 24  # NSGA-II population; also the seeded start of TPE and NSGA-II
START_SPREAD = 0.1  # std of the seeded start around the base design (unit parameters)


class _EvaluationFailed(Exception):
    """A trial's evaluation failed (recorded as a failed trial with its reason)."""


@dataclass(frozen=True)
class StudyConfig:
    """Everything a worker process needs to run trials of one study (picklable).

    Attributes
    ----------
    problem : DesignProblem
    storage : str
        Storage URL (:func:`cablekit.design.storage.open_storage`).
    study : str
        Study name.
    trials : int
        Target size of the study (see the module docstring).
    sampler : str
    seed : int
        Worker w seeds its sampler with ``seed + 7919 w``.
    heartbeat_interval, grace_period : int
        Seconds (RDB storages; a journal file has no heartbeat).
    """

    problem: DesignProblem
    storage: str
    study: str
    trials: int
    sampler: str
    seed: int
    heartbeat_interval: int = HEARTBEAT_INTERVAL
    grace_period: int = GRACE_PERIOD

    def open(self):
        """This study's storage."""
        return open_storage(
            self.storage, heartbeat_interval=self.heartbeat_interval, grace_period=self.grace_period
        )


def _optuna():
    return require("optuna", feature="design optimisation", extra="design")


def study_fingerprint(problem: DesignProblem, base_yaml: str) -> str:
    """A hash of the base robot and the problem: a resumed study must have the same.

    Parameters
    ----------
    problem : DesignProblem
        The problem's settings.
    base_yaml : str
        The base robot's file (YAML text).

    Returns
    -------
    str
        16 hexadecimal digits.
    """
    blob = json.dumps({"base": base_yaml, "problem": problem.settings()}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _jsonable_evaluation(ev) -> dict:
    return {
        "values": {k: float(v) for k, v in ev.values.items()},
        "constraints": {k: float(v) for k, v in ev.constraints.items()},
        "feasible": bool(ev.feasible),
        "metrics": {
            k: (v if isinstance(v, bool | int) else float(v)) for k, v in ev.metrics.items()
        },
    }


def create_or_load(config: StudyConfig, *, base_yaml: str, base_source: str, client=None):
    """Create the study, or load it and check it was made with the same settings.

    Parameters
    ----------
    config : StudyConfig
    base_yaml, base_source : str
        The base robot's file text and where it came from.
    client : dask.distributed.Client, optional
        For the base design's score (``problem.scheduler``).

    Returns
    -------
    (optuna.Study, bool)
        The study and whether it was created now.
    """
    optuna = _optuna()
    storage = config.open()
    fp = study_fingerprint(config.problem, base_yaml)
    if config.study not in optuna.study.get_all_study_names(storage):
        space = config.problem.space
        # The base robot as given is scored once and stored with the study: the numbers a
        # design is compared with. Not a trial: scored apart from the trials' evaluation.
        base_ev = objectives.evaluate_design(config.problem, robot=space.robot, client=client)
        try:
            study = optuna.create_study(
                study_name=config.study,
                storage=storage,
                directions=["maximize"] * len(config.problem.objectives),
            )
        except optuna.exceptions.DuplicatedStudyError:
            pass  # made meanwhile by a worker of another machine: load it below
        else:
            _initialise(study, config, fp, base_yaml, base_source, base_ev)
            return study, True
    study = optuna.load_study(study_name=config.study, storage=storage)
    meta = _settings_of(study, config)
    if meta.get("fingerprint") != fp:
        raise InputError(
            f"study: {config.study!r} in {redact(config.storage)} was made with other "
            f"settings ({_differences(meta, config.problem.settings(), base_yaml)}); "
            "resume it with the same options, or choose another --study or --out"
        )
    return study, False


def _initialise(study, config: StudyConfig, fp, base_yaml, base_source, base_ev) -> None:
    """A new study's settings (first: a worker of another machine loading the study a moment
    later needs them), then its queue."""
    space = config.problem.space
    x0 = space.encode()
    # When the base lies in the space it is also trial 0 (then the study knows what it
    # improves on); when it does not (a space that excludes it), trial 0 is the nearest
    # design of the space, marked ``start``.
    A, B = space.decode(x0)
    inside = bool(
        np.allclose(A, space.robot.exit_points, atol=1e-9)
        and np.allclose(B, space.robot.anchors, atol=1e-9)
    )
    study.set_user_attr(
        ATTR,
        {
            "fingerprint": fp,
            "settings": config.problem.settings(),
            "base_yaml": base_yaml,
            "base_source": base_source,
            "base_in_space": inside,
            "base_evaluation": _jsonable_evaluation(base_ev),
            "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
        },
    )
    study.enqueue_trial(
        dict(zip(space.names, x0.tolist(), strict=True)),
        user_attrs={"base": True} if inside else {"start": True},
    )
    if config.sampler in ("tpe", "nsga2"):
        # A start population around the base design instead of uniform draws over the
        # whole space, where a CDSMG is rarely feasible (CMA-ES starts there by itself).
        rng = np.random.default_rng(config.seed)
        for _ in range(POPULATION - 1):
            u = np.clip(x0 + START_SPREAD * rng.standard_normal(len(x0)), 0.0, 1.0)
            study.enqueue_trial(dict(zip(space.names, u.tolist(), strict=True)))


def _settings_of(study, config: StudyConfig) -> dict:
    """The cablekit settings of a stored study.

    A study that another machine's worker has just made gets them with its next storage
    write: an empty study without them is read again for a second before it is called
    foreign.
    """
    for _ in range(10):
        meta = study.user_attrs.get(ATTR)
        if meta is not None or study.get_trials(deepcopy=False):
            break
        time.sleep(0.1)
    if meta is None:
        raise InputError(
            f"study: {config.study!r} in {redact(config.storage)} is not a cablekit design "
            "study; choose another --study name"
        )
    return meta


def _differences(meta: dict, settings: dict, base_yaml: str) -> str:
    """Which settings of a stored study differ from this run's: ``step 0.2 there, 0.25 here``."""
    old = meta.get("settings", {})
    out = []
    if meta.get("base_yaml") is not None and meta.get("base_yaml") != base_yaml:
        out.append(f"base robot {meta.get('base_source', '?')} there, another file here")
    for k in settings:
        if k == "parameters" or old.get(k) == settings[k]:
            continue
        if k == "space":
            out.append("design space")
        else:
            out.append(f"{k} {old.get(k)!r} there, {settings[k]!r} here")
    return "; ".join(out) or "a different version of the settings"


def _sampler(config: StudyConfig, worker: int):
    optuna = _optuna()
    seed = int(config.seed) + 7919 * worker
    problem = config.problem
    if config.sampler == "cmaes":
        require("cmaes", feature="the CMA-ES sampler", extra="design")
        space = problem.space
        x0 = dict(zip(space.names, space.encode().tolist(), strict=True))
        # Start from the base design with a step of 1/10 of each region: CMA-ES's default
        # (the centre of the space, a sixth of it) is mostly infeasible for a CDSMG.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", FutureWarning)
            return optuna.samplers.CmaEsSampler(
                x0=x0,
                sigma0=0.1,
                seed=seed,
                n_startup_trials=0,
                warn_independent_sampling=False,
            )
    if config.sampler == "tpe":
        return optuna.samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=10)
    if config.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed, population_size=POPULATION)
    return optuna.samplers.RandomSampler(seed=seed)


# ---------------------------------------------------------------------------- counting
def counted(trial) -> bool:
    """Whether a trial counts towards the study's size (see the module docstring).

    Queued (``WAITING``) trials do not count: a start population larger than a small study
    waits for a later, larger run, and a queued retry replaces a dead worker's trial that
    no longer counts. A ``RUNNING`` trial counts once its worker has tagged it: an untagged
    one is a trial whose worker died before it drew a parameter (nothing to lose or retry).

    Parameters
    ----------
    trial : optuna.trial.FrozenTrial
        A trial of the study.

    Returns
    -------
    bool
    """
    s = trial.state.name
    if s in ("COMPLETE", "PRUNED"):
        return True
    if s == "RUNNING":
        return "worker" in trial.user_attrs
    return s == "FAIL" and "failure" in trial.user_attrs


def _count(study) -> int:
    return sum(counted(t) for t in study.get_trials(deepcopy=False))


# ---------------------------------------------------------------------------- workers
def worker_tag(worker: int) -> str:
    """``HOST:PID:W``, stored with each trial (which process of which machine ran it).

    Parameters
    ----------
    worker : int
        The worker's number on this machine.

    Returns
    -------
    str
    """
    return f"{socket.gethostname()}:{os.getpid()}:{worker}"


def _pid_space() -> str:
    """Where a process id means one process: this host, its boot and PID namespace.

    Two containers may share a host name but not a PID namespace; a reboot restarts the
    ids.
    """
    host = socket.gethostname()
    try:
        boot = Path("/proc/sys/kernel/random/boot_id").read_text().strip()
        ns = os.stat("/proc/self/ns/pid").st_ino
    except OSError:
        return host
    return f"{host}/{boot}/{ns}"


def _start_time(pid: int) -> str | None:
    """The start time of process ``pid`` (clock ticks since boot, from /proc); ``'?'``
    where it cannot be read but the process exists; None when there is no such process
    (or it is a zombie: dead, not yet reaped)."""
    try:
        stat = Path(f"/proc/{int(pid)}/stat").read_text()
    except FileNotFoundError:
        return None
    except OSError:
        try:
            os.kill(int(pid), 0)
        except ProcessLookupError:
            return None
        except OSError:
            pass
        return "?"
    fields = stat.rsplit(")", 1)[1].split()
    if fields[0] in ("Z", "X"):
        return None
    return fields[19]  # field 22 of proc(5); fields[0] is field 3


def _this_process() -> dict:
    pid = os.getpid()
    return {"space": _pid_space(), "pid": pid, "start": _start_time(pid)}


def _process_alive(ident: dict) -> bool | None:
    """Whether the process a worker registered still runs: None when this process cannot
    tell (another machine or PID namespace)."""
    if ident.get("space") != _pid_space():
        return None
    now = _start_time(ident["pid"])
    if now is None:
        return False
    start = ident.get("start")
    return now == "?" or start in (None, "?") or now == start


def retry_orphans(study) -> list[int]:
    """Fail and queue again the running trials of workers of this machine that have died.

    A trial's tag names its worker; each worker registered its process (id, start time,
    PID namespace) with the study when it started. A trial whose process no longer exists
    is failed without a reason (not counted) and a copy with its parameters is queued
    (:func:`cablekit.design.storage.retry_trial`). Workers of other machines are left to
    their heartbeat (RDB storages). Two processes sweeping at once retry a trial once: the
    storage refuses the second failure.

    Parameters
    ----------
    study : optuna.Study
        The study whose running trials are swept.

    Returns
    -------
    list of int
        The numbers of the trials failed and queued again.
    """
    optuna = _optuna()
    from optuna.trial import TrialState

    running = study.get_trials(deepcopy=False, states=(TrialState.RUNNING,))
    if not running:
        return []
    registry = study.user_attrs
    retried = []
    for t in running:
        tag = t.user_attrs.get("worker")
        ident = registry.get(PROCESS_ATTR + tag) if tag else None
        if ident is None or _process_alive(ident) is not False:
            continue
        try:
            study.tell(t.number, state=TrialState.FAIL)
        except (ValueError, optuna.exceptions.UpdateFinishedTrialError):
            continue  # finished meanwhile, or failed by another sweep
        retry_trial(study, t)
        retried.append(t.number)
        log.warning(
            "trial %d was left running by a stopped worker (%s); queued again", t.number, tag
        )
    return retried


class _Interrupts:
    """Ctrl-C while trials run, taken where it leaves no trial half-written.

    Python raises KeyboardInterrupt wherever the main thread is, also inside Optuna's storage
    writes, which then leave a trial running. While this guard is active (main thread,
    Python's default SIGINT handler), a SIGINT raises at once only inside an evaluation
    (computation alone); elsewhere it is noted and raised at the next safe point: the start
    of a trial's objective (Optuna then fails that trial) or after a trial is stored.
    """

    def __init__(self):
        self.pending = False
        self.evaluating = False
        self._previous = None

    def __enter__(self):
        if (
            threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGINT) is signal.default_int_handler
        ):
            self._previous = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None
        return False

    def _handler(self, signum, frame):
        if self.evaluating:
            self.evaluating = False
            raise KeyboardInterrupt
        self.pending = True

    def check(self):
        if self.pending:
            raise KeyboardInterrupt

    @contextlib.contextmanager
    def evaluation(self):
        self.check()
        self.evaluating = True
        try:
            yield
        finally:
            self.evaluating = False


def _objective(config: StudyConfig, tag: str, interrupts: _Interrupts, client):
    problem = config.problem
    space = problem.space
    penalise = config.sampler in ("cmaes", "random")
    constrained = not penalise
    # NSGA-II's uniform crossover without mutation repeats a parent now and then; the
    # continuous samplers practically never repeat a point, and the look-up costs a read.
    dedupe = config.sampler == "nsga2"

    def objective(trial):
        # The tag first, before any parameter is drawn: a trial that counts names its worker.
        trial.set_user_attr("worker", tag)
        interrupts.check()
        u = [trial.suggest_float(n, 0.0, 1.0) for n in space.names]
        same = _evaluated_before(trial) if dedupe else None
        if same is not None:
            # A sampler may propose a design again (NSGA-II's child equal to a parent, two
            # workers drawing the same child): reuse the stored result.
            res = same.user_attrs["result"]
            trial.set_user_attr("result", res)
            trial.set_user_attr("duplicate_of", same.number)
            if constrained:
                for name, c in zip(problem.constraint_names, res["constraint_values"], strict=True):
                    trial.set_constraint(name, c)
            return same.values[0] if len(same.values) == 1 else tuple(same.values)
        try:
            with interrupts.evaluation():
                ev = evaluate_design(problem, np.array(u), client=client)
        except (CablekitError, ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
            trial.set_user_attr("failure", f"{type(exc).__name__}: {exc}")
            raise _EvaluationFailed(str(exc)) from exc
        values = ev.value_tuple(problem.objectives)
        if not all(np.isfinite(values)):
            trial.set_user_attr("failure", f"non-finite objective values {values}")
            raise _EvaluationFailed("non-finite objective values")
        cons = [float(ev.constraints[c]) for c in problem.constraint_names]
        if constrained:
            # TPE and NSGA-II read the constraints from the trial (satisfied when <= 0).
            for name, c in zip(problem.constraint_names, cons, strict=True):
                trial.set_constraint(name, c)
        # One attribute write per trial: the storage commits each separately.
        trial.set_user_attr(
            "result",
            {
                "values": dict(zip(problem.objectives, values, strict=True)),
                "constraint_values": cons,
                "feasible": bool(ev.feasible),
                "metrics": _jsonable_evaluation(ev)["metrics"],
                "exit_points": np.round(ev.exit_points, 12).tolist(),
                "anchors": np.round(ev.anchors, 12).tolist(),
            },
        )
        if penalise and not ev.feasible:
            v = _penalty(cons, ev.metrics.get("task_min_margin", 0.0), problem)
            return v if len(values) == 1 else tuple(v for _ in values)
        return values[0] if len(values) == 1 else values

    return objective


def _evaluated_before(trial):
    """A complete trial of the same study with exactly these parameters, or None."""
    from optuna.trial import TrialState

    params = trial.params
    for t in trial.study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)):
        if t.params == params and "result" in t.user_attrs:
            return t
    return None


def _penalty(cons, task_margin: float, problem: DesignProblem) -> float:
    """The value an unconstrained sampler sees for an infeasible design (< 0).

    The summed constraint violations, plus how far the worst task point is from the WFW
    (its negative capacity margin over the largest tension limit), so that the value still
    improves while the task region is wholly outside.
    """
    scale = float(np.max(problem.robot.tension_limits[:, 1]))
    return -float(sum(max(c, 0.0) for c in cons)) - max(0.0, -float(task_margin)) / scale


def run_worker(
    config: StudyConfig,
    worker: int = 0,
    *,
    threads: int | None = None,
    on_trial=None,
    client=None,
) -> int:
    """Run trials of a study until it holds ``config.trials`` counted trials.

    Parameters
    ----------
    config : StudyConfig
    worker : int
        Index of this worker (its sampler's seed and its tag).
    threads : int, optional
        Numba threads for this process (K workers on one machine share its cores).
    on_trial : callable, optional
        Called after each trial (progress display).
    client : dask.distributed.Client, optional
        For ``config.problem.scheduler``; default one opened for this call and closed after.

    Returns
    -------
    int
        The number of trials this worker ran.

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C, with no trial of this worker left running.
    """
    optuna = _optuna()
    if threads is not None:
        try:
            import numba

            numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
        except Exception:  # noqa: BLE001 - threads are a speed hint only
            pass
    tag = worker_tag(worker)
    study = optuna.load_study(
        study_name=config.study, storage=config.open(), sampler=_sampler(config, worker)
    )
    study.set_user_attr(PROCESS_ATTR + tag, _this_process())
    with contextlib.ExitStack() as stack:
        if client is None and config.problem.scheduler is not None:
            client = stack.enter_context(DaskClient(config.problem.scheduler)).client
        interrupts = stack.enter_context(_Interrupts())
        objective = _objective(config, tag, interrupts, client)

        def after_trial(study, trial):
            if on_trial is not None:
                on_trial()
            # After every trial, whatever its number: trials finish out of order (a trial
            # of this worker may end after higher-numbered ones of another, or be a queued
            # retry with an old number), and one that ends when the study is already full
            # must not start another. The bound in the module docstring needs this read.
            if interrupts.pending or _count(study) >= config.trials:
                study.stop()

        # Trials left by dead workers: of this machine at once; of others (RDB storages)
        # once their heartbeat is stale (Optuna then queues them through retry_trial).
        retry_orphans(study)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            optuna.storages.fail_stale_trials(study)
        try:
            while _count(study) < config.trials:
                interrupts.check()
                study.optimize(
                    objective,
                    n_trials=max(1, config.trials - _count(study)),
                    catch=(_EvaluationFailed,),
                    callbacks=[after_trial],
                    gc_after_trial=False,
                    show_progress_bar=False,
                )
            interrupts.check()
        except BaseException as exc:
            # Without the guard (another thread, a handler of the caller's), Ctrl-C may land
            # inside Optuna's own storage write, which then fails with another error (raised
            # while handling the KeyboardInterrupt) and leaves the trial running. Fail this
            # worker's running trials (not counted: the next run tries them again).
            if not (
                isinstance(exc, KeyboardInterrupt) or isinstance(exc.__context__, KeyboardInterrupt)
            ):
                raise
            _fail_running(study, tag)
            raise KeyboardInterrupt from None
    return sum(1 for t in study.get_trials(deepcopy=False) if t.user_attrs.get("worker") == tag)


def _fail_running(study, tag: str) -> None:
    """Fail the running trials of worker ``tag`` (an interruption): not counted."""
    optuna = _optuna()
    from optuna.trial import TrialState

    try:
        for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
            if t.user_attrs.get("worker") == tag:
                with contextlib.suppress(ValueError, optuna.exceptions.UpdateFinishedTrialError):
                    study.tell(t.number, state=TrialState.FAIL)
    except Exception:  # noqa: BLE001 - a storage that stopped answering: retried on resume
        log.debug("could not fail the running trials of %s", tag, exc_info=True)
