"""Sagging cables in the 3-D view: each cable drawn as its elastic catenary.

For a robot whose cable model is ``catenary`` (docs/cable-models.md), each frame's cables
hang in their vertical planes at the pose's static equilibrium (:func:`cablekit.cable_statics`)
or, for a recorded run's tensions, under those anchor tensions
(:func:`cablekit.sag_inverse_kinematics`); the curve is
:func:`cablekit.kernels.catenary.catenary_shape`, coloured by the tension along it, with the
cable's sag (:func:`cablekit.kernels.catenary.catenary_sag`) in its hover text. Over exit
pulleys the free catenary starts at the tangent point of the wheel, which swivels into the
catenary's plane (:func:`cablekit.kernels.catenary_pulley.solve_routed_catenary`), after the
wrap from the exit point.
"""

from __future__ import annotations

import numpy as np

from ..kernels.catenary import catenary_sag, catenary_shape
from ..kernels.catenary_pulley import solve_routed_catenary
from ..model.robot import Robot
from ..sag import cable_geometry, cable_statics, sag_inverse_kinematics
from .geometry import WRAP_POINTS, _polyline

__all__ = ["CATENARY_POINTS", "catenary_cables"]

CATENARY_POINTS = 41
"""Vertices of each cable's curve in the view (evenly spaced along the unstretched cable)."""


def catenary_cables(robot: Robot, p, R, gamma=0.0, tensions=None):
    """The cables of frames as catenary curves.

    Parameters
    ----------
    robot : Robot
        With stiffness and linear density (its ``catenary`` model is checked by the caller).
    p : ndarray, shape (T, 3)
        Platform positions (m).
    R : ndarray, shape (T, 3, 3)
        Platform rotations.
    gamma : float or ndarray (T,)
        Pulley moment of the statics (N m).
    tensions : ndarray, shape (T, m), optional
        Anchor tensions of a recorded run (N); the equilibrium's otherwise.

    Returns
    -------
    points : ndarray, shape (T, m k, 3)
        The curves from A_i to B_i, one NaN row after each (m): ``k = CATENARY_POINTS + 1``
        points per cable, over exit pulleys ``WRAP_POINTS`` more, the wrap from A_i to the
        tangent point where the free catenary starts.
    values : ndarray, shape (T, m k)
        The tension at each vertex (N).
    hover : ndarray of str, shape (T, m k)
        ``cable <name>: <tension> N, sag <sag> mm`` per vertex.
    tau : ndarray, shape (T, m)
        Anchor tensions (N).
    status : ndarray of str, shape (T,)
        The statics' status, or ``given``.
    sag : ndarray, shape (T, m)
        Each cable's sag below its chord (m), over exit pulleys the free catenary's.
    rims : ndarray, shape (T, n, 3) or None
        The exit pulleys' rims in the catenaries' planes, a polyline (m); None without.
    """

    T, m = p.shape[0], robot.n_cables
    if tensions is None:
        res = cable_statics(robot, p, rotation=R, gamma=gamma, cable_model="catenary")
        status = np.asarray(res.status).astype(str)
    else:
        res = sag_inverse_kinematics(
            robot, p, rotation=R, tensions=np.maximum(tensions, 1e-9), cable_model="catenary"
        )
        status = np.full(T, "given")
    H, V, L0 = res.horizontal_forces, res.vertical_forces, res.unstretched_lengths
    w = np.broadcast_to(robot.linear_density * float(np.linalg.norm(robot.gravity)), (T, m))
    EA = np.broadcast_to(robot.stiffness, (T, m))
    _, _, h, up = cable_geometry(robot, p, R)
    B = p[:, None, :] + np.einsum("tij,mj->tmi", R, robot.anchors)
    A = np.broadcast_to(robot.exit_points, B.shape)
    wrap = rims = None
    if robot.has_exit_pulleys:
        # Over exit pulleys: the free catenary from each tangent point, the wrap before it.
        A, h, H, V, L0, wrap, rims = _routed(robot, B, np.asarray(res.tensions), w, EA, up)
    s, x, z = catenary_shape(H, V, L0, w, EA, n=CATENARY_POINTS)
    pts = A[:, :, None, :] + x[..., None] * h[:, :, None, :] + z[..., None] * up
    # Without a catenary (a failed pose: zero forces) the chord, so the view stays whole.
    chord = np.linspace(0.0, 1.0, CATENARY_POINTS)[:, None]
    straight = A[:, :, None, :] + chord * (B - A)[:, :, None, :]
    failed = ~((L0 > 0) & (H > 0))[..., None, None]
    pts = np.where(failed, straight, pts)
    local = np.hypot(H[..., None], V[..., None] - w[..., None] * (L0[..., None] - s))
    local = np.where(failed[..., 0], np.asarray(res.tensions)[..., None], local)
    sag, _ = catenary_sag(H, V, L0, w, EA)
    sag = np.where(failed[..., 0, 0], 0.0, sag)
    if wrap is not None:
        # The wrap's points first, at the tension where the cable leaves the wheel.
        pts = np.concatenate([wrap, pts], axis=2)
        local = np.concatenate([np.repeat(local[..., :1], wrap.shape[2], axis=2), local], axis=2)
    pad = np.full((T, m, 1, 3), np.nan)
    points = np.concatenate([pts, pad], axis=2).reshape(T, -1, 3)
    values = np.concatenate([local, local[..., -1:]], axis=2).reshape(T, -1)
    names = np.asarray(robot.cable_names)
    text = np.char.add(
        np.char.add(np.char.add("cable ", names[None, :, None]), ": "),
        np.char.mod("%.1f N", np.concatenate([local, local[..., -1:]], axis=2)),
    )
    text = np.char.add(text, np.char.mod(", sag %.1f mm", 1e3 * sag)[..., None])
    hover = text.reshape(T, -1)
    return points, values, hover, np.asarray(res.tensions), status, sag, rims


def _routed(robot: Robot, B, tau, w, EA, up):
    """The free catenaries over exit pulleys (cablekit.kernels.catenary_pulley): their start
    T_i, horizontal direction and end forces, the wraps (T, m, WRAP_POINTS, 3) from the exit
    points to T_i and the wheels' rims as a polyline, in the catenaries' planes."""

    r, u = robot.exit_pulley_radius, robot.exit_pulley_axis
    rc = solve_routed_catenary(
        B, robot.exit_points, u, r, up, np.maximum(tau, 1e-9), np.array(w), np.array(EA)
    )
    e = rc.swivel_direction
    C = robot.exit_points + r[:, None] * e

    def on_wheel(phi):
        # C + r (-cos phi e + sin phi u): phi = 0 at the exit point, phi = beta at T.
        c, sn = np.cos(phi)[..., None], np.sin(phi)[..., None]
        return C[..., None, :] + r[:, None, None] * (-c * e[..., None, :] + sn * u[:, None, :])

    frac = np.linspace(0.0, 1.0, WRAP_POINTS + 1)[:-1]  # T itself starts the catenary
    wraps = on_wheel(rc.wrap[..., None] * frac)
    full = np.linspace(0.0, 2 * np.pi, 4 * WRAP_POINTS + 1)
    rims = _polyline(on_wheel(np.broadcast_to(full, rc.wrap.shape + full.shape))[:, r > 0])
    f = rc.free
    return rc.tangent_points, rc.horizontal, f.H, f.V, f.L0, wraps, rims
