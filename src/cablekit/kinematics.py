"""Inverse and forward kinematics, Jacobians (batched over poses).

Conventions (design reference sections 2, 4, 5):

- Branch vector ``l_i u_i = p + R b_i - a_i`` (from exit A_i to anchor B_i).
- Paid-out length ``rho_i = l_i + e_i r_p alpha`` (e = loop signs; 0 off the loop).
- Drum angle ``theta_i = (rho_i - rho_i(home)) / r_w``, positive when paying out.
- Motor angles read from the drums through the transmission's left inverse; the
  reachability residual is what the transmission cannot produce (m of cable).
- Exact Jacobian ``rho_dot = J t`` with ``t = [p_dot; omega; alpha_dot]`` and rows
  ``J_i = [u_i, (R b_i) x u_i, e_i r_p]``, shape (..., m, 7).
- Over a swivel pulley at the exit (``exit_pulley`` in the robot file; docs/cable-models.md)
  the branch length is the wrapped arc plus the free segment, ``l_i = r_i beta_i + L_i``,
  and ``u_i`` is the unit free segment from the tangent point T_i to B_i (the gradient of
  ``l_i``, by the envelope property): the branch vector is ``B_i - T_i``.

Degenerate input policy: a branch shorter than :data:`MIN_LENGTH` has no direction; its unit
vector is set to zero and the pose is flagged ``degenerate`` (never a NaN). A pose whose
numbers overflow (lengths of 1e200 m) has the status ``non-finite`` and is not reachable.
Geometry and tolerances come from the kinetostatic core (:mod:`cablekit.kernels`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .budget import label
from .errors import InputError, ShapeError
from .kernels import reference as core
from .kernels.pulley import exit_pulley_geometry as geometry
from .kernels.reference import coordinate_extent
from .kernels.status import Status
from .kernels.status import labels as status_labels
from .kernels.tolerances import MIN_LENGTH, REACHABILITY_ATOL, reachability_tolerance
from .model.robot import ANGLE_ABOUT, Robot
from .results import Result, batch_records, jsonable, new_axes, plot_per_cable, readonly
from .spatial import (
    angular_velocity_matrix_rpy,
    as_vectors,
    planar_angle,
    require_finite,
    rotation_from_rpy,
    rpy_from_rotation,
)
from .transmission import motor_angles_from_drum_angles

__all__ = [
    "MIN_LENGTH",
    "REACHABILITY_TOLERANCE",
    "InverseKinematicsResult",
    "ForwardKinematicsResult",
    "pose_rotation",
    "check_position",
    "branch_vectors",
    "branch_lengths",
    "exit_pulley_geometry",
    "paid_out_lengths",
    "drum_angles_from_paid_out",
    "paid_out_from_drum_angles",
    "inverse_kinematics",
    "jacobian",
    "coordinate_jacobian",
    "pose_from_coordinates",
    "coordinates_from_pose",
    "paper_jacobians",
    "forward_kinematics",
]

REACHABILITY_TOLERANCE = REACHABILITY_ATOL
"""Largest reachability residual (m of cable) for a pose of metre-size lengths to count as
reachable; for long cables the round-off term of
:func:`cablekit.kernels.tolerances.reachability_tolerance` is added."""


def pose_rotation(robot: Robot, rotation=None, rpy=None, batch_shape=()) -> np.ndarray | None:
    """The platform rotation for a pose, or None for the identity (fast path).

    Parameters
    ----------
    robot : Robot
    rotation : array_like, shape (..., 3, 3), optional
    rpy : array_like, shape (..., 3), optional
        Roll, pitch, yaw (rad); exclusive with ``rotation``.
    """
    if rotation is not None and rpy is not None:
        raise InputError("give either rotation or rpy, not both")
    if rpy is not None:
        rpy = require_finite(as_vectors(rpy, "rpy"), "rpy")
        if rpy.shape == (3,) and not np.any(rpy):
            # Identity fast path for one zero rpy only: a batch of zeros keeps its batch
            # shape in the results (the output shape never depends on the values).
            return None
        if robot.motion == "planar":
            k = robot.plane_normal
            off = [a for a in range(3) if a != k]
            if np.any(rpy[..., off]):
                names = " = ".join(ANGLE_ABOUT[a] for a in off)
                raise InputError(
                    f"rpy: a planar robot in the {robot.plane} plane turns about "
                    f"{'xyz'[k]} only ({names} = 0)"
                )
        return rotation_from_rpy(rpy)
    if rotation is None:
        return None
    R = np.asarray(rotation, dtype=float)
    if R.shape[-2:] != (3, 3):
        raise ShapeError(f"rotation: expected shape (..., 3, 3), got {R.shape}")
    return require_finite(R, "rotation")


def check_position(robot: Robot, position) -> np.ndarray:
    """``position`` as a float array (..., 3), checked: finite, and 0 along the normal of a
    planar robot's plane (z = 0 in the x-y plane).

    Raises
    ------
    ShapeError, InputError
    """
    p = require_finite(as_vectors(position, "position"), "position")
    if robot.is_planar and np.any(p[..., robot.plane_normal]):
        z = p[..., robot.plane_normal]
        axis = "xyz"[robot.plane_normal]
        raise InputError(
            f"position: {robot.name} is planar ({robot.plane} plane), expected {axis} = 0, "
            f"got {axis} = {float(z.flat[np.flatnonzero(z)[0]])!r}"
        )
    return p


def branch_vectors(robot: Robot, position, rotation=None) -> np.ndarray:
    """Branch vectors ``l_i u_i = p + R b_i - a_i``; over an exit pulley, the free segment
    ``B_i - T_i`` from the tangent point (whose length is not ``l_i``).

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    rotation : array_like, shape (..., 3, 3), optional
        Platform orientation; identity when omitted.

    Returns
    -------
    ndarray, shape (..., m, 3) (m)
    """
    p = as_vectors(position, "position")
    if robot.has_exit_pulleys:
        return _routed(robot, p, rotation, floor=False)[0]
    return core.branch_vectors(p, rotation, robot.anchors, robot.exit_points)


def _pulleys(robot: Robot):
    """The exit pulleys' arrays for the core, or None for straight branches only."""
    if not robot.has_exit_pulleys:
        return None
    return robot.exit_pulley_radius, robot.exit_pulley_axis, robot.exit_pulley_max_wrap


