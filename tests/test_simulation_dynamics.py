"""Elastic dynamics: compiled kernel vs NumPy reference, energy, oscillation frequencies,
slack, free fall, blow-up detection, bad input."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import cablekit as ck
from cablekit.errors import InputError
from cablekit.simulation import (
    dynamics_model,
    energy,
    modal_analysis,
    rhs,
    simulate,
    state_from_pose,
    static_equilibrium,
)
from cablekit.simulation.dynamics import Drive, cable_state, pose_from_state
from cablekit.simulation.kernels import _drive_at, integrate_kernel, rhs_kernel
from cablekit.simulation.simulator import FREE_FALL_LIMIT
from cablekit.trajectory import QuinticSegment, Trajectory

EXAMPLE_ROBOTS = Path(__file__).resolve().parents[1] / "examples" / "robots"


def random_state(model, rng, p0=(0.0, 0.0, 1.2)):
    R = Rotation.from_rotvec(rng.normal(0, 0.1, 3)).as_matrix()
    y = state_from_pose(
        model,
        np.asarray(p0) + rng.normal(0, 0.01, 3),
        R,
        rng.uniform(-3, 3),
        velocity=rng.normal(0, 0.3, 3),
        angular_velocity=rng.normal(0, 0.5, 3),
        alpha_rate=rng.normal(0, 2.0),
    )
    return y


def kernel_rhs(model, y, rho, rate):
    dy = np.empty(15)
    tau = np.empty(model.n_cables)
    strain = np.empty(model.n_cables)
    rhs_kernel(y, rho, rate, *model.kernel_arrays(), dy, tau, strain)
    return dy, tau


@pytest.mark.parametrize(
    "variant",
    [
        {},
        {"center_of_mass": np.array([0.02, -0.03, -0.05])},
        {"pulley_friction": 0.01},
    ],
)
@pytest.mark.parametrize("load", ["platform", "environment"])
def test_kernel_matches_numpy_reference(cdsmg_b, rng, variant, load):
    robot = cdsmg_b
    if "center_of_mass" in variant:
        robot = robot.replace(center_of_mass=variant["center_of_mass"])
    if "pulley_friction" in variant:
        from dataclasses import replace

        robot = robot.replace(pulley=replace(robot.pulley, friction=variant["pulley_friction"]))
    model = dynamics_model(robot, gamma=0.3, pulley_load=load)
    for _ in range(20):
        y = random_state(model, rng)
        p, R, a = pose_from_state(model, y)
        lengths = ck.branch_lengths(robot, p, R)
        # stretches of -2 mm .. +3 mm: some branches slack, some taut
        rho = lengths + robot.loop_sign * robot.pulley_radius * a - rng.uniform(-2e-3, 3e-3, 7)
        rate = rng.normal(0, 0.2, 7)
        drive = Drive(0.0, 1.0, np.stack([rho, rho + 1e-3]), np.stack([rate, rate]))
        ref = rhs(model, 0.5, y, drive)
        rho, rate = drive.evaluate(0.5)
        got, tau = kernel_rhs(model, y, rho, rate)
        np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-9)
        np.testing.assert_allclose(tau, cable_state(model, y, rho, rate).tensions, atol=1e-9)


def test_kernel_matches_numpy_for_the_four_cable_robot(cdsmg_a, rng):
    model = dynamics_model(cdsmg_a)
    y = random_state(model, rng)
    p, R, a = pose_from_state(model, y)
    rho = ck.branch_lengths(cdsmg_a, p, R) + cdsmg_a.loop_sign * 0.04 * a - 1e-3
    ref = rhs(model, 0.0, y, Drive.constant(rho))
    got, _ = kernel_rhs(model, y, rho, np.zeros(5))
    np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-9)


def test_drive_interpolation_kernel_matches_numpy_and_is_exact_for_cubics(rng):
    t = np.linspace(0.0, 1.0, 11)
    c = rng.normal(size=(4, 3))
    rho = c[0] + c[1] * t[:, None] + c[2] * t[:, None] ** 2 + c[3] * t[:, None] ** 3
    rate = c[1] + 2 * c[2] * t[:, None] + 3 * c[3] * t[:, None] ** 2
    drive = Drive(0.0, 0.1, rho, rate)
    out_r, out_d = np.empty(3), np.empty(3)
    for tt in rng.uniform(-0.1, 1.1, 50):
        r_np, d_np = drive.evaluate(tt)
        _drive_at(tt, 0.0, 0.1, drive.rho, drive.rho_rate, out_r, out_d)
        np.testing.assert_allclose(out_r, r_np, atol=1e-13)
        np.testing.assert_allclose(out_d, d_np, atol=1e-12)
        if 0 <= tt <= 1:
            exact = c[0] + c[1] * tt + c[2] * tt**2 + c[3] * tt**3
            np.testing.assert_allclose(r_np, exact, atol=1e-12)


def run_kernel(model, y0, rho, h, n_steps, record_every=1, free_fall_limit=FREE_FALL_LIMIT):
    drive = Drive.constant(rho)
    n_out = n_steps // record_every + 2
    out_t, out_y = np.zeros(n_out), np.zeros((n_out, 15))
    out_tau = np.zeros((n_out, model.n_cables))
    events = np.zeros(model.n_cables, dtype=np.int64)
    status, rec, _, _ = integrate_kernel(
        y0, 0.0, h, n_steps, record_every, drive.t0, drive.dt, drive.rho, drive.rho_rate,
        *model.kernel_arrays(), free_fall_limit, out_t, out_y, out_tau, events,
    )  # fmt: skip
    assert status == 0
    return out_t[:rec], out_y[:rec], out_tau[:rec]


def equilibrium_state(robot, position=(0.0, 0.0, 1.2), alpha=0.0):
    ik = ck.inverse_kinematics(robot, position, alpha=alpha)
    eq = static_equilibrium(robot, ik.cable_lengths, initial_position=position, initial_alpha=alpha)
    assert eq.success
    return eq, ik.cable_lengths


def test_energy_is_conserved_without_damping(cdsmg_b):
    """Energy test of the pulley bookkeeping: a kick on the platform's yaw, tilt and the
    pulley exchanges energy between platform, pulley and cables; without damping or friction
    the total is constant up to the RK4 error."""
    robot = cdsmg_b.replace(damping=np.zeros(7))
    eq, rho = equilibrium_state(robot)
    model = dynamics_model(robot)
    y0 = state_from_pose(
        model,
        eq.position,
        eq.rotation,
        eq.alpha,
        velocity=[0.01, 0.0, 0.005],
        angular_velocity=[0.05, -0.02, 0.1],
        alpha_rate=1.0,
    )
    E_rest = energy(model, state_from_pose(model, eq.position, eq.rotation, eq.alpha), rho)
    drift = {}
    for h in (1e-4, 5e-5):
        n = int(round(0.5 / h))
        t, y, tau = run_kernel(model, y0, rho, h, n, n // 50)
        E = energy(model, y, np.broadcast_to(rho, (len(t), 7)))
        excess = E[0] - E_rest
        assert excess > 1e-4
        assert np.all(tau[:, :2] > 0)  # the loop stays taut: the pulley torque acts throughout
        drift[h] = np.abs(E - E[0]).max() / excess
    # RK4 loses (omega h)^6 / 144 of a mode's energy per step (omega_max = 790 rad/s): the
    # drift is the integrator's, shrinking like h^5, not the model's.
    assert drift[5e-5] < 2e-6
    assert drift[1e-4] / drift[5e-5] > 16


def test_energy_decays_with_damping(cdsmg_b):
    eq, rho = equilibrium_state(cdsmg_b)
    model = dynamics_model(cdsmg_b)
    y0 = state_from_pose(
        model,
        eq.position,
        eq.rotation,
        eq.alpha,
        velocity=[0.01, 0.0, 0.005],
        angular_velocity=[0.05, -0.02, 0.1],
        alpha_rate=1.0,
    )
    t, y, _ = run_kernel(model, y0, rho, 2.5e-4, 4000, 10)
    E = energy(model, y, np.broadcast_to(rho, (len(t), 7)))
    E_rest = energy(model, state_from_pose(model, eq.position, eq.rotation, eq.alpha), rho)
    assert np.all(np.diff(E) <= 1e-9 * (E[0] - E_rest))  # never increases
    assert E[-1] - E_rest < 0.5 * (E[0] - E_rest)


def displacement(model, y, eq):
    p, R, a = pose_from_state(model, y)
    rot = Rotation.from_matrix(R @ eq.rotation.T).as_rotvec()
    return np.concatenate([p - eq.position, rot, (a - eq.alpha)[:, None]], axis=-1)


def measured_frequency(t, x):
    """Frequency from the mean period between upward zero crossings (linear interpolation)."""
    s = np.sign(x)
    idx = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    tc = t[idx] - x[idx] * (t[idx + 1] - t[idx]) / (x[idx + 1] - x[idx])
    return (len(tc) - 1) / (tc[-1] - tc[0])


@pytest.mark.parametrize("which,duration,h", [(0, 0.6, 2.5e-4), (-1, 0.08, 2.5e-5)])
def test_small_oscillation_frequency_matches_eigen_analysis(cdsmg_b, which, duration, h):
    robot = cdsmg_b.replace(damping=np.zeros(7))
    eq, rho = equilibrium_state(robot, (0.1, 0.2, 1.1), 0.5)
    modes = modal_analysis(robot, eq.position, eq.rotation, eq.alpha, paid_out=rho)
    phi = modes.modes[:, which]
    f_expected = modes.frequencies[which]
    model = dynamics_model(robot)
    amp = 1e-5 / np.abs(phi[:3]).max() if which == 0 else 1e-4 / abs(phi[6])
    d = amp * phi
    R0 = Rotation.from_rotvec(d[3:6]).as_matrix() @ eq.rotation
    y0 = state_from_pose(model, eq.position + d[:3], R0, eq.alpha + d[6])
    t, y, tau = run_kernel(model, y0, rho, h, int(duration / h), 1)
    assert np.all(tau > 0)  # stays in the linear (all taut) regime
    eta = displacement(model, y, eq) @ (modes.mass @ phi)  # modal coordinate
    f = measured_frequency(t, eta)
    assert f == pytest.approx(f_expected, rel=5e-3)


def test_numba_integration_matches_scipy_reference(cdsmg_b):
    """Fixed-step RK4 (compiled) against adaptive DOP853 on the NumPy right-hand side, on a
    moving piece of the reference trajectory with set-up errors."""
    from cablekit.simulation import ErrorModel
    from cablekit.trajectory import reference_trajectory

    err = ErrorModel(2e-3, 1e-3, 2e-3, 3e-3).sample(cdsmg_b, 5)
    actual = err.apply(cdsmg_b)
    seg = reference_trajectory().segments[1]  # P1 -> P2
    traj = Trajectory((seg,))
    kw = {
        "actual": actual,
        "length_offsets": err.length_offsets,
        "duration": 0.08,
        "output_rate": 200.0,
    }
    a = simulate(cdsmg_b, traj, **kw)
    b = simulate(cdsmg_b, traj, engine="scipy", rtol=1e-9, **kw)
    assert a.success and b.success
    np.testing.assert_allclose(a.t, b.t, atol=1e-12)
    np.testing.assert_allclose(a.position, b.position, atol=1e-8)
    np.testing.assert_allclose(a.rpy, b.rpy, atol=1e-7)
    np.testing.assert_allclose(a.tensions, b.tensions, rtol=1e-5, atol=1e-4)


def test_ideal_tilt_stays_under_the_stiffness_bound(cdsmg_b):
    """On ideal cdsmg-b the tilt along a piece of the reference trajectory stays under the
    quasi-static prediction of the stiffness model: the static tilt of the equilibrium at the
    drums' position plus twice (dynamic amplification of a suddenly applied load) the tilt
    that the inertial loads m a and I_p alpha_ddot produce through K^-1."""
    from cablekit.simulation.simulator import drive_from_trajectory
    from cablekit.trajectory import reference_trajectory

    ref = reference_trajectory()
    for seg in (ref.segments[1], ref.segments[5]):  # P1 -> P2; pulley turn at P1
        traj = Trajectory((seg,))
        # The rigid lengths in both (drive_from_trajectory's default).
        res = simulate(cdsmg_b, traj, duration=4.0, output_rate=100.0, pretension=False)
        assert res.success
        drive, sample, _ = drive_from_trajectory(cdsmg_b, traj, rate=10.0)
        static, dynamic = [], []
        for k in range(41):
            eq = static_equilibrium(
                cdsmg_b,
                drive.rho[k],
                initial_position=sample.position[k],
                initial_alpha=sample.alpha[k],
            )
            s = seg.evaluate(sample.t[k])
            dw = np.zeros(7)
            dw[0:3] = -cdsmg_b.mass * s.acceleration
            dw[6] = -cdsmg_b.pulley.inertia * s.alpha_acceleration
            dx = np.linalg.solve(eq.stiffness, dw)
            static.append(eq.tilt)
            dynamic.append(np.hypot(dx[3], dx[4]))
        bound = np.max(static) + 2 * np.max(dynamic)
        assert res.tilt.max() <= bound
        assert res.tilt.max() >= 0.5 * np.max(static)  # the bound is not vacuous


def test_a_branch_that_must_go_slack(cdsmg_b):
    """Branch 3 gets 30 cm of extra cable: more than tilting the platform can take up (a
    smaller excess is absorbed by a tilt: it is the parallelogram's partner), so it hangs
    slack, carries exactly zero tension (never a push) and the platform hangs, tilted, on the
    others."""
    from cablekit.trajectory import reference_trajectory

    offsets = np.zeros(7)
    offsets[2] = 0.3
    traj = Trajectory((reference_trajectory().segments[0],))
    res = simulate(cdsmg_b, traj, length_offsets=offsets, duration=1.0)
    assert res.success
    assert res.initial_equilibrium.slack[2]
    assert "slack at the start" in res.message
    assert np.all(res.tensions[:, 2] == 0.0) and np.all(res.slack[:, 2])
    assert np.all(res.tensions >= 0.0)
    assert np.all(res.tensions[:, [0, 1, 3, 4, 5, 6]] > 0)
    assert res.slack_events.sum() == 0  # slack from the start: no transition
    assert res.max_tilt_deg > 10.0


def test_free_fall_is_reported(cdsmg_b):
    """Drums paying out faster than gravity can follow: every cable goes slack and the run is
    stopped as a free fall, not hidden."""
    t = np.arange(0, 0.6, 1e-3)
    z = 1.4 - 10.0 * t**2  # commanded 20 m/s^2 downwards > g
    sample = SimpleNamespace(
        t=t,
        position=np.stack([0 * t, 0 * t, z], axis=-1),
        velocity=np.stack([0 * t, 0 * t, -20.0 * t], axis=-1),
        alpha=0 * t,
        alpha_rate=0 * t,
    )
    res = simulate(cdsmg_b, sample)
    assert res.status == "free-fall"
    assert "free fall" in res.message
    assert res.free_fall_time >= FREE_FALL_LIMIT
    assert np.all(res.slack_events >= 1)  # every branch went from taut to slack
    assert res.t[-1] < 0.6


def test_blow_up_is_detected_with_advice(cdsmg_b):
    from cablekit.trajectory import reference_trajectory

    res = simulate(cdsmg_b, reference_trajectory(), dt=0.01, duration=2.0)
    assert res.status in ("non-finite", "constraint-drift", "energy")
    assert "dt <=" in res.message and "too large" in res.message
    assert np.all(np.isfinite(res.states))  # what is returned is finite


def test_negative_stiffness_or_damping_is_refused(cdsmg_b):
    ea = cdsmg_b.stiffness.copy()
    ea[4] = -1.0
    with pytest.raises(InputError, match=r"stiffness\[4\]"):
        dynamics_model(cdsmg_b.replace(stiffness=ea))
    c = cdsmg_b.damping.copy()
    c[1] = -5.0
    with pytest.raises(InputError, match=r"damping\[1\]"):
        dynamics_model(cdsmg_b.replace(damping=c))
    from cablekit.trajectory import reference_trajectory

    with pytest.raises(InputError, match="damping"):
        simulate(cdsmg_b.replace(damping=c), reference_trajectory(), duration=0.1)


def test_simulate_bad_input(cdsmg_b):
    from cablekit.trajectory import reference_trajectory

    traj = reference_trajectory()
    with pytest.raises(InputError, match="dt"):
        simulate(cdsmg_b, traj, dt=-1.0)
    with pytest.raises(InputError, match="engine"):
        simulate(cdsmg_b, traj, engine="euler")
    with pytest.raises(InputError, match="duration"):
        simulate(cdsmg_b, traj, duration=0.0)
    with pytest.raises(ck.ShapeError, match="length_offsets"):
        simulate(cdsmg_b, traj, length_offsets=np.zeros(3), duration=0.1)
    with pytest.raises(InputError, match="trajectory"):
        simulate(cdsmg_b, object())
    with pytest.raises(InputError, match="output_rate"):
        simulate(cdsmg_b, traj, output_rate=0.0)
    with pytest.raises(InputError, match="pulley_load"):
        simulate(cdsmg_b, traj, pulley_load="ground")
    # a pulley turn commanded to a robot without a pulley is refused, not dropped
    plain = ck.load_robot(EXAMPLE_ROBOTS / "spatial-8.yaml")
    assert not plain.has_loop
    with pytest.raises(InputError, match=r"no pulley, so alpha must stay 0.*t = 50"):
        simulate(plain, Trajectory((traj.segments[5],)))


def test_rest_stays_at_rest(cdsmg_a):
    """Holding the drums at the trajectory's start, the run stays at the equilibrium it starts
    from (the under-constrained robot included)."""
    seg = QuinticSegment.rest_to_rest(0.0, 1.0, [0.1, 0.0, 1.0], [0.1, 0.0, 1.0])
    res = simulate(cdsmg_a, Trajectory((seg,)))
    assert res.success
    eq = res.initial_equilibrium
    assert np.abs(res.position - eq.position).max() < 1e-8
    assert np.abs(res.rpy - eq.rpy).max() < 1e-7


def test_branch_goes_slack_where_the_rigid_statics_need_a_push(cdsmg_c):
    """Arrangement c cannot hold the reference trajectory's segment P1 -> P2 with positive
    tensions: the rigid static model needs a negative tension in branch 6 from t ~ 17.3 s.
    The elastic simulation lets that branch go slack there (and not before), never pushes,
    and counts the event."""
    from cablekit.trajectory import reference_trajectory

    seg = reference_trajectory().segments[1]
    s = seg.evaluate(np.arange(10.0, 18.51, 0.05))
    static = ck.solve_tensions(cdsmg_c, s.position)
    t_neg = s.t[np.argmax(static.tensions[:, 5] < 0)]
    assert 16.0 < t_neg < 18.0
    res = simulate(cdsmg_c, Trajectory((seg,)), duration=8.5)
    assert res.success
    assert np.all(res.tensions >= 0)
    slack_any = res.slack.any(axis=1)
    t_slack = res.t[np.argmax(slack_any)]
    assert abs(t_slack - t_neg) < 0.3
    assert res.slack[np.argmax(slack_any), 5]  # it is branch 6 that goes first
    assert res.slack_events[5] >= 1


def test_damped_dynamics_settle_on_the_static_equilibrium(cdsmg_b):
    """Released 2.4 mm and 0.3 deg away from the minimum-energy equilibrium, the damped
    dynamics (heavier cable damping and some pulley friction to settle within a second) come
    to rest on it."""
    from dataclasses import replace

    robot = cdsmg_b.replace(
        damping=np.full(7, 3000.0), pulley=replace(cdsmg_b.pulley, friction=0.01)
    )
    eq, rho = equilibrium_state(robot, (0.1, 0.0, 1.0))
    model = dynamics_model(robot)
    R0 = Rotation.from_rotvec([0.003, -0.002, 0.004]).as_matrix() @ eq.rotation
    y0 = state_from_pose(model, eq.position + [1e-3, -1e-3, 2e-3], R0, eq.alpha + 0.01)
    t, y, _ = run_kernel(model, y0, rho, 1e-4, 15000, 1000)
    d = displacement(model, y, eq)
    assert np.abs(d[0]).max() > 1e-3
    assert np.abs(d[-1]).max() < 1e-10
    assert np.abs(y[-1, 7:13]).max() < 1e-9 and abs(y[-1, 14]) < 1e-9


@pytest.mark.parametrize(
    "load,gamma", [("platform", 0.0), ("platform", 0.02), ("environment", 0.02)]
)
def test_pulley_torques_are_internal(cdsmg_b, load, gamma):
    """Pulley bookkeeping: with no gravity and every cable slack, bearing friction and a
    platform-form pulley load are internal torques between pulley and platform, so the total
    angular momentum R (I_b w_b + h n) is conserved while the pulley spins down relative to
    the platform; an environment-form load changes it at the rate gamma R n."""
    from dataclasses import replace

    robot = cdsmg_b.replace(gravity=np.zeros(3), pulley=replace(cdsmg_b.pulley, friction=2e-4))
    model = dynamics_model(robot, gamma=gamma, pulley_load=load)
    p = np.array([0.0, 0.0, 1.2])
    R0 = Rotation.from_rotvec([0.2, -0.1, 0.3]).as_matrix()
    y0 = state_from_pose(model, p, R0, 0.0, angular_velocity=[0.3, -0.2, 0.5], alpha_rate=4.0)
    rho = ck.branch_lengths(robot, p, R0) + 1.0  # all slack (the pulley moves < 0.1 m)
    t, y, tau = run_kernel(model, y0, rho, 1e-4, 5000, 50, free_fall_limit=10.0)
    assert np.all(tau == 0)
    _, R, _ = pose_from_state(model, y)
    n = robot.pulley.axis
    h = robot.pulley.inertia * (y[:, 10:13] @ n + y[:, 14])
    L = np.einsum("tij,tj->ti", R, y[:, 10:13] @ robot.inertia.T + h[:, None] * n)
    if load == "platform":
        np.testing.assert_allclose(L - L[0], 0.0, atol=1e-10 * np.abs(L[0]).max())
    else:
        # dL/dt = gamma R n: integrate the applied moment along the motion (trapezoid)
        m = gamma * np.einsum("tij,j->ti", R, n)
        applied = np.concatenate([[np.zeros(3)], np.cumsum(0.5 * (m[1:] + m[:-1]), axis=0)])
        applied *= t[1] - t[0]
        np.testing.assert_allclose(L - L[0], applied, atol=1e-6 * np.abs(L[0]).max())
    if gamma == 0.0:
        # friction spins the pulley down relative to the platform
        assert abs(y[-1, 14]) < 0.9 * abs(y[0, 14])
