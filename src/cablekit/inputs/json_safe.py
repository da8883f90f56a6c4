"""JSON with a depth limit checked before parsing, no NaN or Infinity, integers within the
float range, no key twice in an object and no control characters in strings."""

from __future__ import annotations

import json
import re

from ..errors import InputFileError
from .text import FLOAT_MAX, MAX_INT_CHARS, field_path, line_column, printable, text_problem
from .yaml_safe import MAX_DEPTH

__all__ = ["parse_json"]


class _Bad:
    """A JSON value refused while parsing; reported with its field path after the parse."""

    __slots__ = ("reason",)

    def __init__(self, reason: str):
        self.reason = reason


_JSON_TOKENS = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"|[\[\]{}]')
_JSON_ESCAPES = re.compile(r"\\[ubf]")


def _json_depth(text: str, source, max_depth: int) -> None:
    depth = 0
    for m in _JSON_TOKENS.finditer(text):
        tok = m.group()
        if tok in "[{":
            depth += 1
            if depth > max_depth:
                line, col = line_column(text, m.start())
                raise InputFileError(
                    f"nested deeper than {max_depth} levels", source, line=line, column=col
                )
        elif tok in "]}":
            depth -= 1


def _json_int(s: str):
    if len(s) > MAX_INT_CHARS or abs(int(s)) > FLOAT_MAX:
        return _Bad(
            f"integer of {len(s.lstrip('-'))} digits is beyond the range of a float (about 1.8e308)"
        )
    return int(s)


def _json_constant(s: str):
    return _Bad(f"{s} is not a JSON number (give a finite number)")


def _json_object(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            return _Bad(f"duplicate key {printable(repr(k), 60)} in an object")
        out[k] = v
    return out


def _json_walk(value, labels: list, source, strings: bool) -> None:
    if isinstance(value, _Bad):
        raise InputFileError(value.reason, source, field=field_path(labels))
    if isinstance(value, dict):
        for k, v in value.items():
            if strings and text_problem(k):
                raise InputFileError(
                    f"{text_problem(k)} in a key", source, field=field_path(labels)
                )
            _json_walk(v, [*labels, k], source, strings)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _json_walk(v, [*labels, i], source, strings)
    elif strings and isinstance(value, str) and text_problem(value):
        raise InputFileError(f"{text_problem(value)} in a string", source, field=field_path(labels))


def parse_json(text: str, source: str | None = None, *, max_depth: int = MAX_DEPTH):
    """Parse JSON text: depth-limited, no NaN/Infinity, integers within the float range,
    no key twice in an object, no control characters or lone surrogates in strings.

    Parameters
    ----------
    text : str
        The JSON document.
    source : str, optional
        Where it came from, named in errors.
    max_depth : int
        Deepest nesting of arrays and objects accepted.

    Returns
    -------
    object
        The parsed document (dict, list, str, int, float, bool or None).

    Raises
    ------
    InputFileError
        With the line and column (syntax, depth) or the field path (values).
    """
    _json_depth(text, source, max_depth)
    try:
        data = json.loads(
            text,
            object_pairs_hook=_json_object,
            parse_int=_json_int,
            parse_constant=_json_constant,
        )
    except json.JSONDecodeError as exc:
        raise InputFileError(
            f"JSON syntax error: {exc.msg}", source, line=exc.lineno, column=exc.colno
        ) from None
    except RecursionError:  # pragma: no cover - the depth check comes first
        raise InputFileError(f"nested deeper than {max_depth} levels", source) from None
    # Markers and escaped control characters are rare: walk the document only for them.
    _json_walk(data, [], source, strings=_JSON_ESCAPES.search(text) is not None)
    return data
