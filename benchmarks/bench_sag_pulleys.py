"""Sagging cables over swivel exit pulleys: what the pairing changes, and its cost per pose.

Run:  python benchmarks/bench_sag_pulleys.py [--quick]

The IPAnema-size example over 0.06 m exit pulleys (examples/robots/ipanema-8-pulleys.yaml:
the exits, anchors and cables of ipanema-8.yaml). On a grid of its workspace box (1 m;
2 m with --quick), at each position's equilibrium under each model:

- both (the catenary over the pulleys) against pulley-only (the elastic cable over the
  pulleys: no sag) and against sag-only (the catenary from the fixed exit points,
  ipanema-8.yaml): the unstretched lengths, the anchor tensions;
- how far the tangent points move and the wraps change against the straight pulleys'
  (the sagging cable leaves the wheel along its own exit-end tangent);
- the fixed-point iterations.

Then the cost per pose of ``cable_statics`` and of ``sag_inverse_kinematics`` at given
tensions for the catenary with and without the pulleys, in this run (best of 3 after a
warm-up; the machine and its load printed with the tables).
"""

from __future__ import annotations

import argparse
import os
import platform
from pathlib import Path

import numpy as np

import cablekit as ck
from _timing import best
from cablekit.kernels.catenary_pulley import solve_routed_catenary
from cablekit.kernels.pulley import exit_pulley_geometry

ROBOTS = Path(__file__).resolve().parents[1] / "examples" / "robots"


def grid(robot, step):
    b = robot.workspace_bounds
    axes = [np.arange(lo, hi + 1e-9, step) for lo, hi in b]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a coarser grid, fewer poses")
    args = ap.parse_args(argv)
    both_r = ck.load_robot(ROBOTS / "ipanema-8-pulleys.yaml")
    sag_r = ck.load_robot(ROBOTS / "ipanema-8.yaml")
    G = grid(both_r, 2.0 if args.quick else 1.0)
    both = ck.cable_statics(both_r, G)
    pul = ck.cable_statics(both_r, G, cable_model="elastic")
    sag = ck.cable_statics(sag_r, G)
    ok = (both.status == "ok") & (pul.status == "ok") & (sag.status == "ok")
    B = G[:, None, :] + both_r.anchors
    w = both_r.linear_density * float(np.linalg.norm(both_r.gravity))
    T = np.where(both.tensions > 0, both.tensions, both_r.tension_limits[:, 0])
    rc = solve_routed_catenary(
        B,
        both_r.exit_points,
        both_r.exit_pulley_axis,
        both_r.exit_pulley_radius,
        [0.0, 0.0, 1.0],
        T,
        w[None],
        both_r.stiffness[None],
    )
    g = exit_pulley_geometry(
        B, both_r.exit_points, both_r.exit_pulley_axis, both_r.exit_pulley_radius
    )
    load = os.getloadavg()
    print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs, {platform.python_version()}")
    print(f"load average: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print()
    counts = dict(zip(*np.unique(both.status, return_counts=True), strict=True))
    print(f"grid: {len(G)} positions, {int(ok.sum())} ok under all three; both: {counts}")
    print("| quantity | median | largest |")
    print("|---|---|---|")
    rows = (
        ("L0, both - pulley-only (mm)", 1e3 * (both.unstretched_lengths - pul.unstretched_lengths)),
        ("L0, both - sag-only (mm)", 1e3 * (both.unstretched_lengths - sag.unstretched_lengths)),
        ("anchor tension, both - pulley-only (N)", both.tensions - pul.tensions),
        ("anchor tension, both - sag-only (N)", both.tensions - sag.tensions),
        ("tangent point, moved by the sag (mm)",
         1e3 * np.linalg.norm(rc.tangent_points - g.tangent_points, axis=-1)),
        ("wrap, both - straight pulleys (deg)", np.degrees(rc.wrap - g.wrap)),
    )  # fmt: skip
    for name, v in rows:
        v = v[ok]
        print(f"| {name} | {np.median(v):.2f} | {v.flat[np.argmax(np.abs(v))]:.2f} |")
    print(
        f"| fixed-point iterations (statics) | {np.median(both.iterations[ok]):.0f} | "
        f"{both.iterations[ok].max()} |"
    )
    print(
        f"| tangent-point iterations (from the straight pulleys) | "
        f"{np.median(rc.iterations[ok]):.0f} | {rc.iterations[ok].max()} |"
    )

    rng = np.random.default_rng(0)
    b = both_r.workspace_bounds
    N = 50 if args.quick else 200
    P = rng.uniform(b[:, 0], b[:, 1], (N, 3))
    Tq = ck.solve_tensions(both_r, P).tensions
    Tq = np.where(Tq > 0, Tq, both_r.tension_limits[:, 0])
    out = []
    for label, r in (("sag-only", sag_r), ("both", both_r)):
        for what, fn in (
            ("cable_statics (QP)", lambda r=r: ck.cable_statics(r, P)),
            ("sag_inverse_kinematics, given tensions",
             lambda r=r: ck.sag_inverse_kinematics(r, P, tensions=Tq)),
        ):  # fmt: skip
            t, med, _ = best(fn, 2 if args.quick else 3)
            out.append((what, label, 1e6 * t / N, 1e6 * med / N))
    load = os.getloadavg()
    print()
    print(f"load average: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}; {N} poses")
    print("| analysis | cables | best (µs/pose) | median (µs/pose) |")
    print("|---|---|---|---|")
    for what, label, t, med in out:
        print(f"| {what} | {label} | {t:.0f} | {med:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
