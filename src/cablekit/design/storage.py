"""Where a design study lives: Optuna storages opened through Optuna's public classes.

Storage URLs (``--storage``):

``journal:///FILE`` (relative) or ``journal:////ABS/FILE``
    Optuna's :class:`~optuna.storages.JournalStorage` on a file
    (:class:`~optuna.storages.journal.JournalFileBackend`): an append-only log of every
    storage operation. The default on one machine (``OUT/study.journal``): a trial costs
    about half the time of SQLite's (``benchmarks/bench_design.py``), two workers cannot
    take the same queued trial (the first write in the log wins), and an appended line
    survives the death of the process that wrote it.
``sqlite:///FILE``
    :class:`~optuna.storages.RDBStorage` on an SQLite file: the default of earlier
    versions (``OUT/study.db``); such studies still open and resume.
``postgresql+psycopg://USER:PASSWORD@HOST/DB``, ``mysql+pymysql://...``
    :class:`~optuna.storages.RDBStorage` on a database server: one study shared by the
    workers of several machines.

Trials left running by a dead worker are retried by two rules: a worker of this machine
that no longer exists is noticed at once (:func:`cablekit.design.study.retry_orphans`); a
worker of another machine by its missing heartbeat (RDB storages only: Optuna's heartbeat,
every ``heartbeat_interval`` s, stale after ``grace_period`` s, then queued again by
:class:`~optuna.storages.RetryHeartbeatStaleTrialCallback`). A journal file has no
heartbeat: it is a one-machine storage.
"""

from __future__ import annotations

import copy
import re
import warnings
from pathlib import Path

from ..errors import InputError, require

__all__ = [
    "DEFAULT_JOURNAL",
    "DEFAULT_SQLITE",
    "GRACE_PERIOD",
    "HEARTBEAT_INTERVAL",
    "MAX_RETRY",
    "absolute_storage",
    "default_storage",
    "file_of",
    "load_stored_study",
    "open_storage",
    "redact",
    "retry_trial",
]

HEARTBEAT_INTERVAL = 10  # s, RDB storages
GRACE_PERIOD = 60  # s without a heartbeat before a running trial is stale
MAX_RETRY = 3  # a trial whose worker dies is queued again at most this often
DEFAULT_JOURNAL = "study.journal"
DEFAULT_SQLITE = "study.db"  # the default of earlier versions, still resumed
_FILE_SCHEMES = ("sqlite", "journal")
# Worker bookkeeping that a queued copy of a dead worker's trial must not carry: the copy
# is run by another worker, which writes its own.
_WORKER_ATTRS = ("worker", "failure", "result", "duplicate_of")


def _optuna():
    return require("optuna", feature="design optimisation", extra="design")


def _scheme(url: str) -> str:
    return url.split("://", 1)[0].split("+", 1)[0].lower()


def file_of(url: str) -> str | None:
    """The file of a ``sqlite:`` or ``journal:`` URL (``///rel``, ``////abs``), without its
    query; ``''`` for ``sqlite://``; None for a server URL.

    Parameters
    ----------
    url : str
        An Optuna storage URL.

    Returns
    -------
    str or None
    """
    if not isinstance(url, str) or "://" not in url or _scheme(url) not in _FILE_SCHEMES:
        return None
    rest = url.split("://", 1)[1]
    return rest[1:].partition("?")[0] if rest.startswith("/") else rest.partition("?")[0]


def default_storage(out: Path) -> str:
    """The storage of a study folder: its SQLite file if an earlier version made one there,
    else a journal file.

    Parameters
    ----------
    out : Path
        A study folder.

    Returns
    -------
    str
        A ``sqlite:///`` or ``journal:///`` URL with an absolute path.
    """
    old = Path(out) / DEFAULT_SQLITE
    if old.is_file():
        return f"sqlite:///{old.resolve()}"
    return f"journal:///{(Path(out) / DEFAULT_JOURNAL).resolve()}"


