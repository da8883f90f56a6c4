"""Run the stages of a study one after another, recording what each produced or why it failed.

A stage is a function ``stage(context) -> StageOutput``. An exception inside a stage does not
stop the study: the stage is recorded as failed with its error and traceback, later stages
still run (those that need its results fail with a clear message), and the report is written.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from rich.markup import escape

from ..progress import ProgressBar

__all__ = ["Stage", "StageOutput", "StageResult", "Context", "run_stages", "Comparison"]

STATUSES = ("ok", "failed")


@dataclass
class Comparison:
    """One of our numbers beside the paper's.

    ``agrees`` is True/False where the paper's statement can be checked, None where the
    paper gives no comparable number.
    """

    quantity: str
    ours: float | str | None
    paper: float | str | None
    unit: str = ""
    agrees: bool | None = None
    note: str = ""


@dataclass
class StageOutput:
    """What a stage produced.

    Attributes
    ----------
    numbers : dict
        Headline numbers (JSON types), written to results.json.
    tables : list of (title, header, rows)
        Tables for the report.
    figures : list of (path, caption)
        Figure files, relative to the output directory.
    comparisons : list of Comparison
    notes : list of str
        Sentences for the report (assumptions, what a number means).
    links : list of (path, label)
        Other files of the output (the interactive view).
    """

    numbers: dict = field(default_factory=dict)
    tables: list = field(default_factory=list)
    figures: list = field(default_factory=list)
    comparisons: list = field(default_factory=list)
    notes: list = field(default_factory=list)
    links: list = field(default_factory=list)


@dataclass
class StageResult:
    name: str
    title: str
    status: str
    seconds: float
    output: StageOutput
    error: str | None = None
    traceback: str | None = None


@dataclass
class Context:
    """What the stages share: the output folder, the mode and earlier stages' results."""

    out: Path
    quick: bool
    settings: dict
    shared: dict = field(default_factory=dict)

    @property
    def figures_dir(self) -> Path:
        return self.out / "figures"

    def need(self, key: str, stage: str):
        """A result of an earlier stage, or an error naming the stage that should have made it."""
        if key not in self.shared:
            raise RuntimeError(f"needs the results of the {stage!r} stage, which failed")
        return self.shared[key]


@dataclass(frozen=True)
class Stage:
    """A step of the study.

    ``claims`` are (quantity, the paper's value) pairs the stage compares with; when the
    stage fails they are still listed in the report, marked as not computed.
    """

    name: str
    title: str
    run: Callable[[Context], StageOutput]
    claims: tuple[tuple[str, str], ...] = ()


def run_stages(
    stages: list[Stage], context: Context, *, progress: bool | None = None
) -> list[StageResult]:
    """Run every stage; return their results in order (failures included).

    Parameters
    ----------
    stages : list of Stage
        The stages, in order.
    context : Context
        What they share: the output folder, the mode and earlier stages' results.
    progress : bool, optional
        Show a progress bar (default: when the output is a terminal).
    """
    results = []
    bar = ProgressBar(
        "reproduce", len(stages), unit="stages", enabled=progress, transient=False, elapsed=True
    )
    with bar:
        for st in stages:
            bar.update(label=st.title)
            t0 = time.perf_counter()
            try:
                out = st.run(context)
                res = StageResult(st.name, st.title, "ok", time.perf_counter() - t0, out)
            except Exception as exc:  # a failed stage is reported, never fatal
                res = StageResult(
                    st.name,
                    st.title,
                    "failed",
                    time.perf_counter() - t0,
                    StageOutput(
                        comparisons=[
                            Comparison(
                                q, None, p, agrees=None, note="not computed: the stage failed"
                            )
                            for q, p in st.claims
                        ]
                    ),
                    error=f"{type(exc).__name__}: {exc}",
                    traceback=traceback.format_exc(),
                )
            results.append(res)
            mark = "[green]ok[/green]" if res.status == "ok" else "[red]failed[/red]"
            bar.print(f"{mark}  {escape(res.title)} ({res.seconds:.1f} s)")
            bar.advance()
    return results
