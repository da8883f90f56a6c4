"""Trajectories with orientation: SO(3) interpolation, joint space, d'Alembert tensions,
export, reconstruction and simulation of a rotating platform (the 8-cable example), each
checked against a computation written here, and the bad-input lines of the CLI."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import lsq_linear

import cablekit as ck
from cablekit.cli import main
from cablekit.errors import InputError
from cablekit.spatial import EULER_SEQUENCES
from cablekit.trajectory import (
    QuinticSegment,
    Trajectory,
    joint_space_profile,
    load_waypoints,
    read_motor_log,
    reconstruct_trajectory,
)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SPATIAL_8 = EXAMPLES / "robots" / "spatial-8.yaml"
PLANAR_4 = EXAMPLES / "robots" / "planar-body-4.yaml"


@pytest.fixture(scope="module")
def spatial8():
    return ck.load_robot(SPATIAL_8)


def _vee(W):
    return np.stack([W[..., 2, 1], W[..., 0, 2], W[..., 1, 0]], axis=-1)


def _rot(axis, angle):
    """An elementary rotation written out (independent of cablekit)."""
    c, s = np.cos(angle), np.sin(angle)
    i = "xyz".index(axis.lower())
    j, k = (i + 1) % 3, (i + 2) % 3
    R = np.eye(3)
    R[j, j], R[j, k], R[k, j], R[k, k] = c, -s, s, c
    return R


def _random_waypoints(rng, n=4):
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.8, 1.5, n - 1))])
    q = np.zeros((n, 4))
    q[:, :3] = [0.0, 0.0, 1.5] + rng.uniform(-0.2, 0.2, (n, 3))
    R = ck.rotation_from_rpy(rng.uniform(-0.6, 0.6, (n, 3)))
    w = rng.normal(0.0, 0.3, (n, 3))
    dw = rng.normal(0.0, 0.3, (n, 3))
    return t, q, R, w, dw


# ------------------------------------------------------------------ SO(3) interpolation
@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_angular_velocity_and_acceleration_are_finite_differences_of_R(seed):
    rng = np.random.default_rng(seed)
    t, q, R, w, dw = _random_waypoints(rng)
    tr = Trajectory.from_waypoints(
        t, q, rotations=R, angular_velocities=w, angular_accelerations=dw
    )
    # Exact at the waypoints: rotation, omega and omega_dot are those given.
    s = tr.evaluate(t)
    np.testing.assert_allclose(s.rotation, R, atol=1e-12)
    np.testing.assert_allclose(s.angular_velocity, w, atol=1e-11)
    np.testing.assert_allclose(s.angular_acceleration, dw, atol=1e-9)
    # Between them: omega = vee(R_dot R^T), omega_dot = d omega / dt, by central differences.
    tt = np.linspace(t[0] + 0.01, t[-1] - 0.01, 37)
    # Central differences straddling a via point see the jump of the jerk there: keep the
    # sample times at least 2h = 2e-4 s away from the waypoints.
    tt = tt[np.min(np.abs(tt[:, None] - t[None, :]), axis=1) > 2e-4]
    h = 1e-5
    mid = tr.evaluate(tt)
    Rd = (tr.evaluate(tt + h).rotation - tr.evaluate(tt - h).rotation) / (2 * h)
    w_fd = _vee(Rd @ np.swapaxes(mid.rotation, -1, -2))
    np.testing.assert_allclose(mid.angular_velocity, w_fd, atol=1e-7)
    h = 1e-4
    dw_fd = (tr.evaluate(tt + h).angular_velocity - tr.evaluate(tt - h).angular_velocity) / (2 * h)
    # Truncation h^2 / 6 |d3 omega / dt3|, up to ~1e3 rad/s^4 on these segments.
    np.testing.assert_allclose(mid.angular_acceleration, dw_fd, atol=1e-5)
    # Continuous across the via points (the later segment holds the junction).
    for tj in t[1:-1]:
        a, b = tr.evaluate(tj - 1e-9), tr.evaluate(tj)
        np.testing.assert_allclose(a.rotation, b.rotation, atol=1e-8)
        np.testing.assert_allclose(a.angular_velocity, b.angular_velocity, atol=1e-7)
        np.testing.assert_allclose(a.angular_acceleration, b.angular_acceleration, atol=1e-6)


def test_rest_to_rest_is_the_geodesic_with_the_quintic_time_law():
    Ra = ck.rotation_from_rpy([0.1, -0.2, 0.3])
    Rb = ck.rotation_from_rpy([-0.3, 0.25, 1.1])
    seg = QuinticSegment.rest_to_rest(
        0.0, 2.0, [0, 0, 1.5], [0.1, 0, 1.5], start_rotation=Ra, end_rotation=Rb
    )
    tt = np.linspace(0.0, 2.0, 41)
    s = Trajectory([seg]).evaluate(tt)
    # Independent: axis-angle of Ra^T Rb from the trace and the skew part, Rodrigues.
    rel = Ra.T @ Rb
    angle = np.arccos((np.trace(rel) - 1) / 2)
    axis = _vee(rel - rel.T) / (2 * np.sin(angle))
    u = tt / 2.0
    law = 10 * u**3 - 15 * u**4 + 6 * u**5
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    for k, sk in enumerate(law):
        th = sk * angle
        expect = Ra @ (np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K)
        np.testing.assert_allclose(s.rotation[k], expect, atol=1e-12)
    # A fixed axis in F0 (Ra axis): omega = s_dot angle (Ra axis), zero at both ends.
    sd = (30 * u**2 - 60 * u**3 + 30 * u**4) / 2.0
    np.testing.assert_allclose(s.angular_velocity, sd[:, None] * angle * (Ra @ axis), atol=1e-12)
    np.testing.assert_allclose(s.position[:, 0], 0.1 * law, atol=1e-14)


def test_planar_angle_turns_more_than_pi_between_waypoints(tmp_path):
    robot = ck.load_robot(PLANAR_4)
    k = robot.plane_normal
    name = ("roll", "pitch", "yaw")[k]
    f = tmp_path / "turn.csv"
    f.write_text(f"t,x,y,z,{name}\n0,0,0,0,0\n4,0,0,0,4.0\n")
    tr = load_waypoints(f, robot)
    s = tr.evaluate(np.linspace(0, 4, 9))
    from cablekit.spatial import planar_angle

    turned = np.unwrap(planar_angle(s.rotation, k))
    u = np.linspace(0, 1, 9)
    np.testing.assert_allclose(turned, 4.0 * (10 * u**3 - 15 * u**4 + 6 * u**5), atol=1e-12)


# ------------------------------------------------------------------ conventions
@settings(max_examples=40, deadline=None)
@given(
    seq=st.sampled_from(EULER_SEQUENCES),
    a=st.floats(-3.1, 3.1),
    b=st.floats(-1.5, 1.5),
    c=st.floats(-3.1, 3.1),
)
def test_euler_sequences_compose_elementary_rotations_and_round_trip(seq, a, b, c):
    angles = np.array([a, b, c])
    if seq[0].lower() == seq[2].lower():
        angles[1] = abs(b) + 0.05  # a repeated axis: the middle angle in (0, pi)
    R = ck.rotation_from_euler(angles, seq)
    Rs = [_rot(ax, x) for ax, x in zip(seq, angles, strict=True)]
    expect = Rs[2] @ Rs[1] @ Rs[0] if seq.islower() else Rs[0] @ Rs[1] @ Rs[2]
    np.testing.assert_allclose(R, expect, atol=1e-12)
    back = ck.euler_from_rotation(R, seq)
    np.testing.assert_allclose(ck.rotation_from_euler(back, seq), R, atol=1e-10)
    q = ck.quaternion_from_rotation(R)
    assert q[0] >= 0 and abs(np.linalg.norm(q) - 1) < 1e-12
    np.testing.assert_allclose(ck.rotation_from_quaternion(q), R, atol=1e-12)


def test_xyz_is_roll_pitch_yaw_and_ZYX_is_the_same_matrix():
    rpy = np.array([0.3, -0.4, 1.2])
    R = ck.rotation_from_rpy(rpy)
    np.testing.assert_array_equal(ck.rotation_from_euler(rpy, "xyz"), R)
    np.testing.assert_allclose(ck.rotation_from_euler(rpy[::-1], "ZYX"), R, atol=1e-15)
    with pytest.raises(InputError, match="sequence: expected an Euler sequence"):
        ck.rotation_from_euler(rpy, "xxy")


# ------------------------------------------------------------------ end to end (8 cables)
WAYPOINTS_8 = """t,x,y,z,roll,pitch,yaw,omega_z
0,0,0,1.5,0,0,0,0
1.5,0.25,0.1,1.6,0.1,-0.05,0.3,0.2
3,0.0,-0.1,1.45,-0.08,0.06,-0.2,0
"""


def _dalembert_wrench(robot, s):
    """-m a_c and the moment about P of the platform's inertia (Newton-Euler, here)."""
    out = []
    for k in range(len(s.t)):
        R, w, dw = s.rotation[k], s.angular_velocity[k], s.angular_acceleration[k]
        rc = R @ robot.center_of_mass
        ac = s.acceleration[k] + np.cross(dw, rc) + np.cross(w, np.cross(w, rc))
        Iw = R @ robot.inertia @ R.T
        f = -robot.mass * ac
        m = np.cross(rc, f) - Iw @ dw - np.cross(w, Iw @ w)
        gravity_m = np.cross(rc, robot.mass * robot.gravity)
        out.append(np.concatenate([f + robot.mass * robot.gravity, m + gravity_m]))
    return np.array(out)


