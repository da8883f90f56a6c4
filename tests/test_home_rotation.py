"""A turning platform whose waypoints give no orientation holds its home rotation (the robot
file's ``home``), not R = I: in the joint-space profile, its export and the simulation.

Lengths and tensions are checked against the geometry with the home rotation written here
(``R = Rz(yaw)`` for a home given as a yaw).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
from cablekit.model.io import parse_spec, yaml_load
from cablekit.model.robot import Robot
from cablekit.orientation import held_rotation
from cablekit.simulation import simulate
from cablekit.trajectory import joint_space_profile, load_waypoints

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"
YAW = 0.35


def Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _turned(name, **home):
    d = yaml_load((EXAMPLES / f"{name}.yaml").read_text())
    d["home"] = {**d["home"], **home}
    return Robot.from_spec(parse_spec(d))


@pytest.fixture(scope="module")
def s8():
    return _turned("spatial-8", rpy=[0.0, 0.0, YAW])


def _waypoints(tmp_path, robot, rows):
    path = tmp_path / "w.csv"
    path.write_text("t,x,y,z\n" + "".join(",".join(map(str, r)) + "\n" for r in rows))
    return load_waypoints(path, robot)


def _wrench_matrix(robot, p, R):
    r = robot.anchors @ R.T
    v = p + r - robot.exit_points
    u = v / np.linalg.norm(v, axis=-1, keepdims=True)
    return -np.concatenate([u, np.cross(r, u)], axis=-1).T


def test_held_rotation(s8):
    np.testing.assert_allclose(held_rotation(s8), Rz(YAW), atol=1e-15)
    assert held_rotation(ck.load_robot(EXAMPLES / "spatial-8.yaml")) is None  # home R = I
    assert held_rotation(ck.load_robot("cdsmg-b")) is None  # orientation locked


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_profile_holds_the_home_rotation(s8, tmp_path, backend):
    traj = _waypoints(tmp_path, s8, [(0, 0, 0, 1.5), (2, 0.3, -0.2, 1.7), (4, 0, 0, 1.5)])
    prof = joint_space_profile(s8, traj, rate=20, backend=backend)
    s = prof.sample
    np.testing.assert_allclose(s.rotation, np.broadcast_to(Rz(YAW), s.rotation.shape), atol=1e-15)
    np.testing.assert_array_equal(s.angular_velocity, 0.0)
    v = s.position[:, None, :] + s8.anchors @ Rz(YAW).T - s8.exit_points
    np.testing.assert_allclose(prof.cable_lengths, np.linalg.norm(v, axis=-1), atol=1e-12)
    # The quasi-static tensions balance weight and m a with W of the turned platform.
    for k in range(0, len(s.t), 10):
        W = _wrench_matrix(s8, s.position[k], Rz(YAW))
        we = np.concatenate([s8.mass * (s8.gravity - s.acceleration[k]), np.zeros(3)])
        np.testing.assert_allclose(W @ prof.tensions[k] + we, 0.0, atol=1e-8)
    # The same as the waypoints with that orientation written out.
    path = tmp_path / "turned.csv"
    path.write_text(
        f"t,x,y,z,roll,pitch,yaw\n0,0,0,1.5,0,0,{YAW}\n2,0.3,-0.2,1.7,0,0,{YAW}\n"
        f"4,0,0,1.5,0,0,{YAW}\n"
    )
    ref = joint_space_profile(s8, load_waypoints(path, s8), rate=20, backend=backend)
    np.testing.assert_allclose(prof.cable_lengths, ref.cable_lengths, atol=1e-12)
    np.testing.assert_allclose(prof.tensions, ref.tensions, atol=1e-9)
    cols = prof.columns()
    np.testing.assert_allclose(cols["yaw"], YAW, atol=1e-15)


def test_planar_body_holds_its_home_turn(tmp_path):
    robot = _turned("planar-body-4", rpy=[0.0, 0.0, 0.2])
    traj = _waypoints(tmp_path, robot, [(0, 0, 0, 0), (2, 0.2, 0.1, 0)])
    prof = joint_space_profile(robot, traj, rate=20)
    np.testing.assert_allclose(prof.sample.rotation[-1], Rz(0.2), atol=1e-15)
    v = prof.sample.position[:, None, :] + robot.anchors @ Rz(0.2).T - robot.exit_points
    np.testing.assert_allclose(prof.cable_lengths, np.linalg.norm(v, axis=-1), atol=1e-12)


def test_unturned_home_keeps_the_locked_path(tmp_path):
    robot = ck.load_robot(EXAMPLES / "spatial-8.yaml")
    traj = _waypoints(tmp_path, robot, [(0, 0, 0, 1.5), (2, 0.2, 0.1, 1.6)])
    assert joint_space_profile(robot, traj, rate=20).sample.rotation is None


def test_simulation_holds_the_home_rotation(s8, tmp_path):
    traj = _waypoints(tmp_path, s8, [(0, 0, 0, 1.5), (1.5, 0.2, -0.1, 1.6)])
    sim = simulate(s8, traj, output_rate=50.0)
    assert sim.status == "ok", sim.message
    np.testing.assert_allclose(
        sim.reference_rotation, np.broadcast_to(Rz(YAW), sim.reference_rotation.shape)
    )
    # Elastic cables: within a fraction of a degree of the home turn, not of R = I.
    yaw = np.arctan2(sim.rotation[:, 1, 0], sim.rotation[:, 0, 0])
    assert np.abs(yaw - YAW).max() < np.radians(0.2)
    err = np.linalg.norm(sim.position - sim.reference_position, axis=1)
    assert err.max() < 5e-3


def test_a_held_rotation_needs_no_inertia(tmp_path):
    """Held at one rotation, the platform has no rotational inertial load: a robot file
    without inertia gets its quasi-static tensions (a turning trajectory still asks)."""
    d = yaml_load((EXAMPLES / "spatial-8.yaml").read_text())
    d["home"] = {**d["home"], "rpy": [0.0, 0.0, YAW]}
    del d["platform"]["size"]
    robot = Robot.from_spec(parse_spec(d))
    traj = _waypoints(tmp_path, robot, [(0, 0, 0, 1.5), (2, 0.1, 0, 1.6)])
    prof = joint_space_profile(robot, traj, rate=20)
    s = prof.sample
    for k in range(0, len(s.t), 10):
        W = _wrench_matrix(robot, s.position[k], Rz(YAW))
        we = np.concatenate([robot.mass * (robot.gravity - s.acceleration[k]), np.zeros(3)])
        np.testing.assert_allclose(W @ prof.tensions[k] + we, 0.0, atol=1e-8)
    path = tmp_path / "turn.csv"
    path.write_text("t,x,y,z,roll,pitch,yaw\n0,0,0,1.5,0,0,0\n2,0,0,1.5,0,0,0.3\n")
    with pytest.raises(ck.InputError, match="needs the platform's inertia"):
        joint_space_profile(robot, load_waypoints(path, robot), rate=20)
