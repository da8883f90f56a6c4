"""``cablekit view``: an interactive 3-D view of a robot as one self-contained HTML file."""

from __future__ import annotations

from pathlib import Path

import typer

from ..errors import InputError
from ._common import ROBOT_HELP, load


def register(app: typer.Typer) -> None:
    @app.command("view")
    def view_cmd(
        robot: str = typer.Argument(..., metavar="ROBOT", help=ROBOT_HELP),
        reference: bool = typer.Option(
            False, "--reference", help="Play the paper's reference trajectory (70 s)."
        ),
        trajectory: Path | None = typer.Option(
            None,
            "--trajectory",
            help="Play a CSV table: t, x, y, z and optionally alpha, roll, pitch, yaw, "
            "tension_<cable> (e.g. a simulation's timeseries.csv).",
        ),
        waypoints: Path | None = typer.Option(
            None,
            "--waypoints",
            help="Play a waypoint file (CSV or YAML: t, x, y, z, alpha) as quintic segments.",
        ),
        workspace: Path | None = typer.Option(
            None, "--workspace", help="Show a saved workspace as points coloured by margin."
        ),
        gamma: float = typer.Option(0.0, "--gamma", help="Pulley moment for the tensions (N m)."),
        frames: int = typer.Option(
            300, "--frames", help="Largest number of animation frames (motions are resampled)."
        ),
        out: Path = typer.Option(Path("view.html"), "--out", "-o", help="The HTML file."),
        force: bool = typer.Option(False, "--force", help="Replace a view written earlier."),
        cable_model: str | None = typer.Option(
            None,
            "--cable-model",
            help="straight, elastic or catenary (default: the robot file's "
            "statics.cable_model); catenary draws each cable as its sagging curve at the "
            "equilibrium, with its sag in the hover text (docs/cable-models.md).",
        ),
    ) -> int:
        """Write an interactive 3-D view (frame, cables coloured by tension, platform, pulley
        and alpha, workspace, trajectory playback) that opens offline in a browser."""
        from ..fileio import check_output
        from ..viewer import write_view
        from ..viewer.inputs import read_trajectory, read_workspace
        from ..viewer.samples import check_frames

        given = [
            opt
            for opt, v in (
                ("--reference", reference),
                ("--trajectory", trajectory is not None),
                ("--waypoints", waypoints is not None),
            )
            if v
        ]
        if len(given) > 1:
            raise InputError(f"give one of --reference, --trajectory, --waypoints, not {given}")
        check_frames(frames)
        check_output(out, "view-html", force=force, label="--out")
        from ..sag import cable_model_of

        r = load(robot)
        cm = cable_model_of(r, cable_model)
        traj = None
        if reference:
            from ..trajectory import reference_trajectory
            from ..trajectory.reference import check_reference_robot

            check_reference_robot(r)
            traj = reference_trajectory()
        elif trajectory is not None:
            traj = read_trajectory(trajectory, r)
        elif waypoints is not None:
            from ..inputs import path_kind
            from ..trajectory.waypoints import load_waypoints

            if path_kind(waypoints) == "missing":
                raise InputError(f"--waypoints: no such file: {waypoints}")
            traj = load_waypoints(waypoints, r)
        if getattr(traj, "has_orientation", False):
            # A trajectory that turns the platform: frames with their rotations (the
            # scene solves the tensions at each).
            import numpy as np

            times = np.linspace(traj.start_time, traj.end_time, frames)
            s = traj.evaluate(times)
            traj = {"t": times, "position": s.position, "alpha": s.alpha, "rotation": s.rotation}
        ws = read_workspace(workspace) if workspace is not None else None
        try:
            scene = write_view(
                r,
                out,
                trajectory=traj,
                workspace=ws,
                gamma=gamma,
                max_frames=frames,
                force=force,
                cable_model=cm,
            )
        except OSError as exc:
            raise InputError(f"--out: cannot write {out}: {exc.strerror or exc}") from None
        what = f"{scene.n_frames} frames" if scene.animated else "still"
        typer.echo(f"wrote {out} ({r.name}, {what})")
        notes = list(traj.get("notes", ())) if isinstance(traj, dict) else []
        ws_robot = getattr(ws, "robot", None)
        if isinstance(ws_robot, str) and ws_robot != r.name:
            notes.append(f"the workspace was computed for {ws_robot}, not {r.name}")
        for note in notes + list(scene.notes):
            typer.echo(f"  {note}")
        return 0
