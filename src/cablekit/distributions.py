"""Tension distributions: criteria, NumPy/SciPy reference solvers and optimality certificates.

One pose: ``W`` (n, m) the wrench matrix, ``w`` (n,) the external wrench, ``lo``, ``hi``
(m,) the tension limits; every distribution returns tensions with ``W tau = -w`` and
``lo <= tau <= hi`` when any exist, and otherwise the status ``infeasible`` with the
least-norm equilibrium ``-W^+ w``. The criteria:

- ``qp`` (minimum 2-norm): ``min |tau|_2``. Strictly convex: the optimum is unique.
- ``min-1-norm``: ``min sum_i |tau_i|`` (with ``lo >= 0``: the least total tension). An LP
  whose optimum may be a whole face; the tie-break is the minimum 2-norm tensions on that
  face (a lexicographic optimum: first the 1-norm, then the 2-norm), which is unique.
- ``min-inf-norm``: ``min max_i |tau_i|`` (the smallest largest tension), tie-break as above:
  the minimum 2-norm tensions among those whose largest is the least possible.
- ``max-margin``: ``max s`` s.t. ``lo + s <= tau <= hi - s``, the tensions farthest from both
  limits (the most "central"); tie-break as above. The margin s may be negative only when
  the limits cannot be met (status ``infeasible``).
- ``closed-form``: the improved closed form of Pott, Bruckmann and Mikelsons (2009): the
  2-norm closest equilibrium to the mid-range tensions, fixing the most violated tension at
  its limit while redundancy is left. Not an optimum of any of the above in general.

This module holds the NumPy/SciPy reference of each (HiGHS through
``scipy.optimize.linprog`` for the LPs; a primal active-set method, independent of the
compiled dual method, for the QPs) and the checkers the tests use:
:func:`kkt_residual` for the QP and :func:`lp_certificate` for the LPs.
"""

from __future__ import annotations

import numpy as np

from .errors import InputError

__all__ = [
    "DISTRIBUTIONS",
    "kkt_residual",
    "lp_certificate",
    "lp_objective",
    "min_norm_reference",
    "lp_reference",
]

DISTRIBUTIONS = ("qp", "min-1-norm", "min-inf-norm", "max-margin", "closed-form")
LP_KINDS = ("min-1-norm", "min-inf-norm", "max-margin")

# Status codes shared with the compiled solvers (cablekit.kernels.qp).
OK, INFEASIBLE, SINGULAR, MAX_ITER = 0, 1, 2, 3
RANK_TOL = 1e-10
"""Unit rows of W whose smallest singular value is below this: rank-deficient."""


def _scale(*arrays) -> float:
    s = 0.0
    for a in arrays:
        a = np.asarray(a, dtype=float)
        a = a[np.isfinite(a)]
        if a.size:
            s = max(s, float(np.abs(a).max()))
    return s if s > 0 else 1.0


