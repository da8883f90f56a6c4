"""Several worker processes of one design study on this machine.

:func:`run_study` starts ``workers`` processes (spawned: no fork of Numba threads or
database connections), each running :func:`cablekit.design.study.run_worker` on the same
storage, and watches them:

- a worker that dies (killed, out of memory) does not stop the others: as soon as its
  process has ended, its running trial is failed and queued again with its parameters
  (:func:`cablekit.design.study.retry_orphans`), a warning names it, and when the other
  workers had already finished, this process runs the queued trial itself;
- Ctrl-C, or a SIGINT sent to this process alone, stops every worker at its next safe point
  (:func:`_interrupt_workers`), leaving no trial running;
- the workers' log records (``cablekit`` loggers) and Optuna's verbosity follow this
  process's; an error in a worker (a storage that stops answering) is raised here once
  every worker has stopped.
"""

from __future__ import annotations

import logging
import logging.handlers
import os
import queue as queue_module
import signal

from ..errors import CablekitError, InputError
from ..progress import ProgressBar
from .study import StudyConfig, _count, _optuna, retry_orphans, run_worker

__all__ = ["run_study"]

log = logging.getLogger("cablekit.design")


def run_study(config: StudyConfig, *, workers: int = 1, progress: bool = False, client=None):
    """Run a study with ``workers`` processes (1: in this process).

    Parameters
    ----------
    config : StudyConfig
    workers : int
    progress : bool
        A progress bar on stderr.
    client : dask.distributed.Client, optional
        Used by the trials run in this process (each worker process opens its own).
    """
    if workers < 1:
        raise InputError(f"workers: expected >= 1, got {workers}")
    if workers == 1:
        with _Progress(progress, config) as bar:
            run_worker(config, 0, on_trial=bar.update, client=client)
        return
    import multiprocessing as mp
    from multiprocessing.connection import wait

    threads = max(1, (os.cpu_count() or 1) // workers)
    ctx = mp.get_context("spawn")
    reports = ctx.Queue()
    setup = _LogSetup.of_this_process()
    procs = [
        ctx.Process(target=_worker_main, args=(config, w, threads, reports, setup))
        for w in range(workers)
    ]
    for proc in procs:
        proc.start()
    study = _optuna().load_study(study_name=config.study, storage=config.open())
    ended: dict[int, tuple] = {}
    died = []
    try:
        with _Progress(progress, config) as bar:
            running = dict(enumerate(procs))
            while running:
                # Woken by a process that ends; the timeout only refreshes the progress bar.
                wait([p.sentinel for p in running.values()], timeout=0.5)
                _drain(reports, ended)
                for w, proc in list(running.items()):
                    if proc.is_alive():
                        continue
                    proc.join()
                    del running[w]
                    _drain(reports, ended)
                    if w not in ended and proc.exitcode != 0:
                        died.append(w)
                        log.warning(
                            "design worker %d stopped abruptly (exit code %s); its running "
                            "trial is queued again",
                            w,
                            proc.exitcode,
                        )
                        retry_orphans(study)
                bar.update()
    except KeyboardInterrupt:
        _interrupt_workers(procs)
        raise
    _drain(reports, ended)
    errors = [value for kind, value in ended.values() if kind == "error"]
    if errors:
        raise errors[0]
    finished = [w for w, (kind, _) in ended.items() if kind == "done"]
    if died and finished and _count(study) < config.trials:
        # The others finished before the dead worker's trial was queued again: run it here.
        with _Progress(progress, config) as bar:
            run_worker(config, workers, on_trial=bar.update, client=client)


class _LogSetup:
    """What a worker process takes over from this one: Optuna's verbosity and the level of
    the ``cablekit`` loggers (its records come back here through the report queue)."""

    def __init__(self, optuna_verbosity: int, level: int):
        self.optuna_verbosity = optuna_verbosity
        self.level = level

    @classmethod
    def of_this_process(cls):
        return cls(
            _optuna().logging.get_verbosity(), logging.getLogger("cablekit").getEffectiveLevel()
        )

    def apply(self, reports) -> None:
        # A spawned process starts with Optuna's defaults (every trial logged at INFO): it
        # takes the verbosity the application chose for the process that started it.
        _optuna().logging.set_verbosity(self.optuna_verbosity)
        root = logging.getLogger("cablekit")
        root.setLevel(self.level)
        root.addHandler(logging.handlers.QueueHandler(reports))
        root.propagate = False


def _worker_main(config: StudyConfig, worker: int, threads: int, reports, setup) -> None:
    """A worker process: run trials, then report how it ended on ``reports``."""
    setup.apply(reports)
    try:
        n = run_worker(config, worker, threads=threads)
        reports.put((worker, "done", n))
    except KeyboardInterrupt:
        reports.put((worker, "interrupted", None))
    except CablekitError as exc:
        reports.put((worker, "error", exc))
    except Exception as exc:  # noqa: BLE001 - reported to the parent as one line
        err = CablekitError(f"design worker {worker} stopped: {type(exc).__name__}: {exc}")
        reports.put((worker, "error", err))


def _drain(reports, ended: dict) -> None:
    """Take every waiting message: workers' log records and their final reports."""
    while True:
        try:
            item = reports.get_nowait()
        except queue_module.Empty:
            return
        if isinstance(item, logging.LogRecord):
            logging.getLogger(item.name).handle(item)
        else:
            worker, kind, value = item
            ended[worker] = (kind, value)


def _interrupt_workers(procs, wait: float = 2.0) -> None:
    """Pass an interruption on to the worker processes and wait for them to stop.

    Ctrl-C in a terminal reaches every process of the group; a SIGINT sent to this process
    alone (``kill -INT``, an IDE's stop button) does not, and the workers would go on with
    the whole study. Workers still running after ``wait`` seconds get a SIGINT of their own
    (each stops at its next safe point: within one evaluation), then a SIGTERM.
    """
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
    """The progress bar (:class:`cablekit.progress.ProgressBar`) fed from the storage's
    count of finished trials: every worker's trials, wherever they run."""

    def __init__(self, show: bool, config: StudyConfig):

        self.config = config
        self.bar = ProgressBar("design trials", config.trials, unit="trials", enabled=show)
        self.study = None
        if self.bar.enabled:
            self.study = _optuna().load_study(study_name=config.study, storage=config.open())

    def __enter__(self):
        self.bar.__enter__()
        self.update()
        return self

    def update(self):
        if self.study is None:
            return
        done = sum(
            1
            for t in self.study.get_trials(deepcopy=False)
            if t.state.name in ("COMPLETE", "FAIL", "PRUNED")
        )
        self.bar.update(completed=min(done, self.config.trials))

    def __exit__(self, *exc):
        return self.bar.__exit__(*exc)
