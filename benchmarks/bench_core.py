"""Throughput of the core batched functions, printed as a table.

Run:  python benchmarks/bench_core.py [--quick] [--src OLD/src]

``--src`` also runs it on another source tree, in the same run (one tree after the other).

Each row is the best of several repeats (the machine may be shared; the best run is the
least disturbed one), after a warm-up call that compiles the Numba kernels. Poses are drawn
uniformly in the robot's default workspace box (seeded).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import cablekit as ck
from _timing import per_tree  # the scripts' folder is on sys.path when they run


def best_rate(fn, n_items: int, repeats: int) -> float:
    fn()  # warm-up: compile / cache
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return n_items / best


def poses(robot, n, rng):
    b = robot.workspace_bounds
    return rng.uniform(b[:, 0], b[:, 1], (n, 3))


def main(argv=None) -> int:
    if per_tree(__file__, argv):  # --src DIR: this tree and DIR, one after another
        return 0
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small batches, one repeat")
    args = ap.parse_args(argv)
    scale = 0.05 if args.quick else 1.0
    repeats = 1 if args.quick else 5
    rng = np.random.default_rng(2022)
    b = ck.load_robot("cdsmg-b")
    a = ck.load_robot("cdsmg-a")
    s8 = ck.load_robot("examples/robots/spatial-8.yaml") if _has_examples() else None

    n_ik = int(2_000_000 * scale)
    p = poses(b, n_ik, rng)
    alpha = rng.uniform(-np.pi, np.pi, n_ik)
    n_t = int(1_000_000 * scale)
    gamma = rng.uniform(-0.5, 0.5, n_t)
    n_fk = int(20_000 * scale)
    motors = ck.inverse_kinematics(b, p[:n_fk], alpha=alpha[:n_fk]).motor_angles
    n_qp = int(200_000 * scale)

    rows = []

    def row(name, n, rate, target=None):
        rows.append((name, n, rate, target))

    row(
        "inverse kinematics, cdsmg-b (poses/s)",
        n_ik,
        best_rate(lambda: ck.inverse_kinematics(b, p, alpha=alpha), n_ik, repeats),
        5e6,
    )
    row(
        "tensions 7x7 exact, cdsmg-b (poses/s)",
        n_t,
        best_rate(lambda: ck.solve_tensions(b, p[:n_t], gamma=gamma), n_t, repeats),
        1e6,
    )
    row(
        "forward kinematics, cdsmg-b (solves/s)",
        n_fk,
        best_rate(lambda: ck.forward_kinematics(b, motors), n_fk, max(1, repeats // 2)),
        1e4,
    )
    row(
        "tensions 4x5 qp, cdsmg-a (poses/s)",
        n_qp,
        best_rate(
            lambda: ck.solve_tensions(a, p[:n_qp], gamma=gamma[:n_qp], method="qp"), n_qp, repeats
        ),
    )
    row(
        "tensions 4x5 closed-form, cdsmg-a (poses/s)",
        n_qp,
        best_rate(
            lambda: ck.solve_tensions(a, p[:n_qp], gamma=gamma[:n_qp], method="closed-form"),
            n_qp,
            repeats,
        ),
    )
    if s8 is not None:
        ps8 = poses(s8, n_qp, rng)
        rpy = rng.uniform(-0.2, 0.2, (n_qp, 3))
        row(
            "tensions 6x8 qp, spatial-8 rotated (poses/s)",
            n_qp,
            best_rate(lambda: ck.solve_tensions(s8, ps8, rpy=rpy, method="qp"), n_qp, repeats),
        )
        n_fk8 = int(5_000 * scale)
        m8 = ck.inverse_kinematics(s8, ps8[:n_fk8], rpy=rpy[:n_fk8]).motor_angles
        row(
            "forward kinematics 6-DOF, spatial-8 (solves/s)",
            n_fk8,
            best_rate(lambda: ck.forward_kinematics(s8, m8), n_fk8, max(1, repeats // 2)),
        )
    import numba

    print(f"cablekit {ck.__version__}, numba threads {numba.get_num_threads()}, best of {repeats}")
    print(f"{'benchmark':<48} {'batch':>9} {'rate':>12} {'target':>10}  ok")
    print("-" * 88)
    for name, n, rate, target in rows:
        t = f"{target:10.3g}" if target else " " * 10
        ok = "" if target is None else ("yes" if rate >= target else "NO")
        print(f"{name:<48} {n:>9} {rate:>12.4g} {t}  {ok}")
    return 0


def _has_examples() -> bool:
    from pathlib import Path

    return Path("examples/robots/spatial-8.yaml").exists()


if __name__ == "__main__":
    raise SystemExit(main())
