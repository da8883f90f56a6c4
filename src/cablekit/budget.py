"""One work budget for every size argument: counts and memory checked before allocation.

Every entry point that turns a size argument into arrays or a loop (a grid ``step`` and
``bounds``, a sampling ``rate``, an integration ``dt`` and ``duration``, animation ``frames``,
Monte Carlo ``samples``, design ``trials``) first computes how many points, samples, steps or
frames it will make and the memory they need, and calls :func:`check`. A request that does
not fit is refused with an :class:`~cablekit.errors.BudgetError` naming the argument, the
count and the bytes, before anything is allocated::

    --step 0.001 over --bounds [-1.9, 1.9, -1.6, 1.6, 0.3, 2.6] gives 2.8e10 points, 52 GiB;
    the limit is 12 GiB (half of this machine's 24 GiB; set CABLEKIT_MEMORY_LIMIT to change it)

Two limits, each from a keyword (:class:`Budget`), else an environment variable, else a
default:

- **memory** (bytes): ``Budget(memory=...)``, else ``CABLEKIT_MEMORY_LIMIT`` (``8GiB``,
  ``512 MB``, ``2e9``), else half of the machine's physical memory. A request above the
  memory the machine has available now is refused whatever the limit.
- **items** (points, samples, steps or frames of one call): ``Budget(items=...)``, else
  ``CABLEKIT_MAX_ITEMS``, else :data:`DEFAULT_MAX_ITEMS`. It bounds the work of requests
  that need little memory (an integration of 1e299 steps).

The command line names its options (``--step``) where the library names its keywords
(``step``): :func:`argument_names` maps one to the other for the duration of a command.
"""

from __future__ import annotations

import contextlib
import contextvars
import math
import os
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from types import MappingProxyType

from .errors import BudgetError, InputError

__all__ = [
    "Budget",
    "DEFAULT_MAX_ITEMS",
    "DEFAULT_MEMORY_FRACTION",
    "ENV_ITEMS",
    "ENV_MEMORY",
    "argument_names",
    "WORKER_BYTES",
    "check",
    "check_workers",
    "format_bytes",
    "format_count",
    "label",
    "machine_memory",
    "parse_bytes",
    "positive",
]

ENV_MEMORY = "CABLEKIT_MEMORY_LIMIT"
"""Environment variable: the memory limit of one call (``8GiB``, ``512MB``, ``2e9``)."""

ENV_ITEMS = "CABLEKIT_MAX_ITEMS"
"""Environment variable: the largest count of points, samples, steps or frames of one call."""

DEFAULT_MEMORY_FRACTION = 0.5
"""Default memory limit as a fraction of the machine's physical memory."""

WORKER_BYTES = 256 * 2**20
"""Memory counted per worker process (each imports NumPy, Numba and cablekit): a request for
more processes than the memory budget holds is refused before any is started."""

DEFAULT_MAX_ITEMS = 10**10
"""Default largest count of one call: 1e10 (hours of work even for a compiled kernel)."""

_UNITS = {
    "": 1,
    "b": 1,
    "k": 10**3,
    "kb": 10**3,
    "m": 10**6,
    "mb": 10**6,
    "g": 10**9,
    "gb": 10**9,
    "t": 10**12,
    "tb": 10**12,
    "kib": 2**10,
    "mib": 2**20,
    "gib": 2**30,
    "tib": 2**40,
}

_NAMES: contextvars.ContextVar[Mapping[str, str]] = contextvars.ContextVar(
    "cablekit_argument_names", default=MappingProxyType({})
)


def parse_bytes(value, name: str = "memory") -> int:
    """A number of bytes from ``8GiB``, ``512 MB``, ``2e9`` or an integer.

    Parameters
    ----------
    value : str, int or float
        A size with an optional binary or decimal unit (``8GiB``, ``512 MB``), or a number of
        bytes.
    name : str
        The argument's name in the error.

    Returns
    -------
    int
        Bytes, at least 1.

    Raises
    ------
    InputError
        Naming ``name`` when the text is not a positive, finite size.
    """
    if isinstance(value, bool):
        raise InputError(f"{name}: expected a size in bytes (e.g. 8GiB), got {value!r}")
    if isinstance(value, int | float):
        number, unit = float(value), ""
    else:
        m = re.fullmatch(r"\s*([0-9.eE+-]+)\s*([A-Za-z]*)\s*", str(value))
        if m is None or m.group(2).lower() not in _UNITS:
            raise InputError(f"{name}: expected a size in bytes (e.g. 8GiB), got {value!r}")
        try:
            number = float(m.group(1))
        except ValueError:
            raise InputError(
                f"{name}: expected a size in bytes (e.g. 8GiB), got {value!r}"
            ) from None
        unit = m.group(2).lower()
    total = number * _UNITS[unit]
    if not (math.isfinite(total) and total >= 1):
        raise InputError(f"{name}: expected a positive, finite size in bytes, got {value!r}")
    return int(total)


