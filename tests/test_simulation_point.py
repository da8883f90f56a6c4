"""Elastic simulation of point-mass robots (planar and spatial): translational dynamics only,
no inertia asked of the robot file.

Checked against formulas written here: the energy ``m |v|^2 / 2 - m g . x + sum EA s^2 /
(2 L)`` (s > 0), and the static balance ``sum tau_i (a_i - x) / l_i + m g = 0`` with
``tau_i = EA (l_i - L_i) / L_i``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
from cablekit.model.io import parse_spec
from cablekit.model.robot import Robot
from cablekit.simulation import (
    dynamics_model,
    modal_analysis,
    simulate,
    state_from_pose,
    static_equilibrium,
)
from cablekit.simulation.dynamics import Drive
from cablekit.simulation.kernels import integrate_kernel
from cablekit.simulation.simulator import FREE_FALL_LIMIT
from cablekit.trajectory import load_waypoints

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"


def spatial_point(stiffness=4.0e4) -> Robot:
    """A point mass in 3-D under three upper cables and one lower one (redundant by one)."""
    defaults = {"tension_limits": [1.0, 300.0]}
    if stiffness is not None:
        defaults["stiffness"] = stiffness
    return Robot.from_spec(
        parse_spec(
            {
                "name": "point-4",
                "gravity": [0.0, 0.0, -9.81],
                "platform": {"motion": "point", "mass": 3.0},
                "home": {"position": [0.0, 0.0, 1.0]},
                "cable_defaults": defaults,
                "cables": [
                    {"name": "a", "exit": [1.5, 0.0, 2.5], "anchor": [0.0, 0.0, 0.0]},
                    {"name": "b", "exit": [-0.75, 1.3, 2.5], "anchor": [0.0, 0.0, 0.0]},
                    {"name": "c", "exit": [-0.75, -1.3, 2.5], "anchor": [0.0, 0.0, 0.0]},
                    {"name": "d", "exit": [0.0, 0.0, -0.5], "anchor": [0.0, 0.0, 0.0]},
                ],
            }
        )
    )


@pytest.fixture(scope="module", params=["planar-xz-point-3", "point-4"])
def robot(request):
    if request.param == "point-4":
        return spatial_point()
    return ck.load_robot(EXAMPLES / f"{request.param}.yaml")


def _energy(robot, x, v, rho):
    """Kinetic + gravity + elastic energy of a point mass (J), written from the model."""
    l = np.linalg.norm(x[..., None, :] - robot.exit_points, axis=-1)
    s = np.clip(l - rho, 0.0, None)
    elastic = 0.5 * (robot.stiffness * s**2 / rho).sum(axis=-1)
    return 0.5 * robot.mass * (v**2).sum(axis=-1) - robot.mass * x @ robot.gravity + elastic


def _pretensioned(robot, x, extra=2e-3):
    """Free lengths a little shorter than the geometry at x: every cable taut."""
    return np.linalg.norm(x - robot.exit_points, axis=-1) - extra


def test_no_inertia_is_asked_for(robot):
    assert not robot.is_rigid_body
    model = dynamics_model(robot)
    np.testing.assert_array_equal(model.inertia, np.eye(3))
    with pytest.raises(ck.InputError, match="the elastic simulation needs the cables' stiffness"):
        dynamics_model(spatial_point(stiffness=None))


def test_static_equilibrium_balances_the_weight(robot):
    x0 = robot.home_position + (np.array([0.05, 0.0, -0.03]) if robot.plane else [0.05, 0.04, 0])
    rho = _pretensioned(robot, x0)
    eq = static_equilibrium(robot, rho, initial_position=x0)
    assert eq.success, eq.status
    x = eq.position
    d = robot.exit_points - x
    l = np.linalg.norm(d, axis=-1)
    tau = robot.stiffness * np.clip(l - rho, 0, None) / rho
    force = (tau[:, None] * d / l[:, None]).sum(axis=0) + robot.mass * robot.gravity
    assert np.abs(force).max() < 1e-7 * robot.mass * 9.81
    np.testing.assert_allclose(eq.tensions, tau, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(eq.rotation, np.eye(3), atol=0)
    if robot.plane:
        assert x[robot.plane_normal] == 0.0  # stays in its plane
    # Modes: only the translations carry stiffness (a planar point's out-of-plane one from
    # the tensions alone); the rotations, never excited, have none.
    modes = modal_analysis(robot, eq.position, eq.rotation, eq.alpha, paid_out=rho)
    assert modes.highest_angular_frequency > 0
    assert np.count_nonzero(modes.frequencies > 1e-6) == 3


def test_energy_is_conserved_without_damping(robot):
    robot = robot.replace(damping=np.zeros(robot.n_cables))
    x0 = robot.home_position.copy()
    rho = _pretensioned(robot, x0, 5e-3)
    eq = static_equilibrium(robot, rho, initial_position=x0)
    model = dynamics_model(robot)
    kick = np.array([0.05, 0.0, 0.03]) if robot.plane else np.array([0.05, -0.02, 0.03])
    y0 = state_from_pose(model, eq.position, eq.rotation, eq.alpha, velocity=kick)
    drift = {}
    for h in (2e-4, 1e-4):
        n = int(round(0.4 / h))
        drive = Drive.constant(rho)
        out_t, out_y = np.zeros(n // 20 + 2), np.zeros((n // 20 + 2, 15))
        out_tau = np.zeros((n // 20 + 2, robot.n_cables))
        status, rec, _, _ = integrate_kernel(
            y0, 0.0, h, n, 20, drive.t0, drive.dt, drive.rho, drive.rho_rate,
            *model.kernel_arrays(), FREE_FALL_LIMIT, out_t, out_y, out_tau,
            np.zeros(robot.n_cables, dtype=np.int64),
        )  # fmt: skip
        assert status == 0
        y = out_y[:rec]
        E = _energy(robot, y[:, 0:3], y[:, 7:10], rho)
        excess = E[0] - _energy(robot, eq.position, np.zeros(3), rho)
        assert excess > 1e-4
        drift[h] = np.abs(E - E[0]).max() / excess
        # Rotation at rest, the point in its plane.
        assert np.abs(y[:, 10:13]).max() == 0.0
        np.testing.assert_array_equal(y[:, 3:7], np.broadcast_to([1.0, 0, 0, 0], (rec, 4)))
        if robot.plane:
            assert np.abs(y[:, robot.plane_normal]).max() == 0.0
    assert drift[1e-4] < 1e-6
    assert drift[2e-4] / drift[1e-4] > 16  # RK4's error, shrinking like h^5


def test_simulate_a_trajectory(robot, tmp_path):
    path = tmp_path / "w.csv"
    h = robot.home_position
    if robot.plane:
        path.write_text(f"t,x,y,z\n0,{h[0]},0,{h[2]}\n1.5,0.3,0,0.2\n3,-0.2,0,-0.3\n")
    else:
        path.write_text(f"t,x,y,z\n0,{h[0]},{h[1]},{h[2]}\n1.5,0.2,0.1,1.2\n3,-0.1,0,0.9\n")
    traj = load_waypoints(path, robot)
    sim = simulate(robot, traj, duration=3.0, output_rate=50.0)
    assert sim.status == "ok", sim.message
    err = np.linalg.norm(sim.position - sim.reference_position, axis=1)
    assert err.max() < 5e-3
    np.testing.assert_array_equal(sim.rotation, np.broadcast_to(np.eye(3), sim.rotation.shape))
    if robot.plane:
        assert np.abs(sim.position[:, robot.plane_normal]).max() == 0.0
