"""``cablekit reproduce``: run the paper's whole study and write the report."""

from __future__ import annotations

from pathlib import Path

import typer


def register(app: typer.Typer) -> None:
    @app.command("reproduce")
    def reproduce_cmd(
        out: Path = typer.Option(
            ..., "--out", "-o", help="Output folder (new, empty, or a reproduction with --force)."
        ),
        quick: bool = typer.Option(
            False, "--quick", help="Coarse grids and a short simulation (seconds, for tests)."
        ),
        force: bool = typer.Option(
            False, "--force", help="Replace a reproduction folder written earlier (or interrupted)."
        ),
        progress: bool | None = typer.Option(
            None,
            "--progress/--no-progress",
            help="Progress by stage (default: on a terminal).",
        ),
    ) -> int:
        """Reproduce the paper: transmission and kinematic checks, the three-arrangement
        workspace (Fig. 6), the reference trajectory, the tilt experiment (Fig. 12) and the
        3-D view. Writes DIR/report.html, DIR/results.json and the figures. Exit 1 if a
        stage failed (the report is written all the same)."""
        from ..report import reproduce

        res = reproduce(out, quick=quick, force=force, progress=progress)
        for s in res.stages:
            mark = "ok    " if s.status == "ok" else "FAILED"
            line = f"{mark} {s.title} ({s.seconds:.1f} s)"
            typer.echo(line if s.status == "ok" else f"{line}: {s.error}")
        typer.echo(f"wrote {res.report} and {res.out / 'results.json'}")
        if not res.ok:
            typer.echo(
                f"error: {len(res.failed)} stage(s) failed: {', '.join(res.failed)}", err=True
            )
            return 1
        return 0