def _least_norm_tensions(robot, p, R, we):
    """min |tau|^2 s.t. sum_i -tau_i (u_i; r_i x u_i) + w_e = 0 within the limits, from the
    geometry: the bounded least squares of the equilibrium rows weighted 1e5 over tau."""
    r = R @ robot.anchors.T
    v = p[:, None] + r - robot.exit_points.T
    u = v / np.linalg.norm(v, axis=0)
    W = -np.vstack([u, np.cross(r.T, u.T).T])
    lo, hi = robot.tension_limits[:, 0], robot.tension_limits[:, 1]
    big = 1e5
    A = np.vstack([big * W, np.eye(robot.n_cables)])
    b = np.concatenate([-big * we, np.zeros(robot.n_cables)])
    res = lsq_linear(A, b, bounds=(lo, hi), method="bvls", tol=1e-14)
    assert res.success
    return res.x, W


def test_spatial_8_end_to_end_with_orientation(tmp_path, spatial8):
    robot = spatial8
    f = tmp_path / "wp.csv"
    f.write_text(WAYPOINTS_8)
    traj = load_waypoints(f, robot)
    assert traj.has_orientation
    rate = 200.0
    prof = joint_space_profile(robot, traj, rate=rate)
    s = prof.sample
    assert prof.feasible, prof.violations
    # Lengths from the geometry: |p + R b_i - a_i|.
    v = s.position[:, None, :] + np.einsum("tij,mj->tmi", s.rotation, robot.anchors)
    lengths = np.linalg.norm(v - robot.exit_points, axis=-1)
    np.testing.assert_allclose(prof.branch_lengths, lengths, atol=1e-12)
    # Rates and accelerations against central differences of the exact lengths.
    h = 1e-5
    ta = np.linspace(0.05, 2.95, 30)

    def lengths_at(tq):
        ss = traj.evaluate(tq)
        vv = ss.position[:, None, :] + np.einsum("tij,mj->tmi", ss.rotation, robot.anchors)
        return np.linalg.norm(vv - robot.exit_points, axis=-1)

    at = joint_space_profile(robot, traj, times=ta)
    fd1 = (lengths_at(ta + h) - lengths_at(ta - h)) / (2 * h)
    fd2 = (lengths_at(ta + h) - 2 * lengths_at(ta) + lengths_at(ta - h)) / h**2
    np.testing.assert_allclose(at.cable_speeds, fd1, atol=1e-8)
    np.testing.assert_allclose(at.cable_accelerations, fd2, atol=2e-4)
    # Tensions: the d'Alembert wrench and the least-norm solve, both written here.
    we = _dalembert_wrench(robot, at.sample)
    for k in range(0, len(ta), 6):
        tau, W = _least_norm_tensions(robot, at.sample.position[k], at.sample.rotation[k], we[k])
        # The penalty leaves |W tau + w_e| ~ |tau| / big^2: within 1e-6 N.
        np.testing.assert_allclose(at.tensions[k], tau, atol=1e-6)
        np.testing.assert_allclose(W @ at.tensions[k] + we[k], 0.0, atol=1e-9)
    np.testing.assert_allclose(at.external_wrench, we, atol=1e-10)
    # Export: columns for what exists (no pulley), then reconstruct from the motor angles.
    out = prof.save(tmp_path / "traj.csv", rates=True)
    header = next(csv.reader(out.open()))
    assert "alpha" not in header and "alpha_rate" not in header
    assert {"qw", "qx", "qy", "qz", "roll", "pitch", "yaw", "omega_x", "omega_dot_z"} <= set(header)
    t_log, motors = read_motor_log(out, robot)
    rec = reconstruct_trajectory(robot, t_log, motors)
    assert rec.success.all()
    np.testing.assert_allclose(rec.position, s.position, atol=1e-8)
    np.testing.assert_allclose(rec.rotation, s.rotation, atol=1e-8)


