"""Timings of the motion layer on the reference trajectory (design section 9).

Target: the full reference trajectory at 1 kHz (70,001 samples) with joint space, tensions
and limit checks in under 0.2 s on a 2-core machine.

Run:  python benchmarks/bench_trajectory.py [--repeat N] [--rate HZ] [--src OLD/src]

``--src`` also runs it on another source tree, in the same run (one tree after the other).

Each row is the best of N runs after one warm-up call (the warm-up compiles or loads the
Numba kernel from its cache).
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import numba
import numpy as np

import cablekit as ck
from _timing import best, per_tree  # the scripts' folder is on sys.path when they run
from cablekit.trajectory import Trajectory, joint_space_profile, reference_trajectory
from cablekit.trajectory.reconstruct import reconstruct_trajectory


def main() -> None:
    if per_tree(__file__):  # --src DIR: this tree and DIR, one after another
        return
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
    every = max(1, n // 7000)
    short = type(sample)(
        **{k: None if v is None else v[::every] for k, v in sample.__dict__.items()}
    )
    add(
        f"cdsmg-b: NumPy/core reference path ({len(short.t)} samples)",
        lambda: joint_space_profile(robot, short, backend="numpy"),
        repeat=2,
    )
    # A platform that turns: the 8-cable example along 70 s of waypoints with orientation
    # (rotation on SO(3); kinematics and tensions through the core functions).
    spatial = ck.load_robot(Path(__file__).resolve().parents[1] / "examples/robots/spatial-8.yaml")
    times = np.linspace(0.0, 70.0, 8)
    coords = np.zeros((8, 4))
    coords[:, 0] = 0.2 * np.sin(times)
    coords[:, 2] = 1.5
    angles = np.stack([0.1 * np.sin(times), 0.05 * np.cos(times), 0.3 * np.sin(0.5 * times)], -1)
    turning = Trajectory.from_waypoints(times, coords, rotations=ck.rotation_from_rpy(angles))
    add(
        "spatial-8 turning: joint space + tensions + limits (quasi-static)",
        lambda: joint_space_profile(spatial, turning, rate=args.rate),
    )
    prof = joint_space_profile(robot, traj, rate=args.rate)
    with tempfile.TemporaryDirectory() as d:
        for fmt in ("csv", "mat", "json"):
            add(
                f"export {fmt}",
                lambda fmt=fmt: prof.save(Path(d) / f"out.{fmt}", force=True),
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
