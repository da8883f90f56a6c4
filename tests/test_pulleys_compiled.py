"""Exit pulleys on the compiled paths: the routed geometry of :mod:`cablekit.kernels.routing`
against the NumPy model of :mod:`cablekit.kernels.pulley`, pose by pose, degenerate poses
included, and the compiled inverse kinematics and tensions against the NumPy path."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import cablekit as ck
from cablekit.kernels.pulley import exit_pulley_geometry
from cablekit.kernels.reference import coordinate_extent, coordinate_floor
from cablekit.kernels.routing import routed_branches
from cablekit.kernels.status import Status
from cablekit.model.compile import compile_spec
from cablekit.model.io import parse_spec, yaml_load
from conftest import EXAMPLES

D, U, OK, NF = Status.DEGENERATE, Status.UNREACHABLE, Status.OK, Status.NON_FINITE


@pytest.fixture(scope="module")
def pulley8():
    data = yaml_load((EXAMPLES / "robots" / "spatial-8.yaml").read_text())
    data["cable_defaults"]["exit_pulley"] = {"radius": 0.05, "axis": [0.0, 0.0, -1.0]}
    for c in data["cables"][4:]:
        c["exit_pulley"] = {"radius": 0.05, "axis": [0.0, 0.0, 1.0]}
    data["cables"][1]["exit_pulley"] = {"radius": 0.08, "axis": [0.3, -0.2, -1.0]}
    robot = compile_spec(parse_spec(data))
    # One straight branch among the routed ones.
    return robot.replace(
        exit_pulley_radius=np.where(np.arange(8) == 6, 0.0, robot.exit_pulley_radius)
    )


def both(P, R, anchors, A, u, r, wmax):
    """The compiled and the NumPy geometry of the same poses."""
    extent = coordinate_extent(A, anchors)
    out = routed_branches(P, R, anchors, A, (r, u, wmax), extent)
    B = P[:, None, :] + (anchors[None] if R is None else np.einsum("nij,mj->nmi", R, anchors))
    g = exit_pulley_geometry(B, A, u, r, wmax, floor=coordinate_floor(P, extent))
    return out, g


def check(out, g):
    length, wrap, tangent, unit, status = out
    np.testing.assert_array_equal(status, g.status)
    np.testing.assert_allclose(length, g.lengths, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(wrap, g.wrap, rtol=0, atol=1e-12)
    np.testing.assert_allclose(tangent, g.tangent_points, rtol=0, atol=1e-12)
    np.testing.assert_allclose(unit, g.free_unit, rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_random_poses_against_numpy(seed):
    rng = np.random.default_rng(seed)
    m = 6
    A = rng.normal(size=(m, 3))
    u = rng.normal(size=(m, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = np.abs(rng.normal(0.1, 0.05, m))
    r[2] = 0.0  # a straight branch
    wmax = np.full(m, np.pi)
    wmax[3] = 1.0  # a narrow range: some poses beyond it
    anchors = 0.2 * rng.normal(size=(m, 3))
    P = 2.0 * rng.normal(size=(500, 3))
    R = Rotation.random(500, random_state=seed).as_matrix()
    for rot in (None, R):
        out, g = both(P, rot, anchors, A, u, r, wmax)
        check(out, g)
        assert (out[4] == U).any()  # the narrow range is exercised


def test_degenerate_poses_pose_by_pose():
    """The cases of the NumPy model's own test, one pose each: on the axis ahead and
    behind, inside the wheel, on its rim, a wrap beyond pi, a regular pose, an overflow,
    and a straight branch of zero length."""
    A = np.zeros((2, 3))
    u = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    r = np.array([0.1, 0.0])
    anchors = np.zeros((2, 3))
    B = np.array(
        [
            [0.0, 0.0, 2.0],
            [0.0, 0.0, -2.0],
            [0.1, 0.0, 0.05],
            [0.2, 0.0, 0.0],
            [0.15, 0.0, -1.0],
            [1.0, 0.5, 0.3],
            [0.0, 0.0, 0.0],
        ]
    )
    out, g = both(B, None, anchors, A, u, r, np.full(2, np.pi))
    check(out, g)
    assert out[4][:, 0].tolist() == [D, D, D, D, U, OK, D]
    assert out[4][:, 1].tolist() == [OK] * 6 + [D]
    for a in out[:4]:
        assert np.all(np.isfinite(a))
    big, gb = both(np.full((1, 3), 1e300), None, anchors, A, u, r, np.full(2, np.pi))
    assert big[4].tolist() == [[NF, NF]] == gb.status.tolist()


def test_compiled_inverse_kinematics_through_the_pulleys(pulley8):
    rng = np.random.default_rng(5)
    b = pulley8.workspace_bounds
    P = rng.uniform(b[:, 0], b[:, 1], (300, 3))
    rpy = rng.uniform(-0.2, 0.2, (300, 3))
    # A pose with an anchor on a swivel axis (degenerate) and one below the lower exits'
    # narrow range (unreachable).
    P[0] = pulley8.exit_points[4] - pulley8.anchors[4] + [0.0, 0.0, 1.0]
    rpy[0] = 0.0
    robot = pulley8.replace(exit_pulley_max_wrap=np.r_[np.full(4, np.pi), np.full(4, 1.2)])
    fast = ck.inverse_kinematics(robot, P, rpy=rpy, backend="numba")
    ref = ck.inverse_kinematics(robot, P, rpy=rpy, backend="numpy")
    np.testing.assert_array_equal(fast.status, ref.status)
    assert {"ok", "degenerate", "unreachable"} <= set(fast.status.tolist())
    np.testing.assert_allclose(fast.branch_lengths, ref.branch_lengths, rtol=1e-13)
    np.testing.assert_allclose(fast.cable_lengths, ref.cable_lengths, rtol=1e-13)
    np.testing.assert_allclose(fast.motor_angles, ref.motor_angles, rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(fast.unit_vectors, ref.unit_vectors, atol=1e-13)
    np.testing.assert_allclose(fast.branch_vectors, ref.branch_vectors, atol=1e-13)
    np.testing.assert_array_equal(fast.degenerate, ref.degenerate)
    # auto: compiled from NUMBA_MIN_BATCH poses on.
    auto = ck.inverse_kinematics(robot, P, rpy=rpy)
    np.testing.assert_array_equal(auto.branch_lengths, fast.branch_lengths)


def test_compiled_tensions_through_the_pulleys(pulley8):
    rng = np.random.default_rng(6)
    b = pulley8.workspace_bounds
    c = b.mean(axis=1)
    P = c + 0.3 * (b[:, 1] - b[:, 0]) * rng.uniform(-1, 1, (120, 3))
    rpy = rng.uniform(-0.1, 0.1, (120, 3))
    P[0] = pulley8.exit_points[4] - pulley8.anchors[4] + [0.0, 0.0, 1.0]
    rpy[0] = 0.0
    fast = ck.solve_tensions(pulley8, P, rpy=rpy, backend="numba")
    ref = ck.solve_tensions(pulley8, P, rpy=rpy, backend="numpy")
    np.testing.assert_array_equal(fast.status, ref.status)
    assert fast.status[0] == "singular" and fast.feasible.sum() > 60
    ok = ref.feasible
    np.testing.assert_allclose(fast.tensions[ok], ref.tensions[ok], rtol=1e-7, atol=1e-7)
    assert fast.residual[ok].max() < 1e-9


@pytest.mark.parametrize("seed", range(2))
def test_units_kernel_is_the_branches_kernel(seed):
    """The workspace's lane kernel: the same free directions, the pose flags of the branch
    statuses and the wraps beyond the range (400 positions: six blocks of 64 and a partial
    one; degenerate, non-finite and straight branches among them)."""
    from cablekit.kernels.routing import pose_flags, routed_units

    rng = np.random.default_rng(20 + seed)
    m = 7
    A = rng.normal(size=(m, 3))
    u = rng.normal(size=(m, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = np.abs(rng.normal(0.1, 0.05, m))
    r[0] = 0.0
    wmax = np.r_[np.full(m - 1, np.pi), 1.0]
    anchors = 0.2 * rng.normal(size=(m, 3))
    P = 2.0 * rng.normal(size=(400, 3))
    P[0] = A[3] - anchors[3] + 2.0 * u[3]  # on a swivel axis: degenerate
    P[1] = 1e300  # an overflow: non-finite
    n3 = np.cross(u[2], [1.0, 0.0, 0.0])
    P[2] = A[2] - anchors[2] + r[2] * n3 / np.linalg.norm(n3)  # at the wheel's centre
    pulleys = (r, u, wmax)
    extent = coordinate_extent(A, anchors)
    _, _, _, unit, status = routed_branches(P, None, anchors, A, pulleys, extent)
    unit2, flag, wrap_out = routed_units(P, anchors, A, pulleys, extent)
    np.testing.assert_allclose(unit2, unit, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(flag, pose_flags(status))
    np.testing.assert_array_equal(wrap_out, (status == U).any(axis=-1))
    assert flag[0] == 1 and flag[1] == 2 and flag[2] == 1
    assert wrap_out.any() and not wrap_out.all()