def kkt_residual(W, w, lo, hi, tau, lam, mu) -> dict:
    """Residuals of the KKT conditions of ``min 1/2|tau|^2, W tau = -w, lo <= tau <= hi``.

    With the Lagrangian ``1/2|tau|^2 - lam^T (W tau + w) - mu^T tau`` restricted to the
    bounds, the conditions are: primal feasibility (``W tau + w = 0``, the bounds),
    stationarity ``tau = W^T lam + mu``, and the sign and complementarity of ``mu``:
    its positive part acts at lower limits, its negative part at upper limits
    (``max(mu, 0) (tau - lo) = 0``, ``max(-mu, 0) (hi - tau) = 0``). A point meeting all
    of them is the unique optimum.

    Parameters
    ----------
    W : array_like (n, m)
    w : array_like (n,)
    lo, hi, tau, mu : array_like (m,)
    lam : array_like (n,)

    Returns
    -------
    dict
        ``equilibrium`` |W tau + w|_inf / (|W|_inf |tau|_inf + |w|_inf); ``bounds`` the
        largest bound violation / the tension scale; ``stationarity``
        |tau - W^T lam - mu|_inf / the same scale; ``complementarity`` the largest
        ``|mu_i| * distance to the limit it acts on`` / (tension scale * multiplier scale);
        ``max`` the largest of these.
    """
    W, w, lo, hi, tau, lam, mu = (np.asarray(a, dtype=float) for a in (W, w, lo, hi, tau, lam, mu))
    ts = _scale(tau, lo, hi)
    eq = np.abs(W @ tau + w).max(initial=0.0) / (
        np.abs(W).sum(axis=1).max(initial=0.0) * np.abs(tau).max(initial=0.0)
        + np.abs(w).max(initial=0.0)
        + 1e-300
    )
    bnd = max(0.0, float(np.max(lo - tau, initial=0.0)), float(np.max(tau - hi, initial=0.0)))
    g = W.T @ lam
    st = np.abs(tau - g - mu).max(initial=0.0) / max(ts, _scale(g, mu))
    ms = _scale(mu)
    with np.errstate(invalid="ignore"):
        comp = np.maximum(
            np.where(mu > 0, mu * (tau - lo), 0.0), np.where(mu < 0, -mu * (hi - tau), 0.0)
        )
    comp = float(np.nan_to_num(comp, nan=np.inf).max(initial=0.0)) / (ts * ms)
    out = {
        "equilibrium": float(eq),
        "bounds": bnd / ts,
        "stationarity": float(st),
        "complementarity": comp,
    }
    out["max"] = max(out.values())
    return out


# --------------------------------------------------------------------------- reference QP
def _check(W, w, lo, hi):
    W = np.asarray(W, dtype=float)
    w = np.asarray(w, dtype=float)
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    if W.ndim != 2 or W.shape[0] > W.shape[1]:
        raise InputError(f"W: expected shape (n, m) with n <= m, got {W.shape}")
    n, m = W.shape
    for name, a, k in (("w", w, n), ("lo", lo, m), ("hi", hi, m)):
        if a.shape != (k,):
            raise InputError(f"{name}: expected shape ({k},), got {a.shape}")
    return W, w, lo, hi


def _rank_ok(W) -> bool:
    nrm = np.linalg.norm(W, axis=1)
    if W.shape[0] == 0:
        return True
    if not np.all(nrm > 0):
        return False
    s = np.linalg.svd(W / nrm[:, None], compute_uv=False)
    return bool(s[-1] > RANK_TOL * s[0])


def _least_norm(W, w):
    return -np.linalg.lstsq(W, w, rcond=None)[0]


def _feasible_point(E, e, lo, hi):
    """A point of {E x = e, lo <= x <= hi} by HiGHS (scaled to unit size), or None."""
    from scipy.optimize import linprog

    S = _scale(e, lo, hi)
    nrm = np.linalg.norm(E, axis=1)
    nrm[nrm == 0] = 1.0
    res = linprog(
        np.zeros(E.shape[1]),
        A_eq=E / nrm[:, None],
        # Divided by S first: e / nrm alone overflows for loads near the float range.
        b_eq=e / S / nrm,
        bounds=np.c_[lo / S, hi / S],
        method="highs",
        options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10},
    )
    if res.status != 0:
        return None
    return np.clip(res.x * S, lo, hi)


