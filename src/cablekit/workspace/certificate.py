"""Certificates of feasibility for the mask-only hyperplane kernel (Numba, lane blocks).

A redundant robot's pose is inside when some tensions within the bounds balance every
wrench of the set. The tensions ``tau(w) = W^+ w + v``, with ``W^+`` the pseudo-inverse of W
and ``v`` any vector of its null space (``W v = 0``), balance every w (``W W^+ = I``) and are
linear in w: over a box of wrenches (centre c, radius d) they span ``W^+ c + v +- |W^+| d``,
over a list of vertices the range of their values. Where these stay within the bounds by at
least :data:`CERT_RTOL` times the largest bound, the pose is inside, with that distance as
a lower bound of its tension margin (:func:`cablekit.workspace.facets.hyperplane_kernel`
then skips its facets).

- :func:`certificate`: ``v = (I - W^+ W) tau0`` about the centre ``tau0`` of the tension box
  (the least-norm tensions ``tau0 + W^+ (w - W tau0)``);
- :func:`shift_certificate`: for the poses where that one fails, v moved into its bounds as
  in the improved closed form of the tension distribution.

Both take the lane arrays of :func:`cablekit.workspace.facets.hyperplane_kernel` (W^T and
W^+ of a block of :data:`~cablekit.kernels.lanes.LANES` poses).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..kernels.lanes import FASTMATH, LANE_OK, LANES

__all__ = ["CERT_RTOL", "CERT_SHIFT", "certificate", "shift_certificate"]

CERT_SHIFT = 0.01
"""Fraction of its width by which a component of the shifted certificate
(:func:`_shift_certificate`) is fixed inside its bounds."""

CERT_RTOL = 1e-6
"""Least margin (relative to the largest tension bound, at least 1 N) of a certificate of
feasibility in the mask-only hyperplane kernel: a pose is certified inside
when the certificate's tensions keep this far from their bounds, so that round-off in it
or in the facets cannot flip the verdict."""


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def certificate(WT, tau0, lo, hi, req, is_box, bc, br, Wp, z, cert, tc, sp):
    """The least-norm certificate of the wrench set (module docstring) into ``cert``
    (LANES,), from the pseudo-inverse ``Wp`` of :func:`_prepare`: ``min_j`` of the
    distances of the tensions ``tau(w) = tau0 + W^+ (w - W tau0)`` to their bounds over the
    wrench set (over its vertices, or over the box by centre and radius); ``cert >= 0``
    proves the set feasible. ``z`` (n, lane), ``tc``, ``sp`` (lane) are scratch."""
    m, n = WT.shape[0], WT.shape[1]
    nv = 1 if is_box else req.shape[0]
    for b in range(LANES):
        cert[b] = np.inf
    for kv in range(nv):
        # z = w - W tau0 (w: the box's centre, or vertex kv)
        for i in range(n):
            wi = bc[i] if is_box else req[kv, i]
            for b in range(LANES):
                z[i, b] = wi
            for j in range(m):
                t0 = tau0[j]
                for b in range(LANES):
                    z[i, b] -= WT[j, i, b] * t0
        for j in range(m):
            lj = lo[j]
            hj = hi[j]
            t0 = tau0[j]
            for b in range(LANES):
                tc[b] = t0
                sp[b] = 0.0
            for i in range(n):
                ri = br[i] if is_box else 0.0
                for b in range(LANES):
                    w = Wp[j, i, b]
                    tc[b] += w * z[i, b]
                    sp[b] += abs(w) * ri
            for b in range(LANES):
                cert[b] = np.fmin(cert[b], min(tc[b] - sp[b] - lj, hj - tc[b] - sp[b]))


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def shift_certificate(WT, tau0, lo, hi, req, is_box, bc, br, Wp, flag, cert, cert_tol, V, G, y, S):
    """The certificate of :func:`certificate` with its null-space part moved into the
    tension box, for the lanes where the least-norm one failed (``cert`` below
    ``cert_tol``; the others keep their value).

    The tensions ``tau(w) = W^+ w + v`` balance every wrench w for any ``v`` with
    ``W v = 0``; they stay within the bounds over the wrench set when
    ``lo_j - min_w (W^+ w)_j <= v_j <= hi_j - max_w (W^+ w)_j``. The least-norm certificate
    takes ``v = (I - W^+ W) tau0``. Here, as in the improved closed form of the tension
    distribution, the components of v outside these bounds (shrunk by :data:`CERT_SHIFT`
    of their width) are fixed there and the free ones restore ``W v = 0`` by least squares
    (``v_F -= W_F^T (W_F W_F^T)^-1 W v``, a Cholesky factorisation of the n x n Gram
    matrix), until no component moves (at most m - n rounds). A last projection
    ``v -= W^+ W v`` makes ``W v = 0`` to round-off, and the certificate is the smallest
    distance of v to its bounds (NaN, never certified, where the Gram matrix was
    singular). ``V`` (4, m, lane), ``G`` (n, n, lane), ``y`` (n, lane) and ``S``
    (3, lane) are scratch."""
    m, n = WT.shape[0], WT.shape[1]
    need, tc, sp = S[0], S[1], S[2]
    go = False
    for b in range(LANES):
        ok = flag[b] == LANE_OK and not cert[b] >= cert_tol
        need[b] = 1.0 if ok else 0.0
        go = go or ok
    if not go:
        return
    lo_v, hi_v, v, free = V[0], V[1], V[2], V[3]
    # The bounds of v: the range of W^+ w over the wrench set (the box by centre and
    # radius, or the vertices).
    nv = 1 if is_box else req.shape[0]
    for j in range(m):
        for b in range(LANES):
            lo_v[j, b] = np.inf
            hi_v[j, b] = -np.inf
        for kv in range(nv):
            for b in range(LANES):
                tc[b] = 0.0
                sp[b] = 0.0
            for i in range(n):
                wi = bc[i] if is_box else req[kv, i]
                ri = br[i] if is_box else 0.0
                for b in range(LANES):
                    w = Wp[j, i, b]
                    tc[b] += w * wi
                    sp[b] += abs(w) * ri
            for b in range(LANES):
                lo_v[j, b] = np.fmin(lo_v[j, b], tc[b] - sp[b])
                hi_v[j, b] = np.fmax(hi_v[j, b], tc[b] + sp[b])
        for b in range(LANES):
            lo_v[j, b] = lo[j] - lo_v[j, b]
            hi_v[j, b] = hi[j] - hi_v[j, b]
    # v = tau0 - W^+ (W tau0)
    for j in range(m):
        for b in range(LANES):
            free[j, b] = tau0[j]
    _null_part_of(WT, Wp, free, v, y)
    for j in range(m):
        for b in range(LANES):
            free[j, b] = 1.0
    for _ in range(m - n):
        moved = False
        for j in range(m):
            for b in range(LANES):
                d = CERT_SHIFT * (hi_v[j, b] - lo_v[j, b])
                a = lo_v[j, b] + d
                c = hi_v[j, b] - d
                vj = v[j, b]
                out = free[j, b] != 0.0 and (vj < a or vj > c)
                v[j, b] = min(max(vj, a), c) if out else vj
                free[j, b] = 0.0 if out else free[j, b]
                moved = moved or (out and need[b] != 0.0)
        if not moved:
            break
        # y = W v; G = W_F W_F^T (lower triangle), factored G = L L^T in place.
        for i in range(n):
            for b in range(LANES):
                y[i, b] = 0.0
            for j in range(m):
                for b in range(LANES):
                    y[i, b] += WT[j, i, b] * v[j, b]
            for k in range(i + 1):
                for b in range(LANES):
                    G[i, k, b] = 0.0
                for j in range(m):
                    for b in range(LANES):
                        G[i, k, b] += free[j, b] * WT[j, i, b] * WT[j, k, b]
        for k in range(n):
            for b in range(LANES):
                G[k, k, b] = np.sqrt(G[k, k, b])
            for i in range(k + 1, n):
                for b in range(LANES):
                    G[i, k, b] /= G[k, k, b]
            for q in range(k + 1, n):
                for i in range(q, n):
                    for b in range(LANES):
                        G[i, q, b] -= G[i, k, b] * G[q, k, b]
        # y <- G^-1 y (forward, then backward substitution)
        for i in range(n):
            for k in range(i):
                for b in range(LANES):
                    y[i, b] -= G[i, k, b] * y[k, b]
            for b in range(LANES):
                y[i, b] /= G[i, i, b]
        for i in range(n - 1, -1, -1):
            for k in range(i + 1, n):
                for b in range(LANES):
                    y[i, b] -= G[k, i, b] * y[k, b]
            for b in range(LANES):
                y[i, b] /= G[i, i, b]
        for j in range(m):
            for i in range(n):
                for b in range(LANES):
                    v[j, b] -= free[j, b] * WT[j, i, b] * y[i, b]
    # The last projection onto the null space, then the distance to the bounds (NaN
    # propagates: np.minimum).
    for j in range(m):
        for b in range(LANES):
            free[j, b] = v[j, b]
    _null_part_of(WT, Wp, free, v, y)
    for b in range(LANES):
        tc[b] = np.inf
    for j in range(m):
        for b in range(LANES):
            tc[b] = np.minimum(tc[b], np.minimum(v[j, b] - lo_v[j, b], hi_v[j, b] - v[j, b]))
    for b in range(LANES):
        cert[b] = tc[b] if need[b] != 0.0 else cert[b]


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _null_part_of(WT, Wp, t, v, y):
    """``v = t - W^+ (W t)`` (m, lane): the part of t (m, lane) in the null space of W;
    ``y`` (n, lane) is scratch."""
    m, n = WT.shape[0], WT.shape[1]
    for i in range(n):
        for b in range(LANES):
            y[i, b] = 0.0
        for j in range(m):
            for b in range(LANES):
                y[i, b] += WT[j, i, b] * t[j, b]
    for j in range(m):
        for b in range(LANES):
            v[j, b] = t[j, b]
        for i in range(n):
            for b in range(LANES):
                v[j, b] -= Wp[j, i, b] * y[i, b]
