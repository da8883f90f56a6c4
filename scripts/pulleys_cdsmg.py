"""cdsmg-b over swivel pulleys at its exits: how much the workspace and the self-check
tensions change (the table of docs/cable-models.md).

cdsmg-b (the paper's arrangement B) with a pulley of radius ``--radius`` (default 0.025 m)
at each of its seven exits on the top of the frame (z = 3 m), in two routings: the cable
arriving from a winch above down into the wheel (axis -z: it wraps little, by the angle
between the vertical and the branch) and from a winch at the foot of the frame's post up
into it (axis +z: it turns over the wheel by nearly pi). Columns: the wrench-feasible
workspace's volume (the paper's wrench set: the weight and gamma in [-0.5, 0.5] N m, full
model) on a grid of ``--step`` (default 0.05 m, the reproduction's), and the tensions of
the design's self-check (the home pose, gamma = +0.5 N m) with their largest change.

Usage: python scripts/pulleys_cdsmg.py [--radius R] [--step S]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

import cablekit as ck
from cablekit.model import builtin_text
from cablekit.model.compile import compile_spec
from cablekit.model.io import parse_spec, yaml_load
from cablekit.workspace import evaluate_workspace


def variants(radius: float):
    data = yaml_load(builtin_text("cdsmg-b"))
    out = [("straight", compile_spec(parse_spec(data)))]
    for label, z in (("from above (axis -z)", -1.0), ("from below (axis +z)", 1.0)):
        data["cable_defaults"]["exit_pulley"] = {"radius": radius, "axis": [0.0, 0.0, z]}
        out.append((label, compile_spec(parse_spec(data))))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--radius", type=float, default=0.025, help="pulley radius (m)")
    ap.add_argument("--step", type=float, default=0.05, help="grid step (m)")
    args = ap.parse_args(argv)
    rows = []
    for label, robot in variants(args.radius):
        t0 = time.perf_counter()
        ws = evaluate_workspace(robot, step=args.step, progress=False)
        dt = time.perf_counter() - t0
        res = ck.solve_tensions(robot, robot.home_position, gamma=0.5)
        g = ck.exit_pulley_geometry(robot, robot.home_position)
        rows.append((label, ws.volume_m3, res.tensions, res.feasible, g.wrap, dt))
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}")
    print(f"load average (1, 5, 15 min): {os.getloadavg()}")
    print(f"cdsmg-b, exit pulleys of radius {args.radius} m, grid step {args.step} m")
    v0, t0 = rows[0][1], rows[0][2]
    print(
        f"{'routing':22s} {'WFW (m^3)':>10s} {'change':>8s}  "
        f"{'self-check tensions (N)':48s} {'max change (N)':>14s} {'wrap at home (deg)':>20s}"
    )
    for label, vol, tau, feasible, wrap, _ in rows:
        ch = f"{100 * (vol - v0) / v0:+7.2f}%"
        tens = " ".join(f"{x:6.2f}" for x in tau) + ("" if feasible else " (infeasible)")
        wr = f"{np.degrees(wrap).min():5.1f} - {np.degrees(wrap).max():5.1f}"
        print(
            f"{label:22s} {vol:10.4f} {ch:>8s}  {tens:48s} {np.abs(tau - t0).max():14.3f} {wr:>20s}"
        )
    print("evaluation times (s): " + ", ".join(f"{r[0]}: {r[5]:.1f}" for r in rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
