"""Timings of design optimisation: one design evaluation, and whole studies.

Target: one design evaluation (the WFW of a CDSMG on the default 0.1 m grid) in under
50 ms, so that 1,000 trials take under a minute per core.

Run:  python benchmarks/bench_design.py [--repeat N] [--trials N]
      python benchmarks/bench_design.py --storages [--postgres URL] [--before SRC] [--rounds R]

Evaluation rows are the best of N runs (after a warm-up that loads the compiled kernels) of
`evaluate_design` on random points of the default design space. Study rows run a fresh
study of `--trials` trials in the default storage and report the wall time per trial, which
includes Optuna's sampler and the storage's writes.

`--storages` compares the storages instead: the same CMA-ES study (cdsmg-b, volume, 0.1 m
grid) on a journal file, on SQLite and (with `--postgres URL`, an empty database) on
PostgreSQL, with one and two workers, in `--rounds` interleaved rounds (best round shown).
`--before SRC` adds the same study run by another checkout's `src` (its default storage) in
a subprocess of this script. Each row gives the time per trial from the first trial's start
to the last trial's end (process start-up excluded) and whether the run left a trial lost,
repeated or running.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

import cablekit as ck
from _timing import best  # the scripts' folder is on sys.path when they run
from cablekit.design import default_space, evaluate_design, make_problem, optimize_design

TASK = [-0.3, 0.3, -0.3, 0.3, 1.0, 1.4]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--trials", type=int, default=300)
    ap.add_argument("--storages", action="store_true", help="compare the storages only")
    ap.add_argument("--postgres", help="an empty PostgreSQL database URL for --storages")
    ap.add_argument("--before", help="another checkout's src folder for --storages")
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args()
    import optuna

    optuna.logging.set_verbosity(optuna.logging.ERROR)
    if args.storages:
        storages(args)
        return
    rows = []
    rng = np.random.default_rng(0)
    cases = [
        ("cdsmg-b", ("volume",), None),
        ("cdsmg-a", ("volume",), None),
        ("cdsmg-c", ("volume",), None),
        ("cdsmg-b", ("volume", "margin", "lock"), TASK),
        ("examples/robots/spatial-8.yaml", ("volume",), None),
    ]
    for name, objectives, task in cases:
        robot = ck.load_robot(name)
        space = default_space(robot)
        problem = make_problem(space, objectives, task_box=task, task_step=0.2)
        us = rng.random((args.repeat + 1, space.dimension))
        it = iter(range(10**9))

        def run(problem=problem, us=us, it=it):
            evaluate_design(problem, us[next(it) % len(us)])

        b, med, cpu = best(run, args.repeat)
        label = f"evaluate {robot.name}: {'+'.join(objectives)}"
        label += f", task box {len(problem.task_points)} pts" if task else ", home"
        label += f" ({problem.grid.size} grid pts)"
        rows.append((label, b * 1e3, med * 1e3, cpu * 1e3, "< 50" if name == "cdsmg-b" else ""))

    study_rows = []
    for sampler, objectives, workers in (
        ("cmaes", ("volume",), 1),
        ("cmaes", ("volume",), 2),
        ("nsga2", ("volume", "lock"), 1),
        ("tpe", ("volume",), 1),
    ):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            c0 = time.process_time()
            r = optimize_design(
                "cdsmg-b",
                out=Path(tmp) / "study",
                objectives=objectives,
                trials=args.trials,
                workers=workers,
                sampler=sampler,
                seed=0,
            )
            wall = time.perf_counter() - t0
            cpu = time.process_time() - c0
            n = r.counts["complete"] + r.counts["failed"]
            best_v = r.best_value if not isinstance(r.best_value, list) else r.best_value[0]
            study_rows.append(
                (
                    f"study cdsmg-b {sampler} {'+'.join(objectives)}, {workers} worker(s)",
                    n,
                    wall,
                    wall / n * 1e3,
                    cpu,
                    r.base_values.get("volume"),
                    best_v,
                )
            )

    print(
        f"cablekit design benchmark: {os.cpu_count()} CPUs, numba threads "
        f"{numba.get_num_threads()}, load average {os.getloadavg()[0]:.1f}"
    )
    print()
    w = max(len(r[0]) for r in rows)
    print(f"{'evaluation':<{w}}  {'best ms':>8}  {'median ms':>9}  {'CPU ms':>7}  target ms")
    for label, b, med, cpu, target in rows:
        print(f"{label:<{w}}  {b:8.1f}  {med:9.1f}  {cpu:7.1f}  {target}")
    print()
    w = max(len(r[0]) for r in study_rows)
    print(
        f"{'study':<{w}}  {'trials':>6}  {'wall s':>7}  {'ms/trial':>8}  {'main CPU s':>10}  "
        f"{'base vol':>8}  {'best':>8}"
    )
    for label, n, wall, per, cpu, base, bestv in study_rows:
        print(
            f"{label:<{w}}  {n:6d}  {wall:7.1f}  {per:8.1f}  {cpu:10.1f}  {base:8.3f}  {bestv:8.3f}"
        )
    print()
    print(
        "1,000 trials at the measured single-worker rate: "
        f"{study_rows[0][3]:.0f} s (target < 60 s per core)"
    )


STUDY = dict(objectives=("volume",), sampler="cmaes", seed=0)


def _span_per_trial(trials) -> float:
    """Seconds per trial from the first trial's start to the last one's end."""
    starts = [t.datetime_start for t in trials if t.datetime_start is not None]
    ends = [t.datetime_complete for t in trials if t.datetime_complete is not None]
    return (max(ends) - min(starts)).total_seconds() / len(trials)


def _anomalies(trials, n: int) -> str:
    """What a run got wrong: trials lost (a gap), repeated, left running or failed."""
    numbers = [t.number for t in trials]
    designs = [tuple(sorted(t.params.items())) for t in trials if t.state.name == "COMPLETE"]
    bad = []
    if numbers != list(range(len(trials))):
        bad.append("numbers")
    if len(designs) != len(set(designs)):
        bad.append("repeated")
    if any(t.state.name != "COMPLETE" for t in trials):
        bad.append("not complete")
    if not n <= len(designs) <= n + 1:
        bad.append(f"{len(designs)} trials")
    return ", ".join(bad) or "none"


def _run_here(url: str, tmp: Path, trials: int, workers: int):
    from cablekit.design.storage import open_storage

    r = optimize_design(
        "cdsmg-b", out=tmp / "study", trials=trials, workers=workers, storage=url, **STUDY
    )
    return optuna_trials(r.study, open_storage(r.storage))


def optuna_trials(name, storage):
    import optuna

    return optuna.load_study(study_name=name, storage=storage).get_trials()


BEFORE = """
import json, sys, tempfile
from pathlib import Path
import optuna
optuna.logging.set_verbosity(optuna.logging.ERROR)
from cablekit.design import optimize_design
trials, workers = int(sys.argv[1]), int(sys.argv[2])
with tempfile.TemporaryDirectory() as tmp:
    r = optimize_design("cdsmg-b", out=Path(tmp) / "study", trials=trials, workers=workers,
                        objectives=("volume",), sampler="cmaes", seed=0)
    ts = optuna.load_study(study_name=r.study, storage=r.storage).get_trials()
    rows = [(t.number, t.state.name, sorted(t.params.items()),
             t.datetime_start.timestamp() if t.datetime_start else None,
             t.datetime_complete.timestamp() if t.datetime_complete else None) for t in ts]
    print(json.dumps({"storage": r.storage.split(":")[0], "trials": rows}))
