"""The elastic catenary (cablekit.kernels.catenary): Irvine's closed forms, a discretised
chain solved with SciPy, the straight limit, the analytic derivatives and the solves."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from cablekit.kernels.catenary import (
    catenary_end_tensions,
    catenary_jacobian,
    catenary_length_derivatives,
    catenary_shape,
    catenary_spans,
    solve_catenary,
    solve_catenary_for_tension,
)
from cablekit.kernels.status import Status


def _random(rng, n=500):
    H = rng.uniform(1.0, 500.0, n)
    V = rng.uniform(-300.0, 500.0, n)
    L0 = rng.uniform(0.5, 20.0, n)
    w = rng.uniform(0.0, 5.0, n)
    EA = rng.uniform(1e3, 1e6, n)
    return H, V, L0, w, EA


# ------------------------------------------------------------------ Irvine's closed forms


def test_spans_equal_the_textbook_formula(rng):
    # Irvine (1981) eqs. 2.21-2.22 as printed, with the plain asinh difference.
    H, V, L0, w, EA = _random(rng)
    w = np.maximum(w, 0.1)
    c = w * L0
    x_ref = H * L0 / EA + H / w * (np.arcsinh(V / H) - np.arcsinh((V - c) / H))
    z_ref = V * L0 / EA - c * L0 / (2 * EA) + (np.hypot(H, V) - np.hypot(H, V - c)) / w
    x, z = catenary_spans(H, V, L0, w, EA)
    np.testing.assert_allclose(x, x_ref, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(z, z_ref, rtol=1e-10, atol=1e-10)


def test_level_inextensible_catenary_sag_length_and_shape():
    # The common catenary between supports at one height, span l, horizontal tension H:
    # length L = (2H/w) sinh(w l / 2H), sag d = (H/w)(cosh(w l / 2H) - 1), V = w L / 2 at
    # each end, shape z(x) = (H/w)[cosh(w (x - l/2) / H) - cosh(w l / 2H)].
    l, H, w = 12.0, 150.0, 0.064 * 9.81 * 10
    L = 2 * H / w * np.sinh(w * l / (2 * H))
    sag = H / w * (np.cosh(w * l / (2 * H)) - 1)
    sol = solve_catenary(l, 0.0, L, w, np.inf)
    assert sol.status == Status.OK
    assert sol.H == pytest.approx(H, rel=1e-9)
    assert sol.V == pytest.approx(w * L / 2, rel=1e-9)
    s, x, z = catenary_shape(sol.H, sol.V, L, w, np.inf, n=101)
    z_ref = H / w * (np.cosh(w * (x - l / 2) / H) - np.cosh(w * l / (2 * H)))
    np.testing.assert_allclose(z, z_ref, atol=1e-9)
    assert z[50] == pytest.approx(-sag, rel=1e-9)
    assert (x[-1], z[-1]) == pytest.approx((l, 0.0), abs=1e-9)
    TA, TB = catenary_end_tensions(sol.H, sol.V, L, w)
    assert TA == pytest.approx(TB, rel=1e-12)  # symmetric supports
    assert TB == pytest.approx(H * np.cosh(w * l / (2 * H)), rel=1e-9)  # T = H cosh at ends


def test_level_elastic_catenary_span():
    # Irvine eq. 2.27 for level supports: l = H L0 / EA + (2H / w) asinh(w L0 / 2H).
    L0, w, EA, H = 15.0, 2.0, 2.0e4, 80.0
    l = H * L0 / EA + 2 * H / w * np.arcsinh(w * L0 / (2 * H))
    sol = solve_catenary(l, 0.0, L0, w, EA)
    assert sol.status == Status.OK
    assert sol.H == pytest.approx(H, rel=1e-9)
    assert sol.V == pytest.approx(w * L0 / 2, rel=1e-9)


# ------------------------------------------------------------------ a discretised chain


def chain_end_force(A, B, L0, w, EA, n=60):
    """A chain of n elastic segments with lumped weights in equilibrium: (H, V) at B.

    Nodes 0 (at A) .. n (at B); segment k has rest length L0/n and stiffness EA n / L0;
    interior nodes carry w L0 / n each (the end halves go to the supports). Unknowns: the
    interior nodes, at the minimum of the potential energy (elastic plus gravitational),
    found by SciPy's ``minimize`` (``trust-exact``) with the analytic gradient (the nodes'
    force balance) and Hessian, from a parabola of about the cable's length.
    """
    A, B = np.asarray(A, float), np.asarray(B, float)
    rest = L0 / n
    k = EA / rest
    weight = w * L0 / n
    t = np.linspace(0.0, 1.0, n + 1)
    D = np.linalg.norm(B - A)
    sag = np.sqrt(max(3.0 * D * (L0 - D) / 8.0, 0.0))
    start = A + np.outer(t, B - A)
    start[:, 1] -= sag * 4 * t * (1 - t)

    def forces(q):
        P = np.vstack([A, q.reshape(-1, 2), B])
        d = np.diff(P, axis=0)
        ln = np.linalg.norm(d, axis=1)
        f = (k * (1.0 - rest / ln))[:, None] * d  # pull of segment i on node i
        K = k * (1.0 - rest / ln)[:, None, None] * np.eye(2) + (k * rest / ln**3)[
            :, None, None
        ] * np.einsum("ni,nj->nij", d, d)
        return f, K

    def energy(q):
        P = np.vstack([A, q.reshape(-1, 2), B])
        ln = np.linalg.norm(np.diff(P, axis=0), axis=1)
        return 0.5 * k * np.sum((ln - rest) ** 2) + weight * np.sum(P[1:-1, 1])

    def equations(q):
        f, K = forces(q)
        r = f[1:] - f[:-1]
        r[:, 1] -= weight
        J = np.zeros((n - 1, 2, n - 1, 2))
        for i in range(n - 1):  # interior node i + 1, segments i (behind) and i + 1 (ahead)
            J[i, :, i, :] = -K[i] - K[i + 1]
            if i + 1 < n - 1:
                J[i, :, i + 1, :] = K[i + 1]
            if i > 0:
                J[i, :, i - 1, :] = K[i]
        return r.ravel(), J.reshape(2 * (n - 1), 2 * (n - 1))

    sol = minimize(
        energy,
        start[1:-1].ravel(),
        jac=lambda q: -equations(q)[0],
        hess=lambda q: -equations(q)[1],
        method="trust-exact",
        options={"gtol": 1e-9 * max(w * L0, 1.0)},
    )
    f, _ = forces(sol.x)
    # The last segment's tension vector at B, plus half a node's weight carried at B.
    return f[-1, 0], f[-1, 1] + 0.5 * weight, sol


@pytest.mark.parametrize(
    "B, L0, w, EA",
    [
        ((10.0, 3.0), 10.6, 6.0, 5.0e4),  # sagging, B above A
        ((12.0, -4.0), 12.5, 3.0, 1.0e5),  # B below A
        ((8.0, 0.0), 7.99, 0.6, 2.0e5),  # taut, stretched
    ],
)
def test_end_forces_against_a_discretised_chain(B, L0, w, EA):
    H_ch, V_ch, sol = chain_end_force((0.0, 0.0), B, L0, w, EA)
    assert sol.success or np.abs(sol.jac).max() < 1e-6  # the force balance, N
    cat = solve_catenary(B[0], B[1], L0, w, EA)
    assert cat.status == Status.OK
    T = np.hypot(cat.H, cat.V)
    # The lumped chain is second-order accurate in the segment length: at 60 segments it
    # is within 1.1e-4 of the tension for these cables (4e-6 at 200, not run: slow).
    assert abs(H_ch - cat.H) < 2e-4 * T
    assert abs(V_ch - cat.V) < 2e-4 * T


# ------------------------------------------------------------------ limits, derivatives


def test_straight_elastic_cable_is_the_weightless_limit():
    x, z, T, EA = 6.0, 8.0, 400.0, 1e5
    chord = 10.0
    for w in (0.0, 1e-9):
        sol = solve_catenary_for_tension(x, z, T, w, EA)
        assert sol.status == Status.OK
        assert sol.L0 == pytest.approx(chord / (1 + T / EA), rel=1e-12)
        assert (sol.H, sol.V) == pytest.approx((T * 0.6, T * 0.8), rel=1e-9)
    # And rigid: EA -> inf, w -> 0 gives the chord.
    sol = solve_catenary_for_tension(x, z, T, 1e-9, 1e15)
    assert sol.L0 == pytest.approx(chord, rel=1e-11)


def test_jacobian_against_central_differences(rng):
    H, V, L0, w, EA = _random(rng)
    J = catenary_jacobian(H, V, L0, w, EA)
    h = 1e-5 * np.maximum(np.abs(H), 1.0)
    for j, (dH, dV) in enumerate(((1, 0), (0, 1))):
        xp, zp = catenary_spans(H + dH * h, V + dV * h, L0, w, EA)
        xm, zm = catenary_spans(H - dH * h, V - dV * h, L0, w, EA)
        np.testing.assert_allclose(J[..., 0, j], (xp - xm) / (2 * h), rtol=1e-6, atol=1e-10)
        np.testing.assert_allclose(J[..., 1, j], (zp - zm) / (2 * h), rtol=1e-6, atol=1e-10)
    np.testing.assert_allclose(J[..., 0, 1], J[..., 1, 0], rtol=1e-12)
    dxl, dzl = catenary_length_derivatives(H, V, L0, w, EA)
    e = 1e-6 * L0
    xp, zp = catenary_spans(H, V, L0 + e, w, EA)
    xm, zm = catenary_spans(H, V, L0 - e, w, EA)
    np.testing.assert_allclose(dxl, (xp - xm) / (2 * e), rtol=1e-6, atol=1e-10)
    np.testing.assert_allclose(dzl, (zp - zm) / (2 * e), rtol=1e-6, atol=1e-10)


def test_solves_recover_the_forces_and_the_length(rng):
    H, V, L0, w, EA = _random(rng, 2000)
    x, z = catenary_spans(H, V, L0, w, EA)
    sol = solve_catenary(x, z, L0, w, EA)
    assert np.all(sol.status == Status.OK)
    np.testing.assert_allclose(sol.H, H, rtol=1e-7, atol=1e-6)
    np.testing.assert_allclose(sol.V, V, rtol=1e-7, atol=1e-6)
    # Given the tension at B: unique on the taut branch (weight below the tension).
    taut = w * L0 < np.hypot(H, V)
    inv = solve_catenary_for_tension(x[taut], z[taut], np.hypot(H, V)[taut], w[taut], EA[taut])
    assert np.all(inv.status == Status.OK)
    np.testing.assert_allclose(inv.L0, L0[taut], rtol=1e-9)
    np.testing.assert_allclose(inv.H, H[taut], rtol=1e-6, atol=1e-6)


def test_vertical_degenerate_and_impossible_cables_have_statuses_not_nan():
    sol = solve_catenary(
        [0.0, 0.0, 0.0, 3.0, 3.0, 1.0],
        [5.0, -5.0, 0.0, 0.0, 0.0, 1.0],
        [4.0, 4.0, 4.0, 2.0, 4.0, -1.0],
        [1.0, 1.0, 1.0, 1.0, 0.0, 1.0],
        [1e4, 1e4, 1e4, np.inf, 1e4, 1e4],
    )
    labels = [Status(int(c)).label for c in sol.status]
    assert labels == ["ok", "ok", "degenerate", "infeasible", "infeasible", "infeasible"]
    # Vertical: V from the closed form of the hanging cable (H = 0).
    c, k = 4.0, 4.0 / 1e4
    assert sol.V[0] == pytest.approx((5.0 + c * k / 2 - 4.0) / k)
    assert np.isfinite(sol.H).all() and np.isfinite(sol.V).all()
    nc = solve_catenary(10.0, 0.0, 10.5, 5.0, 1e4, max_iterations=1)
    assert nc.status == Status.NOT_CONVERGED and nc.residual > 0 and np.isfinite(nc.H)


def test_compiled_tension_solve_equals_the_numpy_reference(rng):
    from cablekit.kernels.catenary_compiled import solve_for_tension_batch

    H, V, L0, w, EA = _random(rng, 3000)
    EA[:20] = np.inf
    w[20:40] = 0.0
    x, z = catenary_spans(H, V, L0, w, EA)
    T = np.hypot(H, V)
    T[40:45] = [0.0, -1.0, np.nan, 5.0, 5.0]
    x[43], z[43] = 0.0, 0.0  # coincident ends
    ref = solve_catenary_for_tension(x, z, T, w, EA)
    h, v, length, status, residual, iterations = solve_for_tension_batch(x, z, T, w, EA)
    np.testing.assert_array_equal(status, ref.status)
    ok = ref.status == Status.OK
    np.testing.assert_allclose(length[ok], ref.L0[ok], rtol=1e-12)
    np.testing.assert_allclose(h[ok], ref.H[ok], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(v[ok], ref.V[ok], rtol=1e-9, atol=1e-9)
    assert np.isfinite(h).all() and np.isfinite(length).all()


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    H=st.floats(0.5, 2000.0),
    V=st.floats(-1500.0, 2000.0),
    L0=st.floats(0.2, 30.0),
    w=st.floats(0.0, 10.0),
    EA=st.floats(1e3, 1e8),
)
def test_spans_then_solve_is_the_identity(H, V, L0, w, EA):
    # Elastic cables (the inextensible closed forms are tested above): an inextensible,
    # taut, nearly vertical cable can stall Newton above the tolerance (not-converged).
    x, z = catenary_spans(H, V, L0, w, EA)
    sol = solve_catenary(x, z, L0, w, EA)
    assert sol.status == Status.OK
    xs, zs = catenary_spans(sol.H, sol.V, L0, w, EA)
    assert max(abs(xs - x), abs(zs - z)) <= 1e-12 * max(L0, np.hypot(x, z))
    T = np.hypot(H, V)
    assert abs(sol.H - H) <= 1e-6 * T and abs(sol.V - V) <= 1e-6 * T