def absolute_storage(url: str) -> str:
    """A file URL with its file made absolute (server URLs unchanged).

    The URL is stored with the study folder: a relative file would be looked for in the
    folder the report (or the next run) is started from.

    Parameters
    ----------
    url : str
        An Optuna storage URL.

    Returns
    -------
    str
    """
    path = file_of(url)
    if path is None or path in ("", ":memory:") or Path(path).is_absolute():
        return url
    scheme = url.split("://", 1)[0]
    query = url.partition("?")[2]
    return f"{scheme}:///{Path(path).resolve()}" + (f"?{query}" if query else "")


def redact(url) -> str:
    """The URL with its password hidden (``user:***@host``, ``?password=***``).

    Parameters
    ----------
    url : str
        A storage URL (or anything: shown as ``str``).

    Returns
    -------
    str
    """
    s = str(url)
    if "://" not in s:
        return s
    if _scheme(s) not in _FILE_SCHEMES:
        try:
            from sqlalchemy.engine import make_url

            s = make_url(s).render_as_string(hide_password=True)
        except Exception:  # noqa: BLE001 - not a URL SQLAlchemy parses: hide by hand below
            head, sep, tail = s.partition("://")
            cred, at, host = tail.partition("@")
            if at and ":" in cred.split("/", 1)[0]:
                s = f"{head}{sep}{cred.split(':', 1)[0]}:***@{host}"
    return re.sub(r"(?i)\b(password|passwd|pwd)=[^&]*", r"\1=***", s)


def retry_trial(study, trial) -> None:
    """Queue a copy of a failed, never-finished trial with its parameters (at most
    :data:`MAX_RETRY` times), through Optuna's
    :class:`~optuna.storages.RetryHeartbeatStaleTrialCallback`.

    The copy keeps the trial's parameters and marks (``base``, ``start``) but not the dead
    worker's tag: the worker that takes it writes its own.

    Parameters
    ----------
    study : optuna.Study
        The study the trial belongs to.
    trial : optuna.trial.FrozenTrial
        The failed trial.
    """
    optuna = _optuna()
    clean = copy.deepcopy(trial)
    clean.user_attrs = {k: v for k, v in trial.user_attrs.items() if k not in _WORKER_ATTRS}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        optuna.storages.RetryHeartbeatStaleTrialCallback(max_retry=MAX_RETRY)(study, clean)


def open_storage(
    url: str, *, heartbeat_interval: int = HEARTBEAT_INTERVAL, grace_period: int = GRACE_PERIOD
):
    """Open an Optuna storage URL (see the module docstring), failing early and clearly.

    A missing folder of a file storage is an error, not created silently elsewhere. SQLite
    files get a long lock timeout and serialised transactions (several worker processes
    write to one file).

    Parameters
    ----------
    url : str
        An Optuna storage URL (``journal:///...``, ``sqlite:///...``,
        ``postgresql+psycopg://...``).
    heartbeat_interval : int
        Seconds between a running trial's heartbeats (RDB storages).
    grace_period : int
        Seconds without a heartbeat before a trial is stale and queued again (RDB storages).

    Returns
    -------
    optuna storage

    Raises
    ------
    InputError
        The URL cannot be opened (bad form, missing driver, unreachable server, unwritable
        file); the message names ``storage`` and shows the URL without its password.
    """
    optuna = _optuna()
    shown = redact(url)
    if not isinstance(url, str) or "://" not in url:
        raise InputError(
            "storage: expected a storage URL such as journal:///study.journal, "
            f"sqlite:///study.db or postgresql+psycopg://user@host/db, got {shown!r}"
        )
    path = file_of(url)
    if path is not None:
        if path in ("", ":memory:"):
            # Each connection (and each worker process) would get its own empty database,
            # and nothing would be left for a resumed run or the report.
            raise InputError(
                f"storage: {shown} is an in-memory database, which keeps no trials; "
                "give a file, e.g. journal:///study.journal"
            )
        parent = Path(path).parent
        if not parent.is_dir():
            raise InputError(f"storage: folder {str(parent)!r} of {shown} does not exist")
    try:
        if _scheme(url) == "journal":
            return _journal(optuna, path)
        return _rdb(optuna, url, heartbeat_interval, grace_period)
    except ImportError as exc:
        raise InputError(
            f"storage: cannot open {shown}: its database driver is not installed ({exc})"
        ) from None
    except Exception as exc:  # SQLAlchemy's and the file system's errors
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise InputError(f"storage: cannot open {shown}: {msg}") from None


