"""Calibration parameters: their names, scales, and selection by name.

Every parameter is a correction to the nominal robot (SI units):

- ``exit[i].x``, ``.y``, ``.z``: exit point a_i (m), branch index i from 0;
- ``anchor[i].x``, ``.y``, ``.z``: anchor b_i in F1 (m);
- ``drum_radius[j]``: drum j's radius r_w (m), drum index j from 0;
- ``initial_length[i]``: the encoder offset of branch i, as a length (m) added to its
  paid-out length (the cable length set at homing);
- ``imu_mount.x``, ``.y``, ``.z``: the rotation vector (rad) of the platform frame in the
  IMU's frame, ``R_platform = R_imu exp([phi]x)``.

A selection is a list of patterns: a full name (``exit[3].x``), a point or an index
(``exit[3]``, ``drum_radius[1]``), a kind (``exit``, ``imu_mount``) or a glob
(``exit[*].z``).
"""

from __future__ import annotations

import fnmatch

import numpy as np

from ..errors import InputError
from ..model.robot import Robot

__all__ = ["KINDS", "parameter_names", "default_scales", "select", "split_parameters"]

KINDS = ("exit", "anchor", "drum_radius", "initial_length", "imu_mount")

DEFAULT_SCALE = {
    "exit": 2e-3,
    "anchor": 1e-3,
    "drum_radius": 2e-3,  # relative: 0.2 % of the radius
    "initial_length": 3e-3,
    "imu_mount": 1e-2,
}
"""Typical size of each kind of set-up error (m, rad; relative for drum radii): the column
scale of the identification Jacobian, so that its singular values compare combinations
of errors of their expected size."""


def parameter_names(robot: Robot) -> tuple[str, ...]:
    """Every parameter of ``robot``, in the order of the parameter vector.

    Parameters
    ----------
    robot : Robot
    """
    names = []
    for kind in ("exit", "anchor"):
        names += [f"{kind}[{i}].{c}" for i in range(robot.n_cables) for c in "xyz"]
    names += [f"drum_radius[{j}]" for j in range(robot.n_drums)]
    names += [f"initial_length[{i}]" for i in range(robot.n_cables)]
    names += [f"imu_mount.{c}" for c in "xyz"]
    return tuple(names)


def split_parameters(robot: Robot, x):
    """The parameter vector as its parts.

    Parameters
    ----------
    robot : Robot
    x : array_like, shape (n,)
        In the order of :func:`parameter_names`.

    Returns
    -------
    exit : ndarray (m, 3)
    anchor : ndarray (m, 3)
    drum_radius : ndarray (d,)
    initial_length : ndarray (m,)
    imu_mount : ndarray (3,)
    """
    m, d = robot.n_cables, robot.n_drums
    x = np.asarray(x, dtype=float)
    return (
        x[: 3 * m].reshape(m, 3),
        x[3 * m : 6 * m].reshape(m, 3),
        x[6 * m : 6 * m + d],
        x[6 * m + d : 7 * m + d],
        x[7 * m + d : 7 * m + d + 3],
    )


def kind_of(name: str) -> str:
    return name.split("[")[0].split(".")[0]


def default_scales(robot: Robot) -> np.ndarray:
    """The scale of every parameter (see :data:`DEFAULT_SCALE`), shape (n,) (m, rad).

    Parameters
    ----------
    robot : Robot
    """
    out = []
    for n in parameter_names(robot):
        k = kind_of(n)
        s = DEFAULT_SCALE[k]
        if k == "drum_radius":
            s *= float(robot.drum_radius[int(n.split("[")[1].rstrip("]"))])
        out.append(s)
    return np.asarray(out)


def _matches(pattern: str, name: str) -> bool:
    if name == pattern or name.startswith(pattern + ".") or name.startswith(pattern + "["):
        return True
    # Brackets are literal in parameter names: escape them for fnmatch ("[" -> "[[]").
    glob = pattern.replace("[", "[[]")
    return fnmatch.fnmatchcase(name, glob)


def select(robot: Robot, patterns, *, what: str = "params") -> np.ndarray:
    """The parameters named by ``patterns``, a boolean mask over :func:`parameter_names`.

    Parameters
    ----------
    robot : Robot
    patterns : str or sequence of str
        See the module docstring; a string is split at commas and spaces.
    what : str
        The argument named in errors.

    Raises
    ------
    InputError
        A pattern that names no parameter (with the kinds and index ranges).
    """
    names = parameter_names(robot)
    if isinstance(patterns, str):
        patterns = [p for p in patterns.replace(",", " ").split() if p]
    mask = np.zeros(len(names), dtype=bool)
    for p in patterns:
        hit = np.array([_matches(str(p), n) for n in names])
        if not hit.any():
            raise InputError(
                f"{what}: {str(p)!r} names no parameter of {robot.name}; expected "
                f"exit[0..{robot.n_cables - 1}].x|y|z, anchor[...], "
                f"drum_radius[0..{robot.n_drums - 1}], initial_length[0..{robot.n_cables - 1}], "
                "imu_mount.x|y|z, a kind or a glob"
            )
        mask |= hit
    return mask
