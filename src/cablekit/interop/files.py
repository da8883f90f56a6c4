"""Writing imported robot files and exported models (atomic, behind the output checks).

Every writer checks its target with :func:`cablekit.fileio.check_output` (a file cablekit
did not write is never replaced; one it wrote is replaced with ``force``) and writes
through :func:`cablekit.fileio.atomic_write`. Each kind of file carries a mark by which
cablekit recognises its own (:mod:`cablekit.output_kinds`): a first comment line for robot
files, an XML comment for MJCF, the ``generator`` attribute for WCRFX.
"""

from __future__ import annotations

from pathlib import Path

from .. import __version__
from ..fileio import atomic_write
from ..model.io import spec_to_yaml
from ..model.spec import RobotSpec

__all__ = ["ROBOT_FILE_MARK", "write_robot_file", "robot_yaml"]

ROBOT_FILE_MARK = "# robot file written by cablekit"
"""First line of every robot file that ``cablekit import`` writes."""


def robot_yaml(spec: RobotSpec, origin: str) -> str:
    """A robot file (YAML) for an imported spec, with the mark and where it came from.

    Parameters
    ----------
    spec : RobotSpec
    origin : str
        What it was imported from, for the header comment (one line).
    """
    head = f"{ROBOT_FILE_MARK} {__version__}: {' '.join(origin.split())}\n"
    return head + spec_to_yaml(spec)


def write_robot_file(spec: RobotSpec, path, *, origin: str = "", force: bool = False) -> Path:
    """Write an imported robot description as a robot file (YAML), atomically.

    Parameters
    ----------
    spec : RobotSpec
    path : path-like
        A new file, or a robot file cablekit wrote (with ``force``).
    origin : str
        What it was imported from (a header comment).
    force : bool
        Replace a robot file cablekit wrote earlier.

    Returns
    -------
    Path
    """
    return atomic_write(
        path, robot_yaml(spec, origin or spec.name), kind="robot-file", force=force,
        label="--out",
    )  # fmt: skip
