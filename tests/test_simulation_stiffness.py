"""Stiffness matrix, mass matrix, modal analysis, static equilibrium, tilt compliance."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import cablekit as ck
from cablekit.errors import InputError
from cablekit.simulation import (
    dynamics_model,
    energy,
    equilibrium_from_motor_angles,
    generalized_forces,
    mass_matrix,
    modal_analysis,
    potential_energy,
    rhs,
    state_from_pose,
    static_equilibrium,
    stiffness_matrix,
    tilt_compliance,
)
from cablekit.simulation.dynamics import Drive


def fd_stiffness(robot, p, R, a, rho, h=1e-7, **kw):
    """-dw/dx by central differences, x = [dp; dtheta (base frame); dalpha]."""
    K = np.zeros((7, 7))
    for j in range(7):
        dx = np.zeros(7)
        dx[j] = h

        def w(sign, dx=dx):
            d = sign * dx
            Rn = Rotation.from_rotvec(d[3:6]).as_matrix() @ R
            return generalized_forces(robot, p + d[:3], Rn, a + d[6], paid_out=rho, **kw)

        K[:, j] = -(w(1) - w(-1)) / (2 * h)
    return K


def stretched_pose(robot, rng, stretch=2e-3):
    """A random pose and drum lengths that leave every branch stretched (taut)."""
    p = np.array([0.0, 0.0, 1.2]) + rng.uniform(-0.4, 0.4, 3) * [1, 1, 0.5]
    R = Rotation.from_rotvec(rng.normal(0, 0.05, 3)).as_matrix()
    a = rng.uniform(-3, 3)
    lengths = ck.branch_lengths(robot, p, R)
    rho = (
        lengths
        + robot.loop_sign * robot.pulley_radius * a
        - rng.uniform(0.2, 1.0, 7)[: robot.n_cables] * stretch
    )
    return p, R, a, rho


@pytest.mark.parametrize("name", ["cdsmg-b", "cdsmg-a", "cdsmg-c"])
def test_stiffness_matches_finite_differences(name, rng):
    robot = ck.load_robot(name)
    for _ in range(3):
        p, R, a, rho = stretched_pose(robot, rng)
        K = stiffness_matrix(robot, p, R, a, paid_out=rho)
        Kfd = fd_stiffness(robot, p, R, a, rho)
        # central differences with h = 1e-7 on forces of ~100 N: error ~ 1e-6 of |K|
        assert np.abs(K - Kfd).max() <= 1e-6 * np.abs(K).max()


def test_stiffness_with_offset_centre_of_mass_and_environment_load(cdsmg_b, rng):
    robot = cdsmg_b.replace(center_of_mass=np.array([0.03, -0.02, -0.05]))
    p, R, a, rho = stretched_pose(robot, rng)
    kw = {"gamma": 0.4, "pulley_load": "environment"}
    K = stiffness_matrix(robot, p, R, a, paid_out=rho, **kw)
    Kfd = fd_stiffness(robot, p, R, a, rho, **kw)
    assert np.abs(K - Kfd).max() <= 1e-6 * np.abs(K).max()
    # the gravity and load terms are not negligible here: dropping them breaks the match
    K0 = stiffness_matrix(robot, p, R, a, paid_out=rho, gravity=False)
    assert np.abs(K0 - Kfd).max() > 1e3 * np.abs(K - Kfd).max()


def test_stiffness_with_slack_branch(cdsmg_b, rng):
    p, R, a, rho = stretched_pose(cdsmg_b, rng)
    rho = rho.copy()
    rho[2] += 0.01  # branch 3 slack by ~1 cm: contributes nothing
    K = stiffness_matrix(cdsmg_b, p, R, a, paid_out=rho)
    assert np.abs(K - fd_stiffness(cdsmg_b, p, R, a, rho)).max() <= 1e-6 * np.abs(K).max()


@settings(max_examples=15, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1))
def test_stiffness_property(seed):
    robot = ck.load_robot("cdsmg-b")
    p, R, a, rho = stretched_pose(robot, np.random.default_rng(seed))
    K = stiffness_matrix(robot, p, R, a, paid_out=rho)
    assert np.abs(K - fd_stiffness(robot, p, R, a, rho)).max() <= 1e-6 * np.abs(K).max()


def test_design_formula_is_the_zero_strain_limit(cdsmg_b, rng):
    """With tensions given, K is design section 7 as written; it agrees with the elastic K to
    the order of the strain (eps ~ 2e-4)."""
    p, R, a, rho = stretched_pose(cdsmg_b, rng, stretch=4e-4)
    Ke = stiffness_matrix(cdsmg_b, p, R, a, paid_out=rho)
    tau = ck.simulation.stiffness.branch_forces(cdsmg_b, p, R, a, paid_out=rho).tensions
    Kd = stiffness_matrix(cdsmg_b, p, R, a, tensions=tau)
    assert np.abs(Ke - Kd).max() <= 2e-3 * np.abs(Ke).max()
    with pytest.raises(InputError, match="exactly one"):
        stiffness_matrix(cdsmg_b, p, R, a)


def test_mass_matrix_matches_kinetic_energy(cdsmg_b, rng):
    robot = cdsmg_b.replace(center_of_mass=np.array([0.02, 0.01, -0.04]))
    model = dynamics_model(robot)
    R = Rotation.from_rotvec(rng.normal(0, 0.3, 3)).as_matrix()
    p = np.array([0.1, -0.2, 1.1])
    v_p, w, adot = rng.normal(size=3), rng.normal(size=3), rng.normal()
    M = mass_matrix(robot, R)
    xdot = np.concatenate([v_p, w, [adot]])
    # the state holds the centre-of-mass velocity and the body angular velocity
    v_c = v_p + np.cross(w, R @ robot.center_of_mass)
    y = state_from_pose(model, p, R, 0.0, velocity=v_c, angular_velocity=R.T @ w, alpha_rate=adot)
    rho = ck.branch_lengths(robot, p, R) + 1.0  # all slack: no elastic energy
    kinetic = energy(model, y, rho) + robot.mass * (y[0:3] @ robot.gravity)
    assert kinetic == pytest.approx(0.5 * xdot @ M @ xdot, rel=1e-12)


def test_equilibrium_gradient_is_the_generalised_force(cdsmg_a, rng):
    p, R, a, rho = stretched_pose(cdsmg_a, rng)
    h = 1e-7
    w = generalized_forces(cdsmg_a, p, R, a, paid_out=rho)
    for j in range(7):
        d = np.zeros(7)
        d[j] = h

        def V(s, d=d):
            x = s * d
            Rn = Rotation.from_rotvec(x[3:6]).as_matrix() @ R
            return potential_energy(cdsmg_a, p + x[:3], Rn, a + x[6], paid_out=rho)

        assert -(V(1) - V(-1)) / (2 * h) == pytest.approx(w[j], abs=1e-5 * np.abs(w).max())


@pytest.mark.parametrize("name", ["cdsmg-b", "cdsmg-a"])
def test_static_equilibrium_is_dynamics_at_rest(name):
    robot = ck.load_robot(name)
    ik = ck.inverse_kinematics(robot, [0.2, -0.1, 1.0], alpha=0.7)
    eq = static_equilibrium(
        robot, ik.cable_lengths, initial_position=[0.2, -0.1, 1.0], initial_alpha=0.7
    )
    assert eq.success, eq.status
    model = dynamics_model(robot)
    y = state_from_pose(model, eq.position, eq.rotation, eq.alpha)
    dy = rhs(model, 0.0, y, Drive.constant(ik.cable_lengths))
    # accelerations vanish to the solver tolerance (1e-9 of the weight)
    assert np.abs(dy[7:10]).max() < 1e-7
    assert np.abs(dy[10:13]).max() < 1e-6
    assert abs(dy[14]) < 1e-3  # pulley: I_p = 2e-4, residual torque < 1e-9 * 80 * 0.04
    # a minimum: the stiffness is positive definite there
    modes = modal_analysis(robot, eq.position, eq.rotation, eq.alpha, paid_out=ik.cable_lengths)
    assert modes.stable and modes.asymmetry < 1e-6


def test_cdsmg_a_tilts_under_gravity_and_cdsmg_b_does_not():
    """The 4-cable platform's orientation is not locked: the equilibrium tilts by degrees at
    the trajectory's start; with the parallelograms it stays within a tenth of a degree."""
    tilts = {}
    for name in ("cdsmg-a", "cdsmg-b"):
        robot = ck.load_robot(name)
        ik = ck.inverse_kinematics(robot, [0.0, 0.0, 1.0])
        eq = static_equilibrium(robot, ik.cable_lengths, initial_position=[0.0, 0.0, 1.0])
        assert eq.success
        tilts[name] = np.degrees(eq.tilt)
    assert tilts["cdsmg-a"] > 1.0
    assert tilts["cdsmg-b"] < 0.1


