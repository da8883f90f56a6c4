"""``cablekit import caspr|wcrfx``: robots from other tools' files."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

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
    app.add_typer(imp, name="import")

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
        out: Path | None = typer.Option(None, "--out", metavar="FILE", help=OUT_HELP),
        force: bool = typer.Option(False, "--force", help=FORCE_HELP),
    ) -> None:
        from ..interop import import_wcrfx
        from ..interop.files import robot_yaml, write_robot_file

        _check_target(out, "robot-file", force)
        spec = import_wcrfx(file, drum_radius=drum_radius, home=home, name=name)
        origin = f"imported from WCRFX {file.name}"
        if out is None:
            sys.stdout.write(robot_yaml(spec, origin))
        else:
            write_robot_file(spec, out, origin=origin, force=force)
            typer.echo(f"wrote {out} ({spec.name}, {len(spec.cables)} cables)", err=True)