def test_mat_and_json_exports_name_what_exists(tmp_path, spatial8):
    import json

    import scipy.io

    f = tmp_path / "wp.csv"
    f.write_text(WAYPOINTS_8)
    prof = joint_space_profile(spatial8, load_waypoints(f, spatial8), rate=50)
    doc = json.loads(prof.save(tmp_path / "t.json").read_text())
    assert "alpha" not in doc["columns"] and "qw" in doc["columns"]
    mat = scipy.io.loadmat(prof.save(tmp_path / "t.mat"), squeeze_me=True)
    fields = mat["trajectory"].dtype.names
    assert "alpha" not in fields and "yaw" in fields
    assert str(mat["units"]["yaw"]) == "rad"


def test_cdsmg_export_keeps_alpha_and_no_orientation(tmp_path, cdsmg_b):
    from cablekit.trajectory import reference_trajectory

    prof = joint_space_profile(cdsmg_b, reference_trajectory(), rate=10)
    cols = prof.columns(rates=True)
    assert "alpha" in cols and "alpha_rate" in cols
    assert not {"qw", "roll", "omega_x"} & set(cols)


# ------------------------------------------------------------------ simulation
def test_simulation_energy_balance_and_rest(spatial8):
    """Damping off: kinetic + gravity + elastic energy changes by the work of the drums,
    dE/dt = -sum_i tau_i (1 + eps_i / 2) rho_dot_i (the free length moves); at rest at
    the start it is the static equilibrium."""
    from cablekit.simulation import simulate
    from cablekit.simulation.dynamics import dynamics_model, energy

    robot = spatial8.replace(damping=np.zeros(spatial8.n_cables))
    Ra = ck.rotation_from_rpy([0.0, 0.0, 0.0])
    Rb = ck.rotation_from_rpy([0.05, -0.04, 0.15])
    seg = QuinticSegment.rest_to_rest(
        0.0, 1.0, [0, 0, 1.5], [0.05, 0.02, 1.55], start_rotation=Ra, end_rotation=Rb
    )
    traj = Trajectory([seg])
    res = simulate(robot, traj, output_rate=2000.0, drive_rate=4000.0, dt=1e-4)
    assert res.status == "ok"
    eq = res.initial_equilibrium
    assert eq.success and np.abs(eq.residual).max() < 1e-6
    # At rest on the equilibrium: the first recorded velocities are zero.
    assert np.abs(res.states[0, 7:13]).max() == 0.0
    model = dynamics_model(robot)
    from cablekit.simulation.simulator import drive_from_trajectory

    # The drive the simulation used (its default: the pre-tensioned lengths).
    drive, _, _ = drive_from_trajectory(robot, traj, rate=4000.0, pretension=True)
    rho, rho_rate = drive.evaluate(res.t)
    E = energy(model, res.states, rho)
    # The drum power from the recorded tensions and strains (eps = tau / EA).
    eps = res.tensions / robot.stiffness
    power = -(res.tensions * (1 + eps / 2) * rho_rate).sum(axis=-1)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(res.t))])
    scale = np.abs(power).max() * (res.t[-1] - res.t[0])
    assert scale > 1.0
    # The trapezoid rule on 2 kHz samples leaves ~2e-6 of the scale.
    np.testing.assert_allclose(E - E[0], work, atol=2e-5 * scale)
    # The drum rates given at the drive samples (u_i . (v + omega x R b_i)) are the
    # derivatives of the drum lengths (IK with the rotation): central differences at 4 kHz.
    fd = (drive.rho[2:] - drive.rho[:-2]) / (2 * drive.dt)
    np.testing.assert_allclose(drive.rho_rate[1:-1], fd, atol=1e-6)
    # The platform follows the commanded orientation within the cables' stretch.
    from cablekit.spatial import vector_from_rotation

    err = vector_from_rotation(np.swapaxes(res.reference_rotation, -1, -2) @ res.rotation)
    assert np.abs(err).max() < 0.02
    assert "alpha" not in res.to_columns()


