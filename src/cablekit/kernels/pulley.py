"""Swivel (guide) pulleys at the exit points: the routed branch, vectorised over poses.

The model (docs/cable-models.md): the cable arrives at the exit point ``A`` along the swivel
axis ``u`` (the way it travels from its winch into the wheel). ``A`` is where it meets the
wheel. The wheel turns about ``u`` so that its plane holds the anchor ``B``; with
``d = B - A``, the plane is spanned by ``u`` and the swivel direction
``e = (d - (d.u) u) / |d - (d.u) u|``, and the wheel's centre is ``C = A + r e``. The cable
wraps over the wheel from ``A`` by the wrap angle ``beta`` and leaves at the tangent point
``T`` along the free segment ``T -> B``.

In the wheel's plane, with coordinates along ``e`` and ``u`` about ``C``, the anchor is
``b = (|d_perp| - r, d.u)`` at distance ``D = |b|``, and

- free length ``L_f = sqrt(D^2 - r^2)``,
- ``T - C = (r / D^2) (r b + L_f b_perp)`` with ``b_perp = (-b_y, b_x)``,
- wrap ``beta = pi - atan2(b_y, b_x) - atan2(L_f, r)`` in ``[0, 2 pi)``,
- free direction ``t = (T_y, -T_x) / r`` (the wheel's tangent at ``T``),
- branch length ``l = r beta + L_f``.

By the envelope property (the length is stationary in the swivel angle, by the mirror
symmetry about the wheel's plane, and in the tangent point), ``dl/dB = t``: the exact
Jacobian and the wrench matrix use ``t`` where a straight branch uses its unit vector.

Degenerate poses are flagged per branch, never NaN: the anchor on the swivel axis (no
plane: the reference direction is used) and the anchor inside or on the wheel
(``D <= r``: the free segment has no direction, ``t = 0``) are ``degenerate``; a wrap beyond
the pulley's ``max_wrap`` is ``unreachable`` (the values are still those of the model).
A branch of radius 0 is straight: length ``|d|``, ``t = d / |d|``, wrap 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .status import Status
from .tolerances import length_floor

__all__ = ["PulleyGeometry", "reference_directions", "exit_pulley_geometry"]


@dataclass(frozen=True)
class PulleyGeometry:
    """The routed branches of poses (shapes: batch ``...``, m branches).

    Attributes
    ----------
    lengths : ndarray (..., m)
        Branch length ``r beta + L_f`` (m).
    wrap : ndarray (..., m)
        Wrap angle beta (rad), 0 for a branch without a pulley.
    swivel : ndarray (..., m)
        Swivel angle (rad) of the wheel's plane about the axis, from the reference direction
        (:func:`reference_directions`), in (-pi, pi].
    swivel_direction : ndarray (..., m, 3)
        Unit e, from the exit point towards the wheel's centre.
    centers : ndarray (..., m, 3)
        Wheel centres C in F0 (m).
    tangent_points : ndarray (..., m, 3)
        T in F0 (m); the exit point for a branch without a pulley.
    free_lengths : ndarray (..., m)
        ``L_f = |B - T|`` (m).
    free_unit : ndarray (..., m, 3)
        Unit direction of the free segment from T to B (zero where degenerate): the
        gradient of the length w.r.t. the anchor point.
    status : ndarray (..., m) of int8
        :class:`~cablekit.kernels.status.Status`: ``ok``, ``degenerate``, ``unreachable``
        (wrap beyond the range), ``non-finite``.
    """

    lengths: np.ndarray
    wrap: np.ndarray
    swivel: np.ndarray
    swivel_direction: np.ndarray
    centers: np.ndarray
    tangent_points: np.ndarray
    free_lengths: np.ndarray
    free_unit: np.ndarray
    status: np.ndarray


def reference_directions(axis) -> np.ndarray:
    """The zero of the swivel angle of each axis: the unit projection, perpendicular to the
    axis, of the coordinate axis least aligned with it (the first of equals).

    Parameters
    ----------
    axis : array_like, shape (m, 3)
        Unit swivel axes.

    Returns
    -------
    ndarray, shape (m, 3)
    """
    u = np.asarray(axis, dtype=float)
    k = np.argmin(np.abs(u), axis=-1)
    ek = np.zeros_like(u)
    np.put_along_axis(ek, k[..., None], 1.0, axis=-1)
    n = ek - np.sum(ek * u, axis=-1, keepdims=True) * u
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def exit_pulley_geometry(
    anchor_points, exit_points, axis, radius, max_wrap=None, floor=None
) -> PulleyGeometry:
    """The routed branch from each exit pulley to its anchor point.

    Parameters
    ----------
    anchor_points : array_like, shape (..., m, 3)
        ``B_i = p + R b_i`` in F0 (m).
    exit_points : array_like, shape (m, 3)
        A_i in F0 (m).
    axis : array_like, shape (m, 3)
        Unit swivel axes in F0.
    radius : array_like, shape (m,)
        Wheel radii (m); 0 for a straight branch.
    max_wrap : array_like, shape (m,), optional
        Largest wrap angle of each pulley (rad); default pi.
    floor : array_like, shape (...), optional
        Degenerate length per pose (m) (:func:`cablekit.kernels.reference.coordinate_floor`);
        default :data:`~cablekit.kernels.tolerances.MIN_LENGTH`.

    Returns
    -------
    PulleyGeometry
    """
    B = np.asarray(anchor_points, dtype=float)
    A = np.asarray(exit_points, dtype=float)
    u = np.asarray(axis, dtype=float)
    r = np.asarray(radius, dtype=float)
    wmax = np.full(r.shape, np.pi) if max_wrap is None else np.asarray(max_wrap, dtype=float)
    fl = length_floor(0.0) if floor is None else np.asarray(floor, dtype=float)[..., None]
    pulley = r > 0
    with np.errstate(all="ignore"):
        d = B - A
        along = np.einsum("...i,...i->...", d, u)
        perp = d - along[..., None] * u
        h = np.sqrt(np.einsum("...i,...i->...", perp, perp))
        on_axis = pulley & (h < fl)
        e = np.where(
            on_axis[..., None],
            reference_directions(u),
            perp / np.where(h < fl, np.inf, h)[..., None],
        )
        e = np.where(on_axis[..., None] | (h >= fl)[..., None], e, 0.0)
        # In the wheel's plane about C: b = (h - r, d.u).
        bx, by = h - r, along
        D = np.hypot(bx, by)
        inside = pulley & ~(D - r > fl)
        lf = np.sqrt(np.maximum((D - r) * (D + r), 0.0))
        lf = np.where(inside, 0.0, lf)
        D2 = np.where(D > 0, D * D, 1.0)
        tx = r * (r * bx - lf * by) / D2
        ty = r * (r * by + lf * bx) / D2
        wrap = np.pi - np.arctan2(by, bx) - np.arctan2(lf, r)
        wrap = np.where(pulley, np.clip(wrap, 0.0, 2 * np.pi), 0.0)
        C = A + r[:, None] * e
        T = C + tx[..., None] * e + ty[..., None] * u
        # The wheel's tangent at T (unit by construction); a straight branch's own direction.
        rs = np.where(pulley, r, 1.0)
        t_pulley = (ty / rs)[..., None] * e - (tx / rs)[..., None] * u
        straight_short = ~pulley & (D < fl)
        t_straight = d / np.where(straight_short, np.inf, D)[..., None]
        t = np.where(pulley[..., None], t_pulley, t_straight)
        t = np.where(inside[..., None], 0.0, t)
        lengths = np.where(pulley, r * wrap + lf, D)
        ref = reference_directions(u)
        swivel = np.arctan2(
            np.einsum("...i,...i->...", e, np.cross(u, ref)),
            np.einsum("...i,...i->...", e, ref),
        )
        swivel = np.where(pulley, swivel, 0.0)
    status = np.zeros(lengths.shape, dtype=np.int8)
    status[pulley & (wrap > wmax)] = Status.UNREACHABLE
    status[on_axis | inside | straight_short] = Status.DEGENERATE
    finite = np.isfinite(lengths) & np.isfinite(T).all(axis=-1)
    status[~finite] = Status.NON_FINITE
    return PulleyGeometry(
        lengths=lengths,
        wrap=wrap,
        swivel=swivel,
        swivel_direction=e,
        centers=C,
        tangent_points=np.where(pulley[..., None], T, A),
        free_lengths=np.where(pulley, lf, D),
        free_unit=t,
        status=status,
    )
