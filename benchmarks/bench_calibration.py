"""Accuracy of the identification on the twin over noise levels and pose counts, and the
planned poses against random ones, printed as tables.

Run:  python benchmarks/bench_calibration.py [--quick] [--tables rigid,tilt,target]

``rigid``: cdsmg-b, seeded set-up errors (2 mm exits, 1 mm anchors, 0.2 % drum radii, 3 mm
initial lengths, 0.5 deg IMU mounting), sensor noise scaled from encoders 1e-4 rad,
positions 0.1 mm, IMU 0.05 deg, tensions 0.1 N, the rigid model (positions and IMU).
Columns: parameters identified (sigma below half their typical error), the largest
|error| / sigma among them, the held-out RMS length mismatch before and after (mm), and the
tilt error vs the IMU before and after (deg). Poses are random wrench-feasible ones, or the
D-optimal plan of ``plan_poses``.

``tilt``: the same twin with its IMU mounted square and known (not fitted), identified from
the motor angles and the IMU alone through the elastic equilibrium (seed 1). Columns: the
combinations of parameters identified (the eigenvectors of the covariance, in units of the
typical errors, with sigma below one half) and the largest |error| / sigma along them, the
held-out RMS orientation mismatch (deg), the largest tilt error along the paper's reference
trajectory (71 samples, noiseless twin) before and after, and the fit's wall time. Random
poses (x, y in +-0.4 m, z in 1.0-1.4 m, alpha in +-3 rad) or the D-optimal plan for the IMU
alone (``channels='imu'``).

``target``: the twin's tilt along the reference trajectory (and its largest value with only
the initial-length errors, or only the point and drum-radius errors, of the same draw), and
the largest tilt error along it for seeds 0-7, 40 random poses, default noise: the nominal
robot, and the robot calibrated from the IMU alone (IMU
mounted square, mounting known), from the IMU alone with the mounting fitted (twin mounted
0.5 deg off: against the IMU with the identified mounting, and against the platform's own
tilt), and from positions and the IMU (rigid model).
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

import cablekit as ck
from cablekit.calibration import (
    Noise,
    RobotLog,
    identify,
    plan_poses,
    tilt_prediction,
    twin_log,
    twin_reference_log,
)
from cablekit.calibration.parameters import default_scales
from cablekit.simulation import ErrorModel


def random_poses(n, rng):
    return np.column_stack(
        [rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 0.3, n), rng.uniform(1.05, 1.5, n)]
    )


def row(robot, P, noise_scale, seed=3):
    noise = scaled_noise(noise_scale)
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


def scaled_noise(noise_scale):
    base = Noise()
    return Noise(
        encoder=base.encoder * noise_scale,
        position=base.position * noise_scale,
        imu=base.imu * noise_scale,
        tension=base.tension * noise_scale,
    )


def reference_poses(n, rng):
    P = np.column_stack(
        [rng.uniform(-0.4, 0.4, n), rng.uniform(-0.4, 0.4, n), rng.uniform(1.0, 1.4, n)]
    )
    return P, rng.uniform(-3.0, 3.0, n)


GEOMETRY = "exit anchor drum_radius initial_length"


def imu_only(log):
    return RobotLog(t=log.t, motor_angles=log.motor_angles, imu_rotation=log.imu_rotation)


def identified_combinations(robot, res, truth):
    """Combinations of the free parameters, in units of their typical errors, that the fit
    determines to better than half that size (the eigenvectors of the scaled covariance
    with sigma below 0.5), and the largest |error| / sigma along them."""
    s = default_scales(robot)[res.free]
    lam, V = np.linalg.eigh(res.covariance / np.outer(s, s))
    keep = lam < 0.25
    err = (res.estimate - truth)[res.free] / s
    z = np.abs(V[:, keep].T @ err) / np.sqrt(lam[keep])
    return int(keep.sum()), float(z.max()) if z.size else float("nan")


def tilt_row(robot, P, alpha, noise_scale, seed=1):
    """IMU alone, mounting square and known: the fit, and the reference trajectory."""
    noise = scaled_noise(noise_scale)
    log, truth = twin_log(robot, P, alpha=alpha, noise=noise, seed=seed, imu_mount_sigma=0.0)
    t0 = time.perf_counter()
    res = identify(robot, imu_only(log), params=GEOMETRY, noise=noise, holdout=4)
    wall = time.perf_counter() - t0
    count, zmax = identified_combinations(robot, res, truth)
    ref, _ = twin_reference_log(robot, seed=seed, imu_mount_sigma=0.0, samples=71)
    tilt = tilt_prediction(robot, res, ref)
    return [
        len(P),
        noise_scale,
        count,
        zmax,
        np.degrees(res.heldout_rms_before),
        np.degrees(res.heldout_rms_after),
        tilt["max_error_nominal"],
        tilt["max_error_calibrated"],
        wall,
        res.status,
    ]


def target_row(robot, seed, n=40):
    P, alpha = reference_poses(n, np.random.default_rng(1))
    out = [seed]
    # IMU mounted square, its mounting known.
    log, _ = twin_log(robot, P, alpha=alpha, seed=seed, imu_mount_sigma=0.0)
    ref, st = twin_reference_log(robot, seed=seed, imu_mount_sigma=0.0, samples=71)
    res = identify(robot, imu_only(log), params=GEOMETRY)
    tilt = tilt_prediction(robot, res, ref)
    twin = [float(st.tilt_deg.min()), float(st.tilt_deg.max())]
    # Where the tilt comes from: the same draw with only the initial lengths, or only the
    # points and drum radii (the generator draws every kind whatever its size).
    for part in (ErrorModel(length_sigma=3e-3), ErrorModel(2e-3, 1e-3, 2e-3, 0.0)):
        _, only = twin_reference_log(robot, errors=part, seed=seed, imu_mount_sigma=0.0, samples=71)
        twin.append(float(only.tilt_deg.max()))
    out += twin + [tilt["max_error_nominal"], tilt["max_error_calibrated"]]
    # IMU mounted 0.5 deg off, its mounting fitted; the same errors and noise.
    log, _ = twin_log(robot, P, alpha=alpha, seed=seed)
    ref, st = twin_reference_log(robot, seed=seed, samples=71)
    res = identify(robot, imu_only(log))
    tilt = tilt_prediction(robot, res, ref)
    out += [tilt["max_error_calibrated"], float(np.abs(tilt["calibrated"] - st.tilt_deg).max())]
    # Positions and the IMU, rigid model (mounting fitted).
    res = identify(robot, log, model="rigid")
    tilt = tilt_prediction(robot, res, ref)
    out += [tilt["max_error_calibrated"], float(np.abs(tilt["calibrated"] - st.tilt_deg).max())]
    return out


def rigid_tables(robot, quick):
    counts = (12, 24) if quick else (12, 24, 48)
    scales = (1.0,) if quick else (0.5, 1.0, 2.0)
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
    print(f"\n{plan.message}\n")


def tilt_tables(robot, quick):
    counts = (12, 24) if quick else (12, 24, 48)
    scales = (1.0,) if quick else (0.5, 1.0, 2.0)
    head = (
        "poses",
        "selection",
        "noise x",
        "identified combinations",
        "max abs z",
        "held-out deg before",
        "after",
        "reference tilt err deg nominal",
        "calibrated",
        "fit s",
    )
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))

    def show(r, selection):
        print(
            f"| {r[0]} | {selection} | {r[1]:g} | {r[2]} | {r[3]:.2f} | {r[4]:.3f} | "
            f"{r[5]:.3f} | {r[6]:.3f} | {r[7]:.3f} | {r[8]:.1f} |"
            + ("" if r[9] == "ok" else f" {r[9]}")
        )

    for n in counts:
        for s in scales:
            P, alpha = reference_poses(n, np.random.default_rng(1))
            show(tilt_row(robot, P, alpha, s), "random")
    n = 12
    t0 = time.perf_counter()
    plan = plan_poses(robot, n, step=0.2, channels="imu")
    wall = time.perf_counter() - t0
    show(tilt_row(robot, plan.positions, np.zeros(n), 1.0), "D-optimal plan")
    for m in (n, 4 * n):
        P, alpha = reference_poses(m, np.random.default_rng(1))
        show(tilt_row(robot, P, alpha, 1.0), "random")
    print(f"\nIMU-alone plan ({wall:.1f} s): {plan.message}\n")


def target_table(robot, quick):
    seeds = range(3) if quick else range(8)
    head = (
        "seed",
        "twin tilt deg min",
        "max",
        "initial lengths only: max",
        "points and radii only: max",
        "nominal err",
        "IMU, mount known",
        "IMU, mount fitted: vs IMU",
        "vs platform",
        "positions + IMU: vs IMU",
        "vs platform",
    )
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for seed in seeds:
        r = target_row(robot, seed)
        print(f"| {r[0]} | " + " | ".join(f"{v:.3f}" for v in r[1:]) + " |")
    print()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer rows")
    ap.add_argument(
        "--tables", default="rigid,tilt,target", help="comma-separated: rigid, tilt, target"
    )
    args = ap.parse_args(argv)
    tables = {t.strip() for t in args.tables.split(",") if t.strip()}
    unknown = tables - {"rigid", "tilt", "target"}
    if unknown:
        ap.error(f"--tables: expected rigid, tilt or target, got {sorted(unknown)}")
    robot = ck.load_robot("cdsmg-b")
    print(
        f"machine: {platform.node()} {platform.processor() or platform.machine()}, "
        f"{os.cpu_count()} cpus, load {os.getloadavg()}"
    )
    t0 = time.perf_counter()
    if "rigid" in tables:
        rigid_tables(robot, args.quick)
    if "tilt" in tables:
        tilt_tables(robot, args.quick)
    if "target" in tables:
        target_table(robot, args.quick)
    print(f"wall {time.perf_counter() - t0:.0f} s; load after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