def _parse_items(value, name: str) -> int:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a positive count, got {value!r}") from None
    if isinstance(value, bool) or not (math.isfinite(v) and v >= 1):
        raise InputError(f"{name}: expected a positive count, got {value!r}")
    return int(v)


@dataclass(frozen=True)
class Budget:
    """Limits of one call; a field left None comes from the environment or the default.

    Attributes
    ----------
    memory : int or str, optional
        Largest memory of the call's arrays (bytes, or a size such as ``"8GiB"``).
    items : int, optional
        Largest count of points, samples, steps or frames.
    """

    memory: int | str | None = None
    items: int | None = None

    def __post_init__(self):
        if self.memory is not None:
            object.__setattr__(self, "memory", parse_bytes(self.memory, "budget.memory"))
        if self.items is not None:
            object.__setattr__(self, "items", _parse_items(self.items, "budget.items"))

    def memory_limit(self) -> tuple[int, str]:
        """The memory limit (bytes) and where it comes from (for messages)."""
        if self.memory is not None:
            return int(self.memory), "the budget's memory"
        env = os.environ.get(ENV_MEMORY)
        if env:
            return parse_bytes(env, ENV_MEMORY), ENV_MEMORY
        total, _ = machine_memory()
        if total is None:
            return 8 * 2**30, f"the default without a known machine size; set {ENV_MEMORY}"
        limit = int(DEFAULT_MEMORY_FRACTION * total)
        return limit, (
            f"half of this machine's {format_bytes(total)}; set {ENV_MEMORY} to change it"
        )

    def items_limit(self) -> tuple[int, str]:
        """The largest count and where it comes from."""
        if self.items is not None:
            return int(self.items), "the budget's items"
        env = os.environ.get(ENV_ITEMS)
        if env:
            return _parse_items(env, ENV_ITEMS), ENV_ITEMS
        return DEFAULT_MAX_ITEMS, f"the default; set {ENV_ITEMS} to change it"


def as_budget(budget) -> Budget:
    """``budget`` as a :class:`Budget` (None: the environment and the defaults)."""
    if budget is None:
        return Budget()
    if not isinstance(budget, Budget):
        raise InputError(f"budget: expected a cablekit.budget.Budget, got {budget!r}")
    return budget


def machine_memory() -> tuple[int | None, int | None]:
    """(physical, available now) memory of this machine in bytes; None where unknown."""
    total = avail = None
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                key, _, rest = line.partition(":")
                if key in ("MemTotal", "MemAvailable"):
                    v = int(rest.split()[0]) * 1024
                    total, avail = (v, avail) if key == "MemTotal" else (total, v)
    except (OSError, ValueError, IndexError):
        pass
    if total is None:
        with contextlib.suppress(ValueError, OSError, AttributeError):
            total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    return total, avail


def format_bytes(n: float) -> str:
    """``26 GiB``, ``512 MiB``, ``3.1e+12 TiB`` (binary units).

    Parameters
    ----------
    n : float
        A number of bytes (inf for no bound).

    Returns
    -------
    str
    """
    if not math.isfinite(n):
        return "an unbounded amount of memory"
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            v = n / size
            if v >= 1e4:
                return f"{format_count(v)} {unit}"
            return f"{v:.3g} {unit}" if v < 100 else f"{v:.0f} {unit}"
    return f"{n:.0f} bytes"


def format_count(n: float) -> str:
    """``30,888`` below a million, ``2.8e10`` above.

    Parameters
    ----------
    n : float
        A count (inf for no bound).

    Returns
    -------
    str
    """
    if not math.isfinite(n):
        return "infinitely many"
    if n < 1e6:
        return f"{int(n):,}"
    mant, _, exp = f"{n:.2g}".partition("e")
    return f"{mant}e{int(exp)}" if exp else mant


@contextlib.contextmanager
def argument_names(**names: str) -> Iterator[None]:
    """Name keywords as the command line does (``step='--step'``) inside the block.

    Parameters
    ----------
    **names : str
        Per keyword, the name errors use for it inside the block (``step='--step'``).

    Returns
    -------
    context manager
        Restores the previous names on exit.
    """
    token = _NAMES.set(MappingProxyType({**_NAMES.get(), **names}))
    try:
        yield
    finally:
        _NAMES.reset(token)


