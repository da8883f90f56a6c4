"""The elastic cable model over exit pulleys: the stretch on the whole routed length, the
force along the free segment, the stiffness matrix against central differences of the
generalised force, the length Hessian against central differences of the free direction,
and the static equilibrium against the routed wrench matrix."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import cablekit as ck
from cablekit.model import builtin_text
from cablekit.model.compile import compile_spec
from cablekit.model.io import parse_spec, yaml_load
from cablekit.simulation import (
    generalized_forces,
    modal_analysis,
    static_equilibrium,
    stiffness_matrix,
)
from cablekit.simulation.stiffness import branch_forces, routed_hessians
from conftest import EXAMPLES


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
    return robot.replace(
        exit_pulley_radius=np.where(np.arange(8) == 6, 0.0, robot.exit_pulley_radius)
    )


@pytest.fixture(scope="module")
def cdsmg_pulleys():
    data = yaml_load(builtin_text("cdsmg-b"))
    data["cable_defaults"]["exit_pulley"] = {"radius": 0.03, "axis": [0.0, 0.0, -1.0]}
    return compiled(data)


def fd_stiffness(robot, p, R, a, rho, h=1e-7):
    """-dw/dx by central differences, x = [dp; dtheta (base frame); dalpha]."""
    K = np.zeros((7, 7))
    for j in range(7):
        dx = np.zeros(7)
        dx[j] = h

        def w(sign, dx=dx):
            d = sign * dx
            Rn = Rotation.from_rotvec(d[3:6]).as_matrix() @ R
            return generalized_forces(robot, p + d[:3], Rn, a + d[6], paid_out=rho)

        K[:, j] = -(w(1) - w(-1)) / (2 * h)
    return K


def stretched(robot, rng, centre, stretch=2e-3):
    p = np.asarray(centre) + rng.uniform(-0.3, 0.3, 3) * [1, 1, 0.5]
    R = Rotation.from_rotvec(rng.normal(0, 0.05, 3)).as_matrix()
    a = rng.uniform(-3, 3) if robot.has_loop else 0.0
    lengths = ck.branch_lengths(robot, p, R)
    rho = (
        lengths
        + robot.loop_sign * robot.pulley_radius * a
        - rng.uniform(0.2, 1.0, robot.n_cables) * stretch
    )
    return p, R, a, rho


def test_stretch_on_the_routed_length_force_along_the_free_segment(pulley8):
    rng = np.random.default_rng(1)
    p, R, a, rho = stretched(pulley8, rng, [0.0, 0.0, 1.5])
    bf = branch_forces(pulley8, p, R, a, paid_out=rho)
    g = ck.exit_pulley_geometry(pulley8, p, R)
    np.testing.assert_allclose(bf.lengths, g.lengths, rtol=1e-15)
    np.testing.assert_allclose(bf.unit_vectors, g.free_unit, rtol=1e-15)
    np.testing.assert_allclose(bf.tensions, pulley8.stiffness * (g.lengths - rho) / rho)
    w = generalized_forces(pulley8, p, R, a, paid_out=rho)
    W = ck.wrench_matrix(pulley8, p, R)
    weight = np.r_[
        pulley8.mass * pulley8.gravity,
        np.cross(R @ pulley8.center_of_mass, pulley8.mass * pulley8.gravity),
    ]
    np.testing.assert_allclose(w[:6], W @ bf.tensions + weight, atol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_hessian_against_central_differences(pulley8, seed):
    rng = np.random.default_rng(seed)
    P = np.array([0.0, 0.0, 1.4]) + rng.uniform(-0.5, 0.5, 3)
    B = P + pulley8.anchors
    t, _, H = routed_hessians(pulley8, B)
    h = 1e-6
    for k in range(3):
        dB = np.zeros(3)
        dB[k] = h
        tp = routed_hessians(pulley8, B + dB)[0]
        tm = routed_hessians(pulley8, B - dB)[0]
        np.testing.assert_allclose(H[:, :, k], (tp - tm) / (2 * h), atol=1e-7)
    np.testing.assert_allclose(H, np.swapaxes(H, -1, -2), atol=1e-14)


@pytest.mark.parametrize("name", ["pulley8", "cdsmg_pulleys"])
def test_stiffness_matches_finite_differences(name, request):
    robot = request.getfixturevalue(name)
    rng = np.random.default_rng(2)
    centre = [0.0, 0.0, 1.5] if name == "pulley8" else [0.0, 0.0, 1.2]
    for _ in range(3):
        p, R, a, rho = stretched(robot, rng, centre)
        K = stiffness_matrix(robot, p, R, a, paid_out=rho)
        Kfd = fd_stiffness(robot, p, R, a, rho)
        assert np.abs(K - Kfd).max() <= 1e-6 * np.abs(K).max()
    straight = robot.replace(exit_pulley_radius=np.zeros(robot.n_cables))
    Ks = stiffness_matrix(straight, p, R, a, paid_out=ck.branch_lengths(straight, p, R) - 1e-3)
    assert np.abs(K - Ks).max() > 1e-3 * np.abs(K).max()


def test_static_equilibrium_over_the_pulleys(cdsmg_pulleys):
    """The drums at the routed lengths of a pose: the platform settles just below it, where
    the elastic tensions balance the weight through the routed wrench matrix, and the
    equilibrium is stable."""
    robot = cdsmg_pulleys
    ik = ck.inverse_kinematics(robot, [0.2, -0.1, 1.0], alpha=0.7)
    eq = static_equilibrium(
        robot, ik.cable_lengths, initial_position=[0.2, -0.1, 1.0], initial_alpha=0.7
    )
    assert eq.success, eq.status
    assert np.linalg.norm(eq.position - [0.2, -0.1, 1.0]) < 5e-3
    bf = branch_forces(robot, eq.position, eq.rotation, eq.alpha, paid_out=ik.cable_lengths)
    W = ck.wrench_matrix(robot, eq.position, eq.rotation)
    weight = np.r_[
        robot.mass * robot.gravity,
        np.cross(eq.rotation @ robot.center_of_mass, robot.mass * robot.gravity),
        0.0,
    ]
    rows = list(robot.wrench_rows())
    np.testing.assert_allclose(W @ bf.tensions, -weight[rows], atol=1e-6 * robot.mass * 9.81)
    modes = modal_analysis(robot, eq.position, eq.rotation, eq.alpha, paid_out=ik.cable_lengths)
    assert modes.stable and modes.asymmetry < 1e-6
