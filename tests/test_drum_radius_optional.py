"""A robot file without a drum radius: kinematics, statics and the wrench-feasible workspace
work; what needs drum or motor angles (or motor torques) names the missing field.

The reference values are computed here from the geometry (lengths |p + R b_i - a_i|, the
equilibrium W tau + w_e = 0), and the radius-free results are compared with the same robot
given a radius, whose cable-side numbers must not change.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
from cablekit.cli import main
from cablekit.model.io import parse_spec, yaml_load
from cablekit.model.robot import Robot
from cablekit.spatial import rotation_from_rpy
from cablekit.trajectory import joint_space_profile, load_waypoints, reconstruct_trajectory
from cablekit.workspace import evaluate_workspace

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"
NO_RADIUS = r"needs the drum radius r_w \(m\), which the robot file does not give"


def _data(name="spatial-8"):
    return yaml_load((EXAMPLES / f"{name}.yaml").read_text())


def _pair(name="spatial-8", **extra):
    """The example robot with its radius, and the same file without one."""
    d = _data(name)
    d.update(extra)
    with_r = Robot.from_spec(parse_spec(d))
    del d["cable_defaults"]["drum_radius"]
    return with_r, Robot.from_spec(parse_spec(d))


def _write(tmp_path, d, name="r.yaml"):
    import yaml

    path = tmp_path / name
    path.write_text(yaml.safe_dump(d))
    return path


@pytest.fixture(scope="module")
def pair():
    return _pair()


POSES = np.random.default_rng(7).uniform([-0.6, -0.5, 1.1], [0.6, 0.5, 1.9], (80, 3))
RPY = np.random.default_rng(8).uniform(-0.15, 0.15, (80, 3))


def test_loads_without_drums_motors_or_transmission(pair):
    with_r, robot = pair
    assert with_r.has_drum_radius and not robot.has_drum_radius
    # One drum and one motor per cable, named after it, each drum on its own motor.
    assert robot.drum_names == robot.cable_names == robot.motor_names
    np.testing.assert_array_equal(robot.drum_from_motor, np.eye(8))
    assert np.isinf(robot.motor_torque_limit).all() and np.isinf(robot.motor_speed_limit).all()
    with pytest.raises(ck.InputError, match="drum angles " + NO_RADIUS):
        robot.require("drum angles", "drum_radius")
    with_r.require("drum angles", "drum_radius")  # given: no error


@pytest.mark.parametrize("n", [3, 80])  # the NumPy path and the compiled one
def test_inverse_kinematics_lengths_from_the_geometry(pair, n):
    with_r, robot = pair
    p, R = POSES[:n], rotation_from_rpy(RPY[:n])
    ik = ck.inverse_kinematics(robot, p, rotation=R)
    # |p + R b_i - a_i|, written here.
    v = p[:, None, :] + np.einsum("nij,mj->nmi", R, robot.anchors) - robot.exit_points
    np.testing.assert_allclose(ik.cable_lengths, np.linalg.norm(v, axis=-1), rtol=0, atol=1e-12)
    assert ik.reachable.all() and (ik.status == "ok").all()
    assert ik.drum_angles is None and ik.motor_angles is None
    d = ik.to_dict()
    assert "motor_angles" not in d and "drum_angles" not in d
    np.testing.assert_array_equal(
        ik.reachability_residual, ck.inverse_kinematics(with_r, p, rotation=R).reachability_residual
    )


def test_reachability_does_not_need_the_radius(tmp_path):
    """Two cables on one motor's shaft: the residual (m) is the same with any common radius,
    and with none."""
    d = _data()
    d["motors"] = [{"name": f"M{i}"} for i in range(7)]
    d["transmission"] = [{"type": "shaft", "motor": "M0", "drums": ["1", "2"]}] + [
        {"type": "direct", "motor": f"M{i - 2}", "drum": str(i)} for i in range(3, 9)
    ]
    given = Robot.from_spec(parse_spec(d))
    del d["cable_defaults"]["drum_radius"]
    bare = Robot.from_spec(parse_spec(d))
    for n in (3, 80):
        a = ck.inverse_kinematics(given, POSES[:n])
        b = ck.inverse_kinematics(bare, POSES[:n])
        np.testing.assert_allclose(b.reachability_residual, a.reachability_residual, atol=1e-15)
        np.testing.assert_array_equal(b.reachable, a.reachable)
        # Drums 1 and 2 turn together, the motor read from drum 1: drum 2 would slip by
        # their paid-out difference.
        drho = b.cable_lengths[:, :2] - bare.home_paid_out[:2]
        np.testing.assert_allclose(b.reachability_residual[:, 0], 0.0, atol=1e-15)
        np.testing.assert_allclose(
            b.reachability_residual[:, 1], drho[:, 1] - drho[:, 0], atol=1e-15
        )
        assert not b.reachable.any()


def test_statics_balance_without_motor_torques(pair):
    with_r, robot = pair
    res = ck.solve_tensions(robot, POSES)
    ref = ck.solve_tensions(with_r, POSES)
    np.testing.assert_array_equal(res.tensions, ref.tensions)
    np.testing.assert_array_equal(res.feasible, ref.feasible)
    assert res.motor_torques is None and res.to_dict()["motor_torques"] is None
    # W tau + w_e = 0 with W from the unit vectors, written here (R = I: b_i x u_i moments).
    v = POSES[:, None, :] + robot.anchors - robot.exit_points
    u = v / np.linalg.norm(v, axis=-1, keepdims=True)
    W = -np.concatenate([u, np.cross(robot.anchors, u)], axis=-1).transpose(0, 2, 1)
    we = np.concatenate([robot.mass * robot.gravity, np.zeros(3)])
    r = np.einsum("nij,nj->ni", W, res.tensions) + we
    assert np.abs(r[res.feasible]).max() < 1e-9
    assert ck.tension_violations(robot, res.tensions[0]) == []


def test_motor_limits_without_a_radius_are_refused_by_name():
    _, robot = _pair()
    limited = robot.replace(motor_torque_limit=np.full(8, 5.0))
    with pytest.raises(ck.InputError, match=r"statics \(the motor limits\) " + NO_RADIUS):
        ck.solve_tensions(limited, POSES[0])
    with pytest.raises(ck.InputError, match=r"workspace \(the motor limits\) " + NO_RADIUS):
        evaluate_workspace(limited, step=0.5)
    # Without the torque limits the workspace does not need them.
    from cablekit.workspace.conditions import build_problem

    assert np.isinf(build_problem(limited, torque_limits=False).torque_limit).all()


def test_wrench_feasible_workspace_is_the_same(pair):
    with_r, robot = pair
    a = evaluate_workspace(with_r, step=0.25)
    b = evaluate_workspace(robot, step=0.25)
    np.testing.assert_array_equal(a.mask, b.mask)
    assert b.summary()["volume_m3"] == a.summary()["volume_m3"] > 0


def test_what_needs_the_radius_names_it(pair, tmp_path):
    with_r, robot = pair
    with pytest.raises(ck.InputError, match="forward kinematics from motor angles " + NO_RADIUS):
        ck.forward_kinematics(robot, np.zeros(8))
    with pytest.raises(ck.InputError, match="motor torques " + NO_RADIUS):
        ck.motor_torques(robot, np.ones(8))
    with pytest.raises(ck.InputError, match="reconstruction from motor angles " + NO_RADIUS):
        reconstruct_trajectory(robot, [0.0, 1.0], np.zeros((2, 8)))
    from cablekit.simulation import perturb_robot

    with pytest.raises(ck.InputError, match="drum radius errors " + NO_RADIUS):
        perturb_robot(robot, drum_radius_scale=np.zeros(8))
    from cablekit.interop import mjcf_text

    with pytest.raises(ck.InputError, match="an MJCF model " + NO_RADIUS):
        mjcf_text(robot)


def test_trajectory_profile_without_motor_columns(pair, tmp_path):
    with_r, robot = pair
    path = tmp_path / "w.csv"
    path.write_text(
        "t,x,y,z,roll,pitch,yaw\n0,0,0,1.5,0,0,0\n1.5,0.3,0.2,1.7,0.1,0,0.3\n3,0,0,1.5,0,0,0\n"
    )
    traj = load_waypoints(path, robot)
    for backend in ("numba", "numpy"):
        a = joint_space_profile(with_r, load_waypoints(path, with_r), rate=50, backend=backend)
        b = joint_space_profile(robot, traj, rate=50, backend=backend)
        np.testing.assert_array_equal(b.cable_lengths, a.cable_lengths)
        np.testing.assert_array_equal(b.tensions, a.tensions)
        assert b.motor_angles is None and b.motor_rates is None and b.motor_torques is None
        assert b.feasible == a.feasible
        s = b.summary()
        assert s["max_motor_speed"] is None and s["max_motor_torque"] is None
    # Without orientation: the translational compiled path.
    flat = tmp_path / "flat.csv"
    flat.write_text("t,x,y,z\n0,0,0,1.5\n2,0.2,0.1,1.6\n")
    for backend in ("numba", "numpy"):
        a = joint_space_profile(with_r, load_waypoints(flat, with_r), rate=50, backend=backend)
        b = joint_space_profile(robot, load_waypoints(flat, robot), rate=50, backend=backend)
        np.testing.assert_array_equal(b.cable_speeds, a.cable_speeds)
        np.testing.assert_array_equal(b.reachability_residual, a.reachability_residual)
        assert b.motor_angles is None
    with pytest.raises(ck.InputError, match="drum angles " + NO_RADIUS):
        _ = b.drum_angles
    with pytest.raises(ck.InputError, match=r"export for a controller \(motor angles\) "):
        b.save(tmp_path / "out.csv")
    assert not (tmp_path / "out.csv").exists()


def test_simulation_drives_the_same_lengths(pair, tmp_path):
    from cablekit.simulation import drive_from_trajectory

    with_r, robot = pair
    path = tmp_path / "w.csv"
    path.write_text("t,x,y,z\n0,0,0,1.5\n1,0.1,0,1.55\n")
    a, _, motors = drive_from_trajectory(with_r, load_waypoints(path, with_r), rate=200)
    b, _, none = drive_from_trajectory(robot, load_waypoints(path, robot), rate=200)
    assert motors.shape[1] == 8 and none is None
    np.testing.assert_allclose(b.rho, a.rho, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.rho_rate, a.rho_rate, rtol=0, atol=1e-12)


def test_cli(tmp_path, capsys):
    d = _data()
    del d["cable_defaults"]["drum_radius"]
    path = _write(tmp_path, d)
    assert main(["ik", str(path), "--position", "0.1", "0", "1.5"]) == 0
    out = capsys.readouterr().out
    assert "no drum radius" in out and "nan" not in out
    assert main(["statics", str(path), "--position", "0.1", "0", "1.5"]) == 0
    out = capsys.readouterr().out
    assert "tension (N)" in out and "no drum radius" in out
    assert main(["fk", str(path), "--motor-angles", *["0"] * 8]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "forward kinematics from motor angles needs the drum radius" in err[0]
    w = tmp_path / "w.csv"
    w.write_text("t,x,y,z\n0,0,0,1.5\n2,0.2,0.1,1.6\n")
    assert main(["trajectory", str(path), "--waypoints", str(w), "--json"]) == 0
    capsys.readouterr()
    out = tmp_path / "out"
    assert main(["trajectory", str(path), "--waypoints", str(w), "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "export for a controller" in err[0] and "drum_radius" in err[0]
    assert not out.exists()
