"""Compiled twins of :func:`cablekit.kernels.catenary.solve_catenary_for_tension` and
:func:`cablekit.kernels.catenary.solve_catenary`.

The same closed forms without cancellation, the same starting values and the same damped
Newton iterations (on (theta, L0), and on (H, V)), one cable at a time in a sequential
``nogil`` loop. The first is the hot step of the catenary statics' fixed point (every
iteration solves every cable of every pose); the second, :func:`solve_spans_one`, that of
the elastic simulation with catenary cables (every right-hand side solves every cable),
which can start from a previous solution (``H0 > 0``: the last step's or stage's) and falls
back to the cold start of the reference when that does not converge. The test suite checks
both against the NumPy reference on random cables.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .catenary import _THETA_MAX, MAX_ITERATIONS, SPAN_RTOL
from .status import Status

__all__ = ["solve_for_tension_batch", "solve_spans_one", "solve_spans_batch"]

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


# ------------------------------------------------------------------ spans -> (H, V)
@njit(cache=True, nogil=True)
def _start(x, z, L0, w, EA):
    """Starting forces of :func:`cablekit.kernels.catenary._start`, one cable."""
    chord = math.hypot(x, z)
    c = w * L0
    slack = L0 * L0 > chord * chord
    lam = 0.2
    if slack and x > 0.0:
        lam = math.sqrt(max(3.0 * ((L0 * L0 - z * z) / (x * x) - 1.0), 0.0))
    lam = min(max(lam, 0.2), 1e6)
    H_p = abs(w * x / (2.0 * lam))
    V_p = 0.5 * w * (z / math.tanh(lam) + L0)
    stretch = 0.0 if math.isinf(EA) else EA * (chord / L0 - 1.0)
    T = max(stretch, 0.0)
    inv_chord = 1.0 / chord if chord > 0.0 else 1.0
    H_t = T * x * inv_chord
    V_t = T * z * inv_chord + 0.5 * c
    if slack:
        H0, V0 = H_p, V_p
    elif H_t >= H_p:
        H0, V0 = H_t, V_t
    else:
        H0, V0 = H_p, V_p
    if not (math.isfinite(H0) and H0 > 0.0):
        H0 = max(c, 1e-9)
    if not math.isfinite(V0):
        V0 = 0.5 * c
    return H0, V0


@njit(cache=True, nogil=True)
def _vertical(z, L0, w, EA):
    """``(V, ok)`` of a vertical cable (:func:`cablekit.kernels.catenary._vertical`)."""
    c = w * L0
    k = 0.0 if math.isinf(EA) else L0 / EA
    k0 = 0.5 * c * k
    z_low = -L0 - k0
    z_high = c * k - k0 + L0
    if z >= z_high:
        if k == 0.0:
            return 0.0, False
        return (z + k0 - L0) / k, True
    if z <= z_low:
        if k == 0.0:
            return 0.0, False
        return (z + k0 + L0) / k, True
    if c <= 0.0:
        return 0.0, False
    return (z + k0 + L0) / (k + 2.0 * L0 / c), True


@njit(cache=True, nogil=True)
def _newton_spans(x, z, L0, w, EA, H, V, tol, max_iterations):
    """Damped Newton on the spans from (H, V), as :func:`cablekit.kernels.catenary._newton`.

    Returns H, V, residual, iterations."""
    xs, zs = _spans(H, V, L0, w, EA)
    ex = xs - x
    ez = zs - z
    r = max(abs(ex), abs(ez))
    it = 0
    while not (r <= tol) and it < max_iterations:
        _, _, J11, J12, J21, J22, _, _ = _partials(H, V, L0, w, EA)
        det = J11 * J22 - J12 * J21
        dH = -(J22 * ex - J12 * ez) / det
        dV = -(-J21 * ex + J11 * ez) / det
        if not math.isfinite(dH):
            dH = 0.0
        if not math.isfinite(dV):
            dV = 0.0
        step = 1.0
        if H + dH < 0.1 * H:
            step = 0.9 * H / abs(dH)
        Hn, Vn, rn = H, V, r
        for _ in range(30):
            Hn = H + step * dH
            Vn = V + step * dV
            xs, zs = _spans(Hn, Vn, L0, w, EA)
            rn = max(abs(xs - x), abs(zs - z))
            if rn < r or rn <= tol:
                break
            step *= 0.5
        it += 1
        if not (rn < r or rn <= tol):
            break  # stuck: keep the last iterate
        H, V, r = Hn, Vn, rn
        ex = xs - x
        ez = zs - z
    return H, V, r, it


@njit(cache=True, nogil=True)
def solve_spans_one(x, z, L0, w, EA, H0, V0, max_iterations):
    """End forces of one catenary from its spans (:func:`cablekit.kernels.catenary.solve_catenary`).

    Parameters
    ----------
    x, z, L0, w, EA : float
        Spans (m), unstretched length (m), weight per length (N/m), stiffness (N).
    H0, V0 : float
        A starting point (N), e.g. the previous solution; ``H0 <= 0`` (or not finite): the
        reference's cold start. A warm start that does not converge is retried cold.
    max_iterations : int

    Returns
    -------
    H, V : float
        N (0 where the status is a failure other than ``not-converged``).
    status : int
        :class:`~cablekit.kernels.status.Status` code, as the reference.
    residual : float
        m.
    iterations : int
    """
    finite = (
        math.isfinite(x)
        and math.isfinite(z)
        and math.isfinite(L0)
        and math.isfinite(w)
        and not math.isnan(EA)
    )
    if not finite:
        return 0.0, 0.0, _NON_FINITE, 0.0, 0
    if L0 <= 0.0 or w < 0.0 or EA <= 0.0 or x < 0.0:
        return 0.0, 0.0, _INFEASIBLE, 0.0, 0
    chord = math.hypot(x, z)
    scale = max(L0, chord)
    if chord <= 1e-14 * max(L0, 1e-300):
        return 0.0, 0.0, _DEGENERATE, 0.0, 0
    if x <= 1e-13 * scale:
        V, ok = _vertical(z, L0, w, EA)
        if ok and math.isfinite(V):
            return 0.0, V, _OK, 0.0, 0
        return 0.0, 0.0, _INFEASIBLE, 0.0, 0
    if math.isinf(EA) and L0 <= chord:
        return 0.0, 0.0, _INFEASIBLE, 0.0, 0
    if w == 0.0 and L0 >= chord:
        return 0.0, 0.0, _INFEASIBLE, 0.0, 0
    tol = SPAN_RTOL * scale
    it_warm = 0
    if math.isfinite(H0) and H0 > 0.0 and math.isfinite(V0):
        H, V, r, it_warm = _newton_spans(x, z, L0, w, EA, H0, V0, tol, max_iterations)
        if r <= tol and math.isfinite(H) and math.isfinite(V):
            return H, V, _OK, r, it_warm
    Hs, Vs = _start(x, z, L0, w, EA)
    H, V, r, it = _newton_spans(x, z, L0, w, EA, Hs, Vs, tol, max_iterations)
    if not (math.isfinite(H) and math.isfinite(V)):
        return 0.0, 0.0, _NON_FINITE, 0.0, it + it_warm
    return H, V, (_OK if r <= tol else _NOT_CONVERGED), r, it + it_warm


@njit(cache=True, nogil=True)
def _spans_batch(x, z, L0, w, EA, H0, V0, max_iterations, out):
    for i in range(x.size):
        H, V, st, r, it = solve_spans_one(
            x[i], z[i], L0[i], w[i], EA[i], H0[i], V0[i], max_iterations
        )
        out[i, 0] = H
        out[i, 1] = V
        out[i, 2] = st
        out[i, 3] = r
        out[i, 4] = it


def solve_spans_batch(x, z, L0, w, EA, H0=None, V0=None, max_iterations: int = MAX_ITERATIONS):
    """:func:`solve_spans_one` over flat arrays (N,) each (the test of the compiled twin).

    Parameters
    ----------
    x, z, L0, w, EA : ndarray, shape (N,)
        As :func:`cablekit.kernels.catenary.solve_catenary`.
    H0, V0 : ndarray, shape (N,), optional
        Starting forces (N); default the cold start.
    max_iterations : int

    Returns
    -------
    H, V : ndarray (N,)
        N.
    status : ndarray (N,) of int8
    residual : ndarray (N,)
        m.
    iterations : ndarray (N,) of int
    """
    args = [np.ascontiguousarray(np.asarray(a, dtype=float).reshape(-1)) for a in (x, z, L0, w, EA)]
    n = args[0].size
    h0 = np.zeros(n) if H0 is None else np.ascontiguousarray(np.asarray(H0, float).reshape(-1))
    v0 = np.zeros(n) if V0 is None else np.ascontiguousarray(np.asarray(V0, float).reshape(-1))
    out = np.empty((n, 5))
    _spans_batch(*args, h0, v0, int(max_iterations), out)
    return out[:, 0], out[:, 1], out[:, 2].astype(np.int8), out[:, 3], out[:, 4].astype(int)
