"""One progress display for every long-running command (a Rich bar on stderr, or nothing).

Library functions take a ``progress`` argument (``True``, ``False`` or ``None`` for "on a
terminal only") and open a :class:`ProgressBar`; when it is off, every method is a no-op,
so the calling code has no branches of its own.
"""

from __future__ import annotations

import sys

__all__ = ["ProgressBar"]


class ProgressBar:
    """A counted progress bar on stderr.

    Parameters
    ----------
    label : str
        Shown before the bar (and updated by :meth:`update`).
    total : int
        Number of units of work.
    unit : str
        Shown after the count (``points``, ``stages``...).
    enabled : bool or None
        None: only when stderr is a terminal.
    transient : bool
        Remove the bar when done (keep it for a display of stages).
    elapsed : bool
        Show the elapsed time instead of the time remaining.

    Examples
    --------
    >>> with ProgressBar("work", 3, unit="items", enabled=False) as bar:
    ...     for _ in range(3):
    ...         bar.advance()
    """

    def __init__(
        self,
        label: str,
        total: int,
        *,
        unit: str = "",
        enabled: bool | None = None,
        transient: bool = True,
        elapsed: bool = False,
    ):
        self.enabled = bool(sys.stderr.isatty() if enabled is None else enabled) and total > 0
        self._bar = None
        if not self.enabled:
            return
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._bar = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn(unit),
            TimeElapsedColumn() if elapsed else TimeRemainingColumn(),
            console=Console(stderr=True),
            transient=transient,
        )
        self._task = self._bar.add_task(label, total=total)

    def __enter__(self) -> ProgressBar:
        if self._bar is not None:
            self._bar.start()
        return self

    def __exit__(self, *exc) -> bool:
        if self._bar is not None:
            self._bar.stop()
        return False

    def advance(self, n: int = 1) -> None:
        """Count ``n`` more units done."""
        if self._bar is not None:
            self._bar.advance(self._task, n)

    def update(self, *, completed: int | None = None, label: str | None = None) -> None:
        """Set the count of units done and/or the label."""
        if self._bar is not None:
            self._bar.update(self._task, completed=completed, description=label)

    def print(self, message: str) -> None:
        """A line above the bar (Rich markup allowed)."""
        if self._bar is not None:
            self._bar.console.print(message)
