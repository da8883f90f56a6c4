"""Workspace engine benchmark: prints a table.

    python benchmarks/bench_workspace.py            # throughput, start-up, memory (~2 min)
    python benchmarks/bench_workspace.py --quick    # smaller sizes, no 100-million-point run
    python benchmarks/bench_workspace.py --quick --src OLD/src   # and another tree, same run

Rows:

- cdsmg-b, full model (7 x 7 W), two wrench vertices (gamma = +-0.5 N m): the compiled
  vertex test (mask only, and with the capacity margins) against a straightforward batched
  NumPy implementation (``cablekit.statics.wrench_matrix`` + ``numpy.linalg.solve`` over the
  stack), measured in the same run;
- the 8-cable 6-DOF robot (``examples/robots/spatial-8.yaml``) with a 64-vertex wrench box,
  by hyperplane shifting, with the margins and with the mask (tension margin) only;
- the CLI's start-up cost: ``cablekit workspace cdsmg-b --step 0.5 --json`` with an empty
  Numba cache (cold: import plus compilation) and with the cache filled;
- peak resident memory of a 100-million-point grid (the default box at a 6.5 mm step,
  585 x 493 x 354 points) written to a Zarr store with the margins, in a child process.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import cablekit as ck
from _timing import per_tree  # the scripts' folder is on sys.path when they run
from cablekit.workspace import build_problem, evaluate_positions

ROOT = Path(__file__).resolve().parents[1]
BOX6 = np.array([[-5.0, -5, -5, -0.5, -0.5, -0.5], [5.0, 5, 5, 0.5, 0.5, 0.5]])


def best_of(fn, repeat=3):
    """Best wall time and best process CPU time (s) of ``repeat`` runs.

    The CPU time, divided over the cores, tells the throughput of an otherwise idle machine
    when other processes share the cores (the load average is printed with the table).
    """
    wall = cpu = np.inf
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall = min(wall, time.perf_counter() - t)
        cpu = min(cpu, time.process_time() - c)
    return wall, cpu


def numpy_vertex_test(robot, P):
    """The straightforward batched NumPy version of the same test."""
    W = ck.wrench_matrix(robot, P)
    lo, hi = robot.tension_limits[:, 0], robot.tension_limits[:, 1]
    ok = np.ones(len(P), bool)
    for g in (-0.5, 0.5):
        we = ck.external_wrench(robot, gamma=g)
        tau = -np.linalg.solve(W, np.broadcast_to(we, (len(P), len(we)))[..., None])[..., 0]
        ok &= np.all((tau >= lo) & (tau <= hi), axis=-1)
    return ok


def spatial8():
    path = ROOT / "examples" / "robots" / "spatial-8.yaml"
    if path.exists():
        return ck.load_robot(path)
    sys.path.insert(0, str(ROOT / "tests"))
    from test_workspace_robots import spatial8 as build

    return build()


def startup(env_extra):
    env = {**os.environ, **env_extra}
    cmd = [sys.executable, "-m", "cablekit", "workspace", "cdsmg-b", "--step", "0.5", "--json"]
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    return time.perf_counter() - t


BIG = """
import sys, tempfile, time
import cablekit as ck
from cablekit.workspace import evaluate_workspace, make_grid
grid = make_grid([-1.9, 1.9, -1.6, 1.6, 0.3, 2.6], float(sys.argv[1]))
with tempfile.TemporaryDirectory() as d:
    t = time.perf_counter()
    ws = evaluate_workspace(ck.load_robot("cdsmg-b"), grid=grid, store=d + "/big.zarr",
                            keep=False, progress=False)
    dt = time.perf_counter() - t
