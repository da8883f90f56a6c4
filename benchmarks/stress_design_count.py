"""Stress test of a design study's size with two workers: how many trials it ends with.

``trials=N`` with K workers promises at most N + K - 1 counted trials
(:mod:`cablekit.design.study`). This script runs many small two-worker studies with the
real :func:`cablekit.design.study.run_worker` (the stored trials, the tag, the stop rule)
and a fixed design evaluation in place of the WFW computation (so a trial costs only its
storage writes, where the races are), and prints the distribution of
``counted - N`` per source tree.

Run:  python benchmarks/stress_design_count.py [--before SRC] [--storage sqlite|journal]
          [--runs R] [--rounds Q] [--trials N] [--sampler random|cmaes] [--eval-ms MS]

``--stall-ms MS`` holds a worker that long before it writes its tag, in ``--stall-p`` of
the trials: the window in which the other worker's read cannot see that trial, widened as
a loaded machine (a process descheduled, or waiting for SQLite's lock) widens it.

``--before SRC`` adds another checkout's ``src`` (e.g. ``git archive main src | tar -x -C
DIR``), run in the same rounds, alternating with this tree. Each round runs ``--runs``
studies per tree with two worker processes (spawned once per round and tree, meeting at a
barrier before each study). Not a test: the result depends on the machine's load.

Each check of the stop rule (``study._count``) is logged with the running trials it saw
untagged; a study that overshoots by 2 or more is shown trial by trial, with every trial
after which its worker went on while the trials up to N - 1 existed already.
"""

from __future__ import annotations

import argparse
import collections
import multiprocessing as mp
import os
import pickle
import platform
import sys
import tempfile
import time
from pathlib import Path

SRC = str(Path(__file__).resolve().parents[1] / "src")


def _import_tree(src: str):
    sys.path.insert(0, src)
    import cablekit.design.study as S

    assert S.__file__.startswith(src), (S.__file__, src)
    return S


def _worker(src, url, names, trials, sampler, worker, barrier, blobs, eval_ms, stall, log_path):
    """One worker process: every study of ``names`` in turn, with the other at a barrier."""
    S = _import_tree(src)
    import random

    import optuna

    stall_ms, stall_p = stall
    if stall_ms:
        # A worker held between Optuna's creation of a trial and its tag, as a process
        # that the scheduler or SQLite's lock leaves waiting there.
        real_set = optuna.trial.Trial.set_user_attr
        rng = random.Random(worker)

        def stalled(trial, key, value):
            if key == "worker" and rng.random() < stall_p:
                time.sleep(stall_ms / 1000.0)
            real_set(trial, key, value)

        optuna.trial.Trial.set_user_attr = stalled

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    problem, evaluation = pickle.loads(blobs)
    pause = eval_ms / 1000.0

    def fixed(problem, u=None, **kw):
        if pause:
            time.sleep(pause)
        return evaluation

    S.evaluate_design = fixed
    checks = []
    current = {"study": None}

    def logged_count(study):
        trials = study.get_trials(deepcopy=False)
        c = sum(S.counted(t) for t in trials)
        untagged = [
            t.number for t in trials if t.state.name == "RUNNING" and "worker" not in t.user_attrs
        ]
        checks.append((current["study"], worker, time.time(), c, untagged))
        return c

    S._count = logged_count  # run_worker looks the name up at each call
    for name in names:
        current["study"] = name
        barrier.wait()
        config = S.StudyConfig(
            problem=problem, storage=url, study=name, trials=trials, sampler=sampler, seed=0
        )
        t = time.perf_counter()
        S.run_worker(config, worker)
        checks.append((name, worker, time.time(), -1, time.perf_counter() - t))
    Path(log_path).write_bytes(pickle.dumps(checks))


def _studies(url, names, problem):
    import optuna

    from cablekit.design.storage import open_storage

    storage = open_storage(url)
    space = problem.space
    base = dict(zip(space.names, space.encode().tolist(), strict=True))
    for name in names:
        study = optuna.create_study(study_name=name, storage=storage, direction="maximize")
        study.enqueue_trial(base, user_attrs={"base": True})


def _summary(url, name, trials):
    import optuna

    from cablekit.design.storage import open_storage
    from cablekit.design.study import counted

    study = optuna.load_study(study_name=name, storage=open_storage(url))
    rows = study.get_trials(deepcopy=False)
    return sum(counted(t) for t in rows) - trials, rows