def _primal_active_set(E, e, lo, hi, x0, max_iter):
    """min 1/2|x|^2 s.t. E x = e, lo <= x <= hi from a feasible x0 (E: full row rank).

    The textbook primal active-set method (Nocedal & Wright, Numerical Optimization,
    algorithm 16.3) on the bounds: the working set starts empty (E_F = E has full row
    rank, and a blocking bound never makes E_F rank-deficient, so the multipliers are
    always unique); each step solves the equality-constrained problem on the free
    variables by projection onto the null space of E_F.
    """
    m = E.shape[1]
    x = x0.copy()
    fixed = np.zeros(m, dtype=np.int8)
    xs = _scale(lo, hi, e, x0)
    for _ in range(max_iter):
        F = fixed == 0
        EF = E[:, F]
        xF = x[F]
        if EF.shape[0]:
            _, s, Vt = np.linalg.svd(EF, full_matrices=False)
            k = int(np.sum(s > RANK_TOL * s[0])) if s.size else 0
            V = Vt[:k]
            p = -(xF - V.T @ (V @ xF))
        else:
            p = -xF
        if np.abs(p).max(initial=0.0) <= 1e-13 * xs:
            lam = np.linalg.lstsq(EF.T, xF, rcond=None)[0] if F.any() else np.zeros(E.shape[0])
            mu = x - E.T @ lam
            mu[F] = 0.0
            wrong = np.where(fixed < 0, -mu, np.where(fixed > 0, mu, 0.0))
            wrong[lo == hi] = 0.0  # a cable with lo == hi takes either sign
            j = int(np.argmax(wrong))
            if wrong[j] <= 1e-11 * _scale(mu, x):
                return x, fixed != 0, OK
            fixed[j] = 0
            continue
        alpha, block, side = 1.0, -1, 0
        idx = np.flatnonzero(F)
        for jj, pi in zip(idx, p, strict=True):
            if pi < 0 and np.isfinite(lo[jj]):
                a = (lo[jj] - x[jj]) / pi
                if a < alpha:
                    alpha, block, side = max(a, 0.0), jj, -1
            elif pi > 0 and np.isfinite(hi[jj]):
                a = (hi[jj] - x[jj]) / pi
                if a < alpha:
                    alpha, block, side = max(a, 0.0), jj, 1
        x[F] += alpha * p
        if block >= 0:
            fixed[block] = side
            x[block] = lo[block] if side < 0 else hi[block]
    return x, fixed != 0, MAX_ITER


def _refine(E, e, lo, hi, x, fixed_mask):
    """The exact point of an active set: x_B at its limits, x_F the least-norm solution."""
    F = ~fixed_mask
    if F.any():
        x = x.copy()
        x[F] = np.linalg.lstsq(E[:, F], e - E[:, ~F] @ x[~F], rcond=None)[0]
    return x


def _qp_reference(E, e, lo, hi, x0=None):
    """min 1/2|x|^2 s.t. E x = e, lo <= x <= hi; E full row rank. Returns x, lam, mu, status
    (lam, mu in the form x = E^T lam + mu)."""
    if x0 is None:
        x0 = _feasible_point(E, e, lo, hi)
        if x0 is None:
            return None, None, None, INFEASIBLE
    x, at, st = _primal_active_set(E, e, lo, hi, x0, 50 * E.shape[1] + 50)
    if st != OK:
        return x, np.zeros(E.shape[0]), np.zeros(E.shape[1]), st
    # The working set's E_F has full row rank, so x_F and lam are unique.
    x = np.clip(_refine(E, e, lo, hi, x, at), lo, hi)
    F = ~at
    lam = np.linalg.lstsq(E[:, F].T, x[F], rcond=None)[0] if F.any() else np.zeros(E.shape[0])
    mu = x - E.T @ lam
    mu[F] = 0.0
    return x, lam, mu, OK


