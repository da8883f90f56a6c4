"""Opening input files: paths, file kinds, size limits and UTF-8 text.

:func:`path_kind` says what is at a path without opening it; the readers here and a guard
on output paths share it.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import stat
from pathlib import Path

from ..errors import InputError, InputFileError
from .text import line_column, printable

__all__ = [
    "DATA_MAX_BYTES",
    "DOCUMENT_MAX_BYTES",
    "MAX_BYTES_ENV",
    "decode_text",
    "input_limit",
    "input_path",
    "open_input",
    "path_kind",
    "read_bytes",
    "read_text",
]

MIB = 1 << 20

DOCUMENT_MAX_BYTES = 4 * MIB
"""Default size limit of a YAML/JSON document (robot file, design space, waypoint file).

Robot files are a few kB (64 cables, the most a robot may have, take about 10 kB): the
limit keeps the parse of a document short whatever the file.
"""

DATA_MAX_BYTES = 1024 * MIB
"""Default size limit of a table (CSV), an exported profile (JSON) or an archive (.npz, .nc)."""

MAX_BYTES_ENV = "CABLEKIT_MAX_INPUT_BYTES"
"""Environment variable that replaces both size limits (bytes; a suffix k, M or G is allowed)."""


def input_path(path, what: str = "input file") -> Path:
    """Check that ``path`` is a usable path (``str`` or path-like) and return it.

    Parameters
    ----------
    path : str or path-like
        The path to check (bytes are decoded with the file system's encoding).
    what : str
        What the file is, named in errors.

    Returns
    -------
    Path

    Raises
    ------
    InputError
        Not a path (an ``int``, ``None``, a list ...), an empty path or a NUL character.
    """
    if isinstance(path, bytes):
        path = os.fsdecode(path)
    if not isinstance(path, str | os.PathLike):
        raise InputError(
            f"{what}: expected a file path (str or os.PathLike), got {type(path).__name__} "
            f"{printable(repr(path), 60)}"
        )
    try:
        p = os.fspath(path)
    except TypeError:  # a PathLike whose __fspath__ returns something odd
        raise InputError(f"{what}: expected a file path, got {type(path).__name__}") from None
    if isinstance(p, bytes):
        p = os.fsdecode(p)
    if not isinstance(p, str) or p == "":
        raise InputError(f"{what}: expected a non-empty file path")
    if "\x00" in p:
        raise InputError(f"{what}: {printable(p, 200)}: the path contains a NUL character")
    return Path(p)


def _kind(mode: int) -> str:
    for test, word in (
        (stat.S_ISREG, "file"),
        (stat.S_ISDIR, "directory"),
        (stat.S_ISFIFO, "FIFO (named pipe)"),
        (stat.S_ISSOCK, "socket"),
        (stat.S_ISCHR, "character device"),
        (stat.S_ISBLK, "block device"),
    ):
        if test(mode):
            return word
    return "special file"


def path_kind(path) -> str:
    """What is at ``path``, following symbolic links, without opening it.

    Parameters
    ----------
    path : str or path-like
        Any path.

    Returns
    -------
    str
        ``'missing'``, ``'broken symbolic link'``, ``'file'``, ``'directory'``,
        ``'FIFO (named pipe)'``, ``'socket'``, ``'character device'``, ``'block device'`` or
        ``'special file'``.

    Raises
    ------
    InputFileError
        The path cannot be examined (too long, permission denied, a loop of links ...).
    """
    p = input_path(path)
    try:
        return _kind(os.stat(p).st_mode)
    except FileNotFoundError:
        return "broken symbolic link" if os.path.islink(p) else "missing"
    except OSError as exc:
        raise InputFileError(_os_reason(exc, p), printable(p, 200)) from None


def _os_reason(exc: OSError, path) -> str:
    if exc.errno == errno.ENAMETOOLONG:
        longest = max((len(part) for part in Path(path).parts), default=0)
        return (
            f"file name too long for the system ({len(str(path))} characters, the longest "
            f"part {longest})"
        )
    words = {
        errno.ENOENT: "no such file",
        errno.EACCES: "permission denied",
        errno.EPERM: "operation not permitted",
        errno.ENOTDIR: "a part of the path is not a folder",
        errno.ELOOP: "too many levels of symbolic links",
        errno.EISDIR: "is a directory",
    }
    return words.get(exc.errno, exc.strerror or type(exc).__name__)


def _a(words: str) -> str:
    return ("an " if words[:1].lower() in "aeiou" else "a ") + words


def _size_words(n: int) -> str:
    if n >= MIB:
        return f"{n / MIB:.1f} MiB"
    if n >= 1024:
        return f"{n / 1024:.1f} KiB"
    return f"{n} bytes"


def input_limit(max_bytes: int | None = None, default: int = DATA_MAX_BYTES) -> int:
    """The size limit in bytes: ``max_bytes``, else :data:`MAX_BYTES_ENV`, else ``default``.

    Parameters
    ----------
    max_bytes : int, optional
        The caller's limit (bytes), > 0.
    default : int
        The limit without one and without the environment variable (bytes).

    Returns
    -------
    int
    """
    if max_bytes is not None:
        if isinstance(max_bytes, bool) or not isinstance(max_bytes, int) or max_bytes <= 0:
            raise InputError(f"max_bytes: expected a positive integer, got {max_bytes!r}")
        return max_bytes
    env = os.environ.get(MAX_BYTES_ENV, "").strip()
    if not env:
        return default
    m = re.fullmatch(r"(\d{1,15})\s*([kKmMgG]?)i?[bB]?", env)
    if m is None or int(m.group(1)) == 0:
        raise InputError(
            f"{MAX_BYTES_ENV}: expected a positive number of bytes (e.g. 64M), got {env!r}"
        )
    scale = {"": 1, "k": 1024, "m": MIB, "g": 1024 * MIB}[m.group(2).lower()]
    return int(m.group(1)) * scale


def _regular(st, what: str, source: str) -> None:
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(
            f"is {_a(_kind(st.st_mode))}, expected {_a(what)} (a regular file); it was not read",
            source,
        )


def _check_size(size: int, limit: int, what: str, source: str) -> None:
    if size > limit:
        raise InputFileError(
            f"{_size_words(size)} is over the {_size_words(limit)} limit for {_a(what)}; set "
            f"{MAX_BYTES_ENV} (or max_bytes=) to read it",
            source,
        )


_OPEN_FLAGS = (
    os.O_RDONLY
    | getattr(os, "O_NONBLOCK", 0)
    | getattr(os, "O_NOCTTY", 0)
    | getattr(os, "O_CLOEXEC", 0)
    | getattr(os, "O_BINARY", 0)
)


@contextlib.contextmanager
def open_input(
    path, *, what: str = "input file", max_bytes: int | None = None, default=DATA_MAX_BYTES
):
    """Open a regular file for reading in binary mode, after the checks of this module.

    Parameters
    ----------
    path : str or path-like
        A regular file.
    what : str
        What the file is, named in errors.
    max_bytes : int, optional
        Size limit (bytes) (:func:`input_limit`).
    default : int
        The limit without ``max_bytes`` and without the environment variable (bytes).

    Yields
    ------
    file object (binary, seekable)

    Raises
    ------
    InputError
        ``path`` is not a path.
    InputFileError
        Missing, not a regular file, over the size limit, or not readable.
    """
    p = input_path(path, what)
    source = printable(p, 300)
    limit = input_limit(max_bytes, default)
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise InputFileError(f"no such file (expected {_a(what)})", source) from None
    except OSError as exc:
        raise InputFileError(_os_reason(exc, p), source) from None
    _regular(st, what, source)
    _check_size(st.st_size, limit, what, source)
    try:
        fd = os.open(p, _OPEN_FLAGS)
    except OSError as exc:
        raise InputFileError(f"cannot open the file: {_os_reason(exc, p)}", source) from None
    try:
        st = os.fstat(fd)  # what was opened, in case the path changed since the stat
        _regular(st, what, source)
        _check_size(st.st_size, limit, what, source)
        f = os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise
    with f:
        yield f


def read_bytes(
    path, *, what: str = "input file", max_bytes: int | None = None, default=DATA_MAX_BYTES
) -> bytes:
    """The content of a regular file, at most the size limit (see :func:`open_input`).

    Parameters
    ----------
    path : str or path-like
        A regular file.
    what : str
        What the file is, named in errors.
    max_bytes : int, optional
        Size limit (bytes) (:func:`input_limit`).
    default : int
        The limit without ``max_bytes`` and without the environment variable (bytes).

    Returns
    -------
    bytes
    """
    limit = input_limit(max_bytes, default)
    with open_input(path, what=what, max_bytes=limit) as f:
        try:
            data = f.read(limit + 1)  # files in /proc say size 0: bound the read itself
        except OSError as exc:
            raise InputFileError(
                f"cannot read the file: {_os_reason(exc, path)}", printable(path, 300)
            ) from None
    if len(data) > limit:
        _check_size(len(data), limit, what, printable(path, 300))
    return data


def decode_text(data: bytes, source: str | None = None) -> str:
    """UTF-8 text of ``data`` (a byte-order mark is dropped); errors give line and column.

    Parameters
    ----------
    data : bytes
        The file's content.
    source : str, optional
        Where it came from, named in errors.

    Returns
    -------
    str
    """
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise InputFileError("UTF-16 text; save the file as UTF-8", source, line=1, column=1)
    nul = data.find(b"\x00")
    if nul >= 0:
        line, col = line_column(data, nul)
        raise InputFileError(
            "a NUL byte: a binary file, not UTF-8 text", source, line=line, column=col
        )
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line, col = line_column(data, exc.start)
        raise InputFileError(
            f"not UTF-8 text: byte 0x{data[exc.start]:02x} cannot be decoded (save the file "
            "as UTF-8)",
            source,
            line=line,
            column=col,
        ) from None


def read_text(
    path, *, what: str = "input file", max_bytes: int | None = None, default=DOCUMENT_MAX_BYTES
) -> str:
    """UTF-8 text of a regular file, within the size limit.

    Parameters
    ----------
    path : str or path-like
        A regular file of UTF-8 text.
    what : str
        What the file is, named in errors.
    max_bytes : int, optional
        Size limit (bytes) (:func:`input_limit`).
    default : int
        The limit without ``max_bytes`` and without the environment variable (bytes).

    Returns
    -------
    str
    """
    data = read_bytes(path, what=what, max_bytes=max_bytes, default=default)
    return decode_text(data, printable(path, 300))
