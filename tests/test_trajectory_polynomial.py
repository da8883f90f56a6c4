"""Quintic segments, piecewise trajectories and the reference trajectory (design section 9)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cablekit.errors import InputError, ShapeError
from cablekit.trajectory import QuinticSegment, Trajectory, reference_trajectory
from cablekit.trajectory.polynomial import quintic_coefficients

finite = st.floats(-3.0, 3.0, allow_nan=False)
vec4 = st.lists(finite, min_size=4, max_size=4)


@settings(max_examples=60, deadline=None)
@given(
    q0=vec4,
    q1=vec4,
    v0=vec4,
    v1=vec4,
    a0=vec4,
    a1=vec4,
    t0=st.floats(-5, 5),
    h=st.floats(0.1, 20.0),
)
def test_boundary_conditions_hold(q0, q1, v0, v1, a0, a1, t0, h):
    seg = QuinticSegment.from_boundary(
        t0,
        t0 + h,
        q0,
        q1,
        start_velocity=v0,
        end_velocity=v1,
        start_acceleration=a0,
        end_acceleration=a1,
    )
    s = seg.evaluate(np.array([seg.t0, seg.t1]))
    tol = 1e-9 * (1 + h**2)
    np.testing.assert_allclose(s.coordinates, [q0, q1], atol=tol * 10)
    np.testing.assert_allclose(s.coordinate_rates, [v0, v1], atol=tol * 10 / h)
    np.testing.assert_allclose(s.coordinate_accelerations, [a0, a1], atol=tol * 100 / h**2)


def test_rest_to_rest_matches_closed_form():
    # q(s) = q0 + dq (10 s^3 - 15 s^4 + 6 s^5): the classical minimum-jerk profile.
    seg = QuinticSegment.rest_to_rest(2.0, 6.0, [0, 0, 1.0], [0.4, -0.2, 1.4], 0.0, 1.0)
    t = np.linspace(2.0, 6.0, 41)
    s = (t - 2.0) / 4.0
    shape = 10 * s**3 - 15 * s**4 + 6 * s**5
    dshape = (30 * s**2 - 60 * s**3 + 30 * s**4) / 4.0
    ddshape = (60 * s - 180 * s**2 + 120 * s**3) / 16.0
    dq = np.array([0.4, -0.2, 0.4, 1.0])
    out = seg.evaluate(t)
    np.testing.assert_allclose(out.coordinates, [0, 0, 1.0, 0] + shape[:, None] * dq, atol=1e-12)
    np.testing.assert_allclose(out.coordinate_rates, dshape[:, None] * dq, atol=1e-12)
    np.testing.assert_allclose(out.coordinate_accelerations, ddshape[:, None] * dq, atol=1e-12)
    # Peak speed of a rest-to-rest quintic is 15/8 dq / h at mid-time.
    np.testing.assert_allclose(seg.evaluate(4.0).velocity, 15 / 8 * dq[:3] / 4.0, rtol=1e-12)


def test_derivatives_match_finite_differences(rng):
    seg = QuinticSegment.from_boundary(
        0.0,
        3.0,
        rng.normal(size=4),
        rng.normal(size=4),
        start_velocity=rng.normal(size=4),
        end_velocity=rng.normal(size=4),
        start_acceleration=rng.normal(size=4),
        end_acceleration=rng.normal(size=4),
    )
    traj = Trajectory([seg])
    t = rng.uniform(0.01, 2.99, 50)
    h = 1e-5
    a, b, c = traj.evaluate(t - h), traj.evaluate(t), traj.evaluate(t + h)
    np.testing.assert_allclose(
        b.coordinate_rates, (c.coordinates - a.coordinates) / (2 * h), atol=1e-7
    )
    np.testing.assert_allclose(
        b.coordinate_accelerations,
        (c.coordinate_rates - a.coordinate_rates) / (2 * h),
        atol=1e-6,
    )


def test_coefficients_solve_the_boundary_system():
    # Independent derivation: solve the 6x6 system of boundary conditions directly.
    h = 2.5
    q0, q1, v0, v1, a0, a1 = 0.3, -1.2, 0.5, 0.1, -0.7, 2.0
    M = np.array(
        [
            [1, 0, 0, 0, 0, 0],
            [0, 1, 0, 0, 0, 0],
            [0, 0, 2, 0, 0, 0],
            [1, h, h**2, h**3, h**4, h**5],
            [0, 1, 2 * h, 3 * h**2, 4 * h**3, 5 * h**4],
            [0, 0, 2, 6 * h, 12 * h**2, 20 * h**3],
        ]
    )
    expected = np.linalg.solve(M, [q0, v0, a0, q1, v1, a1])
    np.testing.assert_allclose(quintic_coefficients(q0, q1, v0, v1, a0, a1, h), expected)


def test_piecewise_evaluation_picks_the_right_segment():
    s1 = QuinticSegment.rest_to_rest(0, 1, [0, 0, 0], [1, 0, 0])
    s2 = QuinticSegment.rest_to_rest(1, 3, [1, 0, 0], [1, 2, 0], 0.0, 1.0)
    traj = Trajectory([s1, s2])
    t = np.array([0.0, 0.5, 1.0, 2.0, 3.0])
    out = traj.evaluate(t)
    np.testing.assert_allclose(out.position[:, 0], [0, 0.5, 1, 1, 1], atol=1e-12)
    np.testing.assert_allclose(out.position[:, 1], [0, 0, 0, 1, 2], atol=1e-12)
    np.testing.assert_allclose(out.alpha, [0, 0, 0, 0.5, 1], atol=1e-12)
    # Batch equals the loop of scalar evaluations.
    for k, tk in enumerate(t):
        one = traj.evaluate(tk)
        assert one.position.shape == (3,)
        np.testing.assert_allclose(one.position, out.position[k])
    assert traj.duration == 3.0
    assert traj.then(QuinticSegment.rest_to_rest(3, 4, [1, 2, 0], [0, 0, 0], 1.0)).duration == 4


def test_sample_times_at_control_rate():
    traj = reference_trajectory()
    t = traj.sample_times(1000.0)
    assert t.shape == (70001,)
    assert t[0] == 0.0 and t[-1] == 70.0
    np.testing.assert_allclose(np.diff(t), 1e-3, rtol=1e-9)
    # A duration that is not a whole number of periods: uniform, never past the end.
    short = Trajectory([QuinticSegment.rest_to_rest(0, 1.0025, [0, 0, 0], [0, 0, 1])])
    ts = short.sample_times(100.0)
    assert ts[-1] <= 1.0025 and len(ts) == 101


@pytest.mark.parametrize("rate", [0.0, -5.0, float("nan"), float("inf"), "fast"])
def test_bad_rate_is_rejected(rate):
    with pytest.raises(InputError, match="rate"):
        reference_trajectory().sample(rate=rate)


def test_bad_segments_are_rejected():
    with pytest.raises(InputError, match="t1 > t0"):
        QuinticSegment.rest_to_rest(1.0, 1.0, [0, 0, 0], [0, 0, 1])
    with pytest.raises(ShapeError, match=r"expected shape \(4,\)"):
        QuinticSegment.from_boundary(0, 1, [0, 0, 0], [0, 0, 1])
    with pytest.raises(InputError, match="finite"):
        QuinticSegment.from_boundary(0, 1, [0, 0, np.nan, 0], [0, 0, 1, 0])
    s1 = QuinticSegment.rest_to_rest(0, 1, [0, 0, 0], [1, 0, 0])
    with pytest.raises(InputError, match=r"segments\[1\].t0"):
        Trajectory([s1, QuinticSegment.rest_to_rest(2, 3, [1, 0, 0], [0, 0, 0])])
    with pytest.raises(InputError, match=r"segments\[1\].start"):
        Trajectory([s1, QuinticSegment.rest_to_rest(1, 2, [0.5, 0, 0], [0, 0, 0])])
    with pytest.raises(InputError, match="outside"):
        Trajectory([s1]).evaluate([0.5, 1.5])
    with pytest.raises(InputError, match="at least one"):
        Trajectory([])


def test_from_waypoints_rejects_bad_times():
    q = np.zeros((3, 4))
    q[:, 2] = [1.0, 1.2, 1.4]
    with pytest.raises(InputError, match=r"times\[2\].*increasing"):
        Trajectory.from_waypoints([0, 1, 1], q)
    bad = q.copy()
    bad[1, 2] = np.nan
    with pytest.raises(InputError, match=r"coordinates\[1, 2\]"):
        Trajectory.from_waypoints([0, 1, 2], bad)
    traj = Trajectory.from_waypoints([0, 1, 2], q)
    np.testing.assert_allclose(traj.evaluate([0, 1, 2]).position[:, 2], [1.0, 1.2, 1.4])
    np.testing.assert_allclose(traj.evaluate([0, 1, 2]).velocity, 0, atol=1e-12)


# --- the reference trajectory (design section 9) ---------------------------------------

P0, P1, P2, P3 = (0, 0, 1.0), (0, 0, 1.4), (0.4, 0.4, 1.4), (-0.4, 0.4, 1.4)


def test_reference_points_and_durations():
    traj = reference_trajectory()
    assert len(traj.segments) == 7
    assert traj.duration == 70.0 and traj.start_time == 0.0
    np.testing.assert_array_equal(traj.breakpoints, np.arange(0, 71, 10))
    expected = [P0, P1, P2, P1, P3, P1, P1, P2]
    s = traj.evaluate(np.arange(0, 71, 10.0))
    np.testing.assert_allclose(s.position, expected, atol=1e-12)
    np.testing.assert_allclose(s.alpha, [0, 0, 0, 0, 0, 0, 2 * np.pi, 0], atol=1e-12)
    # Rest at every via point.
    np.testing.assert_allclose(s.velocity, 0, atol=1e-12)
    np.testing.assert_allclose(s.acceleration, 0, atol=1e-12)
    np.testing.assert_allclose(s.alpha_rate, 0, atol=1e-12)
    for seg in traj.segments:
        assert seg.duration == 10.0


def test_reference_rotation_segments():
    traj = reference_trajectory()
    s = traj.sample(rate=100.0)
    seg6 = (s.t >= 50) & (s.t <= 60)
    seg7 = (s.t >= 60) & (s.t <= 70)
    # Segment 6: anticlockwise full turn at P1, no translation.
    np.testing.assert_allclose(s.position[seg6], np.broadcast_to(P1, (seg6.sum(), 3)), atol=1e-12)
    assert np.all(s.alpha_rate[seg6] >= -1e-12)
    assert np.isclose(s.alpha[seg6][-1] - s.alpha[seg6][0], 2 * np.pi)
    # Segment 7 (erratum 9): P1 -> P2 while turning clockwise back to 0.
    assert np.all(s.alpha_rate[seg7] <= 1e-12)
    np.testing.assert_allclose(s.position[seg7][[0, -1]], [P1, P2], atol=1e-12)
    # Total rotation: +2 pi then -2 pi, net zero; alpha is zero in segments 1-5.
    np.testing.assert_allclose(s.alpha[s.t <= 50], 0, atol=1e-12)
    total = np.sum(np.abs(np.diff(s.alpha)))
    np.testing.assert_allclose(total, 4 * np.pi, rtol=1e-12)
    # Peak pulley rate 15/8 * 2 pi / 10 s.
    np.testing.assert_allclose(np.abs(traj.evaluate(55.0).alpha_rate), 15 / 8 * 2 * np.pi / 10)


def test_reference_options():
    fast = reference_trajectory(segment_duration=2.0, start_time=5.0)
    assert fast.duration == 14.0 and fast.start_time == 5.0
    with pytest.raises(InputError, match="segment_duration"):
        reference_trajectory(segment_duration=0)


def test_evaluation_matches_each_segments_polynomial(rng):
    """Trajectory.evaluate (a PPoly) against each segment's own power series."""
    from numpy.polynomial import polynomial as P

    traj = Trajectory.from_waypoints(
        np.cumsum(rng.uniform(0.5, 2.0, 6)) - 0.5,
        rng.normal(size=(6, 4)),
        velocities=rng.normal(size=(6, 4)),
        accelerations=rng.normal(size=(6, 4)),
    )
    t = np.concatenate([traj.breakpoints, rng.uniform(traj.start_time, traj.end_time, 3_000)])
    got = traj.evaluate(t)
    # The later segment at a junction; the last segment at the end time.
    k = np.clip(np.searchsorted(traj.breakpoints, t, side="right") - 1, 0, 4)
    for d, out in enumerate((got.coordinates, got.coordinate_rates, got.coordinate_accelerations)):
        want = np.empty_like(out)
        for i, seg in enumerate(traj.segments):
            sel = k == i
            c = P.polyder(seg.coefficients, d, axis=0) if d else seg.coefficients
            want[sel] = P.polyval(t[sel] - seg.t0, c).T
        np.testing.assert_allclose(out, want, rtol=1e-12, atol=1e-12)
