"""Cost per pose of swivel pulleys at the exits against straight cables, in one run.

Run:  python benchmarks/bench_pulleys.py [--quick]

The 8-cable spatial example robot (examples/robots/spatial-8.yaml), straight and with a
0.05 m swivel pulley at every exit; poses uniform in its workspace box with small random
orientations (seeded). Rows: inverse kinematics and solve_tensions (the minimum-norm QP) on
the NumPy and the compiled paths of both robots, and the workspace kernels (wrench-feasible
positions with their capacity margins, and the mask alone) of both robots: spatial-8
(hyperplane shifting, 6 x 8) and cdsmg-b (the vertex test, 7 x 7; 0.03 m pulleys under a
top frame). Each time is the best of several repeats after a warm-up (which compiles or
loads the kernels); the machine and its load are printed with the table, and the ratio of
each pulley row to its straight row.
"""

from __future__ import annotations

import argparse
import os
import platform
from pathlib import Path

import numpy as np

import cablekit as ck
from _timing import best
from cablekit.model.compile import compile_spec
from cablekit.model.io import parse_spec, yaml_load

ROBOT = Path(__file__).resolve().parents[1] / "examples" / "robots" / "spatial-8.yaml"


def robots():
    data = yaml_load(ROBOT.read_text())
    straight = compile_spec(parse_spec(data))
    data["cable_defaults"]["exit_pulley"] = {"radius": 0.05, "axis": [0.0, 0.0, -1.0]}
    for c in data["cables"][4:]:
        c["exit_pulley"] = {"radius": 0.05, "axis": [0.0, 0.0, 1.0]}
    return straight, compile_spec(parse_spec(data))


def cdsmg_robots():
    from cablekit.model import builtin_text

    data = yaml_load(builtin_text("cdsmg-b"))
    straight = compile_spec(parse_spec(data))
    data["cable_defaults"]["exit_pulley"] = {"radius": 0.03, "axis": [0.0, 0.0, -1.0]}
    return straight, compile_spec(parse_spec(data))


def workspace_rows(n, repeat, rng):
    """Throughput of evaluate_positions, straight against pulleys, both robots."""
    from cablekit.workspace import build_problem, evaluate_positions

    box = np.array([[-5.0, -5, -5, -0.5, -0.5, -0.5], [5.0, 5, 5, 0.5, 0.5, 0.5]])
    out = []
    for name, pair, kw in (
        ("spatial-8", robots(), {"wrench_box": box}),
        ("cdsmg-b", cdsmg_robots(), {}),
    ):
        b = pair[0].workspace_bounds
        P = rng.uniform(b[:, 0], b[:, 1], (n, 3))
        for margins in (True, False):
            fn = f"workspace {name}" + ("" if margins else " (mask)")
            for label, robot in zip(("straight, numba", "pulleys, numba"), pair, strict=True):
                pr = build_problem(robot, **kw)
                t, med, _ = best(
                    lambda q=pr, m=margins, x=P: evaluate_positions(q, x, margins=m), repeat
                )
                out.append((fn, label, n, t, med))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small batches, one repeat")
    args = ap.parse_args(argv)
    # The NumPy tension solve runs HiGHS or an active set per pose (ms): few poses.
    n_ik, n_st = (2_000, 200) if args.quick else (100_000, 500)
    n_nb, n_ws = (2_000, 5_000) if args.quick else (20_000, 100_000)
    repeat = 1 if args.quick else 3
    straight, pulleys = robots()
    rng = np.random.default_rng(1)
    b = straight.workspace_bounds
    p = rng.uniform(b[:, 0], b[:, 1], (n_ik, 3))
    rpy = rng.uniform(-0.1, 0.1, (n_ik, 3))
    rows = []
    ps, rs = p[:n_st], rpy[:n_st]
    for label, robot, backend in (
        ("straight, numpy", straight, "numpy"),
        ("pulleys, numpy", pulleys, "numpy"),
    ):
        t, med, _ = best(
            lambda r=robot, k=backend: ck.inverse_kinematics(r, p, rpy=rpy, backend=k), repeat
        )
        rows.append(("inverse_kinematics", label, n_ik, t, med))
        t, med, _ = best(
            lambda r=robot, k=backend: ck.solve_tensions(r, ps, rpy=rs, backend=k), repeat
        )
        rows.append(("solve_tensions (qp)", label, n_st, t, med))
    # The compiled tension solves, on more poses.
    pn, rn = p[:n_nb], rpy[:n_nb]
    for label, robot in (("straight, numba", straight), ("pulleys, numba", pulleys)):
        t, med, _ = best(
            lambda r=robot: ck.inverse_kinematics(r, p, rpy=rpy, backend="numba"), repeat
        )
        rows.append(("inverse_kinematics", label, n_ik, t, med))
        t, med, _ = best(lambda r=robot: ck.solve_tensions(r, pn, rpy=rn, backend="numba"), repeat)
        rows.append(("solve_tensions (qp)", label, n_nb, t, med))
    rows += workspace_rows(n_ws, repeat, rng)
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}")
    print(f"load average (1, 5, 15 min): {os.getloadavg()}")
    print(
        f"{'function':28s} {'robot, path':18s} {'poses':>8s} {'us/pose':>9s} {'median':>9s} "
        f"{'x straight':>10s}"
    )
    base = {}
    for fn, label, n, t, med in rows:
        kind, path = label.split(", ")
        if kind == "straight":
            base[fn, path] = t / n
        ratio = (t / n) / base[fn, path] if kind == "pulleys" and (fn, path) in base else None
        extra = f"{ratio:10.2f}" if ratio is not None else f"{'':10s}"
        print(f"{fn:28s} {label:18s} {n:8d} {1e6 * t / n:9.3f} {1e6 * med / n:9.3f} {extra}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