def min_norm_reference(W, w, lo, hi):
    """Minimum-norm tensions within bounds, one pose (NumPy/SciPy reference).

    ``min |tau|^2`` s.t. ``W tau = -w``, ``lo <= tau <= hi``: a feasible start from HiGHS,
    then the primal active-set method. The compiled counterpart is
    :func:`cablekit.kernels.qp.min_norm_tensions` (a dual method).

    Parameters
    ----------
    W : array_like (n, m)
    w : array_like (n,)
    lo, hi : array_like (m,)

    Returns
    -------
    tau : ndarray (m,)
        Zeros when singular; the least-norm equilibrium when infeasible.
    lam : ndarray (n,)
    mu : ndarray (m,)
        Multipliers, ``tau = W^T lam + mu`` (see :func:`kkt_residual`).
    status : int
        0 ok, 1 infeasible, 2 singular, 3 iteration limit.
    """
    W, w, lo, hi = _check(W, w, lo, hi)
    n, m = W.shape
    if not _rank_ok(W):
        return np.zeros(m), np.zeros(n), np.zeros(m), SINGULAR
    tls = _least_norm(W, w)
    if np.any(lo > hi):
        return tls, np.zeros(n), np.zeros(m), INFEASIBLE
    x, lam, mu, st = _qp_reference(W, -w, lo, hi)
    if st != OK:
        return tls, np.zeros(n), np.zeros(m), st
    return x, lam, mu, OK


# --------------------------------------------------------------------------- reference LPs
def lp_objective(kind: str, tau, lo, hi) -> float:
    """The LP criterion of a distribution at tensions tau (m,): the 1-norm, the inf-norm or
    the smallest margin to the limits.

    Parameters
    ----------
    kind : {'min-1-norm', 'min-inf-norm', 'max-margin'}
        The distribution (:data:`LP_KINDS`).
    tau : array_like, shape (m,)
        Tensions (N).
    lo, hi : array_like, shape (m,)
        Tension limits (N), for ``max-margin``.

    Returns
    -------
    float
        N.
    """
    tau = np.asarray(tau, dtype=float)
    if kind == "min-1-norm":
        return float(np.abs(tau).sum())
    if kind == "min-inf-norm":
        return float(np.abs(tau).max(initial=0.0))
    if kind == "max-margin":
        return float(np.minimum(tau - lo, hi - tau).min(initial=np.inf))
    raise InputError(f"kind: expected one of {list(LP_KINDS)}, got {kind!r}")


def _lp_data(kind, W, w, lo, hi):
    """The LP of a distribution over (tau, extra) as linprog data (minimisation).

    min-1-norm: tau = p - q with q only for cables whose range contains negative values,
    cost +1 on p (or -1 where hi <= 0) and +1 on q; min-inf-norm: (tau, t), tau_i <= t and
    -tau_i <= t; max-margin: (tau, s), minimise -s with lo + s <= tau <= hi - s.
    """
    n, m = W.shape
    if kind == "min-1-norm":
        neg = (lo < 0) & (hi > 0)
        k = int(neg.sum())
        c = np.r_[np.where(hi <= 0, -1.0, 1.0), np.ones(k)]
        A_eq = np.c_[W, -W[:, neg]]
        bounds = np.r_[np.c_[np.where(neg, 0.0, lo), hi], np.c_[np.zeros(k), -lo[neg]]]
        return c, None, None, A_eq, -w, bounds, neg
    if kind == "min-inf-norm":
        rows = []
        for i in range(m):
            if hi[i] > 0:
                rows.append(np.r_[np.eye(m)[i], -1.0])
            if lo[i] < 0:
                rows.append(np.r_[-np.eye(m)[i], -1.0])
        A_ub = np.array(rows).reshape(-1, m + 1)
        c = np.r_[np.zeros(m), 1.0]
        bounds = np.r_[np.c_[lo, hi], [[0.0, np.inf]]]
        return c, A_ub, np.zeros(len(A_ub)), np.c_[W, np.zeros(n)], -w, bounds, None
    if kind == "max-margin":
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise InputError("lo, hi: max-margin needs finite tension limits")
        eye = np.eye(m)
        A_ub = np.r_[np.c_[-eye, np.ones(m)], np.c_[eye, np.ones(m)]]
        b_ub = np.r_[-lo, hi]
        c = np.r_[np.zeros(m), -1.0]
        bounds = np.r_[np.full((m, 2), [-np.inf, np.inf]), [[-np.inf, np.inf]]]
        return c, A_ub, b_ub, np.c_[W, np.zeros(n)], -w, bounds, None
    raise InputError(f"kind: expected one of {list(LP_KINDS)}, got {kind!r}")


