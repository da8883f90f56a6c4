"""Joint-space trajectories over exit pulleys: routed lengths, rates and accelerations
against central differences of the routed lengths (a rotating 8-cable platform and cdsmg-b
with its loop), tensions in equilibrium with the routed wrench matrix, limits, and the
export read back by reconstruction."""

from __future__ import annotations

import numpy as np
import pytest

import cablekit as ck
from cablekit.model import builtin_text
from cablekit.model.compile import compile_spec
from cablekit.model.io import parse_spec, yaml_load
from cablekit.trajectory import (
    joint_space_profile,
    load_waypoints,
    read_motor_log,
    reconstruct_trajectory,
)
from cablekit.trajectory.reference import reference_trajectory
from conftest import EXAMPLES

WAYPOINTS_8 = """t,x,y,z,roll,pitch,yaw,omega_z
0,0,0,1.5,0,0,0,0
1.5,0.25,0.1,1.6,0.1,-0.05,0.3,0.2
3,0.0,-0.1,1.45,-0.08,0.06,-0.2,0
"""


def compiled(data):
    return compile_spec(parse_spec(data))


@pytest.fixture(scope="module")
def pulley8():
    data = yaml_load((EXAMPLES / "robots" / "spatial-8.yaml").read_text())
    data["cable_defaults"]["exit_pulley"] = {"radius": 0.05, "axis": [0.0, 0.0, -1.0]}
    for c in data["cables"][4:]:
        c["exit_pulley"] = {"radius": 0.05, "axis": [0.0, 0.0, 1.0]}
    data["cables"][1]["exit_pulley"] = {"radius": 0.08, "axis": [0.3, -0.2, -1.0]}
    robot = compiled(data)
    # One straight branch among the routed ones.
    return robot.replace(
        exit_pulley_radius=np.where(np.arange(8) == 6, 0.0, robot.exit_pulley_radius)
    )


@pytest.fixture(scope="module")
def cdsmg_pulleys():
    data = yaml_load(builtin_text("cdsmg-b"))
    data["cable_defaults"]["exit_pulley"] = {"radius": 0.03, "axis": [0.0, 0.0, -1.0]}
    return compiled(data)


def _fd(lengths_at, ta, h):
    lp, l0, lm = lengths_at(ta + h), lengths_at(ta), lengths_at(ta - h)
    return (lp - lm) / (2 * h), (lp - 2 * l0 + lm) / h**2


def test_rotating_platform_rates_against_central_differences(tmp_path, pulley8):
    robot = pulley8
    f = tmp_path / "wp.csv"
    f.write_text(WAYPOINTS_8)
    traj = load_waypoints(f, robot)
    ta = np.linspace(0.05, 2.95, 80)
    prof = joint_space_profile(robot, traj, times=ta)
    s = prof.sample
    assert prof.feasible, prof.violations
    np.testing.assert_allclose(
        prof.branch_lengths, ck.branch_lengths(robot, s.position, s.rotation), rtol=1e-13
    )
    straight = joint_space_profile(robot.replace(exit_pulley_radius=np.zeros(8)), traj, times=ta)
    assert np.abs(prof.branch_lengths - straight.branch_lengths).max() > 1e-3

    def lengths_at(tq):
        ss = traj.evaluate(tq)
        return ck.branch_lengths(robot, ss.position, ss.rotation)

    fd1, fd2 = _fd(lengths_at, ta, 1e-5)
    np.testing.assert_allclose(prof.cable_speeds, fd1, atol=1e-8)
    # Central differences at h = 1e-5 s agree to 2.4e-5 m/s^2 here; the straight curvature
    # (|w|^2 - (t.w)^2) / L_f in place of the routed Hessian is off by 1.5e-3.
    np.testing.assert_allclose(prof.cable_accelerations, fd2, atol=1e-4)
    # Tensions balance the routed wrench matrix and the d'Alembert wrench.
    W = ck.wrench_matrix(robot, s.position, s.rotation)
    res = np.einsum("tij,tj->ti", W, prof.tensions) + prof.external_wrench
    assert np.abs(res).max() < 1e-8
    # Drum angles from the routed lengths: the motor angles read back as the poses.
    out = prof.save(tmp_path / "traj.csv", rates=True)
    t_log, motors = read_motor_log(out, robot)
    rec = reconstruct_trajectory(robot, t_log, motors)
    assert rec.success.all()
    np.testing.assert_allclose(rec.position, s.position, atol=1e-8)
    np.testing.assert_allclose(rec.rotation, s.rotation, atol=1e-8)


def test_loop_robot_rates_and_tensions(cdsmg_pulleys):
    """cdsmg-b over 0.03 m exit pulleys along the paper's test trajectory (orientation
    locked, the pulley angle alpha turning): paid-out rates against central differences
    of the routed paid-out lengths, tensions (compiled) against the NumPy solve."""
    robot = cdsmg_pulleys
    traj = reference_trajectory()
    ta = np.linspace(0.5, 69.5, 120)
    prof = joint_space_profile(robot, traj, times=ta)
    ref = joint_space_profile(robot, traj, times=ta, backend="numpy")
    assert prof.feasible, prof.violations

    def rho_at(tq):
        ss = traj.evaluate(tq)
        return ck.inverse_kinematics(
            robot, ss.position, alpha=ss.alpha, backend="numpy"
        ).cable_lengths

    fd1, fd2 = _fd(rho_at, ta, 1e-4)
    np.testing.assert_allclose(prof.cable_speeds, fd1, atol=1e-8)
    np.testing.assert_allclose(prof.cable_accelerations, fd2, atol=1e-5)
    for name in ("cable_lengths", "motor_angles", "motor_rates", "cable_accelerations"):
        np.testing.assert_allclose(getattr(prof, name), getattr(ref, name), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(prof.tensions, ref.tensions, rtol=1e-7, atol=1e-7)
    straight = ck.load_robot("cdsmg-b")
    base = joint_space_profile(straight, traj, times=ta)
    # The wheels change the tensions, by little (3 cm wheels on a 3 m frame).
    dt = np.abs(prof.tensions - base.tensions).max()
    assert 1e-3 < dt < 0.05 * np.abs(base.tensions).max()


def test_degenerate_sample_is_a_limit_not_nan(pulley8):
    """A path through a pose with an anchor on a swivel axis: flagged degenerate in the
    limits, finite numbers."""
    from cablekit.trajectory import QuinticSegment, Trajectory

    a, b = pulley8.exit_points[4], pulley8.anchors[4]
    on_axis = a - b + [0.0, 0.0, 1.0]
    seg = QuinticSegment.rest_to_rest(0.0, 1.0, on_axis, on_axis + [0.2, 0.0, 0.0])
    traj = Trajectory((seg,))
    prof = joint_space_profile(pulley8, traj, times=np.linspace(0.0, 1.0, 11))
    assert prof.degenerate[0] and not prof.degenerate[-1]
    assert any(v["quantity"] == "degenerate" for v in prof.violations)
    for name in ("branch_lengths", "cable_speeds", "cable_accelerations", "motor_rates"):
        assert np.all(np.isfinite(getattr(prof, name))), name
