"""Inverse / forward kinematics and Jacobians of every built-in and example robot."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cablekit as ck
from cablekit.kinematics import coordinates_from_pose, paid_out_lengths, pose_from_coordinates
from cablekit.spatial import rotation_from_rpy, rpy_from_rotation, skew

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

ROBOTS = [
    "cdsmg-a",
    "cdsmg-b",
    "cdsmg-c",
    str(EXAMPLES / "robots" / "planar-point-3.yaml"),
    str(EXAMPLES / "robots" / "planar-body-4.yaml"),
    str(EXAMPLES / "robots" / "spatial-8.yaml"),
]


def robot_id(name):
    return name.rsplit("/", 1)[-1].removesuffix(".yaml")


def random_q(robot, n, rng, spread=1.0):
    """Random generalised coordinates in the robot's workspace box."""
    b = robot.workspace_bounds
    cols = []
    for c in robot.coordinates:
        if c in "xyz":
            lo, hi = b["xyz".index(c)]
            mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * spread
            cols.append(rng.uniform(mid - half, mid + half, n))
        elif c == "alpha":
            cols.append(rng.uniform(-2 * np.pi, 2 * np.pi, n))
        else:  # roll, pitch, yaw
            cols.append(rng.uniform(-0.3, 0.3, n) * spread)
    return np.stack(cols, axis=-1)


def rho_of_q(robot, q):
    p, R, alpha = pose_from_coordinates(robot, q)
    return paid_out_lengths(robot, ck.branch_lengths(robot, p, R), alpha)


@pytest.fixture(params=ROBOTS, ids=robot_id, scope="module")
def robot(request):
    return ck.load_robot(request.param)


# ----------------------------------------------------------------------------- IK basics
def test_home_pose_is_zero(robot):
    ik = ck.inverse_kinematics(robot, robot.home_position, rotation=robot.home_rotation)
    assert ik.reachable
    np.testing.assert_allclose(ik.drum_angles, 0.0, atol=1e-12)
    np.testing.assert_allclose(ik.motor_angles, 0.0, atol=1e-12)
    np.testing.assert_allclose(ik.branch_lengths, robot.home_branch_lengths)


def test_ik_against_hand_computation(cdsmg_b):
    p, alpha = np.array([0.3, -0.4, 1.5]), 0.8
    ik = ck.inverse_kinematics(cdsmg_b, p, alpha=alpha)
    a1, b1 = np.array([0.0, -1.79, 3.0]), np.array([-0.20, -0.04, 0.10])
    l1 = np.linalg.norm(p + b1 - a1)
    assert ik.branch_lengths[0] == pytest.approx(l1, rel=1e-14)
    # Design section 4: rho1 = l1 - r_p alpha, rho2 = l2 + r_p alpha, rho_i = l_i.
    assert ik.cable_lengths[0] == pytest.approx(l1 - 0.04 * alpha, rel=1e-14)
    assert ik.cable_lengths[1] == pytest.approx(ik.branch_lengths[1] + 0.04 * alpha)
    assert ik.cable_lengths[2] == ik.branch_lengths[2]
    l1_home = np.linalg.norm([0, 0, 1.2] + b1 - a1)
    assert ik.drum_angles[0] == pytest.approx((l1 - 0.04 * alpha - l1_home) / 0.02)
    # theta_A = theta_3, theta_B = theta_1, theta_C = theta_4, theta_D = theta_6.
    np.testing.assert_allclose(ik.motor_angles, ik.drum_angles[[2, 0, 3, 5]])
    np.testing.assert_allclose(ik.unit_vectors[0], (p + b1 - a1) / l1)


def test_pure_rotation_of_pulley(cdsmg_b):
    ik = ck.inverse_kinematics(cdsmg_b, cdsmg_b.home_position, alpha=2 * np.pi)
    # A full turn reels 2 pi r_p of branch 1 in and pays the same of branch 2 out.
    np.testing.assert_allclose(
        ik.cable_lengths[:2] - cdsmg_b.home_paid_out[:2], np.array([-1, 1]) * (2 * np.pi * 0.04)
    )
    np.testing.assert_allclose(ik.motor_angles[2:], 0.0, atol=1e-12)