def _journal(optuna, path: str):
    from optuna.storages.journal import JournalFileBackend

    # The default symlink lock: a lock left by a killed process is released after 30 s.
    return optuna.storages.JournalStorage(JournalFileBackend(path))


def _rdb(optuna, url: str, heartbeat_interval: int, grace_period: int):
    from sqlalchemy.exc import IntegrityError, ProgrammingError

    engine_kwargs = {"connect_args": {"timeout": 120}} if _scheme(url) == "sqlite" else {}
    for attempt in range(5):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                storage = optuna.storages.RDBStorage(
                    url,
                    engine_kwargs=engine_kwargs,
                    heartbeat_interval=int(heartbeat_interval),
                    grace_period=int(grace_period),
                    heartbeat_stale_trial_callback=retry_trial,
                )
            break
        except (IntegrityError, ProgrammingError):
            # Workers of several machines opening an empty database at once all create
            # Optuna's tables; all but one fail on a table the first made. Open it again.
            if attempt == 4:
                raise
    if _scheme(url) == "sqlite":
        _sqlite_pragmas(storage.engine)
    return storage


def _sqlite_pragmas(engine) -> None:
    """Serialised transactions, write-ahead logging and no fsync per commit for SQLite.

    - Python's sqlite3 module starts a transaction only at the first write, so Optuna's
      "read the trial, check it is WAITING, mark it RUNNING" runs its read outside the
      transaction: two workers may both take the same queued trial (the base design, a
      retry) and evaluate it twice, and the second then fails to report it. Every
      transaction here starts with ``BEGIN IMMEDIATE`` instead (the write lock first), so
      such a check and its update are atomic between processes.
    - Optuna commits once per suggested parameter; with SQLite's default rollback journal
      each commit waits for the disk (6 ms here, 70 ms a trial). In WAL mode with
      ``synchronous=NORMAL`` a commit is durable against a crash of the process (a finished
      trial is never lost when a worker dies).
    """
    from sqlalchemy import event

    def on_connect(dbapi_connection, _record):
        # The driver's own transaction handling off: SQLAlchemy's "begin" event below
        # issues the BEGIN.
        dbapi_connection.isolation_level = None
        cur = dbapi_connection.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute("PRAGMA synchronous=NORMAL")
        cur.close()

    def on_begin(conn):
        conn.exec_driver_sql("BEGIN IMMEDIATE")

    event.listen(engine, "connect", on_connect)
    event.listen(engine, "begin", on_begin)
    engine.dispose()  # connections made before the listeners get them when reopened


def load_stored_study(url: str, name: str):
    """An existing study, for reading (reports, results); a clear error when it is not there.

    A missing file is an error, not an empty storage created in its place.

    Parameters
    ----------
    url : str
        An Optuna storage URL.
    name : str
        The study's name.

    Returns
    -------
    optuna.Study
    """
    optuna = _optuna()
    path = file_of(url)
    if path not in (None, "", ":memory:") and not Path(path).is_file():
        raise InputError(f"storage: the study database {path!r} does not exist")
    storage = open_storage(url)
    try:
        return optuna.load_study(study_name=name, storage=storage)
    except KeyError:
        raise InputError(f"study: no study {name!r} in {redact(url)}") from None
