"""Output safety, atomic file output and small table readers shared by the CLI and results.

Output paths: :func:`check_output` decides, before anything is computed, whether a path may
be written. Nothing that cablekit did not create is ever deleted or replaced:

- a missing path (its parent folder is created) or an empty folder may be written;
- an existing cablekit output *of the same kind* (see :data:`KINDS`) is replaced only with
  ``force`` (``--force``), or continued with ``resume`` where the kind can be resumed;
- anything else is refused with what is there: a regular file or folder of another kind,
  a device, FIFO or socket (never touched, even with ``force``), a dangling link;
- a symbolic link is judged by what it points to, and the write goes to that target (the
  link itself is left as it is).

Single-file outputs carry a recognisable mark (an attribute, a variable, a header, see
:data:`KINDS`). Every output folder gets a manifest, :data:`MANIFEST`, written first
(``complete: false``), extended before each file is created (a journal of what cablekit
wrote there) and written last with ``complete: true``: a folder whose manifest says
``complete: false`` comes from an interrupted run, and ``force`` cleans exactly the files
its journal lists (files someone else put in the folder stay).

Every file goes through :func:`atomic_path` / :func:`atomic_write`: the content goes to a
temporary file in the same folder, renamed over the target when whole, so an interrupted run
never leaves a half-written file that looks whole. Temporary names follow one scheme,
``.<name>.cablekit-tmp-<host>-<pid>-<random><suffix>`` (see :func:`temp_name`); the next
write of the same target (and ``force`` on a folder) removes those whose process is gone.

The table readers :func:`read_csv_table` and :func:`csv_header` live in
:mod:`cablekit.inputs.tables` and are imported from here too.
"""

from __future__ import annotations

import contextlib
import contextvars
import hashlib
import json
import math
import os
import re
import secrets
import shutil
import socket
import stat
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError, OutputPathError
from .inputs.tables import csv_header, read_csv_table
from .output_kinds import KINDS, MANIFEST, OutputKind, read_manifest
from .output_kinds import kind as _kind

__all__ = [
    "KINDS",
    "MANIFEST",
    "OutputFolder",
    "OutputKind",
    "OutputTarget",
    "atomic_path",
    "atomic_write",
    "check_output",
    "csv_header",
    "describe_path",
    "output_folder",
    "read_csv_table",
    "read_manifest",
    "remove_stale_temps",
    "temp_name",
    "to_jsonable",
]

_TMP_TAG = ".cablekit-tmp-"
_TMP_RE = re.compile(
    r"^\.(?P<base>.+)" + re.escape(_TMP_TAG) + r"(?P<host>[0-9a-f]{8})-(?P<pid>\d+)-[0-9a-z]+"
)
# A temporary file of another machine (a shared folder) is removed only once it is this old.
_FOREIGN_TEMP_AGE_S = 86400.0


# ---------------------------------------------------------------------------- describing
def _size(n: int) -> str:
    for unit in ("bytes", "KB", "MB", "GB"):
        if n < 1000 or unit == "GB":
            if unit == "bytes":
                return f"{n} byte{'s' if n != 1 else ''}"
            return f"{n:.1f} {unit}"
        n /= 1000
    return f"{n} bytes"  # pragma: no cover


_SPECIAL = (
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
)