# ----------------------------------------------------------------------------- Jacobians
@pytest.mark.parametrize("seed", [0, 1])
def test_coordinate_jacobian_against_finite_differences(robot, seed):
    rng = np.random.default_rng(seed)
    q = random_q(robot, 12, rng)
    J = ck.coordinate_jacobian(robot, q)
    h = 1e-6
    for c in range(q.shape[-1]):
        dq = np.zeros(q.shape[-1])
        dq[c] = h
        fd = (rho_of_q(robot, q + dq) - rho_of_q(robot, q - dq)) / (2 * h)
        np.testing.assert_allclose(J[..., c], fd, atol=2e-8, err_msg=robot.coordinates[c])


@pytest.mark.parametrize("name", ["cdsmg-b", "spatial-8"])
def test_full_jacobian_against_finite_differences_rotated(name):
    # Twist [p_dot; omega; alpha_dot], omega in F0: R(h) = exp(h [omega]x) R.
    robot = ck.load_robot(name if name.startswith("cdsmg") else EXAMPLES / "robots/spatial-8.yaml")
    rng = np.random.default_rng(7)
    n = 10
    p = rng.uniform(robot.workspace_bounds[:, 0] * 0.6, robot.workspace_bounds[:, 1] * 0.6, (n, 3))
    p[:, 2] = np.clip(p[:, 2], 0.8, 2.2)
    R = rotation_from_rpy(rng.uniform(-0.4, 0.4, (n, 3)))
    alpha = rng.uniform(-3, 3, n)
    J = ck.jacobian(robot, p, R)
    assert J.shape == (n, robot.n_cables, 7)

    def rho(p_, R_, a_):
        return paid_out_lengths(robot, ck.branch_lengths(robot, p_, R_), a_)

    h = 1e-6
    for k in range(7):
        t = np.zeros(7)
        t[k] = 1.0
        if k >= 3 and k < 6:
            w = t[3:6] * h
            Rp = _expm_skew(w) @ R
            Rm = _expm_skew(-w) @ R
        else:
            Rp = Rm = R
        fd = (
            rho(p + h * t[:3], Rp, alpha + h * t[6]) - rho(p - h * t[:3], Rm, alpha - h * t[6])
        ) / (2 * h)
        np.testing.assert_allclose(J[..., k], fd, atol=2e-8)


def _expm_skew(w):
    th = np.linalg.norm(w)
    K = skew(w / th)
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * K @ K


def test_paper_jacobian_differs_by_loop_lever_arm(cdsmg_b):
    # Design erratum 5: J_m gives branches 1, 2 the moment arm of B12; the exact rows use
    # B1 and B2. Everything else agrees (under the parallelogram u1 = u2 = u12).
    rng = np.random.default_rng(1)
    p = rng.uniform([-1.5, -1.3, 0.5], [1.5, 1.3, 2.5], (25, 3))
    A, B, Jm = ck.paper_jacobians(cdsmg_b, p)
    J = ck.jacobian(cdsmg_b, p)
    np.testing.assert_allclose(Jm[..., 2:, :], J[..., 2:, :], atol=1e-12)
    np.testing.assert_allclose(Jm[..., :2, [0, 1, 2, 6]], J[..., :2, [0, 1, 2, 6]], atol=1e-12)
    b12 = cdsmg_b.anchors[:2].mean(axis=0)
    u = J[..., :2, :3]
    lever = np.cross(cdsmg_b.anchors[:2] - b12, u)
    np.testing.assert_allclose(J[..., :2, 3:6] - Jm[..., :2, 3:6], lever, atol=1e-12)
    assert np.abs(lever).max() > 1e-3  # the difference is real
    # B_g rows: virtual cable 12 = mean of rho1, rho2; pulley row (rho2 - rho1) / (2 r_p).
    np.testing.assert_allclose(B[0, :2], [0.5, 0.5])
    np.testing.assert_allclose(B[-1, :2], [-12.5, 12.5])


