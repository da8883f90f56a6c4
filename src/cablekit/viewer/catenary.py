"""Sagging cables in the 3-D view: each cable drawn as its elastic catenary.

For a robot whose cable model is ``catenary`` (docs/cable-models.md), each frame's cables
hang in their vertical planes at the pose's static equilibrium (:func:`cablekit.cable_statics`)
or, for a recorded run's tensions, under those anchor tensions
(:func:`cablekit.sag_inverse_kinematics`); the curve is
:func:`cablekit.kernels.catenary.catenary_shape`, coloured by the tension along it, with the
cable's sag (:func:`cablekit.kernels.catenary.catenary_sag`) in its hover text.
"""

from __future__ import annotations

import numpy as np

from ..kernels.catenary import catenary_sag, catenary_shape
from ..model.robot import Robot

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
    points : ndarray, shape (T, m (CATENARY_POINTS + 1), 3)
        The curves from A_i to B_i, one NaN row after each (m).
    values : ndarray, shape (T, m (CATENARY_POINTS + 1))
        The tension at each vertex (N).
    hover : ndarray of str, shape (T, m (CATENARY_POINTS + 1))
        ``cable <name>: <tension> N, sag <sag> mm`` per vertex.
    tau : ndarray, shape (T, m)
        Anchor tensions (N).
    status : ndarray of str, shape (T,)
        The statics' status, or ``given``.
    sag : ndarray, shape (T, m)
        Each cable's sag below its chord (m).
    """
    from ..sag import cable_geometry, cable_statics, sag_inverse_kinematics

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
    s, x, z = catenary_shape(H, V, L0, w, EA, n=CATENARY_POINTS)
    _, _, h, up = cable_geometry(robot, p, R)
    A = robot.exit_points
    pts = A[None, :, None, :] + x[..., None] * h[:, :, None, :] + z[..., None] * up
    # Without a catenary (a failed pose: zero forces) the chord, so the view stays whole.
    chord = np.linspace(0.0, 1.0, CATENARY_POINTS)[:, None]
    B = p[:, None, :] + np.einsum("tij,mj->tmi", R, robot.anchors)
    straight = A[None, :, None, :] + chord * (B - A)[:, :, None, :]
    failed = ~((L0 > 0) & (H > 0))[..., None, None]
    pts = np.where(failed, straight, pts)
    local = np.hypot(H[..., None], V[..., None] - w[..., None] * (L0[..., None] - s))
    local = np.where(failed[..., 0], np.asarray(res.tensions)[..., None], local)
    sag, _ = catenary_sag(H, V, L0, w, EA)
    sag = np.where(failed[..., 0, 0], 0.0, sag)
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
    return points, values, hover, np.asarray(res.tensions), status, sag
