"""Rotations, roll-pitch-yaw and their rates (cablekit.spatial)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cablekit as ck
from cablekit.spatial import (
    angular_velocity_matrix_rpy,
    as_vectors,
    require_finite,
    rotation_about_z,
    rotation_from_rpy,
    rpy_from_rotation,
    skew,
    tilt_angle,
)


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def test_rotation_is_rz_ry_rx():
    # Design section 2: R = Rz(yaw) Ry(pitch) Rx(roll), built here from the elementary
    # rotations independently of the closed form.
    rng = np.random.default_rng(3)
    for r, p, y in rng.uniform(-3, 3, (20, 3)):
        expected = rotation_about_z(y) @ _ry(p) @ _rx(r)
        np.testing.assert_allclose(rotation_from_rpy([r, p, y]), expected, atol=1e-15)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(
    st.floats(-np.pi + 1e-6, np.pi - 1e-6),
    st.floats(-np.pi / 2 + 1e-6, np.pi / 2 - 1e-6),
    st.floats(-np.pi + 1e-6, np.pi - 1e-6),
)
def test_rpy_round_trip(roll, pitch, yaw):
    # Away from gimbal lock the canonical angles come back (atol: a few ulps of pi, over
    # cos(pitch) >= 1e-6).
    rpy = np.array([roll, pitch, yaw])
    np.testing.assert_allclose(rpy_from_rotation(rotation_from_rpy(rpy)), rpy, atol=1e-9)


@pytest.mark.parametrize("pitch", [np.pi / 2, -np.pi / 2])
def test_rpy_at_gimbal_lock_reproduces_the_rotation(pitch):
    # Ry(+-pi/2) written exactly (cos = 0), as a measured or composed rotation may be: the
    # third row of R is then exactly (-+1, 0, 0) and roll, yaw are not separable.
    rng = np.random.default_rng(8)
    s = np.sign(pitch)
    Ry = np.array([[0.0, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, 0.0]])
    R = np.stack([rotation_about_z(y) @ Ry @ _rx(r) for r, y in rng.uniform(-3, 3, (10, 2))])
    back = rpy_from_rotation(R)
    np.testing.assert_allclose(back[:, 0], 0.0)  # the documented convention
    np.testing.assert_allclose(back[:, 1], pitch, atol=1e-12)
    np.testing.assert_allclose(rotation_from_rpy(back), R, atol=1e-12)


def test_angular_velocity_matrix_against_finite_differences():
    # omega from dR/dt R^T = [omega]x, by central differences of R along rpy_dot.
    rng = np.random.default_rng(5)
    h = 1e-6
    for _ in range(10):
        rpy, rate = rng.uniform(-1.2, 1.2, 3), rng.normal(size=3)
        dR = (rotation_from_rpy(rpy + h * rate) - rotation_from_rpy(rpy - h * rate)) / (2 * h)
        W = dR @ rotation_from_rpy(rpy).T
        omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
        np.testing.assert_allclose(angular_velocity_matrix_rpy(rpy) @ rate, omega, atol=1e-8)


def test_skew_is_the_cross_product():
    rng = np.random.default_rng(0)
    v, w = rng.normal(size=(2, 5, 3))
    np.testing.assert_allclose(np.einsum("nij,nj->ni", skew(v), w), np.cross(v, w), atol=1e-15)


def test_tilt_angle_small_and_large():
    # Independent reference: the angle between z1 = R e_z and e_z.
    for t in [1e-9, 1e-5, 0.05, 1.0, 3.0]:
        R = rotation_from_rpy([t, 0.0, 0.7])
        assert tilt_angle(R) == pytest.approx(t, rel=1e-9)
    rng = np.random.default_rng(1)
    R = rotation_from_rpy(rng.uniform(-1, 1, (50, 3)))
    ref = np.arccos(np.clip(R[:, 2, 2], -1, 1))
    np.testing.assert_allclose(tilt_angle(R), ref, atol=1e-7)


def test_bad_input():
    with pytest.raises(ck.ShapeError, match=r"rpy: expected shape \(\.\.\., 3\), got \(2,\)"):
        rotation_from_rpy([0.0, 1.0])
    with pytest.raises(ck.ShapeError, match=r"R: expected shape \(\.\.\., 3, 3\)"):
        rpy_from_rotation(np.eye(2))
    with pytest.raises(ck.ShapeError, match=r"R: expected shape"):
        tilt_angle(np.zeros(3))
    with pytest.raises(ck.ShapeError, match=r"wrench: expected shape \(\.\.\., 6\)"):
        as_vectors(np.zeros(3), "wrench", 6)
    with pytest.raises(ck.InputError, match=r"x: expected finite numbers, got nan at index"):
        require_finite(np.array([[0.0, 1.0], [np.nan, 2.0]]), "x")
    big = np.array([1e308, 1e308])  # the sum overflows; the values are finite
    assert require_finite(big, "x") is big
