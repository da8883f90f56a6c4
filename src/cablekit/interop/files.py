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
from ..model.io import load_robot, spec_to_yaml
from ..model.robot import Robot
from ..model.spec import RobotSpec
from .mjcf import mjcf_text
from .wcrfx import wcrfx_text

__all__ = ["ROBOT_FILE_MARK", "export_mjcf", "export_wcrfx", "write_robot_file", "robot_yaml"]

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


def export_mjcf(
    robot,
    path=None,
    *,
    joints: str = "physical",
    timestep: float = 1e-4,
    force: bool = False,
) -> str:
    """The MuJoCo model (MJCF) of a robot; written to ``path`` when given.

    Parameters
    ----------
    robot : Robot, str or path-like
        A robot, a robot file or a built-in name.
    path : path-like, optional
        The file to write (a new one, or an MJCF file cablekit wrote, with ``force``).
    joints : {'physical', 'motion'}
        See :data:`cablekit.interop.mjcf.JOINT_MODES`.
    timestep : float
        MuJoCo's step (s).
    force : bool
        Replace an MJCF file cablekit wrote earlier.

    Returns
    -------
    str
        The MJCF document.
    """
    r = robot if isinstance(robot, Robot) else load_robot(robot)
    text = mjcf_text(r, joints=joints, timestep=timestep)
    if path is not None:
        atomic_write(path, text, kind="mjcf", force=force, label="--out")
    return text


def export_wcrfx(robot, path=None, *, force: bool = False) -> tuple[str, list[str]]:
    """The WireX robot file (WCRFX) of a robot; written to ``path`` when given.

    Parameters
    ----------
    robot : Robot, str or path-like
        A robot, a robot file or a built-in name.
    path : path-like, optional
        The file to write (a new one, or a WCRFX file cablekit wrote, with ``force``).
    force : bool
        Replace a WCRFX file cablekit wrote earlier.

    Returns
    -------
    text : str
    lost : list of str
        What the format does not hold (see :func:`cablekit.interop.wcrfx.wcrfx_text`).
    """
    r = robot if isinstance(robot, Robot) else load_robot(robot)
    text, lost = wcrfx_text(r)
    if path is not None:
        atomic_write(path, text, kind="wcrfx", force=force, label="--out")
    return text, lost
