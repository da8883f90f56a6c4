"""The elastic simulation over exit pulleys: the compiled right-hand side against the NumPy
reference on random states (routed lengths, forces along the free segments), the static
equilibrium at rest in the dynamics, and a short simulated move that follows its command."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import cablekit as ck
from cablekit.model import builtin_text
from cablekit.model.compile import compile_spec
from cablekit.model.io import parse_spec, yaml_load
from cablekit.simulation import (
    dynamics_model,
    rhs,
    simulate,
    state_from_pose,
    static_equilibrium,
)
from cablekit.simulation.dynamics import Drive, cable_state
from cablekit.simulation.kernels import rhs_kernel
from cablekit.trajectory import QuinticSegment, Trajectory
from conftest import EXAMPLES


@pytest.fixture(scope="module")
def large8():
    return ck.load_robot(EXAMPLES / "robots" / "large-8-pulleys.yaml")


@pytest.fixture(scope="module")
def cdsmg_pulleys():
    data = yaml_load(builtin_text("cdsmg-b"))
    data["cable_defaults"]["exit_pulley"] = {"radius": 0.03, "axis": [0.0, 0.0, -1.0]}
    return compile_spec(parse_spec(data))


def kernel_rhs(model, y, rho, rate):
    dy = np.empty(15)
    tau = np.empty(model.n_cables)
    strain = np.empty(model.n_cables)
    rhs_kernel(y, rho, rate, *model.kernel_arrays(), dy, tau, strain)
    return dy, tau


@pytest.mark.parametrize("name", ["large8", "cdsmg_pulleys"])
def test_kernel_matches_numpy_reference(name, request):
    robot = request.getfixturevalue(name)
    model = dynamics_model(robot)
    assert model.exit_pulleys is not None
    rng = np.random.default_rng(3)
    for _ in range(5):
        p = robot.home_position + rng.normal(0, 0.05, 3)
        R = Rotation.from_rotvec(rng.normal(0, 0.05, 3)).as_matrix()
        a = rng.uniform(-2, 2) if robot.has_loop else 0.0
        y = state_from_pose(
            model, p, R, a, velocity=rng.normal(0, 0.2, 3), angular_velocity=rng.normal(0, 0.3, 3)
        )
        ik = ck.inverse_kinematics(robot, p, alpha=a, rotation=R)
        rho = ik.cable_lengths - rng.uniform(1e-4, 1e-3, robot.n_cables)
        rate = rng.normal(0, 0.05, robot.n_cables)
        dy, tau = kernel_rhs(model, y, rho, rate)
        ref = rhs(model, 0.0, y, Drive.constant(rho))
        cs = cable_state(model, y, rho, np.zeros(robot.n_cables))
        # The routed lengths and directions of the kinematics.
        np.testing.assert_allclose(cs.lengths, ik.branch_lengths, rtol=1e-13)
        np.testing.assert_allclose(cs.unit_vectors, ik.unit_vectors, atol=1e-13)
        dy0, _ = kernel_rhs(model, y, rho, np.zeros(robot.n_cables))
        np.testing.assert_allclose(dy0, ref, rtol=1e-9, atol=1e-9 * np.abs(ref).max())
        assert np.all(tau > 0)


def test_static_equilibrium_is_dynamics_at_rest(cdsmg_pulleys):
    robot = cdsmg_pulleys
    ik = ck.inverse_kinematics(robot, [0.2, -0.1, 1.0], alpha=0.7)
    eq = static_equilibrium(
        robot, ik.cable_lengths, initial_position=[0.2, -0.1, 1.0], initial_alpha=0.7
    )
    assert eq.success, eq.status
    model = dynamics_model(robot)
    y = state_from_pose(model, eq.position, eq.rotation, eq.alpha)
    dy, _ = kernel_rhs(model, y, ik.cable_lengths, np.zeros(robot.n_cables))
    assert np.abs(dy[7:10]).max() < 1e-7
    assert np.abs(dy[10:13]).max() < 1e-6


def test_simulated_move_follows_the_command(large8):
    """A 1 s rest-to-rest move of 0.3 m with the drums at the routed lengths: the platform
    hangs on the upper cables (taut throughout; the lower ones, without pretension, go
    slack) about 1 cm below the command (40 kg on 1.5e6 N cables of about 9 m), and the
    compiled fixed-step and SciPy adaptive engines agree."""
    robot = large8
    p0 = robot.home_position
    seg = QuinticSegment.rest_to_rest(0.0, 1.0, p0, p0 + [0.3, 0.0, 0.0])
    res = simulate(robot, Trajectory((seg,)), duration=1.2, output_rate=200.0, pretension=False)
    assert res.status == "ok", res.message
    assert np.all(np.isfinite(res.position)) and not res.slack[:, :4].any()
    err = res.position - res.reference_position
    assert np.abs(err).max() < 2e-2 and np.abs(err[:, :2]).max() < 2e-3
    ref = simulate(
        robot, Trajectory((seg,)), duration=0.05, output_rate=200.0, engine="scipy",
        pretension=False,
    )  # fmt: skip
    np.testing.assert_allclose(ref.position, res.position[: len(ref.position)], atol=1e-6)
