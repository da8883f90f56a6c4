"""Cost per pose of the straight, elastic and catenary cable models, and what sag changes.

Run:  python benchmarks/bench_cable_models.py [--quick] [--src OTHER/src ...]

``--src`` runs the script again on other source trees, one after another in this run, each in
a fresh process (this tree first), so that a change is measured before and after on the same
machine at the same load.

The IPAnema-size example (examples/robots/ipanema-8.yaml: 16 m x 11 m x 5 m frame, 8 cables
of 0.064 kg/m, EA = 1e6 N). Rows, for each model in one run:

- inverse kinematics at given tensions (the straight model's minimum-norm tensions):
  ``inverse_kinematics`` (straight), ``sag_inverse_kinematics`` (elastic, catenary);
- statics: ``cable_statics`` (the catenary's fixed point of the tension distribution);
- the workspace test at positions: ``sag_feasibility`` (straight, the catenary's
  approximate test and its exact local solve), and the compiled straight-cable
  ``evaluate_points`` for reference;
- the grid workspace: ``evaluate_workspace`` on a 0.5 m grid of the workspace box (mask,
  reasons and tension margin) with straight cables (the compiled kernels) and with
  catenary cables (``sag_solve`` approximate and exact), per grid point.

Then, on a grid of the workspace box: the length change of the sag (mm), the tension
change, and how often the approximate test disagrees with the exact one. Each time is the
best of several repeats after a warm-up; the machine and its load are printed with the
tables.
"""

from __future__ import annotations

import argparse
import os
import platform
from pathlib import Path

import numpy as np

import cablekit as ck
from _timing import best, per_tree
from cablekit.workspace import evaluate_points, evaluate_workspace
from cablekit.workspace.sag import sag_feasibility

ROBOT = Path(__file__).resolve().parents[1] / "examples" / "robots" / "ipanema-8.yaml"


