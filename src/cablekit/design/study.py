"""Persistent, parallel design studies on Optuna.

A study lives in an Optuna storage: by default the SQLite file ``OUT/study.db``, so an
interrupted run continues where it stopped when the same command runs again, and no
finished trial is lost. Several worker processes on one machine share that file
(``workers=K``); workers on several machines share one database URL (PostgreSQL, MySQL):
run the same command, with the same ``storage`` and ``study``, on each machine.

``trials=N`` is the size of the study: a run stops once the study holds N trials that have
finished (complete, or failed in their evaluation) or are running. A trial interrupted by
Ctrl-C, or left running by a killed worker (noticed from its missing heartbeat after the
grace period), is not counted and is tried again. With K workers up to K - 1 trials more
may be started in the instant the N-th starts.

Samplers: ``cmaes`` (default for one objective; starts from the base design), ``tpe``
(multivariate; default for several objectives), ``nsga2``, ``random``. TPE and NSGA-II take the
constraints as constraints; CMA-ES and random search see an infeasible design as the value
``-violation`` (below every feasible design: every objective of a feasible design is >= 0
except a margin, which is >= 0 whenever its task box is feasible).
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import CablekitError, InputError, require
from .objectives import DesignProblem, evaluate_design

__all__ = [
    "SAMPLERS",
    "StudyConfig",
    "open_storage",
    "run_study",
    "study_fingerprint",
]

SAMPLERS = ("cmaes", "tpe", "nsga2", "random")
ATTR = "cablekit"  # study user attribute holding the settings
HEARTBEAT_INTERVAL = 10  # s
GRACE_PERIOD = 60  # s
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
        Optuna storage URL.
    study : str
        Study name.
    trials : int
        Target size of the study (see the module docstring).
    sampler : str
    seed : int
        Worker w seeds its sampler with ``seed + 7919 w``.
    heartbeat_interval, grace_period : int
        Seconds (RDB storages).
    """

    problem: DesignProblem
    storage: str
    study: str
    trials: int
    sampler: str
    seed: int
    heartbeat_interval: int = HEARTBEAT_INTERVAL
    grace_period: int = GRACE_PERIOD


def _optuna():
    optuna = require("optuna", feature="design optimisation", extra="design")
    # Optuna logs every failed or interrupted trial with its traceback; the study records
    # the reason with the trial, and the command line shows no tracebacks.
    optuna.logging.set_verbosity(optuna.logging.ERROR)
    return optuna


def open_storage(url: str, *, heartbeat_interval=HEARTBEAT_INTERVAL, grace_period=GRACE_PERIOD):
    """Open an Optuna storage URL, failing early with a clear message.

    SQLite files get a long lock timeout (several worker processes write to one file); a
    missing parent folder of an SQLite file is an error, not created silently elsewhere.

    Raises
    ------
    InputError
        The URL cannot be opened (bad form, missing driver, unreachable server, unwritable
        file); the message names ``storage`` and the URL without its password.
    """
    optuna = _optuna()
    shown = _redact(url)
    if not isinstance(url, str) or "://" not in url:
        raise InputError(
            f"storage: expected a database URL such as sqlite:///study.db or "
            f"postgresql://user@host/db, got {shown!r}"
        )
    engine_kwargs = {}
    if url.startswith("sqlite:"):
        path = _sqlite_path(url)
        if path in ("", ":memory:"):
            # Each connection (and each worker process) would get its own empty database,
            # and nothing would be left for a resumed run or the report.
            raise InputError(
                f"storage: {shown} is an in-memory SQLite database, which keeps no trials; "
                "give a file, e.g. sqlite:///study.db"
            )
        parent = Path(path).parent
        if not parent.is_dir():
            raise InputError(f"storage: folder {str(parent)!r} of {shown} does not exist")
        engine_kwargs = {"connect_args": {"timeout": 120}}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            storage = optuna.storages.RDBStorage(
                url,
                engine_kwargs=engine_kwargs,
                heartbeat_interval=heartbeat_interval,
                grace_period=grace_period,
                heartbeat_stale_trial_callback=(
                    optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=3)
                ),
            )
        if url.startswith("sqlite:"):
            _sqlite_pragmas(storage.engine)
        return storage
    except ImportError as exc:
        raise InputError(
            f"storage: cannot open {shown}: its database driver is not installed ({exc})"
        ) from None
    except Exception as exc:  # SQLAlchemy's errors: bad URL, refused connection, ...
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"storage: cannot open {shown}: {msg}") from None


