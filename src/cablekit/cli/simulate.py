"""The ``simulate`` command: elastic-cable simulation along a trajectory."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer

from ..errors import InputError
from ._common import ROBOT_HELP, emit_json, load

WAYPOINT_SPACING = 0.05
"""A trajectory file whose rows are further apart than this (s) is read as waypoints."""


def load_trajectory_file(path: Path, robot=None):
    """A trajectory from a file of the motion layer's formats.

    - ``.yaml`` / ``.yml``: a waypoint file (:func:`cablekit.trajectory.waypoints.load_waypoints`);
    - ``.json``: an exported profile (``{"columns", "data": {name: [values]}}``);
    - ``.csv``: columns ``t, x, y, z`` and optionally ``alpha`` (other columns are ignored).

    Tables sampled uniformly at 20 Hz or faster are used as samples (velocities from the
    columns ``vx, vy, vz, alpha_rate`` when present, else by finite differences), like the
    motion layer's export; sparser rows are waypoints joined by quintic segments (at rest
    at each waypoint unless velocities and accelerations are given).
    """
    from ..fileio import read_csv_table
    from ..inputs import DATA_MAX_BYTES, read_json
    from ..trajectory.waypoints import load_waypoints

    suffix = path.suffix.lower()
    if suffix in (".yaml", ".yml"):
        return load_waypoints(path, robot)
    if suffix == ".json":
        doc = read_json(path, what="trajectory file", default=DATA_MAX_BYTES)
        try:
            cols = {k: np.asarray(v, dtype=float) for k, v in doc["data"].items()}
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            raise InputError(
                f"{path}: expected an exported profile with a 'data' table: {exc}"
            ) from None
        missing = [c for c in ("t", "x", "y", "z") if c not in cols]
        if missing:
            raise InputError(f"{path}: missing column(s) {missing} in 'data'")
    else:
        cols = read_csv_table(path, required=("t", "x", "y", "z"), any_of=True)
    return _trajectory_from_columns(cols, path, robot)


def _trajectory_from_columns(cols: dict, path: Path, robot=None):
    from types import SimpleNamespace

    from ..trajectory.waypoints import waypoints_from_table

    t = np.asarray(cols["t"], dtype=float)
    if t.size < 2:
        raise InputError(f"{path}: expected at least two rows (t = start and end)")
    for c in ("t", "x", "y", "z", "alpha"):
        if c in cols and not np.all(np.isfinite(cols[c])):
            raise InputError(f"{path}: column {c!r}: expected finite numbers")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 2
        raise InputError(f"{path}: line {k}, column 't': times must increase strictly")
    pos = np.stack([cols["x"], cols["y"], cols["z"]], axis=-1)
    alpha = np.asarray(cols.get("alpha", np.zeros(t.size)), dtype=float)
    uniform = np.ptp(steps) <= 1e-6 * steps.mean()
    from ..orientation import ORIENTATION_COLUMNS
    from ..trajectory.waypoints import RATE_COLUMNS

    if uniform and steps.mean() <= WAYPOINT_SPACING and t.size >= 3:
        from ..orientation import rotations_from_columns

        if robot is not None and not robot.has_loop and "alpha" in cols and np.any(alpha):
            raise InputError(f"{path}: column 'alpha': {robot.name} has no pulley")
        if all(c in cols for c in ("vx", "vy", "vz")):
            vel = np.stack([cols["vx"], cols["vy"], cols["vz"]], axis=-1)
        else:
            vel = np.gradient(pos, t, axis=0)
        rate = cols["alpha_rate"] if "alpha_rate" in cols else np.gradient(alpha, t)
        # An exported profile gives the orientation twice (quaternion and angles): the
        # quaternion is exact, the angles are for reading.
        ocols = {c: cols[c] for c in ORIENTATION_COLUMNS if c in cols}
        if all(c in ocols for c in ("qw", "qx", "qy", "qz")):
            ocols = {c: ocols[c] for c in ("qw", "qx", "qy", "qz")}
        R, _ = rotations_from_columns(ocols, t.size, robot, source=str(path), turns=True)
        extra = {}
        if R is not None:
            if all(c in cols for c in RATE_COLUMNS[:3]):
                w = np.stack([cols[c] for c in RATE_COLUMNS[:3]], axis=-1)
            else:
                w = _angular_velocity(R, t)
            extra = {"rotation": R, "angular_velocity": w}
        return SimpleNamespace(
            t=t, position=pos, velocity=vel, alpha=alpha, alpha_rate=rate, **extra
        )
    known = ("t", "x", "y", "z", "vx", "vy", "vz", "alpha", "alpha_rate", "ax", "ay", "az",
             "alpha_acceleration") + ORIENTATION_COLUMNS + RATE_COLUMNS  # fmt: skip
    table = {c: cols[c] for c in known if c in cols}
    if all(c in table for c in ("qw", "qx", "qy", "qz")):
        for c in ("roll", "pitch", "yaw"):
            table.pop(c, None)
    return waypoints_from_table(table, source=str(path), first_line=2, name=path.stem, robot=robot)


def _angular_velocity(R, t):
    """omega (T, 3) in F0 of sampled rotations, by central differences on SO(3)."""
    from ..spatial import vector_from_rotation

    d = vector_from_rotation(np.einsum("tij,tkj->tik", R[1:], R[:-1]))  # R_{k+1} R_k^T
    w_mid = d / np.diff(t)[:, None]
    w = np.empty_like(R[:, :, 0])
    w[0], w[-1] = w_mid[0], w_mid[-1]
    w[1:-1] = 0.5 * (w_mid[1:] + w_mid[:-1])
    return w


def _print_summary(summary: dict) -> None:
    for k, v in summary.items():
        if isinstance(v, dict):
            inner = ", ".join(f"{a} {b:.4g}" if b is not None else f"{a} -" for a, b in v.items())
            typer.echo(f"{k:>22}: {inner}")
        elif isinstance(v, float):
            typer.echo(f"{k:>22}: {v:.6g}")
        else:
            typer.echo(f"{k:>22}: {v}")


def register(app: typer.Typer) -> None:
    @app.command("simulate")
    def simulate_cmd(
        robot: str = typer.Argument(..., metavar="ROBOT", help=ROBOT_HELP),
        reference: bool = typer.Option(
            False, "--reference", help="The paper's 70-s reference trajectory."
        ),
        trajectory: Path | None = typer.Option(
            None,
            "--trajectory",
            help="Waypoints (CSV/YAML) or an exported profile (CSV/JSON): columns t, x, y, z"
            "[, alpha] (s, m, rad).",
        ),
        errors: float | None = typer.Option(
            None,
            "--errors",
            help="Set-up errors: SIGMA_MM on exit and anchor points and initial lengths "
            "(0.1 %/mm on drum radii).",
        ),
        samples: int | None = typer.Option(
            None, "--samples", help="Monte Carlo over N error samples (all cores)."
        ),
        seed: int = typer.Option(0, "--seed", help="Seed of the error samples."),
        pretension: bool | None = typer.Option(
            None,
            "--pretension/--no-pretension",
            help="Pay out the free lengths that carry the planned tensions (the rigid lengths "
            "less the cables' stretch), or the rigid lengths. Default: --pretension for one "
            "run, --no-pretension for --samples (the paper's set-up, docs/simulation.md).",
        ),
        cable_model: str | None = typer.Option(
            None,
            "--cable-model",
            help="straight, elastic or catenary (default: the robot file's "
            "statics.cable_model): the straight spring (straight and elastic alike) or the "
            "elastic catenary, quasi-static (docs/simulation.md).",
        ),
        out: Path | None = typer.Option(None, "--out", help="Write results into this folder."),
        duration: float | None = typer.Option(
            None, "--duration", help="Simulate only the first SECONDS of the trajectory."
        ),
        dt: float | None = typer.Option(
            None, "--dt", help="Integration step (s); default from the stiffest mode."
        ),
        workers: int | None = typer.Option(
            None, "--workers", help="Worker processes for --samples (default: all cores)."
        ),
        force: bool = typer.Option(
            False, "--force", help="Replace a simulation output folder written earlier."
        ),
        as_json: bool = typer.Option(False, "--json", help="Print JSON."),
    ) -> int:
        """Simulate the elastic robot along a trajectory; report the IMU angles.

        JSON keys: max_roll_deg, max_pitch_deg, max_yaw_deg, max_tilt_deg, slack_events,
        simulated_s, wall_s, real_time_factor (with --samples, each as {mean, p95, max}).
        """
        from ..simulation import ErrorModel, SimulationOptions, monte_carlo, simulate
        from ..simulation.result import SUMMARY_KEYS

        if reference == (trajectory is not None):
            raise InputError("give exactly one of --reference or --trajectory FILE")
        if samples is not None and samples < 1:
            raise InputError(f"--samples: expected a positive number of samples, got {samples}")
        if errors is not None and not (np.isfinite(errors) and errors >= 0):
            raise InputError(f"--errors: expected a non-negative number of mm, got {errors}")
        for flag, value, what in (("--duration", duration, "time (s)"), ("--dt", dt, "step (s)")):
            if value is not None and not (np.isfinite(value) and value > 0):
                raise InputError(f"{flag}: expected a positive {what}, got {value}")
        if workers is not None and workers < 1:
            raise InputError(f"--workers: expected at least 1 process, got {workers}")
        if workers is not None and samples is not None:
            # Each process takes memory: --workers 100000 is refused, not started.
            from ..budget import check_workers

            check_workers(min(workers, max(samples, 1)), "workers")
        if not 0 <= seed < 2**128:
            # NumPy's SeedSequence takes non-negative integers only.
            raise InputError(f"--seed: expected an integer >= 0, got {seed}")
        if samples is not None and not errors:
            raise InputError(
                "--samples needs --errors SIGMA_MM > 0 (without errors every "
                "sample is the same run)"
            )
        if out is not None:
            from ..fileio import check_output

            kind = "simulation" if samples is None else "monte-carlo"
            check_output(out, kind, force=force, label="--out")
        r = load(robot)
        if cable_model is not None:
            from ..simulation.catenary import check_catenary

            check_catenary(r, cable_model, "--cable-model")
        if reference:
            from ..trajectory import reference_trajectory
            from ..trajectory.reference import check_reference_robot

            check_reference_robot(r)
            traj = reference_trajectory()
        else:
            if not trajectory.exists():
                raise InputError(f"--trajectory: no such file: {trajectory}")
            traj = load_trajectory_file(trajectory, r)
        if samples is not None:
            opts = SimulationOptions(
                duration=duration, dt=dt, pretension=bool(pretension), cable_model=cable_model
            )
            mc = monte_carlo(
                r,
                traj,
                ErrorModel.from_sigma_mm(errors),
                samples,
                seed=seed,
                workers=workers,
                options=opts,
            )
            summary = mc.summary()
            if out is not None:
                _save_monte_carlo(out, mc, summary, force)
            failed = summary["failed"]
        else:
            if errors:
                sample = ErrorModel.from_sigma_mm(errors).sample(r, np.random.default_rng(seed))
                res = simulate(
                    r,
                    traj,
                    actual=sample.apply(r),
                    length_offsets=sample.length_offsets,
                    duration=duration,
                    dt=dt,
                    pretension=pretension is not False,
                    cable_model=cable_model,
                )
            else:
                res = simulate(
                    r,
                    traj,
                    duration=duration,
                    dt=dt,
                    pretension=pretension is not False,
                    cable_model=cable_model,
                )
            full = res.summary()
            summary = {k: full[k] for k in SUMMARY_KEYS}
            summary.update(status=full["status"], message=full["message"])
            if out is not None:
                from ..fileio import atomic_path, output_folder

                with output_folder(out, "simulation", force=force, label="--out"):
                    res.save(out)
                    try:
                        import matplotlib

                        matplotlib.use("Agg")
                        import matplotlib.pyplot as plt

                        fig = res.plot()
                        with atomic_path(Path(out) / "angles.png", suffix=".png") as tmp:
                            fig.savefig(tmp, dpi=120)
                        plt.close(fig)
                    except ImportError:
                        pass
            failed = int(res.status != "ok")
        if as_json:
            emit_json(summary)
        else:
            _print_summary(summary)
        if failed:
            import sys

            msg = summary.get("message") or f"{failed} of {samples} samples did not finish"
            print(f"error: {msg}", file=sys.stderr)
            return 1
        return 0


def _save_monte_carlo(out: Path, mc, summary: dict, force: bool) -> None:
    import csv
    import io
    import json

    from ..fileio import atomic_write, output_folder, to_jsonable

    out = Path(out)
    buf = io.StringIO()
    keys = list(mc.summaries[0])
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["sample"] + keys)
    for i, s in enumerate(mc.summaries):
        w.writerow([i] + [to_jsonable(s[k]) for k in keys])
    with output_folder(out, "monte-carlo", force=force, label="--out"):
        atomic_write(out / "samples.csv", buf.getvalue())
        atomic_write(out / "summary.json", json.dumps(to_jsonable(summary), indent=2) + "\n")
