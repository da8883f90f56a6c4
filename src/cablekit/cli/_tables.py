"""Human-readable CLI output: Rich tables with names and units, never a NumPy repr."""

from __future__ import annotations

import math
import sys

from rich.console import Console
from rich.table import Table
from rich.text import Text

__all__ = ["number", "console", "print_ik", "print_fk", "print_statics", "violation_line"]


NO_DRUM_RADIUS = (
    "drums and motors: not computed, the robot file gives no drum radius "
    "(cable_defaults.drum_radius or drums)"
)


def number(value, unit: str = "", digits: int = 6, *, infinite: str = "n/a") -> str:
    """``value`` as text with its unit; ``n/a`` for None or NaN, ``infinite`` for an
    infinity (``none`` for a limit that is not set); yes/no for bools."""
    if value is None:
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return f"{value}{' ' + unit if unit else ''}"
    v = float(value)
    if math.isinf(v):
        return infinite
    if not math.isfinite(v):
        return "n/a"
    return f"{v:.{digits}g}{' ' + unit if unit else ''}"


def console() -> Console:
    """A console on stdout; no markup or highlighting of the data (names are plain text)."""
    return Console(file=sys.stdout, highlight=False, markup=False, soft_wrap=False)


def _table(title: str, headers: list[str]) -> Table:
    t = Table(title=title, title_justify="left", show_edge=False, pad_edge=False)
    for i, h in enumerate(headers):
        t.add_column(h, justify="left" if i == 0 else "right")
    return t


def _names_table(title, first, names, columns) -> Table:
    """One row per name; ``columns`` is a list of (header, values, text for infinity)."""
    t = _table(title, [first] + [h for h, _, _ in columns])
    for i, n in enumerate(names):
        t.add_row(Text(str(n)), *[number(vals[i], infinite=inf) for _, vals, inf in columns])
    return t


def _facts(rows) -> Table:
    t = Table(show_header=False, show_edge=False, pad_edge=False, box=None)
    t.add_column("", justify="left")
    t.add_column("", justify="left")
    for label, value in rows:
        t.add_row(label, value if isinstance(value, str) else number(value))
    return t


def print_ik(rec: dict, robot) -> None:
    """One pose of ``cablekit ik``: branch and paid-out lengths per cable, drum and motor
    angles, and the verdict."""
    c = console()
    c.print(
        _names_table(
            "cables",
            "cable",
            robot.cable_names,
            [
                ("branch length (m)", rec["branch_lengths"], "n/a"),
                ("paid-out length (m)", rec["cable_lengths"], "n/a"),
            ],
        )
    )
    for title, first, names, key in (
        ("drums", "drum", robot.drum_names, "drum_angles"),
        ("motors", "motor", robot.motor_names, "motor_angles"),
    ):
        if key in rec:
            c.print(_names_table(title, first, names, [("angle (rad)", rec[key], "n/a")]))
    if "motor_angles" not in rec:
        c.print(Text(NO_DRUM_RADIUS))
    c.print(
        _facts(
            [
                ("status", rec["status"]),
                ("reachable", number(bool(rec["reachable"]))),
                ("reachability residual", number(rec["reachability_residual"], "m")),
                ("degenerate branch", number(bool(rec["degenerate"]))),
            ]
        )
    )


def print_fk(rec: dict, robot) -> None:
    """One solve of ``cablekit fk``: the pose with units and the verdict."""
    rows = [(f"{a}", number(v, "m")) for a, v in zip("xyz", rec["position"], strict=True)]
    if "alpha" in rec:
        rows.append(("alpha", number(rec["alpha"], "rad")))
    unit = rec.get("angle_unit", "rad")
    if "rpy" in rec:
        rows += [
            (a, number(v, unit)) for a, v in zip(("roll", "pitch", "yaw"), rec["rpy"], strict=True)
        ]
    if "euler" in rec:
        seq = rec["euler_sequence"]
        rows += [(f"{seq} angle {i + 1}", number(v, unit)) for i, v in enumerate(rec["euler"])]
    if "quaternion" in rec:
        rows += [(f"q{c}", number(v)) for c, v in zip("wxyz", rec["quaternion"], strict=True)]
    if "rotation" in rec and not any(k in rec for k in ("rpy", "euler", "quaternion")):
        rows += [
            (f"r{i + 1}{j + 1}", number(v))
            for i, row in enumerate(rec["rotation"])
            for j, v in enumerate(row)
        ]
    rows += [
        ("status", rec["status"]),
        ("converged", number(bool(rec["success"]))),
        ("residual", number(rec["residual"], "m")),
        ("iterations", number(int(rec["iterations"]))),
    ]
    if "tensions" in rec:
        # With elastic or catenary cables: the equilibrium's tensions, per cable.
        rows.append(("equilibrium residual", number(rec["equilibrium_residual"], "N")))
        names = getattr(robot, "cable_names", ())
        for i, (tb, ta) in enumerate(zip(rec["tensions"], rec["exit_tensions"], strict=True)):
            name = names[i] if i < len(names) else str(i)
            rows.append((f"tension {name}", f"{number(tb, 'N')} (exit {number(ta, 'N')})"))
    console().print(_facts(rows))


def violation_line(v: dict) -> str:
    """One violated bound in words; a non-finite value or limit is not printed as ``nan``."""
    what = {
        "tension_min": "tension below its minimum",
        "tension_max": "tension above its maximum",
        "motor_torque": "torque above its limit",
    }.get(v["kind"], v["kind"])
    unit = "N m" if v["kind"] == "motor_torque" else "N"
    who = "motor" if v["kind"] == "motor_torque" else "cable"
    value, limit = number(v.get("value"), unit), number(v.get("limit"), unit)
    tail = f": {value} vs limit {limit}" if "n/a" not in (value, limit) else ""
    return f"{who} {v['name']}: {what}{tail}"


def print_statics(rec: dict, robot) -> None:
    """One pose of ``cablekit statics``: tensions with their limits per cable, torques with
    their limits per motor, the verdict and the violated bounds."""
    c = console()
    lim = robot.tension_limits
    c.print(
        _names_table(
            "cables",
            "cable",
            robot.cable_names,
            [
                ("tension (N)", rec["tensions"], "n/a"),
                ("min (N)", lim[:, 0], "none"),
                ("max (N)", lim[:, 1], "none"),
            ],
        )
    )
    if rec["motor_torques"] is None:
        c.print(Text(NO_DRUM_RADIUS))
    else:
        c.print(
            _names_table(
                "motors",
                "motor",
                robot.motor_names,
                [
                    ("torque (N m)", rec["motor_torques"], "n/a"),
                    ("limit (N m)", robot.motor_torque_limit, "none"),
                ],
            )
        )
    c.print(
        _facts(
            [
                ("status", rec["status"]),
                ("feasible", number(bool(rec["feasible"]))),
                ("margin", number(rec["margin"], "N")),
                ("residual |W tau + w_e|", number(rec["residual"], "N, N m")),
                ("method", str(rec["method"])),
            ]
        )
    )
    for v in rec.get("violations", []):
        c.print(Text("violated: " + violation_line(v)))
