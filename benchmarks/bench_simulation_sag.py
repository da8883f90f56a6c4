"""The elastic simulation with straight and with catenary cables on ipanema-8, without and
with exit pulleys (ipanema-8-pulleys), in one run.

Run:  python benchmarks/bench_simulation_sag.py [--quick]

examples/robots/ipanema-8.yaml (16 m x 11 m x 5 m, 8 cables of 0.064 kg/m, EA = 1e6 N),
with a cable damping of 200 N s: a 4-s point-to-point move (rest to rest, quintic) from
(0, 0, 2.5) to (2, 1, 2.0) m, pre-tension compensated under each model; the same move on
examples/robots/ipanema-8-pulleys.yaml (the same robot over 0.06 m swivel exit pulleys).
Printed:

- the cost per simulated second of the compiled integrator (``SimulationResult.wall_s``
  over the simulated time) and of the whole call (the drive, its pre-tension under the
  model, the start equilibrium and the modes included), best of 3 after a warm-up (which
  compiles or loads the kernels);
- the sag of a hanging platform: at the rigid lengths of a pose (``pretension=False``), how
  much lower the platform sits on catenary cables than on straight ones (the runs' last
  recorded positions, both at rest there).

The machine and its load are printed with the tables.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

import cablekit as ck
from cablekit.simulation import simulate
from cablekit.trajectory import Trajectory

ROBOT = Path(__file__).resolve().parents[1] / "examples" / "robots" / "ipanema-8.yaml"
PULLEYS = ROBOT.with_name("ipanema-8-pulleys.yaml")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one repeat, a 1-s move")
    args = ap.parse_args(argv)
    robot = ck.load_robot(ROBOT).replace(damping=np.full(8, 200.0))
    routed = ck.load_robot(PULLEYS).replace(damping=np.full(8, 200.0))
    T = 1.0 if args.quick else 4.0
    traj = Trajectory.from_waypoints([0.0, T], [[0.0, 0.0, 2.5, 0.0], [2.0, 1.0, 2.0, 0.0]])
    repeat = 1 if args.quick else 3
    load = os.getloadavg()
    rows = []
    cases = [
        ("ipanema-8", robot, "straight"),
        ("ipanema-8", robot, "catenary"),
        ("ipanema-8-pulleys", routed, "straight"),
        ("ipanema-8-pulleys", routed, "catenary"),
    ]
    for name, r, cm in cases:
        simulate(r, traj, cable_model=cm)  # compile or load the kernels
        best = None
        for _ in range(repeat):
            t0 = time.perf_counter()
            res = simulate(r, traj, cable_model=cm)
            total = time.perf_counter() - t0
            if best is None or res.wall_s < best[0].wall_s:
                best = (res, total)
        res, total = best
        span = res.t[-1] - res.t[0]
        err = np.abs(res.position - res.reference_position).max()
        rows.append((name, cm, res, total, span, err))
    print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs, {platform.python_version()}")
    print(f"load average: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print()
    print(f"{T:g}-s move, best of {repeat}:")
    print(
        "| robot | cable model | status | step | RK4 steps | kernel per simulated s | whole "
        "call per simulated s | largest tracking error |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, cm, res, total, span, err in rows:
        print(
            f"| {name} | {cm} | {res.status} | {1e3 * res.dt:.3g} ms | {res.steps} | "
            f"{1e3 * res.wall_s / span:.1f} ms | {1e3 * total / span:.0f} ms | "
            f"{1e3 * err:.3f} mm |"
        )
    for a, b, what in ((0, 1, "catenary / straight"), (2, 3, "catenary / straight, pulleys"),
                       (1, 3, "catenary, pulleys / without")):  # fmt: skip
        ratio = rows[b][2].wall_s / rows[a][2].wall_s
        print(f"kernel, {what}: {ratio:.1f} (per step: "
              f"{ratio * rows[a][2].steps / rows[b][2].steps:.1f})")  # fmt: skip
    print()
    print("hanging platform at the rigid lengths (pretension=False), 0.2 s at rest:")
    print("| pose (m) | z, straight (m) | z, catenary (m) | lower by (mm) | tilt (deg) |")
    print("|---|---|---|---|---|")
    for pose in ([0.0, 0.0, 2.5], [3.0, 1.5, 2.0], [-5.0, 3.0, 1.5], [0.0, 0.0, 3.8]):
        hold = Trajectory.from_waypoints([0.0, 0.2], [pose + [0.0], pose + [0.0]])
        out = [
            simulate(robot, hold, cable_model=cm, pretension=False)
            for cm in ("straight", "catenary")
        ]
        z = [o.position[-1, 2] for o in out]
        tilt = np.degrees(out[1].initial_equilibrium.tilt)
        print(
            f"| {tuple(pose)} | {z[0]:.5f} | {z[1]:.5f} | {1e3 * (z[0] - z[1]):.1f} | {tilt:.3f} |"
        )
    load = os.getloadavg()
    print(f"load average after: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