def label(name: str) -> str:
    """The argument ``name`` as the caller knows it (``--step`` from the CLI, else ``step``).

    Parameters
    ----------
    name : str
        The keyword argument's name in the Python API.

    Returns
    -------
    str
        The name set by :func:`argument_names`, else ``name``.
    """
    return _NAMES.get().get(name, name)


def given(**values) -> str:
    """``--step 0.001 over --bounds [...]``: the arguments a count comes from."""
    parts = []
    for name, v in values.items():
        if isinstance(v, list | tuple):
            v = "[" + ", ".join(f"{float(x):g}" for x in v) + "]"
        elif isinstance(v, float):
            v = f"{v:g}"
        parts.append(f"{label(name)} {v}")
    return " over ".join(parts)


def positive(value, name: str, unit: str, *, what: str = "a positive number") -> float:
    """``value`` as a finite float > 0 that is a normal number, or an error naming ``name``.

    Subnormal values (below 2.2e-308) are refused: a count or a reciprocal built from them
    overflows.

    Parameters
    ----------
    value : float
        The number to check (anything ``float()`` takes; a bool is refused).
    name : str
        The argument's name in the error (through :func:`label`).
    unit : str
        Its unit in the error.
    what : str
        What was expected, in the error.

    Returns
    -------
    float
    """
    try:
        v = float(value)
    except (TypeError, ValueError, OverflowError):
        raise InputError(f"{label(name)}: expected {what} ({unit}), got {value!r}") from None
    if isinstance(value, bool) or not math.isfinite(v) or v <= 0:
        raise InputError(f"{label(name)}: expected {what} ({unit}), got {value!r}")
    if v < 2.2250738585072014e-308:
        raise InputError(
            f"{label(name)}: {v:.3g} {unit} is below the smallest normal number (2.2e-308); "
            "the counts built from it overflow"
        )
    return v


def check(
    count: float,
    *,
    what: str,
    given: str,
    bytes_each: float = 0.0,
    fixed_bytes: float = 0.0,
    budget: Budget | None = None,
) -> int:
    """Refuse a request of ``count`` items that does not fit the budget; return the count.

    Parameters
    ----------
    count : float
        Number of points, samples, steps or frames (may be inf when it overflows).
    what : str
        Their name, plural (``points``).
    given : str
        The arguments the count comes from, as the caller named them (see :func:`given`).
    bytes_each : float
        Memory per item (bytes).
    fixed_bytes : float
        Memory independent of the count (scratch, bytes).
    budget : Budget, optional

    Returns
    -------
    int

    Raises
    ------
    BudgetError
        Naming the arguments, the count, the bytes and the limit.
    """
    b = as_budget(budget)
    try:
        count = float(count)
    except OverflowError:  # an int beyond the float range
        count = math.inf
    if not math.isfinite(count):
        raise BudgetError(f"{given} gives more {what} than can be counted (overflow)")
    need = count * bytes_each + fixed_bytes
    amount = format_count(count) + f" {what}"
    if bytes_each or fixed_bytes:
        amount += f", {format_bytes(need)}"
    mem, mem_source = b.memory_limit()
    if need > mem:
        raise BudgetError(
            f"{given} gives {amount}; the limit is {format_bytes(mem)} ({mem_source})"
        )
    _, avail = machine_memory()
    if avail is not None and need > avail:
        raise BudgetError(
            f"{given} gives {amount}; this machine has {format_bytes(avail)} available"
        )
    items, items_source = b.items_limit()
    if count > items:
        raise BudgetError(
            f"{given} gives {amount}; the limit is {format_count(items)} {what} ({items_source})"
        )
    return int(count)


def check_workers(n: int, name: str, *, shown=None, budget: Budget | None = None) -> int:
    """Refuse more worker processes than the budget's memory holds (:data:`WORKER_BYTES`
    each); return ``n``.

    Parameters
    ----------
    n : int
        Worker processes asked for (already checked to be an integer >= 1).
    name : str
        The argument they come from (``workers``, ``scheduler``), as the Python API names it.
    shown : object, optional
        The argument's value as given (``'local:64'``), for the message; default ``n``.
    budget : Budget, optional

    Returns
    -------
    int

    Raises
    ------
    BudgetError
        Naming the argument, the number and the memory they need.
    """
    return check(
        n,
        what="worker processes",
        given=f"{label(name)} {n if shown is None else shown}",
        bytes_each=WORKER_BYTES,
        budget=budget,
    )