def _sqlite_path(url: str) -> str:
    """The file of an SQLite URL (``sqlite:///rel.db``, ``sqlite:////abs.db``), without its
    query; ``''`` for ``sqlite://``."""
    rest = url.split("://", 1)[1] if "://" in url else ""
    return rest[1:].partition("?")[0] if rest.startswith("/") else rest.partition("?")[0]


def absolute_storage(url: str) -> str:
    """An SQLite URL with its file made absolute (other URLs unchanged).

    The URL is stored with the study folder: a relative file would be looked for in the
    folder the report (or the next run) is started from.
    """
    if not isinstance(url, str) or not url.startswith("sqlite:") or "://" not in url:
        return url
    path = _sqlite_path(url)
    if path in ("", ":memory:") or Path(path).is_absolute():
        return url
    query = url.partition("?")[2]
    return f"sqlite:///{Path(path).resolve()}" + (f"?{query}" if query else "")


def load_stored_study(url: str, name: str):
    """An existing study, for reading (reports, results); a clear error when it is not there.

    A missing SQLite file is an error, not an empty database created in its place.
    """
    optuna = _optuna()
    if isinstance(url, str) and url.startswith("sqlite:"):
        path = _sqlite_path(url)
        if path not in ("", ":memory:") and not Path(path).is_file():
            raise InputError(f"storage: the study database {path!r} does not exist")
    storage = open_storage(url)
    try:
        return optuna.load_study(study_name=name, storage=storage)
    except KeyError:
        raise InputError(f"study: no study {name!r} in {_redact(url)}") from None


def _sqlite_pragmas(engine) -> None:
    """Serialised transactions, write-ahead logging and no fsync per commit for SQLite.

    - Python's sqlite3 module starts a transaction only at the first write, so Optuna's
      "read the trial, check it is WAITING, mark it RUNNING" runs its read outside the
      transaction: two workers may both take the same queued trial (the base design, a
      retry) and evaluate it twice, and the second then fails to report it. Every
      transaction here starts with ``BEGIN IMMEDIATE`` instead (the write lock first), so
      such a check and its update are atomic between processes.
    - Optuna commits once per suggested parameter; with SQLite's default rollback journal
      each commit waits for the disk (6 ms here, 70 ms a trial). In WAL mode with
      ``synchronous=NORMAL`` a commit is durable against a crash of the process (a finished
      trial is never lost when a worker dies).
    """
    from sqlalchemy import event

    def on_connect(dbapi_connection, _record):
        # The driver's own transaction handling off: SQLAlchemy's "begin" event below
        # issues the BEGIN.
        dbapi_connection.isolation_level = None
        cur = dbapi_connection.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute("PRAGMA synchronous=NORMAL")
        cur.close()

    def on_begin(conn):
        conn.exec_driver_sql("BEGIN IMMEDIATE")

    event.listen(engine, "connect", on_connect)
    event.listen(engine, "begin", on_begin)
    engine.dispose()  # connections made before the listeners get them when reopened


def _redact(url) -> str:
    """The URL with its password hidden (``user:***@host``, ``?password=***``)."""
    s = str(url)
    if "://" in s:
        scheme, rest = s.split("://", 1)
        head, sep, query = rest.partition("?")
        if "@" in head:
            cred, host = head.rsplit("@", 1)
            if ":" in cred:
                head = f"{cred.split(':', 1)[0]}:***@{host}"
        query = re.sub(r"(?i)\b(password|passwd|pwd)=[^&]*", r"\1=***", query)
        s = f"{scheme}://{head}{sep}{query}"
    return s