def _routed(robot: Robot, p, rotation, floor: bool = True):
    """``(v, u, length, degenerate, status)`` at positions p (..., 3), from
    :func:`cablekit.kernels.reference.routed_unit_vectors`; with the poses' length floor
    when ``floor``."""
    fl = None
    if floor:
        fl = core.coordinate_floor(p, coordinate_extent(robot.exit_points, robot.anchors))
    return core.routed_unit_vectors(
        p, rotation, robot.anchors, robot.exit_points, _pulleys(robot), fl
    )


def exit_pulley_geometry(robot: Robot, position, rotation=None, *, rpy=None):
    """The routed branches over the exit pulleys: wrap and swivel angles, wheel centres,
    tangent points, free segments and lengths (docs/cable-models.md).

    Branches without a pulley are straight (wrap 0, tangent point = exit point).

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    rotation : array_like, shape (..., 3, 3), optional
    rpy : array_like, shape (..., 3), optional
        Alternative to ``rotation`` (rad).

    Returns
    -------
    cablekit.kernels.pulley.PulleyGeometry
        Per branch, with a status: ``degenerate`` (anchor on the swivel axis or inside the
        wheel), ``unreachable`` (wrap beyond ``max_wrap``), ``non-finite``.
    """
    p = check_position(robot, position)
    R = pose_rotation(robot, rotation, rpy)
    B = core.branch_vectors(p, R, robot.anchors, robot.exit_points) + robot.exit_points
    floor = core.coordinate_floor(p, coordinate_extent(robot.exit_points, robot.anchors))
    return geometry(
        B,
        robot.exit_points,
        robot.exit_pulley_axis,
        robot.exit_pulley_radius,
        robot.exit_pulley_max_wrap,
        floor=floor,
    )


def _last_axis(a, n: int, name: str) -> np.ndarray:
    """``a`` as a float array of shape (..., n), or a ShapeError naming it."""
    a = np.asarray(a, dtype=float)
    if a.ndim == 0 or a.shape[-1] != n:
        raise ShapeError(f"{name}: expected shape (..., {n}), got {a.shape}")
    return a


def _unit(v, position=None, robot=None):
    """Unit vectors, lengths, degenerate flags; the length floor of the poses when given."""
    floor = None
    if position is not None:
        floor = core.coordinate_floor(position, coordinate_extent(robot.exit_points, robot.anchors))
    return core.unit_vectors(v, floor)


def branch_lengths(robot: Robot, position, rotation=None) -> np.ndarray:
    """Branch lengths l_i, shape (..., m) (m).

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    rotation : array_like, shape (..., 3, 3), optional
        Platform orientation (default: the robot's fixed orientation).
    """
    if robot.has_exit_pulleys:
        return _routed(robot, as_vectors(position, "position"), rotation, floor=False)[2]
    v = branch_vectors(robot, position, rotation)
    return np.sqrt(np.einsum("...i,...i->...", v, v))