def _went_on_when_full(rows, trials):
    """Trials after which their worker started another while trials 0..N-1 all existed."""
    by_number = {t.number: t for t in rows}
    if trials - 1 not in by_number:
        return []
    full_at = by_number[trials - 1].datetime_start
    out = []
    by_worker = collections.defaultdict(list)
    for t in rows:
        by_worker[t.user_attrs.get("worker")].append(t)
    for ts in by_worker.values():
        ts.sort(key=lambda t: t.datetime_start)
        for a, b in zip(ts, ts[1:], strict=False):
            if a.datetime_complete and a.datetime_complete > full_at:
                out.append((a.number, b.number))
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", help="another checkout's src, run alongside this tree")
    ap.add_argument("--storage", choices=("sqlite", "journal"), default="sqlite")
    ap.add_argument("--runs", type=int, default=50, help="studies per round and tree")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--trials", type=int, default=16)
    ap.add_argument("--sampler", choices=("random", "cmaes"), default="random")
    ap.add_argument("--eval-ms", type=float, default=0.0, help="sleep in each evaluation")
    ap.add_argument("--stall-ms", type=float, default=0.0, help="wait before a tag is written")
    ap.add_argument("--stall-p", type=float, default=0.25, help="... in this fraction of trials")
    ap.add_argument("--show", type=int, default=2, help="studies shown trial by trial")
    ap.add_argument("--show-over", type=int, default=2, help="... of those over by this many")
    args = ap.parse_args(argv)

    sys.path.insert(0, SRC)
    import optuna

    import cablekit as ck
    from cablekit.design import default_space, evaluate_design, make_problem

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space = default_space(ck.load_robot("cdsmg-b"))
    problem = make_problem(space, "volume", step=0.2)
    blobs = pickle.dumps((problem, evaluate_design(problem, space.encode())))
    trees = [("this tree", SRC)]
    if args.before:
        trees.append(("before", str(Path(args.before).resolve())))
    ctx = mp.get_context("spawn")
    dist = {label: collections.Counter() for label, _ in trees}
    checks_seen = {label: collections.Counter() for label, _ in trees}
    shown = 0
    t0 = time.perf_counter()
    loads = [os.getloadavg()[0]]
    with tempfile.TemporaryDirectory() as tmp:
        for rnd in range(args.rounds):
            for label, src in trees if rnd % 2 == 0 else trees[::-1]:
                tag = f"{label.replace(' ', '')}-{rnd}"
                ext = "db" if args.storage == "sqlite" else "journal"
                url = f"{args.storage}:///{tmp}/{tag}.{ext}"
                names = [f"s{i}" for i in range(args.runs)]
                _studies(url, names, problem)
                barrier = ctx.Barrier(2)
                logs = [f"{tmp}/{tag}-w{w}.pkl" for w in range(2)]
                procs = [
                    ctx.Process(
                        target=_worker,
                        args=(
                            src,
                            url,
                            names,
                            args.trials,
                            args.sampler,
                            w,
                            barrier,
                            blobs,
                            args.eval_ms,
                            (args.stall_ms, args.stall_p),
                            logs[w],
                        ),
                    )
                    for w in range(2)
                ]
                for p in procs:
                    p.start()
                for p in procs:
                    p.join()
                    assert p.exitcode == 0, f"worker failed ({p.exitcode})"
                checks = [c for f in logs for c in pickle.loads(Path(f).read_bytes())]
                per = [c[4] for c in checks if c[3] == -1]
                print(f"{label} round {rnd}: {sum(per) / len(per):.2f} s per study and worker")
                checks = [c for c in checks if c[3] != -1]
                for c in checks:
                    checks_seen[label][bool(c[4])] += 1
                for name in names:
                    over, rows = _summary(url, name, args.trials)
                    dist[label][over] += 1
                    if over >= args.show_over and shown < args.show:
                        shown += 1
                        print(f"\n{label}, round {rnd}, study {name}: {over:+d}")
                        for t in sorted(rows, key=lambda t: t.datetime_start):
                            w = t.user_attrs.get("worker", "?").rsplit(":", 1)[-1]
                            print(
                                f"  trial {t.number:2d} worker {w} {t.state.name:8s} "
                                f"{t.datetime_start.time()} .. {t.datetime_complete.time()}"
                            )
                        for c in sorted((c for c in checks if c[0] == name), key=lambda c: c[2]):
                            print(f"  check by worker {c[1]}: counted {c[3]}, untagged {c[4]}")
                        print(
                            f"  went on after (trial, next) with 0..N-1 made: "
                            f"{_went_on_when_full(rows, args.trials)}"
                        )
                loads.append(os.getloadavg()[0])
    wall = time.perf_counter() - t0
    print(
        f"\n{platform.node()}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"{args.storage}, sampler {args.sampler}, N = {args.trials}, 2 workers, "
        f"evaluation {args.eval_ms:g} ms, "
        f"tag held {args.stall_ms:g} ms in {args.stall_p:g} of the trials; "
        f"load average {min(loads):.1f} to {max(loads):.1f}; "
        f"{wall:.0f} s"
    )
    width = max(dist[label] and max(dist[label]) or 0 for label in dist) + 1
    header = " ".join(f"{f'+{k}':>6s}" for k in range(width))
    print(f"{'tree':10s} {'studies':>7s} {header}  checks seeing an untagged trial")
    for label, _ in trees:
        d = dist[label]
        cells = " ".join(f"{d.get(k, 0):6d}" for k in range(width))
        seen = checks_seen[label]
        print(f"{label:10s} {sum(d.values()):7d} {cells}  {seen[True]} of {sum(seen.values())}")


if __name__ == "__main__":
    main()
