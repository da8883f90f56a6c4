"""Motor <-> drum maps of a transmission, and motor torques.

A transmission is a linear map ``theta_drum = T @ theta_motor`` (T = ``drum_from_motor``,
shape (d, k)), the paper's J_DD*. cablekit composes T from named parts instead of asking
for the matrix:

- ``direct``: ``drum = ratio * motor`` (a shaft or a belt of the given ratio);
- ``shaft``: several drums on one motor shaft, ``drum_j = ratio * motor`` for each;
- ``differential``: the output drum sits on one sun of a differential whose carrier and
  other sun are driven by motors: ``omega_carrier = (omega_sun1 + omega_sun2) / 2``, hence
  ``drum = 2 * carrier - sun`` (paper Eqs. 4-6).

With CDSMG parts ``direct(B -> 1)``, ``differential(carrier A, sun B -> 2)``,
``direct(A -> 3)``, ``shaft(C -> 4, 5)``, ``shaft(D -> 6, 7)`` this gives the corrected
J_DD* of design erratum 1.
"""

from __future__ import annotations

import numpy as np

from .errors import ShapeError

__all__ = [
    "drum_matrix_from_parts",
    "left_inverse",
    "drum_angles_from_motor_angles",
    "motor_angles_from_drum_angles",
    "reachability_residual",
    "motor_torques_from_tensions",
    "torque_matrix",
    "refuse_motor_limits",
]


def drum_matrix_from_parts(parts, drum_names, motor_names) -> tuple[np.ndarray, list]:
    """Compose ``drum_from_motor`` from transmission parts.

    Parameters
    ----------
    parts : sequence of mappings
        Each with ``type`` in {'direct', 'shaft', 'differential'} and the fields of that
        type (``motor``, ``drum`` / ``drums``, ``ratio``; ``carrier``, ``sun``, ``output``).
    drum_names, motor_names : sequence of str

    Returns
    -------
    T : ndarray, shape (d, k)
    problems : list of (path, message)
        Empty when the parts define every drum exactly once.
    """
    d, k = len(drum_names), len(motor_names)
    T = np.zeros((d, k))
    di = {n: i for i, n in enumerate(drum_names)}
    mi = {n: i for i, n in enumerate(motor_names)}
    defined: dict[int, int] = {}
    problems: list[tuple[str, str]] = []

    def motor(path, name):
        if name not in mi:
            problems.append((path, f"unknown motor {name!r}; motors are {list(motor_names)}"))
            return None
        return mi[name]

    def drum(path, name, part_index):
        if name not in di:
            problems.append((path, f"unknown drum {name!r}; drums are {list(drum_names)}"))
            return None
        j = di[name]
        if j in defined:
            problems.append(
                (path, f"drum {name!r} is already driven by transmission[{defined[j]}]")
            )
            return None
        defined[j] = part_index
        return j

    for n, part in enumerate(parts):
        p = f"transmission[{n}]"
        kind = part["type"]
        ratio = float(part.get("ratio", 1.0))
        if ratio == 0.0 or not np.isfinite(ratio):
            problems.append((p + ".ratio", f"expected a finite non-zero number, got {ratio!r}"))
            continue
        if kind in ("direct", "shaft"):
            names = [part["drum"]] if kind == "direct" else list(part["drums"])
            m = motor(p + ".motor", part["motor"])
            for name in names:
                j = drum(p + (".drum" if kind == "direct" else ".drums"), name, n)
                if j is not None and m is not None:
                    T[j, m] = ratio
        elif kind == "differential":
            c = motor(p + ".carrier", part["carrier"])
            s = motor(p + ".sun", part["sun"])
            j = drum(p + ".output", part["output"], n)
            if c is not None and s is not None and j is not None:
                if c == s:
                    problems.append((p, "carrier and sun must be different motors"))
                T[j, c] += 2.0 * ratio
                T[j, s] -= ratio
        else:  # pragma: no cover - the schema restricts the type
            problems.append((p + ".type", f"unknown part type {kind!r}"))
    missing = [drum_names[j] for j in range(d) if j not in defined]
    if missing:
        problems.append(("transmission", f"drums not driven by any part: {missing}"))
    if not problems:
        problems.extend(_rank_problems(T, motor_names))
    return T, problems


def _rank_problems(T: np.ndarray, motor_names) -> list:
    """Every motor must move the drums in its own way (T of full column rank)."""
    k = T.shape[1]
    idle = [motor_names[j] for j in range(k) if not np.any(T[:, j])]
    if idle:
        return [("transmission", f"motor(s) {idle} drive no drum")]
    # Scale each motor's column first: a gear ratio (1e-6 or 1e6) does not change the rank.
    Ts = T / np.abs(T).max(axis=0)
    rank = np.linalg.matrix_rank(Ts)
    if rank == k:
        return []
    x = np.linalg.svd(Ts)[2][-1] / np.abs(T).max(axis=0)  # T x = 0: moves no drum
    x = x / x[np.argmax(np.abs(x))]
    terms = [f"{c:+.3g} {motor_names[j]}" for j, c in enumerate(x) if abs(c) > 1e-9]
    return [
        (
            "transmission",
            f"the drum-from-motor matrix has rank {rank} < {k} motors: the motor combination "
            f"{' '.join(terms)} moves no drum",
        )
    ]