def test_equilibrium_from_motor_angles_at_home(cdsmg_b):
    eq = equilibrium_from_motor_angles(cdsmg_b, np.zeros(4))
    assert eq.success
    # the platform sags under its weight: mg / k_z ~ 78.5 N / ~3e5 N/m ~ 0.3 mm
    sag = cdsmg_b.home_position[2] - eq.position[2]
    assert 0.05e-3 < sag < 1e-3
    # tensions balance the weight: sum of vertical components = m g
    u = ck.inverse_kinematics(cdsmg_b, eq.position, rotation=eq.rotation).unit_vectors
    assert (eq.tensions * -u[:, 2]).sum() == pytest.approx(cdsmg_b.mass * 9.81, rel=1e-6)
    # the keywords reach the solver: a pulley load turns the pulley, same as the direct call
    th = np.array([0.3, -0.2, 0.1, 0.5])
    rho = ck.kinematics.paid_out_from_drum_angles(cdsmg_b, cdsmg_b.drum_from_motor @ th)
    loaded = equilibrium_from_motor_angles(cdsmg_b, th, gamma=0.5)
    direct = static_equilibrium(cdsmg_b, rho, gamma=0.5)
    assert loaded.success and direct.success
    np.testing.assert_allclose(loaded.position, direct.position, atol=1e-12)
    assert loaded.alpha == pytest.approx(direct.alpha, abs=1e-12)
    unloaded = equilibrium_from_motor_angles(cdsmg_b, th)
    assert abs(loaded.alpha - unloaded.alpha) > 1e-6
    stopped = equilibrium_from_motor_angles(cdsmg_b, th, max_iterations=1)
    assert not stopped.success and stopped.status == "not-converged"