print(grid.size, dt, ws.feasible_count)
"""


def big_grid(step):
    t = time.perf_counter()
    out = subprocess.run(
        [sys.executable, "-c", BIG, str(step)], check=True, capture_output=True, text=True
    )
    wall = time.perf_counter() - t
    size, dt, count = out.stdout.split()
    rss = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024**2  # GiB (Linux: KiB)
    return int(size), float(dt), wall, rss


def main():
    if per_tree(__file__):  # --src DIR: this tree and DIR, one after another
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes, no big grid")
    args = ap.parse_args()
    n_sq = 500_000 if args.quick else 4_000_000
    n_np = 100_000 if args.quick else 400_000
    n_hp = 100_000 if args.quick else 800_000
    rng = np.random.default_rng(0)
    rows = []

    b = ck.load_robot("cdsmg-b")
    pr = build_problem(b, model="full")
    lo, hi = np.asarray(b.workspace_bounds).T
    P = rng.uniform(lo, hi, size=(n_sq, 3))
    evaluate_positions(pr, P[:1000])  # compile / load the cache
    cores = os.cpu_count() or 1
    t_mask = best_of(lambda: evaluate_positions(pr, P, margins=False))
    t_marg = best_of(lambda: evaluate_positions(pr, P, margins=True))
    Pn = P[:n_np]
    t_np = best_of(lambda: numpy_vertex_test(b, Pn))
    agree = np.array_equal(numpy_vertex_test(b, Pn), evaluate_positions(pr, Pn)["mask"])
    # NumPy's batched solve runs on one core: its idle-machine rate is n / cpu time.
    np_rate = n_np / t_np[0]
    np_cpu_rate = n_np / t_np[1]

    def row(name, n, t, target="", base=True):
        wall, cpu = n / t[0], cores * n / t[1]
        ratio = (wall / np_rate, cpu / np_cpu_rate) if base else None
        rows.append((name, wall, cpu, ratio, target))

    row("cdsmg-b full, 2 vertices: NumPy solve (baseline)", n_np, t_np)
    rows[-1] = (rows[-1][0], np_rate, np_cpu_rate, (1.0, 1.0), "")
    row("cdsmg-b full, 2 vertices: kernel, mask", n_sq, t_mask, ">= 5e6 /s, >= 10x")
    row("cdsmg-b full, 2 vertices: kernel, mask + margins", n_sq, t_marg)

    r8 = spatial8()
    p8 = build_problem(r8, wrench_box=BOX6)
    lo8, hi8 = np.asarray(r8.workspace_bounds).T
    P8 = rng.uniform(lo8, hi8, size=(n_hp, 3))
    evaluate_positions(p8, P8[:100])
    t_hp = best_of(lambda: evaluate_positions(p8, P8))
    t_hm = best_of(lambda: evaluate_positions(p8, P8, margins=False))
    row(
        f"spatial-8, 64-vertex box, hyperplane shifting ({len(p8.combos)} subsets)",
        n_hp,
        t_hp,
        ">= 2e5 /s",
        base=False,
    )
    row("spatial-8, 64-vertex box, hyperplane shifting, mask", n_hp, t_hm, "", base=False)

    print(
        f"cablekit workspace benchmark  ({os.cpu_count()} cores, numba threads: "
        f"{__import__('numba').config.NUMBA_NUM_THREADS})"
    )
    print(f"NumPy baseline and kernel masks identical: {agree}")
    print(f"load average (1, 5, 15 min): {os.getloadavg()}")
    print("poses/s: wall clock as measured; 'idle' = cores x poses / CPU time of this process")
    print()
    print(f"{'case':<62} {'poses/s':>11} {'idle':>11} {'vs NumPy':>13}  target")
    print("-" * 112)
    for name, wall, cpu, ratio, target in rows:
        r = "" if ratio is None else f"{ratio[0]:5.1f}x/{ratio[1]:5.1f}x"
        print(f"{name:<62} {wall:>11,.0f} {cpu:>11,.0f} {r:>13}  {target}")

    print()
    with tempfile.TemporaryDirectory() as cache:
        cold = startup({"NUMBA_CACHE_DIR": cache})
        warm = startup({"NUMBA_CACHE_DIR": cache})
    print(f"{'CLI start-up (workspace cdsmg-b --step 0.5), empty Numba cache':<66} {cold:>9.2f} s")
    print(f"{'CLI start-up, cached kernels':<66} {warm:>9.2f} s")

    if not args.quick:
        size, dt, wall, rss = big_grid(0.0065)
        print(
            f"{f'default box, step 6.5 mm, to Zarr: {size} points':<66} "
            f"{dt:>9.1f} s  ({size / dt:,.0f} points/s with store)"
        )
        print(f"{'  peak resident memory of that run':<66} {rss:>9.2f} GiB  (target < 2 GiB)")


if __name__ == "__main__":
    main()
