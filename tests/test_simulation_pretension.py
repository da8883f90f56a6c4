"""Set-point pre-tension: the drums pay out the free lengths that carry the planned tensions,
``L_i = l_i / (1 + tau_i / EA_i)``, so the elastic platform sits where it is commanded.

Checked here: the compensation against the stretch computed from the geometry and the
statics; the static equilibrium of the compensated lengths is the commanded pose with the
planned tensions; along the 8-cable example trajectory no cable goes slack and the tracking
error drops (the rigid lengths let four cables go slack and the platform sink by ~1 mm).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
from cablekit.simulation import (
    SimulationOptions,
    drive_from_trajectory,
    simulate,
    static_equilibrium,
)
from cablekit.simulation import experiment as experiment_module
from cablekit.simulation.simulator import planned_tensions
from cablekit.trajectory import load_waypoints

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"
# The spatial-8 waypoints of the end-to-end chain (tests/test_end_to_end.py).
WAYPOINTS = (
    "t,x,y,z,roll,pitch,yaw\n0,0,0,1.5,0,0,0\n1.5,0.3,0.2,1.7,0.1,-0.05,0.3\n"
    "3,-0.2,-0.1,1.4,-0.08,0.06,-0.2\n"
)


@pytest.fixture(scope="module")
def s8():
    return ck.load_robot(EXAMPLES / "spatial-8.yaml")


@pytest.fixture()
def traj(s8, tmp_path):
    path = tmp_path / "w.csv"
    path.write_text(WAYPOINTS)
    return load_waypoints(path, s8)


def test_compensation_is_the_stretch_under_the_planned_tensions(s8, traj):
    rigid, s, _ = drive_from_trajectory(s8, traj, rate=100.0)
    comp, _, _ = drive_from_trajectory(s8, traj, rate=100.0, pretension=True)
    # At the start the platform is at rest: the planned tensions are the static ones.
    p0, R0 = s.position[0], s.rotation[0]
    l0 = np.linalg.norm(p0 + s8.anchors @ R0.T - s8.exit_points, axis=-1)
    tau0 = ck.solve_tensions(s8, p0, rotation=R0).tensions
    np.testing.assert_allclose(rigid.rho[0] - comp.rho[0], l0 - l0 / (1 + tau0 / s8.stiffness))
    # Along the motion: the quasi-static plan.
    tau = planned_tensions(s8, s)
    l = np.linalg.norm(
        s.position[:, None, :] + np.einsum("tij,mj->tmi", s.rotation, s8.anchors)
        - s8.exit_points,
        axis=-1,
    )  # fmt: skip
    np.testing.assert_allclose(rigid.rho - comp.rho, l * tau / (s8.stiffness + tau), atol=1e-15)
    assert (tau >= s8.tension_limits[:, 0] - 1e-9).all()
    # The compensation's rate is the derivative of the stretch: against central differences
    # of the stretch sampled ten times finer.
    fine_r, fs, _ = drive_from_trajectory(s8, traj, rate=1000.0)
    fine_c, _, _ = drive_from_trajectory(s8, traj, rate=1000.0, pretension=True)
    d_rate = np.gradient(fine_r.rho - fine_c.rho, fs.t, axis=0)[::10]
    # (to 2e-6 m/s: the jerk jumps where segments join, smoothed by the differences)
    np.testing.assert_allclose(rigid.rho_rate - comp.rho_rate, d_rate, atol=2e-6)


def test_equilibrium_of_compensated_lengths_is_the_commanded_pose(s8):
    p = np.array([0.3, -0.2, 1.7])
    R = ck.rotation_from_rpy([0.05, -0.1, 0.2])
    ik = ck.inverse_kinematics(s8, p, rotation=R)
    tau = ck.solve_tensions(s8, p, rotation=R).tensions
    L = ik.branch_lengths / (1 + tau / s8.stiffness)
    eq = static_equilibrium(s8, L, initial_position=p, initial_rotation=R)
    assert eq.success
    np.testing.assert_allclose(eq.position, p, atol=1e-9)
    np.testing.assert_allclose(eq.rotation, R, atol=1e-9)
    np.testing.assert_allclose(eq.tensions, tau, rtol=1e-6, atol=1e-6)
    # The rigid lengths instead: the platform sags and the lower cables lose tension.
    sag = static_equilibrium(s8, ik.branch_lengths, initial_position=p, initial_rotation=R)
    assert np.linalg.norm(sag.position - p) > 2e-4


@pytest.mark.parametrize("name", ["spatial-8", "spatial-12"])
def test_no_cable_goes_slack_and_the_platform_tracks(name, tmp_path):
    robot = ck.load_robot(EXAMPLES / f"{name}.yaml")
    path = tmp_path / "w.csv"
    path.write_text(WAYPOINTS)
    traj = load_waypoints(path, robot)
    rigid = simulate(robot, traj, output_rate=200.0, pretension=False)
    comp = simulate(robot, traj, output_rate=200.0)  # the default
    assert rigid.status == comp.status == "ok"
    e_rigid = np.linalg.norm(rigid.position - rigid.reference_position, axis=1)
    e_comp = np.linalg.norm(comp.position - comp.reference_position, axis=1)
    # Rigid lengths: cables that hold the platform down go slack, it sinks by ~1 mm.
    assert rigid.slack.any() and e_rigid.max() > 5e-4
    # Compensated: every cable stays taut, above its lower limit, and the platform tracks.
    assert not comp.slack.any() and comp.slack_events.sum() == 0
    assert comp.tensions.min() > 0.99 * robot.tension_limits[:, 0].min()
    assert e_comp.max() < 0.02 * e_rigid.max()
    assert e_comp.max() < 2e-5
    # The simulated tensions are the planned ones (the dynamic transients aside).
    s = traj.evaluate(comp.t)
    plan = planned_tensions(robot, s)
    assert np.abs(comp.tensions - plan).max() < 0.01 * plan.max()


def test_option_off_and_bad_input(s8, traj):
    assert SimulationOptions().pretension is True
    with pytest.raises(ck.InputError, match="pretension: expected True or False"):
        SimulationOptions(pretension="yes")
    a, _, _ = drive_from_trajectory(s8, traj, rate=100.0)
    b, _, _ = drive_from_trajectory(s8, traj, rate=100.0, pretension=False)
    np.testing.assert_array_equal(a.rho, b.rho)


def test_the_tilt_experiment_keeps_the_rigid_drive(monkeypatch):
    """The paper's experiment drives the drums to the rigid inverse kinematics: its twin and
    the Monte Carlo over set-ups keep that drive unless asked."""
    seen = []

    def fake(robot, traj, options, **kw):
        seen.append(options.pretension)
        raise RuntimeError("stop")

    monkeypatch.setattr(experiment_module, "run_simulation", fake)
    for kwargs, expected in (({}, False), ({"pretension": True}, True)):
        with pytest.raises(RuntimeError, match="stop"):
            experiment_module.run_tilt_experiment(("cdsmg-b",), **kwargs)
        assert seen[-1] is expected
    with pytest.raises(RuntimeError, match="stop"):
        experiment_module.run_tilt_experiment(("cdsmg-b",), options=SimulationOptions())
    assert seen[-1] is True
    from cablekit.simulation import DEFAULT_ERRORS, errors_model, monte_carlo
    from cablekit.trajectory import reference_trajectory

    monkeypatch.setattr(errors_model, "run_simulation", fake)
    robot = ck.load_robot("cdsmg-b")
    for kwargs, expected in (({}, False), ({"pretension": True}, True)):
        with pytest.raises(RuntimeError, match="stop"):
            monte_carlo(robot, reference_trajectory(), DEFAULT_ERRORS, 1, workers=1, **kwargs)
        assert seen[-1] is expected
