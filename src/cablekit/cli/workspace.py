"""``cablekit workspace ROBOT ...`` and ``cablekit workspace compare ROBOT ...``."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from ..errors import InputError, require
from ._common import ROBOT_HELP, emit_json, load

HELP = (
    "Workspace of a robot on a grid (wrench-feasible by default), or "
    "`workspace compare ROBOT...` for the arrangement comparison (paper Sec. 4, Fig. 6)."
)


def register(app: typer.Typer) -> None:
    @app.command("workspace", help=HELP)
    def workspace_cmd(
        robots: list[str] = typer.Argument(
            ..., metavar="ROBOT | compare ROBOT...", help=ROBOT_HELP
        ),
        step: str | None = typer.Option(
            None,
            "--step",
            metavar="S | SX SY SZ",
            help="Grid step (m): one for every axis or one per axis; default 0.1.",
        ),
        points: tuple[int, int, int] | None = typer.Option(
            None,
            "--points",
            metavar="NX NY NZ",
            help="Grid by number of points per axis, end points included (instead of --step).",
        ),
        positions: Path | None = typer.Option(
            None,
            "--positions",
            metavar="FILE",
            help="Evaluate at the points of a CSV file (columns x,y,z, m) instead of a grid.",
        ),
        bounds: tuple[float, float, float, float, float, float] | None = typer.Option(
            None,
            "--bounds",
            metavar="XMIN XMAX YMIN YMAX ZMIN ZMAX",
            help="Grid box (m); default: the robot's workspace box.",
        ),
        gamma: tuple[float, float] | None = typer.Option(
            None,
            "--gamma",
            metavar="GMIN GMAX",
            help="Pulley moment interval (N m); default -0.5 0.5 (0 without a pulley).",
        ),
        model: str | None = typer.Option(
            None,
            "--model",
            metavar="full|translational",
            help="Static model (default: the robot's).",
        ),
        condition: str = typer.Option(
            "feasible",
            "--condition",
            metavar="feasible|static|closure",
            help="Wrench-feasible, static (gravity only) or wrench-closure workspace.",
        ),
        rpy: tuple[float, float, float] | None = typer.Option(
            None,
            "--rpy",
            metavar="ROLL PITCH YAW",
            help="Fixed orientation (rad; the three angles of --euler when given) of a robot "
            "without orientation lock.",
        ),
        quaternion: tuple[float, float, float, float] | None = typer.Option(
            None,
            "--quaternion",
            metavar="W X Y Z",
            help="Fixed orientation as a unit quaternion (scalar first).",
        ),
        rotation: tuple[float, float, float, float, float, float, float, float, float]
        | None = typer.Option(
            None,
            "--rotation",
            metavar="R11 ... R33",
            help="Fixed orientation as a rotation matrix, 9 numbers row by row.",
        ),
        euler: str | None = typer.Option(
            None,
            "--euler",
            help="Euler sequence of --rpy and of an --orientations file's euler1..3 columns: "
            "xyz (roll-pitch-yaw, the default), zyx, ... extrinsic; XYZ, ZYX, ... intrinsic "
            "(docs/conventions.md).",
        ),
        degrees: bool = typer.Option(
            False, "--degrees", help="Orientation angles (--rpy, --orientations) in degrees."
        ),
        orientations: Path | None = typer.Option(
            None,
            "--orientations",
            metavar="FILE",
            help="A set of orientations, CSV with roll,pitch,yaw (rad), euler1..3, "
            "qw,qx,qy,qz or r11..r33 columns: inside for all of them.",
        ),
        wrench_vertices: Path | None = typer.Option(
            None,
            "--wrench-vertices",
            help="CSV (fx,fy,fz,mx,my,mz) of added wrench vertices in F0 (N, N m).",
        ),
        wrench_box: tuple[float, float, float, float, float, float] | None = typer.Option(
            None,
            "--wrench-box",
            metavar="FX FY FZ MX MY MZ",
            help="A box of added wrenches in F0: half-widths per component (N, N m).",
        ),
        wrench_offset: tuple[float, float, float, float, float, float] | None = typer.Option(
            None,
            "--wrench-offset",
            metavar="FX FY FZ MX MY MZ",
            help="Centre of the --wrench-box (N, N m); default 0.",
        ),
        no_gravity: bool = typer.Option(
            False, "--no-gravity", help="Leave out the platform's weight (feasible only)."
        ),
        pulley_load: str | None = typer.Option(
            None, "--pulley-load", help="platform (paper's form) or environment."
        ),
        length: float = typer.Option(
            1.0, "--length", help="Characteristic length of the capacity margin (m)."
        ),
        interference: bool = typer.Option(
            False, "--interference", help="Also check cable-cable and cable-platform contact."
        ),
        exclude_interference: bool = typer.Option(
            False, "--exclude-interference", help="Remove interfering points from the mask."
        ),
        lock_rank: bool = typer.Option(
            False, "--lock-rank", help="Also compute the parallelograms' orientation-lock rank."
        ),
        cable_model: str | None = typer.Option(
            None,
            "--cable-model",
            metavar="straight|elastic|catenary",
            help="Cable model (default: the robot file's statics.cable_model); catenary tests "
            "each point with sagging cables: the reason and the tension margin "
            "(docs/cable-models.md).",
        ),
        sag_solve: str | None = typer.Option(
            None,
            "--sag-solve",
            metavar="approximate|exact",
            help="The test with catenary cables: the directions at the straight tensions "
            "(approximate, the default) or the exact fixed point per wrench.",
        ),
        out: Path | None = typer.Option(
            None, "--out", help="Save grid, mask and margins: DIR.zarr (chunked) or FILE.nc."
        ),
        resume: bool = typer.Option(
            False, "--resume", help="Continue an interrupted --out store from its chunks."
        ),
        scheduler: str | None = typer.Option(
            None,
            "--scheduler",
            metavar="local:N|tcp://HOST:PORT",
            help="Compute on Dask: a LocalCluster of N processes, or a running scheduler.",
        ),
        figures: Path | None = typer.Option(
            None,
            "--figures",
            metavar="DIR",
            help="Write the PNG figures (3-D boundary, slices) into DIR; compare: default "
            "workspace-compare.",
        ),
        force: bool = typer.Option(
            False, "--force", help="Replace a store or figures written earlier."
        ),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar."),
        as_json: bool = typer.Option(False, "--json", help="Print JSON."),
    ) -> None:
        progress = (not quiet) and sys.stderr.isatty()
        vertices = _read_vertices(wrench_vertices)
        box = _wrench_box(wrench_box, wrench_offset)
        step_value = _step(step)
        orientation = dict(
            rpy=rpy,
            quaternion=quaternion,
            rotation=rotation,
            euler=euler,
            degrees=degrees,
            orientations=orientations,
        )
        if orientations is not None:
            clash = [f"--{k}" for k in ("rpy", "quaternion", "rotation") if orientation[k]]
            if clash:
                raise InputError(
                    f"--orientations: give {' or '.join(clash)} or --orientations, not both"
                )
        options = dict(
            step=step_value,
            bounds=bounds,
            gamma=gamma,
            pulley_load=pulley_load,
            characteristic_length=length,
            check_interference=interference,
            exclude_interference=exclude_interference,
            scheduler=scheduler,
            progress=progress,
            wrench_vertices=vertices,
            wrench_box=box,
            gravity=not no_gravity,
        )
        if robots[0] == "compare":
            if cable_model is not None or sag_solve is not None:
                raise InputError(
                    f"compare: {'--cable-model' if cable_model is not None else '--sag-solve'}"
                    " applies to a single robot (compare takes each robot file's cable model)"
                )
            if out is not None or resume:
                raise InputError("compare: --out and --resume apply to a single robot")
            if model is not None or condition != "feasible":
                raise InputError("compare: evaluates the WFW under both static models")
            if no_gravity:
                raise InputError("compare: --no-gravity applies to a single robot")
            if positions is not None:
                if step is not None or points is not None or bounds is not None:
                    raise InputError(
                        "--positions: evaluates a list of points; --step, --points and "
                        "--bounds apply to grids"
                    )
                if figures is not None:
                    raise InputError(
                        "--figures: the comparison figures need a grid; a list of --positions "
                        "has no boundary to draw"
                    )
            else:
                figures = figures or Path("workspace-compare")
            options.pop("gravity")
            _compare(
                robots[1:],
                figures,
                dict(options, force=force, points=points),
                orientation,
                positions,
                as_json,
            )
            return
        if len(robots) != 1:
            raise InputError(
                f"expected one ROBOT (or `compare ROBOT...`), got {len(robots)}: {robots}"
            )
        from ..fileio import check_output
        from ..workspace import evaluate_workspace

        if positions is not None:
            grid_only = {
                "--step": step,
                "--points": points,
                "--bounds": bounds,
                "--resume": resume or None,
                "--figures": figures,
                "--scheduler": scheduler,
            }
            _points_cmd(
                robots[0],
                positions,
                dict(
                    options,
                    model=model,
                    condition=condition,
                    lock_rank=lock_rank,
                    cable_model=cable_model,
                    sag_solve=sag_solve,
                    orientation=orientation,
                    out=out,
                    force=force,
                ),
                [k for k, v in grid_only.items() if v is not None],
                as_json,
            )
            return
        store = None
        nc = None
        if out is not None:
            if out.suffix == ".nc":
                if resume:
                    raise InputError("--resume: needs a Zarr store (DIR.zarr), not a .nc file")
                check_output(out, "workspace-netcdf", force=force, label="--out")
                nc = out
            else:
                check_output(out, "workspace-store", force=force, resume=resume, label="--out")
                store = out
        elif resume:
            raise InputError("--resume: needs --out DIR.zarr")
        if figures is not None:
            # Refused before computing, like --out: nothing is computed for nothing.
            check_output(figures, "workspace-figures", force=force, label="--figures")
            require("matplotlib", feature="workspace figures", extra="plot")
        robot = load(robots[0])
        rotations = _rotations(robot, **orientation)
        # The summary needs the mask (and the interference and lock-rank fields when asked
        # for); the margins are computed for the output file and kept in memory only for
        # NetCDF (written in one piece).
        res = evaluate_workspace(
            robot,
            model=model,
            condition=condition,
            store=store,
            resume=resume,
            # --force also replaces a NetCDF file or figures, written here after computing.
            force=force and store is not None,
            lock_rank=lock_rank,
            cable_model=cable_model,
            sag_solve=sag_solve,
            points=points,
            # The 3-D figure draws the boundary as the zero level of the margin.
            margins=out is not None or figures is not None,
            keep=nc is not None
            or figures is not None
            or interference
            or exclude_interference
            or lock_rank,
            rotations=rotations,
            **options,
        )
        if nc is not None:
            res.save(nc, force=force)
        written = []
        if figures is not None:
            from ..workspace.compare import save_figures

            written = save_figures(
                {(robot.name, res.model): res},
                figures,
                robots=[robot.name],
                models=[res.model],
                force=force,
                label="--figures",
            )
        s = res.to_dict()
        if written:
            s["figures"] = [str(p) for p in written]
        if as_json:
            if out is not None:
                s["out"] = str(out)
            emit_json(s)
            return
        ext = s["extents"]
        typer.echo(
            f"{s['robot']}: {s['condition']} workspace, {s['model']} model ({s['method']})"
            + _cables(s)
        )
        size = (
            f"volume {s['volume_m3']:.3f} m³"
            if s["area_m2"] is None
            else f"area {s['area_m2']:.3f} m²"
        )
        typer.echo(
            f"  {size}: {s['feasible_count']} of {s['total_count']} "
            f"points ({100 * s['fraction']:.1f} %), {res.grid.describe()}"
        )
        if ext is not None:
            typer.echo(
                "  extents  "
                + "  ".join(
                    f"{a} [{lo:+.2f}, {hi:+.2f}]" for a, (lo, hi) in zip("xyz", ext, strict=True)
                )
            )
        typer.echo(f"  home pose inside: {'yes' if s['home_feasible'] else 'no'}")
        typer.echo("  reasons: " + ", ".join(f"{k} {v}" for k, v in s["reasons"].items()))
        if s["interference"] is not None:
            i = s["interference"]
            typer.echo(
                f"  interference: cable-cable at {i['cable_cable']} points, "
                f"cable-platform at {i['cable_platform']}"
            )
            for k, v in i["pairs"].items():
                typer.echo(f"    cables {k}: {v} points")
            for k, v in i["platform_branches"].items():
                typer.echo(f"    cable {k} through the platform: {v} points")
        if s["lock_rank"] is not None:
            typer.echo(
                "  orientation-lock rank: "
                + ", ".join(f"{k}: {v} points" for k, v in s["lock_rank"].items())
            )
        if out is not None:
            typer.echo(f"  saved {out}")
        for p in written:
            typer.echo(f"  saved {p}")


def _cables(s: dict) -> str:
    """What the summary line adds for the cable model: nothing for straight cables."""
    if s["cable_model"] == "straight":
        return ""
    if s["sag_solve"] is None:
        return f", {s['cable_model']} cables"
    return f", {s['cable_model']} cables ({s['sag_solve']} test with sag)"


def _compare(names, figures, options, orientation, positions, as_json):
    from ..workspace import read_positions
    from ..workspace.compare import compare_workspaces
    from ..workspace.options import PAPER_GAMMA

    if not names:
        raise InputError("compare: expected one or more ROBOTs, e.g. cdsmg-a cdsmg-b cdsmg-c")
    P = None if positions is None else read_positions(positions, "--positions")
    robots = [load(n) for n in names]
    # Checked against every robot (a fixed orientation for a translational one is refused).
    rotations = [_rotations(r, **orientation) for r in robots][0]
    cmp = compare_workspaces(
        robots, figures_dir=figures, rotations=rotations, positions=P, **options
    )
    if as_json:
        emit_json(cmp.to_dict())
        return
    g = options.get("gamma") or PAPER_GAMMA
    first = next(iter(cmp.results.values()), None)
    if P is not None:
        grid = f"{len(P)} positions from {positions}"
    else:
        grid = first.grid.describe() if first is not None else ""
    # The pulley torque range only means something for robots with an embedded pulley.
    looped = [r.name for r in robots if r.pulley is not None]
    if not looped:
        torque = ""
    elif len(looped) == len(robots):
        torque = f"gamma in [{g[0]:g}, {g[1]:g}] N m, "
    else:
        torque = f"gamma in [{g[0]:g}, {g[1]:g}] N m ({', '.join(looped)}), "
    typer.echo(f"Wrench-feasible workspace, {torque}{grid}, the robots' tension limits and masses")
    typer.echo(cmp.table())
    for p in cmp.figures:
        typer.echo(f"saved {p}")


def _read_vertices(path: Path | None):
    if path is None:
        return None
    import numpy as np

    from ..fileio import read_csv_table

    names = ("fx", "fy", "fz", "mx", "my", "mz")
    try:
        cols = read_csv_table(path, required=names)
    except InputError as exc:
        raise InputError(f"--wrench-vertices: {exc}") from None
    return np.stack([cols[c] for c in names], axis=-1)


def _wrench_box(half, offset):
    """``--wrench-box`` half-widths and ``--wrench-offset`` as the (2, 6) box."""
    if half is None:
        if offset is not None:
            raise InputError("--wrench-offset: is the centre of a --wrench-box; give one")
        return None
    import numpy as np

    h = np.asarray(half, dtype=float)
    c = np.zeros(6) if offset is None else np.asarray(offset, dtype=float)
    if not np.all(np.isfinite(h)) or np.any(h < 0):
        raise InputError(f"--wrench-box: expected half-widths >= 0 (N, N m), got {h.tolist()}")
    if not np.all(np.isfinite(c)):
        raise InputError(f"--wrench-offset: expected finite numbers, got {c.tolist()}")
    return np.stack([c - h, c + h])


def _step(text: str | None):
    """``--step S`` or ``--step SX SY SZ`` (joined by the CLI as ``S,S,S``): a float, a tuple
    of three, or None (the default)."""
    if text is None:
        return None
    from . import parse_numbers

    vals = parse_numbers(text, "--step")
    if len(vals) == 1:
        return vals[0]
    if len(vals) == 3:
        return tuple(vals)
    raise InputError(f"--step: expected 1 step or 3 (SX SY SZ, m), got {len(vals)}: {text!r}")


def _rotations(robot, *, rpy, quaternion, rotation, euler, degrees, orientations):
    """The fixed orientation (1, 3, 3) or the set of orientations (r, 3, 3) the options
    give, checked against the robot; None without any."""
    from ..fileio import read_csv_table
    from ..orientation import ORIENTATION_COLUMNS, rotation_from_options, rotations_from_columns

    if orientations is None:
        R = rotation_from_options(
            robot, rpy=rpy, quaternion=quaternion, rotation=rotation, euler=euler, degrees=degrees
        )
        return None if R is None else R[None]
    try:
        cols = read_csv_table(orientations, optional=ORIENTATION_COLUMNS)
    except InputError as exc:
        raise InputError(f"--orientations: {exc}") from None
    n = len(next(iter(cols.values()))) if cols else 0
    R, _ = rotations_from_columns(
        cols, n, robot, source=f"--orientations {orientations}", euler=euler, degrees=degrees
    )
    if R is None or n == 0:
        raise InputError(
            f"--orientations: {orientations} gives no orientation; expected rows of "
            "roll,pitch,yaw (or euler1..3, qw,qx,qy,qz, r11..r33)"
        )
    return R


def _points_cmd(name, positions, o, grid_only, as_json):
    """``workspace ROBOT --positions FILE``: the condition at a list of points."""
    from ..fileio import check_output
    from ..workspace import WorkspaceOptions, WrenchSet, evaluate_points, read_positions

    if grid_only:
        raise InputError(
            f"--positions: evaluates a list of points; {', '.join(grid_only)} apply to grids "
            "(the result is printed, --json for every point)"
        )
    out = o["out"]
    if out is not None:
        if out.suffix != ".csv":
            raise InputError(
                f"--out: the per-point results of --positions are a CSV table (FILE.csv), "
                f"got {str(out)!r}"
            )
        # Refused before computing, like a grid's store.
        check_output(out, "workspace-points", force=o["force"], label="--out")
    P = read_positions(positions, "--positions")
    robot = load(name)
    res = evaluate_points(
        robot,
        P,
        wrenches=WrenchSet(
            gamma=o["gamma"],
            box=o["wrench_box"],
            vertices=o["wrench_vertices"],
            pulley_load=o["pulley_load"],
            gravity=o["gravity"],
        ),
        options=WorkspaceOptions(
            condition=o["condition"],
            model=o["model"],
            characteristic_length=o["characteristic_length"],
            interference=o["check_interference"],
            exclude_interference=o["exclude_interference"],
            lock_rank=o["lock_rank"],
            cable_model=o["cable_model"],
            sag_solve=o["sag_solve"],
        ),
        rotations=_rotations(robot, **o["orientation"]),
    )
    if out is not None:
        res.save(out, force=o["force"])
    if as_json:
        d = res.to_dict()
        if out is not None:
            d["out"] = str(out)
        emit_json(d)
        return
    s = res.summary()
    typer.echo(
        f"{s['robot']}: {s['condition']} workspace, {s['model']} model ({s['method']})" + _cables(s)
    )
    typer.echo(
        f"  {s['feasible_count']} of {s['total_count']} positions inside "
        f"({100 * s['fraction']:.1f} %), from {positions}"
    )
    typer.echo("  reasons: " + ", ".join(f"{k} {v}" for k, v in s["reasons"].items()))
    if out is not None:
        typer.echo(f"  saved {out}")