# ----------------------------------------------------------------------------- FK
@settings(max_examples=25, deadline=None, derandomize=True)
@given(st.integers(0, 2**32 - 1))
def test_forward_of_inverse_is_identity(robot, seed):
    rng = np.random.default_rng(seed)
    q = random_q(robot, 8, rng, spread=0.9)
    p, R, alpha = pose_from_coordinates(robot, q)
    ik = ck.inverse_kinematics(robot, p, alpha=alpha, rotation=R)
    assert ik.reachable.all()
    fk = ck.forward_kinematics(robot, ik.motor_angles)
    assert fk.success.all(), (fk.status, fk.residual)
    np.testing.assert_allclose(fk.coordinates, q, atol=1e-7)
    np.testing.assert_allclose(fk.position, p, atol=1e-7)
    assert np.all(fk.residual < 1e-6)


def test_inverse_of_forward(cdsmg_b):
    rng = np.random.default_rng(5)
    motors = rng.uniform(-20, 20, (30, 4))
    fk = ck.forward_kinematics(cdsmg_b, motors)
    assert fk.success.all()
    ik = ck.inverse_kinematics(cdsmg_b, fk.position, alpha=fk.alpha)
    np.testing.assert_allclose(ik.motor_angles, motors, atol=1e-5)


def test_fk_warm_start(cdsmg_b):
    q = np.array([[0.4, 0.2, 1.6, 1.0]])
    ik = ck.inverse_kinematics(cdsmg_b, q[:, :3], alpha=q[:, 3])
    fk = ck.forward_kinematics(cdsmg_b, ik.motor_angles, initial_guess=q + 1e-3)
    assert fk.success.all() and fk.iterations.max() <= 5
    np.testing.assert_allclose(fk.coordinates, q, atol=1e-9)


def test_fk_inconsistent_motor_angles_flagged():
    # 8 motors, 6 DOF: generic motor angles cannot all be produced by one pose.
    robot = ck.load_robot(EXAMPLES / "robots" / "spatial-8.yaml")
    motors = np.zeros((2, 8))
    motors[:, 0] = [5.0, -3.0]
    fk = ck.forward_kinematics(robot, motors)
    assert not fk.success.any()
    assert set(fk.status) <= {"inconsistent", "not-converged"}
    assert np.all(np.isfinite(fk.coordinates)) and np.all(fk.residual > 1e-4)
    assert "0 of 2" in fk.message


def test_fk_bad_input(cdsmg_b):
    with pytest.raises(ck.ShapeError, match=r"motor_angles: expected shape \(\.\.\., 4\)"):
        ck.forward_kinematics(cdsmg_b, np.zeros(3))
    with pytest.raises(ck.InputError, match="motor_angles: expected finite"):
        ck.forward_kinematics(cdsmg_b, [0.0, np.nan, 0.0, 0.0])


# ----------------------------------------------------------------------------- batches
def test_batch_equals_loop(robot):
    rng = np.random.default_rng(11)
    q = random_q(robot, 12, rng).reshape(3, 4, -1)
    p, R, alpha = pose_from_coordinates(robot, q)
    ik = ck.inverse_kinematics(robot, p, alpha=alpha, rotation=R)
    J = ck.jacobian(robot, p, R)
    fk = ck.forward_kinematics(robot, ik.motor_angles)
    assert ik.branch_lengths.shape == (3, 4, robot.n_cables)
    assert fk.position.shape == (3, 4, 3)
    for i in range(3):
        for j in range(4):
            Rij = None if R is None else R[i, j]
            one = ck.inverse_kinematics(robot, p[i, j], alpha=alpha[i, j], rotation=Rij)
            np.testing.assert_allclose(one.cable_lengths, ik.cable_lengths[i, j], rtol=1e-14)
            np.testing.assert_allclose(one.motor_angles, ik.motor_angles[i, j], atol=1e-12)
            np.testing.assert_allclose(ck.jacobian(robot, p[i, j], Rij), J[i, j], atol=1e-15)
            f1 = ck.forward_kinematics(robot, ik.motor_angles[i, j])
            np.testing.assert_allclose(f1.coordinates, fk.coordinates[i, j], atol=1e-9)


