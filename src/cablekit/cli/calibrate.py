"""``cablekit calibrate``: identify a robot's geometric errors from its log."""

from __future__ import annotations

from pathlib import Path

import typer

from ._common import ROBOT_HELP, emit_json, load


def _priors(items: list[str]) -> dict:
    from ..errors import InputError

    out = {}
    for it in items:
        name, sep, value = it.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep or not name.strip():
            raise InputError(f"--prior: expected NAME=SIGMA (e.g. exit[3].x=0.001), got {it!r}")
    return out


def register(app: typer.Typer) -> None:
    @app.command("calibrate")
    def calibrate(
        robot: str = typer.Argument(..., metavar="ROBOT", help=ROBOT_HELP),
        log: Path = typer.Argument(..., help="The robot's log: CSV or .mat (docs/calibration.md)."),
        out: Path = typer.Option(..., "--out", help="Write the calibrated robot file here."),
        report: Path | None = typer.Option(
            None, "--report", help="Write a report folder: result.json, tables, figure."
        ),
        params: str | None = typer.Option(
            None,
            "--params",
            help="Parameters to fit, e.g. 'exit anchor[2] drum_radius' (default: all).",
        ),
        prior: list[str] = typer.Option(
            [], "--prior", help="NAME=SIGMA: a Gaussian prior about the nominal (repeatable)."
        ),
        model: str = typer.Option(
            "auto",
            "--model",
            help="rigid (lengths at measured positions), elastic (the pose through the "
            "elastic equilibrium, against the IMU and positions) or auto (rigid with positions).",
        ),
        loss: str = typer.Option("linear", "--loss", help="linear, soft_l1, huber, cauchy."),
        max_gap: float | None = typer.Option(
            None, "--max-gap", help="Longest time step in the log (s); default 10 median steps."
        ),
        force: bool = typer.Option(False, "--force", help="Replace outputs written earlier."),
        as_json: bool = typer.Option(False, "--json", help="Print every number as JSON."),
    ) -> int:
        """Identify exit points, anchors, drum radii, encoder offsets and the IMU mounting
        from a log with measured positions, the IMU, or both; write the corrected robot file.

        Exit status 1, and no file written, when the fit does not converge.
        """
        import sys

        import numpy as np

        from ..calibration import identify, read_log, write_calibrated_robot, write_report
        from ..fileio import check_output, output_folder

        check_output(out, "robot-file", force=force, label="--out")
        if report is not None:
            check_output(report, "calibration-report", force=force, label="--report")
        r = load(robot)
        data = read_log(log, r, max_gap=max_gap)
        res = identify(r, data, params=params, priors=_priors(prior), model=model, loss=loss)
        summary = res.to_dict()
        tilt = None
        if res.ok and data.imu_rotation is not None:
            from ..calibration import tilt_prediction

            # The tilt check solves two equilibria per sample: at most 200 samples.
            pick = np.unique(np.linspace(0, data.n_samples - 1, 200).astype(int))
            tilt = tilt_prediction(r, res, data.take(pick))
            summary["tilt"] = {k: v for k, v in tilt.items() if not isinstance(v, np.ndarray)}
        files = []
        if res.ok:
            origin = f"calibrated {r.name} from {Path(log).name}"
            files.append(write_calibrated_robot(r, res, out, origin=origin, force=force))
        if report is not None:
            with output_folder(report, "calibration-report", force=force, label="--report"):
                files += write_report(res, report, tilt=tilt)
        summary["files"] = [str(f) for f in files]
        if as_json:
            emit_json(summary)
        else:
            typer.echo(res.message)
            for row in res.table():
                typer.echo(f"  {row['name']:<20}{row['estimate']:+.4e} +- {row['sigma']:.2e}")
            for u in res.unobservable:
                combo = " ".join(f"{c:+.2f} {n}" for n, c in u["combination"].items())
                hint = f" ({u['hint']})" if u.get("hint") else ""
                typer.echo(f"  not observable: {combo}{hint}")
            if tilt is not None:
                typer.echo(
                    f"tilt vs the IMU: max error {tilt['max_error_nominal']:.3g} deg (nominal) "
                    f"-> {tilt['max_error_calibrated']:.3g} deg (calibrated)"
                )
            for f in files:
                typer.echo(f"wrote {f}")
        if not res.ok:
            print(f"error: {res.message}", file=sys.stderr)
            return 1
        return 0

    @app.command("calibrate-plan", hidden=True)
    def calibrate_plan(
        robot: str = typer.Argument(..., metavar="ROBOT", help=ROBOT_HELP),
        poses: int = typer.Option(..., "--poses", help="Number of calibration poses."),
        out: Path = typer.Option(
            ..., "--out", help="Write the trajectory (joint-space CSV) through the poses here."
        ),
        step: float = typer.Option(0.2, "--step", help="Candidate grid step (m)."),
        segment_time: float = typer.Option(
            5.0, "--segment-time", help="Duration of each rest-to-rest segment (s)."
        ),
        margin: float = typer.Option(2.0, "--margin", help="Tension margin of a candidate (N)."),
        channels: str = typer.Option(
            "position+imu",
            "--channels",
            help="What the log will record: position+imu (rigid model) or imu (elastic model).",
        ),
        force: bool = typer.Option(False, "--force", help="Replace a table written earlier."),
        as_json: bool = typer.Option(False, "--json", help="Print every number as JSON."),
    ) -> int:
        """`cablekit calibrate plan ROBOT --poses N --out FILE`: the N wrench-feasible poses
        that maximise D-optimality, as a quintic trajectory in joint space.

        Exit status 1, and no file written, when the trajectory breaks a limit.
        """
        import sys

        from ..calibration.plan import plan_poses
        from ..fileio import check_output
        from ..trajectory.export import profile_columns, write_csv

        check_output(out, "trajectory-csv", force=force, label="--out")
        plan = plan_poses(
            load(robot),
            poses,
            step=step,
            segment_time=segment_time,
            margin=margin,
            channels=channels,
        )
        summary = plan.to_dict()
        files = []
        if plan.ok:
            cols = profile_columns(plan.profile)
            files.append(write_csv(out, cols, kind="trajectory-csv", force=force))
        summary["files"] = [str(f) for f in files]
        if as_json:
            emit_json(summary)
        else:
            typer.echo(plan.message)
            for f in files:
                typer.echo(f"wrote {f}")
        if not plan.ok:
            print(f"error: {plan.message}", file=sys.stderr)
            return 1
        return 0
