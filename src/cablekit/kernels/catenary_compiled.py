"""Compiled twin of :func:`cablekit.kernels.catenary.solve_catenary_for_tension`.

The same closed forms without cancellation, the same starting values and the same damped
Newton iteration on (theta, L0), one cable at a time in a sequential ``nogil`` loop; the
hot step of the catenary statics' fixed point (every iteration solves every cable of every
pose). The test suite checks it against the NumPy reference on random cables.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .catenary import _THETA_MAX, MAX_ITERATIONS, SPAN_RTOL
from .status import Status

__all__ = ["solve_for_tension_batch"]

_OK = int(Status.OK)
_INFEASIBLE = int(Status.INFEASIBLE)
_DEGENERATE = int(Status.DEGENERATE)
_NOT_CONVERGED = int(Status.NOT_CONVERGED)
_NON_FINITE = int(Status.NON_FINITE)


@njit(cache=True, nogil=True)
def _f(H, V, c):
    """(H / c)[asinh(V / H) - asinh((V - c) / H)] (see catenary._asinh_difference_over)."""
    a = V / H
    b = (V - c) / H
    if a * b >= 0.0:
        sa = math.sqrt(1.0 + a * a)
        sb = math.sqrt(1.0 + b * b)
        den = abs(a) * sb + abs(b) * sa
        q = abs(a + b) / den if den > 0.0 else 1.0
        t = (c / H) * q
        if abs(t) < 1e-4:
            return q * (1.0 - t * t / 6.0)
        return q * math.asinh(t) / t
    return (math.asinh(a) - math.asinh(b)) * H / c


@njit(cache=True, nogil=True)
def _partials(H, V, L0, w, EA):
    c = w * L0
    if math.isinf(EA):
        k = 0.0
        inv = 0.0
    else:
        k = L0 / EA
        inv = 1.0 / EA
    TB = math.hypot(H, V)
    TA = math.hypot(H, V - c)
    S = TA + TB
    f = _f(H, V, c)
    x = H * k + L0 * f
    z = V * k - 0.5 * c * k + L0 * (2.0 * V - c) / S
    g = L0 * (TB - V * (2.0 * V - c) / S) / (TA * TB)
    h = -H * L0 * (2.0 * V - c) / (TA * TB * S)
    return (x, z, k + L0 * f / H - g, h, h, k + g, H * inv + H / TA, (V - c) * inv + (V - c) / TA)


@njit(cache=True, nogil=True)
def _spans(H, V, L0, w, EA):
    c = w * L0
    k = 0.0 if math.isinf(EA) else L0 / EA
    TB = math.hypot(H, V)
    TA = math.hypot(H, V - c)
    return H * k + L0 * _f(H, V, c), V * k - 0.5 * c * k + L0 * (2.0 * V - c) / (TB + TA)


@njit(cache=True, nogil=True)
def _solve_one(x, z, T, w, EA, max_iterations, out):
    """One cable; ``out`` = [H, V, L0, status, residual, iterations]."""
    out[0] = out[1] = out[2] = out[4] = out[5] = 0.0
    finite = (
        math.isfinite(x)
        and math.isfinite(z)
        and math.isfinite(T)
        and math.isfinite(w)
        and not math.isnan(EA)
    )
    if not finite:
        out[3] = _NON_FINITE
        return
    if T <= 0.0 or w < 0.0 or EA <= 0.0 or x < 0.0:
        out[3] = _INFEASIBLE
        return
    chord = math.hypot(x, z)
    if chord <= 1e-300:
        out[3] = _DEGENERATE
        return
    stretch = 1.0 if math.isinf(EA) else 1.0 + T / EA
    L = chord / stretch
    Vs = T * (z / chord) + 0.5 * w * L
    Vs = min(max(Vs, -0.999 * T), 0.999 * T)
    th = math.asin(Vs / T)
    tol = SPAN_RTOL * chord
    xs, zs = _spans(T * math.cos(th), T * math.sin(th), L, w, EA)
    r = max(abs(xs - x), abs(zs - z))
    it = 0
    while r > tol and it < max_iterations:
        H = T * math.cos(th)
        V = T * math.sin(th)
        xs, zs, xH, xV, zH, zV, xL, zL = _partials(H, V, L, w, EA)
        ex, ez = xs - x, zs - z
        A11, A12 = -V * xH + H * xV, xL
        A21, A22 = -V * zH + H * zV, zL
        det = A11 * A22 - A12 * A21
        dth = -(A22 * ex - A12 * ez) / det
        dL = -(-A21 * ex + A11 * ez) / det
        if not math.isfinite(dth):
            dth = 0.0
        if not math.isfinite(dL):
            dL = 0.0
        step = 1.0
        if abs(dth) > 0.5:
            step = 0.5 / abs(dth)
        if L + step * dL < 0.5 * L:
            step = min(step, 0.5 * L / abs(dL))
        thn, Ln, rn = th, L, r
        for _ in range(30):
            thn = min(max(th + step * dth, -_THETA_MAX), _THETA_MAX)
            Ln = L + step * dL
            xs, zs = _spans(T * math.cos(thn), T * math.sin(thn), Ln, w, EA)
            rn = max(abs(xs - x), abs(zs - z))
            if rn < r or rn <= tol:
                break
            step *= 0.5
        it += 1
        if not (rn < r or rn <= tol):
            break  # stuck: keep the last iterate
        th, L, r = thn, Ln, rn
    H = T * math.cos(th)
    V = T * math.sin(th)
    if not (math.isfinite(H) and math.isfinite(V) and math.isfinite(L)):
        out[3] = _NON_FINITE
        return
    out[0], out[1], out[2], out[4], out[5] = H, V, L, r, it
    out[3] = _OK if r <= tol else _NOT_CONVERGED


@njit(cache=True, nogil=True)
def _batch(x, z, T, w, EA, max_iterations, out):
    for i in range(x.size):
        _solve_one(x[i], z[i], T[i], w[i], EA[i], max_iterations, out[i])


def solve_for_tension_batch(x, z, T, w, EA, max_iterations: int = MAX_ITERATIONS):
    """The compiled solve over flat arrays (N,) each.

    Parameters
    ----------
    x, z : ndarray, shape (N,)
        Spans from A to B (m).
    T : ndarray, shape (N,)
        Tension at B (N).
    w : ndarray, shape (N,)
        Weight per unstretched length (N/m).
    EA : ndarray, shape (N,)
        Axial stiffness (N), inf: inextensible.
    max_iterations : int

    Returns
    -------
    H, V, L0 : ndarray (N,)
        N, N, m.
    status : ndarray (N,) of int8
    residual : ndarray (N,)
        m.
    iterations : ndarray (N,) of int
    """
    args = [np.ascontiguousarray(np.asarray(a, dtype=float).reshape(-1)) for a in (x, z, T, w, EA)]
    out = np.empty((args[0].size, 6))
    _batch(*args, int(max_iterations), out)
    return (
        out[:, 0],
        out[:, 1],
        out[:, 2],
        out[:, 3].astype(np.int8),
        out[:, 4],
        out[:, 5].astype(int),
    )
