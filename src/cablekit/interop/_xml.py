"""Small helpers shared by the XML importers: element paths, numbers and vectors."""

from __future__ import annotations

import math
from xml.etree.ElementTree import Element

from ..errors import InputFileError
from ..inputs import printable


class XmlProblem:
    """Raise :class:`InputFileError` naming the file and the element."""

    def __init__(self, source: str):
        self.source = source

    def __call__(self, where: str, reason: str) -> InputFileError:
        return InputFileError(reason, self.source, field=where)


def element_label(el: Element, *keys: str) -> str:
    """``<tag name="...">``: the element with the first identifying attribute it has."""
    for k in keys or ("name", "id", "num"):
        if k in el.attrib:
            return f"<{printable(el.tag, 40)} {k}={printable(el.attrib[k], 60)!r}>"
    return f"<{printable(el.tag, 40)}>"


def number(text, where: str, what: str, err: XmlProblem, *, finite: bool = True) -> float:
    """A number written in an element or attribute (MATLAB's ``Inf`` and ``NaN`` refused)."""
    if text is None or not str(text).strip():
        raise err(where, f"missing {what}: expected a number")
    s = str(text).strip()
    try:
        v = float(s)
    except ValueError:
        raise err(where, f"{what}: expected a number, got {printable(s, 40)!r}") from None
    if finite and not math.isfinite(v):
        raise err(where, f"{what}: expected a finite number, got {printable(s, 40)!r}")
    return v


def vector(text, n: int, where: str, what: str, err: XmlProblem) -> list[float]:
    """``n`` numbers separated by spaces (CASPR's ``"0.0 1.5 2.0"``)."""
    parts = str(text or "").split()
    if len(parts) != n:
        raise err(
            where, f"{what}: expected {n} numbers, got {len(parts)} ({printable(text, 60)!r})"
        )
    return [number(p, where, what, err) for p in parts]


def child(el: Element, tag: str, where: str, err: XmlProblem, *, required: bool = True):
    """The first child ``<tag>`` of ``el`` (an error naming ``where`` when it is missing)."""
    c = el.find(tag)
    if c is None and required:
        raise err(where, f"missing <{tag}>")
    return c


def attr_number(el: Element, key: str, where: str, err: XmlProblem, default=None):
    """Attribute ``key`` of ``el`` as a number; ``default`` when absent (None: required)."""
    if key not in el.attrib:
        if default is None:
            raise err(where, f"missing attribute {key!r}")
        return default
    return number(el.attrib[key], where, f"attribute {key!r}", err)
