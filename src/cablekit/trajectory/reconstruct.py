"""The platform trajectory from a log of measured motor angles (batched forward kinematics).

The log is solved in blocks of consecutive samples. Each block is one batched call of
:func:`cablekit.forward_kinematics`, warm-started from the last solved pose of the previous
block: every sample of the block starts from one Gauss-Newton step linearised there,
``q0 = q_last + J(q_last)^+ (rho_target - rho(q_last))``, which is within the
Levenberg-Marquardt basin for the small motions of a block (a fraction of a second at
controller rates), so most samples converge in two or three iterations.

Log file (CSV): a header row, a column ``t`` (s, strictly increasing) and one column per
motor, named ``motor_<name>`` (as exported by :mod:`.export`) or just ``<name>`` (rad, from
the home pose). Other columns are ignored, so an exported trajectory is a valid log.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..budget import label
from ..errors import InputError, ShapeError
from ..fileio import read_csv_table
from ..inputs import input_path
from ..kinematics import (
    branch_lengths,
    coordinate_jacobian,
    coordinates_from_pose,
    forward_kinematics,
    paid_out_from_motor_angles,
    paid_out_lengths,
    pose_from_coordinates,
)
from ..model.robot import Robot
from ..results import Result, jsonable, new_axes

__all__ = ["Reconstruction", "read_motor_log", "reconstruct_trajectory"]


@dataclass(frozen=True)
class Reconstruction(Result):
    """Poses recovered from motor angles (time first).

    Follows the result protocol of :mod:`cablekit.results`; ``ok`` is ``success``.

    Attributes
    ----------
    t : ndarray (T,)
        s.
    coordinates : ndarray (T, n_q)
        In the order of ``robot.coordinates``.
    position : ndarray (T, 3)
        m.
    alpha : ndarray (T,)
        rad.
    rpy : ndarray (T, 3)
        rad (zero for an orientation-locked robot).
    success : ndarray (T,) of bool
        ``status == 'ok'``.
    status : ndarray (T,) of str
        As :class:`cablekit.ForwardKinematicsResult`: ``ok``, ``not-converged``,
        ``inconsistent``.
    iterations : ndarray (T,) of int
    residual : ndarray (T,)
        Largest paid-out length mismatch (m).
    rotation : ndarray (T, 3, 3) or None
        The platform's orientation (F1 in F0) for a robot whose platform rotates.
    """

    t: np.ndarray
    coordinates: np.ndarray
    position: np.ndarray
    alpha: np.ndarray
    rpy: np.ndarray
    success: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray
    rotation: np.ndarray | None = None

    def summary(self) -> dict:
        """Sample count, success count, worst residual (m), first failed time (s)."""
        bad = ~self.success
        return {
            "samples": int(self.t.size),
            "converged": int(self.success.sum()),
            "max_residual": float(self.residual.max()) if self.t.size else 0.0,
            "first_failure_time": float(self.t[np.argmax(bad)]) if bad.any() else None,
        }

    @property
    def ok(self) -> np.ndarray:
        """Per sample: the pose was recovered (``status == 'ok'``), shape (T,)."""
        return self.success

    @property
    def message(self) -> str:
        s = self.summary()
        text = f"{s['converged']} of {s['samples']} samples recovered"
        if s["first_failure_time"] is not None:
            text += f"; first failure at t = {s['first_failure_time']:.6g} s"
        return text

    def to_dict(self) -> dict:
        """:meth:`summary` with ``status`` (``ok`` when every sample converged, else
        ``not-converged`` or ``inconsistent``, the first failure's), ``ok`` and ``message``;
        the time series are in :meth:`columns`."""
        bad = self.status[self.status != "ok"]
        return jsonable(
            {
                **self.summary(),
                "ok": bool(self.success.all()),
                "status": str(bad[0]) if bad.size else "ok",
                "message": self.message,
            }
        )

    def plot(self, ax=None):
        """Recovered position (m) against time, x, y and z on one panel.

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="Reconstruction.plot")
        for k, n in enumerate("xyz"):
            ax.plot(self.t, self.position[:, k], label=n)
        bad = ~self.success
        if bad.any():
            ax.plot(self.t[bad], self.position[bad, 0], "x", color="C3", label="not recovered")
        ax.set_xlabel("time (s)")
        ax.set_ylabel("position (m)")
        ax.set_title(self.message)
        ax.legend(fontsize="small")
        return ax

    def columns(self, robot: Robot) -> dict[str, np.ndarray]:
        """``t``, the coordinates by name, ``success`` (0/1) and ``residual``."""
        cols = {"t": self.t}
        for i, n in enumerate(robot.coordinates):
            cols[n] = self.coordinates[:, i]
        cols["success"] = self.success.astype(float)
        cols["residual"] = self.residual
        return cols


