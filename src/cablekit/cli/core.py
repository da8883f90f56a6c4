"""Core commands: robots, show, schema, validate, ik, fk, statics."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import typer

from ..errors import InputError
from ._common import ROBOT_HELP, emit_csv, emit_json, load
from ._tables import print_fk, print_ik, print_statics

FK_OUTPUT_COLUMNS = ("success", "ok", "status", "residual", "iterations")


def _motor_angles_from_file(path: Path, robot) -> np.ndarray:
    """Motor angles from a CSV: one column per motor named by the motor (``A,B,C,D``), or
    the ``motor_angles_<name>`` columns of a table written by ``cablekit ik --csv``."""
    from ..fileio import csv_header, read_csv_table

    prefixed = [f"motor_angles_{n}" for n in robot.motor_names]
    header = csv_header(path)
    if any(h in prefixed for h in header):
        cols = read_csv_table(path, required=prefixed, any_of=True, ignore=IK_OUTPUT_IGNORED)
        return np.stack([cols[n] for n in prefixed], axis=-1)
    cols = read_csv_table(path, required=robot.motor_names)
    return np.stack([cols[n] for n in robot.motor_names], axis=-1)


IK_OUTPUT_IGNORED = ("reachable", "ok", "degenerate", "status")


def _flatten(record: dict, robot) -> dict:
    """Expand list-valued entries into one column per branch / drum / motor (for CSV)."""
    names = {
        "branch_lengths": robot.cable_names,
        "cable_lengths": robot.cable_names,
        "tensions": robot.cable_names,
        **{
            k: robot.cable_names
            for k in (
                "exit_tensions",
                "unstretched_lengths",
                "straight_lengths",
                "horizontal_forces",
                "vertical_forces",
                "sag_unstretched_lengths",
                "sag_tensions",
                "sag_exit_tensions",
            )
        },
        "drum_angles": robot.drum_names,
        "motor_angles": robot.motor_names,
        "motor_torques": robot.motor_names,
        "position": ("x", "y", "z"),
        "rpy": ("roll", "pitch", "yaw"),
        "euler": ("euler1", "euler2", "euler3"),
        "quaternion": ("qw", "qx", "qy", "qz"),
        "rotation": tuple(f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)),
    }
    bare = ("position", "rpy", "euler", "quaternion", "rotation")
    out = {}
    for k, v in record.items():
        if k in ("euler_sequence", "angle_unit"):
            continue  # the options that gave the columns, not numbers
        if k == "rotation" and isinstance(v, list):
            v = np.asarray(v, dtype=float).reshape(9)
        if k in names and isinstance(v, list | tuple | np.ndarray):
            for n, x in zip(names[k], v, strict=True):
                out[f"{k}_{n}" if k not in bare else n] = x
        elif isinstance(v, list):
            out[k] = json.dumps(v)
        else:
            out[k] = v
    return out


def _orientation_record(rec, euler, quaternion, rotation, degrees, as_csv) -> None:
    """The orientation of one fk record in the form asked for.

    Default: ``rpy`` (rad, or degrees with ``degrees``). ``euler``: ``euler`` with the
    sequence's three angles; ``quaternion``: ``quaternion`` W X Y Z; ``rotation``: the
    matrix only. JSON keeps ``rotation`` (the matrix) in every form; CSV has the columns
    of the form alone (``roll,pitch,yaw``, ``euler1..3``, ``qw..qz`` or ``r11..r33``), which
    ``cablekit ik --poses`` reads back with the same ``--euler`` and ``--degrees``.
    """
    from ..spatial import euler_from_rotation, quaternion_from_rotation

    R = np.asarray(rec["rotation"], dtype=float)
    scale = 180.0 / np.pi if degrees else 1.0
    if euler is not None or quaternion or rotation:
        del rec["rpy"]
    elif degrees:
        rec["rpy"] = (np.asarray(rec["rpy"], dtype=float) * scale).tolist()
    if euler is not None:
        rec["euler"] = (euler_from_rotation(R, euler) * scale).tolist()
        rec["euler_sequence"] = euler
    if quaternion:
        rec["quaternion"] = quaternion_from_rotation(R).tolist()
    if euler is not None or not (quaternion or rotation):
        rec["angle_unit"] = "deg" if degrees else "rad"
    if as_csv and not rotation:
        del rec["rotation"]


def _print(records, robot, *, as_json: bool, as_csv: bool, many: bool, human) -> None:
    """CSV (one row per pose, without the repeated ``message``), JSON, or for one pose the
    tables of ``human(record, robot)``."""
    if as_csv:
        emit_csv([_flatten({k: v for k, v in r.items() if k != "message"}, robot) for r in records])
    elif as_json or many:
        emit_json(records if many else records[0])
    else:
        for r in records:
            human(r, robot)


def _poses_from_file(path: Path, robot, euler=None, degrees=False):
    from ..fileio import read_csv_table
    from ..orientation import ORIENTATION_COLUMNS, check_robot_rotation, rotations_from_columns

    cols = read_csv_table(
        path,
        required=("x", "y", "z"),
        optional=("alpha", "gamma") + ORIENTATION_COLUMNS,
        # The other columns of `cablekit fk --csv`, so its output can be fed back.
        ignore=FK_OUTPUT_COLUMNS,
    )
    n = len(cols["x"])
    pos = np.stack([cols["x"], cols["y"], cols["z"]], axis=-1)
    alpha = cols.get("alpha", np.zeros(n))
    # The robot's motion is checked below with the reason (an fk table of a CDSMG has no
    # orientation columns; one of a spatial robot has roll, pitch, yaw).
    R, _ = rotations_from_columns(cols, n, None, source=str(path), euler=euler, degrees=degrees)
    R = check_robot_rotation(robot, R, str(path))
    gamma = cols.get("gamma", np.zeros(n))
    return pos, alpha, R, gamma


def _not_with_poses(**given) -> None:
    """``--poses`` gives every pose value: a single-pose option beside it is a mistake."""
    clash = [f"--{k.replace('_', '-')}" for k, v in given.items() if v is not None]
    if clash:
        raise InputError(
            f"--poses: the file gives the poses; drop {', '.join(clash)} "
            "(or put them in the file's columns)"
        )


def _single_pose(position, alpha, rotation, gamma):
    if position is None:
        raise InputError("give --position X Y Z or --poses FILE.csv")
    pos = np.asarray(position, dtype=float)[None]
    R = None if rotation is None else np.asarray(rotation, dtype=float)[None]
    alpha = 0.0 if alpha is None else alpha
    gamma = 0.0 if gamma is None else gamma
    return pos, np.array([alpha]), R, np.array([gamma])


def _pose_rotation(robot, rpy, quaternion, rotation, euler, degrees):
    from ..orientation import rotation_from_options

    return rotation_from_options(
        robot, rpy=rpy, quaternion=quaternion, rotation=rotation, euler=euler, degrees=degrees
    )


# Options shared by ik, fk and statics (one definition, one help text).
POSITION_OPTION = typer.Option(None, "--position", help="X Y Z of P in F0 (m).")
ALPHA_OPTION = typer.Option(None, "--alpha", help="Pulley angle (rad), default 0.")
RPY_OPTION = typer.Option(
    None,
    "--rpy",
    help="Roll pitch yaw (rad; the three angles of --euler when given); spatial/planar robots.",
)
QUATERNION_OPTION = typer.Option(
    None, "--quaternion", help="Orientation as a unit quaternion W X Y Z (scalar first)."
)
ROTATION_OPTION = typer.Option(
    None, "--rotation", help="Orientation as a rotation matrix, 9 numbers row by row."
)
EULER_OPTION = typer.Option(
    None,
    "--euler",
    help="Euler sequence of --rpy and of a pose file's euler1..3 columns: xyz (roll-pitch-yaw, "
    "the default), zyx, zxz, ... extrinsic; XYZ, ZYX, ... intrinsic (docs/conventions.md).",
)
DEGREES_OPTION = typer.Option(False, "--degrees", help="Orientation angles in degrees.")
JSON_OPTION = typer.Option(False, "--json", help="Print JSON.")
CABLE_MODEL_OPTION = typer.Option(
    None,
    "--cable-model",
    help="straight, elastic or catenary (default: the robot file's statics.cable_model); "
    "elastic and catenary add the unstretched lengths and both end tensions "
    "(docs/cable-models.md).",
)
CSV_OPTION = typer.Option(False, "--csv", help="Print CSV.")


def _with_sag(records, robot, cm, pos, rot, keys) -> list[dict]:
    """IK records with the cable model's lengths and tensions at the equilibrium
    (``sag_``-prefixed keys; the geometric ones are unchanged)."""
    from ..sag import cable_statics

    sag = cable_statics(robot, pos, rotation=rot, cable_model=cm).records()
    return [
        {**rec, **{f"sag_{k}": s[k] for k in keys}} for rec, s in zip(records, sag, strict=True)
    ]


def _statics_with_sag(r, cm, pos, rot, gm, pulley_load, model, method, as_json, as_csv, many):
    """``cablekit statics`` with elastic or catenary cables: the equilibrium of
    :func:`cablekit.sag.cable_statics`; torques and violations from the exit tensions (the
    winches' load)."""
    from ..sag import cable_statics
    from ..statics import tension_violations
    from ..transmission import motor_torques_from_tensions

    res = cable_statics(
        r,
        pos,
        rotation=rot,
        gamma=gm,
        pulley_load=pulley_load,
        model=model,
        method=method,
        cable_model=cm,
    )
    lo, hi = r.tension_limits[:, 0], r.tension_limits[:, 1]
    records = []
    for rec in res.records():
        exit_t = np.asarray(rec["exit_tensions"], dtype=float)
        both = np.concatenate([np.asarray(rec["tensions"], dtype=float), exit_t])
        bad = rec["status"] in ("singular", "non-finite")
        records.append(
            {
                **rec,
                "cable_model": cm,
                "method": res.method,
                # Smallest distance of a tension, at either end, to its limits (N).
                "margin": float(np.min(np.minimum(both - np.tile(lo, 2), np.tile(hi, 2) - both))),
                "motor_torques": motor_torques_from_tensions(r, exit_t).tolist(),
                "violations": [] if bad else tension_violations(r, exit_t),
            }
        )
    _print(records, r, as_json=as_json, as_csv=as_csv, many=many, human=print_statics)


def register(app: typer.Typer) -> None:
    @app.command("robots")
    def robots_cmd(
        as_json: bool = typer.Option(False, "--json", help="Print JSON."),
    ) -> None:
        """List the built-in robots."""
        from ..model.io import builtin_names, load_robot

        rows = []
        for name in builtin_names():
            r = load_robot(name)
            rows.append(
                {
                    "name": name,
                    "cables": r.n_cables,
                    "motors": r.n_motors,
                    "motion": r.motion,
                    "description": r.description,
                }
            )
        if as_json:
            emit_json(rows)
        else:
            for r in rows:
                typer.echo(
                    f"{r['name']:<10} {r['cables']} branches, {r['motors']} motors  "
                    f"{r['description']}"
                )

    @app.command("show")
    def show_cmd(name: str = typer.Argument(..., help="A built-in robot name.")) -> None:
        """Print a built-in robot as a robot file (YAML)."""
        from ..model.io import builtin_text

        sys.stdout.write(builtin_text(name))

    @app.command("schema")
    def schema_cmd() -> None:
        """Print the JSON Schema of the robot file format."""
        from ..model.spec import json_schema

        emit_json(json_schema())

    @app.command("validate")
    def validate_cmd(
        path: str = typer.Argument(..., help=ROBOT_HELP),
        verbose: bool = typer.Option(
            False, "--verbose", "-v", help="After `ok`, print each parallelogram's residual."
        ),
    ) -> int:
        """Check a robot file: print `ok`, or every problem with its field path (exit 1).

        Problems go to stderr, one per line; `ok` goes to stdout, alone unless --verbose.
        """
        from ..errors import RobotDefinitionError
        from ..model.io import load_robot

        try:
            robot = load_robot(path)
        except RobotDefinitionError as exc:
            where = f"{exc.source}: " if exc.source else ""
            for p, m in exc.problems:
                typer.echo(f"{where}{p + ': ' if p else ''}{m}", err=True)
            raise typer.Exit(1) from None
        typer.echo("ok")
        if verbose:
            from ..model.compile import parallelogram_residual

            for pg in robot.parallelograms:
                res = parallelogram_residual(robot.exit_points, robot.anchors, pg.side_a, pg.side_b)
                typer.echo(f"  parallelogram {pg.name}: residual {res * 1e3:.3f} mm")
        return 0

    @app.command("ik")
    def ik_cmd(
        robot: str = typer.Argument(..., metavar="ROBOT", help=ROBOT_HELP),
        position: tuple[float, float, float] | None = POSITION_OPTION,
        alpha: float | None = ALPHA_OPTION,
        rpy: tuple[float, float, float] | None = RPY_OPTION,
        quaternion: tuple[float, float, float, float] | None = QUATERNION_OPTION,
        rotation: tuple[float, float, float, float, float, float, float, float, float]
        | None = ROTATION_OPTION,
        euler: str | None = EULER_OPTION,
        degrees: bool = DEGREES_OPTION,
        poses: Path | None = typer.Option(
            None, "--poses", help="CSV of poses (x,y,z[,alpha,...])."
        ),
        cable_model: str | None = CABLE_MODEL_OPTION,
        as_json: bool = JSON_OPTION,
        as_csv: bool = CSV_OPTION,
    ) -> None:
        """Inverse kinematics: branch, paid-out cable, drum and motor coordinates."""
        from ..kinematics import inverse_kinematics
        from ..sag import cable_model_of

        r = load(robot)
        cm = cable_model_of(r, cable_model)
        if poses is not None:
            _not_with_poses(
                position=position, alpha=alpha, rpy=rpy, quaternion=quaternion, rotation=rotation
            )
            pos, al, rot, _ = _poses_from_file(poses, r, euler, degrees)
        else:
            R = _pose_rotation(r, rpy, quaternion, rotation, euler, degrees)
            pos, al, rot, _ = _single_pose(position, alpha, R, 0.0)
        ik = inverse_kinematics(r, pos, alpha=al, rotation=rot)
        records = ik.records()
        if cm != "straight":
            records = _with_sag(
                records,
                r,
                cm,
                pos,
                rot,
                ("unstretched_lengths", "tensions", "exit_tensions", "status"),
            )
        _print(records, r, as_json=as_json, as_csv=as_csv, many=poses is not None, human=print_ik)

    @app.command("fk")
    def fk_cmd(
        robot: str = typer.Argument(..., metavar="ROBOT", help=ROBOT_HELP),
        motor_angles: str | None = typer.Option(
            None,
            "--motor-angles",
            help="One angle per motor, in the robot's order (rad).",
        ),
        poses: Path | None = typer.Option(
            None, "--poses", help="CSV with one column per motor, named by motor."
        ),
        euler: str | None = typer.Option(
            None,
            "--euler",
            help="Print the orientation as the angles of this Euler sequence: xyz "
            "(roll-pitch-yaw, the default), zyx, ... extrinsic; XYZ, ZYX, ... intrinsic.",
        ),
        quaternion: bool = typer.Option(
            False, "--quaternion", help="Print the orientation as a unit quaternion W X Y Z."
        ),
        rotation: bool = typer.Option(
            False, "--rotation", help="Print the orientation as the rotation matrix."
        ),
        degrees: bool = typer.Option(
            False, "--degrees", help="Print the orientation angles in degrees."
        ),
        cable_model: str | None = typer.Option(
            None,
            "--cable-model",
            help="straight, elastic or catenary (default: the robot file's "
            "statics.cable_model; straight over exit pulleys); elastic and catenary find "
            "the platform's equilibrium "
            "with stretching or sagging cables, the motor angles counted from the home "
            "pose under that model, and add the tensions (docs/cable-models.md).",
        ),
        as_json: bool = JSON_OPTION,
        as_csv: bool = CSV_OPTION,
    ) -> None:
        """Forward kinematics: pose from motor angles (rad, from the home pose).

        The orientation of a platform that turns is printed as roll, pitch, yaw, or in the
        convention asked for; the JSON output also carries the rotation matrix.
        """
        from ..budget import argument_names
        from ..kinematics import forward_kinematics
        from ..spatial import check_euler_sequence

        forms = [n for n, v in (("--euler", euler), ("--quaternion", quaternion),
                                ("--rotation", rotation)) if v]  # fmt: skip
        if len(forms) > 1:
            raise InputError(f"give one orientation form, not {' and '.join(forms)}")
        if euler is not None:
            check_euler_sequence(euler, "--euler")
        if degrees and (quaternion or rotation):
            raise InputError(f"--degrees: {forms[0]} has no angles")
        from ..sag_forward import fk_cable_model

        r = load(robot)
        cm = fk_cable_model(r, cable_model)
        if forms and r.motion not in ("spatial", "planar"):
            raise InputError(
                f"{forms[0]}: {r.name} has a fixed orientation (motion {r.motion!r}); fk "
                "prints no orientation for it"
            )
        if poses is not None:
            _not_with_poses(motor_angles=motor_angles)
            th = _motor_angles_from_file(poses, r)
        else:
            from . import parse_numbers

            motor_angles = parse_numbers(motor_angles or "", "--motor-angles")
            if not motor_angles:
                raise InputError(
                    f"give --motor-angles with {r.n_motors} values ({', '.join(r.motor_names)}) "
                    "or --poses FILE.csv"
                )
            if len(motor_angles) != r.n_motors:
                raise InputError(
                    f"--motor-angles: expected {r.n_motors} values ({', '.join(r.motor_names)}), "
                    f"got {len(motor_angles)}"
                )
            th = np.asarray(motor_angles, dtype=float)[None]
        # Errors about the angles name what gave them: the option or the file.
        given = str(poses) if poses is not None else "--motor-angles"
        with argument_names(motor_angles=given):
            fk = forward_kinematics(r, th, cable_model=cm)
        records = fk.records()
        for rec in records:
            # The pose in the robot's own terms: no pulley angle without a pulley, no
            # orientation for a platform whose orientation is fixed.
            del rec["coordinates"]
            if not r.has_loop:
                del rec["alpha"]
            if r.motion not in ("spatial", "planar"):
                del rec["rpy"], rec["rotation"]
            else:
                _orientation_record(rec, euler, quaternion, rotation, degrees, as_csv)
        _print(records, r, as_json=as_json, as_csv=as_csv, many=poses is not None, human=print_fk)

    @app.command("statics")
    def statics_cmd(
        robot: str = typer.Argument(..., metavar="ROBOT", help=ROBOT_HELP),
        position: tuple[float, float, float] | None = POSITION_OPTION,
        alpha: float | None = ALPHA_OPTION,
        rpy: tuple[float, float, float] | None = RPY_OPTION,
        quaternion: tuple[float, float, float, float] | None = QUATERNION_OPTION,
        rotation: tuple[float, float, float, float, float, float, float, float, float]
        | None = ROTATION_OPTION,
        euler: str | None = EULER_OPTION,
        degrees: bool = DEGREES_OPTION,
        gamma: float | None = typer.Option(
            None, "--gamma", help="Moment on the pulley (N m), default 0."
        ),
        pulley_load: str | None = typer.Option(
            None, "--pulley-load", help="platform (paper's form) or environment."
        ),
        model: str | None = typer.Option(None, "--model", help="full or translational."),
        method: str = typer.Option(
            "auto",
            "--method",
            help="auto, exact, closed-form, qp, min-1-norm, min-inf-norm or max-margin "
            "(criteria: docs/tensions.md).",
        ),
        poses: Path | None = typer.Option(
            None, "--poses", help="CSV of poses (x,y,z[,gamma,...])."
        ),
        cable_model: str | None = CABLE_MODEL_OPTION,
        as_json: bool = JSON_OPTION,
        as_csv: bool = CSV_OPTION,
    ) -> None:
        """Cable tensions and motor torques balancing gravity and the pulley load."""
        from ..sag import cable_model_of
        from ..statics import solve_tensions, tension_violations

        r = load(robot)
        cm = cable_model_of(r, cable_model)
        if poses is not None:
            _not_with_poses(
                position=position,
                alpha=alpha,
                rpy=rpy,
                quaternion=quaternion,
                rotation=rotation,
                gamma=gamma,
            )
            pos, al, rot, gm = _poses_from_file(poses, r, euler, degrees)
        else:
            R = _pose_rotation(r, rpy, quaternion, rotation, euler, degrees)
            pos, al, rot, gm = _single_pose(position, alpha, R, gamma)
        if cm != "straight":
            _statics_with_sag(
                r, cm, pos, rot, gm, pulley_load, model, method, as_json, as_csv, poses is not None
            )
            return
        res = solve_tensions(
            r, pos, rotation=rot, gamma=gm, pulley_load=pulley_load, model=model, method=method
        )
        records = []
        for i, rec in enumerate(res.records()):
            # Without an equilibrium (singular, non-finite) the placeholder tensions break
            # no bound: there is nothing to list.
            bad = res.status[i] in ("singular", "non-finite")
            viol = [] if bad else tension_violations(r, res.tensions[i])
            records.append({**rec, "violations": viol})
        _print(
            records, r, as_json=as_json, as_csv=as_csv, many=poses is not None, human=print_statics
        )