def test_static_equilibrium_of_a_rotated_platform_holds_still(spatial8):
    """A constant drive at a rotated pose: the run starts on the equilibrium and stays."""
    from cablekit.simulation import simulate

    R = ck.rotation_from_rpy([0.1, 0.05, -0.2])
    seg = QuinticSegment.rest_to_rest(
        0.0, 0.3, [0.1, 0, 1.4], [0.1, 0, 1.4], start_rotation=R, end_rotation=R
    )
    res = simulate(spatial8, Trajectory([seg]))
    assert res.status == "ok"
    assert np.abs(res.position - res.position[0]).max() < 1e-9
    assert np.abs(res.rotation - res.rotation[0]).max() < 1e-9
    # Equilibrium: the cable forces balance the weight (computed here from the tensions).
    eq = res.initial_equilibrium
    r = eq.rotation @ spatial8.anchors.T
    v = eq.position[:, None] + r - spatial8.exit_points.T
    u = v / np.linalg.norm(v, axis=0)
    force = -(u * eq.tensions).sum(axis=1) + spatial8.mass * spatial8.gravity
    assert np.abs(force).max() < 1e-5 * spatial8.mass * 9.81


# ------------------------------------------------------------------ bad input (CLI)
def _one_line_error(capsys):
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0]
    return err[0]


