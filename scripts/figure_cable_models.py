"""Draw docs/figures/exit-pulley.png: the swivel pulley model of docs/cable-models.md.

Left, the wheel's plane (axes e and u from the exit point A): the cable arrives along the
swivel axis u, wraps over the wheel by the wrap angle beta from A to the tangent point T and
leaves along the free segment to the anchor B. Right, the view down the swivel axis: the
wheel's plane turned by the swivel angle gamma from the reference direction n0. Every point
is computed by cablekit's own geometry (:func:`cablekit.kernels.pulley.exit_pulley_geometry`).

Usage: python scripts/figure_cable_models.py [OUT.png]  (needs the ``plot`` extra)
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cablekit.fileio import temp_name  # noqa: E402
from cablekit.kernels.pulley import exit_pulley_geometry, reference_directions  # noqa: E402


def main(out: str) -> None:
    r = 1.0
    u = np.array([0.0, 0.0, 1.0])
    n0 = reference_directions(u[None])[0]
    gamma = np.deg2rad(35.0)
    e = np.cos(gamma) * n0 + np.sin(gamma) * np.cross(u, n0)
    B = 4.2 * e - 1.6 * u  # the anchor, below and beside the wheel
    g = exit_pulley_geometry(B[None], np.zeros((1, 3)), u[None], np.array([r]))
    T, C, beta = g.tangent_points[0], g.centers[0], g.wrap[0]

    def plane(x):  # coordinates along e and u
        return np.array([x @ e, x @ u])

    fig, (ax, top) = plt.subplots(1, 2, figsize=(10, 4.6), width_ratios=[1.5, 1])
    s = np.linspace(0, 2 * np.pi, 200)
    c = plane(C)
    ax.plot(c[0] + r * np.cos(s), c[1] + r * np.sin(s), color="0.6", lw=1)
    ax.plot([0, 0], [-2.2, 0], color="C0", lw=2.5, label="cable from the winch")
    arc = np.linspace(0.0, beta, 100)
    wrapped = c[:, None] + r * np.array([-np.cos(arc), np.sin(arc)])
    ax.plot(*wrapped, color="C3", lw=2.5, label=f"wrapped arc r beta (beta = {beta:.2f} rad)")
    t, b = plane(T), plane(B)
    ax.plot([t[0], b[0]], [t[1], b[1]], color="C2", lw=2.5, label="free segment T -> B")
    for name, xy, off in (("A", (0, 0), (-0.35, 0.0)), ("C", c, (0.1, -0.3)), ("T", t, (0.1, 0.1)),
                          ("B", b, (0.1, 0.05))):  # fmt: skip
        ax.plot(*xy, "ko", ms=4)
        ax.annotate(name, xy, xytext=(xy[0] + off[0], xy[1] + off[1]), fontsize=12)
    ax.annotate("", xy=(0, 0.9), xytext=(0, -0.2), arrowprops={"arrowstyle": "->", "lw": 1.5})
    ax.text(-0.3, 0.6, "u", fontsize=12)
    ax.annotate("", xy=(1.0, -0.35), xytext=(0, -0.35), arrowprops={"arrowstyle": "->"})
    ax.text(0.45, -0.6, "e", fontsize=12)
    ax.plot([c[0], t[0]], [c[1], t[1]], "k:", lw=1)
    ax.plot([c[0], 0], [c[1], 0], "k:", lw=1)
    ax.set_aspect("equal")
    ax.set_xlim(-1.2, 4.8)
    ax.set_ylim(-2.3, 1.6)
    ax.set_xlabel("along e (m)")
    ax.set_ylabel("along u (m)")
    ax.set_title("the wheel's plane (holds the anchor B)")
    ax.legend(loc="upper right", fontsize="small")

    # Down the swivel axis: u points out of the page.
    v = np.cross(u, n0)
    ax2 = top
    ax2.annotate("", xy=(1.2, 0), xytext=(0, 0), arrowprops={"arrowstyle": "->", "color": "0.4"})
    ax2.text(1.25, -0.05, "n0", fontsize=12, color="0.4")
    ee = np.array([e @ n0, e @ v])
    ax2.annotate("", xy=tuple(1.2 * ee), xytext=(0, 0), arrowprops={"arrowstyle": "->"})
    ax2.text(*(1.28 * ee), "e", fontsize=12)
    bb = np.array([B @ n0, B @ v])
    ax2.plot([0, bb[0]], [0, bb[1]], color="C2", lw=1, ls="--")
    ax2.plot(*bb, "ko", ms=4)
    ax2.text(bb[0] + 0.05, bb[1], "B (projected)", fontsize=10)
    a = np.linspace(0, gamma, 50)
    ax2.plot(0.6 * np.cos(a), 0.6 * np.sin(a), "k", lw=1)
    ax2.text(0.68 * np.cos(gamma / 2), 0.68 * np.sin(gamma / 2), "gamma", fontsize=11)
    wheel = np.array([[0, 0], 2 * r * ee])
    ax2.plot(*wheel.T, color="C3", lw=4, alpha=0.5, label="the wheel, seen edge-on")
    ax2.plot(0, 0, "ko", ms=4)
    ax2.text(-0.3, -0.25, "A, u out of the page", fontsize=9)
    ax2.set_aspect("equal")
    ax2.set_xlim(-0.6, 4.0)
    ax2.set_ylim(-0.6, 3.0)
    ax2.set_title("down the swivel axis: swivel angle gamma")
    ax2.legend(loc="upper right", fontsize="small")
    fig.tight_layout()
    target = Path(out)
    tmp = target.parent / temp_name(target.name, ".png")
    fig.savefig(tmp, dpi=110)  # whole, then renamed over this script's own figure
    os.replace(tmp, target)
    plt.close(fig)
    print(f"wrote {target}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/figures/exit-pulley.png")