def paid_out_lengths(robot: Robot, lengths, alpha=0.0) -> np.ndarray:
    """rho_i = l_i + e_i r_p alpha.

    Parameters
    ----------
    robot : Robot
    lengths : array_like, shape (..., m) (m)
    alpha : array_like, shape (...) (rad)

    Returns
    -------
    ndarray, shape (..., m) (m)
    """
    lengths = _last_axis(lengths, robot.n_cables, "lengths")
    if not robot.has_loop:
        return lengths
    a = np.asarray(alpha, dtype=float)
    return lengths + (robot.loop_sign * robot.pulley_radius) * a[..., None]


def drum_angles_from_paid_out(robot: Robot, paid_out) -> np.ndarray:
    """Drum angles theta = (rho - rho_home) / r_w, in drum order, shape (..., d) (rad).

    Raises
    ------
    InputError
        The robot file gives no drum radius (:meth:`Robot.require`).
    """
    robot.require("drum angles", "drum_radius")
    rho = _last_axis(paid_out, robot.n_cables, "paid_out")
    return (rho[..., robot.branch_of_drum] - robot.home_paid_out[robot.branch_of_drum]) / (
        robot.drum_radius
    )


def paid_out_from_drum_angles(robot: Robot, drum_angles) -> np.ndarray:
    """Paid-out lengths (branch order) from drum angles (drum order), shape (..., m) (m).

    Raises
    ------
    InputError
        The robot file gives no drum radius (:meth:`Robot.require`).
    """
    robot.require("paid-out lengths from drum angles", "drum_radius")
    th = _last_axis(drum_angles, robot.n_drums, "drum_angles")
    return robot.home_paid_out + (th * robot.drum_radius)[..., robot.drum_of_branch]