@pytest.mark.parametrize("seed", [0, 1])
def test_ik_kernel_matches_numpy(robot, seed):
    rng = np.random.default_rng(seed)
    q = random_q(robot, 500, rng, spread=1.3)
    p, R, alpha = pose_from_coordinates(robot, q)
    a = ck.inverse_kinematics(robot, p, alpha=alpha, rotation=R, backend="numba")
    b = ck.inverse_kinematics(robot, p, alpha=alpha, rotation=R, backend="numpy")
    for f in (
        "branch_vectors",
        "unit_vectors",
        "branch_lengths",
        "cable_lengths",
        "drum_angles",
        "motor_angles",
        "reachability_residual",
    ):
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(a.reachable, b.reachable)
    np.testing.assert_array_equal(a.degenerate, b.degenerate)


def test_ik_kernel_broadcasts_alpha(cdsmg_b):
    p = np.random.default_rng(0).uniform(-1, 1, (100, 3)) + [0, 0, 1.5]
    a = ck.inverse_kinematics(cdsmg_b, p, alpha=0.3, backend="numba")
    b = ck.inverse_kinematics(cdsmg_b, p, alpha=np.full(100, 0.3), backend="numpy")
    np.testing.assert_allclose(a.cable_lengths, b.cable_lengths, rtol=1e-14)
    c = ck.inverse_kinematics(cdsmg_b, p[0], alpha=np.linspace(0, 1, 100), backend="numba")
    assert c.cable_lengths.shape == (100, 7)


# ----------------------------------------------------------------------------- invariance
def _random_rotation(rng):
    return rotation_from_rpy(rng.uniform(-np.pi, np.pi, 3) * [1, 0.5, 1])


@pytest.mark.parametrize("name", ["cdsmg-b", "spatial-8"])
def test_invariance_under_rigid_move_of_the_whole_robot(name):
    robot = ck.load_robot(name if name.startswith("cdsmg") else EXAMPLES / "robots/spatial-8.yaml")
    rng = np.random.default_rng(42)
    Q, t = _random_rotation(rng), rng.normal(size=3)
    moved = robot.replace(
        exit_points=robot.exit_points @ Q.T + t,
        gravity=Q @ robot.gravity,
        home_position=Q @ robot.home_position + t,
        home_rpy=rpy_from_rotation(Q @ robot.home_rotation),
    )
    n = 20
    p = rng.uniform(robot.workspace_bounds[:, 0] * 0.5, robot.workspace_bounds[:, 1] * 0.5, (n, 3))
    p[:, 2] = rng.uniform(1.0, 2.0, n)
    R = rotation_from_rpy(rng.uniform(-0.2, 0.2, (n, 3))) if robot.motion == "spatial" else None
    alpha = rng.uniform(-3, 3, n) if robot.has_loop else np.zeros(n)
    R0 = np.broadcast_to(np.eye(3), (n, 3, 3)) if R is None else R
    ik0 = ck.inverse_kinematics(robot, p, alpha=alpha, rotation=R)
    ik1 = ck.inverse_kinematics(moved, p @ Q.T + t, alpha=alpha, rotation=Q @ R0)
    np.testing.assert_allclose(ik1.branch_lengths, ik0.branch_lengths, rtol=1e-12)
    np.testing.assert_allclose(ik1.motor_angles, ik0.motor_angles, atol=1e-9)
    np.testing.assert_allclose(ik1.unit_vectors, ik0.unit_vectors @ Q.T, atol=1e-12)
    for mode in ("platform", "environment") if robot.has_loop else ("platform",):
        g = 0.4 if robot.has_loop else 0.0
        t0 = ck.solve_tensions(robot, p, rotation=R, gamma=g, pulley_load=mode)
        t1 = ck.solve_tensions(moved, p @ Q.T + t, rotation=Q @ R0, gamma=g, pulley_load=mode)
        np.testing.assert_array_equal(t0.status, t1.status)
        np.testing.assert_allclose(t1.tensions, t0.tensions, rtol=1e-8, atol=1e-8)


