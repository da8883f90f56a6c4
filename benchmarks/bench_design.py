"""Timings of design optimisation: one design evaluation, and whole studies.

Target: one design evaluation (the WFW of a CDSMG on the default 0.1 m grid) in under
50 ms, so that 1,000 trials take under a minute per core.

Run:  python benchmarks/bench_design.py [--repeat N] [--trials N]

Evaluation rows are the best of N runs (after a warm-up that loads the compiled kernels) of
`evaluate_design` on random points of the default design space. Study rows run a fresh
SQLite study of `--trials` trials and report the wall time per trial, which includes
Optuna's sampler and the storage's commits.
"""

from __future__ import annotations

import argparse
import os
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
    args = ap.parse_args()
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


if __name__ == "__main__":
    main()
