"""The elastic catenary (Irvine, *Cable Structures*, 1981, section 2.2), vectorised.

One cable hangs in a vertical plane from its exit point A (on the frame) to its anchor B
(on the platform). Coordinates in that plane: ``x`` horizontal from A towards B (so
``x >= 0``), ``z`` up (against gravity). The cable has unstretched length ``L0`` (m),
weight per unstretched length ``w = rho g`` (N/m) and axial stiffness ``EA`` (N); the
material coordinate ``s`` runs from A (``s = 0``) to B (``s = L0``).

The force that the platform exerts on the cable at B is ``(H, V)``: ``H > 0`` horizontal
(from A towards B), ``V`` vertical (up). It is the cable's tension vector at B, tangent to
the cable, so the cable pulls the platform with ``-(H, V)``. With ``c = w L0`` (the
cable's weight), the tension vector at a material point is ``(H, V - w (L0 - s))``, at A
``(H, V - c)``; the tension at B is ``T_B = sqrt(H^2 + V^2)``, at A
``T_A = sqrt(H^2 + (V - c)^2)``. The spans (the position of B relative to A) are
(Irvine eqs. 2.21-2.22; Kozak, Zhou and Wang 2006, eq. 5)::

    x = H L0 / EA + (H / w) [asinh(V / H) - asinh((V - c) / H)]
    z = V L0 / EA - c L0 / (2 EA) + (T_B - T_A) / w

and a point along the cable is the same formula for the part of length ``s`` from A with
the force ``(H, V - w (L0 - s))`` at its end (:func:`catenary_shape`).

Numerics: the differences are evaluated in forms without cancellation
(``asinh a - asinh b = asinh((a - b)(a + b) / (a sqrt(1 + b^2) + b sqrt(1 + a^2)))`` when a
and b have one sign, ``T_B - T_A = c (2 V - c) / (T_B + T_A)``), so that ``w -> 0`` is the
straight elastic cable exactly (``w = 0`` is allowed) and ``EA = inf`` the inextensible
catenary. Every function works over leading batch axes (NumPy broadcasting).

Statuses (:class:`cablekit.kernels.status.Status`) of the solves: ``ok``; ``infeasible``
(no catenary with positive tension joins the ends: an inextensible cable shorter than the
chord, a weightless cable longer than it, ``L0 <= 0``); ``degenerate`` (the ends coincide);
``not-converged`` (Newton's iteration limit; the residual says how far it got);
``non-finite``. Solutions are never NaN: where a solve fails, ``H = V = 0`` (or the last
iterate for ``not-converged``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .status import Status

__all__ = [
    "CatenarySolution",
    "catenary_spans",
    "catenary_jacobian",
    "catenary_length_derivatives",
    "catenary_end_tensions",
    "catenary_shape",
    "catenary_sag",
    "solve_catenary",
    "solve_catenary_for_tension",
    "SPAN_RTOL",
]

SPAN_RTOL = 1e-12
"""Newton stops when both span residuals are within this fraction of the cable's scale
(``max(L0, chord)``) (m/m): far below any geometric tolerance, well above round-off of
the closed forms (about 1e-15 relative)."""

MAX_ITERATIONS = 60
"""Newton iterations at most (converged runs take 3 to 10 from the starting values)."""


_THETA_MAX = 0.5 * np.pi * (1.0 - 1e-10)
"""Largest angle of the tension at B above or below the horizontal: H stays positive."""


def _arrays(*a):
    out = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in a))
    return [np.array(v, dtype=float) for v in out]


def _compliance(EA, L0):
    """``L0 / EA`` with ``EA = inf`` the inextensible cable (0)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.isinf(EA), 0.0, L0 / EA)