def grid(robot, step):
    b = robot.workspace_bounds
    axes = [np.arange(lo, hi + 1e-9, step) for lo, hi in b]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def main(argv=None) -> int:
    if per_tree(__file__, argv):
        return 0
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer poses and repeats")
    ap.add_argument(
        "--only",
        choices=("statics",),
        help="only the statics rows (to compare source trees quickly with --src)",
    )
    args = ap.parse_args(argv)
    robot = ck.load_robot(ROBOT)
    rng = np.random.default_rng(0)
    b = robot.workspace_bounds
    N = 200 if args.quick else 1000
    P = rng.uniform(b[:, 0], b[:, 1], (N, 3))
    repeat = 2 if args.quick else 3
    T = ck.solve_tensions(robot, P).tensions
    T = np.where(T > 0, T, robot.tension_limits[:, 0])
    Pw = P[: N // 5]

    rows = []

    def row(what, model, n, fn):
        t, med, cpu = best(fn, repeat)
        rows.append((what, model, n, 1e6 * t / n, 1e6 * med / n))

    def report():
        load = os.getloadavg()
        print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs, {platform.python_version()}")
        print(f"load average: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
        print()
        print("| analysis | cable model | poses | best (µs/pose) | median (µs/pose) |")
        print("|---|---|---|---|---|")
        for what, model, n, t, med in rows:
            print(f"| {what} | {model} | {n} | {t:.1f} | {med:.1f} |")

    for cm in ("straight", "elastic", "catenary"):
        row("statics (QP)", cm, N, lambda cm=cm: ck.cable_statics(robot, P, cable_model=cm))
    if args.only == "statics":
        report()
        return 0
    row("inverse kinematics", "straight", N, lambda: ck.inverse_kinematics(robot, P))
    for cm in ("elastic", "catenary"):
        row(
            "inverse kinematics",
            cm,
            N,
            lambda cm=cm: ck.sag_inverse_kinematics(robot, P, tensions=T, cable_model=cm),
        )
    # The robot's file says catenary; the compiled straight test on a straight copy.
    straight = robot.replace(cable_model="straight")
    row("workspace, compiled", "straight", N, lambda: evaluate_points(straight, P))
    row(
        "workspace test",
        "straight",
        len(Pw),
        lambda: sag_feasibility(robot, Pw, cable_model="straight"),
    )
    row("workspace test, approximate", "catenary", len(Pw), lambda: sag_feasibility(robot, Pw))
    row(
        "workspace test, exact",
        "catenary",
        len(Pw),
        lambda: sag_feasibility(robot, Pw, solve="exact"),
    )

    # The grid workspace, chunked like any grid (mask, reasons, tension margin).
    step = 1.0 if args.quick else 0.5
    n_grid = evaluate_workspace(straight, step=step, margins=False, progress=False).total_count
    for cm, solve in (("straight", None), ("catenary", "approximate"), ("catenary", "exact")):
        row(
            "grid workspace" + ("" if solve is None else f", {solve}"),
            cm,
            n_grid,
            lambda cm=cm, solve=solve: evaluate_workspace(
                robot, step=step, margins=False, cable_model=cm, sag_solve=solve, progress=False
            ),
        )
    report()

    # What sag changes, on a grid of the workspace box.
    G = grid(robot, 2.0 if args.quick else 1.0)
    st = ck.cable_statics(robot, G, cable_model="straight")
    el = ck.cable_statics(robot, G, cable_model="elastic")
    cat = ck.cable_statics(robot, G, cable_model="catenary")
    both = (st.status == "ok") & np.isin(cat.status, ["ok", "out-of-bounds"])
    d_chord = 1e3 * (cat.unstretched_lengths - cat.straight_lengths)[both]
    d_el = 1e3 * (cat.unstretched_lengths - el.unstretched_lengths)[both]
    dt = (cat.tensions - st.tensions)[both]
    de = (cat.exit_tensions - cat.tensions)[both]
    print()
    print(f"grid: {len(G)} positions, {int(both.sum())} with both equilibria")
    print("| quantity | median | largest |")
    print("|---|---|---|")
    for name, v in (
        ("L0 (catenary) - straight length (mm)", d_chord),
        ("L0 (catenary) - L0 (elastic) (mm)", d_el),
        ("anchor tension, catenary - straight (N)", dt),
        ("exit tension - anchor tension (N)", de),
    ):
        print(f"| {name} | {np.median(v):.2f} | {v.flat[np.argmax(np.abs(v))]:.2f} |")
    print(
        f"| fixed-point iterations | {np.median(cat.iterations[both]):.0f} | "
        f"{cat.iterations[both].max()} |"
    )
    print(
        f"statuses (catenary): {dict(zip(*np.unique(cat.status, return_counts=True), strict=True))}"
    )

    print()
    print(
        "| wrench set | straight feasible | approximate | exact | approx. != exact | "
        "straight != exact |"
    )
    print("|---|---|---|---|---|---|")
    for label, box in (("gravity", None), ("gravity + 100 N force box", [100, 100, 100, 0, 0, 0])):
        s = sag_feasibility(robot, G, cable_model="straight", wrench_box=box)
        a = sag_feasibility(robot, G, wrench_box=box)
        e = sag_feasibility(robot, G, solve="exact", wrench_box=box)
        print(
            f"| {label} | {int(s.feasible.sum())} | {int(a.feasible.sum())} | "
            f"{int(e.feasible.sum())} | {int((a.feasible != e.feasible).sum())} | "
            f"{int((s.feasible != e.feasible).sum())} |"
        )

    # The grid workspace with sag on the 1 m grid: the approximate test against the exact
    # one, the verdicts and the tension margins (N) where both are inside.
    print()
    print(
        "| grid workspace (1 m) | straight inside | approximate | exact | approx. != exact | "
        "tension margin, approx. - exact: median, largest (N) |"
    )
    print("|---|---|---|---|---|---|")
    for label, box in (("gravity", None), ("gravity + 100 N force box", [100, 100, 100, 0, 0, 0])):
        wb = None if box is None else np.array([-np.array(box, float), box])
        s, a, e = (
            evaluate_workspace(
                robot, step=1.0, cable_model=cm, sag_solve=solve, wrench_box=wb, progress=False
            )
            for cm, solve in (
                ("straight", None),
                ("catenary", "approximate"),
                ("catenary", "exact"),
            )
        )
        both = a.mask & e.mask
        d = a.tension_margin[both].astype(float) - e.tension_margin[both]
        print(
            f"| {label} | {s.feasible_count} | {a.feasible_count} | {e.feasible_count} | "
            f"{int((a.mask != e.mask).sum())} | {np.median(d):.1f}, "
            f"{d.flat[np.argmax(np.abs(d))]:.1f} |"
        )
    load = os.getloadavg()
    print(f"load average after: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