def test_orientation_for_a_translational_robot_is_refused(tmp_path, capsys):
    f = tmp_path / "wp.csv"
    f.write_text("t,x,y,z,alpha,yaw\n0,0,0,1.2,0,0\n2,0,0,1.3,0,0.2\n")
    out = tmp_path / "out"
    assert main(["trajectory", "cdsmg-b", "--waypoints", str(f), "--out", str(out)]) == 1
    line = _one_line_error(capsys)
    assert "column 'yaw'" in line and "fixed orientation" in line
    assert not out.exists()


def test_alpha_for_a_robot_without_pulley_is_refused(tmp_path, capsys):
    f = tmp_path / "wp.csv"
    f.write_text("t,x,y,z,alpha\n0,0,0,1.5,0\n2,0,0,1.6,0\n")
    out = tmp_path / "out"
    for cmd in (
        ["trajectory", str(SPATIAL_8), "--waypoints", str(f), "--out", str(out)],
        ["simulate", str(SPATIAL_8), "--trajectory", str(f), "--out", str(out)],
        ["view", str(SPATIAL_8), "--waypoints", str(f), "--out", str(tmp_path / "v.html")],
    ):
        assert main(cmd) == 1
        line = _one_line_error(capsys)
        assert "column 'alpha'" in line and "no pulley" in line
    assert not out.exists() and not (tmp_path / "v.html").exists()