def describe_path(path) -> str:
    """What is at ``path``, for messages (``"a regular file (12 bytes)"``, ``"a FIFO"``...).

    Parameters
    ----------
    path : path-like
        Anything: a file, a folder, a link, a special file or nothing.

    Returns
    -------
    str
    """
    path = Path(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return "nothing"
    except OSError as exc:
        return f"unreadable ({exc.strerror})"
    if stat.S_ISLNK(st.st_mode):
        target = os.readlink(path)
        if not os.path.exists(path):
            return f"a symbolic link to {target}, which does not exist"
        return f"a symbolic link to {target} ({describe_path(Path(path).resolve())})"
    for test, what in _SPECIAL:
        if test(st.st_mode):
            return what
    if stat.S_ISDIR(st.st_mode):
        try:
            names = sorted(os.listdir(path))
        except OSError as exc:
            return f"a folder (unreadable: {exc.strerror})"
        if not names:
            return "an empty folder"
        shown = ", ".join(names[:3]) + (", ..." if len(names) > 3 else "")
        return f"a folder with {len(names)} entr{'y' if len(names) == 1 else 'ies'} ({shown})"
    return f"a regular file ({_size(st.st_size)})"


# ---------------------------------------------------------------------------- the guard
@dataclass(frozen=True)
class OutputTarget:
    """The verdict of :func:`check_output`.

    Attributes
    ----------
    path : Path
        Where to write: the given path, or what a symbolic link there points to.
    state : {'new', 'empty', 'own'}
        Nothing there yet (the parent may need creating), an empty folder, or a cablekit
        output of the same kind (to be replaced or resumed).
    complete : bool or None
        For an own output folder: whether its manifest says the run finished.
    """

    path: Path
    state: str
    complete: bool | None = None


def _fspath(path, label: str) -> Path:
    try:
        raw = os.fspath(path)
    except TypeError:
        raise InputError(f"{label}: expected a path, got {type(path).__name__}") from None
    if isinstance(raw, bytes):
        raise InputError(f"{label}: expected a path as text, got bytes {raw!r}")
    if not raw:
        raise InputError(f"{label}: expected a path, got an empty string")
    return Path(raw)


def _refuse(label: str, path: Path, what: str, why: str) -> OutputPathError:
    return OutputPathError(f"{label}: {path} is {what}; {why}")


def _check_parent(path: Path, label: str) -> None:
    """The nearest existing ancestor of a missing ``path`` is a writable folder."""
    for anc in path.parents:
        try:
            st = os.stat(anc)
        except FileNotFoundError:
            continue
        except OSError as exc:
            raise OutputPathError(f"{label}: cannot create {path}: {exc.strerror}") from None
        if not stat.S_ISDIR(st.st_mode):
            raise OutputPathError(
                f"{label}: cannot create {path}: {anc} is {describe_path(anc)}, not a folder"
            )
        if not os.access(anc, os.W_OK | os.X_OK):
            raise OutputPathError(
                f"{label}: cannot create {path}: the folder {anc} is not writable"
            )
        return


def check_output(
    path, kind, *, force: bool = False, resume: bool = False, label: str = "path"
) -> OutputTarget:
    """Decide whether ``path`` may be written as an output of ``kind``; refuse otherwise.

    Nothing is written. The rules are in the module docstring.

    Parameters
    ----------
    path : path-like
        The file or folder to write.
    kind : str or OutputKind
        What will be written there, a key of :data:`KINDS`.
    force : bool
        Replace an existing cablekit output of the same kind.
    resume : bool
        Continue an existing one (kinds that can be resumed).
    label : str
        The argument's name for messages (``"--out"``, ``"path"``).

    Returns
    -------
    OutputTarget

    Raises
    ------
    OutputPathError
        Naming the path, what is there and what to do.
    """
    k = _kind(kind)
    p = _fspath(path, label)
    folder = _active_folder(p)
    if folder is not None:
        # Inside an output folder being written, its journal decides (see OutputFolder.claim).
        if not k.folder:
            folder.check(p, label)
            return OutputTarget(p, "own" if os.path.lexists(p) else "new")
        # A folder inside it (the figures of a reproduction) is part of that output.
        rel = folder.relative(p)
        q = folder.path / rel
        if not os.path.lexists(q):
            return OutputTarget(p, "new")
        if q.is_dir() and not q.is_symlink() and rel + "/" in folder.files:
            return OutputTarget(p, "own")
        raise _refuse(
            label,
            q,
            describe_path(q),
            f"it is not part of {folder.kind.what} that cablekit wrote in {folder.path}; "
            "move it away or choose another folder",
        )
    try:
        st = os.lstat(p)
    except (FileNotFoundError, NotADirectoryError):
        _check_parent(p, label)
        return OutputTarget(p, "new")
    except OSError as exc:
        raise OutputPathError(f"{label}: cannot use {p}: {exc.strerror}") from None
    if stat.S_ISLNK(st.st_mode):
        try:
            real = p.resolve(strict=True)
        except (OSError, RuntimeError):
            raise _refuse(
                label, p, describe_path(p), "cablekit does not write through a dangling link"
            ) from None
        return check_output(real, k, force=force, resume=resume, label=f"{label} ({p} is a link)")
    for test, what in _SPECIAL:
        if test(st.st_mode):
            raise _refuse(
                label, p, what, "cablekit writes regular files and folders only; give another path"
            )
    is_dir = stat.S_ISDIR(st.st_mode)
    if is_dir and not k.folder:
        raise _refuse(label, p, describe_path(p), f"give the file to write ({k.what})")
    if not is_dir and k.folder:
        raise _refuse(
            label,
            p,
            describe_path(p),
            f"it was not written by cablekit; give a new folder for {k.what}",
        )
    if is_dir:
        try:
            empty = not any(os.scandir(p))
        except OSError as exc:
            raise OutputPathError(f"{label}: cannot read the folder {p}: {exc.strerror}") from None
        if empty and not k.owns(p):
            if not os.access(p, os.W_OK | os.X_OK):
                raise OutputPathError(f"{label}: the folder {p} is not writable")
            return OutputTarget(p, "empty")
    if not k.owns(p):
        raise _refuse(
            label,
            p,
            describe_path(p),
            f"it is not {k.what} written by cablekit, and cablekit replaces only its own "
            "outputs: choose another path (or move it away yourself)",
        )
    complete = None
    if k.folder:
        man = read_manifest(p)
        complete = None if man is None else bool(man.get("complete"))
    if not (force or (resume and k.resumable)):
        state = {True: "", False: " (incomplete: an interrupted run)", None: ""}[complete]
        hint = "pass --resume to continue it or --force" if k.resumable else "pass --force"
        raise OutputPathError(
            f"{label}: {p} holds {k.what} written earlier{state}; {hint} to replace it, "
            "or choose another path"
        )
    target = p if is_dir else p.parent
    if not os.access(target, os.W_OK | os.X_OK):
        raise OutputPathError(f"{label}: cannot replace {p}: the folder {target} is not writable")
    return OutputTarget(p, "own", complete)


# ---------------------------------------------------------------------------- temp files
def _host() -> str:
    return hashlib.sha256(socket.gethostname().encode()).hexdigest()[:8]


def temp_name(name: str, suffix: str = ".part") -> str:
    """A temporary file name for writing ``name`` (see the module docstring).

    Parameters
    ----------
    name : str
        The target's file name (hashed when longer than 120 bytes).
    suffix : str
        Ending of the temporary name.

    Returns
    -------
    str
        A hidden name tagged with this host, the process and a random token.
    """
    # Keep the name under the usual 255-byte limit whatever the target's length.
    base = name if len(name.encode()) <= 120 else hashlib.sha256(name.encode()).hexdigest()[:16]
    return f".{base}{_TMP_TAG}{_host()}-{os.getpid()}-{secrets.token_hex(4)}{suffix}"


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _stale(entry: os.DirEntry) -> bool:
    m = _TMP_RE.match(entry.name)
    if m is None:
        return False
    if m["host"] == _host():
        return not _alive(int(m["pid"]))
    try:
        return time.time() - entry.stat(follow_symlinks=False).st_mtime > _FOREIGN_TEMP_AGE_S
    except OSError:
        return False


def remove_stale_temps(folder, name: str | None = None, *, recursive: bool = False) -> list[Path]:
    """Remove the temporary files of interrupted writes in ``folder``; return them.

    Parameters
    ----------
    folder : path-like
    name : str, optional
        Only those of this target name (default: every target).
    recursive : bool
        Also in the subfolders.
    """
    removed = []
    base = None
    if name is not None:
        base = name if len(name.encode()) <= 120 else hashlib.sha256(name.encode()).hexdigest()[:16]
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for e in entries:
        if _stale(e) and (base is None or _TMP_RE.match(e.name)["base"] == base):
            with contextlib.suppress(OSError):
                if e.is_dir(follow_symlinks=False):
                    shutil.rmtree(e.path)
                else:
                    os.unlink(e.path)
                removed.append(Path(e.path))
        elif recursive and e.is_dir(follow_symlinks=False):
            removed += remove_stale_temps(e.path, recursive=True)
    return removed


# ---------------------------------------------------------------------------- output folders
_ACTIVE: contextvars.ContextVar[tuple[OutputFolder, ...]] = contextvars.ContextVar(
    "cablekit_output_folders", default=()
)
# The output folders being written by this thread of control: a file written inside one is
# entered in its journal before it is created, whatever function writes it.


def _inside(folder: Path, rel: str) -> Path | None:
    """``folder / rel`` when ``rel`` is a plain relative path that stays inside ``folder``."""
    parts = Path(rel).parts
    if not parts or Path(rel).is_absolute() or ".." in parts:
        return None
    folder = Path(os.path.realpath(folder))
    q = folder / rel
    # No component may be a symbolic link: cleaning never follows one out of the folder.
    if os.path.realpath(q.parent) != str(q.parent):
        return None
    return q


def _clean(folder: Path, entries) -> None:
    """Remove what an earlier run listed in its journal (regular files, our empty folders)."""
    files = [e for e in entries if isinstance(e, str) and not e.endswith("/")]
    dirs = [e.rstrip("/") for e in entries if isinstance(e, str) and e.endswith("/")]
    for rel in files:
        q = _inside(folder, rel)
        if q is not None and q.name != MANIFEST:
            with contextlib.suppress(OSError):
                if stat.S_ISREG(os.lstat(q).st_mode):
                    os.unlink(q)
    # Deepest first, so that nested output folders and figure folders empty out.
    for rel in sorted(dirs, key=lambda r: -len(Path(r).parts)):
        q = _inside(folder, rel)
        if q is None or not q.is_dir() or q.is_symlink():
            continue
        man = read_manifest(q)
        if man is not None:
            _clean(q, man.get("files", []))
            remove_stale_temps(q, recursive=True)
            with contextlib.suppress(OSError):
                os.unlink(q / MANIFEST)
        with contextlib.suppress(OSError):
            os.rmdir(q)
    remove_stale_temps(folder, recursive=True)


def _listing(folder: Path) -> list[str]:
    """Every regular file and folder under ``folder`` (no links followed), relative."""
    out = []
    for root, dirs, files in os.walk(folder):
        base = Path(root).relative_to(folder)
        out += [(base / d).as_posix() + "/" for d in dirs if not os.path.islink(Path(root, d))]
        out += [(base / f).as_posix() for f in files if os.path.isfile(Path(root, f))]
    return out


class OutputFolder:
    """A folder being written as one output (see :func:`output_folder`).

    Attributes
    ----------
    path : Path
        The folder (symbolic links resolved).
    kind : OutputKind
    files : list of str
        The journal: what this and earlier (resumed) runs wrote, relative POSIX paths,
        folders with a trailing ``/``.
    """

    def __init__(self, path: Path, kind: OutputKind, files=(), meta: dict | None = None):
        self.path = path
        self.kind = kind
        self.files = list(dict.fromkeys(files))
        self.meta = dict(meta or {})
        self.created = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())

    def _write_manifest(self, complete: bool) -> None:
        # cablekit/__init__.py imports this module before it defines __version__.
        from . import __version__

        doc = {
            "cablekit_output": self.kind.name,
            "complete": complete,
            "cablekit_version": __version__,
            "created": self.created,
            **self.meta,
            "files": self.files,
        }
        tmp = self.path / temp_name(MANIFEST)
        tmp.write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
        os.replace(tmp, self.path / MANIFEST)

    def record(self, rel: str) -> None:
        """Enter ``rel`` in the journal (before it is created)."""
        if rel not in self.files:
            self.files.append(rel)
            self._write_manifest(False)

    def relative(self, path: Path) -> str | None:
        """``path`` relative to this folder (POSIX), or None when it lies elsewhere."""
        try:
            parent = Path(os.path.realpath(path.parent))
            return (parent / path.name).relative_to(self.path).as_posix()
        except ValueError:
            return None

    def check(self, path: Path, label: str) -> str:
        """Refuse a file inside this folder that is not new nor this output's; return the
        relative path."""
        rel = self.relative(path)
        if rel in (None, ".", ""):
            raise OutputPathError(f"{label}: {path} is not a file inside {self.path}")
        target = self.path / rel
        try:
            st = os.lstat(target)
        except (FileNotFoundError, NotADirectoryError):
            st = None
        if st is not None and not (stat.S_ISREG(st.st_mode) and rel in self.files):
            raise _refuse(
                label,
                target,
                describe_path(target),
                f"it is not part of {self.kind.what} that cablekit wrote in {self.path}; "
                "move it away or choose another folder",
            )
        return rel

    def claim(self, path: Path, label: str) -> Path:
        """Check and record a file about to be written inside this folder; return it."""
        rel = self.check(path, label)
        target = self.path / rel
        self.make_dirs(Path(rel).parent, label)
        self.record(rel)
        return target

    def make_dirs(self, rel, label: str) -> Path:
        """Create (and record) the folders of ``rel`` inside this folder; return the last."""
        parts = Path(rel).parts
        for i in range(len(parts)):
            sub = Path(*parts[: i + 1])
            q = self.path / sub
            if not os.path.lexists(q):
                self.record(sub.as_posix() + "/")
                try:
                    q.mkdir()
                except OSError as exc:
                    raise OutputPathError(f"{label}: cannot create {q}: {exc.strerror}") from None
            elif q.is_symlink() or not q.is_dir():
                raise _refuse(label, q, describe_path(q), "a folder of the output must go there")
        return self.path / Path(rel)

    def finish(self) -> None:
        """Write the manifest with ``complete: true`` (only what exists is listed)."""
        self.files = [
            f for f in self.files if os.path.lexists(self.path / f.rstrip("/")) and f != MANIFEST
        ]
        self._write_manifest(True)


