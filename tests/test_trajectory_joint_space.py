"""Joint space along trajectories: rates, reachability, tensions, limit checks."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cablekit as ck
from cablekit.errors import InputError, ShapeError
from cablekit.trajectory import (
    QuinticSegment,
    Trajectory,
    joint_space_profile,
    reference_trajectory,
)
from cablekit.trajectory.joint_space import inertial_wrench

FIELDS = (
    "branch_lengths",
    "branch_rates",
    "branch_accelerations",
    "cable_lengths",
    "cable_speeds",
    "cable_accelerations",
    "drum_angles",
    "drum_rates",
    "drum_accelerations",
    "motor_angles",
    "motor_rates",
    "motor_accelerations",
    "reachability_residual",
    "tensions",
    "motor_torques",
)


def _random_trajectory(rng, n=4, span=0.5, duration=3.0):
    q = np.zeros((n, 4))
    q[:, :3] = [0.0, 0.0, 1.2] + rng.uniform(-span, span, (n, 3))
    q[:, 3] = rng.uniform(-4, 4, n)
    v = rng.normal(scale=0.1, size=(n, 4))
    a = rng.normal(scale=0.1, size=(n, 4))
    return Trajectory.from_waypoints(np.linspace(0, duration, n), q, velocities=v, accelerations=a)


def _perturbed(robot, rng, scale=0.01):
    return robot.replace(
        exit_points=robot.exit_points + rng.normal(scale=scale, size=(robot.n_cables, 3))
    )


@pytest.mark.parametrize("name", ["cdsmg-a", "cdsmg-b", "cdsmg-c"])
@pytest.mark.parametrize("dynamics", ["static", "quasi-static"])
def test_kernel_matches_numpy_reference(name, dynamics, rng):
    robot = _perturbed(ck.load_robot(name), rng)
    traj = _random_trajectory(rng)
    times = np.sort(rng.uniform(0, 3.0, 60))
    fast = joint_space_profile(robot, traj, times=times, dynamics=dynamics, gamma=0.3)
    ref = joint_space_profile(
        robot, traj, times=times, dynamics=dynamics, gamma=0.3, backend="numpy"
    )
    np.testing.assert_array_equal(fast.tension_status, ref.tension_status)
    # Where no tensions within bounds exist the reported ones are only indicative.
    ok = fast.tension_status != "infeasible"
    for f in FIELDS:
        a, b = getattr(fast, f), getattr(ref, f)
        if f in ("tensions", "motor_torques"):
            a, b = a[ok], b[ok]
        np.testing.assert_allclose(a, b, atol=1e-8, err_msg=f)
    key = ("quantity", "name", "first_time", "count")
    assert [tuple(v[k] for k in key) for v in fast.violations] == [
        tuple(v[k] for k in key) for v in ref.violations
    ]
    np.testing.assert_allclose(
        [v["value"] for v in fast.violations], [v["value"] for v in ref.violations], rtol=1e-9
    )


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), gamma=st.floats(-0.5, 0.5))
def test_kernel_matches_numpy_reference_property(cdsmg_b, seed, gamma):
    rng = np.random.default_rng(seed)
    robot = _perturbed(cdsmg_b, rng, scale=0.02)
    traj = _random_trajectory(rng, n=3, span=0.6)
    fast = joint_space_profile(robot, traj, rate=10.0, gamma=gamma)
    ref = joint_space_profile(robot, traj, rate=10.0, gamma=gamma, backend="numpy")
    for f in FIELDS:
        np.testing.assert_allclose(getattr(fast, f), getattr(ref, f), atol=1e-8, err_msg=f)


@pytest.mark.parametrize("name", ["cdsmg-a", "cdsmg-b"])
def test_rates_are_finite_differences_of_positions(name, rng):
    robot = _perturbed(ck.load_robot(name), rng, scale=0.03)
    traj = _random_trajectory(rng, span=0.6)
    t = rng.uniform(0.05, 2.95, 40)
    h = 1e-5
    a, b, c = (joint_space_profile(robot, traj, times=t + d, tensions=False) for d in (-h, 0, h))
    pairs = [
        ("branch_lengths", "branch_rates", "branch_accelerations"),
        ("cable_lengths", "cable_speeds", "cable_accelerations"),
        ("drum_angles", "drum_rates", "drum_accelerations"),
        ("motor_angles", "motor_rates", "motor_accelerations"),
    ]
    for pos, rate, acc in pairs:
        # Central differences: O(h^2) truncation, O(eps/h) round-off on values of order 1
        # (drum and motor angles are ~50 times larger: r_w = 0.02 m).
        scale = 1.0 if pos.startswith(("branch", "cable")) else 50.0
        fd_rate = (getattr(c, pos) - getattr(a, pos)) / (2 * h)
        np.testing.assert_allclose(getattr(b, rate), fd_rate, atol=2e-8 * scale, err_msg=rate)
        fd_acc = (getattr(c, rate) - getattr(a, rate)) / (2 * h)
        np.testing.assert_allclose(getattr(b, acc), fd_acc, atol=2e-7 * scale, err_msg=acc)


def test_rates_match_the_core_jacobian(cdsmg_b, rng):
    # rho_dot = J [p_dot; 0; alpha_dot] with the core's exact Jacobian.
    traj = _random_trajectory(rng)
    prof = joint_space_profile(cdsmg_b, traj, rate=20.0, tensions=False)
    s = prof.sample
    J = ck.jacobian(cdsmg_b, s.position)
    tw = np.zeros((len(s.t), 7))
    tw[:, :3], tw[:, 6] = s.velocity, s.alpha_rate
    np.testing.assert_allclose(prof.cable_speeds, np.einsum("tij,tj->ti", J, tw), atol=1e-14)


def test_reference_trajectory_is_reachable_on_cdsmg_b(cdsmg_b):
    prof = joint_space_profile(cdsmg_b, reference_trajectory(), rate=200.0)
    # Design section 4: with the parallelograms, theta_2 = 2 theta_A - theta_B,
    # theta_5 = theta_C, theta_7 = theta_D for every translation and every alpha.
    d = prof.drum_angles
    m = dict(zip(cdsmg_b.motor_names, prof.motor_angles.T, strict=True))
    np.testing.assert_allclose(d[:, 1], 2 * m["A"] - m["B"], atol=1e-9)
    np.testing.assert_allclose(d[:, 4], m["C"], atol=1e-9)
    np.testing.assert_allclose(d[:, 6], m["D"], atol=1e-9)
    assert prof.reachable.all()
    assert np.abs(prof.reachability_residual).max() < 1e-12
    # The reference trajectory is wrench-feasible in arrangement b (design section 9).
    assert prof.feasible, prof.violations
    assert np.all(prof.tension_status == "ok")
    # Segment 6 turns the pulley at P1: alpha_dot = r_w (omega_A - omega_B) / r_p.
    seg6 = (prof.t > 50) & (prof.t < 60)
    rw, rp = cdsmg_b.drum_radius[0], cdsmg_b.pulley_radius
    alpha_rate = rw * (prof.motor_rates[seg6, 0] - prof.motor_rates[seg6, 1]) / rp
    np.testing.assert_allclose(alpha_rate, prof.sample.alpha_rate[seg6], atol=1e-12)
    # ...and the full turn pays out 2 pi r_p on branch 2, takes it in on branch 1.
    i50, i60 = np.searchsorted(prof.t, [50.0, 60.0])
    drho = prof.cable_lengths[i60] - prof.cable_lengths[i50]
    np.testing.assert_allclose(drho[:2], [-2 * np.pi * rp, 2 * np.pi * rp], atol=1e-12)
    np.testing.assert_allclose(drho[2:], 0, atol=1e-12)


def test_reference_is_feasible_on_cdsmg_a_under_the_reduced_model(cdsmg_a):
    prof = joint_space_profile(cdsmg_a, reference_trajectory(), rate=50.0)
    assert prof.static_model == "translational"
    assert prof.feasible, prof.violations


def test_motor_angles_are_relative_to_home(cdsmg_b):
    traj = Trajectory([QuinticSegment.rest_to_rest(0, 1, [0, 0, 1.2], [0, 0, 1.0])])
    prof = joint_space_profile(cdsmg_b, traj, rate=10.0, tensions=False)
    np.testing.assert_allclose(prof.motor_angles[0], 0, atol=1e-12)
    ik = ck.inverse_kinematics(cdsmg_b, [0, 0, 1.0])
    np.testing.assert_allclose(prof.motor_angles[-1], ik.motor_angles, atol=1e-12)


def test_static_tensions_equal_core_solver(cdsmg_b, rng):
    traj = _random_trajectory(rng)
    prof = joint_space_profile(cdsmg_b, traj, rate=10.0, dynamics="static", gamma=0.5)
    res = ck.solve_tensions(cdsmg_b, prof.sample.position, gamma=0.5)
    np.testing.assert_allclose(prof.tensions, res.tensions, atol=1e-9)
    np.testing.assert_allclose(prof.motor_torques, res.motor_torques, atol=1e-10)


def test_home_tensions_match_design_self_check(cdsmg_b):
    # Design section 8: home pose, gamma_e = +0.5 N m.
    traj = Trajectory([QuinticSegment.rest_to_rest(0, 1, [0, 0, 1.2], [0, 0, 1.2])])
    prof = joint_space_profile(cdsmg_b, traj, times=[0.0], dynamics="static", gamma=0.5)
    expected = [6.26, 18.76, 27.14, 18.12, 14.21, 19.14, 20.11]
    np.testing.assert_allclose(prof.tensions[0], expected, atol=0.006)


@pytest.mark.parametrize("name", ["cdsmg-a", "cdsmg-b"])
def test_quasi_static_tensions_satisfy_newton_and_the_pulley_equation(name, rng):
    # An independent check of the d'Alembert loads: the cable forces and gravity accelerate
    # the platform (m a = m g - sum tau_i u_i) and the pulley
    # (I_p alpha_ddot = r_p (tau_1 - tau_2) + gamma).
    robot = ck.load_robot(name)
    traj = Trajectory.from_waypoints(
        [0, 0.8, 1.6],
        [[0, 0, 1.0, 0], [0.3, -0.2, 1.3, 3.0], [0, 0.1, 1.1, -1.0]],
    )
    gamma = 0.2
    prof = joint_space_profile(robot, traj, rate=50.0, gamma=gamma)
    s = prof.sample
    ik = ck.inverse_kinematics(robot, s.position, alpha=s.alpha)
    force = -np.einsum("ti,tij->tj", prof.tensions, ik.unit_vectors)
    np.testing.assert_allclose(
        force + robot.mass * robot.gravity, robot.mass * s.acceleration, atol=1e-9
    )
    rp, ip = robot.pulley_radius, robot.pulley.inertia
    pulley = rp * (prof.tensions[:, 0] - prof.tensions[:, 1]) + gamma
    np.testing.assert_allclose(pulley, ip * s.alpha_acceleration, atol=1e-12)
    if robot.static_model == "full":
        # Angular momentum of platform + pulley (R = I, omega = 0, c = 0):
        # sum_i b_i x (-tau_i u_i) = I_p alpha_ddot z.
        moment = -np.einsum("tij,ti->tj", np.cross(robot.anchors, ik.unit_vectors), prof.tensions)
        expected = np.zeros_like(moment)
        expected[:, 2] = ip * s.alpha_acceleration
        np.testing.assert_allclose(moment, expected, atol=1e-9)
    # The static solve differs by exactly the inertial loads.
    static = joint_space_profile(robot, traj, rate=50.0, gamma=gamma, dynamics="static")
    assert np.abs(static.tensions - prof.tensions).max() > 1e-3


def test_inertial_wrench_signs(cdsmg_b):
    traj = Trajectory.from_waypoints([0, 1], [[0, 0, 1.0, 0], [0.2, 0, 1.4, 1.0]])
    s = traj.evaluate(np.array([0.1]))
    w = inertial_wrench(cdsmg_b, s)[0]
    # A centre of mass off P adds the moment -m c x a about P.
    c = np.array([0.01, -0.02, 0.03])
    w_off = inertial_wrench(cdsmg_b.replace(center_of_mass=c), s)[0]
    np.testing.assert_allclose(
        w_off[3:6] - w[3:6], -cdsmg_b.mass * np.cross(c, s.acceleration[0]), atol=1e-15
    )
    np.testing.assert_allclose(w[:3], -cdsmg_b.mass * s.acceleration[0])
    ip = cdsmg_b.pulley.inertia * s.alpha_acceleration[0]
    np.testing.assert_allclose(w[3:6], [0, 0, -ip], atol=1e-15)  # c = 0, axis z1
    np.testing.assert_allclose(w[6], -ip)


def _fast(robot, dz=0.4, duration=0.05):
    return Trajectory([QuinticSegment.rest_to_rest(0, duration, [0, 0, 1.0], [0, 0, 1.0 + dz])])


def test_cable_speed_violation_reports_first_time(cdsmg_b):
    # 0.4 m in 50 ms: peak 15/8 * 8 m/s = 15 m/s of the platform, far above 5.9 m/s.
    prof = joint_space_profile(cdsmg_b, _fast(cdsmg_b), rate=10000.0)
    speed = [v for v in prof.violations if v["quantity"] == "cable_speed"]
    assert {v["name"] for v in speed} == set(cdsmg_b.cable_names)
    for v in speed:
        i = cdsmg_b.cable_names.index(v["name"])
        over = np.abs(prof.cable_speeds[:, i]) > 5.9
        assert v["first_time"] == prof.t[np.argmax(over)]
        assert v["count"] == over.sum()
        assert v["value"] == pytest.approx(
            prof.cable_speeds[np.argmax(np.abs(prof.cable_speeds[:, i])), i]
        )
        assert v["limit"] == pytest.approx(np.sign(v["value"]) * 5.9)
    assert not prof.feasible
    # Never a silent clip: the profile keeps the speeds above the limit.
    assert np.abs(prof.cable_speeds).max() > 5.9
    assert prof.summary()["max_cable_speed"] > 5.9


def test_workspace_and_tension_violations(cdsmg_b):
    traj = Trajectory([QuinticSegment.rest_to_rest(0, 10, [0, 0, 1.2], [1.85, 0, 2.8])])
    prof = joint_space_profile(cdsmg_b, traj, rate=100.0)
    q = {(v["quantity"], v["name"]) for v in prof.violations}
    assert ("workspace", "z") in q
    ws = next(v for v in prof.violations if v == {**v, "quantity": "workspace", "name": "z"})
    z = prof.sample.position[:, 2]
    assert ws["first_time"] == prof.t[np.argmax(z > 2.6 + 1e-9)]
    assert ws["limit"] == 2.6
    assert any(v["quantity"].startswith("tension") for v in prof.violations)
    # Violations are sorted by their first time.
    times = [v["first_time"] for v in prof.violations]
    assert times == sorted(times)
    # Without workspace bounds in the robot file, the frame's box is the limit.
    bare = cdsmg_b.replace(workspace_bounds=None)
    out = Trajectory([QuinticSegment.rest_to_rest(0, 10, [0, 0, 1.2], [0, 0, 3.2])])
    prof = joint_space_profile(bare, out, rate=100.0, tensions=False)
    ws = [v for v in prof.violations if v["quantity"] == "workspace"]
    assert [v["name"] for v in ws] == ["z"] and ws[0]["limit"] == 3.0
    z = prof.sample.position[:, 2]
    assert ws[0]["first_time"] == prof.t[np.argmax(z > 3.0 + 1e-9)]
    assert ws[0]["value"] == pytest.approx(3.2)


def test_motor_limits_when_given(cdsmg_b):
    robot = cdsmg_b.replace(
        motor_torque_limit=np.array([0.5, 5, 5, 5.0]), motor_speed_limit=np.array([1.0, 9, 9, 9])
    )
    prof = joint_space_profile(robot, reference_trajectory(), rate=50.0)
    quantities = {(v["quantity"], v["name"]) for v in prof.violations}
    assert ("motor_torque", "A") in quantities
    assert ("motor_speed", "A") in quantities
    assert not any(n != "A" for q, n in quantities if q.startswith("motor"))
    tq = next(v for v in prof.violations if v["quantity"] == "motor_torque")
    over = np.abs(prof.motor_torques[:, 0]) > 0.5
    assert tq["first_time"] == prof.t[np.argmax(over)]


def test_broken_parallelogram_is_unreachable(cdsmg_b):
    exits = cdsmg_b.exit_points.copy()
    exits[4, 0] += 0.02  # branch 5 no longer parallel to branch 4
    robot = cdsmg_b.replace(exit_points=exits)
    prof = joint_space_profile(robot, reference_trajectory(), rate=20.0, tensions=False)
    reach = [v for v in prof.violations if v["quantity"] == "reachability"]
    assert [v["name"] for v in reach] == ["5"]
    assert not prof.reachable.all()


def test_redundant_infeasible_poses_are_flagged(cdsmg_a):
    # Far off-centre the four-cable arrangement cannot hold the platform within bounds.
    traj = Trajectory([QuinticSegment.rest_to_rest(0, 1, [0, 0, 1.2], [1.8, -1.5, 0.4])])
    prof = joint_space_profile(cdsmg_a, traj, rate=50.0, dynamics="static")
    res = ck.solve_tensions(cdsmg_a, prof.sample.position[-5:], method="qp")
    ours = prof.tension_status[-5:]
    np.testing.assert_array_equal(ours == "ok", res.feasible)
    assert not prof.feasible
    # the summary's tension range leaves out the poses without an equilibrium
    bad = np.isin(prof.tension_status, ("singular", "infeasible"))
    assert bad.any() and not bad.all()
    summ = prof.summary()
    assert summ["min_tension"] == prof.tensions[~bad].min()
    assert summ["max_tension"] == prof.tensions[~bad].max()
    assert any(v["quantity"] == "equilibrium" for v in summ["violations"])


def test_summary_keys(cdsmg_b):
    s = joint_space_profile(cdsmg_b, reference_trajectory(), rate=20.0).summary()
    for key in (
        "duration_s",
        "samples",
        "max_cable_speed",
        "min_tension",
        "max_tension",
        "feasible",
        "violations",
    ):
        assert key in s
    assert s["duration_s"] == 70.0 and s["samples"] == 1401
    assert 1.0 <= s["min_tension"] < s["max_tension"] <= 150.0


def test_bad_arguments(cdsmg_b, cdsmg_a):
    traj = reference_trajectory()
    with pytest.raises(InputError, match="dynamics"):
        joint_space_profile(cdsmg_b, traj, dynamics="dynamic")
    with pytest.raises(InputError, match="rate"):
        joint_space_profile(cdsmg_b, traj, rate=0)
    with pytest.raises(InputError, match="method 'exact'"):
        joint_space_profile(cdsmg_a, traj, rate=1, method="exact")
    with pytest.raises(ShapeError, match="gamma"):
        joint_space_profile(cdsmg_b, traj, rate=1, gamma=np.zeros(3))
    with pytest.raises(InputError, match="trajectory"):
        joint_space_profile(cdsmg_b, np.zeros((3, 4)))
    s = traj.sample(rate=1.0)
    bad = type(s)(**{**s.__dict__, "position": np.where(s.t[:, None] > 30, np.nan, s.position)})
    with pytest.raises(InputError, match="sample.position: expected finite"):
        joint_space_profile(cdsmg_b, bad)
    short = type(s)(**{**s.__dict__, "alpha": s.alpha[:-1]})
    with pytest.raises(ShapeError, match=r"sample.alpha: expected shape \(71,\)"):
        joint_space_profile(cdsmg_b, short)


def test_first_time_is_the_earliest_even_for_unsorted_times(cdsmg_b, rng):
    traj = _fast(cdsmg_b)
    t = np.linspace(0, 0.05, 501)
    ordered = joint_space_profile(cdsmg_b, traj, times=t)
    shuffled = joint_space_profile(cdsmg_b, traj, times=rng.permutation(t))
    a = {(v["quantity"], v["name"]): v for v in ordered.violations}
    b = {(v["quantity"], v["name"]): v for v in shuffled.violations}
    assert a.keys() == b.keys() and a
    for k in a:
        assert a[k]["first_time"] == b[k]["first_time"]
        assert a[k]["count"] == b[k]["count"]
        assert a[k]["value"] == pytest.approx(b[k]["value"])
