"""Benchmark of the elastic-cable simulation.

Target: the 70-s reference trajectory on cdsmg-b simulated at >= 10x real time on a 2-core
machine. Prints a table; run ``python benchmarks/bench_simulation.py [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import cablekit as ck
from cablekit.simulation import DEFAULT_ERRORS, dynamics_model, monte_carlo, simulate
from cablekit.simulation.dynamics import Drive, rhs, state_from_pose
from cablekit.simulation.kernels import rhs_kernel
from cablekit.trajectory import reference_trajectory


def best_of(fn, repeat=3):
    best = np.inf
    out = None
    for _ in range(repeat):
        t = time.perf_counter()
        res = fn()
        dt = time.perf_counter() - t
        if dt < best:
            best, out = dt, res
    return best, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="Fewer repeats and samples.")
    args = parser.parse_args()
    repeat = 1 if args.quick else 3
    traj = reference_trajectory()
    rows = []

    for name in ("cdsmg-b", "cdsmg-a"):
        robot = ck.load_robot(name)
        simulate(robot, traj, duration=0.1)  # compile / load the cache
        total, res = best_of(lambda robot=robot: simulate(robot, traj), repeat)
        rows.append(
            (
                f"{name} ideal, 70 s reference",
                f"{res.wall_s:.3f} s kernel / {total:.3f} s total",
                f"{res.simulated_s / total:.0f}x real time (>= 10x)",
                f"dt {res.dt * 1e3:.3g} ms, {res.steps} RK4 steps",
            )
        )
        err = DEFAULT_ERRORS.sample(robot, 0)
        total, res = best_of(
            lambda robot=robot, err=err: simulate(
                robot, traj, actual=err.apply(robot), length_offsets=err.length_offsets
            ),
            repeat,
        )
        rows.append(
            (
                f"{name} with errors, 70 s",
                f"{res.wall_s:.3f} s kernel / {total:.3f} s total",
                f"{res.simulated_s / total:.0f}x real time",
                f"max tilt {res.max_tilt_deg:.2f} deg",
            )
        )

    # right-hand side: compiled vs NumPy reference, one state
    robot = ck.load_robot("cdsmg-b")
    model = dynamics_model(robot)
    y = state_from_pose(model, [0.0, 0.0, 1.2])
    rho = ck.inverse_kinematics(robot, [0.0, 0.0, 1.2]).cable_lengths - 1e-3
    drive = Drive.constant(rho)
    dy, tau, strain = np.empty(15), np.empty(7), np.empty(7)
    arrays = model.kernel_arrays()
    rate = np.zeros(7)
    n = 200_000
    rhs_kernel(y, rho, rate, *arrays, dy, tau, strain)
    t = time.perf_counter()
    for _ in range(n):
        rhs_kernel(y, rho, rate, *arrays, dy, tau, strain)
    per_numba = (time.perf_counter() - t) / n
    m = 2000
    t = time.perf_counter()
    for _ in range(m):
        rhs(model, 0.0, y, drive)
    per_numpy = (time.perf_counter() - t) / m
    rows.append(
        (
            "right-hand side, one state",
            f"{per_numba * 1e6:.2f} us (from Python)",
            f"NumPy {per_numpy * 1e6:.0f} us",
            f"{per_numpy / per_numba:.0f}x",
        )
    )

    # Monte Carlo over all cores
    n_samples = 4 if args.quick else 8
    cores = os.cpu_count() or 1
    mc1 = monte_carlo(robot, traj, DEFAULT_ERRORS, n_samples, seed=0, workers=1)
    mcn = monte_carlo(robot, traj, DEFAULT_ERRORS, n_samples, seed=0, workers=cores)
    rows.append(
        (
            f"Monte Carlo, {n_samples} x 70 s",
            f"1 worker {mc1.wall_s:.2f} s",
            f"{cores} workers {mcn.wall_s:.2f} s",
            f"speed-up {mc1.wall_s / mcn.wall_s:.2f} (process start included)",
        )
    )

    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    head = ("case", "wall time", "rate", "notes")
    widths = [max(w, len(h)) for w, h in zip(widths, head, strict=True)]
    line = "  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True))
    print(line)
    print("-" * len(line))
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))


if __name__ == "__main__":
    main()
