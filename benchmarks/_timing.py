"""Timing helper shared by the benchmark scripts (run as ``python benchmarks/bench_*.py``)."""

from __future__ import annotations

import time

import numpy as np


def best(fn, repeat):
    """Best and median wall time, and the CPU time (all threads) of the best run (s).

    One warm-up call first (it compiles or loads the Numba kernels from their cache).
    """
    fn()
    times, cpu = [], []
    for _ in range(repeat):
        c0 = time.process_time()
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    k = int(np.argmin(times))
    return times[k], float(np.median(times)), cpu[k]


def per_tree(script: str, argv: list[str] | None = None) -> bool:
    """``--src DIR`` (repeatable) on a benchmark's command line: run the script once per
    source tree (this one first, then each DIR) in child processes, one after another in this
    run, each with its tree first on ``PYTHONPATH``, and return True (the caller then stops).
    Without ``--src``, return False. Compare trees only within one such run: the machine is
    shared, and its load is printed before each tree's table."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    argv = list(sys.argv[1:] if argv is None else argv)
    trees, rest = [], []
    it = iter(argv)
    for a in it:
        if a == "--src":
            trees.append(next(it))
        elif a.startswith("--src="):
            trees.append(a.split("=", 1)[1])
        else:
            rest.append(a)
    if not trees:
        return False
    here = Path(script).resolve()
    for tree in [str(here.parents[1] / "src"), *trees]:
        load = os.getloadavg()
        print(f"== tree {tree} (load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f})")
        env = dict(os.environ, PYTHONPATH=tree)
        subprocess.run([sys.executable, str(here), *rest], env=env, check=True)
        print(flush=True)
    return True
