"""``cablekit trajectory``: joint space, tensions and limit checks along a trajectory, with
export for a controller; ``cablekit reconstruct``: poses from a motor-angle log."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import typer

from ..errors import InputError
from ._common import ROBOT_HELP, emit_json, load


def violation_text(v: dict) -> str:
    """A violation record in words, with its unit; the worst value and the limit only when
    both are numbers (an equilibrium or a degenerate branch has neither)."""
    from ..trajectory.limits import QUANTITIES
    from ._tables import number

    head, _, _ = QUANTITIES.get(v["quantity"], "").partition(",")
    unit = head if head in ("m", "m/s", "N", "N m", "rad/s") else ""
    name = f" {v['name']}" if v["name"] else ""
    text = f"{v['quantity']}{name} from t = {number(v['first_time'], 's')} ({v['count']} samples)"
    worst, limit = number(v["value"], unit), number(v["limit"], unit)
    if "n/a" not in (worst, limit):
        text += f", worst {worst} vs limit {limit}"
    return text


def _print_summary(summary: dict) -> None:
    def fmt(v, unit=""):
        return "n/a" if v is None else f"{v:.6g}{unit}"

    typer.echo(f"robot            {summary['robot']}")
    typer.echo(f"duration         {summary['duration_s']:.6g} s, {summary['samples']} samples")
    typer.echo(f"dynamics         {summary['dynamics']} ({summary['static_model']} model)")
    if "cable_model" in summary:
        typer.echo(f"cable model      {summary['cable_model']}")
    typer.echo(f"max cable speed  {fmt(summary['max_cable_speed'], ' m/s')}")
    typer.echo(
        f"tension range    {fmt(summary['min_tension'])} .. {fmt(summary['max_tension'], ' N')}"
    )
    typer.echo(f"max motor torque {fmt(summary['max_motor_torque'], ' N m')}")
    typer.echo(f"feasible         {'yes' if summary['feasible'] else 'no'}")
    for v in summary["violations"]:
        typer.echo(f"  violation: {violation_text(v)}")
    for f in summary.get("files", []):
        typer.echo(f"wrote            {f}")
    if summary.get("figures_skipped"):
        typer.echo(f"figures          skipped: {summary['figures_skipped']}")


def register(app: typer.Typer) -> None:
    @app.command("trajectory")
    def trajectory_cmd(
        robot: str = typer.Argument(..., metavar="ROBOT", help=ROBOT_HELP),
        reference: bool = typer.Option(
            False, "--reference", help="The paper's 7-segment, 70-s test trajectory."
        ),
        waypoints: Path | None = typer.Option(
            None,
            "--waypoints",
            help="A waypoint file (CSV or YAML: t, x, y, z[, alpha][, orientation]).",
        ),
        rate: float = typer.Option(1000.0, "--rate", help="Samples per second (Hz)."),
        out: Path | None = typer.Option(None, "--out", help="Folder for the output files."),
        fmt: str = typer.Option("csv", "--format", help="Table format: csv, mat or json."),
        dynamics: str = typer.Option(
            "quasi-static", "--dynamics", help="quasi-static (adds m a, I_p alpha'') or static."
        ),
        gamma: float = typer.Option(0.0, "--gamma", help="Moment on the pulley (N m)."),
        rates: bool = typer.Option(
            False, "--rates", help="Also export rates, accelerations and motor torques."
        ),
        plots: bool = typer.Option(
            True, "--plots/--no-plots", help="Write figures under --out (needs the plot extra)."
        ),
        force: bool = typer.Option(
            False, "--force", help="Replace a trajectory output folder written earlier."
        ),
        euler: str | None = typer.Option(
            None,
            "--euler",
            help="Euler sequence of the waypoints' euler1..3 columns: xyz (roll-pitch-yaw), "
            "zyx, ... extrinsic; XYZ, ZYX, ... intrinsic (docs/conventions.md).",
        ),
        degrees: bool = typer.Option(
            False, "--degrees", help="The waypoints' orientation angles are in degrees."
        ),
        cable_model: str | None = typer.Option(
            None,
            "--cable-model",
            help="straight, elastic or catenary (default: the robot file's "
            "statics.cable_model): the paid-out lengths, speeds and motor angles at each "
            "sample's static equilibrium under that model (docs/cable-models.md).",
        ),
        as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
    ) -> int:
        """Joint space, tensions and limit checks along a trajectory; export for a controller.

        Exit status 1 when a limit is broken (the outputs are still written).
        """
        from ..fileio import atomic_write, check_output, output_folder, to_jsonable
        from ..spatial import check_euler_sequence
        from ..trajectory import joint_space_profile, reference_trajectory
        from ..trajectory.export import FORMATS
        from ..trajectory.reference import check_reference_robot
        from ..trajectory.waypoints import load_waypoints

        if reference == (waypoints is not None):
            raise InputError("give exactly one of --reference or --waypoints FILE")
        if fmt not in FORMATS:
            raise InputError(f"--format: expected one of {list(FORMATS)}, got {fmt!r}")
        if not (math.isfinite(rate) and rate > 0):
            raise InputError(f"--rate: expected a positive sampling rate (Hz), got {rate}")
        if euler is not None:
            check_euler_sequence(euler, "--euler")
        if out is not None:
            check_output(out, "trajectory", force=force, label="--out")
        r = load(robot)
        from ..sag import cable_model_of

        cm = cable_model_of(r, cable_model)
        if out is not None:
            # Before the folder is made: the table's motor columns need the radius.
            r.require("the export for a controller (motor angles)", "drum_radius")
        if reference:
            check_reference_robot(r)
            traj = reference_trajectory()
        else:
            traj = load_waypoints(waypoints, r, euler=euler, degrees=degrees)
        prof = joint_space_profile(r, traj, rate=rate, dynamics=dynamics, gamma=gamma)
        if cm != "straight":
            from ..trajectory.sag import sag_profile

            prof = sag_profile(prof, cable_model=cm, gamma=gamma)
        summary = prof.summary()
        summary["cable_model"] = cm
        summary["trajectory"] = "reference" if reference else str(waypoints)
        summary["rate_hz"] = rate
        if out is not None:
            with output_folder(out, "trajectory", force=force, label="--out"):
                files = [str(prof.save(out / f"trajectory.{fmt}", format=fmt, rates=rates))]
                if plots:
                    if importlib.util.find_spec("matplotlib") is None:
                        summary["figures_skipped"] = "matplotlib is not installed (extra 'plot')"
                    else:
                        from ..trajectory.plot import plot_profile

                        figs = plot_profile(prof, directory=out / "figures")
                        files += [str(out / "figures" / f"{n}.png") for n in figs]
                summary_path = out / "summary.json"
                files.append(str(summary_path))
                summary["files"] = files
                atomic_write(
                    summary_path,
                    json.dumps(to_jsonable(summary), indent=2, allow_nan=False) + "\n",
                )
        if as_json:
            emit_json(summary)
        else:
            _print_summary(summary)
        return 0 if prof.feasible else 1

    @app.command("reconstruct")
    def reconstruct_cmd(
        robot: str = typer.Argument(..., metavar="ROBOT", help=ROBOT_HELP),
        log: Path = typer.Argument(
            ..., help="CSV log: t and one column per motor (motor_<name> or <name>, rad)."
        ),
        out: Path | None = typer.Option(None, "--out", help="Write the poses to this CSV."),
        block: int = typer.Option(500, "--block", help="Samples per batched solve."),
        force: bool = typer.Option(
            False, "--force", help="Replace a reconstruction table written earlier."
        ),
        as_json: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
    ) -> int:
        """Platform poses from measured motor angles (warm-started forward kinematics).

        Exit status 1 when some sample does not converge.
        """
        from ..budget import argument_names
        from ..fileio import check_output
        from ..trajectory.export import write_csv
        from ..trajectory.reconstruct import read_motor_log, reconstruct_trajectory

        if out is not None:
            check_output(out, "reconstruction-csv", force=force, label="--out")
        r = load(robot)
        t, th = read_motor_log(log, r)
        # Errors about the angles name the log (its samples count from the first data row).
        with argument_names(motor_angles=f"{log}: motor angles", t=f"{log}: column t"):
            rec = reconstruct_trajectory(r, t, th, block=block)
        summary = {"robot": r.name, **rec.summary()}
        if out is not None:
            cols = rec.columns(r)
            summary["files"] = [str(write_csv(out, cols, kind="reconstruction-csv", force=force))]
        if as_json:
            emit_json(summary)
        else:
            for k, v in summary.items():
                typer.echo(f"{k:<19}{v}")
        return 0 if rec.success.all() else 1
