"""Accuracy of the identification on the twin over noise levels and pose counts, and the
planned poses against random ones, printed as tables.

Run:  python benchmarks/bench_calibration.py [--quick]

Each row: cdsmg-b, seeded set-up errors (2 mm exits, 1 mm anchors, 0.2 % drum radii, 3 mm
initial lengths, 0.5 deg IMU mounting), sensor noise scaled from encoders 1e-4 rad,
positions 0.1 mm, IMU 0.05 deg, tensions 0.1 N. Columns: parameters identified (sigma below
half their typical error), the largest |error| / sigma among them, the held-out RMS length
mismatch before and after (mm), and the tilt error vs the IMU before and after (deg). Poses
are random wrench-feasible ones, or the D-optimal plan of ``plan_poses``.
"""

from __future__ import annotations

import argparse
import os
import platform

import numpy as np

import cablekit as ck
from cablekit.calibration import Noise, identify, plan_poses, tilt_prediction, twin_log
from cablekit.calibration.parameters import default_scales


def random_poses(n, rng):
    return np.column_stack(
        [rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 0.3, n), rng.uniform(1.05, 1.5, n)]
    )


def row(robot, P, noise_scale, seed=3):
    base = Noise()
    noise = Noise(
        encoder=base.encoder * noise_scale,
        position=base.position * noise_scale,
        imu=base.imu * noise_scale,
        tension=base.tension * noise_scale,
    )
    log, truth = twin_log(robot, P, noise=noise, seed=seed)
    res = identify(robot, log, noise=noise, holdout=4)
    ident = res.free & (res.sigma < 0.5 * default_scales(robot))
    z = np.abs(res.estimate - truth)[ident] / res.sigma[ident]
    tilt = tilt_prediction(robot, res, log)
    return [
        len(P),
        noise_scale,
        int(ident.sum()),
        float(z.max()) if z.size else float("nan"),
        1e3 * res.heldout_rms_before,
        1e3 * res.heldout_rms_after,
        tilt["max_error_nominal"],
        tilt["max_error_calibrated"],
    ]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer rows")
    args = ap.parse_args(argv)
    robot = ck.load_robot("cdsmg-b")
    counts = (12, 24) if args.quick else (12, 24, 48)
    scales = (1.0,) if args.quick else (0.5, 1.0, 2.0)
    print(
        f"machine: {platform.node()} {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cpus, load {os.getloadavg()}"
    )
    head = (
        "poses",
        "noise x",
        "identified",
        "max abs z",
        "held-out mm before",
        "after",
        "tilt err deg before",
        "after",
    )
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for n in counts:
        for s in scales:
            P = random_poses(n, np.random.default_rng(1))
            r = row(robot, P, s)
            print(
                f"| {r[0]} | {r[1]:g} | {r[2]} | {r[3]:.2f} | {r[4]:.3f} | {r[5]:.3f} | "
                f"{r[6]:.3f} | {r[7]:.3f} |"
            )
    print()
    print(
        "| poses | selection | identified | max abs z | held-out mm before | after |"
        " tilt err deg before | after |"
    )
    print("|---|---|---|---|---|---|---|---|")
    n = 12
    plan = plan_poses(robot, n, step=0.2)
    for name, P in (
        ("D-optimal plan", plan.positions),
        ("random", random_poses(n, np.random.default_rng(1))),
    ):
        r = row(robot, P, 1.0)
        print(
            f"| {n} | {name} | {r[2]} | {r[3]:.2f} | {r[4]:.3f} | {r[5]:.3f} | {r[6]:.3f} | "
            f"{r[7]:.3f} |"
        )
    print(f"\n{plan.message}")
    print(f"load after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
