"""Draw docs/figures/catenary.png: the sagging cables of docs/cable-models.md.

Left, the IPAnema-size example (examples/robots/ipanema-8.yaml) at one pose, each cable in
its vertical plane: the catenary of the equilibrium (:func:`cablekit.cable_statics`) drawn
as its sag below the chord, magnified, against the distance along the chord. Right, one
15 m cable's end forces: the tension along it, from the exit A to the anchor B. Every point
comes from cablekit's own catenary (:func:`cablekit.kernels.catenary.catenary_shape`).

Usage: python scripts/figure_sag.py [OUT.png]  (needs the ``plot`` extra)
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import cablekit as ck  # noqa: E402
from cablekit.fileio import temp_name  # noqa: E402
from cablekit.kernels.catenary import catenary_shape  # noqa: E402
from cablekit.sag import cable_geometry  # noqa: E402

ROBOT = Path(__file__).resolve().parents[1] / "examples" / "robots" / "ipanema-8.yaml"


def main(out: str) -> None:
    robot = ck.load_robot(ROBOT)
    p = np.array([3.0, 1.5, 2.0])
    res = ck.cable_statics(robot, p, cable_model="catenary")
    x, z, _, _ = cable_geometry(robot, p)
    w = 0.064 * 9.81
    EA = robot.stiffness
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.4), width_ratios=[1.4, 1])
    for i, name in enumerate(robot.cable_names):
        s, xs, zs = catenary_shape(
            res.horizontal_forces[i], res.vertical_forces[i], res.unstretched_lengths[i], w,
            EA[i], n=201,
        )  # fmt: skip
        chord = np.hypot(x[i], z[i])
        along = (xs * x[i] + zs * z[i]) / chord
        below = (xs * z[i] - zs * x[i]) / chord  # distance below the chord (m)
        ax.plot(along, 1e3 * below, label=f"cable {name}: {res.tensions[i]:.0f} N at B")
    ax.set_xlabel("distance along the chord from the exit A (m)")
    ax.set_ylabel("sag below the chord (mm)")
    ax.set_title(f"ipanema-8 at P = {p.tolist()} m: catenary cables")
    ax.legend(fontsize="x-small", ncol=2)
    ax.grid(alpha=0.3)
    # One long cable, the tension along it.
    i = int(np.argmax(res.unstretched_lengths))
    s, xs, zs = catenary_shape(
        res.horizontal_forces[i], res.vertical_forces[i], res.unstretched_lengths[i], w, EA[i],
        n=201,
    )  # fmt: skip
    Vs = res.vertical_forces[i] - w * (res.unstretched_lengths[i] - s)
    ax2.plot(s, np.hypot(res.horizontal_forces[i], Vs), color="C3")
    ax2.set_xlabel("unstretched length from the exit A, s (m)")
    ax2.set_ylabel("tension (N)")
    ax2.set_title(
        f"cable {robot.cable_names[i]}: T_A = {res.exit_tensions[i]:.1f} N, "
        f"T_B = {res.tensions[i]:.1f} N"
    )
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    target = Path(out)
    tmp = target.parent / temp_name(target.name, ".png")
    fig.savefig(tmp, dpi=110)  # whole, then renamed over this script's own figure
    os.replace(tmp, target)
    plt.close(fig)
    print(f"wrote {target}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/figures/catenary.png")
