"""Reproduce the paper's study in one call: :func:`reproduce` (``cablekit reproduce``).

The stages (:data:`cablekit.report.stages.STAGES`): transmission and kinematic checks, the
three-arrangement workspace comparison (Fig. 6), the reference trajectory in joint space,
the tilt experiment (Fig. 12 analogue) and the interactive view. The output folder gets
``report.html``, ``results.json`` (its schema: :data:`SCHEMA_PATH`), ``figures/*.png``,
``data/`` and ``view.html``.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from .. import __version__
from ..fileio import atomic_write, output_folder, to_jsonable
from ..results import Result, jsonable, new_axes
from . import stages as _stages
from .html import report_html
from .runner import Context, Stage, StageResult, run_stages

__all__ = ["reproduce", "ReproduceResult", "SCHEMA_PATH", "load_schema", "results_document"]

SCHEMA_PATH = Path(__file__).with_name("results.schema.json")
"""The JSON Schema that ``results.json`` follows."""

SCHEMA_ID = "cablekit-reproduce/1"


@dataclass(frozen=True)
class ReproduceResult(Result):
    """What :func:`reproduce` wrote.

    Follows the result protocol of :mod:`cablekit.results` (``ok``: every stage
    completed); the files are already written, so :meth:`save` is not needed.

    Attributes
    ----------
    out : Path
    status : str
        ``ok`` when every stage completed, ``failed`` otherwise.
    stages : tuple of StageResult
    results : dict
        The content of ``results.json``.
    report : Path
    """

    out: Path
    status: str
    stages: tuple[StageResult, ...]
    results: dict
    report: Path

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def failed(self) -> tuple[str, ...]:
        """Names of the stages that failed."""
        return tuple(s.name for s in self.stages if s.status != "ok")

    @property
    def message(self) -> str:
        n = len(self.stages)
        if self.ok:
            return f"{n} stages complete; report {self.report}"
        return f"{len(self.failed)} of {n} stages failed ({', '.join(self.failed)})"

    def to_dict(self) -> dict:
        """``out``, ``report``, ``ok``, ``status``, ``stages`` (name, status, seconds,
        error), ``failed`` and ``message``."""
        return jsonable(
            {
                "out": self.out,
                "report": self.report,
                "ok": self.ok,
                "status": self.status,
                "stages": [
                    {"name": s.name, "status": s.status, "seconds": s.seconds, "error": s.error}
                    for s in self.stages
                ],
                "failed": self.failed,
                "message": self.message,
            }
        )

    def plot(self, ax=None):
        """Seconds per stage (bars; failed stages in red).

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="ReproduceResult.plot")
        ax.barh(
            [s.name for s in self.stages],
            [s.seconds for s in self.stages],
            color=["C0" if s.status == "ok" else "C3" for s in self.stages],
        )
        ax.set_xlabel("seconds")
        ax.set_title(self.message)
        return ax


def load_schema() -> dict:
    """The JSON Schema of ``results.json``."""
    return json.loads(SCHEMA_PATH.read_text(encoding="utf-8"))


def results_document(results: list[StageResult], meta: dict) -> dict:
    """The ``results.json`` content (JSON types only).

    Parameters
    ----------
    results : list of StageResult
        The stages' results, in order.
    meta : dict
        The run's metadata (version, robot, times ...), at the top of the document.

    Returns
    -------
    dict
    """
    stages = {}
    for r in results:
        stages[r.name] = {
            "title": r.title,
            "status": r.status,
            "duration_s": r.seconds,
            "error": r.error,
            "figures": [p for p, _ in r.output.figures],
            "files": [p for p, _ in r.output.links],
            "numbers": r.output.numbers,
        }
    comparisons = [
        {
            "stage": r.name,
            "quantity": c.quantity,
            "ours": c.ours,
            "paper": c.paper,
            "unit": c.unit,
            "agrees": c.agrees,
            "note": c.note,
        }
        for r in results
        for c in r.output.comparisons
    ]
    doc = dict(meta, schema=SCHEMA_ID, stages=stages, comparisons=comparisons)
    return to_jsonable(doc)


def reproduce(
    out,
    *,
    quick: bool = False,
    force: bool = False,
    progress: bool | None = None,
    stages: tuple[Stage, ...] | None = None,
) -> ReproduceResult:
    """Run the paper's study and write the report.

    Parameters
    ----------
    out : path-like
        Output folder: new or empty, or (with ``force``) a reproduction folder written
        earlier by cablekit, complete or interrupted. A folder of anything else is refused.
        The folder's manifest (``cablekit-output.json``) says ``complete: true`` only once
        ``report.html`` and ``results.json`` are written.
    quick : bool
        Coarse grids, a short simulation, few frames (for tests; well under a minute).
    force : bool
        Replace a reproduction folder written earlier: the files its manifest lists are
        removed first (files that someone else put there stay).
    progress : bool, optional
        Show a progress display by stage (default: when stderr is a terminal).
    stages : tuple of Stage, optional
        The stages to run (default :data:`cablekit.report.stages.STAGES`).

    Returns
    -------
    ReproduceResult
        ``status`` is ``failed`` when a stage failed; the report is written all the same.
    """
    out = Path(out)
    with output_folder(out, "reproduction", force=force, label="--out") as folder:
        folder.make_dirs("figures", "--out")
        return _reproduce(out, quick, progress, stages)


def _reproduce(out: Path, quick: bool, progress, stages) -> ReproduceResult:

    mode = "quick" if quick else "default"
    settings = dict(_stages.SETTINGS[mode])
    ctx = Context(out=out, quick=quick, settings=settings)
    t0 = time.perf_counter()
    started = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
    results = run_stages(list(_stages.STAGES if stages is None else stages), ctx, progress=progress)

    status = "ok" if all(r.status == "ok" for r in results) else "failed"
    meta = {
        "cablekit_version": __version__,
        "created": started,
        "mode": mode,
        "settings": settings,
        "status": status,
        "duration_s": time.perf_counter() - t0,
    }
    doc = results_document(results, meta)
    atomic_write(out / "results.json", json.dumps(doc, indent=2, allow_nan=False) + "\n")
    html_meta = dict(meta, version=__version__)
    report = atomic_write(out / "report.html", report_html(results, html_meta))
    return ReproduceResult(out, status, tuple(results), doc, report)