def test_equilibrium_bad_input(cdsmg_b):
    with pytest.raises(ck.ShapeError, match="paid_out"):
        static_equilibrium(cdsmg_b, np.zeros(3))
    with pytest.raises(ck.ShapeError, match="motor_angles"):
        equilibrium_from_motor_angles(cdsmg_b, np.zeros(3))
    with pytest.raises(ck.InputError, match="motor_angles: expected finite"):
        equilibrium_from_motor_angles(cdsmg_b, np.array([0.0, np.nan, 0.0, 0.0]))
    with pytest.raises(TypeError):
        equilibrium_from_motor_angles(cdsmg_b, np.zeros(4), tol=1e-3)


def test_tilt_compliance_predicts_the_loaded_equilibrium(cdsmg_b):
    tc = tilt_compliance(cdsmg_b, [0.0, 0.0, 1.2])
    # design section 7: a 0.5 N m pulley load tilts the 6-cable platform by hundredths of a
    # degree
    assert 0.001 < tc.tilt_deg(0.5) < 0.05
    gamma = 0.05
    ik = ck.inverse_kinematics(cdsmg_b, [0.0, 0.0, 1.2])
    loaded = static_equilibrium(cdsmg_b, ik.cable_lengths, gamma=gamma)
    eq0 = tc.equilibrium
    drot = Rotation.from_matrix(loaded.rotation @ eq0.rotation.T).as_rotvec()
    np.testing.assert_allclose(drot, gamma * tc.rotation, rtol=0.02, atol=1e-9)
    assert loaded.alpha - eq0.alpha == pytest.approx(gamma * tc.alpha, rel=0.02)


def test_tilt_compliance_of_the_four_cable_platform_is_much_larger(cdsmg_a, cdsmg_b):
    a = tilt_compliance(cdsmg_a, [0.0, 0.0, 1.2]).tilt
    b = tilt_compliance(cdsmg_b, [0.0, 0.0, 1.2]).tilt
    assert a > 50 * b


def test_pulley_mode_frequency_matches_the_estimate(cdsmg_b):
    """An independent estimate: EA = 1e5 N, I_p = 2e-4 kg m^2, r_p = 0.04 m -> ~150 Hz for the
    pulley on two ~2 m branches; with the platform coupled the mode is a little lower."""
    ik = ck.inverse_kinematics(cdsmg_b, [0.0, 0.0, 1.2])
    eq = static_equilibrium(cdsmg_b, ik.cable_lengths)
    modes = modal_analysis(cdsmg_b, eq.position, eq.rotation, eq.alpha, paid_out=ik.cable_lengths)
    L = ik.branch_lengths[:2]
    k_alpha = (cdsmg_b.stiffness[:2] / L).sum() * cdsmg_b.pulley_radius**2
    f_alone = np.sqrt(k_alpha / cdsmg_b.pulley.inertia) / (2 * np.pi)
    assert modes.frequencies[-1] == pytest.approx(f_alone, rel=0.15)
    # the pulley dominates the highest mode
    phi = modes.modes[:, -1]
    assert abs(phi[6]) ** 2 * cdsmg_b.pulley.inertia > 0.5
