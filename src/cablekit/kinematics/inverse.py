"""Inverse kinematics of batches of poses: branch, cable, drum and motor coordinates and the
transmission's reachability (the vectorised NumPy reference and the compiled kernel of
:mod:`cablekit.kernels.ik`). Conventions: :mod:`cablekit.kinematics`.
"""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..kernels import reference as core
from ..kernels.reference import coordinate_extent
from ..kernels.status import Status
from ..kernels.status import labels as status_labels
from ..kernels.tolerances import reachability_tolerance
from ..model.robot import Robot
from ..results import Result, batch_records, jsonable, new_axes, plot_per_cable, readonly
from ..spatial import require_finite
from ..transmission import motor_angles_from_drum_angles
from .branches import (
    _pulleys,
    _routed,
    branch_vectors,
    check_position,
    paid_out_lengths,
    pose_rotation,
)

__all__ = [
    "InverseKinematicsResult",
    "inverse_kinematics",
]


class InverseKinematicsResult(Result):
    """Inverse kinematics of a batch of poses (shapes with batch shape ``...``).

    Follows the result protocol of :mod:`cablekit.results`; ``ok`` is ``reachable``.

    Attributes
    ----------
    branch_vectors : ndarray (..., m, 3)
        l_i u_i (m).
    unit_vectors : ndarray (..., m, 3)
        u_i (zero for degenerate branches).
    branch_lengths : ndarray (..., m)
        l_i (m).
    cable_lengths : ndarray (..., m)
        Paid-out lengths rho_i (m).
    drum_angles : ndarray (..., d) or None
        rad, from the home pose, positive paying out; None when the robot file gives no
        drum radius (``robot.has_drum_radius``).
    motor_angles : ndarray (..., k) or None
        rad, read from the directly driven drums; None without a drum radius.
    reachability_residual : ndarray (..., d)
        Cable length (m) each drum would have to slip for the transmission to reach the pose.
        It does not depend on the radius when every drum has the same one, which is the
        case without a radius in the file (no ``drums`` list), so it is given then too.
    reachable : ndarray (...) of bool
        Residual within the reachability tolerance
        (:func:`cablekit.kernels.tolerances.reachability_tolerance`: 1 um for metre-size
        cables), no degenerate branch and every number finite: ``status == 'ok'``.
    degenerate : ndarray (...) of bool
        Some branch has zero length.
    status : ndarray (...) of str
        ``ok``, ``unreachable`` (residual too large, or a wrap beyond an exit pulley's
        range), ``degenerate`` (also: an anchor on a swivel axis or inside a wheel) or
        ``non-finite``
        (a length, angle or residual overflowed); see
        :class:`cablekit.kernels.status.Status`.
    cable_names : tuple of str
        Branch names (labels of tables and plots; empty when not known).

    Notes
    -----
    The compiled path leaves ``branch_vectors`` and ``unit_vectors`` (the two largest
    arrays) to be derived from the poses on first access, which more than halves the memory
    the kernel writes; read-only attributes either way.
    """

    __slots__ = (
        "_branch_vectors",
        "_unit_vectors",
        "_pose",
        "branch_lengths",
        "cable_lengths",
        "drum_angles",
        "motor_angles",
        "reachability_residual",
        "reachable",
        "degenerate",
        "status",
        "cable_names",
    )

    def __init__(
        self,
        branch_vectors=None,
        unit_vectors=None,
        branch_lengths=None,
        cable_lengths=None,
        drum_angles=None,
        motor_angles=None,
        reachability_residual=None,
        reachable=None,
        degenerate=None,
        status=None,
        cable_names=(),
        *,
        pose=None,
    ):
        if (branch_vectors is None or unit_vectors is None) and pose is None:
            raise InputError("InverseKinematicsResult: give branch_vectors and unit_vectors")
        values = dict(
            _branch_vectors=branch_vectors,
            _unit_vectors=unit_vectors,
            _pose=pose,
            branch_lengths=branch_lengths,
            cable_lengths=cable_lengths,
            drum_angles=drum_angles,
            motor_angles=motor_angles,
            reachability_residual=reachability_residual,
            reachable=reachable,
            degenerate=degenerate,
            status=status,
            cable_names=tuple(cable_names),
        )
        for k, v in values.items():
            object.__setattr__(self, k, readonly(v))

    def __setattr__(self, name, value):
        raise AttributeError(f"InverseKinematicsResult is immutable: cannot set {name!r}")

    @property
    def ok(self) -> np.ndarray:
        """Per pose: reachable, not degenerate, finite (``status == 'ok'``), shape (...)."""
        return self.reachable

    @property
    def message(self) -> str:
        n = self.reachable.size
        bad = {
            str(k): int(c)
            for k, c in zip(*np.unique(self.status, return_counts=True), strict=True)
            if k != "ok"
        }
        why = "".join(f", {c} {k}" for k, c in bad.items())
        return f"{n - sum(bad.values())} of {n} poses reachable{why}"

    def _data(self) -> dict:
        angles = {} if self.motor_angles is None else {
            "drum_angles": self.drum_angles,
            "motor_angles": self.motor_angles,
        }  # fmt: skip
        return {
            "branch_lengths": self.branch_lengths,
            "cable_lengths": self.cable_lengths,
            **angles,
            "reachable": self.reachable,
            "ok": self.reachable,
            "reachability_residual": np.abs(self.reachability_residual).max(axis=-1),
            "degenerate": self.degenerate,
            "status": self.status,
            "message": self.message,
        }

    def to_dict(self) -> dict:
        """Batched arrays as nested lists: ``branch_lengths``, ``cable_lengths`` (m),
        ``drum_angles``, ``motor_angles`` (rad; left out without a drum radius),
        ``reachable``, ``ok``,
        ``reachability_residual`` (largest drum slip per pose, m), ``degenerate``,
        ``status``, ``message``. The branch vectors are left out (derived from the poses)."""
        return jsonable(self._data())

    def records(self) -> list[dict]:
        """One JSON-ready dict per pose (C order), the keys of :meth:`to_dict`."""
        return batch_records(self._data(), self.reachable.shape)

    def plot(self, ax=None):
        """Paid-out cable lengths (m): bars for one pose, one line per branch over poses.

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="InverseKinematicsResult.plot")
        return plot_per_cable(
            ax,
            self.cable_lengths,
            self.cable_names,
            ylabel="paid-out length (m)",
            title=self.message,
        )

    def _derive(self):
        robot, p, R, batch = self._pose
        m = robot.n_cables
        if robot.has_exit_pulleys:
            # Over exit pulleys the vectors are the free segments and their units.
            v, u = _routed(robot, p, R)[:2]
            shape = batch + (m, 3)
            v = np.ascontiguousarray(np.broadcast_to(v, shape))
            u = np.ascontiguousarray(np.broadcast_to(u, shape))
            object.__setattr__(self, "_branch_vectors", readonly(v))
            object.__setattr__(self, "_unit_vectors", readonly(u))
            return
        v = branch_vectors(robot, p, R)
        v = np.ascontiguousarray(np.broadcast_to(v, batch + (m, 3)))
        length = self.branch_lengths
        extent = coordinate_extent(robot.exit_points, robot.anchors)
        floor = np.broadcast_to(core.coordinate_floor(p, extent), batch)
        with np.errstate(invalid="ignore"):
            degenerate = length < floor[..., None]
            u = v / np.where(degenerate, np.inf, length)[..., None]
        object.__setattr__(self, "_branch_vectors", readonly(v))
        object.__setattr__(self, "_unit_vectors", readonly(u))

    @property
    def branch_vectors(self) -> np.ndarray:
        if self._branch_vectors is None:
            self._derive()
        return self._branch_vectors

    @property
    def unit_vectors(self) -> np.ndarray:
        if self._unit_vectors is None:
            self._derive()
        return self._unit_vectors

    def __reduce__(self):
        return (
            InverseKinematicsResult,
            (
                self.branch_vectors,
                self.unit_vectors,
                self.branch_lengths,
                self.cable_lengths,
                self.drum_angles,
                self.motor_angles,
                self.reachability_residual,
                self.reachable,
                self.degenerate,
                self.status,
                self.cable_names,
            ),
        )

    def __repr__(self) -> str:
        return (
            f"InverseKinematicsResult(batch={self.reachable.shape}, "
            f"reachable={int(np.count_nonzero(self.reachable))}/{self.reachable.size})"
        )


def inverse_kinematics(
    robot: Robot, position, *, alpha=0.0, rotation=None, rpy=None, backend: str = "auto"
) -> InverseKinematicsResult:
    """Branch, cable, drum and motor coordinates of poses.

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    alpha : array_like, shape (...), optional
        Pulley angle (rad).
    rotation : array_like, shape (..., 3, 3), optional
    rpy : array_like, shape (..., 3), optional
        Alternative to ``rotation``: roll, pitch, yaw (rad).
    backend : {'auto', 'numba', 'numpy'}
        ``numba``: the compiled kernel (:mod:`cablekit.kernels.ik`), parallel over poses;
        ``numpy``: the vectorised reference; ``auto``: numba for batches of at least
        :data:`NUMBA_MIN_BATCH` poses.

    Returns
    -------
    InverseKinematicsResult

    Examples
    --------
    >>> import cablekit as ck
    >>> robot = ck.load_robot("cdsmg-b")
    >>> ik = ck.inverse_kinematics(robot, [0.0, 0.0, 1.2])
    >>> bool(ik.reachable), float(abs(ik.motor_angles).max())
    (True, 0.0)
    """
    if backend not in ("auto", "numba", "numpy"):
        raise InputError(f"backend: expected 'auto', 'numba' or 'numpy', got {backend!r}")
    p = check_position(robot, position)
    R = pose_rotation(robot, rotation, rpy)
    a = require_finite(np.asarray(alpha, dtype=float), "alpha")
    if not robot.has_loop and np.any(a):
        # Same policy as gamma in statics: a pulley angle for a robot without a pulley is a
        # mistake, not something to ignore.
        raise InputError(f"alpha: {robot.name} has no pulley, so alpha must be 0")
    batch = np.broadcast_shapes(p.shape[:-1], a.shape, () if R is None else R.shape[:-2])
    N = int(np.prod(batch))
    if backend == "numba" or (backend == "auto" and N >= NUMBA_MIN_BATCH):
        return _inverse_kinematics_numba(robot, p, a, R, batch)
    v, u, length, degenerate, branch_status = _routed(robot, p, R)
    wrap_out = (
        np.zeros(length.shape[:-1], dtype=bool)
        if branch_status is None
        else (branch_status == Status.UNREACHABLE).any(axis=-1)
    )
    radius = radius_for_reachability(robot)
    with np.errstate(over="ignore", invalid="ignore"):
        rho = paid_out_lengths(robot, length, alpha)
        bod = robot.branch_of_drum
        theta = (rho[..., bod] - robot.home_paid_out[bod]) / radius
        motors = motor_angles_from_drum_angles(robot, theta)
        residual = (theta - motors @ robot.drum_from_motor.T) * radius
        bad = degenerate.any(axis=-1)
        finite = np.isfinite(residual).all(axis=-1) & np.isfinite(motors).all(axis=-1)
        finite &= np.isfinite(rho).all(axis=-1) & np.isfinite(theta).all(axis=-1)
        far = ~(np.abs(residual).max(axis=-1) <= reachability_tolerance(rho)) | wrap_out
    code = np.where(
        ~finite,
        Status.NON_FINITE,
        np.where(bad, Status.DEGENERATE, np.where(far, Status.UNREACHABLE, Status.OK)),
    )
    has_r = robot.has_drum_radius
    return InverseKinematicsResult(
        branch_vectors=v,
        unit_vectors=u,
        branch_lengths=length,
        cable_lengths=rho,
        drum_angles=theta if has_r else None,
        motor_angles=motors if has_r else None,
        reachability_residual=residual,
        reachable=code == Status.OK,
        degenerate=bad,
        status=status_labels(code),
        cable_names=robot.cable_names,
    )


NUMBA_MIN_BATCH = 64
"""Batches at least this large use the compiled kernels when ``backend='auto'``."""


def radius_for_reachability(robot: Robot) -> np.ndarray:
    """The drum radii, or ones for a robot file without a radius.

    Without a radius (no ``drums`` list, no ``cable_defaults.drum_radius``) every drum has
    the same unknown radius r, and the reachability residual ``r (theta - T L theta)`` with
    ``theta = delta_rho / r`` is ``delta_rho - T L delta_rho`` whatever r is: computed with
    r = 1, it is exact. The angles computed with it are not returned.

    Parameters
    ----------
    robot : Robot
        With or without a drum radius.

    Returns
    -------
    ndarray, shape (d,)
        m.
    """
    return robot.drum_radius if robot.has_drum_radius else np.ones(robot.n_drums)


def _c(a, dtype=float) -> np.ndarray:
    """A writable C-contiguous array (one array type per kernel argument: no recompiles)."""
    return np.require(a, dtype=dtype, requirements=["C", "W"])


def _flat(a, shape) -> np.ndarray:
    """``a`` broadcast to ``shape`` as a writable C-contiguous array, copied only if needed."""
    a = np.asarray(a, dtype=float)
    if a.shape != tuple(shape):
        a = np.broadcast_to(a, shape)
    return _c(a)


def _inverse_kinematics_numba(robot: Robot, p, alpha, R, batch) -> InverseKinematicsResult:
    # Imported here: Numba's import (~0.5 s) is paid by the first compiled call, not by
    # `import cablekit` (the NumPy-only modules of the core are imported at the top).
    from ..kernels.batch import run_threads
    from ..kernels.ik import inverse_kinematics_kernel

    N = int(np.prod(batch))
    m, d, k = robot.n_cables, robot.n_drums, robot.n_motors
    flatp = _flat(p, batch + (3,)).reshape(N, 3)
    flata = _flat(alpha, batch).reshape(N)
    flatR = np.zeros((1, 3, 3)) if R is None else _flat(R, batch + (3, 3)).reshape(N, 3, 3)
    length = np.empty((N, m))
    rho = np.empty((N, m))
    theta = np.empty((N, d))
    motors = np.empty((N, k))
    residual = np.empty((N, d))
    code = np.empty(N, dtype=np.int8)
    degenerate = np.empty(N, dtype=bool)
    if robot.has_exit_pulleys:
        # Imported here, as the kernel above: a compiled module (Numba's import).
        from ..kernels.routing import routed_branches

        routed_length, _, _, _, routed_status = routed_branches(
            flatp,
            None if R is None else flatR,
            robot.anchors,
            robot.exit_points,
            _pulleys(robot),
            coordinate_extent(robot.exit_points, robot.anchors),
        )
    else:
        routed_length = routed_status = None
    consts = (
        R is not None,
        _c(robot.anchors),
        _c(robot.exit_points),
        _c(robot.loop_sign * robot.pulley_radius),
        coordinate_extent(robot.exit_points, robot.anchors),
        _c(robot.home_paid_out),
        _c(robot.branch_of_drum, np.int64),
        _c(radius_for_reachability(robot)),
        _c(robot.motor_from_drum),
        _c(robot.drum_from_motor),
    )

    def run(a, b):
        inverse_kinematics_kernel(
            flatp[a:b],
            flata[a:b],
            flatR if R is None else flatR[a:b],
            *consts,
            None if routed_length is None else routed_length[a:b],
            None if routed_status is None else routed_status[a:b],
            length[a:b],
            rho[a:b],
            theta[a:b],
            motors[a:b],
            residual[a:b],
            code[a:b],
            degenerate[a:b],
        )

    run_threads(run, N, min_items=16384)
    return InverseKinematicsResult(
        branch_lengths=length.reshape(batch + (m,)),
        cable_lengths=rho.reshape(batch + (m,)),
        drum_angles=theta.reshape(batch + (d,)) if robot.has_drum_radius else None,
        motor_angles=motors.reshape(batch + (k,)) if robot.has_drum_radius else None,
        reachability_residual=residual.reshape(batch + (d,)),
        reachable=(code == Status.OK).reshape(batch),
        degenerate=degenerate.reshape(batch),
        status=status_labels(code).reshape(batch),
        cable_names=robot.cable_names,
        # Copies: the vectors are derived later, after the caller may have reused its arrays.
        pose=(robot, np.array(p), None if R is None else np.array(R), batch),
    )
