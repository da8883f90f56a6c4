"""Text safety for what cablekit reads and shows: control characters, names, printable
values and field paths in messages."""

from __future__ import annotations

import re
import sys
import unicodedata

__all__ = ["printable", "text_problem"]

FLOAT_MAX = sys.float_info.max
MAX_INT_CHARS = 330  # an integer literal longer than this is beyond the float range anyway

# Control characters other than tab, LF and CR, and lone surrogates: never text.
_BAD_TEXT = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f\ud800-\udfff]")
# In names also: line breaks, tabs and invisible format characters (bidi, zero-width).
_NAME_CATEGORIES = ("Cc", "Cf", "Cs", "Zl", "Zp")
_SHOW_CATEGORIES = ("Cc", "Cf", "Cs", "Zl", "Zp", "Co", "Cn")


def text_problem(text: str, *, name: bool = False) -> str | None:
    """What makes ``text`` unsafe to read back or print, or None.

    Parameters
    ----------
    text : str
    name : bool
        A name (of a robot, a cable, a motor, ...): also no line breaks, tabs or invisible
        format characters (zero-width and bidirectional marks), which would let a name
        change what a terminal, a log or a written file shows.

    Returns
    -------
    str or None
        E.g. ``'control character U+001B'``.
    """
    if name:
        for c in text:
            cat = unicodedata.category(c)
            if cat in _NAME_CATEGORIES:
                return f"{_category_word(cat)} U+{ord(c):04X}"
        return None
    m = _BAD_TEXT.search(text)
    if m is None:
        return None
    c = m.group()
    return f"{_category_word(unicodedata.category(c))} U+{ord(c):04X}"


def _category_word(cat: str) -> str:
    return {
        "Cc": "control character",
        "Cf": "invisible format character",
        "Cs": "lone surrogate",
        "Zl": "line separator",
        "Zp": "paragraph separator",
    }.get(cat, "character")


def printable(text, limit: int | None = None) -> str:
    """``text`` with control, format and unassigned characters shown as escapes.

    For putting user-given text (a file name, a value) into a message: a terminal escape
    sequence in it is shown as ``\\x1b]0;...``, not obeyed.

    Parameters
    ----------
    text : object
        Converted with ``str``.
    limit : int, optional
        Longer results are cut and end with an ellipsis.
    """
    s = str(text)
    out = []
    for c in s:
        if unicodedata.category(c) in _SHOW_CATEGORIES:
            o = ord(c)
            out.append(
                f"\\x{o:02x}" if o < 0x100 else f"\\u{o:04x}" if o < 0x10000 else f"\\U{o:08x}"
            )
        else:
            out.append(c)
    s = "".join(out)
    if limit is not None and len(s) > limit:
        s = s[: max(limit - 1, 0)] + "…"
    return s


def line_column(buf, pos: int) -> tuple[int, int]:
    nl = b"\n" if isinstance(buf, bytes) else "\n"
    line = buf.count(nl, 0, pos) + 1
    return line, pos - (buf.rfind(nl, 0, pos) + 1) + 1


KEY = object()
"""Path label of a mapping key (a problem inside a key, not a value)."""


def field_path(labels) -> str:
    out = ""
    for item in labels:
        if item is None:
            continue
        if item is KEY:
            out += " (a key)"
        elif isinstance(item, int):
            out += f"[{item}]"
        else:
            out += ("." if out else "") + printable(item, 40)
    return out if len(out) <= 120 else out[:119] + "…"