def _highs(c, A_ub, b_ub, A_eq, b_eq, bounds, S):
    """HiGHS on the LP with the variables, right-hand sides and bounds divided by S."""
    from scipy.optimize import linprog

    return linprog(
        c,
        A_ub=A_ub,
        b_ub=None if b_ub is None else b_ub / S,
        A_eq=A_eq,
        b_eq=b_eq / S,
        bounds=bounds / S,
        method="highs",
        options={"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10},
    )


def lp_reference(kind: str, W, w, lo, hi):
    """An LP tension distribution with its 2-norm tie-break, one pose (HiGHS reference).

    Stage 1: HiGHS solves the LP of ``kind`` for its optimal value. Stage 2: the minimum
    2-norm tensions on the optimal face, by the reference QP started from the HiGHS point:
    for ``min-inf-norm`` the bounds become ``[max(lo, -t*), min(hi, t*)]``, for
    ``max-margin`` ``[lo + s*, hi - s*]``, and for ``min-1-norm`` the equality
    ``c^T x = v*`` joins W (in the variables of :func:`_lp_data`, where the 1-norm is linear).

    Parameters
    ----------
    kind : {'min-1-norm', 'min-inf-norm', 'max-margin'}
    W : array_like (n, m)
    w : array_like (n,)
    lo, hi : array_like (m,)

    Returns
    -------
    tau : ndarray (m,)
    value : float
        The LP optimum (1-norm, inf-norm or margin), NaN unless ok.
    status : int
        0 ok, 1 infeasible (tau: the least-norm equilibrium), 2 singular (tau = 0).
    """
    W, w, lo, hi = _check(W, w, lo, hi)
    n, m = W.shape
    if kind not in LP_KINDS:
        raise InputError(f"kind: expected one of {list(LP_KINDS)}, got {kind!r}")
    if not _rank_ok(W):
        return np.zeros(m), np.nan, SINGULAR
    tls = _least_norm(W, w)
    if np.any(lo > hi):
        return tls, np.nan, INFEASIBLE
    S = _scale(w, lo, hi, tls)
    c, A_ub, b_ub, A_eq, b_eq, bounds, neg = _lp_data(kind, W, w, lo, hi)
    res = _highs(c, A_ub, b_ub, A_eq, b_eq, bounds, S)
    if res.status != 0:
        return tls, np.nan, INFEASIBLE
    x = res.x * S
    if kind == "max-margin":
        s = float(x[-1])
        if s < -1e-10 * S:
            return tls, np.nan, INFEASIBLE
        s = max(s, 0.0)
        lo2, hi2 = lo + s, hi - s
        mid = lo2 > hi2  # s at its bound (hi - lo)/2: the tension is fixed
        lo2[mid] = hi2[mid] = 0.5 * (lo[mid] + hi[mid])
        t, _, _, st = _qp_reference(W, -w, lo2, hi2, np.clip(x[:m], lo2, hi2))
        return t, s, st
    if kind == "min-inf-norm":
        t_star = float(x[-1])
        lo2, hi2 = np.maximum(lo, -t_star), np.minimum(hi, t_star)
        t, _, _, st = _qp_reference(W, -w, lo2, hi2, np.clip(x[:m], lo2, hi2))
        return t, t_star, st
    # min-1-norm: the optimal face is {c^T x = v*} in the split variables.
    v = float(c @ x)
    E = np.r_[A_eq, c[None, :]]
    e = np.r_[b_eq, v]
    lo2, hi2 = bounds[:, 0], bounds[:, 1]
    if not _rank_ok(E):
        # c^T x is fixed by the equilibrium: every feasible point is optimal.
        E, e = A_eq, b_eq
    y, _, _, st = _qp_reference(E, e, lo2, hi2, np.clip(x, lo2, hi2))
    t = y[:m].copy()
    t[neg] -= y[m:]
    return t, v, st


def lp_certificate(kind: str, W, w, lo, hi, tau) -> dict:
    """An LP-duality certificate that tensions tau are optimal for ``kind``.

    The dual multipliers come from HiGHS (an independent solver); the check itself is
    weak duality, which needs no trust in it: the multipliers are verified dual feasible,
    so their dual objective bounds the optimum, and tau (primal feasible) attains it.

    Parameters
    ----------
    kind : {'min-1-norm', 'min-inf-norm', 'max-margin'}
        The distribution (:data:`LP_KINDS`).
    W : array_like, shape (n, m)
        Wrench matrix.
    w : array_like, shape (n,)
        External wrench (N, N m).
    lo, hi : array_like, shape (m,)
        Tension limits (N).
    tau : array_like, shape (m,)
        The tensions to certify (N).

    Returns
    -------
    dict
        ``primal`` (largest violation of the LP's constraints at tau, relative),
        ``dual`` (largest dual infeasibility, relative), ``gap`` (objective at tau minus
        the dual objective, relative; may be slightly negative from rounding), ``max``.
    """
    W, w, lo, hi = _check(W, w, lo, hi)
    tau = np.asarray(tau, dtype=float)
    S = _scale(w, lo, hi, tau)
    c, A_ub, b_ub, A_eq, b_eq, bounds, neg = _lp_data(kind, W, w, lo, hi)
    res = _highs(c, A_ub, b_ub, A_eq, b_eq, bounds, S)
    if res.status != 0:
        raise InputError(f"lp_certificate: HiGHS found no optimum ({res.message})")
    # The LP point of tau.
    if kind == "min-1-norm":
        x = np.r_[np.where(neg, np.maximum(tau, 0.0), tau), np.maximum(-tau[neg], 0.0)]
    elif kind == "min-inf-norm":
        x = np.r_[tau, np.abs(tau).max()]
    else:
        x = np.r_[tau, np.minimum(tau - lo, hi - tau).min()]
    viol = [np.abs(A_eq @ x - b_eq).max(), np.max(bounds[:, 0] - x), np.max(x - bounds[:, 1])]
    if A_ub is not None:
        viol.append(np.max(A_ub @ x - b_ub))
    primal = max(0.0, *viol) / S
    # Dual (HiGHS's marginals of the scaled problem; the scaling multiplies rhs by 1/S).
    y_eq = res.eqlin.marginals
    y_ub = res.ineqlin.marginals if A_ub is not None else np.zeros(0)
    z_lo, z_hi = res.lower.marginals, res.upper.marginals
    Aub = A_ub if A_ub is not None else np.zeros((0, len(c)))
    resid = c - A_eq.T @ y_eq - Aub.T @ y_ub - z_lo - z_hi
    cs = _scale(c)
    dual = max(
        float(np.abs(resid).max()),
        float(np.max(y_ub, initial=0.0)),
        float(np.max(-z_lo, initial=0.0)),
        float(np.max(z_hi, initial=0.0)),
    )
    lo_b = np.where(np.isfinite(bounds[:, 0]), bounds[:, 0], 0.0)
    hi_b = np.where(np.isfinite(bounds[:, 1]), bounds[:, 1], 0.0)
    dual_obj = b_eq @ y_eq + (b_ub @ y_ub if A_ub is not None else 0.0) + lo_b @ z_lo + hi_b @ z_hi
    gap = (c @ x - dual_obj) / (S * max(1.0, float(np.abs(c).sum())))
    out = {"primal": float(primal), "dual": dual / cs, "gap": float(gap)}
    out["max"] = max(out["primal"], out["dual"], abs(out["gap"]))
    return out
