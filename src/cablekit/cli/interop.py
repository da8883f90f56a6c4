"""``cablekit import caspr|wcrfx`` and ``cablekit export mjcf|wcrfx``: other tools' files."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from ._common import ROBOT_HELP, load

OUT_HELP = "The file to write; without it the document is printed."
FORCE_HELP = "Replace a file of the same kind that cablekit wrote earlier."


def _check_target(out: Path | None, kind: str, force: bool) -> None:
    # Refused before anything is read or computed; nothing is written on any error.
    if out is not None:
        from ..fileio import check_output

        check_output(out, kind, force=force, label="--out")


def register(app: typer.Typer) -> None:
    imp = typer.Typer(
        name="import",
        help="Read a robot from another tool's files (CASPR, WireX) as a cablekit robot file.",
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
    )
    exp = typer.Typer(
        name="export",
        help="Write a robot for another tool: a MuJoCo model (MJCF) or a WireX file (WCRFX).",
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
    )
    app.add_typer(imp, name="import")
    app.add_typer(exp, name="export")

    @imp.command("caspr", help="A CASPR model: its bodies and cables XML files.")
    def caspr_cmd(
        bodies: Path = typer.Argument(..., metavar="BODIES.xml", help="CASPR *_bodies.xml."),
        cables: Path = typer.Argument(..., metavar="CABLES.xml", help="CASPR *_cables.xml."),
        cable_set: str | None = typer.Option(
            None, "--cable-set", metavar="NAME", help="Cable set id (default: the file's)."
        ),
        stiffness: float | None = typer.Option(
            None, "--stiffness", metavar="EA", help="EA (N) of CASPR's ideal (rigid) cables."
        ),
        drum_radius: float | None = typer.Option(
            None, "--drum-radius", metavar="M", help="Radius of every drum (m)."
        ),
        name: str | None = typer.Option(None, "--name", help="Robot name."),
        out: Path | None = typer.Option(None, "--out", metavar="FILE", help=OUT_HELP),
        force: bool = typer.Option(False, "--force", help=FORCE_HELP),
    ) -> None:
        from ..interop import import_caspr
        from ..interop.files import robot_yaml, write_robot_file

        _check_target(out, "robot-file", force)
        spec = import_caspr(
            bodies, cables, cable_set=cable_set, stiffness=stiffness,
            drum_radius=drum_radius, name=name,
        )  # fmt: skip
        origin = f"imported from CASPR {bodies.name} + {cables.name}"
        if out is None:
            sys.stdout.write(robot_yaml(spec, origin))
        else:
            write_robot_file(spec, out, origin=origin, force=force)
            typer.echo(f"wrote {out} ({spec.name}, {len(spec.cables)} cables)", err=True)

    @imp.command("wcrfx", help="A WireX / WireCenter robot file (WCRFX).")
    def wcrfx_cmd(
        file: Path = typer.Argument(..., metavar="FILE", help="The .wcrfx (XML) file."),
        drum_radius: float | None = typer.Option(
            None, "--drum-radius", metavar="M", help="Drum radius (m) if the file has none."
        ),
        home: tuple[float, float, float] | None = typer.Option(
            None, "--home", metavar="X Y Z", help="Home position (m); default the frame centre."
        ),
        name: str | None = typer.Option(None, "--name", help="Robot name."),
        pulleys: bool | None = typer.Option(
            None,
            "--pulleys/--no-pulleys",
            help="WireX's pulley kinematics for every chain (each <base>'s radius and frame), "
            "or fixed exit points; default: what the file records, else fixed.",
        ),
        out: Path | None = typer.Option(None, "--out", metavar="FILE", help=OUT_HELP),
        force: bool = typer.Option(False, "--force", help=FORCE_HELP),
    ) -> None:
        from ..interop import import_wcrfx
        from ..interop.files import robot_yaml, write_robot_file

        _check_target(out, "robot-file", force)
        spec = import_wcrfx(file, drum_radius=drum_radius, home=home, name=name, pulleys=pulleys)
        origin = f"imported from WCRFX {file.name}"
        if out is None:
            sys.stdout.write(robot_yaml(spec, origin))
        else:
            write_robot_file(spec, out, origin=origin, force=force)
            typer.echo(f"wrote {out} ({spec.name}, {len(spec.cables)} cables)", err=True)

    @exp.command("mjcf", help="A MuJoCo model (MJCF) of ROBOT.")
    def mjcf_cmd(
        robot: str = typer.Argument(..., metavar="ROBOT", help=ROBOT_HELP),
        joints: str = typer.Option(
            "physical",
            "--joints",
            metavar="physical|motion",
            help="physical: a free joint for rigid platforms; motion: the joints of the motion.",
        ),  # fmt: skip
        timestep: float = typer.Option(1e-4, "--timestep", metavar="S", help="MuJoCo's step (s)."),
        out: Path | None = typer.Option(None, "--out", metavar="FILE", help=OUT_HELP),
        force: bool = typer.Option(False, "--force", help=FORCE_HELP),
    ) -> None:
        from ..interop import export_mjcf

        _check_target(out, "mjcf", force)
        text = export_mjcf(load(robot), out, joints=joints, timestep=timestep, force=force)
        if out is None:
            sys.stdout.write(text)
        else:
            typer.echo(f"wrote {out}", err=True)

    @exp.command("wcrfx", help="A WireX robot file (WCRFX) of ROBOT.")
    def wcrfx_export_cmd(
        robot: str = typer.Argument(..., metavar="ROBOT", help=ROBOT_HELP),
        out: Path | None = typer.Option(None, "--out", metavar="FILE", help=OUT_HELP),
        force: bool = typer.Option(False, "--force", help=FORCE_HELP),
    ) -> None:
        from ..interop import export_wcrfx

        _check_target(out, "wcrfx", force)
        text, lost = export_wcrfx(load(robot), out, force=force)
        if out is None:
            sys.stdout.write(text)
        else:
            typer.echo(f"wrote {out}", err=True)
        if lost:
            typer.echo("not in WCRFX: " + "; ".join(lost), err=True)
