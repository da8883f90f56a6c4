"""Safe reading of every input file: one policy for robot files, waypoints, tables, design
spaces and saved workspaces.

Every file cablekit reads goes through this module:

- **Regular files only.** The path is checked with :func:`os.stat` before it is opened, so
  a FIFO, a device, a socket or a folder is refused at once without being opened for
  reading; the file is then opened non-blocking and checked again with :func:`os.fstat`,
  so a file swapped for a FIFO in between cannot block the read either.
- **A size limit**: :data:`DOCUMENT_MAX_BYTES` for YAML/JSON documents (robot files, design
  spaces, waypoint files), :data:`DATA_MAX_BYTES` for tables and archives; the keyword
  ``max_bytes`` or the environment variable :data:`MAX_BYTES_ENV` overrides it.
- **Paths** are ``str`` or path-like (anything else is an :class:`InputError`, not a
  ``TypeError``); a NUL character, a file name too long for the system and every other
  ``OSError`` become a one-line message.
- **Text is UTF-8** (a byte-order mark is allowed); a NUL byte or an undecodable byte is an
  error that gives its line and column.
- **YAML** is read with a safe subset of PyYAML's safe loader: no explicit tags (``!!int``,
  ``!!timestamp``, ``!!python/...``, ``!local``), no implicit dates (``2021-02-30`` is text),
  nesting at most :data:`MAX_DEPTH` levels, and aliases (``*name``) that repeat at most
  :data:`MAX_ALIAS_NODES` nodes in all (a recursive alias is refused). Floats follow YAML
  1.2 (``1e5`` is a number) and a key given twice in one mapping is an error.
- **JSON** is read with the same depth limit (checked before parsing, so no
  ``RecursionError``); ``NaN`` and ``Infinity`` are not JSON numbers and are refused.
- **Integers beyond the range of a float** (about 1.8e308, and so Python's 4,300-digit limit
  too) are refused with the field path: every number cablekit reads becomes a float.
- **XML** (CASPR and WireX models) is read with ``defusedxml``: no entity declarations (no
  expansion bombs, no external entities), no DTD fetched, the same depth limit.
- **Strings** hold no control characters other than tab, line feed and carriage return,
  and no lone surrogates.

Every problem raises :class:`cablekit.errors.InputFileError`, whose message names the file,
the field (inside a document), the reason and the line and column where known. Callers that
report problems their own way (the robot loader) read its ``field`` and ``detail``.
"""

from __future__ import annotations

from .files import (
    DATA_MAX_BYTES,
    DOCUMENT_MAX_BYTES,
    MAX_BYTES_ENV,
    decode_text,
    input_limit,
    input_path,
    open_input,
    path_kind,
    read_bytes,
    read_text,
)
from .json_safe import parse_json
from .text import printable, text_problem
from .xml_safe import parse_xml, read_xml
from .yaml_safe import MAX_ALIAS_NODES, MAX_DEPTH, dump_yaml, parse_yaml

__all__ = [
    "DATA_MAX_BYTES",
    "DOCUMENT_MAX_BYTES",
    "MAX_ALIAS_NODES",
    "MAX_BYTES_ENV",
    "MAX_DEPTH",
    "decode_text",
    "dump_yaml",
    "input_limit",
    "input_path",
    "open_input",
    "parse_json",
    "parse_xml",
    "parse_yaml",
    "path_kind",
    "printable",
    "read_bytes",
    "read_document",
    "read_json",
    "read_text",
    "read_xml",
    "read_yaml",
    "text_problem",
]


def read_yaml(path, *, what: str = "YAML file", max_bytes: int | None = None):
    """Read and parse a YAML file (see :func:`parse_yaml`).

    Parameters
    ----------
    path : str or path-like
        A YAML file.
    what : str
        What the file is, named in errors.
    max_bytes : int, optional
        Size limit (bytes) (:func:`cablekit.inputs.files.input_limit`).

    Returns
    -------
    object
        The parsed document (None for an empty one).
    """
    text = read_text(path, what=what, max_bytes=max_bytes, default=DOCUMENT_MAX_BYTES)
    return parse_yaml(text, printable(path, 300))


def read_json(
    path, *, what: str = "JSON file", max_bytes: int | None = None, default=DOCUMENT_MAX_BYTES
):
    """Read and parse a JSON file (see :func:`parse_json`).

    Parameters
    ----------
    path : str or path-like
        A JSON file.
    what : str
        What the file is, named in errors.
    max_bytes : int, optional
        Size limit (bytes) (:func:`cablekit.inputs.files.input_limit`).
    default : int
        The limit without ``max_bytes`` and without the environment variable (bytes).

    Returns
    -------
    object
        The parsed document.
    """
    text = read_text(path, what=what, max_bytes=max_bytes, default=default)
    return parse_json(text, printable(path, 300))


def read_document(path, *, what: str = "document", max_bytes: int | None = None):
    """Read a YAML or JSON document: JSON for a ``.json`` suffix, YAML otherwise.

    Parameters
    ----------
    path : str or path-like
        A ``.json`` file, or a YAML file.
    what : str
        What the file is, named in errors.
    max_bytes : int, optional
        Size limit (bytes) (:func:`cablekit.inputs.files.input_limit`).

    Returns
    -------
    object
        The parsed document.
    """
    p = input_path(path, what)
    if p.suffix.lower() == ".json":
        return read_json(p, what=what, max_bytes=max_bytes)
    return read_yaml(p, what=what, max_bytes=max_bytes)
