"""Planar robots in any coordinate plane (``platform.plane``: xy, xz, yz).

The reference is a change of frame: a planar robot in the x-y plane turned by a proper
rotation Q into the x-z or y-z plane is the same machine, so its cable lengths, tensions,
workspace and forward kinematics must be the x-y robot's, with positions mapped by Q and the
angle about the plane's normal carried over (Q e_z = -e_y for the x-z plane: yaw theta is
pitch -theta; Q e_z = e_x for the y-z plane: yaw theta is roll theta).
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
from cablekit.cli import main
from cablekit.errors import InputError, RobotDefinitionError
from cablekit.model.io import parse_spec, yaml_load
from cablekit.workspace import evaluate_workspace

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples" / "robots"

# Proper rotations taking the x-y plane to the x-z and y-z planes, and the sign that carries
# the yaw of the x-y robot to the angle about the new normal (Q e_z = sign * e_normal).
Q = {
    "xz": (np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]), "pitch", -1.0),
    "yz": (np.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]]), "roll", 1.0),
}


def _turn(v, q):
    return [float(c) for c in q @ np.asarray(v, dtype=float)]


def _box(doc_box, q):
    """A {x, y, z} box turned by the permutation-with-signs q."""
    lo = np.array([doc_box["x"][0], doc_box["y"][0], doc_box["z"][0]])
    hi = np.array([doc_box["x"][1], doc_box["y"][1], doc_box["z"][1]])
    a, b = q @ lo, q @ hi
    lo2, hi2 = np.minimum(a, b), np.maximum(a, b)
    return {n: [float(lo2[k]), float(hi2[k])] for k, n in enumerate("xyz")}


def turned(name: str, plane: str) -> ck.Robot:
    """The x-y example robot ``name`` turned into ``plane``."""
    d = turned_doc(name, plane)
    return ck.Robot.from_spec(parse_spec(d, source=d["name"]))


def turned_doc(name: str, plane: str) -> dict:
    """The robot file (a mapping) of the x-y example robot ``name`` turned into ``plane``."""
    doc = yaml_load((EXAMPLES / f"{name}.yaml").read_text())
    q, _, _ = Q[plane]
    d = copy.deepcopy(doc)
    d["name"] = f"{name}-{plane}"
    d["platform"]["plane"] = plane
    d["gravity"] = _turn(doc["gravity"], q)
    if "size" in d["platform"]:
        d["platform"]["size"] = [abs(c) for c in _turn(doc["platform"]["size"], q)]
    d["home"]["position"] = _turn(doc["home"]["position"], q)
    if "rpy" in d["home"]:
        d["home"].pop("rpy")
    for c in d["cables"]:
        c["exit"] = _turn(c["exit"], q)
        c["anchor"] = _turn(c["anchor"], q)
    for key in ("frame", "workspace"):
        d[key] = _box(doc[key], q)
    return d


@pytest.fixture(scope="module")
def body_xy():
    return ck.load_robot(EXAMPLES / "planar-body-4.yaml")


@pytest.mark.parametrize("plane", ["xz", "yz"])
def test_turned_body_has_the_planes_coordinates_and_rows(plane):
    r = turned("planar-body-4", plane)
    q, angle, _ = Q[plane]
    k = int(np.flatnonzero(np.abs(q @ [0, 0, 1.0]) > 0.5)[0])
    assert r.plane == plane and r.plane_normal == k
    assert r.coordinates == tuple("xyz"[a] for a in range(3) if a != k) + (angle,)
    assert r.wrench_rows("full") == tuple(a for a in range(3) if a != k) + (3 + k,)


@pytest.mark.parametrize("plane", ["xz", "yz"])
def test_turned_body_lengths_tensions_and_fk_match_the_xy_robot(body_xy, plane):
    r = turned("planar-body-4", plane)
    q, _, sign = Q[plane]
    rng = np.random.default_rng(3)
    p_xy = np.zeros((40, 3))
    p_xy[:, :2] = rng.uniform(-0.4, 0.4, (40, 2))
    yaw = rng.uniform(-0.3, 0.3, 40)
    R_xy = ck.rotation_from_rpy(np.stack([0 * yaw, 0 * yaw, yaw], axis=-1))
    p = p_xy @ q.T
    R = q @ R_xy @ q.T
    # Lengths straight from the geometry, not from the code under test.
    a = r.exit_points
    b = r.anchors
    want = np.linalg.norm(p[:, None, :] + np.einsum("nij,mj->nmi", R, b) - a[None], axis=-1)
    ik = ck.inverse_kinematics(r, p, rotation=R)
    np.testing.assert_allclose(ik.branch_lengths, want, rtol=0, atol=1e-12)
    ik_xy = ck.inverse_kinematics(body_xy, p_xy, rotation=R_xy)
    np.testing.assert_allclose(ik.branch_lengths, ik_xy.branch_lengths, atol=1e-12)
    st = ck.solve_tensions(r, p, rotation=R)
    st_xy = ck.solve_tensions(body_xy, p_xy, rotation=R_xy)
    np.testing.assert_array_equal(st.feasible, st_xy.feasible)
    ok = st.feasible
    assert ok.sum() > 10
    np.testing.assert_allclose(st.tensions[ok], st_xy.tensions[ok], rtol=1e-9, atol=1e-9)
    # Forward kinematics from the motor angles gives the pose back in the new plane.
    fk = ck.forward_kinematics(r, ik.motor_angles[:8])
    assert fk.success.all()
    np.testing.assert_allclose(fk.position, p[:8], atol=1e-7)
    np.testing.assert_allclose(fk.rotation, R[:8], atol=1e-7)
    ia = r.coordinates.index(Q[plane][1])
    np.testing.assert_allclose(fk.coordinates[:, ia], sign * yaw[:8], atol=1e-7)
    assert np.all(fk.position[:, r.plane_normal] == 0.0)


def test_angle_beyond_half_turn_is_kept_in_the_xz_plane():
    # pitch in (-pi, pi]: roll-pitch-yaw would fold 2.5 rad into pitch = pi - 2.5 with
    # roll = yaw = pi; the planar coordinate keeps 2.5.
    r = turned("planar-body-4", "xz")
    R = ck.rotation_from_rpy([0.0, 2.5, 0.0])
    q = ck.coordinates_from_pose(r, [0.1, 0.0, 0.05], rotation=R)
    assert q[-1] == pytest.approx(2.5, abs=1e-12)


@pytest.mark.parametrize("plane", ["xz", "yz"])
def test_coordinate_jacobian_matches_finite_differences(plane):
    r = turned("planar-body-4", plane)
    q0 = ck.coordinates_from_pose(
        r,
        Q[plane][0] @ [0.1, -0.2, 0.0],
        rotation=ck.rotation_from_rpy(np.eye(3)[r.plane_normal] * 0.2),
    )
    J = ck.coordinate_jacobian(r, q0)
    h = 1e-6
    for c in range(len(q0)):
        dq = np.zeros_like(q0)
        dq[c] = h
        lp = ck.paid_out_lengths(r, *_lengths_alpha(r, q0 + dq))
        lm = ck.paid_out_lengths(r, *_lengths_alpha(r, q0 - dq))
        np.testing.assert_allclose(J[:, c], (lp - lm) / (2 * h), atol=1e-8)


def _lengths_alpha(r, q):
    p, R, alpha = ck.pose_from_coordinates(r, q)
    return ck.branch_lengths(r, p, R), alpha


@pytest.mark.parametrize("plane", ["xz", "yz"])
def test_turned_workspace_is_the_xy_workspace_with_an_area(body_xy, plane):
    r = turned("planar-body-4", plane)
    ws = evaluate_workspace(r, step=0.05)
    ws_xy = evaluate_workspace(body_xy, step=0.05)
    assert ws.feasible_count == ws_xy.feasible_count > 100
    assert ws.area_m2 == pytest.approx(ws_xy.area_m2)
    assert ws.area_m2 <= ws_xy.feasible_count * 0.05**2  # edge points count part of a cell
    assert ws.volume_m3 == 0.0
    s = ws.summary()
    assert s["area_m2"] == ws.area_m2 and s["volume_m3"] == 0.0


def test_xz_point_mass_example_lengths_and_statics_by_hand():
    r = ck.load_robot(EXAMPLES / "planar-xz-point-3.yaml")
    assert r.plane == "xz" and r.coordinates == ("x", "z") and r.wrench_rows() == (0, 2)
    p = np.array([0.1, 0.0, 0.2])
    ik = ck.inverse_kinematics(r, p)
    want = np.linalg.norm(p - r.exit_points, axis=-1)
    np.testing.assert_allclose(ik.branch_lengths, want, atol=1e-12)
    # Statics by hand: unit vectors from P to the exits balance m g (gravity along -z).
    st = ck.solve_tensions(r, p)
    u = (r.exit_points - p) / want[:, None]
    np.testing.assert_allclose(u[:, [0, 2]].T @ st.tensions, [0.0, 2.0 * 9.81], atol=1e-9)
    assert st.feasible


def test_xz_point_mass_cli_workspace_prints_an_area(capsys):
    assert main(["workspace", str(EXAMPLES / "planar-xz-point-3.yaml"), "--step", "0.1"]) == 0
    out = capsys.readouterr().out
    assert "area " in out and "m²" in out and "volume" not in out


def _doc(**platform):
    doc = yaml_load((EXAMPLES / "planar-xz-point-3.yaml").read_text())
    doc["platform"].update(platform)
    return doc


def test_plane_on_a_spatial_robot_is_refused():
    doc = _doc(motion="point")
    with pytest.raises(RobotDefinitionError, match=r"platform\.plane"):
        parse_spec_and_compile(doc)


def test_cable_off_the_plane_is_refused_with_its_path():
    doc = _doc()
    doc["cables"][1]["exit"] = [1.0, 0.5, 1.0]
    with pytest.raises(RobotDefinitionError, match=r"cables\[1\].*y = 0"):
        parse_spec_and_compile(doc)


def test_gravity_off_the_plane_is_refused():
    doc = _doc()
    doc["gravity"] = [0.0, -9.81, 0.0]
    with pytest.raises(RobotDefinitionError, match=r"gravity.*x-z plane"):
        parse_spec_and_compile(doc)


def test_an_unknown_plane_is_refused():
    with pytest.raises(RobotDefinitionError, match=r"platform\.plane"):
        parse_spec_and_compile(_doc(plane="xw"))


def parse_spec_and_compile(doc):
    return ck.Robot.from_spec(parse_spec(doc, source="robot.yaml"))


def test_pose_off_the_plane_and_a_turn_about_another_axis_are_refused():
    r = turned("planar-body-4", "xz")
    with pytest.raises(InputError, match=r"position: .*expected y = 0"):
        ck.inverse_kinematics(r, [0.0, 0.1, 0.0])
    with pytest.raises(InputError, match=r"rpy: .*turns about y only"):
        ck.inverse_kinematics(r, [0.0, 0.0, 0.0], rpy=[0.0, 0.0, 0.2])


def test_in_plane_robot_declared_spatial_suggests_the_plane():
    # planar-body-4 turned into the x-z plane but declared spatial: 4 cables cannot balance
    # 6 wrench rows; the fix names the plane the robot lies in.
    doc = turned_doc("planar-body-4", "xz")
    doc["platform"]["motion"] = "spatial"
    doc["platform"].pop("plane")
    with pytest.raises(RobotDefinitionError, match=r"motion: planar, plane: xz"):
        parse_spec_and_compile(doc)
