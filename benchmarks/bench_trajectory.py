"""Timings of the motion layer on the reference trajectory (design section 9).

Target: the full reference trajectory at 1 kHz (70,001 samples) with joint space, tensions
and limit checks in under 0.2 s on a 2-core machine.

Run:  python benchmarks/bench_trajectory.py [--repeat N] [--rate HZ]

Each row is the best of N runs after one warm-up call (the warm-up compiles or loads the
Numba kernel from its cache).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import numba

import cablekit as ck
from _timing import best  # the scripts' folder is on sys.path when they run
from cablekit.trajectory import joint_space_profile, reference_trajectory
from cablekit.trajectory.reconstruct import reconstruct_trajectory


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--rate", type=float, default=1000.0)
    args = ap.parse_args()
    traj = reference_trajectory()
    n = len(traj.sample_times(args.rate))
    rows = []

    def add(name, fn, repeat=args.repeat, target=None):
        b, med, cpu = best(fn, repeat)
        rows.append((name, b, med, cpu, target))

    add("sample reference trajectory", lambda: traj.sample(args.rate))
    for robot_name in ("cdsmg-b", "cdsmg-a"):
        robot = ck.load_robot(robot_name)
        add(
            f"{robot_name}: joint space + tensions + limits (quasi-static)",
            lambda robot=robot: joint_space_profile(robot, traj, rate=args.rate),
            target=0.2,
        )
        add(
            f"{robot_name}: joint space + tensions + limits (static)",
            lambda robot=robot: joint_space_profile(robot, traj, rate=args.rate, dynamics="static"),
            target=0.2,
        )
    robot = ck.load_robot("cdsmg-b")
    add(
        "cdsmg-b: joint space, kinematics only",
        lambda: joint_space_profile(robot, traj, rate=args.rate, tensions=False),
    )
    sample = traj.sample(args.rate)
    short = type(sample)(**{k: getattr(sample, k)[:: max(1, n // 7000)] for k in sample.__dict__})
    add(
        f"cdsmg-b: NumPy/core reference path ({len(short.t)} samples)",
        lambda: joint_space_profile(robot, short, backend="numpy"),
        repeat=2,
    )
    prof = joint_space_profile(robot, traj, rate=args.rate)
    with tempfile.TemporaryDirectory() as d:
        for fmt in ("csv", "mat", "json"):
            add(
                f"export {fmt}",
                lambda fmt=fmt: prof.save(Path(d) / f"out.{fmt}"),
                repeat=2,
            )
    add(
        "reconstruct (warm-started batched FK)",
        lambda: reconstruct_trajectory(robot, prof.t, prof.motor_angles),
        repeat=2,
    )

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"Reference trajectory, {n} samples at {args.rate:g} Hz; wall time best / median of "
        f"runs, CPU time (all threads) of the best run; {os.cpu_count()} CPUs, "
        f"{numba.get_num_threads()} Numba threads, load average {load:.2f}"
    )
    w = max(len(r[0]) for r in rows)
    print(f"{'task':<{w}}  {'best (s)':>9}  {'median (s)':>10}  {'cpu (s)':>8}  {'target':>9}")
    print("-" * (w + 44))
    for name, b, med, cpu, target in rows:
        tgt = "" if target is None else (f"< {target:g}" + (" ok" if b < target else " MISS"))
        print(f"{name:<{w}}  {b:9.4f}  {med:10.4f}  {cpu:8.4f}  {tgt:>9}")


if __name__ == "__main__":
    main()