def paid_out_from_motor_angles(robot: Robot, motor_angles) -> np.ndarray:
    """Paid-out lengths (branch order) from motor angles, shape (..., m) (m).

    Raises
    ------
    InputError
        Naming ``motor_angles`` (as the caller knows it, see :func:`cablekit.budget.label`)
        and the first sample whose lengths overflow the float range; or the robot file
        gives no drum radius.
    """
    robot.require("paid-out lengths from motor angles", "drum_radius")
    th = np.asarray(motor_angles, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        target = paid_out_from_drum_angles(robot, th @ robot.drum_from_motor.T)
    bad = ~np.isfinite(target).all(axis=-1)
    if np.any(bad):
        k = np.unravel_index(int(np.argmax(bad)), bad.shape) if bad.ndim else ()
        where = f" at sample {', '.join(map(str, k))}" if len(k) else ""
        raise InputError(
            f"{label('motor_angles')}: {th[k].tolist()} rad{where} give paid-out cable "
            "lengths beyond the float range (the drum angles overflow); expected motor "
            "angles of a physical motion"
        )
    return target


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
    from .kernels.batch import run_threads
    from .kernels.ik import inverse_kinematics_kernel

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
        from .kernels.routing import routed_branches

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


def jacobian(robot: Robot, position, rotation=None, *, unit_vectors=None) -> np.ndarray:
    """Exact Jacobian ``rho_dot = J [p_dot; omega; alpha_dot]``.

    Rows ``J_i = [u_i, (R b_i) x u_i, e_i r_p]`` (design section 5; the paper's J_m
    differs in the moment arm of the loop branches, erratum 5).

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    rotation : array_like, shape (..., 3, 3), optional
    unit_vectors : array_like, shape (..., m, 3), optional
        Reuse u_i from :func:`inverse_kinematics`.

    Returns
    -------
    ndarray, shape (..., m, 7) (m/m, m/rad)
    """
    p = check_position(robot, position)
    if unit_vectors is None:
        unit_vectors = _routed(robot, p, rotation)[1]
    u = np.asarray(unit_vectors, dtype=float)
    if u.shape[-2:] != (robot.n_cables, 3):
        raise ShapeError(f"unit_vectors: expected shape (..., {robot.n_cables}, 3), got {u.shape}")
    lever = core.lever_arms(rotation, robot.anchors)
    return core.jacobian_rows(u, lever, robot.loop_sign * robot.pulley_radius)


def pose_from_coordinates(robot: Robot, q) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
    """Position, rotation (None for identity) and alpha from generalised coordinates.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (..., n_q)
        In the order of ``robot.coordinates``.

    Returns
    -------
    position : ndarray (..., 3)
    rotation : ndarray (..., 3, 3) or None
    alpha : ndarray (...)
    """
    q = np.asarray(q, dtype=float)
    names = robot.coordinates
    if q.shape[-1:] != (len(names),):
        raise ShapeError(f"q: expected shape (..., {len(names)}), got {q.shape}")
    col = {n: i for i, n in enumerate(names)}
    p = np.zeros(q.shape[:-1] + (3,))
    for axis, n in enumerate("xyz"):
        if n in col:
            p[..., axis] = q[..., col[n]]
    rot = None
    if robot.motion == "spatial":
        rot = rotation_from_rpy(q[..., [col["roll"], col["pitch"], col["yaw"]]])
    elif robot.motion == "planar":
        k = robot.plane_normal
        rpy = np.zeros(q.shape[:-1] + (3,))
        rpy[..., k] = q[..., col[ANGLE_ABOUT[k]]]
        rot = rotation_from_rpy(rpy)
    alpha = q[..., col["alpha"]] if "alpha" in col else np.zeros(q.shape[:-1])
    return p, rot, alpha


def coordinates_from_pose(robot: Robot, position, alpha=0.0, rotation=None) -> np.ndarray:
    """Generalised coordinates q (order ``robot.coordinates``) of poses.

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).
    alpha : array_like, shape (...)
        Pulley angle (rad); ignored without a loop.
    rotation : array_like, shape (..., 3, 3), optional
        Platform orientation; None for the identity. A planar body's angle is read about
        its plane's normal, in (-pi, pi].

    Returns
    -------
    ndarray, shape (..., n_q)
    """
    p = as_vectors(position, "position")
    a = np.asarray(alpha, dtype=float)
    shape = np.broadcast_shapes(p.shape[:-1], a.shape)
    cols = []
    rpy = None
    if rotation is not None and robot.motion == "planar":
        # The angle about the plane's normal, in (-pi, pi]: not through roll-pitch-yaw,
        # whose pitch is confined to [-pi/2, pi/2].
        rpy = np.zeros(np.shape(rotation)[:-2] + (3,))
        rpy[..., robot.plane_normal] = planar_angle(rotation, robot.plane_normal)
    elif rotation is not None:
        rpy = rpy_from_rotation(rotation)
    for n in robot.coordinates:
        if n in "xyz":
            cols.append(np.broadcast_to(p[..., "xyz".index(n)], shape))
        elif n == "alpha":
            cols.append(np.broadcast_to(a, shape))
        else:
            k = ("roll", "pitch", "yaw").index(n)
            cols.append(np.zeros(shape) if rpy is None else np.broadcast_to(rpy[..., k], shape))
    return np.stack(cols, axis=-1)


def coordinate_jacobian(robot: Robot, q, *, full_jacobian=None) -> np.ndarray:
    """d rho / d q for generalised coordinates q.

    Parameters
    ----------
    robot : Robot
    q : array_like, shape (..., n_q)
    full_jacobian : array_like, shape (..., m, 7), optional
        J at that pose, if already computed.

    Returns
    -------
    ndarray, shape (..., m, n_q)
    """
    q = np.asarray(q, dtype=float)
    p, rot, _ = pose_from_coordinates(robot, q)
    J = jacobian(robot, p, rot) if full_jacobian is None else full_jacobian
    names = robot.coordinates
    out = np.empty(J.shape[:-1] + (len(names),))
    col = {n: i for i, n in enumerate(names)}
    for axis, n in enumerate("xyz"):
        if n in col:
            out[..., col[n]] = J[..., axis]
    if "alpha" in col:
        out[..., col["alpha"]] = J[..., 6]
    if robot.motion == "spatial":
        rpy = q[..., [col["roll"], col["pitch"], col["yaw"]]]
        E = angular_velocity_matrix_rpy(rpy)
        out[..., [col["roll"], col["pitch"], col["yaw"]]] = np.einsum(
            "...mi,...ij->...mj", J[..., 3:6], E
        )
    elif robot.motion == "planar":
        # A turn about a fixed axis e_k: omega = theta_dot e_k.
        k = robot.plane_normal
        out[..., col[ANGLE_ABOUT[k]]] = J[..., 3 + k]
    return out


def paper_jacobians(robot: Robot, position) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The paper's A_g, B_g and J_m = B_g^-1 A_g (Eqs. 23-25), for comparison.

    The loop's two branches are replaced by the virtual cable 12 (exit and anchor the means
    of theirs); rows are: virtual cable 12, the other branches in order, the pulley. With
    erratum 2 applied, the pulley row reads ``alpha_dot = sum_i e_i rho_dot_i / (2 r_p)``.
    R = I, as in the paper.

    Parameters
    ----------
    robot : Robot
    position : array_like, shape (..., 3)
        P in F0 (m).

    Returns
    -------
    A_g : ndarray (..., m, 7)
    B_g : ndarray (m, m)
    J_m : ndarray (..., m, 7)
        Maps the twist [p_dot; omega; alpha_dot] to rho_dot (branch order).
    """
    robot.refuse_exit_pulleys("the paper's Jacobians")
    if not robot.has_loop or not robot.is_rigid_body:
        raise InputError(f"{robot.name}: the paper's Jacobians need a rigid platform with a loop")
    p = as_vectors(position, "position")
    loop = np.flatnonzero(robot.loop_sign)
    others = np.flatnonzero(robot.loop_sign == 0)
    m = robot.n_cables
    a12 = robot.exit_points[loop].mean(axis=0)
    b12 = robot.anchors[loop].mean(axis=0)
    a = np.vstack([a12, robot.exit_points[others]])
    b = np.vstack([b12, robot.anchors[others]])
    u, _, _ = _unit(p[..., None, :] + b - a)
    A = np.zeros(p.shape[:-1] + (m, 7))
    A[..., : m - 1, 0:3] = u
    A[..., : m - 1, 3:6] = np.cross(np.broadcast_to(b, u.shape), u)
    A[..., m - 1, 6] = 1.0
    B = np.zeros((m, m))
    B[0, loop] = 0.5
    for r, i in enumerate(others, start=1):
        B[r, i] = 1.0
    B[m - 1, loop] = robot.loop_sign[loop] / (2.0 * robot.pulley_radius)
    Jm = np.linalg.solve(B, A)
    return A, B, Jm


@dataclass(frozen=True)
class ForwardKinematicsResult(Result):
    """Forward kinematics of a batch (batch shape ``...``).

    Follows the result protocol of :mod:`cablekit.results`; ``ok`` is ``success``.

    Attributes
    ----------
    coordinates : ndarray (..., n_q)
        q in the order of ``robot.coordinates``.
    position : ndarray (..., 3)
        P (m).
    alpha : ndarray (...)
        Pulley angle (rad).
    rotation : ndarray (..., 3, 3)
    rpy : ndarray (..., 3)
        Roll, pitch, yaw (rad).
    success : ndarray (...) of bool
        Converged with a residual within ``residual_tolerance``: ``status == 'ok'``.
    status : ndarray (...) of str
        ``ok``, ``inconsistent`` (a least-squares solution whose residual is too large:
        motor angles the transmission and geometry cannot produce together) or
        ``not-converged`` (the iteration limit); see :class:`cablekit.kernels.status.Status`.
    iterations : ndarray (...) of int
    residual : ndarray (...)
        Largest |rho(q) - rho_target| (m).
    """

    coordinates: np.ndarray
    position: np.ndarray
    alpha: np.ndarray
    rotation: np.ndarray
    rpy: np.ndarray
    success: np.ndarray
    status: np.ndarray
    iterations: np.ndarray
    residual: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """Per solve: converged within the residual tolerance, shape (...)."""
        return self.success

    @property
    def message(self) -> str:
        n = self.success.size
        ok = int(np.count_nonzero(self.success))
        worst = float(np.max(self.residual)) if n else 0.0
        return f"{ok} of {n} solves converged; worst residual {worst:.3g} m"

    def _data(self) -> dict:
        return {
            "position": self.position,
            "alpha": self.alpha,
            "rpy": self.rpy,
            "rotation": self.rotation,
            "coordinates": self.coordinates,
            "success": self.success,
            "ok": self.success,
            "status": self.status,
            "residual": self.residual,
            "iterations": self.iterations,
            "message": self.message,
        }

    def to_dict(self) -> dict:
        """Batched arrays as nested lists: ``position`` (m), ``alpha``, ``rpy`` (rad),
        ``rotation`` (the matrix R, row by row), ``coordinates``, ``success``, ``ok``,
        ``status``, ``residual`` (m), ``iterations``, ``message``."""
        return jsonable(self._data())

    def records(self) -> list[dict]:
        """One JSON-ready dict per solve (C order), the keys of :meth:`to_dict`."""
        return batch_records(self._data(), self.success.shape)

    def plot(self, ax=None):
        """Positions found in the x-y plane (m), converged ones in blue, others in red.

        Parameters
        ----------
        ax : matplotlib Axes, optional

        Returns
        -------
        matplotlib.axes.Axes
        """
        ax = new_axes(ax, feature="ForwardKinematicsResult.plot")
        p = self.position.reshape(-1, 3)
        ok = self.success.reshape(-1)
        ax.plot(p[ok, 0], p[ok, 1], "o", color="C0", label="converged")
        if not ok.all():
            ax.plot(p[~ok, 0], p[~ok, 1], "x", color="C3", label="not converged")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_title(self.message)
        ax.legend(fontsize="small")
        return ax


def _start_coordinates(robot: Robot, rho, initial_guess, batch) -> np.ndarray:
    """Starting coordinates (N, nq) of a forward-kinematics solve: the closed-form guess of
    :func:`_initial_guess` from the flat paid-out lengths ``rho`` (N, m), or the caller's
    ``initial_guess`` broadcast to ``batch`` and checked (the error names it)."""
    if initial_guess is None:
        return _initial_guess(robot, rho)
    nq = len(robot.coordinates)
    guess = np.asarray(initial_guess, dtype=float)
    try:
        q = np.broadcast_to(guess, batch + (nq,))
    except ValueError:
        raise ShapeError(
            f"initial_guess: expected shape {batch + (nq,)} (coordinates "
            f"{', '.join(robot.coordinates)}) or one that broadcasts to it, "
            f"got {guess.shape}"
        ) from None
    return require_finite(q.reshape(-1, nq).copy(), "initial_guess")


def _initial_guess(robot: Robot, rho_target):
    q_home = coordinates_from_pose(
        robot,
        robot.home_position,
        robot.home_alpha,
        robot.home_rotation if robot.motion in ("spatial", "planar") else None,
    )
    Jh = coordinate_jacobian(robot, q_home)
    # One Gauss-Newton step from home: exact for pure translations to first order and
    # typically within a few mm of the solution across the CDSMG workspace.
    step = np.linalg.lstsq(
        Jh, (rho_target - robot.home_paid_out).reshape(-1, robot.n_cables).T, rcond=None
    )[0].T
    return q_home + step.reshape(rho_target.shape[:-1] + (len(robot.coordinates),))


_CONTINUATION_STEPS = 8
"""Steps of the continuation retry of :func:`forward_kinematics`."""


def _start_grid(robot: Robot):
    """Coarse grid of start poses for forward kinematics: (q, position, rotation, alpha).

    5 points per position axis over the workspace bounds (or +-1 m around home), 3 per
    rotation angle over +-0.3 rad; alpha at 0 (it is taken from the first guess).
    """
    b = robot.workspace_bounds
    if b is None:
        b = np.stack([robot.home_position - 1.0, robot.home_position + 1.0], axis=-1)
    axes = []
    for c in robot.coordinates:
        if c in "xyz":
            lo, hi = b["xyz".index(c)]
            axes.append(np.linspace(lo, hi, 5) if hi > lo else np.array([lo]))
        elif c == "alpha":
            axes.append(np.array([0.0]))
        else:
            axes.append(np.array([-0.3, 0.0, 0.3]))
    q = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))
    p, R, alpha = pose_from_coordinates(robot, q)
    return q, p, R, alpha


def _home_coordinates(robot: Robot) -> np.ndarray:
    return coordinates_from_pose(
        robot,
        robot.home_position,
        robot.home_alpha,
        robot.home_rotation if robot.motion in ("spatial", "planar") else None,
    )


def _levenberg_marquardt(robot: Robot, q, target, tolerance, max_iterations):
    """Batched LM on ``rho(q) = target``; q (n, n_q) is updated in place.

    Returns (q, residual vectors (n, m), iterations (n,), still-active mask (n,)).
    """
    n, nq = q.shape

    def evaluate(qs, tgt):
        p, rot, alpha = pose_from_coordinates(robot, qs)
        if robot.has_exit_pulleys:
            _, u, length, _, _ = _routed(robot, p, rot, floor=False)
        else:
            u, length, _ = _unit(branch_vectors(robot, p, rot))
        r = paid_out_lengths(robot, length, alpha) - tgt
        return r, u

    r, u = evaluate(q, target)
    cost = np.einsum("ni,ni->n", r, r)
    lam = np.full(n, 1e-3)
    iterations = np.zeros(n, dtype=int)
    active = np.ones(n, dtype=bool)
    eye = np.eye(nq)
    for _ in range(max_iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        qa = q[idx]
        pa, rota, _ = pose_from_coordinates(robot, qa)
        Jfull = jacobian(robot, pa, rota, unit_vectors=u[idx])
        Jq = coordinate_jacobian(robot, qa, full_jacobian=Jfull)
        JtJ = np.einsum("nmi,nmj->nij", Jq, Jq)
        g = np.einsum("nmi,nm->ni", Jq, r[idx])
        diag = np.einsum("nii->ni", JtJ)
        A = JtJ + lam[idx, None, None] * (diag[:, :, None] * eye + 1e-12 * eye)
        step = -np.linalg.solve(A, g[..., None])[..., 0]
        qn = qa + step
        rn, un = evaluate(qn, target[idx])
        cn = np.einsum("ni,ni->n", rn, rn)
        better = cn <= cost[idx]
        acc = idx[better]
        q[acc] = qn[better]
        r[acc] = rn[better]
        u[acc] = un[better]
        cost[acc] = cn[better]
        lam[acc] = np.maximum(lam[acc] / 3.0, 1e-9)
        rej = idx[~better]
        lam[rej] = lam[rej] * 4.0
        iterations[idx] += 1
        step2 = np.einsum("ni,ni->n", step, step)
        done = (step2 < tolerance) | (np.abs(r[idx]).max(axis=1) < 1e-13) | (lam[idx] > 1e8)
        active[idx[done]] = False
    return q, r, iterations, active


def _solve_paid_out(robot: Robot, q, target, tolerance, residual_tolerance, max_iterations):
    """Straight-cable poses with the paid-out lengths ``target`` (N, m), from the starts q
    (N, n_q): LM, then for the poses left with a residual a continuation from home and a
    coarse grid of starts. Returns (q, residual vectors (N, m), iterations, still-active)."""
    nq = q.shape[1]
    q, r, iterations, active = _levenberg_marquardt(robot, q, target, tolerance, max_iterations)
    residual = np.abs(r).max(axis=1)
    failed = np.flatnonzero(residual > residual_tolerance)
    if failed.size:
        # Far from home the one-step guess can lead LM to a local minimum: retry by
        # continuation, moving the target from the home lengths to the goal in steps and
        # warm-starting each step from the previous one.
        qh = np.broadcast_to(_home_coordinates(robot), (failed.size, nq)).copy()
        start = robot.home_paid_out
        total = np.zeros(failed.size, dtype=int)
        for s in np.linspace(0.0, 1.0, _CONTINUATION_STEPS + 1)[1:]:
            tgt = start + s * (target[failed] - start)
            qh, rh, it, act = _levenberg_marquardt(robot, qh, tgt, tolerance, max_iterations)
            total += it
        rh_max = np.abs(rh).max(axis=1)
        better = rh_max < residual[failed]
        idx = failed[better]
        q[idx], r[idx], active[idx] = qh[better], rh[better], act[better]
        iterations[failed] += total
        residual = np.abs(r).max(axis=1)
        failed = np.flatnonzero(residual > residual_tolerance)
    if failed.size:
        # Last resort: start from the pose of a coarse grid over the workspace whose
        # paid-out lengths are nearest the target (multi-start for far or near-singular
        # poses where both the linearised guess and the continuation stall).
        grid = _start_grid(robot)
        rho_grid = paid_out_lengths(robot, branch_lengths(robot, *grid[1:3]), grid[3])
        tgt = target[failed]
        d2 = ((tgt[:, None, :] - rho_grid[None, :, :]) ** 2).sum(axis=-1)
        qs = grid[0][np.argmin(d2, axis=1)].copy()
        if "alpha" in robot.coordinates:
            ia = robot.coordinates.index("alpha")
            qs[:, ia] = q[failed, ia]
        qs, rs, it, act = _levenberg_marquardt(robot, qs, tgt, tolerance, max_iterations)
        better = np.abs(rs).max(axis=1) < residual[failed]
        idx = failed[better]
        q[idx], r[idx], active[idx] = qs[better], rs[better], act[better]
        iterations[failed] += it
        residual = np.abs(r).max(axis=1)
    return q, r, iterations, active


def forward_kinematics(
    robot: Robot,
    motor_angles,
    *,
    initial_guess=None,
    tolerance: float = 1e-24,
    residual_tolerance: float = 1e-6,
    max_iterations: int = 50,
    cable_model: str | None = None,
) -> ForwardKinematicsResult:
    """Poses from motor angles, by batched Levenberg-Marquardt on the paid-out lengths.

    Solves ``rho(q) = rho_target`` in the least-squares sense, where ``rho_target`` follows
    from the motor angles through the transmission and the drums, and q are the robot's
    generalised coordinates (x, y, z, alpha for the CDSMG; x, y, z, roll, pitch, yaw for a
    spatial robot).

    Parameters
    ----------
    robot : Robot
    motor_angles : array_like, shape (..., k) (rad, from the home pose)
    initial_guess : array_like, shape (..., n_q), optional
        Warm start (e.g. the previous sample of a log); default: one linearised step from
        the home pose.
    tolerance : float
        Stop when the squared step norm falls below this (m^2 / rad^2).
    residual_tolerance : float
        Largest residual (m) that counts as success.
    max_iterations : int
    cable_model : {'straight', 'elastic', 'catenary'}, optional
        Default: the robot's (``statics.cable_model``, also over exit pulleys).
        ``elastic`` and ``catenary`` find
        the platform's static equilibrium with stretching or sagging cables
        (:func:`cablekit.sag_forward_kinematics`, from the motor angles counted from the
        home pose under that model; ``tolerance`` and ``residual_tolerance`` are the
        straight start's).

    Returns
    -------
    ForwardKinematicsResult
        A :class:`cablekit.SagForwardKinematicsResult` for ``elastic`` and ``catenary``.
    """
    # sag_forward imports this module at its top (a cycle).
    from .sag_forward import fk_cable_model, sag_forward_kinematics

    cm = fk_cable_model(robot, cable_model)
    if cm != "straight":
        robot.require("forward kinematics from motor angles", "drum_radius")
        return sag_forward_kinematics(
            robot,
            motor_angles=motor_angles,
            cable_model=cm,
            initial_guess=initial_guess,
            max_iterations=max_iterations,
        )
    robot.require("forward kinematics from motor angles", "drum_radius")
    th = np.asarray(motor_angles, dtype=float)
    if th.ndim == 0 or th.shape[-1] != robot.n_motors:
        raise ShapeError(
            f"motor_angles: expected shape (..., {robot.n_motors}) (motors "
            f"{', '.join(robot.motor_names)}), got {th.shape}"
        )
    if not np.all(np.isfinite(th)):
        raise InputError(f"{label('motor_angles')}: expected finite numbers, got NaN or inf")
    for name, value in (("tolerance", tolerance), ("residual_tolerance", residual_tolerance)):
        if not (np.isfinite(value) and value > 0):
            raise InputError(f"{name}: expected a finite number > 0, got {value!r}")
    if isinstance(max_iterations, bool) or not isinstance(max_iterations, int | np.integer):
        raise InputError(f"max_iterations: expected an integer >= 1, got {max_iterations!r}")
    if max_iterations < 1:
        raise InputError(f"max_iterations: expected an integer >= 1, got {max_iterations}")
    batch = th.shape[:-1]
    target = paid_out_from_motor_angles(robot, th).reshape(-1, robot.n_cables)
    nq = len(robot.coordinates)
    q = _start_coordinates(robot, target, initial_guess, batch)
    q, r, iterations, active = _solve_paid_out(
        robot, q, target, tolerance, residual_tolerance, max_iterations
    )
    residual = np.abs(r).max(axis=1)
    success = residual <= residual_tolerance
    status = np.where(
        success,
        Status.OK.label,
        np.where(active, Status.NOT_CONVERGED.label, Status.INCONSISTENT.label),
    )
    p, rot, alpha = pose_from_coordinates(robot, q)
    if rot is None:
        rot = np.broadcast_to(np.eye(3), q.shape[:-1] + (3, 3)).copy()
    rpy = rpy_from_rotation(rot)
    if robot.motion == "planar":
        # The angle about the normal in (-pi, pi]; the others are 0 (pitch beyond pi/2 in
        # the x-z plane is not rewritten as roll = yaw = pi).
        k = robot.plane_normal
        angle = planar_angle(rot, k)
        rpy = np.zeros_like(rpy)
        rpy[:, k] = angle
        q[:, robot.coordinates.index(ANGLE_ABOUT[k])] = angle
    elif robot.motion == "spatial":
        # Report the canonical angles (pitch in [-pi/2, pi/2], the others in (-pi, pi]):
        # LM may converge to the same orientation written with angles 2 pi apart.
        col = {c: i for i, c in enumerate(robot.coordinates)}
        for k, c in enumerate(("roll", "pitch", "yaw")):
            if c in col:
                q[:, col[c]] = rpy[:, k]

    def shape(a, tail=()):
        return a.reshape(batch + tail)

    return ForwardKinematicsResult(
        coordinates=shape(q, (nq,)),
        position=shape(p, (3,)),
        alpha=shape(alpha),
        rotation=shape(rot, (3, 3)),
        rpy=shape(rpy, (3,)),
        success=shape(success),
        status=shape(status),
        iterations=shape(iterations),
        residual=shape(residual),
    )
