"""Small dense factorisations for use inside parallel loops (one pose at a time).

Written as scalar loops over preallocated buffers: no allocation, no LAPACK call, so that
they run inside ``prange`` loops at full speed for the n <= 7 rows of a wrench matrix. The
lane-parallel twins used by the workspace kernels (64 poses at once, pose index innermost)
are in :mod:`cablekit.kernels.lanes`.

- :func:`qr_wt`: Householder QR of ``W^T`` (m x n, n <= m), ``W^T = Q R``; :func:`rcond_r`
  the singularity measure of :mod:`cablekit.kernels.tolerances`; :func:`qr_wt_solve` the
  least-norm solution of ``W x = b`` (the solution when W is square).
- :func:`lu_factor` / :func:`lu_solve`: LU with partial pivoting (Gram matrices);
  :func:`gram_solve` the Gram system of a subset of W's columns (closed form).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .tolerances import GRAM_PIVOT_RTOL, GRAM_RESIDUAL_RTOL


@njit(cache=True)
def qr_wt(W, n, m, QA, rdiag, beta):
    """Householder QR of ``W[:n, :m]^T``: ``W^T = Q R``, Q = H_0 ... H_{n-1}.

    On return QA (m, n) holds the reflector vectors (``v_k`` in ``QA[k:, k]``) and the strict
    upper part of R (``R[k, j] = QA[k, j]``, j > k); ``rdiag`` (n,) the diagonal of R;
    ``beta`` (n,) the reflector scales, ``H_k = I - beta_k v_k v_k^T``.
    """
    for i in range(m):
        for j in range(n):
            QA[i, j] = W[j, i]
    for k in range(n):
        s = 0.0
        for i in range(k, m):
            s += QA[i, k] * QA[i, k]
        nrm = np.sqrt(s)
        x0 = QA[k, k]
        alpha = -nrm if x0 >= 0.0 else nrm
        v0 = x0 - alpha
        vv = s - x0 * x0 + v0 * v0
        QA[k, k] = v0
        b = 2.0 / vv if vv > 0.0 else 0.0
        for j in range(k + 1, n):
            dot = 0.0
            for i in range(k, m):
                dot += QA[i, k] * QA[i, j]
            f = b * dot
            for i in range(k, m):
                QA[i, j] -= f * QA[i, k]
        beta[k] = b
        rdiag[k] = alpha


@njit(cache=True)
def rcond_r(QA, rdiag, n, Rinv):
    """``1 / (|R|_1 |R^-1|_1)`` for the R of :func:`qr_wt` (0 when singular or not finite).

    ``Rinv`` (n, n) receives R^-1 (upper triangular), computed column by column by back
    substitution (n^3 / 6 flops: exact, so the compiled value equals the NumPy one to
    round-off; the same operations as :func:`cablekit.kernels.lanes.r_inverse`).
    """
    norm_r = 0.0
    for j in range(n):
        s = abs(rdiag[j])
        for i in range(j):
            s += abs(QA[i, j])
        norm_r = max(norm_r, s)
    norm_inv = 0.0
    for j in range(n):
        if rdiag[j] == 0.0:
            return 0.0
        Rinv[j, j] = 1.0 / rdiag[j]
        s = abs(Rinv[j, j])
        for i in range(j - 1, -1, -1):
            acc = 0.0
            for k in range(i + 1, j + 1):
                acc += QA[i, k] * Rinv[k, j]
            Rinv[i, j] = -acc * Rinv[i, i]
            s += abs(Rinv[i, j])
        norm_inv = max(norm_inv, s)
    c = norm_r * norm_inv
    if not (c < np.inf) or c == 0.0:
        return 0.0
    return 1.0 / c


@njit(cache=True)
def qr_wt_solve(QA, rdiag, beta, n, m, b, x):
    """Least-norm solution x (m,) of ``W x = b`` (b (n,)) from the factors of :func:`qr_wt`.

    ``W = R^T Q^T``: ``R^T y = b`` by forward substitution, then ``x = Q [y; 0]``. For a
    square W this is ``W^-1 b``.
    """
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc -= QA[k, i] * x[k]
        x[i] = acc / rdiag[i]
    for i in range(n, m):
        x[i] = 0.0
    for k in range(n - 1, -1, -1):
        dot = 0.0
        for i in range(k, m):
            dot += QA[i, k] * x[i]
        f = beta[k] * dot
        for i in range(k, m):
            x[i] -= f * QA[i, k]


@njit(cache=True)
def lu_factor(A, n, piv):
    """In-place LU with partial pivoting of A[:n, :n]; False if a pivot is exactly zero."""
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                p = i
        piv[k] = p
        if big == 0.0:
            return False
        if p != k:
            for j in range(n):
                t = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = t
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            f = A[i, k] * inv
            A[i, k] = f
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
    return True


@njit(cache=True)
def lu_solve(A, n, piv, b):
    """Solve with the factors of :func:`lu_factor`, overwriting b[:n]."""
    for k in range(n):
        p = piv[k]
        if p != k:
            t = b[k]
            b[k] = b[p]
            b[p] = t
    for i in range(n):
        acc = b[i]
        for j in range(i):
            acc -= A[i, j] * b[j]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= A[i, j] * b[j]
        b[i] = acc / A[i, i]


@njit(cache=True)
def gram_solve(W, n, m, free, rhs, G, piv, lam):
    """lam = (W_F W_F^T)^-1 rhs over the free columns (``free[i] != 0``); False when W_F is
    numerically rank-deficient (:data:`GRAM_PIVOT_RTOL`, :data:`GRAM_RESIDUAL_RTOL`)."""
    for a in range(n):
        for b in range(a, n):
            acc = 0.0
            for i in range(m):
                if free[i]:
                    acc += W[a, i] * W[b, i]
            G[a, b] = acc
            G[b, a] = acc
    big = 0.0
    for a in range(n):
        if G[a, a] > big:
            big = G[a, a]
    if not lu_factor(G, n, piv):
        return False
    for a in range(n):
        if abs(G[a, a]) <= GRAM_PIVOT_RTOL * big:
            return False
    for a in range(n):
        lam[a] = rhs[a]
    lu_solve(G, n, piv, lam)
    scale = 1.0
    for a in range(n):
        scale = max(scale, abs(rhs[a]))
    for a in range(n):
        acc = -rhs[a]
        for b in range(n):
            g = 0.0
            for i in range(m):
                if free[i]:
                    g += W[a, i] * W[b, i]
            acc += g * lam[b]
        if abs(acc) > GRAM_RESIDUAL_RTOL * scale:
            return False
    return True
