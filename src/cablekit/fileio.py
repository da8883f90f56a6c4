"""Atomic file output and small table readers shared by the CLI and the result objects.

Every file cablekit writes goes through :func:`atomic_write` (or :func:`atomic_path`): the
content is written to a temporary file in the same folder and renamed over the target, so
an interrupted run never leaves a half-written file that looks whole.
"""

from __future__ import annotations

import contextlib
import csv
import io
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from .errors import InputError
from .inputs import DATA_MAX_BYTES, input_path, printable, read_text, text_problem

__all__ = ["atomic_write", "atomic_path", "csv_header", "read_csv_table", "to_jsonable"]


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path next to ``path``; rename it over ``path`` on success.

    On an exception the temporary file is removed and the target is left untouched.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(
        prefix=f".{path.name}.", suffix=suffix if suffix is not None else ".part", dir=path.parent
    )
    os.close(fd)
    # mkstemp creates the file private (0600); outputs follow the umask like any other file.
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write(path, data: str | bytes) -> Path:
    """Write text or bytes to ``path`` atomically; return the path."""
    with atomic_path(path) as tmp:
        if isinstance(data, bytes):
            tmp.write_bytes(data)
        else:
            tmp.write_text(data, encoding="utf-8")
    return Path(path)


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
    """The header row of a CSV file (stripped names; empty for an empty file)."""
    rows, _ = _csv_rows(path)
    return [c.strip() for c in rows[0][1]] if rows else []


def to_jsonable(obj):
    """Convert numpy scalars/arrays (recursively) to JSON types; non-finite floats -> None."""
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.bool_ | bool):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating | float):
        v = float(obj)
        return v if math.isfinite(v) else None
    if isinstance(obj, np.str_):
        return str(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj
