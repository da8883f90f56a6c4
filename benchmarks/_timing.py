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