# ----------------------------------------------------------------------------- degenerate
def test_zero_length_branch_is_flagged(cdsmg_b):
    # P such that B_3 coincides with A_3.
    p = cdsmg_b.exit_points[2] - cdsmg_b.anchors[2]
    for backend in ("numpy", "numba"):
        ik = ck.inverse_kinematics(cdsmg_b, np.stack([p, [0, 0, 1.2]]), backend=backend)
        np.testing.assert_array_equal(ik.degenerate, [True, False])
        np.testing.assert_array_equal(ik.reachable, [False, True])
        assert np.all(np.isfinite(ik.unit_vectors))
        np.testing.assert_array_equal(ik.unit_vectors[0, 2], 0.0)
        assert ik.branch_lengths[0, 2] == 0.0
    J = ck.jacobian(cdsmg_b, p)
    assert np.all(np.isfinite(J))


def test_bad_pose_arguments(cdsmg_b):
    with pytest.raises(ck.ShapeError, match=r"position: expected shape \(\.\.\., 3\), got \(2,\)"):
        ck.inverse_kinematics(cdsmg_b, [0.0, 1.0])
    with pytest.raises(ck.ShapeError, match=r"rotation: expected shape \(\.\.\., 3, 3\)"):
        ck.inverse_kinematics(cdsmg_b, [0, 0, 1], rotation=np.eye(2))
    with pytest.raises(ck.InputError, match="rotation or rpy"):
        ck.inverse_kinematics(cdsmg_b, [0, 0, 1], rotation=np.eye(3), rpy=[0, 0, 0])
    with pytest.raises(ck.InputError, match="backend"):
        ck.inverse_kinematics(cdsmg_b, [0, 0, 1], backend="gpu")


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize(
    "kwargs, text",
    [
        (dict(position=[[0, 0, 1.2], [0, np.nan, 1.2]]), r"position: .* nan at index \(1, 1\)"),
        (dict(alpha=np.inf), "alpha: expected a finite number, got inf"),
        (dict(rpy=[0.0, -np.inf, 0.0]), r"rpy: .* -inf at index \(1,\)"),
        (dict(rotation=np.full((3, 3), np.nan)), "rotation: expected finite"),
    ],
)
def test_non_finite_pose_is_an_error_not_a_nan(cdsmg_b, backend, kwargs, text):
    args = dict(position=[0.0, 0.0, 1.2]) | kwargs
    with pytest.raises(ck.InputError, match=text):
        ck.inverse_kinematics(cdsmg_b, args.pop("position"), backend=backend, **args)
    with pytest.raises(ck.InputError, match="position: expected finite"):
        ck.jacobian(cdsmg_b, [np.nan, 0.0, 1.0])


