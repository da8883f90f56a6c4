"""Cost per pose of swivel pulleys at the exits against straight cables, in one run.

Run:  python benchmarks/bench_pulleys.py [--quick]

The 8-cable spatial example robot (examples/robots/spatial-8.yaml), straight and with a
0.05 m swivel pulley at every exit; poses uniform in its workspace box with small random
orientations (seeded). Rows: inverse kinematics and solve_tensions (the minimum-norm QP) on
the NumPy path for both, and the compiled path of the straight robot for reference (robots
with exit pulleys use the NumPy path). Each time is the best of several repeats after a
warm-up; the machine and its load are printed with the table.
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small batches, one repeat")
    args = ap.parse_args(argv)
    # The NumPy tension solve runs HiGHS or an active set per pose (ms): few poses.
    n_ik, n_st = (2_000, 200) if args.quick else (100_000, 500)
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
        ("straight, numba", straight, "numba"),
    ):
        t, med, _ = best(
            lambda r=robot, k=backend: ck.inverse_kinematics(r, p, rpy=rpy, backend=k), repeat
        )
        rows.append(("inverse_kinematics", label, n_ik, t, med))
        t, med, _ = best(
            lambda r=robot, k=backend: ck.solve_tensions(r, ps, rpy=rs, backend=k), repeat
        )
        rows.append(("solve_tensions (qp)", label, n_st, t, med))
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, {platform.python_version()}")
    print(f"load average (1, 5, 15 min): {os.getloadavg()}")
    print(f"{'function':22s} {'robot, path':18s} {'poses':>8s} {'us/pose':>9s} {'median':>9s}")
    for fn, label, n, t, med in rows:
        print(f"{fn:22s} {label:18s} {n:8d} {1e6 * t / n:9.3f} {1e6 * med / n:9.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
