"""Transmission identities of the CDSMG and the motor <-> drum maps."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cablekit as ck
from cablekit.transmission import (
    drum_angles_from_motor_angles,
    drum_matrix_from_parts,
    left_inverse,
    motor_angles_from_drum_angles,
    motor_torques_from_tensions,
    reachability_residual,
)

finite = st.floats(-5.0, 5.0, allow_nan=False)


@settings(max_examples=50, deadline=None, derandomize=True)
@given(st.lists(finite, min_size=4, max_size=4))
def test_differential_carrier_is_mean_of_suns(cdsmg_b, omega):
    # Paper Eqs. 4-6: omega_3 (carrier side, drum 3 = motor A) = (omega_1 + omega_2) / 2.
    w = drum_angles_from_motor_angles(cdsmg_b, np.array(omega))
    assert w[2] == pytest.approx(0.5 * (w[0] + w[1]), abs=1e-12)
    assert w[3] == w[4] and w[5] == w[6]


@pytest.mark.parametrize("seed", range(3))
def test_pulley_rate_from_motor_rates(cdsmg_b, seed):
    # Design section 4: alpha_dot = r_w (omega_A - omega_B) / r_p, for any translation rate.
    rng = np.random.default_rng(seed)
    p = rng.uniform([-1.2, -1.0, 0.6], [1.2, 1.0, 2.2], (20, 3))
    twist = np.zeros((20, 7))
    twist[:, :3] = rng.normal(size=(20, 3))
    twist[:, 6] = rng.normal(size=20)
    J = ck.jacobian(cdsmg_b, p)
    rho_dot = np.einsum("nij,nj->ni", J, twist)
    drum_rate = rho_dot[:, cdsmg_b.branch_of_drum] / cdsmg_b.drum_radius
    omega = motor_angles_from_drum_angles(cdsmg_b, drum_rate)
    # The drum rates are exactly those the transmission produces (no slip).
    np.testing.assert_allclose(omega @ cdsmg_b.drum_from_motor.T, drum_rate, atol=1e-12)
    rw, rp = 0.02, 0.04
    np.testing.assert_allclose(rw * (omega[:, 0] - omega[:, 1]) / rp, twist[:, 6], atol=1e-12)
    # Cable 12 and cable 3 move at r_w omega_A.
    np.testing.assert_allclose(0.5 * (rho_dot[:, 0] + rho_dot[:, 1]), rw * omega[:, 0])
    np.testing.assert_allclose(rho_dot[:, 2], rw * omega[:, 0], atol=1e-12)


def test_pulley_still_iff_equal_motor_rates(cdsmg_b):
    ik0 = ck.inverse_kinematics(cdsmg_b, [0.3, -0.2, 1.4], alpha=0.7)
    ik1 = ck.inverse_kinematics(cdsmg_b, [0.5, 0.1, 1.1], alpha=0.7)
    d = ik1.motor_angles - ik0.motor_angles
    assert d[0] == pytest.approx(d[1], abs=1e-12)


def test_motor_torques_formula(cdsmg_b):
    # Design section 5: Gamma_A = r_w (2 tau2 + tau3), Gamma_B = r_w (tau1 - tau2),
    # Gamma_C = r_w (tau4 + tau5), Gamma_D = r_w (tau6 + tau7).
    t = np.array([6.0, 18.0, 27.0, 18.0, 14.0, 19.0, 20.0])
    rw = 0.02
    expected = rw * np.array([2 * t[1] + t[2], t[0] - t[1], t[3] + t[4], t[5] + t[6]])
    np.testing.assert_allclose(motor_torques_from_tensions(cdsmg_b, t), expected)
    np.testing.assert_allclose(ck.motor_torques(cdsmg_b, t), expected)


@settings(max_examples=30, deadline=None, derandomize=True)
@given(st.lists(finite, min_size=7, max_size=7), st.lists(finite, min_size=4, max_size=4))
def test_virtual_work_balance(cdsmg_b, tau, omega):
    # Lossless transmission: sum_i tau_i r_w theta_dot_i == Gamma . omega.
    tau, omega = np.array(tau), np.array(omega)
    drum_rate = drum_angles_from_motor_angles(cdsmg_b, omega)
    cable_power = np.sum(tau[cdsmg_b.branch_of_drum] * cdsmg_b.drum_radius * drum_rate)
    motor_power = motor_torques_from_tensions(cdsmg_b, tau) @ omega
    assert motor_power == pytest.approx(cable_power, abs=1e-9)


@pytest.mark.parametrize("name", ["cdsmg-a", "cdsmg-b", "cdsmg-c"])
def test_left_inverse(name):
    r = ck.load_robot(name)
    np.testing.assert_allclose(left_inverse(r.drum_from_motor) @ r.drum_from_motor, np.eye(4))
    # Each motor is read from a drum it drives directly: A from drum 3, B from drum 1.
    assert r.motor_from_drum[0, 2] == 1.0 and r.motor_from_drum[1, 0] == 1.0


def test_reachability_residual_design_conditions(cdsmg_b):
    # Residual vanishes iff theta_2 = 2 theta_A - theta_B, theta_5 = theta_C, theta_7 = theta_D.
    th = np.zeros(7)
    assert np.all(reachability_residual(cdsmg_b, th) == 0)
    th[1] = 0.1
    res = reachability_residual(cdsmg_b, th)
    np.testing.assert_allclose(res, [0, 0.1 * 0.02, 0, 0, 0, 0, 0])
    th = np.zeros(7)
    th[4] = -0.3
    np.testing.assert_allclose(reachability_residual(cdsmg_b, th)[4], -0.3 * 0.02)


def test_translations_reachable_rotations_not(cdsmg_b):
    rng = np.random.default_rng(3)
    p = rng.uniform([-1.5, -1.3, 0.5], [1.5, 1.3, 2.5], (200, 3))
    ik = ck.inverse_kinematics(cdsmg_b, p, alpha=rng.uniform(-10, 10, 200))
    assert ik.reachable.all()
    assert np.abs(ik.reachability_residual).max() < 1e-12
    tilted = ck.inverse_kinematics(cdsmg_b, p[:5], rpy=[0.05, 0.0, 0.0])
    assert not tilted.reachable.any()


def test_parts_compose_jdd():
    parts = [
        {"type": "direct", "motor": "B", "drum": "1"},
        {"type": "differential", "carrier": "A", "sun": "B", "output": "2"},
        {"type": "direct", "motor": "A", "drum": "3"},
        {"type": "shaft", "motor": "C", "drums": ["4", "5"], "ratio": 2.0},
    ]
    T, problems = drum_matrix_from_parts(parts, list("12345"), list("ABC"))
    assert problems == []
    np.testing.assert_array_equal(T, [[0, 1, 0], [2, -1, 0], [1, 0, 0], [0, 0, 2], [0, 0, 2]])


def test_parts_problems():
    parts = [
        {"type": "differential", "carrier": "A", "sun": "A", "output": "1"},
        {"type": "direct", "motor": "Z", "drum": "2"},
    ]
    _, problems = drum_matrix_from_parts(parts, ["1", "2", "3"], ["A", "B"])
    paths = [p for p, _ in problems]
    assert "transmission[0]" in paths  # carrier == sun
    assert "transmission[1].motor" in paths
    assert any("drums not driven" in m and "'3'" in m for _, m in problems)


def test_shape_errors(cdsmg_b):
    with pytest.raises(ck.ShapeError, match=r"motor_angles: expected shape \(\.\.\., 4\)"):
        drum_angles_from_motor_angles(cdsmg_b, np.zeros(3))
    with pytest.raises(ck.ShapeError, match=r"drum_angles: expected shape \(\.\.\., 7\)"):
        motor_angles_from_drum_angles(cdsmg_b, np.zeros((2, 4)))
    with pytest.raises(ck.ShapeError, match=r"tensions"):
        motor_torques_from_tensions(cdsmg_b, np.zeros(5))


def test_parts_ratio_is_used_and_zero_rejected():
    # A belt of ratio 2 doubles the drum angle; the torque on the motor doubles with it.
    parts = [{"type": "direct", "motor": "M", "drum": "d", "ratio": 2.0}]
    T, problems = drum_matrix_from_parts(parts, ["d"], ["M"])
    assert problems == [] and T.tolist() == [[2.0]]
    T, problems = drum_matrix_from_parts([dict(parts[0], ratio=0.0)], ["d"], ["M"])
    assert ("transmission[0].ratio", "expected a finite non-zero number, got 0.0") in problems
