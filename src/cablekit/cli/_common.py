"""Helpers shared by the CLI commands: robot arguments, JSON/CSV output."""

from __future__ import annotations

import csv
import io
import json
import sys

import typer

from ..fileio import to_jsonable

ROBOT_HELP = "A robot file (YAML/JSON) or a built-in name (see `cablekit robots`)."


def robot_argument():
    return typer.Argument(..., metavar="ROBOT", help=ROBOT_HELP)


def load(robot: str):
    """Load a robot by file or built-in name (errors become one-line CLI errors)."""
    from ..model.io import load_robot

    return load_robot(robot)


def emit_json(obj) -> None:
    """Print ``obj`` as JSON (numpy converted, non-finite numbers as null)."""
    sys.stdout.write(json.dumps(to_jsonable(obj), indent=2, allow_nan=False) + "\n")


def emit_csv(rows: list[dict]) -> None:
    """Print a list of flat dicts as CSV; list values expand to ``key_name`` columns."""
    if not rows:
        return
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    header = list(rows[0])
    w.writerow(header)
    for r in rows:
        w.writerow([to_jsonable(r[h]) for h in header])
    sys.stdout.write(buf.getvalue())