"""


class _Frozen:
    """Enough of a FrozenTrial for the checks above, from the earlier checkout's output."""

    def __init__(self, number, state, params, start, end):
        import datetime as dt

        self.number, self.params = number, dict(params)
        self.state = type("S", (), {"name": state})()
        self.datetime_start = None if start is None else dt.datetime.fromtimestamp(start)
        self.datetime_complete = None if end is None else dt.datetime.fromtimestamp(end)


def _run_before(src: str, trials: int, workers: int):
    env = {**os.environ, "PYTHONPATH": src}
    out = subprocess.run(
        [sys.executable, "-c", BEFORE, str(trials), str(workers)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return [_Frozen(*row) for row in json.loads(out.strip().splitlines()[-1])["trials"]]


def storages(args) -> None:
    """The storage table (see the module docstring)."""
    kinds = [("journal file", "journal"), ("SQLite", "sqlite")]
    if args.postgres:
        kinds.append(("PostgreSQL", "postgres"))
    if args.before:
        kinds.append(("SQLite, before (earlier checkout)", "before"))
    best_of: dict = {}
    loads = []
    for _round in range(args.rounds):
        for label, kind in kinds:
            for workers in (1, 2):
                with tempfile.TemporaryDirectory() as tmp:
                    tmp = Path(tmp)
                    if kind == "before":
                        trials = _run_before(args.before, args.trials, workers)
                    else:
                        url = {
                            "journal": f"journal:///{tmp}/study.journal",
                            "sqlite": f"sqlite:///{tmp}/study.db",
                            "postgres": args.postgres,
                        }[kind]
                        if kind == "postgres":
                            _empty_postgres(url)
                        trials = _run_here(url, tmp, args.trials, workers)
                per = _span_per_trial(trials) * 1e3
                key = (label, workers)
                row = best_of.setdefault(key, [float("inf"), []])
                row[0] = min(row[0], per)
                row[1].append(_anomalies(trials, args.trials))
                loads.append(os.getloadavg()[0])
    print(
        f"cablekit design storages: {os.cpu_count()} CPUs, {args.trials} CMA-ES trials of "
        f"cdsmg-b (0.1 m grid), best of {args.rounds} rounds; load average during the runs "
        f"{min(loads):.1f} to {max(loads):.1f}"
    )
    print()
    w = max(len(k[0]) for k in best_of) + 2
    print(f"{'storage':<{w}}  {'workers':>7}  {'ms/trial':>8}  anomalies (per round)")
    for (label, workers), (per, bad) in best_of.items():
        print(f"{label:<{w}}  {workers:7d}  {per:8.1f}  {'; '.join(bad)}")


def _empty_postgres(url: str) -> None:
    """Drop every Optuna table of a benchmark database, so each run starts empty."""
    from sqlalchemy import MetaData, create_engine

    engine = create_engine(url)
    meta = MetaData()
    meta.reflect(engine)
    meta.drop_all(engine)
    engine.dispose()


if __name__ == "__main__":
    main()
