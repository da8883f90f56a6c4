"""Swivel pulleys at the exits: the file format, the routed geometry against closed forms and
a brute-force tangent search, and kinematics and statics through the pulleys."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import cablekit as ck
from cablekit.errors import InputError, RobotDefinitionError
from cablekit.kernels.pulley import exit_pulley_geometry, reference_directions
from cablekit.kernels.status import Status
from cablekit.model import json_schema, spec_to_yaml
from cablekit.model.compile import compile_spec
from cablekit.model.io import parse_spec, yaml_load
from conftest import EXAMPLES

R_WHEEL = 0.05


def spatial_data(pulley=None):
    data = yaml_load((EXAMPLES / "robots" / "spatial-8.yaml").read_text())
    if pulley is not None:
        data["cable_defaults"]["exit_pulley"] = pulley
    return data


def compiled(data):
    return compile_spec(parse_spec(data))


@pytest.fixture(scope="module")
def straight8():
    return compiled(spatial_data())


@pytest.fixture(scope="module")
def pulley8():
    # Upper exits: the cable comes down from a winch above into the wheel (axis -z); lower
    # exits: it comes up from below (axis +z); one cable with its own, tilted pulley.
    data = spatial_data({"radius": R_WHEEL, "axis": [0.0, 0.0, -1.0]})
    for c in data["cables"][4:]:
        c["exit_pulley"] = {"radius": R_WHEEL, "axis": [0.0, 0.0, 1.0]}
    data["cables"][1]["exit_pulley"] = {"radius": 0.08, "axis": [0.3, -0.2, -1.0]}
    return compiled(data)


# ----------------------------------------------------------------------------- file format
def test_defaults_and_per_cable_pulleys(pulley8):
    r = pulley8.exit_pulley_radius
    assert r.tolist() == [R_WHEEL, 0.08] + [R_WHEEL] * 6
    assert pulley8.exit_pulley_axis[0].tolist() == [0.0, 0.0, -1.0]
    assert pulley8.exit_pulley_axis[5].tolist() == [0.0, 0.0, 1.0]
    a = np.array([0.3, -0.2, -1.0])
    np.testing.assert_allclose(pulley8.exit_pulley_axis[1], a / np.linalg.norm(a), rtol=1e-15)
    assert np.all(pulley8.exit_pulley_max_wrap == np.pi)
    assert pulley8.has_exit_pulleys
    assert not pulley8.exit_pulley_axis.flags.writeable


def test_no_pulley_is_radius_zero(straight8):
    assert not straight8.has_exit_pulleys
    assert np.all(straight8.exit_pulley_radius == 0.0)
    assert straight8.exit_pulley_axis.shape == (8, 3)


def test_pulleys_round_trip_and_schema(pulley8):
    data = spatial_data({"radius": R_WHEEL, "axis": [0.0, 0.0, -1.0], "max_wrap": 2.5})
    spec = parse_spec(data)
    again = compiled(yaml_load(spec_to_yaml(spec)))
    assert again.exit_pulley_radius.tolist() == [R_WHEEL] * 8
    assert again.exit_pulley_max_wrap.tolist() == [2.5] * 8
    props = json_schema()["$defs"]["ExitPulleySpec"]["properties"]
    assert {"radius", "axis", "max_wrap"} <= set(props)


def test_axis_normalised_without_overflow():
    data = spatial_data({"radius": R_WHEEL, "axis": [1e308, 1e308, 0.0]})
    robot = compiled(data)
    np.testing.assert_allclose(robot.exit_pulley_axis[0], [2**-0.5, 2**-0.5, 0.0], rtol=1e-15)


C2 = r"cables\[2\]\.exit_pulley\."
DEF = r"cable_defaults\.exit_pulley\."
Z = [0, 0, 1]
BAD_PULLEYS = [
    ("cable", {"radius": 0.0, "axis": Z}, C2 + "radius: expected a positive number"),
    ("cable", {"radius": -0.1, "axis": Z}, C2 + r"radius: .*got -0\.1"),
    ("cable", {"radius": 0.1, "axis": [0, 0, 0]}, C2 + "axis: expected a non-zero vector"),
    ("defaults", {"radius": 0.1, "axis": [0, 0, 0.0]}, DEF + "axis: expected a non-zero"),
    ("defaults", {"radius": 0.1, "axis": [0, 1]}, DEF + "axis: expected 3 numbers, got 2"),
    ("cable", {"radius": 0.1, "axis": Z, "max_wrap": 7.0}, C2 + "max_wrap: .*2 pi rad, got 7"),
    ("cable", {"radius": 0.1}, C2 + "axis: "),
    ("cable", {"radius": 0.1, "axis": Z, "width": 1}, C2 + "width"),
]


@pytest.mark.parametrize(("where", "pulley", "message"), BAD_PULLEYS)
def test_bad_pulleys_name_the_field(where, pulley, message):
    data = spatial_data()
    if where == "cable":
        data["cables"][2]["exit_pulley"] = pulley
    else:
        data["cable_defaults"]["exit_pulley"] = pulley
    with pytest.raises(RobotDefinitionError, match=message) as info:
        compiled(data)
    assert len(str(info.value).splitlines()) == 1


def test_planar_robot_axis_in_its_plane():
    data = yaml_load((EXAMPLES / "robots" / "planar-point-3.yaml").read_text())
    data["cables"][0]["exit_pulley"] = {"radius": 0.05, "axis": [0.0, -1.0, 0.3]}
    with pytest.raises(RobotDefinitionError, match=r"cables\[0\]\.exit_pulley\.axis: a planar"):
        compiled(data)
    data["cables"][0]["exit_pulley"]["axis"] = [0.0, -1.0, 0.0]
    assert compiled(data).exit_pulley_radius[0] == 0.05


def test_cli_one_line_for_a_bad_pulley(tmp_path, capsys):
    from cablekit.cli import main

    text = (EXAMPLES / "robots" / "planar-point-3.yaml").read_text()
    text = text.replace(
        "  drum_radius: 0.03\n",
        "  drum_radius: 0.03\n  exit_pulley: {radius: -1, axis: [0, 1, 0]}\n",
    )
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert "exit_pulley" in text
    code = main(["ik", str(path), "--position", "0", "0", "0"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1
    assert len(err) == 1 and "cable_defaults.exit_pulley.radius" in err[0]


# ----------------------------------------------------------------------------- closed forms
def one(B, r=1.0, axis=(0.0, 0.0, 1.0), A=(0.0, 0.0, 0.0), max_wrap=None):
    g = exit_pulley_geometry(
        np.asarray(B, float)[None, :],
        np.asarray(A, float)[None, :],
        np.asarray(axis, float)[None, :],
        np.array([r]),
        None if max_wrap is None else np.array([max_wrap]),
    )
    return g


# In the wheel's plane (coordinates along e and u, from the exit point A; C = (r, 0)), a
# tangent point at wrap beta is T = C + r (-cos beta, sin beta) and the cable leaves along
# (sin beta, cos beta). An anchor L along that line from T has, by construction, wrap beta
# and length r beta + L: the closed forms below are built that way, not from the formulas.
def planar_anchor(beta, L, r=1.0):
    T = np.array([r - r * np.cos(beta), r * np.sin(beta)])
    t = np.array([np.sin(beta), np.cos(beta)])
    return T + L * t, T, t


@pytest.mark.parametrize(
    ("beta", "L"),
    [
        (np.pi / 2, 2.0),
        (np.pi, 5.0),
        (np.pi / 4, 1.5),
        (0.1, 3.0),
        (3 * np.pi / 4, 0.7),
        (2.9, 9.0),
    ],
)
def test_planar_closed_form(beta, L):
    r = 0.4
    b, T, t = planar_anchor(beta, L, r)
    # e = +x, u = +z: the anchor in the x-z plane.
    g = one([b[0], 0.0, b[1]], r=r)
    assert g.status[0] == Status.OK
    np.testing.assert_allclose(g.lengths[0], r * beta + L, rtol=0, atol=1e-14)
    np.testing.assert_allclose(g.wrap[0], beta, rtol=0, atol=1e-14)
    np.testing.assert_allclose(g.tangent_points[0], [T[0], 0.0, T[1]], atol=1e-14)
    np.testing.assert_allclose(g.free_unit[0], [t[0], 0.0, t[1]], atol=1e-14)
    np.testing.assert_allclose(g.free_lengths[0], L, atol=1e-14)
    np.testing.assert_allclose(g.centers[0], [r, 0.0, 0.0], atol=1e-15)
    assert g.swivel[0] == 0.0  # e = +x, the reference of the z axis


def test_top_and_bottom_tangents_by_hand():
    # Anchor at height r, 3 m out: the cable rises a quarter turn and runs level.
    g = one([1.0 + 2.0, 0.0, 1.0], r=1.0)
    assert g.lengths[0] == pytest.approx(np.pi / 2 + 2.0, abs=1e-15)
    # Anchor 5 m below the far side of the wheel: half a turn, then straight down.
    g = one([0.0, 2.0, -5.0], r=1.0)
    assert g.lengths[0] == pytest.approx(np.pi + 5.0, abs=1e-14)
    assert g.wrap[0] == pytest.approx(np.pi, abs=1e-15)
    assert g.swivel[0] == pytest.approx(np.pi / 2, abs=1e-15)  # e = +y


@pytest.mark.parametrize("seed", range(6))
def test_out_of_plane_closed_form(seed):
    """The planar configuration turned by a swivel angle gamma about the axis, in a random
    frame at a random exit point: the same wrap and length, the wheel turned by gamma."""
    rng = np.random.default_rng(seed)
    r, beta, L = 0.03 + 0.2 * rng.random(), 0.2 + 2.8 * rng.random(), 0.5 + 3 * rng.random()
    gamma = rng.uniform(-np.pi, np.pi)
    Q = Rotation.random(random_state=seed).as_matrix()
    A = rng.normal(size=3)
    u = Q[:, 2]
    n0 = reference_directions(u[None])[0]
    e = np.cos(gamma) * n0 + np.sin(gamma) * np.cross(u, n0)
    b, T, t = planar_anchor(beta, L, r)
    g = one(A + b[0] * e + b[1] * u, r=r, axis=u, A=A)
    assert g.status[0] == Status.OK
    np.testing.assert_allclose(g.lengths[0], r * beta + L, atol=1e-13)
    np.testing.assert_allclose(g.wrap[0], beta, atol=1e-13)
    np.testing.assert_allclose(g.swivel[0], gamma, atol=1e-12)
    np.testing.assert_allclose(g.tangent_points[0], A + T[0] * e + T[1] * u, atol=1e-13)
    np.testing.assert_allclose(g.centers[0], A + r * e, atol=1e-14)


def test_reference_direction_is_perpendicular():
    u = Rotation.random(20, random_state=3).as_matrix()[:, :, 0]
    n = reference_directions(u)
    np.testing.assert_allclose(np.einsum("ij,ij->i", n, u), 0.0, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, rtol=1e-15)
    # The z axis: x is the least aligned coordinate axis (first of equals).
    assert reference_directions(np.array([[0.0, 0.0, 1.0]])).tolist() == [[1.0, 0.0, 0.0]]


def brute_force(A, u, r, B, n=200_001):
    """Shortest cable from A (arriving along u) over the wheel to B: the wheel's plane holds
    B; over the wrap beta of a dense grid (then refined around the best), the arc r beta
    plus the straight segment to B, among the tangent points whose segment does not cut
    into the wheel ((B - T).(T - C) >= 0)."""
    d = B - A
    perp = d - (d @ u) * u
    e = perp / np.linalg.norm(perp)
    C = A + r * e

    def best(betas):
        T = C + r * (-np.cos(betas)[:, None] * e + np.sin(betas)[:, None] * u)
        out = np.einsum("ij,ij->i", B - T, T - C) >= -1e-12 * r
        length = r * betas + np.linalg.norm(B - T, axis=1)
        length[~out] = np.inf
        k = int(np.argmin(length))
        return betas[k], length[k], T[k]

    grid = np.linspace(0.0, 2 * np.pi, n)
    b0, _, _ = best(grid)
    step = grid[1] - grid[0]
    return best(np.linspace(max(b0 - 2 * step, 0.0), b0 + 2 * step, n))


@pytest.mark.parametrize("seed", range(8))
def test_brute_force_tangent_search(seed):
    rng = np.random.default_rng(100 + seed)
    A = rng.normal(size=3)
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    r = 0.02 + 0.3 * rng.random()
    B = A + rng.normal(size=3) * 2.0
    g = one(B, r=r, axis=u, A=A, max_wrap=2 * np.pi)
    assert g.status[0] == Status.OK
    beta, length, T = brute_force(A, u, r, B)
    assert abs(g.lengths[0] - length) < 1e-9
    # The length is stationary at the tangent point (second order in the wrap), so the
    # search's argmin is known only to about sqrt(round-off / r): 1e-5 rad.
    assert abs(g.wrap[0] - beta) < 1e-5
    np.testing.assert_allclose(g.tangent_points[0], T, atol=1e-5 * r)


def test_radius_to_zero_recovers_the_straight_cable():
    rng = np.random.default_rng(7)
    A = rng.normal(size=(5, 3))
    u = rng.normal(size=(5, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    B = rng.normal(size=(3, 5, 3)) * 2
    straight = np.linalg.norm(B - A, axis=-1)
    previous = np.inf
    for r in (1e-2, 1e-4, 1e-6, 1e-8):
        g = exit_pulley_geometry(B, A, u, np.full(5, r), np.full(5, 2 * np.pi))
        err = np.abs(g.lengths - straight).max()
        # |l - |d|| <= r (beta + 1): the arc and the offset of the wheel's centre.
        assert err <= r * (2 * np.pi + 1)
        assert err < previous
        previous = err
    g0 = exit_pulley_geometry(B, A, u, np.zeros(5))
    np.testing.assert_allclose(g0.lengths, straight, rtol=1e-15)
    np.testing.assert_allclose(g0.free_unit, (B - A) / straight[..., None], rtol=1e-15)
    assert np.all(g0.wrap == 0) and np.all(g0.status == Status.OK)


def test_degenerate_poses_are_flagged_not_nan():
    A, u, r = np.zeros(3), np.array([0.0, 0.0, 1.0]), 0.1
    B = np.array(
        [
            [0.0, 0.0, 2.0],  # on the swivel axis, ahead
            [0.0, 0.0, -2.0],  # on the swivel axis, behind
            [0.1, 0.0, 0.05],  # inside the wheel
            [0.2, 0.0, 0.0],  # on the wheel's rim
            [0.15, 0.0, -1.0],  # wrap > pi (between the incoming cable and the centre)
            [1.0, 0.5, 0.3],  # regular
        ]
    )
    g = exit_pulley_geometry(B[:, None, :], A[None], u[None], np.array([r]))
    status = g.status[:, 0].tolist()
    D, U, OK = Status.DEGENERATE, Status.UNREACHABLE, Status.OK
    assert status == [D, D, D, D, U, OK]
    for name in ("lengths", "wrap", "swivel", "centers", "tangent_points", "free_unit"):
        assert np.all(np.isfinite(getattr(g, name))), name
    assert g.lengths[0, 0] == pytest.approx(2.0, abs=1e-15)  # straight through, no wrap
    assert np.all(g.free_unit[2:4] == 0.0)
    assert g.wrap[4, 0] > np.pi
    # With a range of 2 pi the same wrap is regular.
    g2 = exit_pulley_geometry(B[4:5, None], A[None], u[None], np.array([r]), np.array([2 * np.pi]))
    assert g2.status[0, 0] == OK


def test_non_finite_is_flagged():
    g = one([1e300, 1e300, 1e300], r=0.1)
    assert g.status[0] == Status.NON_FINITE


@settings(max_examples=40, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1))
def test_invariant_under_a_rigid_motion(seed):
    """Move exit points, axes and anchor points together: lengths, wraps and free lengths
    stay; tangent points, centres and directions move with the robot."""
    rng = np.random.default_rng(seed)
    m = 4
    A = rng.normal(size=(m, 3))
    u = rng.normal(size=(m, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = 0.01 + 0.2 * rng.random(m)
    B = rng.normal(size=(2, m, 3)) * 2
    Q = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
    s = rng.normal(size=3) * 3
    g = exit_pulley_geometry(B, A, u, r, np.full(m, 2 * np.pi))
    h = exit_pulley_geometry(B @ Q.T + s, A @ Q.T + s, u @ Q.T, r, np.full(m, 2 * np.pi))
    np.testing.assert_array_equal(g.status, h.status)
    np.testing.assert_allclose(h.lengths, g.lengths, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(h.wrap, g.wrap, atol=1e-10)
    np.testing.assert_allclose(h.free_lengths, g.free_lengths, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(h.tangent_points, g.tangent_points @ Q.T + s, atol=1e-10)
    np.testing.assert_allclose(h.free_unit, g.free_unit @ Q.T, atol=1e-10)


def test_length_gradient_is_the_free_direction():
    """Envelope property: dl/dB = t, by central differences of the length."""
    rng = np.random.default_rng(11)
    m = 6
    A = rng.normal(size=(m, 3))
    u = rng.normal(size=(m, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    r = 0.05 + 0.2 * rng.random(m)
    B = A + rng.normal(size=(m, 3)) * 2
    g = exit_pulley_geometry(B, A, u, r, np.full(m, 2 * np.pi))
    assert np.all(g.status == Status.OK)
    h = 1e-6
    fd = np.empty((m, 3))
    for k in range(3):
        dB = np.zeros(3)
        dB[k] = h
        plus = exit_pulley_geometry(B + dB, A, u, r, np.full(m, 2 * np.pi)).lengths
        minus = exit_pulley_geometry(B - dB, A, u, r, np.full(m, 2 * np.pi)).lengths
        fd[:, k] = (plus - minus) / (2 * h)
    np.testing.assert_allclose(fd, g.free_unit, atol=1e-8)


# ----------------------------------------------------------------------------- kinematics
POSES = np.array([[0.1, 0.2, 1.4], [-0.5, 0.3, 1.8], [0.6, -0.4, 1.1]])
RPY = np.array([[0.05, -0.1, 0.2], [0.0, 0.0, 0.0], [-0.15, 0.1, -0.3]])


def routed_by_hand(robot, p, R):
    """Lengths and free directions from the geometry kernel, one branch at a time."""
    B = p + robot.anchors @ R.T
    out_l, out_t = [], []
    for i in range(robot.n_cables):
        g = one(
            B[i], r=robot.exit_pulley_radius[i], axis=robot.exit_pulley_axis[i],
            A=robot.exit_points[i], max_wrap=np.pi,
        )  # fmt: skip
        out_l.append(g.lengths[0])
        out_t.append(g.free_unit[0])
    return np.array(out_l), np.array(out_t)


def test_branch_lengths_and_jacobian_use_the_pulleys(pulley8, straight8):
    R = Rotation.from_euler("xyz", RPY).as_matrix()
    lengths = ck.branch_lengths(pulley8, POSES, R)
    J = ck.jacobian(pulley8, POSES, R)
    for k in range(len(POSES)):
        l_ref, t_ref = routed_by_hand(pulley8, POSES[k], R[k])
        np.testing.assert_allclose(lengths[k], l_ref, rtol=1e-15)
        np.testing.assert_allclose(J[k, :, :3], t_ref, atol=1e-15)
        lever = pulley8.anchors @ R[k].T
        np.testing.assert_allclose(J[k, :, 3:6], np.cross(lever, t_ref), atol=1e-15)
    # Longer than the straight branches, by less than the wheel's half circumference.
    extra = lengths - ck.branch_lengths(straight8, POSES, R)
    assert np.all(extra > 0) and np.all(extra < np.pi * 0.08)


def test_jacobian_against_finite_differences_of_the_length(pulley8):
    """rho_dot = J [p_dot; omega]: central differences along a translation and a small
    rotation about a random axis (R(h) = exp(h [w]x) R)."""
    rng = np.random.default_rng(5)
    h = 1e-6
    for k in range(len(POSES)):
        R = Rotation.from_euler("xyz", RPY[k])
        J = ck.jacobian(pulley8, POSES[k], R.as_matrix())
        v, w = rng.normal(size=3), rng.normal(size=3)

        def length(s, p=POSES[k], R=R, v=v, w=w):
            Rs = (Rotation.from_rotvec(s * w) * R).as_matrix()
            return ck.branch_lengths(pulley8, p + s * v, Rs)

        fd = (length(h) - length(-h)) / (2 * h)
        np.testing.assert_allclose(fd, J[:, :3] @ v + J[:, 3:6] @ w, atol=1e-8)


def test_inverse_kinematics_through_the_pulleys(pulley8):
    ik = ck.inverse_kinematics(pulley8, POSES, rpy=RPY, backend="numpy")
    R = Rotation.from_euler("xyz", RPY).as_matrix()
    assert np.all(ik.status == "ok")
    np.testing.assert_allclose(ik.branch_lengths, ck.branch_lengths(pulley8, POSES, R), rtol=1e-15)
    np.testing.assert_allclose(ik.unit_vectors, ck.jacobian(pulley8, POSES, R)[..., :3], atol=1e-15)
    # The branch vectors are the free segments B - T, of unit u.
    g = ck.exit_pulley_geometry(pulley8, POSES, R)
    np.testing.assert_allclose(
        ik.branch_vectors, g.free_unit * g.free_lengths[..., None], atol=1e-14
    )
    # Drum angles count from the home pose's routed lengths: zero at home.
    home = ck.inverse_kinematics(pulley8, pulley8.home_position)
    np.testing.assert_allclose(home.drum_angles, 0.0, atol=1e-12)
    np.testing.assert_allclose(
        pulley8.home_branch_lengths, ck.branch_lengths(pulley8, pulley8.home_position), rtol=1e-15
    )
    # Paid-out length changes = drum radius x drum angle change.
    np.testing.assert_allclose(
        ik.drum_angles * pulley8.drum_radius,
        ik.cable_lengths[..., pulley8.branch_of_drum]
        - pulley8.home_paid_out[pulley8.branch_of_drum],
        atol=1e-14,
    )


def test_compiled_inverse_kinematics_through_the_pulleys(pulley8):
    # auto: the compiled kernel from NUMBA_MIN_BATCH poses on (tests/test_pulleys_compiled.py
    # compares it with the NumPy path on random and degenerate poses).
    many = np.broadcast_to(POSES[0], (100, 3))
    auto = ck.inverse_kinematics(pulley8, many)
    ref = ck.inverse_kinematics(pulley8, many, backend="numpy")
    np.testing.assert_allclose(auto.branch_lengths, ref.branch_lengths, rtol=1e-14)
    np.testing.assert_array_equal(auto.status, ref.status)


def test_wrap_beyond_the_range_is_unreachable(pulley8):
    # The lower exits at z = 0 take their cables from below (axis +z): the lower the
    # platform, the more the cable turns over those wheels (to 1.51 rad at z = 0.3 m).
    robot = pulley8.replace(exit_pulley_max_wrap=np.r_[np.full(4, np.pi), np.full(4, 1.2)])
    ik = ck.inverse_kinematics(robot, [[0.0, 0.0, 1.5], [0.0, 0.0, 0.3]], backend="numpy")
    assert np.all(ck.exit_pulley_geometry(robot, [0.0, 0.0, 1.5]).status == Status.OK)
    g = ck.exit_pulley_geometry(robot, [0.0, 0.0, 0.3])
    assert np.all(g.wrap[4:] > 1.2) and np.all(g.status[4:] == Status.UNREACHABLE)
    assert ik.status.tolist() == ["ok", "unreachable"]


def test_degenerate_pose_through_kinematics(pulley8):
    # Anchor of cable 5 (index 4) straight above its exit, on the swivel axis (+z).
    a, b = pulley8.exit_points[4], pulley8.anchors[4]
    p = a - b + [0.0, 0.0, 1.0]
    ik = ck.inverse_kinematics(pulley8, p, backend="numpy")
    assert ik.status == "degenerate" and bool(ik.degenerate)
    assert np.all(np.isfinite(ik.branch_lengths)) and np.all(np.isfinite(ik.unit_vectors))
    res = ck.solve_tensions(pulley8, p)
    assert res.status == "singular"


# ----------------------------------------------------------------------------- statics
def test_wrench_matrix_and_tensions_through_the_pulleys(pulley8):
    R = Rotation.from_euler("xyz", RPY).as_matrix()
    W = ck.wrench_matrix(pulley8, POSES, R)
    res = ck.solve_tensions(pulley8, POSES, rotation=R, backend="numpy")
    assert np.all(res.feasible)
    for k in range(len(POSES)):
        _, t = routed_by_hand(pulley8, POSES[k], R[k])
        # Each cable pulls the platform along -t (towards the tangent point).
        W_ref = -np.vstack([t.T, np.cross(pulley8.anchors @ R[k].T, t).T])
        np.testing.assert_allclose(W[k], W_ref, atol=1e-15)
        gravity = np.r_[pulley8.mass * pulley8.gravity, np.zeros(3)]
        # With the centre of mass at P: the weight, no moment.
        np.testing.assert_allclose(W_ref @ res.tensions[k] + gravity, 0.0, atol=1e-9)
    many = np.broadcast_to(POSES[1], (100, 3))
    auto = ck.solve_tensions(pulley8, many)
    # auto: the compiled solve (the same QP optimum, to the solvers' tolerance).
    np.testing.assert_allclose(auto.tensions[0], res.tensions[1], rtol=1e-8)


def test_forward_kinematics_through_the_pulleys(pulley8):
    ik = ck.inverse_kinematics(pulley8, POSES, rpy=RPY, backend="numpy")
    fk = ck.forward_kinematics(pulley8, ik.motor_angles)
    assert np.all(fk.success)
    np.testing.assert_allclose(fk.position, POSES, atol=1e-9)
    np.testing.assert_allclose(fk.rpy, RPY, atol=1e-9)


def test_straight_robots_are_unchanged(straight8):
    R = Rotation.from_euler("xyz", RPY).as_matrix()
    v = ck.branch_vectors(straight8, POSES, R)
    expected = POSES[:, None, :] + np.einsum("kij,mj->kmi", R, straight8.anchors)
    np.testing.assert_array_equal(v, expected - straight8.exit_points)
    np.testing.assert_allclose(
        ck.branch_lengths(straight8, POSES, R), np.linalg.norm(v, axis=-1), rtol=1e-15
    )


# ----------------------------------------------------------------------------- not yet
def test_analyses_without_pulleys_refuse_them(pulley8, straight8):
    # The paper's Jacobians (the loop's virtual cable) are the one analysis left without
    # exit pulleys; the refusal names it and comes before its other checks.
    with pytest.raises(InputError, match="spatial-8: the paper's Jacobians does not model exit"):
        ck.paper_jacobians(pulley8, [0.0, 0.0, 1.0])
    with pytest.raises(InputError, match="need a rigid platform with a loop"):
        ck.paper_jacobians(straight8, [0.0, 0.0, 1.0])  # refused for its own reason


@pytest.fixture(scope="module")
def cdsmg_pulleys():
    from cablekit.model import builtin_text

    data = yaml_load(builtin_text("cdsmg-b"))
    # Every exit at the top of the frame (z = 3 m), its cable coming down from above.
    data["cable_defaults"]["exit_pulley"] = {"radius": 0.03, "axis": [0.0, 0.0, -1.0]}
    return compiled(data)


def test_loop_robot_through_the_pulleys(cdsmg_pulleys):
    """cdsmg-b (a loop over the embedded pulley, a differential): the alpha column of the
    Jacobian, drum angles from the routed lengths and forward kinematics with alpha."""
    robot = cdsmg_pulleys
    q = np.array([[0.2, -0.3, 1.4, 0.7], [-0.5, 0.4, 0.9, -1.2]])
    p, alpha = q[:, :3], q[:, 3]
    ik = ck.inverse_kinematics(robot, p, alpha=alpha)
    assert np.all(ik.status == "ok")
    Jq = ck.coordinate_jacobian(robot, q)
    h = 1e-6
    for k in range(4):
        dq = np.zeros(4)
        dq[k] = h
        rho = [
            ck.inverse_kinematics(
                robot, (q + s * dq)[:, :3], alpha=(q + s * dq)[:, 3]
            ).cable_lengths
            for s in (1, -1)
        ]
        np.testing.assert_allclose((rho[0] - rho[1]) / (2 * h), Jq[..., k], atol=1e-8)
    fk = ck.forward_kinematics(robot, ik.motor_angles)
    assert np.all(fk.success)
    np.testing.assert_allclose(fk.coordinates, q, atol=1e-8)
    res = ck.solve_tensions(robot, p, gamma=0.5)
    assert res.residual.max() < 1e-9


@settings(max_examples=15, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**31 - 1))
def test_robot_lengths_and_tensions_invariant_under_a_rigid_motion(pulley8, seed):
    """The whole robot moved (exits, swivel axes, gravity, pose): the routed lengths, the
    wraps and the tensions stay; the batch equals the pose-by-pose evaluation."""
    rng = np.random.default_rng(seed)
    Q = Rotation.random(random_state=seed).as_matrix()
    s = rng.normal(size=3)
    moved = pulley8.replace(
        exit_points=pulley8.exit_points @ Q.T + s,
        exit_pulley_axis=pulley8.exit_pulley_axis @ Q.T,
        gravity=Q @ pulley8.gravity,
    )
    R = Rotation.from_euler("xyz", RPY).as_matrix()
    l0 = ck.branch_lengths(pulley8, POSES, R)
    l1 = ck.branch_lengths(moved, POSES @ Q.T + s, Q @ R)
    np.testing.assert_allclose(l1, l0, rtol=1e-12)
    g0 = ck.exit_pulley_geometry(pulley8, POSES, R)
    g1 = ck.exit_pulley_geometry(moved, POSES @ Q.T + s, Q @ R)
    np.testing.assert_allclose(g1.wrap, g0.wrap, atol=1e-10)
    t0 = ck.solve_tensions(pulley8, POSES, rotation=R, backend="numpy").tensions
    t1 = ck.solve_tensions(moved, POSES @ Q.T + s, rotation=Q @ R, backend="numpy").tensions
    np.testing.assert_allclose(t1, t0, rtol=1e-7, atol=1e-7)
    for k in range(len(POSES)):
        np.testing.assert_allclose(ck.branch_lengths(pulley8, POSES[k], R[k]), l0[k], rtol=1e-15)