def _asinh_difference_over(H, V, c):
    """``(H / c) [asinh(V / H) - asinh((V - c) / H)]`` for ``H > 0``, ``c >= 0``, without
    cancellation; its limit at ``c = 0`` is ``H / T_B`` (the straight cable's cosine)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        a = V / H
        b = (V - c) / H
        sa = np.sqrt(1.0 + a * a)
        sb = np.sqrt(1.0 + b * b)
        # One sign: asinh a - asinh b = asinh(t), t = (c / H) q, q = |a + b| / den > 0.
        den = np.abs(a) * sb + np.abs(b) * sa
        q = np.where(den > 0, np.abs(a + b) / np.where(den > 0, den, 1.0), 1.0)
        t = (c / H) * q
        small = np.abs(t) < 1e-4
        phi = np.where(small, 1.0 - t * t / 6.0, np.arcsinh(t) / np.where(small, 1.0, t))
        # Opposite signs (a > 0 > b, so c > 0): no cancellation in the plain difference.
        plain = (np.arcsinh(a) - np.arcsinh(b)) * H / np.where(c > 0, c, 1.0)
        return np.where(a * b >= 0.0, q * phi, plain)


def catenary_spans(H, V, L0, w, EA):
    """Horizontal and vertical spans of an elastic catenary from its end forces.

    Parameters
    ----------
    H : array_like, shape (...)
        Horizontal force at the anchor end B (N), > 0.
    V : array_like, shape (...)
        Vertical force at B (N), up positive.
    L0 : array_like, shape (...)
        Unstretched length (m).
    w : array_like, shape (...)
        Weight per unstretched length (N/m), >= 0.
    EA : array_like, shape (...)
        Axial stiffness (N); ``inf``: inextensible.

    Returns
    -------
    x, z : ndarray, shape (...)
        Position of B relative to A, horizontal (towards B) and up (m).
    """
    H, V, L0, w, EA = _arrays(H, V, L0, w, EA)
    c = w * L0
    k = _compliance(EA, L0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        TB = np.hypot(H, V)
        TA = np.hypot(H, V - c)
        x = H * k + L0 * _asinh_difference_over(H, V, c)
        z = V * k - 0.5 * c * k + L0 * (2.0 * V - c) / (TB + TA)
    return x, z


def catenary_end_tensions(H, V, L0, w):
    """Tensions at the exit end A and at the anchor end B.

    Parameters
    ----------
    H, V : array_like, shape (...)
        Forces at B (N), as :func:`catenary_spans`.
    L0 : array_like, shape (...)
        Unstretched length (m).
    w : array_like, shape (...)
        Weight per unstretched length (N/m).

    Returns
    -------
    T_A, T_B : ndarray, shape (...)
        ``sqrt(H^2 + (V - w L0)^2)`` and ``sqrt(H^2 + V^2)`` (N).
    """
    H, V, L0, w = _arrays(H, V, L0, w)
    return np.hypot(H, V - w * L0), np.hypot(H, V)


def _partials(H, V, L0, w, EA):
    """Spans and their partial derivatives in H, V and L0, without cancellation."""
    c = w * L0
    k = _compliance(EA, L0)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        TB = np.hypot(H, V)
        TA = np.hypot(H, V - c)
        S = TA + TB
        f = _asinh_difference_over(H, V, c)
        x = H * k + L0 * f
        z = V * k - 0.5 * c * k + L0 * (2.0 * V - c) / S
        # (1/w)(V/T_B - (V-c)/T_A) = L0 [T_B - V (2V - c) / S] / (T_A T_B)
        g = L0 * (TB - V * (2.0 * V - c) / S) / (TA * TB)
        # (1/w)(H/T_B - H/T_A) = -H L0 (2V - c) / (T_A T_B S)
        h = -H * L0 * (2.0 * V - c) / (TA * TB * S)
        inv_ea = np.where(np.isinf(EA), 0.0, 1.0 / EA)
        dx_dH = k + L0 * f / H - g
        dx_dV = h
        dz_dH = h
        dz_dV = k + g
        dx_dL = H * inv_ea + H / TA
        dz_dL = (V - c) * inv_ea + (V - c) / TA
    return x, z, dx_dH, dx_dV, dz_dH, dz_dV, dx_dL, dz_dL


def catenary_jacobian(H, V, L0, w, EA) -> np.ndarray:
    """Analytic Jacobian of the spans in the end forces, ``d(x, z) / d(H, V)``.

    Parameters
    ----------
    H, V, L0, w, EA : array_like, shape (...)
        As :func:`catenary_spans`.

    Returns
    -------
    ndarray, shape (..., 2, 2)
        ``[[dx/dH, dx/dV], [dz/dH, dz/dV]]`` (m/N); symmetric (the spans derive from a
        complementary energy).
    """
    _, _, a, b, c, d, _, _ = _partials(*_arrays(H, V, L0, w, EA))
    return np.stack([np.stack([a, b], -1), np.stack([c, d], -1)], -2)


def catenary_length_derivatives(H, V, L0, w, EA):
    """Derivatives of the spans in the unstretched length at fixed end forces.

    Parameters
    ----------
    H, V, L0, w, EA : array_like, shape (...)
        As :func:`catenary_spans`.

    Returns
    -------
    dx_dL0, dz_dL0 : ndarray, shape (...)
        ``H / EA + H / T_A`` and ``(V - w L0) (1 / EA + 1 / T_A)`` (m/m).
    """
    out = _partials(*_arrays(H, V, L0, w, EA))
    return out[6], out[7]


def catenary_shape(H, V, L0, w, EA, n: int = 51):
    """Points along a catenary, from A to B.

    Parameters
    ----------
    H, V, L0, w, EA : array_like, shape (...)
        As :func:`catenary_spans`.
    n : int
        Points per cable (>= 2), evenly spaced in the material coordinate.

    Returns
    -------
    s, x, z : ndarray, shape (..., n)
        Material coordinate from A (m) and the points' spans from A (m).
    """
    if int(n) < 2:
        raise ValueError(f"n: expected at least 2 points, got {n}")
    H, V, L0, w, EA = _arrays(H, V, L0, w, EA)
    frac = np.linspace(0.0, 1.0, int(n))
    s = L0[..., None] * frac
    # The part of the cable from A to s: length s, end force (H, V - w (L0 - s)).
    x, z = catenary_spans(
        H[..., None],
        V[..., None] - w[..., None] * (L0[..., None] - s),
        s,
        w[..., None],
        EA[..., None] * np.ones_like(frac),
    )
    x = np.where(s > 0, x, 0.0)
    z = np.where(s > 0, z, 0.0)
    return s, x, z


def catenary_sag(H, V, L0, w, EA):
    """The sag of a catenary: its largest vertical distance below the chord from A to B.

    The cable is convex (it hangs), so the distance is largest at the material point where
    the cable runs parallel to the chord, its tension ``(H, V - w (L0 - s))`` along
    ``(x, z)``: ``s* = L0 - (V - H z / x) / w``, clipped to the cable (a cable whose tangent
    never runs parallel to the chord has no sag, 0). A weightless or vertical cable has none.

    Parameters
    ----------
    H, V, L0, w, EA : array_like, shape (...)
        As :func:`catenary_spans`.

    Returns
    -------
    sag : ndarray, shape (...)
        ``z x(s*) / x - z(s*)`` (m), >= 0, with ``x, z`` the spans of B and ``x(s*), z(s*)``
        those of the point s*.
    s : ndarray, shape (...)
        The material coordinate s* of the deepest point from A (m).
    """
    H, V, L0, w, EA = _arrays(H, V, L0, w, EA)
    x, z = catenary_spans(H, V, L0, w, EA)
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = z / x
        s = L0 - (V - H * slope) / w
    ok = (w > 0) & (x > 0) & (H > 0) & np.isfinite(s)
    s = np.where(ok, np.clip(np.where(ok, s, 0.0), 0.0, L0), 0.0)
    xs, zs = catenary_spans(H, V - w * (L0 - s), s, w, EA)
    with np.errstate(invalid="ignore"):
        sag = np.where(ok & (s > 0), slope * xs - zs, 0.0)
    return np.maximum(sag, 0.0), s


@dataclass(frozen=True)
class CatenarySolution:
    """End forces of catenaries found from their spans (batch shape ``...``).

    Attributes
    ----------
    H, V : ndarray (...)
        Horizontal and vertical force at the anchor end B (N); 0 where no solution.
    L0 : ndarray (...)
        Unstretched length (m): given (:func:`solve_catenary`) or found
        (:func:`solve_catenary_for_tension`).
    status : ndarray (...) of int8
        :class:`~cablekit.kernels.status.Status` codes (module docstring).
    residual : ndarray (...)
        Largest span error |x(H, V, L0) - x|, |z(...) - z| (m).
    iterations : ndarray (...) of int
    """

    H: np.ndarray
    V: np.ndarray
    L0: np.ndarray
    status: np.ndarray
    residual: np.ndarray
    iterations: np.ndarray


def _vertical(z, L0, w, EA):
    """``V`` of a vertical cable (``H = 0``) from its vertical span; z is monotone in V."""
    c = w * L0
    k = _compliance(EA, L0)
    k0 = 0.5 * c * k
    z_low, z_high = -L0 - k0, c * k - k0 + L0  # z at V = 0 and at V = c
    with np.errstate(divide="ignore", invalid="ignore"):
        above = (z + k0 - L0) / k  # V >= c: the whole cable pulled upwards
        below = (z + k0 + L0) / k  # V <= 0: the whole cable hanging down to B
        middle = (z + k0 + L0) / (k + 2.0 * L0 / np.where(c > 0, c, np.inf))
    V = np.where(z >= z_high, above, np.where(z <= z_low, below, middle))
    ok = np.isfinite(V) & ((z >= z_high) | (z <= z_low) | (c > 0))
    ok &= ~((k == 0) & ((z > z_high) | (z < z_low)))
    return np.where(ok, V, 0.0), ok


def _start(x, z, L0, w, EA):
    """Starting forces (Peyrot and Goulois 1979 for a slack cable; the straight elastic
    cable plus half its weight at B for a taut one)."""
    chord = np.hypot(x, z)
    c = w * L0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        slack = L0 * L0 > chord * chord
        lam = np.where(
            slack & (x > 0),
            np.sqrt(np.maximum(3.0 * ((L0 * L0 - z * z) / (x * x) - 1.0), 0.0)),
            0.2,
        )
        lam = np.clip(lam, 0.2, 1e6)
        H_p = np.abs(w * x / (2.0 * lam))
        V_p = 0.5 * w * (z / np.tanh(lam) + L0)
        stretch = np.where(np.isinf(EA), 0.0, EA * (chord / L0 - 1.0))
        T = np.maximum(stretch, 0.0)
        H_t = T * x / np.where(chord > 0, chord, 1.0)
        V_t = T * z / np.where(chord > 0, chord, 1.0) + 0.5 * c
        H0 = np.where(slack, H_p, np.maximum(H_t, H_p))
        V0 = np.where(slack, V_p, np.where(H_t >= H_p, V_t, V_p))
    # A floor on H: the iteration needs H > 0 (a small start recovers within a few steps).
    H0 = np.where(np.isfinite(H0) & (H0 > 0), H0, np.maximum(c, 1e-9))
    V0 = np.where(np.isfinite(V0), V0, 0.5 * c)
    return H0, V0


def solve_catenary(x, z, L0, w, EA, *, max_iterations: int = MAX_ITERATIONS) -> CatenarySolution:
    """End forces ``(H, V)`` of elastic catenaries from their spans (Newton's method).

    Parameters
    ----------
    x : array_like, shape (...)
        Horizontal span from A to B (m), >= 0.
    z : array_like, shape (...)
        Vertical span, up (m).
    L0, w, EA : array_like, shape (...)
        As :func:`catenary_spans`.
    max_iterations : int

    Returns
    -------
    CatenarySolution
        A damped Newton iteration on the two spans with the analytic Jacobian, from the
        starting values of :func:`_start`, with the step halved until the residual falls
        and ``H`` stays positive. A vertical cable (``x`` below round-off of the scale) is
        solved in closed form with ``H = 0``.
    """
    x, z, L0, w, EA = _arrays(x, z, L0, w, EA)
    shape = x.shape
    x, z, L0, w, EA = (a.reshape(-1) for a in (x, z, L0, w, EA))
    N = x.size
    H = np.zeros(N)
    V = np.zeros(N)
    status = np.full(N, int(Status.OK), dtype=np.int8)
    residual = np.zeros(N)
    iters = np.zeros(N, dtype=int)
    chord = np.hypot(x, z)
    scale = np.maximum(L0, chord)
    finite = np.isfinite(x) & np.isfinite(z) & np.isfinite(L0) & np.isfinite(w) & ~np.isnan(EA)
    status[~finite] = Status.NON_FINITE
    bad_input = finite & ((L0 <= 0) | (w < 0) | (EA <= 0) | (x < 0))
    status[bad_input] = Status.INFEASIBLE
    todo = finite & ~bad_input
    degenerate = todo & (chord <= 1e-14 * np.maximum(L0, 1e-300))
    status[degenerate] = Status.DEGENERATE
    todo &= ~degenerate
    vertical = todo & (x <= 1e-13 * scale)
    if vertical.any():
        Vv, ok = _vertical(z[vertical], L0[vertical], w[vertical], EA[vertical])
        V[vertical] = Vv
        status[vertical] = np.where(ok, Status.OK, Status.INFEASIBLE)
    todo &= ~vertical
    # No solution: an inextensible cable shorter than its chord; a weightless one longer.
    short = todo & np.isinf(EA) & (L0 <= chord)
    loose = todo & (w == 0) & (L0 >= chord)
    status[short | loose] = Status.INFEASIBLE
    todo &= ~(short | loose)
    if todo.any():
        i = np.flatnonzero(todo)
        h, v, r, it, conv = _newton(x[i], z[i], L0[i], w[i], EA[i], scale[i], max_iterations)
        H[i], V[i], residual[i], iters[i] = h, v, r, it
        status[i] = np.where(conv, Status.OK, Status.NOT_CONVERGED)
        lost = ~np.isfinite(h) | ~np.isfinite(v)
        status[i[lost]] = Status.NON_FINITE
        H[i[lost]] = V[i[lost]] = residual[i[lost]] = 0.0
    failed = (status != Status.OK) & (status != Status.NOT_CONVERGED)
    H[failed] = V[failed] = 0.0
    return CatenarySolution(
        H=H.reshape(shape),
        V=V.reshape(shape),
        L0=L0.reshape(shape),
        status=status.reshape(shape),
        residual=residual.reshape(shape),
        iterations=iters.reshape(shape),
    )


def _newton(x, z, L0, w, EA, scale, max_iterations):
    H, V = _start(x, z, L0, w, EA)
    tol = SPAN_RTOL * scale
    it = np.zeros(x.size, dtype=int)

    ex, ez = catenary_spans(H, V, L0, w, EA)
    ex, ez = ex - x, ez - z
    r = np.maximum(np.abs(ex), np.abs(ez))
    active = ~(r <= tol)
    for _ in range(max_iterations):
        if not active.any():
            break
        a = np.flatnonzero(active)
        _, _, J11, J12, J21, J22, _, _ = _partials(H[a], V[a], L0[a], w[a], EA[a])
        det = J11 * J22 - J12 * J21
        with np.errstate(divide="ignore", invalid="ignore"):
            dH = -(J22 * ex[a] - J12 * ez[a]) / det
            dV = -(-J21 * ex[a] + J11 * ez[a]) / det
        dH = np.where(np.isfinite(dH), dH, 0.0)
        dV = np.where(np.isfinite(dV), dV, 0.0)
        step = np.ones(a.size)
        # H stays positive: at most a tenfold fall per step.
        neg = H[a] + dH < 0.1 * H[a]
        step[neg] = 0.9 * H[a][neg] / np.abs(dH[neg])
        r_old = r[a]
        for _ in range(30):
            Hn = H[a] + step * dH
            Vn = V[a] + step * dV
            xs, zs = catenary_spans(Hn, Vn, L0[a], w[a], EA[a])
            rn = np.maximum(np.abs(xs - x[a]), np.abs(zs - z[a]))
            worse = ~(rn < r_old) & ~(rn <= tol[a])
            if not worse.any():
                break
            step = np.where(worse, 0.5 * step, step)
        stuck = ~(rn < r_old) & ~(rn <= tol[a])
        Hn = np.where(stuck, H[a], Hn)
        Vn = np.where(stuck, V[a], Vn)
        rn = np.where(stuck, r_old, rn)
        H[a], V[a] = Hn, Vn
        ex[a], ez[a] = xs - x[a], zs - z[a]
        r[a] = rn
        it[a] += 1
        done = rn <= tol[a]
        active[a[done | stuck]] = False
    return H, V, r, it, r <= tol


def solve_catenary_for_tension(
    x, z, T, w, EA, *, max_iterations: int = MAX_ITERATIONS
) -> CatenarySolution:
    """Unstretched length and end forces of catenaries with a given tension at B.

    Inverse kinematics with sag: the cable that joins A and B with the tension ``T`` at the
    anchor end. Unknowns the angle theta of the tension at B above the horizontal and
    ``L0``; ``H = T cos theta``, ``V = T sin theta``; Newton's method on the spans with
    the analytic derivatives, from the straight elastic cable with half its weight added at
    B (the parabolic sag).

    Parameters
    ----------
    x, z : array_like, shape (...)
        Spans from A to B (m), ``x >= 0``.
    T : array_like, shape (...)
        Tension at B (N), > 0.
    w, EA : array_like, shape (...)
        As :func:`catenary_spans`.
    max_iterations : int

    Returns
    -------
    CatenarySolution
        ``L0`` the unstretched length (0 where no solution).
    """
    x, z, T, w, EA = _arrays(x, z, T, w, EA)
    shape = x.shape
    x, z, T, w, EA = (a.reshape(-1) for a in (x, z, T, w, EA))
    N = x.size
    chord = np.hypot(x, z)
    status = np.full(N, int(Status.OK), dtype=np.int8)
    finite = np.isfinite(x) & np.isfinite(z) & np.isfinite(T) & np.isfinite(w) & ~np.isnan(EA)
    status[~finite] = Status.NON_FINITE
    bad = finite & ((T <= 0) | (w < 0) | (EA <= 0) | (x < 0))
    status[bad] = Status.INFEASIBLE
    todo = finite & ~bad
    degenerate = todo & (chord <= 1e-300)
    status[degenerate] = Status.DEGENERATE
    todo &= ~degenerate
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        stretch = np.where(np.isinf(EA), 1.0, 1.0 + T / EA)
        L0 = np.where(todo, chord / stretch, 0.0)
        sin_c = z / np.where(chord > 0, chord, 1.0)
        Vs = np.clip(T * sin_c + 0.5 * w * L0, -0.999 * T, 0.999 * T)
        theta = np.arcsin(np.where(T > 0, Vs / np.where(T > 0, T, 1.0), 0.0))
    theta = np.where(np.isfinite(theta), theta, 0.0)
    residual = np.zeros(N)
    iters = np.zeros(N, dtype=int)
    tol = SPAN_RTOL * np.maximum(chord, 1e-300)
    a_all = np.flatnonzero(todo)

    def err(th, L, a):
        xs, zs = catenary_spans(T[a] * np.cos(th), T[a] * np.sin(th), L, w[a], EA[a])
        return xs - x[a], zs - z[a]

    if a_all.size:
        ex, ez = err(theta[a_all], L0[a_all], a_all)
        residual[a_all] = np.maximum(np.abs(ex), np.abs(ez))
    active = todo & ~(residual <= tol)
    for _ in range(max_iterations):
        if not active.any():
            break
        a = np.flatnonzero(active)
        th, L = theta[a], L0[a]
        H, V = T[a] * np.cos(th), T[a] * np.sin(th)
        _, _, xH, xV, zH, zV, xL, zL = _partials(H, V, L, w[a], EA[a])
        ex, ez = err(th, L, a)
        # d/dtheta = -V d/dH + H d/dV
        A11, A12 = -V * xH + H * xV, xL
        A21, A22 = -V * zH + H * zV, zL
        det = A11 * A22 - A12 * A21
        with np.errstate(divide="ignore", invalid="ignore"):
            dth = -(A22 * ex - A12 * ez) / det
            dL = -(-A21 * ex + A11 * ez) / det
        dth = np.where(np.isfinite(dth), dth, 0.0)
        dL = np.where(np.isfinite(dL), dL, 0.0)
        # Keep theta inside (-pi/2, pi/2) and L0 positive.
        step = np.ones(a.size)
        lim_th = np.abs(dth) > 0.5
        step[lim_th] = 0.5 / np.abs(dth[lim_th])
        shrink = L + step * dL < 0.5 * L
        step[shrink] = np.minimum(step[shrink], 0.5 * L[shrink] / np.abs(dL[shrink]))
        r_old = residual[a]
        for _ in range(30):
            thn = np.clip(th + step * dth, -_THETA_MAX, _THETA_MAX)
            Ln = L + step * dL
            exn, ezn = err(thn, Ln, a)
            rn = np.maximum(np.abs(exn), np.abs(ezn))
            worse = ~(rn < r_old) & ~(rn <= tol[a])
            if not worse.any():
                break
            step = np.where(worse, 0.5 * step, step)
        stuck = ~(rn < r_old) & ~(rn <= tol[a])
        theta[a] = np.where(stuck, th, thn)
        L0[a] = np.where(stuck, L, Ln)
        residual[a] = np.where(stuck, r_old, rn)
        iters[a] += 1
        active[a[(rn <= tol[a]) | stuck]] = False
    conv = residual <= tol
    status[todo & ~conv] = Status.NOT_CONVERGED
    H = np.where(todo, T * np.cos(theta), 0.0)
    V = np.where(todo, T * np.sin(theta), 0.0)
    lost = todo & ~(np.isfinite(H) & np.isfinite(V) & np.isfinite(L0))
    status[lost] = Status.NON_FINITE
    H[lost] = V[lost] = L0[lost] = residual[lost] = 0.0
    return CatenarySolution(
        H=H.reshape(shape),
        V=V.reshape(shape),
        L0=L0.reshape(shape),
        status=status.reshape(shape),
        residual=residual.reshape(shape),
        iterations=iters.reshape(shape),
    )
