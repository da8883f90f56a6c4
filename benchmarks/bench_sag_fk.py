"""Cost per pose of forward kinematics with straight, elastic and catenary cables.

Run:  python benchmarks/bench_sag_fk.py [--quick]

The IPAnema-size example (examples/robots/ipanema-8.yaml: 8 cables of 0.064 kg/m, EA = 1e6
N), at poses uniform in its workspace box with small random orientations: the motor angles
of each pose's equilibrium under each model (from ``cable_statics``, counted from the home
pose under that model), then ``forward_kinematics(robot, motor_angles, cable_model=...)``
in one batch. Printed: time per pose (best of the repeats after a warm-up), the Newton
iterations (median, largest), the statuses and the largest pose error against the poses
given, with the machine and its load.
"""

from __future__ import annotations

import argparse
import os
import platform
from pathlib import Path

import numpy as np

import cablekit as ck
from _timing import best
from cablekit.kinematics import paid_out_lengths
from cablekit.sag_forward import home_paid_out
from cablekit.transmission import motor_angles_from_drum_angles

ROBOT = Path(__file__).resolve().parents[1] / "examples" / "robots" / "ipanema-8.yaml"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer poses and repeats")
    args = ap.parse_args(argv)
    robot = ck.load_robot(ROBOT)
    rng = np.random.default_rng(0)
    b = robot.workspace_bounds
    N = 40 if args.quick else 200
    repeat = 2 if args.quick else 3
    centre = 0.5 * (b[:, 0] + b[:, 1])
    P = centre + rng.uniform(-0.35, 0.35, (N, 3)) * (b[:, 1] - b[:, 0])
    rpy = rng.uniform(-0.05, 0.05, (N, 3))
    rows = []
    for cm in ("straight", "elastic", "catenary"):
        if cm == "straight":
            theta = ck.inverse_kinematics(robot, P, rpy=rpy).motor_angles
        else:
            st = ck.cable_statics(robot, P, rpy=rpy, cable_model=cm)
            rho = paid_out_lengths(robot, st.unstretched_lengths)
            drums = (rho - home_paid_out(robot, cm))[:, robot.branch_of_drum] / robot.drum_radius
            theta = motor_angles_from_drum_angles(robot, drums)
            keep = st.status == "ok"
            theta, Pc = theta[keep], P[keep]
        Pc = P if cm == "straight" else Pc
        out = {}

        def run(cm=cm, theta=theta, out=out):
            out["fk"] = ck.forward_kinematics(robot, theta, cable_model=cm)

        t, med, cpu = best(run, repeat)
        fk = out["fk"]
        n = len(theta)
        err = float(np.abs(fk.position - Pc).max())
        labels, counts = np.unique(fk.status, return_counts=True)
        rows.append(
            (
                cm,
                n,
                1e3 * t / n,
                1e3 * med / n,
                int(np.median(fk.iterations)),
                int(fk.iterations.max()),
                ", ".join(f"{c} {lab}" for lab, c in zip(labels, counts, strict=True)),
                err,
            )
        )
    print(f"machine: {platform.machine()} {os.cpu_count()} cores, load {os.getloadavg()}")
    print(
        "| cable model | poses | ms/pose (best) | ms/pose (median) | iterations (median, max) "
        "| statuses | largest pose error (m) |"
    )
    print("|---|---|---|---|---|---|---|")
    for cm, n, t, med, it_med, it_max, st, err in rows:
        print(f"| {cm} | {n} | {t:.2f} | {med:.2f} | {it_med}, {it_max} | {st} | {err:.1e} |")
    print(f"load after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
