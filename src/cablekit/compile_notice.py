"""Say on stderr when Numba really compiles kernels (a first run), not when it loads them.

Numba's event API announces every compilation (``numba:compile``), and a kernel loaded
from the on-disk cache is no compilation, so the line appears only when a command is about
to spend seconds compiling: on the first run of a new installation, or after the kernels'
sources changed. Numba is imported by the first compiled call, not by cablekit's import:
the listener is registered when Numba is imported, never earlier.
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys
import threading

__all__ = ["MESSAGE", "compile_notice"]

MESSAGE = "compiling kernels (first run only; later runs load them from the cache)..."
"""The line written to stderr."""


class _Notice:
    """Writes :data:`MESSAGE` once, at the first ``numba:compile`` event while open."""

    def __init__(self, stream):
        self.stream = stream
        self.done = False
        self.lock = threading.Lock()
        self.listener = None
        self.hook = None

    def fire(self) -> None:
        with self.lock:
            if self.done:
                return
            self.done = True
        try:
            print(MESSAGE, file=self.stream or sys.stderr, flush=True)
        except (OSError, ValueError):  # a closed stderr: nothing to say it on
            pass

    def register(self) -> None:
        from numba.core import event

        notice = self

        class Listener(event.Listener):
            def on_start(self, ev):
                notice.fire()

            def on_end(self, ev):
                pass

        self.listener = Listener()
        event.register("numba:compile", self.listener)

    def __enter__(self):
        if "numba" in sys.modules:
            self.register()
        else:
            self.hook = _AfterImport("numba", self.register)
            sys.meta_path.insert(0, self.hook)
        return self

    def __exit__(self, *exc):
        if self.hook is not None and self.hook in sys.meta_path:
            sys.meta_path.remove(self.hook)
        if self.listener is not None:
            from numba.core import event

            event.unregister("numba:compile", self.listener)
        return False


class _AfterImport(importlib.abc.MetaPathFinder):
    """Calls ``then()`` once the top-level module ``name`` has been imported."""

    def __init__(self, name: str, then):
        self.name = name
        self.then = then

    def find_spec(self, fullname, path, target=None):
        if fullname != self.name:
            return None
        sys.meta_path.remove(self)  # the real finders locate it
        spec = importlib.util.find_spec(fullname)
        if spec is None or spec.loader is None:
            return spec
        run = spec.loader.exec_module
        then = self.then

        def exec_module(module):
            run(module)
            then()

        spec.loader.exec_module = exec_module
        return spec


def compile_notice(stream=None) -> _Notice:
    """A context manager: while open, the first compilation of a kernel writes
    :data:`MESSAGE` to ``stream`` (default: ``sys.stderr`` at that moment), once.

    Parameters
    ----------
    stream : file-like, optional
        Where the notice goes; None for ``sys.stderr`` when a compilation starts.

    Returns
    -------
    context manager

    Examples
    --------
    >>> with compile_notice():  # doctest: +SKIP
    ...     run_the_command()
    """
    return _Notice(stream)