def _active_folder(path: Path) -> OutputFolder | None:
    for fo in reversed(_ACTIVE.get()):
        rel = fo.relative(path)
        if rel is not None and rel not in (".", ""):
            return fo
    return None


@contextlib.contextmanager
def output_folder(
    path,
    kind,
    *,
    force: bool = False,
    resume: bool = False,
    label: str = "path",
    meta: dict | None = None,
) -> Iterator[OutputFolder]:
    """Write an output folder: checked, journalled, marked complete at the end.

    Every file written inside the folder by :func:`atomic_path` / :func:`atomic_write`
    during the ``with`` block (by any function) is entered in the folder's manifest before
    it is created. On an exception the manifest keeps ``complete: false``. An output folder
    opened inside another one (a figure folder of a trajectory output) is part of it: it
    gets no manifest of its own, and the outer one is yielded.

    Parameters
    ----------
    path : path-like
    kind : str or OutputKind
        A folder kind of :data:`KINDS`.
    force : bool
        Replace an existing folder of the same kind, complete or not: the files its journal
        lists are removed first (other files stay).
    resume : bool
        Continue an existing folder of a resumable kind (its files are kept and may be
        replaced by this run).
    label : str
        The argument's name for messages.
    meta : dict, optional
        JSON entries added to the manifest.

    Yields
    ------
    OutputFolder
    """
    k = _kind(kind)
    p = _fspath(path, label)
    for fo in _ACTIVE.get():
        if fo.relative(p / MANIFEST) == MANIFEST:
            yield fo  # already open (a function of the same output called from within)
            return
    outer = _active_folder(p)
    if outer is not None:
        # A folder inside an output being written is part of that output (one manifest).
        outer.make_dirs(outer.relative(p), label)
        yield outer
        return
    target = check_output(p, k, force=force, resume=resume, label=label)
    p = Path(os.path.realpath(target.path))
    files = ()
    if target.state == "own":
        old = (read_manifest(p) or {}).get("files", [])
        if resume and k.resumable:
            files = old
            if read_manifest(p) is None:
                # A folder of an earlier version, without a manifest: what is in it is its own.
                files = _listing(p)
            remove_stale_temps(p, recursive=True)
        else:
            _clean(p, old)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputPathError(f"{label}: cannot create the folder {p}: {exc.strerror}") from None
    fo = OutputFolder(p, k, files, meta)
    fo._write_manifest(False)
    token = _ACTIVE.set(_ACTIVE.get() + (fo,))
    try:
        yield fo
        fo.finish()
    finally:
        _ACTIVE.reset(token)


