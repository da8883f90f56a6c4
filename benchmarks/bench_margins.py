"""Mask-only workspace evaluation (``margins=False``) against the full margins, for square
and redundant robots: prints a table.

    python benchmarks/bench_margins.py                 # this tree
    python benchmarks/bench_margins.py OLD_SRC ...     # also other trees (before / after)

Each tree (a ``src`` folder) is timed in its own child process; the trees take turns, three
rounds, and each number is the best of its rounds (the load of a shared machine changes
from minute to minute). Per robot, a grid of its workspace box (or of its frame) at the step
shown, the wrench set shown, ``margins=True`` and ``margins=False``; wall time and the process's
CPU time (all threads), after one warm-up run (which compiles or loads the kernels).
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

FRAME8 = [-2.0, 2.0, -1.5, 1.5, 0.0, 3.0]
CASES = [
    # robot, step (m), wrench box half-widths [fx fy fz mx my mz] (N, N m) or None,
    # grid box (None: the robot's workspace box)
    ("cdsmg-b", 0.1, None, None),
    ("cdsmg-a", 0.05, None, None),
    ("examples/robots/spatial-8.yaml", 0.05, [5, 5, 5, 0.5, 0.5, 0.5], None),
    ("examples/robots/spatial-8.yaml", 0.05, [40, 40, 40, 4, 4, 4], FRAME8),
    ("examples/robots/spatial-16.yaml", 0.3, [5, 5, 5, 0.5, 0.5, 0.5], None),
]

CHILD = r"""
import json, sys, time
import numpy as np
import cablekit as ck
from cablekit.workspace import evaluate_workspace

out = []
for name, step, half, bounds in json.loads(sys.argv[1]):
    robot = ck.load_robot(name)
    box = None if half is None else np.array([[-h for h in half], half], dtype=float)
    row = {"robot": robot.name + ("" if bounds is None else " (frame)"),
           "cables": robot.n_cables, "step": step}
    for margins in (True, False):
        def run():
            return evaluate_workspace(
                robot, bounds=bounds, step=step, wrench_box=box, margins=margins
            )
        ws = run()  # compiles, or loads the cache, on the first call
        t, c = time.perf_counter(), time.process_time()
        ws = run()
        key = "margins" if margins else "mask"
        row[key] = time.perf_counter() - t
        row[key + "_cpu"] = time.process_time() - c
        row["points"] = ws.grid.size
        row["method"] = ws.method
        row["inside"] = ws.fraction
    out.append(row)
print(json.dumps(out))
"""


def run_tree(src: Path) -> list[dict]:
    env = dict(os.environ, PYTHONPATH=str(src))
    res = subprocess.run(
        [sys.executable, "-c", CHILD, json.dumps(CASES)],
        env=env,
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    )
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    trees = [Path(p).resolve() for p in sys.argv[1:]] + [ROOT / "src"]
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores")
    print(f"load average before: {os.getloadavg()}")
    best: dict = {}
    for _ in range(3):
        for src in trees:
            for r in run_tree(src):
                b = best.setdefault((str(src), r["robot"]), dict(r))
                for k in ("margins", "mask", "margins_cpu", "mask_cpu"):
                    b[k] = min(b[k], r[k])
    head = (
        f"{'tree':<24} {'robot':<17} {'m':>3} {'method':<19} {'points':>8} {'inside':>6} "
        f"{'margins s':>9} {'mask s':>7} {'(cpu s)':>15} {'ratio':>5}"
    )
    print(head)
    print("-" * len(head))
    for (src, _), r in best.items():
        cpu = f"{r['margins_cpu']:.3f}/{r['mask_cpu']:.3f}"
        print(
            f"{src[-24:]:<24} {r['robot']:<17} {r['cables']:>3} {r['method']:<19} "
            f"{r['points']:>8,} {100 * r['inside']:>5.1f}% {r['margins']:>9.3f} "
            f"{r['mask']:>7.3f} {cpu:>15} {r['margins'] / r['mask']:>5.2f}"
        )
    print(f"load average after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
