"""cablekit's elastic simulation against MuJoCo on the exported models.

Runs :func:`cablekit.interop.mujoco_sim.compare_simulation` on

- ``cdsmg-b`` along the paper's reference trajectory (70 s, design section 9), and
- the spatial example (``spatial-8``, with 40 N s cable damping) along a rest-to-rest tour
  that moves and turns the platform (12 s, ``tests/test_interop_mujoco.spatial_tour``),

prints the agreement and the wall-clock times as a table (with the machine and its load)
and, with ``--figures DIR``, writes one figure per run (position difference, tilt, pulley
angle). ``docs/interop.md`` shows the figures and the table of this script.

    python benchmarks/bench_mujoco.py --figures docs/figures
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figures", type=Path, help="folder for the PNG figures")
    ap.add_argument("--duration", type=float, default=None, help="shorten every run (s)")
    ap.add_argument("--runs", default="cdsmg-b,spatial-8", help="which runs (comma-separated)")
    args = ap.parse_args(argv)

    import cablekit as ck
    from cablekit.interop.mujoco_sim import compare_simulation
    from cablekit.trajectory import reference_trajectory
    from test_interop_mujoco import damped_spatial_8, spatial_tour

    wanted = {r.strip() for r in args.runs.split(",") if r.strip()}
    runs = []
    if "cdsmg-b" in wanted:
        b = ck.load_robot("cdsmg-b")
        cmp = compare_simulation(b, reference_trajectory(), duration=args.duration)
        runs.append(("cdsmg-b, reference trajectory", "interop-cdsmg-b.png", cmp))
    if "spatial-8" in wanted:
        s = damped_spatial_8()
        cmp = compare_simulation(s, spatial_tour(s), duration=args.duration)
        runs.append(("spatial-8, tour with orientation", "interop-spatial-8.png", cmp))

    import mujoco

    print(
        f"machine: {platform.machine()} {platform.processor() or ''} {os.cpu_count()} cores; "
        f"load average {os.getloadavg()}; mujoco {mujoco.__version__}"
    )
    head = (
        "run",
        "T (s)",
        "dt (s)",
        "max |dP| (m)",
        "max d tilt (deg)",
        "max d rpy (deg)",
        "max d alpha (deg)",
        "max d tau (N)",
        "max tilt (deg)",
        "cablekit (s)",
        "MuJoCo (s)",
    )
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for name, _, c in runs:
        s = c.summary()
        row = (
            name,
            f"{s['duration_s']:.0f}",
            f"{s['dt_s']:.3g}",
            f"{s['max_position_error_m']:.2g}",
            f"{s['max_tilt_error_deg']:.2g}",
            f"{s['max_rpy_error_deg']:.2g}",
            f"{s['max_alpha_error_deg']:.2g}",
            f"{s['max_tension_error_N']:.2g}",
            f"{s['max_tilt_deg']:.3g}",
            f"{s['wall_s_cablekit']:.2f}",
            f"{s['wall_s_mujoco']:.1f}",
        )
        print("| " + " | ".join(row) + " |")
    if args.figures is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from cablekit.fileio import temp_name

        args.figures.mkdir(parents=True, exist_ok=True)
        for _, fname, c in runs:
            fig = c.plot()
            target = args.figures / fname
            tmp = args.figures / temp_name(fname, ".png")
            fig.savefig(tmp, dpi=72)  # whole, then renamed over this script's own figure
            os.replace(tmp, target)
            plt.close(fig)
            print(f"wrote {target}")
    bad = [n for n, _, c in runs if not np.isfinite(c.max_position_error)]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