def read_motor_log(path, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """Read a motor-angle log (CSV).

    Parameters
    ----------
    path : path-like
        A CSV file with a ``t`` column (s, increasing) and, per motor ``n``, its angle (rad)
        in the column ``motor_<n>`` or ``<n>``.
    robot : Robot
        Its motor names, for the columns.

    Returns
    -------
    t : ndarray (T,)
    motor_angles : ndarray (T, k)
    """
    path = input_path(path, "motor log")
    cols = read_csv_table(path, required=("t",), any_of=True)
    angles = motor_columns(cols, robot, path)
    t = cols["t"]
    check_increasing(t, path)
    return t, angles


def motor_columns(cols: dict, robot: Robot, source) -> np.ndarray:
    """The motor angles of a log's columns, shape (T, k), in the robot's motor order.

    Each motor ``n`` is the column ``motor_<n>`` or ``<n>``.

    Raises
    ------
    InputError
        Naming the first motor without a column and the header.
    """
    angles = []
    for n in robot.motor_names:
        for key in (f"motor_{n}", n):
            if key in cols:
                angles.append(cols[key])
                break
        else:
            raise InputError(
                f"{source}: missing column 'motor_{n}' (or '{n}') for motor {n!r}; the header "
                f"is {list(cols)}"
            )
    return np.stack(angles, axis=-1)


def check_increasing(t: np.ndarray, source) -> None:
    """Refuse times that do not strictly increase, naming the CSV line (header = line 1)."""
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise InputError(
            f"{source}: line {k + 2}, column 't': times must strictly increase, got {t[k]} "
            f"after {t[k - 1]}"
        )


def reconstruct_trajectory(
    robot: Robot,
    t,
    motor_angles,
    *,
    block: int = 500,
    initial_guess=None,
    residual_tolerance: float = 1e-6,
) -> Reconstruction:
    """Platform poses along a motor-angle log, by warm-started batched forward kinematics.

    Parameters
    ----------
    robot : Robot
    t : array_like, shape (T,)
        Sample times (s).
    motor_angles : array_like, shape (T, k)
        Measured motor angles from the home pose (rad).
    block : int
        Samples per batched solve.
    initial_guess : array_like, shape (n_q,), optional
        Coordinates near the first sample; default: the home pose.
    residual_tolerance : float
        Largest paid-out mismatch (m) that counts as success.

    Returns
    -------
    Reconstruction
    """
    robot.require("the reconstruction from motor angles", "drum_radius")
    t = np.asarray(t, dtype=float)
    th = np.asarray(motor_angles, dtype=float)
    if t.ndim != 1:
        raise ShapeError(f"t: expected shape (T,), got {t.shape}")
    if th.shape != (t.size, robot.n_motors):
        raise ShapeError(
            f"motor_angles: expected shape ({t.size}, {robot.n_motors}), got {th.shape}"
        )
    for name, v in (("t", t), ("motor_angles", th)):
        if not np.all(np.isfinite(v)):
            k = int(np.flatnonzero(~np.isfinite(v).reshape(t.size, -1).all(axis=-1))[0])
            raise InputError(f"{label(name)}: expected finite numbers, got {v[k]} at sample {k}")
    if not (np.isfinite(residual_tolerance) and residual_tolerance > 0):
        raise InputError(
            f"residual_tolerance: expected a positive length (m), got {residual_tolerance!r}"
        )
    if int(block) < 1:
        raise InputError(f"block: expected a positive number of samples, got {block}")
    block = int(block)
    nq = len(robot.coordinates)
    T = t.size
    q = np.zeros((T, nq))
    success = np.zeros(T, dtype=bool)
    status = np.empty(T, dtype=object)
    iterations = np.zeros(T, dtype=int)
    residual = np.zeros(T)
    rpy = np.zeros((T, 3))
    target = paid_out_from_motor_angles(robot, th)
    if initial_guess is None:
        rot = robot.home_rotation if robot.motion in ("spatial", "planar") else None
        last = coordinates_from_pose(robot, robot.home_position, robot.home_alpha, rot)
    else:
        last = np.asarray(initial_guess, dtype=float)
        if last.shape != (nq,):
            raise ShapeError(f"initial_guess: expected shape ({nq},), got {last.shape}")
    for start in range(0, T, block):
        sl = slice(start, min(T, start + block))
        guess = _linearised_guess(robot, last, target[sl])
        res = forward_kinematics(
            robot,
            th[sl],
            initial_guess=guess,
            residual_tolerance=residual_tolerance,
            cable_model="straight",
        )
        q[sl] = res.coordinates
        success[sl] = res.success
        status[sl] = res.status
        iterations[sl] = res.iterations
        residual[sl] = res.residual
        rpy[sl] = res.rpy
        # Warm start the next block from the last converged pose of this one.
        ok = np.flatnonzero(res.success)
        if ok.size:
            last = res.coordinates[ok[-1]]

    position, rot, alpha = pose_from_coordinates(robot, q)
    return Reconstruction(
        rotation=rot,
        t=t,
        coordinates=q,
        position=position,
        alpha=alpha,
        rpy=rpy,
        success=success,
        status=status.astype(str),
        iterations=iterations,
        residual=residual,
    )


def _linearised_guess(robot, q_last, target):
    """One Gauss-Newton step from ``q_last`` towards each target, shape (B, n_q)."""

    p, rot, alpha = pose_from_coordinates(robot, q_last)
    rho = paid_out_lengths(robot, branch_lengths(robot, p, rot), alpha)
    J = coordinate_jacobian(robot, q_last)
    step = np.linalg.lstsq(J, (target - rho).T, rcond=None)[0].T
    return q_last + step
