"""Exceptions raised by cablekit.

Every exception subclasses :class:`CablekitError` and a matching builtin, so that
callers can catch either. Expected outcomes of a computation (an infeasible pose, a
solver that did not converge) are *not* exceptions: they are reported in result
objects with a status.
"""

from __future__ import annotations

import importlib


class CablekitError(Exception):
    """Base class of every error raised by cablekit."""


class RobotDefinitionError(CablekitError, ValueError):
    """A robot description is invalid.

    Parameters
    ----------
    problems : list of (path, message)
        Each problem with the dotted field path where it was found
        (``cables[3].anchor``) and what was expected and given.
    source : str, optional
        The file or built-in name the description came from.
    """

    def __init__(self, problems: list[tuple[str, str]] | str, source: str | None = None):
        if isinstance(problems, str):
            problems = [("", problems)]
        self.problems = list(problems)
        self.source = source
        super().__init__(self._format())

    def _format(self) -> str:
        where = f"{self.source}: " if self.source else ""
        lines = [f"{p}: {m}" if p else m for p, m in self.problems]
        if len(lines) == 1:
            return where + lines[0]
        return where + f"{len(lines)} problems\n" + "\n".join("  " + s for s in lines)


class ShapeError(CablekitError, ValueError):
    """An array argument has the wrong shape."""


class InputError(CablekitError, ValueError):
    """An argument or an input file is invalid (not a robot description)."""


class InputFileError(InputError):
    """An input file cannot be read or parsed.

    Raised by :mod:`cablekit.inputs`; the message names the file, the field (when the
    problem is inside a document), the reason and the place in the file.

    Parameters
    ----------
    reason : str
        What is wrong (``integer of 400 digits is beyond the range of a float``).
    source : str, optional
        The file.
    field : str, optional
        The field path inside the document (``cables[3].anchor``).
    line, column : int, optional
        1-based position in the file.
    """

    def __init__(
        self,
        reason: str,
        source: str | None = None,
        *,
        field: str | None = None,
        line: int | None = None,
        column: int | None = None,
    ):
        self.reason = reason
        self.source = source
        self.field = field or None
        self.line = line
        self.column = column
        super().__init__(self._format())

    @property
    def detail(self) -> str:
        """The reason with its place in the file, without the file and the field."""
        if self.line is None:
            return self.reason
        where = f"line {self.line}" + (f", column {self.column}" if self.column else "")
        return f"{self.reason} ({where})"

    def _format(self) -> str:
        parts = [p for p in (self.source, self.field) if p]
        return ": ".join([*parts, self.detail])


class MissingExtraError(CablekitError, ImportError):
    """An optional dependency needed by a feature is not installed."""

    def __init__(self, feature: str, extra: str, module: str):
        super().__init__(
            f"{feature} needs the optional dependency '{module}': "
            f"install it with  pip install 'cablekit[{extra}]'"
        )


def require(module: str, *, feature: str, extra: str):
    """Import an optional module or raise :class:`MissingExtraError` naming the extra."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:  # pragma: no cover - exercised only without the extra
        raise MissingExtraError(feature, extra, module.split(".")[0]) from exc


class BudgetError(InputError):
    """A size argument asks for more points, samples, steps or frames (or more memory) than
    the work budget allows (:mod:`cablekit.budget`); the message names the argument, the
    count, the bytes and the limit."""


class OutputPathError(InputError):
    """An output path cannot be written without losing something cablekit did not create.

    Raised before anything is computed or written: the path is a file or folder of another
    kind, a device, FIFO, socket or dangling link, or a cablekit output that ``force`` was
    not given to replace.
    """
