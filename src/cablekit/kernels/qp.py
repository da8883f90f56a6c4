"""Minimum-norm tensions within bounds: the Goldfarb–Idnani dual active-set method.

The problem, per pose::

    min 1/2 |tau|^2   s.t.   W tau = -w,   lo <= tau <= hi          (W: n x m, n <= m)

is a strictly convex QP with a unique optimum whenever it is feasible. It is solved by the
dual method of Goldfarb and Idnani ("A numerically stable dual method for solving strictly
convex quadratic programs", Math. Programming 27, 1983; the algorithm of ``quadprog``),
here with the identity Hessian, so the factor ``J = L^-T Q`` of the paper is simply the
orthogonal factor Q of the active constraint normals ``N_A = Q [R; 0]``:

1. start at the unconstrained minimum tau = 0 and add the n equality rows (full steps);
   the point is then the least-norm equilibrium ``-W^+ w``;
2. optionally add a warm-start set of bounds (the previous pose's active set) and drop, one
   at a time, those whose multipliers are negative, until the point is again the minimum on
   the active manifold with non-negative multipliers (a valid start of the dual method);
3. repeatedly pick the most violated bound and step towards it: a full step adds it; a
   partial step (a multiplier reaches zero first) drops that constraint and continues.
   Each step increases the dual objective, so the method ends in finitely many steps at
   the optimum, or finds that the violated constraint is linearly dependent on the active
   ones with no constraint left to drop, which proves the problem infeasible.

Q and R are updated by Givens rotations (O(m^2) per change), and the final point and
multipliers are recomputed from the factors of the final active set. There is no cap on
the number of active-set changes other than a generous iteration limit (``MAX_ITER``
status, never reached in the tests), and no fallback.

The same routine (:func:`gi_solve`) takes general inequality rows ``C x >= c`` too; the
tension distributions of :mod:`cablekit.kernels.lp` use it for their 2-norm tie-break.

Statuses (integers, see :data:`QP_STATUS`): ``QP_OK``; ``QP_INFEASIBLE`` (no point within
the bounds satisfies the equalities: the least-norm equilibrium is returned);
``QP_SINGULAR`` (W has a zero or linearly dependent row: zeros are returned, never NaN);
``QP_MAX_ITER``.

Multipliers are returned in the form of the stationarity condition
``tau = W^T lam + mu`` (with the general rows: ``x = E^T lam + C^T lam_c + mu``), where
``mu_i >= 0`` at a lower bound, ``mu_i <= 0`` at an upper bound and ``mu_i = 0`` for a free
tension; see :func:`cablekit.distributions.kkt_residual`.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange
from numba.extending import register_jitable

from .tolerances import QP_DEPENDENT_RTOL, QP_FEASIBILITY_RTOL, QP_RANK_RTOL

QP_OK, QP_INFEASIBLE, QP_SINGULAR, QP_MAX_ITER = 0, 1, 2, 3
QP_STATUS = ("ok", "infeasible", "singular", "max-iter")

# Tolerances (reasons in cablekit.kernels.tolerances).
RANK_TOL = QP_RANK_RTOL
DEP_TOL = QP_DEPENDENT_RTOL
FEAS_TOL = QP_FEASIBILITY_RTOL


@register_jitable
def qp_work_size(nv, ne, ni):
    """Length of the float64 buffer of :func:`gi_solve` (nv variables, ne equality rows,
    ni inequality rows)."""
    k = max(ni, 1)
    return 3 * nv * nv + nv * max(ne, 1) + 2 * k * nv + 9 * (nv + 1) + 2 * max(ne, 1) + 4 * k + nv


@register_jitable
def qp_iwork_size(nv, ne, ni):
    """Length of the int64 buffer of :func:`gi_solve`."""
    return 2 * nv + 1 + max(ni, 1)


@njit(cache=True)
def qp_carve(fwork, iwork, nv, ne, ni):
    """The work arrays of :func:`gi_solve`, as views of flat buffers of at least
    :func:`qp_work_size` (float64) and :func:`qp_iwork_size` (int64) entries."""
    k = max(ni, 1)
    e1 = max(ne, 1)
    o = 0
    Q = fwork[o : o + nv * nv].reshape((nv, nv))  # [Q_1 | N] of the unit E^T (N formed)
    o += nv * nv
    QA = fwork[o : o + nv * e1].reshape((nv, e1))  # Householder vectors and R of E^T
    o += nv * e1
    J = fwork[o : o + nv * nv].reshape((nv, nv))  # orthogonal factor, active normals
    o += nv * nv
    R = fwork[o : o + nv * nv].reshape((nv, nv))  # their triangular factor
    o += nv * nv
    Cn = fwork[o : o + k * nv].reshape((k, nv))  # unit inequality rows (x-space)
    o += k * nv
    Cz = fwork[o : o + k * nv].reshape((k, nv))  # the same rows in z-space, C_k N
    o += k * nv
    V = fwork[o : o + 9 * (nv + 1)].reshape((9, nv + 1))  # d, dz, r, u, y, xls, dx, beta, R_kk
    o += 9 * (nv + 1)
    en = fwork[o : o + e1]  # unit equality right-hand sides
    o += e1
    cn = fwork[o : o + k]  # unit inequality right-hand sides (x-space)
    o += k
    gz = fwork[o : o + k]  # their z-space right-hand sides, c_k - C_k x_ls
    o += k
    nrm = fwork[o : o + e1 + k]  # row norms of E and C
    o += e1 + k
    rho = fwork[o : o + nv + k]  # lengths of the z-space normals
    act = iwork[0 : nv + 1]  # active constraint indices
    state = iwork[nv + 1 : 2 * nv + 1]  # bound state: 0 free, -1 lower, +1 upper, 2 fixed
    cact = iwork[2 * nv + 1 : 2 * nv + 1 + k]  # inequality row active (or never added)
    return Q, QA, J, R, Cn, Cz, V, en, cn, gz, nrm, rho, act, state, cact


@njit(cache=True)
def qp_work(nv, ne, ni):
    """Freshly allocated work arrays of :func:`gi_solve` (allocate once per thread or per
    chunk of poses, and reuse)."""
    return qp_carve(
        np.empty(qp_work_size(nv, ne, ni)),
        np.empty(qp_iwork_size(nv, ne, ni), dtype=np.int64),
        nv,
        ne,
        ni,
    )


# The helpers of gi_solve are compiled functions of their own, called, not inlined by Numba
# (inline="always" at their 2 to 5 call sites each doubled gi_solve's compile time; see
# benchmarks/profile_compile.py). Integers passed to them must not be literals (a literal 0
# or -1 compiles a second signature): gi_solve starts its counters as np.int64.
@njit(cache=True)
def _normal(p, nv, ne, r, Q, Cz, rho, d):
    """d = the unit z-space normal of constraint p: lower bound p < nv, upper bound
    nv <= p < 2 nv, inequality row p - 2 nv."""
    if p < nv:
        f = 1.0 / rho[p]
        for j in range(r):
            d[j] = Q[p, ne + j] * f
    elif p < 2 * nv:
        i = p - nv
        f = -1.0 / rho[i]
        for j in range(r):
            d[j] = Q[i, ne + j] * f
    else:
        k = p - 2 * nv
        f = 1.0 / rho[nv + k]
        for j in range(r):
            d[j] = Cz[k, j] * f


@njit(cache=True)
def _jtn(J, r, g, d):
    """d = J^T g (J: r x r)."""
    for j in range(r):
        d[j] = 0.0
    for i in range(r):
        a = g[i]
        if a != 0.0:
            for j in range(r):
                d[j] += J[i, j] * a


@njit(cache=True)
def _rhs(p, nv, xls, lo, hi, rho, gz):
    """b_p of the unit z-space constraint n_p^T z >= b_p."""
    if p < nv:
        return (lo[p] - xls[p]) / rho[p]
    if p < 2 * nv:
        i = p - nv
        return (xls[i] - hi[i]) / rho[i]
    k = p - 2 * nv
    return gz[k] / rho[nv + k]


@njit(cache=True)
def _violation(p, nv, x, lo, hi, Cn, cn):
    """The slack of constraint p at x, in the units of x (negative: violated)."""
    if p < nv:
        return x[p] - lo[p]
    if p < 2 * nv:
        i = p - nv
        return hi[i] - x[i]
    k = p - 2 * nv
    acc = -cn[k]
    for i in range(nv):
        acc += Cn[k, i] * x[i]
    return acc


@njit(cache=True)
def _add(J, R, d, r, q):
    """Append a normal with d = J^T n to the factors: rotate d[q:] into d[q] (Givens on the
    columns of J), then R[:q+1, q] = d[:q+1]."""
    for j in range(r - 1, q, -1):
        b = d[j]
        if b == 0.0:
            continue
        a = d[j - 1]
        h = np.hypot(a, b)
        c = a / h
        s = b / h
        d[j - 1] = h
        d[j] = 0.0
        for i in range(r):
            t1 = J[i, j - 1]
            t2 = J[i, j]
            J[i, j - 1] = c * t1 + s * t2
            J[i, j] = c * t2 - s * t1
    for i in range(q + 1):
        R[i, q] = d[i]


@njit(cache=True)
def _drop(J, R, r, q, k, act, u):
    """Remove the active constraint at position k (of q): shift R's columns, restore the
    triangle with Givens rotations on its rows (and the matching columns of J)."""
    for j in range(k, q - 1):
        for i in range(j + 2):
            R[i, j] = R[i, j + 1]
        act[j] = act[j + 1]
        u[j] = u[j + 1]
    for j in range(k, q - 1):
        b = R[j + 1, j]
        if b == 0.0:
            continue
        a = R[j, j]
        h = np.hypot(a, b)
        c = a / h
        s = b / h
        R[j, j] = h
        R[j + 1, j] = 0.0
        for col in range(j + 1, q - 1):
            t1 = R[j, col]
            t2 = R[j + 1, col]
            R[j, col] = c * t1 + s * t2
            R[j + 1, col] = c * t2 - s * t1
        for i in range(r):
            t1 = J[i, j]
            t2 = J[i, j + 1]
            J[i, j] = c * t1 + s * t2
            J[i, j + 1] = c * t2 - s * t1


@njit(cache=True)
def _resolve(J, R, r, q, act, nv, ne, Q, xls, lo, hi, rho, gz, x, u, y, dz):
    """The minimum of 1/2|z|^2 on the active manifold and its multipliers, from the factors
    (y = R^-T b_A, z = J_1 y, u = R^-1 y: N_A = J_1 R, z = N_A u), and x = xls + N z."""
    for j in range(q):
        acc = _rhs(act[j], nv, xls, lo, hi, rho, gz)
        for i in range(j):
            acc -= R[i, j] * y[i]
        y[j] = acc / R[j, j]
    for i in range(r):
        acc = 0.0
        for j in range(q):
            acc += J[i, j] * y[j]
        dz[i] = acc
    for i in range(nv):
        acc = xls[i]
        for j in range(r):
            acc += Q[i, ne + j] * dz[j]
        x[i] = acc
    for j in range(q - 1, -1, -1):
        acc = y[j]
        for col in range(j + 1, q):
            acc -= R[j, col] * u[col]
        u[j] = acc / R[j, j]


@njit(cache=True)
def _activate(p, nv, state, cact):
    """Mark constraint p active (a bound's state -1 lower, +1 upper; an inequality row 1)."""
    if p < nv:
        state[p] = -1
    elif p < 2 * nv:
        state[p - nv] = 1
    else:
        cact[p - 2 * nv] = 1


@njit(cache=True)
def _release(p, nv, state, cact):
    """Mark constraint p inactive."""
    if p < nv:
        state[p] = 0
    elif p < 2 * nv:
        state[p - nv] = 0
    else:
        cact[p - 2 * nv] = 0


@njit(cache=True)
def _fail(x, xls, nv, lam, ne, lam_c, ni, mu, active):
    """The way out of a failed solve: x = xls, zero multipliers, no active bound."""
    for i in range(nv):
        x[i] = xls[i]
        mu[i] = 0.0
        active[i] = 0
    for a in range(ne):
        lam[a] = 0.0
    for k in range(ni):
        lam_c[k] = 0.0


@njit(cache=True)
def gi_solve(E, e, esign, C, c, lo, hi, warm, x, lam, lam_c, mu, active, work):
    """min 1/2|x|^2 s.t. E x = esign*e, C x >= c, lo <= x <= hi (Goldfarb–Idnani).

    The equalities are eliminated first: with the Householder QR ``E^T = [Q_1 N] [R; 0]``
    (rows of E scaled to unit length), ``x = x_ls + N z`` where ``x_ls = Q_1 R^-T e`` is
    the least-norm solution, and ``|x|^2 = |x_ls|^2 + |z|^2``; the dual method then runs in
    the r = nv - ne dimensions of z, every bound becoming a row ``±N_i z >= ...``.

    Parameters
    ----------
    E : ndarray (ne, nv)
        Equality rows (ne <= nv), C-contiguous float64.
    e : ndarray (ne,)
    esign : float
        Sign applied to e (-1 for the tension problem ``W tau = -w``).
    C : ndarray (ni, nv)
        General inequality rows (ni may be 0).
    c : ndarray (ni,)
    lo, hi : ndarray (nv,)
        Bounds; -inf / +inf allowed.
    warm : ndarray (nv,) int8
        Warm-start bound set (-1 lower, +1 upper, 0 free); all zeros for a cold start.
    x, lam, lam_c, mu : ndarray (nv,), (ne,), (ni,), (nv,)
        Outputs: the solution and the multipliers, ``x = E^T lam + C^T lam_c + mu``.
    active : ndarray (nv,) int8
        Output: the final bound set (same coding as warm; may alias warm).
    work : tuple
        From :func:`qp_work`.

    Returns
    -------
    int
        QP_OK, QP_INFEASIBLE (x = the least-norm solution of the equalities), QP_SINGULAR
        (x = 0) or QP_MAX_ITER (x = the least-norm solution of the equalities).
    """
    Q, QA, J, R, Cn, Cz, V, en, cn, gz, nrm, rho, act, state, cact = work
    ne, nv = E.shape
    ni = C.shape[0]
    r = nv - ne
    d = V[0]
    dz = V[1]
    rr = V[2]
    u = V[3]
    y = V[4]
    xls = V[5]
    dx = V[6]
    hbeta = V[7]
    rdiag = V[8]
    for i in range(nv):
        mu[i] = 0.0
        state[i] = 0
        xls[i] = 0.0
    for a in range(ne):
        lam[a] = 0.0
    for k in range(ni):
        lam_c[k] = 0.0
        cact[k] = 0
    if r < 0:
        _fail(x, xls, nv, lam, ne, lam_c, ni, mu, active)
        return QP_SINGULAR
    # Unit rows: RANK_TOL and DEP_TOL are then scale-free, and right-hand sides and slacks
    # keep the units of x, as does the violation tolerance FEAS_TOL * scale.
    scale = 0.0
    for a in range(ne):
        s = 0.0
        for i in range(nv):
            s += E[a, i] * E[a, i]
        s = np.sqrt(s)
        nrm[a] = s
        if not s > 0.0:
            _fail(x, xls, nv, lam, ne, lam_c, ni, mu, active)
            return QP_SINGULAR
        for i in range(nv):
            QA[i, a] = E[a, i] / s
        en[a] = esign * e[a] / s
        scale = max(scale, abs(en[a]))
    for k in range(ni):
        s = 0.0
        for i in range(nv):
            s += C[k, i] * C[k, i]
        s = np.sqrt(s)
        nrm[ne + k] = s
        f = 1.0 / s if s > 0.0 else 0.0
        for i in range(nv):
            Cn[k, i] = C[k, i] * f
        cn[k] = c[k] * f if s > 0.0 else c[k]
        scale = max(scale, abs(cn[k]))
    bad = False
    for i in range(nv):
        if lo[i] > hi[i]:
            bad = True
        if np.isfinite(lo[i]):
            scale = max(scale, abs(lo[i]))
        if np.isfinite(hi[i]):
            scale = max(scale, abs(hi[i]))
    tol = FEAS_TOL * scale
    # -- 1. Householder QR of the unit E^T. |R_kk| is the distance of row k to the span of
    # the rows before it: below RANK_TOL, E is rank-deficient.
    for k in range(ne):
        s = 0.0
        for i in range(k, nv):
            s += QA[i, k] * QA[i, k]
        nk = np.sqrt(s)
        if not nk > RANK_TOL:
            _fail(x, xls, nv, lam, ne, lam_c, ni, mu, active)
            return QP_SINGULAR
        alpha = -nk if QA[k, k] >= 0.0 else nk
        v0 = QA[k, k] - alpha
        beta = 2.0 / (s - QA[k, k] * QA[k, k] + v0 * v0)
        QA[k, k] = v0
        for j in range(k + 1, ne):
            dot = 0.0
            for i in range(k, nv):
                dot += QA[i, k] * QA[i, j]
            f = beta * dot
            for i in range(k, nv):
                QA[i, j] -= f * QA[i, k]
        hbeta[k] = beta
        rdiag[k] = alpha
    # N = H_0 ... H_{ne-1} [0; I_r] (the last r columns of Q only), accumulated backwards.
    for i in range(nv):
        for j in range(ne, nv):
            Q[i, j] = 1.0 if i == j else 0.0
    for k in range(ne - 1, -1, -1):
        beta = hbeta[k]
        for j in range(ne, nv):
            dot = 0.0
            for i in range(k, nv):
                dot += QA[i, k] * Q[i, j]
            f = beta * dot
            if f != 0.0:
                for i in range(k, nv):
                    Q[i, j] -= f * QA[i, k]
    # x_ls = Q_1 R^-T e = H_0 ... H_{ne-1} [R^-T e; 0] (R: diagonal rdiag, strict upper
    # triangle in QA above its diagonal).
    for i in range(nv):
        xls[i] = 0.0
    for k in range(ne):
        acc = en[k]
        for i in range(k):
            acc -= QA[i, k] * xls[i]
        xls[k] = acc / rdiag[k]
    for k in range(ne - 1, -1, -1):
        dot = 0.0
        for i in range(k, nv):
            dot += QA[i, k] * xls[i]
        f = hbeta[k] * dot
        for i in range(k, nv):
            xls[i] -= f * QA[i, k]
    # -- 2. the constraints in z-space: bound i is the row N_i (length rho_i), row k of C
    # is C_k N with right-hand side c_k - C_k x_ls. A normal of (numerically) zero length
    # is a quantity fixed by the equalities: it only has to hold at x_ls.
    for i in range(nv):
        s = 0.0
        for j in range(r):
            s += Q[i, ne + j] * Q[i, ne + j]
        rho[i] = np.sqrt(s)
        if not rho[i] > DEP_TOL:
            state[i] = 2
            if xls[i] < lo[i] - tol or xls[i] > hi[i] + tol:
                bad = True
    for k in range(ni):
        for j in range(r):
            Cz[k, j] = 0.0
        acc = cn[k]
        for i in range(nv):
            a = Cn[k, i]
            acc -= a * xls[i]
            if a != 0.0:
                for j in range(r):
                    Cz[k, j] += a * Q[i, ne + j]
        gz[k] = acc
        s = 0.0
        for j in range(r):
            s += Cz[k, j] * Cz[k, j]
        rho[nv + k] = np.sqrt(s)
        if not rho[nv + k] > DEP_TOL:
            cact[k] = 1
            if acc > tol:
                bad = True
    if bad:
        _fail(x, xls, nv, lam, ne, lam_c, ni, mu, active)
        return QP_INFEASIBLE
    for i in range(nv):
        x[i] = xls[i]
    for i in range(r):
        for j in range(r):
            J[i, j] = 1.0 if i == j else 0.0
    q = np.int64(0)  # not a literal (the helpers' comment)
    # -- 3. warm start: add the given bounds, then drop those with negative multipliers
    # (the dual method starts from any active set whose multipliers are non-negative).
    added = False
    for i in range(nv):
        wi = warm[i]
        if wi == 0 or q >= r or state[i] != 0:
            continue
        if wi < 0 and np.isfinite(lo[i]):
            p = i
        elif wi > 0 and np.isfinite(hi[i]):
            p = nv + i
        else:
            continue
        _normal(p, nv, ne, r, Q, Cz, rho, dx)
        _jtn(J, r, dx, d)
        zz = 0.0
        for j in range(q, r):
            zz += d[j] * d[j]
        if not np.sqrt(zz) > DEP_TOL:
            continue  # dependent on the bounds already added
        _add(J, R, d, r, q)
        act[q] = p
        _activate(p, nv, state, cact)
        q += 1
        added = True
    if added:
        _resolve(J, R, r, q, act, nv, ne, Q, xls, lo, hi, rho, gz, x, u, y, dz)
        while True:
            kmin = np.int64(-1)
            umin = 0.0
            for j in range(q):
                if u[j] < umin:
                    umin = u[j]
                    kmin = j
            if kmin < 0:
                break
            _release(act[kmin], nv, state, cact)
            _drop(J, R, r, q, kmin, act, u)
            q -= 1
            _resolve(J, R, r, q, act, nv, ne, Q, xls, lo, hi, rho, gz, x, u, y, dz)
    # -- 4. the dual active-set iterations
    max_iter = 10 * (nv + ni) + 100
    it = 0
    while True:
        p = np.int64(-1)
        smin = -tol
        for k in range(ni):
            if cact[k] == 0:
                s = _violation(2 * nv + k, nv, x, lo, hi, Cn, cn)
                if s < smin:
                    smin = s
                    p = 2 * nv + k
        for i in range(nv):
            if state[i] == 0:
                s = x[i] - lo[i]
                if s < smin:
                    smin = s
                    p = i
                s = hi[i] - x[i]
                if s < smin:
                    smin = s
                    p = nv + i
        if p < 0:
            break
        up = 0.0
        _normal(p, nv, ne, r, Q, Cz, rho, dx)
        if p < nv:
            rp = rho[p]
        elif p < 2 * nv:
            rp = rho[p - nv]
        else:
            rp = rho[nv + p - 2 * nv]
        while True:
            it += 1
            if it > max_iter:
                _fail(x, xls, nv, lam, ne, lam_c, ni, mu, active)
                return QP_MAX_ITER
            _jtn(J, r, dx, d)
            zz = 0.0
            for j in range(q, r):
                zz += d[j] * d[j]
            for j in range(q - 1, -1, -1):
                acc = d[j]
                for col in range(j + 1, q):
                    acc -= R[j, col] * rr[col]
                rr[j] = acc / R[j, j]
            # Partial step: the first multiplier to reach zero.
            t1 = np.inf
            kdrop = np.int64(-1)
            for j in range(q):
                if rr[j] > 0.0:
                    ratio = u[j] / rr[j]
                    if ratio < t1:
                        t1 = ratio
                        kdrop = j
            # Full step: the step that satisfies constraint p.
            t2 = np.inf
            if np.sqrt(zz) > DEP_TOL:
                t2 = -_violation(p, nv, x, lo, hi, Cn, cn) / rp / zz
            if t1 == np.inf and t2 == np.inf:
                # n_p depends on the active normals and no active constraint can be
                # released: no point satisfies them all (Goldfarb & Idnani, step 2(a)).
                _fail(x, xls, nv, lam, ne, lam_c, ni, mu, active)
                return QP_INFEASIBLE
            if t2 == np.inf:
                for j in range(q):
                    u[j] -= t1 * rr[j]
                up += t1
                _release(act[kdrop], nv, state, cact)
                _drop(J, R, r, q, kdrop, act, u)
                q -= 1
                continue
            t = min(t1, t2)
            # z += t J_2 d_2, so x += t N J_2 d_2.
            for i in range(r):
                acc = 0.0
                for j in range(q, r):
                    acc += J[i, j] * d[j]
                dz[i] = acc
            for i in range(nv):
                acc = 0.0
                for j in range(r):
                    acc += Q[i, ne + j] * dz[j]
                x[i] += t * acc
            for j in range(q):
                u[j] -= t * rr[j]
            up += t
            if t2 <= t1:
                _add(J, R, d, r, q)
                act[q] = p
                u[q] = up
                _activate(p, nv, state, cact)
                q += 1
                break
            _release(act[kdrop], nv, state, cact)
            _drop(J, R, r, q, kdrop, act, u)
            q -= 1
    # -- 5. the point and multipliers of the final active set, from its factors
    _resolve(J, R, r, q, act, nv, ne, Q, xls, lo, hi, rho, gz, x, u, y, dz)
    for j in range(q):
        p = act[j]
        if p < nv:
            mu[p] += u[j] / rho[p]
        elif p < 2 * nv:
            mu[p - nv] -= u[j] / rho[p - nv]
        else:
            k = p - 2 * nv
            lam_c[k] = u[j] / (rho[nv + k] * nrm[ne + k])
    # lam from E^T lam = x - mu - C^T lam_c: R lam_unit = Q_1^T (x - mu - C^T lam_c).
    for i in range(nv):
        acc = x[i] - mu[i]
        for k in range(ni):
            acc -= C[k, i] * lam_c[k]
        dx[i] = acc
    # Q_1^T v: the first ne entries of H_{ne-1} ... H_0 v.
    for k in range(ne):
        dot = 0.0
        for i in range(k, nv):
            dot += QA[i, k] * dx[i]
        f = hbeta[k] * dot
        for i in range(k, nv):
            dx[i] -= f * QA[i, k]
    for k in range(ne):
        y[k] = dx[k]
    for k in range(ne - 1, -1, -1):
        acc = y[k]
        for j in range(k + 1, ne):
            acc -= QA[k, j] * lam[j]
        lam[k] = acc / rdiag[k]
    for k in range(ne):
        lam[k] /= nrm[k]
    for i in range(nv):
        x[i] = min(max(x[i], lo[i]), hi[i])
        active[i] = state[i] if state[i] != 2 else 0
    return QP_OK


@njit(cache=True, inline="always")
def min_norm_tensions(W, w, lo, hi, warm, tau, lam, mu, active, work):
    """Minimum-norm tensions within bounds at one pose.

    ``min |tau|^2`` subject to ``W tau = -w`` and ``lo <= tau <= hi``.

    Parameters
    ----------
    W : ndarray (n, m)
        Wrench matrix, C-contiguous float64, n <= m.
    w : ndarray (n,)
        External wrench (N, N m).
    lo, hi : ndarray (m,)
        Tension limits (N).
    warm : ndarray (m,) int8
        Warm-start active set (0 free, -1 lower, +1 upper); zeros for a cold start.
    tau, lam, mu : ndarray (m,), (n,), (m,)
        Outputs: tensions (N) and multipliers, ``tau = W^T lam + mu``.
    active : ndarray (m,) int8
        Output: the optimal active set (may alias warm).
    work : tuple
        ``qp_work(m, n, 0)``.

    Returns
    -------
    int
        A ``QP_*`` status.
    """
    # Zero-row views of the work arrays: no inequality rows, and no allocation.
    Cn = work[4]
    cn = work[8]
    return gi_solve(W, w, -1.0, Cn[:0], cn[:0], lo, hi, warm, tau, lam, cn[:0], mu, active, work)


@njit(cache=True, parallel=True)
def min_norm_batch(W, w, lo, hi, active, chain, chunk, tau, lam, mu, status):
    """:func:`min_norm_tensions` over poses, parallel over chunks of poses.

    Parameters
    ----------
    W : ndarray (N, n, m)
    w : ndarray (N, n)
    lo, hi : ndarray (m,)
    active : ndarray (N, m) int8
        In: warm-start sets (zeros: cold); out: the optimal sets.
    chain : bool
        Warm-start each pose of a chunk from the previous pose's optimal set instead (a
        trajectory or a grid line: neighbouring poses mostly share it).
    chunk : int
        Poses per parallel task.
    tau, lam, mu : ndarray (N, m), (N, n), (N, m)
        Outputs.
    status : ndarray (N,) int8
        Output.
    """
    N, n, m = W.shape
    nchunks = (N + chunk - 1) // chunk
    for ch in prange(nchunks):
        work = qp_work(m, n, 0)
        warm = np.zeros(m, dtype=np.int8)
        start = ch * chunk
        stop = min(N, start + chunk)
        for s in range(start, stop):
            if not chain or s == start:
                for i in range(m):
                    warm[i] = active[s, i]
            st = min_norm_tensions(W[s], w[s], lo, hi, warm, tau[s], lam[s], mu[s], warm, work)
            for i in range(m):
                active[s, i] = warm[i]
            status[s] = st