def test_reference_is_refused_alike_without_a_pulley(tmp_path, capsys):
    for cmd in (
        ["trajectory", str(SPATIAL_8), "--reference"],
        ["simulate", str(SPATIAL_8), "--reference"],
        ["view", str(SPATIAL_8), "--reference", "--out", str(tmp_path / "v.html")],
    ):
        assert main(cmd) == 1
        line = _one_line_error(capsys)
        assert line.startswith("error: --reference:") and "no pulley" in line
    assert not (tmp_path / "v.html").exists()


def test_an_euler_sequence_that_does_not_exist(tmp_path, capsys):
    f = tmp_path / "wp.csv"
    f.write_text(WAYPOINTS_8)
    out = tmp_path / "out"
    argv = ["trajectory", str(SPATIAL_8), "--waypoints", str(f), "--euler", "xxz"]
    assert main(argv + ["--out", str(out)]) == 1
    line = _one_line_error(capsys)
    assert "--euler" in line and "'xxz'" in line
    assert not out.exists()


def test_degrees_and_an_angle_above_two_pi(tmp_path, capsys, spatial8):
    f = tmp_path / "wp.csv"
    f.write_text("t,x,y,z,roll,pitch,yaw\n0,0,0,1.5,0,0,0\n2,0,0,1.5,0,0,20\n")
    with pytest.raises(InputError, match="more than a full turn.*--degrees"):
        load_waypoints(f, spatial8)
    tr = load_waypoints(f, spatial8, degrees=True)
    np.testing.assert_allclose(tr.evaluate(2.0).rotation, _rot("z", np.radians(20)), atol=1e-12)


def test_trajectory_simulate_and_view_take_the_same_waypoints(tmp_path, capsys):
    f = tmp_path / "wp.csv"
    f.write_text(WAYPOINTS_8)
    argv = ["trajectory", str(SPATIAL_8), "--waypoints", str(f), "--rate", "50"]
    assert main(argv + ["--out", str(tmp_path / "t"), "--no-plots", "--json"]) == 0
    assert main(["simulate", str(SPATIAL_8), "--trajectory", str(f), "--duration", "0.2"]) == 0
    html = tmp_path / "v.html"
    assert (
        main(["view", str(SPATIAL_8), "--waypoints", str(f), "--frames", "20", "-o", str(html)])
        == 0
    )
    assert html.stat().st_size > 0
    # The exported table drives the simulation too (sampled rows with the quaternion).
    table = tmp_path / "t" / "trajectory.csv"
    assert main(["simulate", str(SPATIAL_8), "--trajectory", str(table), "--duration", "0.2"]) == 0
    capsys.readouterr()


