"""Compiled twin of :mod:`cablekit.kernels.pulley`: branches routed over exit pulleys.

:func:`pulley_branch` is the model of :func:`cablekit.kernels.pulley.exit_pulley_geometry`
for one branch, in scalars, with the same statuses and the same operation order;
:func:`routed_branches_kernel` applies it to every branch of a batch of poses, and
:func:`routed_branches` runs that kernel over threads. The other compiled kernels do not call
the pulley model themselves: the routed lengths (inverse kinematics, trajectories) and free
directions (workspace, tensions) computed here are passed to them as arrays, so that a robot
without exit pulleys compiles and runs exactly the straight-branch code.

Per branch status (:class:`~cablekit.kernels.status.Status`): ``ok``; ``unreachable`` (a wrap
beyond ``max_wrap``: the values are still the model's); ``degenerate`` (the anchor on the
swivel axis or inside the wheel, or a straight branch shorter than the floor: the free
direction is zero); ``non-finite`` (an overflowed length or tangent point).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .batch import run_threads
from .geometry import jacobian_row, length_floor, rotated_anchor, wrench_column
from .lanes import FASTMATH, LANES
from .pulley import reference_directions
from .status import Status

__all__ = [
    "pulley_branch",
    "routed_branches_kernel",
    "routed_branches",
    "routed_units_kernel",
    "routed_units",
    "pose_flags",
    "routed_wrench_batch",
]

OK = int(Status.OK)
UNREACHABLE = int(Status.UNREACHABLE)
DEGENERATE = int(Status.DEGENERATE)
NON_FINITE = int(Status.NON_FINITE)
SINGULAR = int(Status.SINGULAR)
SOLVE = -1  # cablekit.kernels.batch.SOLVE (not imported: that module imports the solvers)
TWO_PI = 2.0 * np.pi


@njit(cache=True, inline="always")
def pulley_branch(bx, by, bz, ax, ay, az, ux, uy, uz, nx, ny, nz, r, wmax, floor, lengths=True):
    """One branch from exit ``a`` (swivel axis ``u``, reference direction ``n``, radius
    ``r``, largest wrap ``wmax``) to the anchor point ``b``, all in F0.

    Returns ``(length, wrap, Tx, Ty, Tz, tx, ty, tz, status)``: the routed length
    ``r beta + L_f``, the wrap angle, the tangent point (the exit point when ``r == 0``), the
    unit free direction from T to B (zero where degenerate) and the branch's status. With
    ``lengths`` False (a constant of the caller: the workspace needs directions and
    statuses only) the arc tangent is skipped where the wrap is at most pi and the range
    at least pi; the wrap and the length returned are then not the branch's.
    """
    dx = bx - ax
    dy = by - ay
    dz = bz - az
    if not r > 0.0:
        # Straight branch.
        ln = np.sqrt(dx * dx + dy * dy + dz * dz)
        st = OK
        if ln < floor:
            st = DEGENERATE
            tx, ty, tz = 0.0, 0.0, 0.0
        else:
            tx, ty, tz = dx / ln, dy / ln, dz / ln
        if not abs(ln) < np.inf:
            st = NON_FINITE
        return ln, 0.0, ax, ay, az, tx, ty, tz, st
    along = dx * ux + dy * uy + dz * uz
    px = dx - along * ux
    py = dy - along * uy
    pz = dz - along * uz
    h = np.sqrt(px * px + py * py + pz * pz)
    degenerate = False
    if h < floor:
        # On the swivel axis: no wheel plane; the reference direction stands in.
        degenerate = True
        ex, ey, ez = nx, ny, nz
    else:
        ih = 1.0 / h
        ex, ey, ez = px * ih, py * ih, pz * ih
    # In the wheel's plane about C: b = (h - r, d.u).
    qx = h - r
    qy = along
    D = np.hypot(qx, qy)
    inside = not (D - r > floor)
    if inside:
        degenerate = True
        lf = 0.0
    else:
        lf = np.sqrt(max((D - r) * (D + r), 0.0))
    D2 = D * D
    if not D2 > 0.0:
        D2 = 1.0
    k = r / D2
    cx = k * (r * qx - lf * qy)
    cy = k * (r * qy + lf * qx)
    # beta = pi - atan2(qy, qx) - atan2(lf, r), with one arc tangent: the two angles add
    # as the product (qx + i qy)(r + i lf), which is (cx + i cy) times D^2 / r. Their sum
    # lies in (-pi, 3 pi / 2]; atan2 gives it less 2 pi above pi, which needs the first
    # angle above pi / 2 (qx < 0 < qy): there beta < 0, clipped to 0 as in the NumPy model.
    if not lengths and cy >= 0.0 and wmax >= np.pi:
        # beta = pi - atan2(cy, cx) is at most pi (cy >= 0): within the range.
        wrap = 0.0
    else:
        phi = np.arctan2(cy, cx)
        if qx < 0.0 and qy > 0.0 and phi < 0.0:
            wrap = 0.0
        else:
            wrap = min(max(np.pi - phi, 0.0), TWO_PI)
    Tx = ax + (r + cx) * ex + cy * ux
    Ty = ay + (r + cx) * ey + cy * uy
    Tz = az + (r + cx) * ez + cy * uz
    if inside:
        tx, ty, tz = 0.0, 0.0, 0.0
    else:
        # The wheel's tangent at T (unit by construction).
        ir = 1.0 / r
        tx = (cy * ex - cx * ux) * ir
        ty = (cy * ey - cx * uy) * ir
        tz = (cy * ez - cx * uz) * ir
    ln = r * wrap + lf
    st = OK
    if wrap > wmax:
        st = UNREACHABLE
    if degenerate:
        st = DEGENERATE
    if not (abs(ln) < np.inf and abs(Tx) < np.inf and abs(Ty) < np.inf and abs(Tz) < np.inf):
        st = NON_FINITE
    return ln, wrap, Tx, Ty, Tz, tx, ty, tz, st


@njit(cache=True, nogil=True)
def routed_branches_kernel(
    p,
    R,
    use_rotation,
    anchors,
    exits,
    axis,
    reference,
    radius,
    max_wrap,
    extent,
    length,
    wrap,
    tangent,
    unit,
    status,
):
    """The routed branches of poses ``p`` (N, 3) [rotations R (N, 3, 3)].

    Robot arrays: anchors b_i, exits a_i, unit swivel axes and their reference directions
    (:func:`cablekit.kernels.pulley.reference_directions`) (m, 3); radius, max_wrap (m,);
    extent the coordinate extent (:func:`cablekit.kernels.reference.coordinate_extent`).
    Outputs (preallocated): length, wrap (N, m); tangent points and unit free directions
    (N, m, 3); status (N, m) int8. Sequential and ``nogil`` (callers spread slices over
    threads).
    """
    n = p.shape[0]
    m = anchors.shape[0]
    for s in range(n):
        floor = length_floor(p[s, 0], p[s, 1], p[s, 2], extent)
        for i in range(m):
            rx, ry, rz = rotated_anchor(R, use_rotation, anchors, s, i)
            ln, w, Tx, Ty, Tz, tx, ty, tz, st = pulley_branch(
                p[s, 0] + rx,
                p[s, 1] + ry,
                p[s, 2] + rz,
                exits[i, 0],
                exits[i, 1],
                exits[i, 2],
                axis[i, 0],
                axis[i, 1],
                axis[i, 2],
                reference[i, 0],
                reference[i, 1],
                reference[i, 2],
                radius[i],
                max_wrap[i],
                floor,
            )
            length[s, i] = ln
            wrap[s, i] = w
            tangent[s, i, 0] = Tx
            tangent[s, i, 1] = Ty
            tangent[s, i, 2] = Tz
            unit[s, i, 0] = tx
            unit[s, i, 1] = ty
            unit[s, i, 2] = tz
            status[s, i] = st


@njit(cache=True, nogil=True, fastmath=FASTMATH, error_model="numpy")
def routed_units_kernel(
    p, anchors, exits, axis, reference, radius, max_wrap, extent, unit, flag, wrap_out
):
    """The free directions ``unit`` (N, m, 3) of positions ``p`` (N, 3) (anchors already
    rotated), the pose flags ``flag`` (N,) int8 of :func:`pose_flags` and whether a wrap is
    beyond its range, ``wrap_out`` (N,) bool: what the workspace kernels need.

    The model of :func:`pulley_branch`, over blocks of :data:`~cablekit.kernels.lanes.LANES`
    positions with the position innermost and selects instead of branches (so that the
    arithmetic is vectorised, as in the workspace kernels); the wrap's arc tangent runs in a
    second, scalar pass over the lanes whose wrap may exceed the range (``beta > pi``, or a
    range below pi).
    """
    n = p.shape[0]
    m = anchors.shape[0]
    fl = np.empty(LANES)
    tx = np.empty(LANES)
    ty = np.empty(LANES)
    tz = np.empty(LANES)
    cxs = np.empty(LANES)
    cys = np.empty(LANES)
    qxs = np.empty(LANES)
    qys = np.empty(LANES)
    need = np.empty(LANES, dtype=np.bool_)
    any_nf = np.empty(LANES, dtype=np.bool_)
    any_deg = np.empty(LANES, dtype=np.bool_)
    out = np.empty(LANES, dtype=np.bool_)
    pw = np.empty((3, LANES))
    for i0 in range(0, n, LANES):
        for b in range(LANES):
            s = min(i0 + b, n - 1)
            pw[0, b] = p[s, 0]
            pw[1, b] = p[s, 1]
            pw[2, b] = p[s, 2]
            fl[b] = length_floor(p[s, 0], p[s, 1], p[s, 2], extent)
            any_nf[b] = False
            any_deg[b] = False
            out[b] = False
        for i in range(m):
            ax, ay, az = exits[i, 0], exits[i, 1], exits[i, 2]
            bx, by, bz = anchors[i, 0], anchors[i, 1], anchors[i, 2]
            r = radius[i]
            wm = max_wrap[i]
            if not r > 0.0:
                for b in range(LANES):
                    dx = pw[0, b] + bx - ax
                    dy = pw[1, b] + by - ay
                    dz = pw[2, b] + bz - az
                    ln = np.sqrt(dx * dx + dy * dy + dz * dz)
                    deg = ln < fl[b]
                    il = 0.0 if deg else 1.0 / ln
                    tx[b] = dx * il
                    ty[b] = dy * il
                    tz[b] = dz * il
                    any_deg[b] = any_deg[b] or deg
                    any_nf[b] = any_nf[b] or not abs(ln) < np.inf
                    need[b] = False
            else:
                ux, uy, uz = axis[i, 0], axis[i, 1], axis[i, 2]
                nx, ny, nz = reference[i, 0], reference[i, 1], reference[i, 2]
                ir = 1.0 / r
                for b in range(LANES):
                    dx = pw[0, b] + bx - ax
                    dy = pw[1, b] + by - ay
                    dz = pw[2, b] + bz - az
                    along = dx * ux + dy * uy + dz * uz
                    px = dx - along * ux
                    py = dy - along * uy
                    pz = dz - along * uz
                    h = np.sqrt(px * px + py * py + pz * pz)
                    on_axis = h < fl[b]
                    ih = 1.0 / h
                    ex = nx if on_axis else px * ih
                    ey = ny if on_axis else py * ih
                    ez = nz if on_axis else pz * ih
                    qx = h - r
                    D = np.sqrt(qx * qx + along * along)
                    inside = not (D - r > fl[b])
                    lf = 0.0 if inside else np.sqrt(max((D - r) * (D + r), 0.0))
                    D2 = D * D
                    k = r / (D2 if D2 > 0.0 else 1.0)
                    cx = k * (r * qx - lf * along)
                    cy = k * (r * along + lf * qx)
                    tx[b] = 0.0 if inside else (cy * ex - cx * ux) * ir
                    ty[b] = 0.0 if inside else (cy * ey - cx * uy) * ir
                    tz[b] = 0.0 if inside else (cy * ez - cx * uz) * ir
                    Tx = ax + (r + cx) * ex + cy * ux
                    Ty = ay + (r + cx) * ey + cy * uy
                    Tz = az + (r + cx) * ez + cy * uz
                    nf = not (
                        abs(lf) < np.inf and abs(Tx) < np.inf and abs(Ty) < np.inf
                        and abs(Tz) < np.inf
                    )  # fmt: skip
                    deg = on_axis or inside
                    any_deg[b] = any_deg[b] or deg
                    any_nf[b] = any_nf[b] or nf
                    need[b] = (cy < 0.0 or wm < np.pi) and not deg and not nf
                    cxs[b] = cx
                    cys[b] = cy
                    qxs[b] = qx
                    qys[b] = along
                for b in range(LANES):
                    if need[b]:
                        phi = np.arctan2(cys[b], cxs[b])
                        if qxs[b] < 0.0 and qys[b] > 0.0 and phi < 0.0:
                            w = 0.0
                        else:
                            w = min(max(np.pi - phi, 0.0), TWO_PI)
                        out[b] = out[b] or w > wm
            for b in range(min(LANES, n - i0)):
                unit[i0 + b, i, 0] = tx[b]
                unit[i0 + b, i, 1] = ty[b]
                unit[i0 + b, i, 2] = tz[b]
        for b in range(min(LANES, n - i0)):
            flag[i0 + b] = 2 if any_nf[b] else (1 if any_deg[b] else 0)
            wrap_out[i0 + b] = out[b]


def routed_units(position, anchors, exit_points, pulleys, extent):
    """Free directions, pose flags and wraps beyond the range of positions, for a fixed
    orientation (:func:`routed_units_kernel`, over threads).

    Parameters
    ----------
    position : ndarray, shape (N, 3)
        P in F0 (m).
    anchors : ndarray, shape (m, 3)
        ``R b_i``, the anchors turned by the fixed orientation (m).
    exit_points : ndarray, shape (m, 3)
        a_i in F0 (m).
    pulleys : tuple
        ``(radius (m,) (m), unit axis (m, 3), max_wrap (m,) (rad))``.
    extent : float
        :func:`cablekit.kernels.reference.coordinate_extent` of the robot (m).

    Returns
    -------
    unit : ndarray (N, m, 3)
    flag : ndarray (N,) of int8
        As :func:`pose_flags`.
    wrap_out : ndarray (N,) of bool
    """

    def c(a, dtype=float):
        return np.require(a, dtype=dtype, requirements=["C", "W"])

    radius, axis, max_wrap = pulleys
    P = c(position)
    N, m = P.shape[0], len(radius)
    unit = np.empty((N, m, 3))
    flag = np.empty(N, dtype=np.int8)
    wrap_out = np.empty(N, dtype=np.bool_)
    consts = (
        c(anchors),
        c(exit_points),
        c(axis),
        c(reference_directions(axis)),
        c(radius),
        c(max_wrap),
        float(extent),
    )

    def run(a, b):
        routed_units_kernel(P[a:b], *consts, unit[a:b], flag[a:b], wrap_out[a:b])

    run_threads(run, N, min_items=16384)
    return unit, flag, wrap_out


def routed_branches(position, rotation, anchors, exit_points, pulleys, extent):
    """Lengths, wraps, tangent points, free directions and statuses of N poses, compiled.

    Parameters
    ----------
    position : ndarray, shape (N, 3)
        P in F0 (m).
    rotation : ndarray, shape (N, 3, 3) or None
        Platform orientations; None for the identity.
    anchors, exit_points : ndarray, shape (m, 3)
        b_i in F1 and a_i in F0 (m).
    pulleys : tuple
        ``(radius (m,) (m), unit axis (m, 3), max_wrap (m,) (rad))``.
    extent : float
        :func:`cablekit.kernels.reference.coordinate_extent` of the robot (m).

    Returns
    -------
    length : ndarray (N, m) (m)
    wrap : ndarray (N, m) (rad)
    tangent : ndarray (N, m, 3) (m)
    unit : ndarray (N, m, 3)
    status : ndarray (N, m) of int8
    """

    def c(a, dtype=float):
        return np.require(a, dtype=dtype, requirements=["C", "W"])

    radius, axis, max_wrap = pulleys
    P = c(position)
    N = P.shape[0]
    m = len(radius)
    Rs = np.zeros((1, 3, 3)) if rotation is None else c(rotation)
    out = (
        np.empty((N, m)),
        np.empty((N, m)),
        np.empty((N, m, 3)),
        np.empty((N, m, 3)),
        np.empty((N, m), dtype=np.int8),
    )
    consts = (
        c(anchors),
        c(exit_points),
        c(axis),
        c(reference_directions(axis)),
        c(radius),
        c(max_wrap),
        float(extent),
    )

    def run(a, b):
        routed_branches_kernel(
            P[a:b],
            Rs if rotation is None else Rs[a:b],
            rotation is not None,
            *consts,
            *(o[a:b] for o in out),
        )

    run_threads(run, N, min_items=16384)
    return out


def pose_flags(status) -> np.ndarray:
    """The verdict of each pose's geometry from its branch statuses.

    Parameters
    ----------
    status : array_like, shape (N, m) of int8
        Branch statuses (:class:`~cablekit.kernels.status.Status` codes).

    Returns
    -------
    ndarray, shape (N,) of int8
        0 (every branch usable), 1 (a degenerate branch) or 2 (a non-finite one, which
        wins): the codes :data:`cablekit.kernels.lanes.LANE_OK`, ``LANE_SINGULAR`` and
        ``LANE_NON_FINITE``. A wrap beyond the range is not a flag here (the geometry is
        still valid).
    """
    st = np.asarray(status)
    flag = np.zeros(st.shape[0], dtype=np.int8)
    flag[(st == DEGENERATE).any(axis=-1)] = 1
    flag[(st == NON_FINITE).any(axis=-1)] = 2
    return flag


@njit(cache=True, nogil=True)
def routed_wrench_batch(
    unit, flag, R, use_rotation, anchors, loop_term, rows, we, gamma, gvec, start, W, wv, pre
):
    """The twin of :func:`cablekit.kernels.tensions.wrench_batch` over exit pulleys: W
    (B, n, m) from the free directions ``unit`` (N, m, 3), ``J_i = [t_i, (R b_i) x t_i,
    e_i r_p]``; the geometry's verdict ``pre`` from the pose flags ``flag`` (N,)
    (:func:`pose_flags`: a degenerate branch makes the pose singular, a non-finite one
    non-finite); the external wrenches as there."""
    B, n, m = W.shape
    J = np.empty(7)
    for b in range(B):
        s = start + b
        for i in range(m):
            rx, ry, rz = rotated_anchor(R, use_rotation, anchors, s, i)
            jacobian_row(rx, ry, rz, unit[s, i, 0], unit[s, i, 1], unit[s, i, 2], loop_term[i], J)
            wrench_column(W[b], i, rows, J)
        iw = s if we.shape[0] > 1 else 0
        gs = gamma[s] if gamma.shape[0] > 1 else gamma[0]
        for r in range(n):
            wv[b, r] = we[iw, r] + gs * gvec[r]
        if flag[s] == 2:
            pre[b] = NON_FINITE
        elif flag[s] == 1:
            pre[b] = SINGULAR
        else:
            pre[b] = SOLVE
