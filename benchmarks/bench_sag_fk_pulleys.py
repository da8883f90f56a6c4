"""Cost per pose of forward kinematics with sagging cables over exit pulleys.

Run:  python benchmarks/bench_sag_fk_pulleys.py [--quick]

The IPAnema-size example without pulleys (examples/robots/ipanema-8.yaml) and over 0.06 m
swivel exit pulleys (examples/robots/ipanema-8-pulleys.yaml), at the same poses uniform in
the workspace box with small random orientations: the motor angles of each pose's
equilibrium under the model (from ``cable_statics``, counted from the home pose under that
model), then ``forward_kinematics(robot, motor_angles, cable_model=...)`` in one batch.
Printed: time per pose (best of the repeats after a warm-up), the Newton iterations in all
(median, largest), the outer iterations on the tangent points, the statuses and the largest
pose error against the poses given, with the machine and its load.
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
from cablekit.sag_forward_pulleys import pulley_newton
from cablekit.transmission import motor_angles_from_drum_angles

ROBOTS = Path(__file__).resolve().parents[1] / "examples" / "robots"


def _angles(robot, cm, P, rpy):
    if cm == "straight":
        return ck.inverse_kinematics(robot, P, rpy=rpy).motor_angles, P
    st = ck.cable_statics(robot, P, rpy=rpy, cable_model=cm)
    rho = paid_out_lengths(robot, st.unstretched_lengths)
    drums = (rho - home_paid_out(robot, cm))[:, robot.branch_of_drum] / robot.drum_radius
    keep = st.status == "ok"
    return motor_angles_from_drum_angles(robot, drums)[keep], P[keep]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer poses and repeats")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    plain = ck.load_robot(ROBOTS / "ipanema-8.yaml")
    routed = ck.load_robot(ROBOTS / "ipanema-8-pulleys.yaml")
    b = routed.workspace_bounds
    N = 40 if args.quick else 200
    repeat = 2 if args.quick else 3
    centre = 0.5 * (b[:, 0] + b[:, 1])
    P = centre + rng.uniform(-0.35, 0.35, (N, 3)) * (b[:, 1] - b[:, 0])
    rpy = rng.uniform(-0.05, 0.05, (N, 3))
    rows = []
    for label, robot, cm in (
        ("ipanema-8, catenary", plain, "catenary"),
        ("ipanema-8-pulleys, straight", routed, "straight"),
        ("ipanema-8-pulleys, elastic", routed, "elastic"),
        ("ipanema-8-pulleys, catenary", routed, "catenary"),
    ):
        theta, Pc = _angles(robot, cm, P, rpy)
        out = {}

        def run(cm=cm, theta=theta, out=out, robot=robot):
            out["fk"] = ck.forward_kinematics(robot, theta, cable_model=cm)

        t, med, _ = best(run, repeat)
        fk = out["fk"]
        n = len(theta)
        outer = "-"
        if robot.has_exit_pulleys and cm != "straight":
            # The outer iterations of the same solves, from the straight-cable start.
            rho = paid_out_lengths(robot, fk.unstretched_lengths)
            s = ck.sag_forward_kinematics(robot, rho, cable_model="straight")
            o = pulley_newton(robot, cm, rho, s.position, s.rotation, s.alpha,
                              np.zeros(n), None, None, 50)["outer_iterations"]  # fmt: skip
            outer = f"{int(np.median(o))}, {int(o.max())}"
        labels, counts = np.unique(fk.status, return_counts=True)
        rows.append(
            (
                label,
                n,
                1e3 * t / n,
                1e3 * med / n,
                f"{int(np.median(fk.iterations))}, {int(fk.iterations.max())}",
                outer,
                ", ".join(f"{c} {lab}" for lab, c in zip(labels, counts, strict=True)),
                float(np.abs(fk.position - Pc).max()),
            )
        )
    print(f"machine: {platform.machine()} {os.cpu_count()} cores, load {os.getloadavg()}")
    print(
        "| robot, cable model | poses | ms/pose (best) | ms/pose (median) | Newton iterations "
        "(median, max) | tangent-point iterations (median, max) | statuses | largest pose "
        "error (m) |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for label, n, t, med, it, outer, st, err in rows:
        print(f"| {label} | {n} | {t:.2f} | {med:.2f} | {it} | {outer} | {st} | {err:.1e} |")
    print(f"load after: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
