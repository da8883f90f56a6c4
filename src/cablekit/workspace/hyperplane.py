"""Wrench feasibility and the capacity margin: NumPy reference implementations.

Notation: W (n x m) the wrench matrix, tensions in the box ``[lo, hi]`` (m,), the *required*
wrenches ``w^(k) = -w_e^(k)`` (the vertices of the external wrench set, negated): a pose is
wrench-feasible iff every ``w^(k)`` lies in the available wrench set ``Z = W [lo, hi]``, a
zonotope.

Hyperplane shifting (Bouchard, Gosselin, Moore 2010): for every subset S of n - 1 columns
of rank n - 1, the normal c of the hyperplane they span is a facet normal of Z (with -c);
the facet offsets are ``d(c) = sum_{j not in S} max(c.w_j lo_j, c.w_j hi_j)`` and
``Z = {w : c.w <= d(c) for every such c}``. Subsets of lower rank span no facet and are
skipped; columns parallel to the hyperplane (c.w_j = 0) add nothing to the offset, so
parallel columns need no special case. A W of rank < n makes Z flat: the pose is *singular*,
by the criterion of every engine (:mod:`cablekit.kernels.tolerances`: the reciprocal
condition number of R, ``W^T = Q R``, below 1e-9).

Capacity margin (Guay, Cardou, Cruz-Ruiz, Caro 2014): ``min_k min_c (d(c) - c.w^(k)) / |c|``,
the distance from the wrench vertices to the nearest facet, positive inside. Forces (N) and
moments (N m) are mixed by a characteristic length L: the metric is ``|f|^2 + (|m| / L)^2``,
so the margin is in N. The force margin uses ``|c_f|`` (how far every vertex can move in
force alone) and the moment margin ``|c_m|`` (moment alone, N m). The tension margin
``min_c (d(c) - c.w) / sum_j |c.w_j|`` is the largest delta such that tensions in
``[lo + delta, hi - delta]`` still balance every vertex (N).

For a square W the facets are ``c_j = (W^-1)_j`` (row j of the inverse) and all of the above
reduce to ``tau^(k) = W^-1 w^(k)`` within the box: the vertex test.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from ..kernels.reference import reciprocal_condition
from ..kernels.tolerances import (
    FACET_RANK_RTOL,
    SINGULAR_RCOND,
    ZERO_NORM_RTOL,
    bound_tolerance,
)

__all__ = [
    "RANK_TOLERANCE",
    "facets",
    "hyperplane_margins",
    "vertex_margins",
    "lp_feasible",
]

RANK_TOLERANCE = FACET_RANK_RTOL
"""Relative size (to max|W|) below which the smallest singular value of a column subset is
zero: the subset spans no facet."""

ZERO_NORM = ZERO_NORM_RTOL
"""Relative size below which the force or moment part of a facet normal is zero."""


def facets(W, lo, hi, *, tol: float = RANK_TOLERANCE):
    """Facet normals and offsets of the zonotope ``W [lo, hi]`` (one pose).

    Parameters
    ----------
    W : array_like, shape (n, m)
    lo, hi : array_like, shape (m,)
    tol : float
        Relative rank tolerance of the column subsets (:data:`RANK_TOLERANCE`).

    Returns
    -------
    normals : ndarray, shape (F, n)
        Unit facet normals (both signs of every hyperplane).
    offsets : ndarray, shape (F,)
    column_sums : ndarray, shape (F,)
        ``sum_j |c.w_j|`` (for the tension margin).
    full_rank : bool
        False when W has rank < n (the zonotope is flat).
    """
    W = np.asarray(W, dtype=float)
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    n, m = W.shape
    scale = max(np.abs(W).max(), 1e-300)
    normals, offsets, sums = [], [], []
    for S in combinations(range(m), n - 1):
        A = W[:, S]
        U, s, _ = np.linalg.svd(A, full_matrices=True)
        if n > 1 and s[-1] <= tol * scale:
            continue
        c = U[:, -1]
        p = c @ W
        p[list(S)] = 0.0
        for sign in (1.0, -1.0):
            q = sign * p
            normals.append(sign * c)
            offsets.append(np.maximum(q * lo, q * hi).sum())
            sums.append(np.abs(q).sum())
    if not normals:
        return np.zeros((0, n)), np.zeros(0), np.zeros(0), False
    sums = np.asarray(sums)
    full_rank = bool(sums.max() > 1e-9 * np.linalg.norm(W, axis=0).max())
    return np.asarray(normals), np.asarray(offsets), sums, full_rank


def _norms(normals, moment_rows, length):
    f = ~np.asarray(moment_rows, dtype=bool)
    nf = np.linalg.norm(normals[:, f], axis=-1)
    nm = np.linalg.norm(normals[:, ~f], axis=-1)
    ns = np.sqrt(nf**2 + (length * nm) ** 2)
    return nf, nm, ns


def _ratio(s, d, total):
    """s / d, or +-inf where d is zero relative to ``total`` (a normal's full norm)."""
    pos = d > ZERO_NORM * total
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.where(pos, s / np.where(pos, d, 1.0), np.where(s >= 0, np.inf, -np.inf))
    return r


def hyperplane_margins(W, lo, hi, required, *, moment_rows, length: float = 1.0):
    """Margins of one pose by hyperplane shifting.

    Parameters
    ----------
    W : array_like, shape (n, m)
    lo, hi : array_like, shape (m,)
    required : array_like, shape (K, n)
        Required wrenches ``-w_e^(k)``.
    moment_rows : array_like of bool, shape (n,)
        Rows that are moments (N m).
    length : float
        Characteristic length L (m).

    Returns
    -------
    dict
        ``feasible``, ``singular``, ``margin`` (N), ``force_margin`` (N),
        ``moment_margin`` (N m), ``tension_margin`` (N).
    """
    normals, offsets, sums, full_rank = facets(W, lo, hi)
    if not full_rank or reciprocal_condition(W) < SINGULAR_RCOND:
        return {
            "feasible": False,
            "singular": True,
            "margin": -np.inf,
            "force_margin": -np.inf,
            "moment_margin": -np.inf,
            "tension_margin": -np.inf,
        }
    req = np.asarray(required, dtype=float)
    s = (offsets[:, None] - normals @ req.T).min(axis=1)  # (F,)
    nf, nm, ns = _norms(normals, moment_rows, length)
    tot = np.linalg.norm(normals, axis=-1)
    tm = _ratio(s, sums, tot * np.linalg.norm(W, axis=0).max()).min()
    tm = min(tm, 0.5 * float(np.min(np.asarray(hi) - np.asarray(lo))))
    return {
        "feasible": bool(tm >= -bound_tolerance(lo, hi)),
        "singular": False,
        "margin": float((s / ns).min()),
        "force_margin": float(_ratio(s, nf, tot).min()),
        "moment_margin": float(_ratio(s, nm, tot).min()),
        "tension_margin": float(tm),
    }


def vertex_margins(W, lo, hi, required, *, moment_rows, length: float = 1.0):
    """Margins of a batch of square wrench matrices by the vertex test (NumPy reference).

    Parameters
    ----------
    W : array_like, shape (N, n, n)
    lo, hi : array_like, shape (n,)
    required : array_like, shape (K, n)
    moment_rows : array_like of bool, shape (n,)
        Which rows of W are moments, as :func:`hyperplane_margins`.
    length : float
        Characteristic length L (m).

    Returns
    -------
    dict of ndarray (N,)
        As :func:`hyperplane_margins`, plus ``tensions`` (N, K, n).
    """
    W = np.asarray(W, dtype=float)
    req = np.asarray(required, dtype=float)
    N, n, _ = W.shape
    singular = reciprocal_condition(W) < SINGULAR_RCOND
    Wg = np.where(singular[:, None, None], np.eye(n), W)
    inv = np.linalg.inv(Wg)  # (N, n, n): rows are the facet normals
    tau = np.einsum("Nij,kj->Nki", inv, req)  # (N, K, n)
    s = np.minimum(tau - lo, hi - tau).min(axis=1)  # (N, n) per facet pair
    nf, nm, ns = (
        np.stack(v)
        for v in zip(*(_norms(inv[i], moment_rows, length) for i in range(N)), strict=True)
    )
    tm = np.minimum(s.min(axis=1), 0.5 * np.min(hi - lo))
    tot = np.linalg.norm(inv, axis=-1)
    out = {
        "feasible": (tm >= -bound_tolerance(lo, hi)) & ~singular,
        "singular": singular,
        "margin": (s / ns).min(axis=1),
        "force_margin": _ratio(s, nf, tot).min(axis=1),
        "moment_margin": _ratio(s, nm, tot).min(axis=1),
        "tension_margin": tm,
        "tensions": tau,
    }
    for k in ("margin", "force_margin", "moment_margin", "tension_margin"):
        out[k] = np.where(singular, -np.inf, out[k])
    return out


def lp_feasible(W, lo, hi, required, *, torque_matrix=None, torque_limit=None) -> bool:
    """Wrench feasibility of one pose by linear programming (an independent check).

    Every required wrench must be reachable: ``W tau = w^(k)``, ``lo <= tau <= hi`` (and
    ``|G tau| <= torque_limit`` when given), each tested with ``scipy.optimize.linprog``.

    Parameters
    ----------
    W : array_like, shape (n, m)
        Wrench matrix of the pose.
    lo, hi : array_like, shape (m,)
        Tension limits (N).
    required : array_like, shape (K, n)
        The wrenches that must be reachable (N, N m).
    torque_matrix : array_like, shape (k, m), optional
        Motor torque per tension (N m / N).
    torque_limit : array_like, shape (k,), optional
        Motor torque limits (N m), inf for none.

    Returns
    -------
    bool
    """
    from scipy.optimize import linprog

    W = np.asarray(W, dtype=float)
    m = W.shape[1]
    A_ub = b_ub = None
    if torque_matrix is not None:
        G = np.asarray(torque_matrix, dtype=float)
        lim = np.asarray(torque_limit, dtype=float)
        keep = np.isfinite(lim)
        A_ub = np.vstack([G[keep], -G[keep]])
        b_ub = np.concatenate([lim[keep], lim[keep]])
    for w in np.asarray(required, dtype=float):
        res = linprog(
            np.zeros(m),
            A_ub=A_ub,
            b_ub=b_ub,
            A_eq=W,
            b_eq=w,
            bounds=list(zip(lo, hi, strict=True)),
            method="highs",
        )
        if res.status != 0:
            return False
    return True
