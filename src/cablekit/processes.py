"""Worker processes started from a plain script, without a main guard.

The ``spawn`` start method of :mod:`multiprocessing` (which Dask's ``LocalCluster`` and the
design workers use: no fork of a process that runs Numba's and OpenMP's threads) prepares
each child by running the parent's ``__main__`` again, by its path or module name. A
script that calls cablekit at its top level, without ``if __name__ == "__main__":``, would
then start the same work in every child, which refuses to start processes while it is
being imported (``BrokenProcessPool``, "Nanny failed to start", a design study whose every
worker stops at once). The workers of a local Dask cluster need nothing from ``__main__``
(their entry point is Dask's, and tasks travel pickled by value), so while they start,
:func:`main_not_reimported` hides where ``__main__`` came from and the children import
cablekit alone. The design study's workers do not use it yet: tests (and users' scripts)
that patch the study inside the script rely on the children running it again.
"""

from __future__ import annotations

import contextlib
import sys
import threading
from collections.abc import Iterator

__all__ = ["main_not_reimported"]

_LOCK = threading.Lock()
_MISSING = object()


@contextlib.contextmanager
def main_not_reimported() -> Iterator[None]:
    """Start worker processes inside this block: they do not run ``__main__`` again.

    The main module's ``__file__`` and ``__spec__`` (what ``multiprocessing.spawn`` reads to
    prepare a child) are hidden inside the block and put back after it.

    Returns
    -------
    context manager
    """
    main = sys.modules.get("__main__")
    if main is None:
        yield
        return
    with _LOCK:
        file = getattr(main, "__file__", _MISSING)
        spec = getattr(main, "__spec__", _MISSING)
        try:
            if file is not _MISSING:
                del main.__file__
            if spec is not _MISSING:
                main.__spec__ = None
            yield
        finally:
            if file is not _MISSING:
                main.__file__ = file
            if spec is not _MISSING:
                main.__spec__ = spec