def test_length_and_angle_helpers_check_shapes(cdsmg_b):
    from cablekit.kinematics import drum_angles_from_paid_out, paid_out_from_drum_angles

    with pytest.raises(ck.ShapeError, match=r"lengths: expected shape \(\.\.\., 7\), got \(5,\)"):
        paid_out_lengths(cdsmg_b, np.ones(5))
    with pytest.raises(ck.ShapeError, match=r"paid_out: expected shape \(\.\.\., 7\)"):
        drum_angles_from_paid_out(cdsmg_b, np.ones((2, 4)))
    with pytest.raises(ck.ShapeError, match=r"drum_angles: expected shape \(\.\.\., 7\)"):
        paid_out_from_drum_angles(cdsmg_b, 0.0)
    with pytest.raises(ck.ShapeError, match=r"unit_vectors: expected shape \(\.\.\., 7, 3\)"):
        ck.jacobian(cdsmg_b, [0, 0, 1.2], unit_vectors=np.zeros((5, 3)))
    # The round trip drum angles <-> paid-out lengths is exact.
    th = np.random.default_rng(3).normal(size=(4, 7))
    rho = paid_out_from_drum_angles(cdsmg_b, th)
    np.testing.assert_allclose(drum_angles_from_paid_out(cdsmg_b, rho), th, atol=1e-12)


@pytest.mark.parametrize("value", [0.0, 0.01])
def test_batch_shape_does_not_depend_on_values(value):
    # A batch of rpy broadcasts against one position, whether the angles are zero or not.
    robot = ck.load_robot(EXAMPLES / "robots" / "spatial-8.yaml")
    rpy = np.full((5, 3), value)
    assert ck.inverse_kinematics(robot, [0.0, 0.0, 1.0], rpy=rpy).branch_lengths.shape == (5, 8)
    assert ck.solve_tensions(robot, [0.0, 0.0, 1.0], rpy=rpy).tensions.shape == (5, 8)


def test_alpha_needs_a_pulley():
    robot = ck.load_robot(EXAMPLES / "robots" / "spatial-8.yaml")
    with pytest.raises(ck.InputError, match="alpha: spatial-8 has no pulley, so alpha must be 0"):
        ck.inverse_kinematics(robot, [[0.0, 0.0, 1.0]] * 2, alpha=[0.0, 0.1])
    assert ck.inverse_kinematics(robot, [0.0, 0.0, 1.0], alpha=0.0).reachable.shape == ()


def test_planar_robot_refuses_z():
    # A planar robot lives in the x-y plane: a z offset would give out-of-plane lengths.
    robot = ck.load_robot(EXAMPLES / "robots" / "planar-body-4.yaml")
    p = [[0.1, 0.0, 0.0], [0.1, 0.0, 0.3]]
    with pytest.raises(ck.InputError, match="planar .* expected z = 0, got z = 0.3"):
        ck.inverse_kinematics(robot, p)
    with pytest.raises(ck.InputError, match="expected z = 0"):
        ck.solve_tensions(robot, p)
    with pytest.raises(ck.InputError, match="expected z = 0"):
        ck.jacobian(robot, p)
    assert ck.inverse_kinematics(robot, p[0]).branch_lengths.shape == (4,)


def test_fk_bad_options(cdsmg_b):
    th = np.zeros((2, 4))
    with pytest.raises(ck.ShapeError, match=r"initial_guess: expected shape \(2, 4\)"):
        ck.forward_kinematics(cdsmg_b, th, initial_guess=np.zeros(3))
    with pytest.raises(ck.InputError, match="initial_guess: expected finite"):
        ck.forward_kinematics(cdsmg_b, th, initial_guess=[0.0, 0.0, np.nan, 0.0])
    for kw, text in [
        (dict(max_iterations=0), "max_iterations: expected an integer >= 1, got 0"),
        (dict(max_iterations=2.5), "max_iterations"),
        (dict(tolerance=0.0), "tolerance: expected a finite number > 0"),
        (dict(residual_tolerance=np.nan), "residual_tolerance"),
    ]:
        with pytest.raises(ck.InputError, match=text):
            ck.forward_kinematics(cdsmg_b, th, **kw)


def test_coordinates_round_trip(robot):
    rng = np.random.default_rng(2)
    q = random_q(robot, 10, rng)
    p, R, alpha = pose_from_coordinates(robot, q)
    np.testing.assert_allclose(coordinates_from_pose(robot, p, alpha, R), q, atol=1e-12)
