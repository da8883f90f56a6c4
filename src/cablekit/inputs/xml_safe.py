"""XML documents (CASPR and WireX robot models) read with :mod:`defusedxml`.

The parser refuses every entity declaration (so no "billion laughs" bomb and no external
entity that reads a local file or a URL), never fetches a DTD (the ``<!DOCTYPE ... SYSTEM
"bodies.dtd">`` line of CASPR files is read and ignored), and bounds the nesting like the
YAML and JSON readers. Problems raise :class:`cablekit.errors.InputFileError` with the line
and column.
"""

from __future__ import annotations

from xml.etree.ElementTree import Element, ParseError

from ..errors import InputFileError
from .files import DOCUMENT_MAX_BYTES, read_text
from .text import printable, text_problem
from .yaml_safe import MAX_DEPTH

__all__ = ["parse_xml", "read_xml"]


def _check_tree(root: Element, source, max_depth: int) -> None:
    stack = [(root, 1)]
    while stack:
        el, depth = stack.pop()
        if depth > max_depth:
            raise InputFileError(f"elements nested deeper than {max_depth} levels", source)
        for key, value in el.attrib.items():
            bad = text_problem(value)
            if bad:
                raise InputFileError(
                    f"<{printable(el.tag, 40)}> attribute {printable(key, 40)!r} holds a {bad}",
                    source,
                )
        stack.extend((child, depth + 1) for child in el)


def parse_xml(text: str, source: str | None = None, *, max_depth: int = MAX_DEPTH) -> Element:
    """Parse XML text into an :class:`xml.etree.ElementTree.Element` tree, safely.

    Parameters
    ----------
    text : str
    source : str, optional
        The file, for messages.
    max_depth : int
        Most levels of nested elements.

    Raises
    ------
    InputFileError
        Malformed XML (with line and column), an entity declaration or reference, nesting
        too deep, or control characters in an attribute.
    """
    # defusedxml is a small pure-Python dependency of the core package (pyproject.toml).
    import defusedxml
    import defusedxml.ElementTree as DET

    try:
        root = DET.fromstring(text, forbid_dtd=False, forbid_entities=True, forbid_external=True)
    except ParseError as exc:
        line, column = getattr(exc, "position", (None, None))
        reason = str(exc).split(":")[0] if str(exc) else "malformed XML"
        raise InputFileError(
            f"malformed XML: {reason}",
            source,
            line=line,
            column=None if column is None else column + 1,
        ) from None
    except defusedxml.EntitiesForbidden as exc:
        raise InputFileError(
            f"the XML declares the entity {printable(exc.name, 40)!r}; entities are refused "
            "(they can expand without bound or read other files)",
            source,
        ) from None
    except defusedxml.DefusedXmlException as exc:
        raise InputFileError(f"unsafe XML refused: {printable(str(exc), 120)}", source) from None
    _check_tree(root, source, max_depth)
    return root


def read_xml(path, *, what: str = "XML file", max_bytes: int | None = None) -> Element:
    """Read and parse an XML file (regular files only, within the document size limit).

    Parameters
    ----------
    path : path-like
    what : str
        What the file is, for messages (``"CASPR bodies file"``).
    max_bytes : int, optional
        Size limit (bytes); default :data:`~cablekit.inputs.DOCUMENT_MAX_BYTES`.

    Returns
    -------
    xml.etree.ElementTree.Element
        The root element (see :func:`parse_xml` for the parser's rules).
    """
    text = read_text(path, what=what, max_bytes=max_bytes, default=DOCUMENT_MAX_BYTES)
    return parse_xml(text, printable(path, 300))