def test_planar_body_turning_in_its_plane(tmp_path):
    """The planar 4-cable body: its one angle interpolated, exported unwrapped, the exact
    tensions on (fx, fy, mz) against a solve of the d'Alembert wrench written here, and the
    angle back from the motor log."""
    robot = ck.load_robot(PLANAR_4)
    f = tmp_path / "p.csv"
    f.write_text("t,x,y,z,yaw,omega_z\n0,0,0,0,0,0\n2,0.2,0.1,0,0.3,0.1\n4,0,0,0,-0.2,0\n")
    prof = joint_space_profile(robot, load_waypoints(f, robot), rate=100)
    s = prof.sample
    assert prof.feasible
    yaw = np.arctan2(s.rotation[:, 1, 0], s.rotation[:, 0, 0])
    cols = prof.columns(rates=True)
    np.testing.assert_allclose(cols["yaw"], yaw, atol=1e-14)
    assert "roll" not in cols and "omega_x" not in cols and "alpha" not in cols
    for k in range(0, len(s.t), 50):
        R, w, dw = s.rotation[k], s.angular_velocity[k], s.angular_acceleration[k]
        rc = R @ robot.center_of_mass
        ac = s.acceleration[k] + np.cross(dw, rc) + np.cross(w, np.cross(w, rc))
        f_in = robot.mass * (robot.gravity - ac)
        m_in = np.cross(rc, f_in) - (R @ robot.inertia @ R.T) @ dw
        r = R @ robot.anchors.T
        v = s.position[k][:, None] + r - robot.exit_points.T
        u = v / np.linalg.norm(v, axis=0)
        W = -np.vstack([u[:2], np.cross(r.T, u.T).T[2:]])
        we = np.array([f_in[0], f_in[1], m_in[2]])
        np.testing.assert_allclose(W @ prof.tensions[k] + we, 0.0, atol=1e-9)
    t, motors = read_motor_log(prof.save(tmp_path / "p-out.csv"), robot)
    rec = reconstruct_trajectory(robot, t, motors)
    assert rec.success.all()
    np.testing.assert_allclose(rec.rotation, s.rotation, atol=1e-9)


def test_yaml_waypoints_in_every_form_give_the_csv_trajectory(tmp_path, spatial8):
    csv_file = tmp_path / "wp.csv"
    csv_file.write_text(WAYPOINTS_8)
    ref = load_waypoints(csv_file, spatial8).evaluate(np.linspace(0, 3, 13))
    R1 = _rot("z", 0.3) @ _rot("y", -0.05) @ _rot("x", 0.1)
    R2 = _rot("z", -0.2) @ _rot("y", 0.06) @ _rot("x", -0.08)
    q1 = ck.quaternion_from_rotation(R1).tolist()
    forms = {
        "rpy": (
            "rpy: [0, 0, 0]",
            "rpy: [0.1, -0.05, 0.3], angular_velocity: [0, 0, 0.2]",
            "rpy: [-0.08, 0.06, -0.2]",
        ),
        "quaternion": (
            "quaternion: [1, 0, 0, 0]",
            f"quaternion: {q1}, angular_velocity: [0, 0, 0.2]",
            f"quaternion: {ck.quaternion_from_rotation(R2).tolist()}",
        ),
        "rotation": (
            "rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]",
            f"rotation: {R1.tolist()}, angular_velocity: [0, 0, 0.2]",
            f"rotation: {R2.tolist()}",
        ),
        "euler": (
            "euler: [0, 0, 0]",
            "euler: [17.188733853924695, -2.864788975654116, 5.729577951308232], "
            "angular_velocity: [0, 0, 0.2]",
            "euler: [-11.459155902616464, 3.437746770784939, -4.583662361046586]",
        ),
    }
    for name, (a, b, c) in forms.items():
        head = "euler: ZYX\ndegrees: true\n" if name == "euler" else ""
        f = tmp_path / f"{name}.yaml"
        f.write_text(
            f"{head}waypoints:\n"
            f"  - {{t: 0, position: [0, 0, 1.5], {a}}}\n"
            f"  - {{t: 1.5, position: [0.25, 0.1, 1.6], {b}}}\n"
            f"  - {{t: 3, position: [0.0, -0.1, 1.45], {c}}}\n"
        )
        got = load_waypoints(f, spatial8).evaluate(np.linspace(0, 3, 13))
        np.testing.assert_allclose(got.rotation, ref.rotation, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(got.angular_velocity, ref.angular_velocity, atol=1e-12)