def left_inverse(T) -> np.ndarray:
    """A left inverse L of ``T`` (``L @ T = I``) that reads each motor from one drum.

    For each motor, a drum whose row of ``T`` involves only that motor is used (the motor
    drives it directly: ``theta_motor = theta_drum / ratio``). Motors without such a drum are
    read through the pseudo-inverse. This is how a real set-up reads motor angles, and it
    keeps reachability residuals on the coupled drums.

    Parameters
    ----------
    T : array_like, shape (d, k)

    Returns
    -------
    ndarray, shape (k, d)
    """
    T = np.asarray(T, dtype=float)
    d, k = T.shape
    L = np.linalg.pinv(T)
    for m in range(k):
        for j in range(d):
            row = T[j]
            if row[m] != 0.0 and np.count_nonzero(row) == 1:
                L[m] = 0.0
                L[m, j] = 1.0 / row[m]
                break
    return L


def drum_angles_from_motor_angles(robot, motor_angles) -> np.ndarray:
    """theta_drum = T theta_motor.

    Parameters
    ----------
    robot : Robot
    motor_angles : array_like, shape (..., k) (rad)

    Returns
    -------
    ndarray, shape (..., d) (rad)
    """
    a = np.asarray(motor_angles, dtype=float)
    if a.ndim == 0 or a.shape[-1] != robot.n_motors:
        raise ShapeError(f"motor_angles: expected shape (..., {robot.n_motors}), got {a.shape}")
    return a @ robot.drum_from_motor.T


def motor_angles_from_drum_angles(robot, drum_angles) -> np.ndarray:
    """theta_motor read from the drums (see :func:`left_inverse`).

    Parameters
    ----------
    robot : Robot
    drum_angles : array_like, shape (..., d) (rad)

    Returns
    -------
    ndarray, shape (..., k) (rad)
    """
    a = np.asarray(drum_angles, dtype=float)
    if a.ndim == 0 or a.shape[-1] != robot.n_drums:
        raise ShapeError(f"drum_angles: expected shape (..., {robot.n_drums}), got {a.shape}")
    return a @ robot.motor_from_drum.T


def reachability_residual(robot, drum_angles) -> np.ndarray:
    """How far drum angles are from what the transmission can produce.

    Returns ``theta_drum - T (L theta_drum)`` times the drum radius: the cable length (m)
    by which each drum would have to slip. For the CDSMG the non-zero entries are exactly
    the design conditions theta_2 = 2 theta_A - theta_B, theta_5 = theta_C, theta_7 = theta_D.

    Parameters
    ----------
    robot : Robot
    drum_angles : array_like, shape (..., d) (rad)

    Returns
    -------
    ndarray, shape (..., d) (m)
    """
    robot.require("the reachability residual from drum angles", "drum_radius")
    a = np.asarray(drum_angles, dtype=float)
    back = motor_angles_from_drum_angles(robot, a) @ robot.drum_from_motor.T
    return (a - back) * robot.drum_radius


def motor_torques_from_tensions(robot, tensions) -> np.ndarray:
    """Motor torques of an ideal, lossless transmission: ``Gamma = T^T (r_w * tau_drum)``.

    For the CDSMG, Gamma_A = r_w (2 tau_2 + tau_3), Gamma_B = r_w (tau_1 - tau_2),
    Gamma_C = r_w (tau_4 + tau_5), Gamma_D = r_w (tau_6 + tau_7) (design section 5).
    The sign is that of the torque the cable applies to the motor, positive in the
    paying-out direction.

    Parameters
    ----------
    robot : Robot
    tensions : array_like, shape (..., m) (N), in branch order

    Returns
    -------
    ndarray, shape (..., k) (N m)
    """
    robot.require("motor torques", "drum_radius")
    t = np.asarray(tensions, dtype=float)
    if t.ndim == 0 or t.shape[-1] != robot.n_cables:
        raise ShapeError(f"tensions: expected shape (..., {robot.n_cables}), got {t.shape}")
    drum_t = t[..., robot.branch_of_drum] * robot.drum_radius
    return drum_t @ robot.drum_from_motor


def torque_matrix(robot) -> np.ndarray:
    """G (k, m) with the motor torques ``Gamma = G tau`` of the ideal transmission (N m / N).

    The matrix form of :func:`motor_torques_from_tensions`, for the compiled kernels:
    ``G[:, branch_of_drum[d]] += r_w,d * drum_from_motor[d]``. Zeros for a robot file
    without a drum radius: its motor torques are not computed (the results say None), and
    a motor torque limit cannot be checked (:func:`refuse_motor_limits`).

    Parameters
    ----------
    robot : Robot
        Its drums (radii, the branch of each drum) and ``drum_from_motor``.

    Returns
    -------
    ndarray, shape (k, m)
        N m / N.
    """
    G = np.zeros((robot.n_motors, robot.n_cables))
    if not robot.has_drum_radius:
        return G
    for d in range(robot.n_drums):
        G[:, robot.branch_of_drum[d]] += robot.drum_radius[d] * robot.drum_from_motor[d]
    return G


def refuse_motor_limits(robot, analysis: str, *, speed: bool = False) -> None:
    """Refuse checking a robot's motor torque (and, with ``speed``, speed) limits without
    a drum radius: the motor torques and speeds follow from the tensions and cable speeds
    through it.

    Parameters
    ----------
    robot : Robot
    analysis : str
        Named in the error (``statics``, ``the wrench-feasible workspace``, ...).
    speed : bool
        Also the motor speed limits (an analysis with cable speeds).

    Raises
    ------
    InputError
        Through :meth:`cablekit.model.robot.Robot.require`, naming the field.
    """
    limited = np.isfinite(robot.motor_torque_limit).any()
    if speed:
        limited = limited or np.isfinite(robot.motor_speed_limit).any()
    if limited:
        robot.require(f"{analysis} (the motor limits)", "drum_radius")