def study_fingerprint(problem: DesignProblem, base_yaml: str) -> str:
    """A hash of the base robot and the problem: a resumed study must have the same."""
    blob = json.dumps({"base": base_yaml, "problem": problem.settings()}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _directions(problem: DesignProblem):
    return ["maximize"] * len(problem.objectives)


def create_or_load(config: StudyConfig, *, base_yaml: str, base_source: str):
    """Create the study, or load it and check it was made with the same settings."""
    optuna = _optuna()
    storage = open_storage(
        config.storage,
        heartbeat_interval=config.heartbeat_interval,
        grace_period=config.grace_period,
    )
    fp = study_fingerprint(config.problem, base_yaml)
    names = optuna.study.get_all_study_names(storage)
    if config.study in names:
        study = optuna.load_study(study_name=config.study, storage=storage)
        meta = study.user_attrs.get(ATTR)
        if meta is None:
            raise InputError(
                f"study: {config.study!r} in {_redact(config.storage)} is not a cablekit design "
                "study; choose another --study name"
            )
        if meta.get("fingerprint") != fp:
            raise InputError(
                f"study: {config.study!r} in {_redact(config.storage)} was made with other "
                f"settings ({_differences(meta, config.problem.settings(), base_yaml)}); "
                "resume it with the same options, or choose another --study or --out"
            )
        return study, False
    study = optuna.create_study(
        study_name=config.study,
        storage=storage,
        directions=_directions(config.problem),
        load_if_exists=True,
    )
    if ATTR not in study.user_attrs:
        space = config.problem.space
        x0 = space.encode()
        # The base robot as given is scored once and stored with the study: the numbers a
        # design is compared with. When the base lies in the space it is also trial 0 (then
        # the study knows what it improves on); when it does not (a space that excludes
        # it), trial 0 is the nearest design of the space, marked ``start``.
        from . import objectives  # not a trial: scored apart from the trials' evaluation

        base_ev = objectives.evaluate_design(config.problem, robot=space.robot)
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
                "base_evaluation": {
                    "values": {k: float(v) for k, v in base_ev.values.items()},
                    "constraints": {k: float(v) for k, v in base_ev.constraints.items()},
                    "feasible": bool(base_ev.feasible),
                    "metrics": {
                        k: (v if isinstance(v, bool | int) else float(v))
                        for k, v in base_ev.metrics.items()
                    },
                },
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
    return study, True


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


def counted(trial) -> bool:
    """Whether a trial counts towards the study's size (see the module docstring).

    Queued (``WAITING``) trials do not count: a start population larger than a small study
    waits for a later, larger run, and a queued retry replaces a stale trial that is no
    longer counted.
    """
    s = trial.state.name
    if s in ("COMPLETE", "RUNNING", "PRUNED"):
        return True
    return s == "FAIL" and "failure" in trial.user_attrs


def _count(study) -> int:
    return sum(counted(t) for t in study.get_trials(deepcopy=False))


def worker_tag(worker: int) -> str:
    """``HOST:PID:W``, stored with each trial (which process of which machine ran it)."""
    import socket

    return f"{socket.gethostname()}:{os.getpid()}:{worker}"


def _objective(config: StudyConfig, tag: str):
    problem = config.problem
    space = problem.space
    penalise = config.sampler in ("cmaes", "random")
    constrained = not penalise
    # NSGA-II's uniform crossover without mutation repeats a parent now and then; the
    # continuous samplers practically never repeat a point, and the look-up costs a read.
    dedupe = config.sampler == "nsga2"

    def objective(trial):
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
            ev = evaluate_design(problem, np.array(u))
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
                "metrics": {
                    k: (v if isinstance(v, bool | int) else float(v)) for k, v in ev.metrics.items()
                },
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
    config: StudyConfig, worker: int = 0, *, threads: int | None = None, on_trial=None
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

    Returns
    -------
    int
        The number of trials this worker ran.
    """
    optuna = _optuna()
    if threads is not None:
        try:
            import numba

            numba.set_num_threads(max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS)))
        except Exception:  # noqa: BLE001 - threads are a speed hint only
            pass
    storage = open_storage(
        config.storage,
        heartbeat_interval=config.heartbeat_interval,
        grace_period=config.grace_period,
    )
    tag = worker_tag(worker)
    sampler = _sampler(config, worker)
    before = sampler.before_trial

    def before_trial(study, trial):
        # Tag the trial as soon as it exists (before its parameters are drawn), so that an
        # interruption at any point finds the trials this worker left running.
        study._storage.set_trial_user_attr(trial._trial_id, "worker", tag)
        before(study, trial)

    sampler.before_trial = before_trial
    study = optuna.load_study(study_name=config.study, storage=storage, sampler=sampler)
    objective = _objective(config, tag)

    def after_trial(study, trial):
        if on_trial is not None:
            on_trial()
        # Trial numbers run 0, 1, ... over the study, so the study cannot be full before
        # number N - 1: the exact count (a read of every trial) is only needed from there.
        if trial.number + 1 >= config.trials and _count(study) >= config.trials:
            study.stop()

    # Trials left running by a killed worker (no heartbeat for the grace period) fail here
    # and are queued again by the retry callback.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        optuna.storages.fail_stale_trials(study)
    try:
        while _count(study) < config.trials:
            study.optimize(
                objective,
                n_trials=max(1, config.trials - _count(study)),
                catch=(_EvaluationFailed,),
                callbacks=[after_trial],
                gc_after_trial=False,
                show_progress_bar=False,
            )
    except BaseException as exc:
        # Ctrl-C may land inside Optuna's own storage write, which then fails with another
        # error (raised while handling the KeyboardInterrupt) and leaves the trial RUNNING,
        # counted until its heartbeat goes stale. Fail this worker's running trials now (not
        # counted, so the next run tries them again at once) and report an interruption.
        interrupted = isinstance(exc, KeyboardInterrupt) or isinstance(
            exc.__context__, KeyboardInterrupt
        )
        if not interrupted:
            raise
        _fail_running(study, tag)
        raise KeyboardInterrupt from None
    return sum(1 for t in study.get_trials(deepcopy=False) if t.user_attrs.get("worker") == tag)


def _fail_running(study, tag: str) -> None:
    """Mark the RUNNING trials that worker ``tag`` started as FAIL (an interruption)."""
    from optuna.trial import TrialState

    try:
        for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
            if t.user_attrs.get("worker") == tag:
                try:
                    study._storage.set_trial_state_values(t._trial_id, TrialState.FAIL)
                except Exception:  # noqa: BLE001 - finished in the meantime
                    pass
    except Exception:  # noqa: BLE001 - the heartbeat fails it later anyway
        pass


def run_study(config: StudyConfig, *, workers: int = 1, progress: bool = False) -> None:
    """Run a study with ``workers`` processes (1: in this process).

    A worker that dies (killed, out of memory) does not stop the others: its running trial
    is failed and tried again once its heartbeat is stale (see the module docstring), and a
    warning names it at the end. An error in a worker (a storage that stops answering) is
    raised here once every worker has stopped.
    """
    if workers < 1:
        raise InputError(f"workers: expected >= 1, got {workers}")
    if workers == 1:
        with _Progress(progress, config) as bar:
            run_worker(config, 0, on_trial=bar.update)
        return
    import multiprocessing as mp

    threads = max(1, (os.cpu_count() or 1) // workers)
    ctx = mp.get_context("spawn")  # no fork of Numba threads or SQLite connections
    queue = ctx.Queue()
    procs = [
        ctx.Process(target=_worker_main, args=(config, w, threads, queue)) for w in range(workers)
    ]
    for proc in procs:
        proc.start()
    reports: dict[int, tuple] = {}
    try:
        with _Progress(progress, config) as bar:
            while any(proc.is_alive() for proc in procs):
                bar.update()
                _drain(queue, reports)
                time.sleep(0.5)
            bar.update()
    except KeyboardInterrupt:
        _interrupt_workers(procs)
        raise
    for proc in procs:
        proc.join()
    _drain(queue, reports, wait=1.0, expect=len(procs))
    errors = [r[1] for r in reports.values() if r[0] == "error"]
    if errors:
        raise errors[0]
    died = [
        (w, proc.exitcode)
        for w, proc in enumerate(procs)
        if w not in reports and proc.exitcode not in (0, None)
    ]
    for w, code in died:
        print(
            f"warning: design worker {w} stopped abruptly (exit code {code}); its running trial "
            "is tried again once its heartbeat is stale (next run after the grace period)",
            file=sys.stderr,
        )


def _worker_main(config: StudyConfig, worker: int, threads: int, queue) -> None:
    """A worker process: run trials, then report how it ended on ``queue``."""
    try:
        n = run_worker(config, worker, threads=threads)
        queue.put((worker, "done", n))
    except KeyboardInterrupt:
        queue.put((worker, "interrupted", None))
    except CablekitError as exc:
        queue.put((worker, "error", exc))
    except Exception as exc:  # noqa: BLE001 - reported to the parent as one line
        err = CablekitError(f"design worker {worker} stopped: {type(exc).__name__}: {exc}")
        queue.put((worker, "error", err))


def _drain(queue, reports: dict, wait: float = 0.0, expect: int = 0) -> None:
    import queue as q

    deadline = time.monotonic() + wait
    while True:
        try:
            worker, kind, value = queue.get(timeout=max(deadline - time.monotonic(), 0.01))
        except q.Empty:
            if len(reports) >= expect or time.monotonic() >= deadline:
                return
            continue
        reports[worker] = (kind, value)


def _interrupt_workers(procs, wait: float = 2.0) -> None:
    """Pass an interruption on to the worker processes and wait for them to stop.

    Ctrl-C in a terminal reaches every process of the group; a SIGINT sent to this process
    alone (``kill -INT``, an IDE's stop button) does not, and the workers would go on with
    the whole study. Workers still running after ``wait`` seconds get a SIGINT of their own
    (they fail their running trial and stop), then a SIGTERM.
    """
    import signal

    for sig in (signal.SIGINT, signal.SIGTERM):
        for proc in procs:
            proc.join(timeout=max(wait / len(procs), 0.05))
        alive = [proc for proc in procs if proc.is_alive()]
        if not alive:
            return
        for proc in alive:
            try:
                os.kill(proc.pid, sig)
            except OSError:  # exited in the meantime
                pass
    for proc in procs:
        proc.join(timeout=wait)


class _Progress:
    """A Rich progress bar on stderr fed from the storage's trial count."""

    def __init__(self, show: bool, config: StudyConfig):
        self.show = show
        self.config = config
        self.progress = None
        self.study = None

    def __enter__(self):
        if not self.show:
            return self
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

        optuna = _optuna()
        self.study = optuna.load_study(
            study_name=self.config.study, storage=open_storage(self.config.storage)
        )
        self.progress = Progress(
            TextColumn("design trials"),
            BarColumn(),
            MofNCompleteColumn(),
            console=Console(stderr=True),
            transient=True,
        )
        self.task = self.progress.add_task("trials", total=self.config.trials)
        self.progress.__enter__()
        self.update()
        return self

    def update(self):
        if self.progress is None:
            return
        done = sum(
            1
            for t in self.study.get_trials(deepcopy=False)
            if t.state.name in ("COMPLETE", "FAIL", "PRUNED")
        )
        self.progress.update(self.task, completed=min(done, self.config.trials))

    def __exit__(self, *exc):
        if self.progress is not None:
            self.progress.__exit__(*exc)
        return False