# ---------------------------------------------------------------------------- atomic writes
@contextlib.contextmanager
def atomic_path(
    path, suffix: str | None = None, *, kind=None, force: bool = False, label: str = "path"
):
    """Yield a temporary path next to ``path``; rename it over ``path`` on success.

    The target is checked first: inside an open :func:`output_folder`, it must be new or a
    file of that output; elsewhere :func:`check_output` applies with ``kind`` (without a
    kind, only a new file may be written). On an exception the temporary file is removed and
    the target is left untouched; after a kill, the next write of the same target removes it.

    Parameters
    ----------
    path : path-like
    suffix : str, optional
        Ending of the temporary name (default ``.part``; ``.png`` where the writer picks the
        format from the name).
    kind : str or OutputKind, optional
        What the file is (a file kind of :data:`KINDS`).
    force : bool
        Replace an existing file of that kind.
    label : str
        The argument's name for messages.
    """
    p = _fspath(path, label)
    folder = _active_folder(p)
    if folder is not None:
        target = folder.claim(p, label)
    else:
        if kind is None:
            kind = OutputKind("new", "a new file", False, lambda _: False)
        target = check_output(p, kind, force=force, label=label).path
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputPathError(
                f"{label}: cannot create the folder {target.parent}: {exc.strerror}"
            ) from None
    remove_stale_temps(target.parent, target.name)
    tmp = target.parent / temp_name(target.name, ".part" if suffix is None else suffix)
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except OSError as exc:
        raise OutputPathError(f"{label}: cannot write {target}: {exc.strerror}") from None
    os.close(fd)
    try:
        yield tmp
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            if os.path.isdir(tmp) and not os.path.islink(tmp):
                shutil.rmtree(tmp)
            else:
                os.unlink(tmp)
        raise


def atomic_write(
    path, data: str | bytes, *, kind=None, force: bool = False, label: str = "path"
) -> Path:
    """Write text or bytes to ``path`` atomically (see :func:`atomic_path`); return the path.

    Parameters
    ----------
    path : path-like
        The target file.
    data : str or bytes
        Text (written as UTF-8) or bytes.
    kind : str or OutputKind, optional
        What the file is (a file kind of :data:`KINDS`); without one, only a new file may be
        written.
    force : bool
        Replace an existing file of that kind.
    label : str
        The argument's name for messages.

    Returns
    -------
    Path
        ``path``.
    """
    with atomic_path(path, kind=kind, force=force, label=label) as tmp:
        if isinstance(data, bytes):
            tmp.write_bytes(data)
        else:
            tmp.write_text(data, encoding="utf-8")
    return Path(path)


def to_jsonable(obj):
    """Convert numpy scalars/arrays (recursively) to JSON types; non-finite floats -> None.

    Parameters
    ----------
    obj : object
        Dicts, lists, tuples, NumPy arrays and scalars, paths, or anything else (returned as
        is).

    Returns
    -------
    object
        Of the JSON types (dict keys as str).
    """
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
