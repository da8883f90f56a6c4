"""Numeric CSV tables with a header row (motor logs, waypoints, positions, trajectories),
read with the checks of :mod:`cablekit.inputs.files` (regular files within the size limit,
UTF-8 text); errors name the file, the line and the column.
"""

from __future__ import annotations

import csv
import io
import math

import numpy as np

from ..errors import InputError
from .files import DATA_MAX_BYTES, input_path, read_text
from .text import printable, text_problem

__all__ = ["read_csv_table", "csv_header"]


def read_csv_table(
    path, *, required=(), optional=(), any_of=None, ignore=()
) -> dict[str, np.ndarray]:
    """Read a numeric CSV file with a header row into columns.

    Parameters
    ----------
    path : path-like
    required : sequence of str
        Columns that must be present.
    optional : sequence of str
        Columns that may be present; any other column is an error.
    any_of : bool, optional
        When true, accept any other column name too (tables whose columns are named after
        the robot's motors or branches); every column must still be numeric.
    ignore : sequence of str
        Columns that may be present and are skipped unread (e.g. the status columns of a
        table written by another command).

    Returns
    -------
    dict of str -> ndarray (n,)

    Raises
    ------
    InputError
        Naming the file, the row and the column of the first problem.
    """
    rows, path = _csv_rows(path)
    if not rows:
        raise InputError(f"{path}: empty file, expected a header row")
    header = [h.strip() for h in rows[0][1]]
    allowed = set(required) | set(optional) | set(ignore)
    for h in header:
        if any_of is None and h not in allowed:
            raise InputError(
                f"{path}: unknown column {h!r}; expected {list(required)}"
                + (f" and optionally {list(optional)}" if optional else "")
            )
    if len(set(header)) != len(header):
        raise InputError(f"{path}: duplicate column names in the header {header}")
    missing = [c for c in required if c not in header]
    if missing:
        raise InputError(f"{path}: missing column(s) {missing}; the header is {header}")
    if len(rows) < 2:
        raise InputError(f"{path}: no data rows after the header")
    skip = set(ignore) - set(required) - set(optional)
    cols: dict[str, list[float]] = {h: [] for h in header}
    for n, r in rows[1:]:
        if len(r) != len(header):
            raise InputError(f"{path}: line {n} has {len(r)} fields, the header has {len(header)}")
        for h, c in zip(header, r, strict=True):
            if h in skip:
                continue
            try:
                v = float(c)
            except ValueError:
                raise InputError(
                    f"{path}: line {n}, column {h!r}: not a number: {printable(repr(c), 40)}"
                ) from None
            if not math.isfinite(v):
                raise InputError(
                    f"{path}: line {n}, column {h!r}: expected a finite number, got "
                    f"{printable(repr(c), 40)}"
                )
            cols[h].append(v)
    return {h: np.asarray(v) for h, v in cols.items() if h not in skip}


def _csv_rows(path) -> tuple[list[tuple[int, list[str]]], str]:
    """The non-blank rows of a CSV file, each with its line number, read with
    :func:`cablekit.inputs.read_text`; and the file's name for messages."""
    path = input_path(path, "table")
    source = printable(path, 300)
    text = read_text(path, what="table", default=DATA_MAX_BYTES)
    bad = text_problem(text)
    if bad:
        raise InputError(f"{source}: a {bad} in the table: expected numbers and names")
    rows = []
    reader = csv.reader(io.StringIO(text))
    try:
        for r in reader:
            if r and any(c.strip() for c in r):
                rows.append((reader.line_num, r))
    except csv.Error as exc:  # a field over the csv module's limit, a stray quote
        raise InputError(f"{source}: line {reader.line_num}: not a CSV table: {exc}") from None
    return rows, source


def csv_header(path) -> list[str]:
    """The header row of a CSV file (stripped names; empty for an empty file).

    Parameters
    ----------
    path : path-like
        A CSV file.

    Returns
    -------
    list of str
    """
    rows, _ = _csv_rows(path)
    return [c.strip() for c in rows[0][1]] if rows else []
