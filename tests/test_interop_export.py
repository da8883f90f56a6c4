"""Exporting robots: the MJCF model (structure, masses, the home keyframe holds still in
MuJoCo) and the WCRFX file (round trip through the importer)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cablekit as ck
from cablekit.cli import main
from cablekit.interop import export_mjcf, export_wcrfx, import_wcrfx, mjcf_text
from cablekit.interop.mjcf import exit_sites, home_free_lengths, platform_joints
from cablekit.model.robot import Robot


@pytest.fixture(scope="module")
def mujoco():
    return pytest.importorskip("mujoco", reason="the mujoco package (the [mujoco] extra)")


EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"
ROBOTS = ["cdsmg-a", "cdsmg-b", "cdsmg-c"] + sorted(str(p) for p in EXAMPLES.glob("*.yaml"))


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _model(mujoco, robot, **kw):
    m = mujoco.MjModel.from_xml_string(mjcf_text(robot, **kw))
    return m, mujoco.MjData(m)


@pytest.mark.parametrize("name", ROBOTS, ids=lambda n: Path(n).stem)
def test_every_robot_exports_a_model_that_hangs_still_at_home(mujoco, name):
    r = ck.load_robot(name)
    m, d = _model(mujoco, r)
    assert m.ntendon == m.nu == r.n_cables
    mujoco.mj_resetDataKeyframe(m, d, m.key("home").id)
    mujoco.mj_forward(m, d)
    # The tendons run from the exit sites: the exit points, or over exit pulleys the home
    # tangent points (the wrap r beta is the rest of the branch, docs/interop.md).
    sites, arc = exit_sites(r)
    B = r.home_position + r.anchors @ r.home_rotation.T
    np.testing.assert_allclose(d.ten_length, np.linalg.norm(B - sites, axis=-1), rtol=1e-12)
    np.testing.assert_allclose(d.ten_length + arc, r.home_branch_lengths, rtol=1e-12)
    # The keyframe's free lengths L0 = l / (1 + tau / EA) make MuJoCo's actuators pull with
    # cablekit's tensions at home (where the statics are feasible): the platform is static.
    res = ck.solve_tensions(r, r.home_position, rotation=r.home_rotation)
    if np.all(res.feasible) and r.static_model == "full":
        # The actuators are the drums: their force is the drum torque, tau r_w.
        r_w = r.drum_radius[r.drum_of_branch]
        np.testing.assert_allclose(-d.actuator_force / r_w, res.tensions, rtol=1e-9, atol=1e-9)
        assert np.abs(d.qacc).max() < 1e-8, d.qacc


@pytest.mark.parametrize("name", ROBOTS, ids=lambda n: Path(n).stem)
def test_mass_and_inertia_are_the_robots(mujoco, name):
    r = ck.load_robot(name)
    m, d = _model(mujoco, r)
    mujoco.mj_forward(m, d)
    assert m.body_mass[1:].sum() == pytest.approx(r.mass, rel=1e-14)
    if not r.is_rigid_body:
        return
    # The composite inertia about the platform's centre of mass, in F1 at home: MuJoCo's
    # bodies (principal moments in their inertial frames) against cablekit's
    # I_b + I_p n n^T (the pulley counts with its axial moment).
    total = np.zeros((3, 3))
    R0 = d.xmat[1].reshape(3, 3)
    c0 = d.xipos[1]
    for b in range(1, m.nbody):
        Rb = d.ximat[b].reshape(3, 3)
        Ib = R0.T @ Rb @ np.diag(m.body_inertia[b]) @ Rb.T @ R0
        off = R0.T @ (d.xipos[b] - c0)
        total += Ib + m.body_mass[b] * (off @ off * np.eye(3) - np.outer(off, off))
    want = np.asarray(r.inertia, dtype=float).copy()
    if r.has_loop:
        n = np.asarray(r.pulley.axis) / np.linalg.norm(r.pulley.axis)
        want += r.pulley.inertia * np.outer(n, n)
    np.testing.assert_allclose(total, want, atol=1e-9)


@pytest.mark.parametrize(
    "name, joints, kinds",
    [
        ("cdsmg-b", "physical", ["free"]),
        ("cdsmg-b", "motion", ["slide"] * 3),
        (str(EXAMPLES / "spatial-8.yaml"), "motion", ["free"]),
        (str(EXAMPLES / "planar-xz-point-3.yaml"), "physical", ["slide"] * 2),
        (str(EXAMPLES / "planar-body-4.yaml"), "physical", ["slide", "slide", "hinge"]),
    ],
)
def test_joints_of_the_motion(mujoco, name, joints, kinds):
    r = ck.load_robot(name)
    assert [k for _, k, _ in platform_joints(r, joints)] == kinds
    m, _ = _model(mujoco, r, joints=joints)
    assert m.njnt == len(kinds) + (1 if r.has_loop else 0)


def test_home_free_lengths_pull_with_the_home_tensions():
    r = ck.load_robot("cdsmg-b")
    L0 = home_free_lengths(r)
    tau = ck.solve_tensions(r, r.home_position).tensions
    np.testing.assert_allclose(r.stiffness * (r.home_branch_lengths - L0) / L0, tau, rtol=1e-12)


# ---------------------------------------------------------------------------- WCRFX


def _same(a: Robot, b: Robot, *, names=True):
    for f in ("exit_points", "anchors", "tension_limits", "stiffness", "damping",
              "cable_diameter", "linear_density", "max_cable_speed", "center_of_mass",
              "inertia", "gravity", "home_position", "home_rpy", "drum_radius"):  # fmt: skip
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=1e-15, atol=0, err_msg=f)
    assert a.mass == b.mass and a.motion == b.motion and a.plane == b.plane
    if names:
        assert a.cable_names == b.cable_names


@pytest.mark.parametrize(
    "name", ["spatial-8.yaml", "planar-body-4.yaml", "planar-point-3.yaml", "spatial-16.yaml"]
)
def test_wcrfx_round_trip(tmp_path, name):
    r = ck.load_robot(EXAMPLES / name)
    path = tmp_path / "r.wcrfx"
    _, lost = export_wcrfx(r, path)
    back = Robot.from_spec(import_wcrfx(path))
    _same(r, back)
    assert not [x for x in lost if "loop" in x or "transmission" in x]


def test_wcrfx_round_trip_of_the_cdsmg_keeps_what_both_hold(tmp_path):
    r = ck.load_robot("cdsmg-b")
    path = tmp_path / "b.wcrfx"
    _, lost = export_wcrfx(r, path)
    back = Robot.from_spec(import_wcrfx(path))
    _same(r, back)
    assert back.pulley is None and back.n_motors == 7 and not back.parallelograms
    text = " ".join(lost)
    for what in ("cable loop", "transmission (4 motors for 7 drums)", "3 declared parallelograms"):
        assert what in text


@settings(max_examples=25, deadline=None)
@given(
    st.lists(st.lists(st.floats(-3, 3), min_size=3, max_size=3), min_size=7, max_size=7),
    st.floats(1e3, 1e7),
    st.floats(0.5, 50.0),
)
def test_wcrfx_round_trip_of_random_spatial_robots(tmp_path_factory, exits, ea, mass):
    rng = np.random.default_rng(len(exits))
    spec = ck.load_robot(EXAMPLES / "spatial-8.yaml")
    data = {
        "name": "random",
        "platform": {"motion": "spatial", "mass": mass, "inertia": [0.1, 0.2, 0.3]},
        "home": {"position": [0.0, 0.0, 0.0]},
        "cable_defaults": {"tension_limits": [1.0, 100.0], "stiffness": ea, "drum_radius": 0.05},
        "cables": [
            {"name": str(i + 1), "exit": [e[0], e[1], e[2] + 10.0],
             "anchor": rng.uniform(-0.3, 0.3, 3).tolist()}
            for i, e in enumerate(exits)
        ],
    }  # fmt: skip
    del spec
    from cablekit.model.io import parse_spec

    try:
        r = Robot.from_spec(parse_spec(data))
    except ck.RobotDefinitionError:  # a rank-deficient draw: not a robot
        return
    path = tmp_path_factory.mktemp("w") / "r.wcrfx"
    export_wcrfx(r, path)
    _same(r, Robot.from_spec(import_wcrfx(path)))


def test_cli_exports(mujoco, tmp_path, capsys):
    xml = tmp_path / "b.xml"
    assert run(capsys, "export", "mjcf", "cdsmg-b", "--out", xml)[0] == 0
    assert mujoco.MjModel.from_xml_path(str(xml)).ntendon == 7
    code, _, err = run(capsys, "export", "mjcf", "cdsmg-b", "--out", xml)
    assert code == 1 and "--force" in err
    assert run(capsys, "export", "mjcf", "cdsmg-b", "--out", xml, "--force")[0] == 0
    w = tmp_path / "b.wcrfx"
    code, _, err = run(capsys, "export", "wcrfx", "cdsmg-b", "--out", w)
    assert code == 0 and "not in WCRFX: the cable loop" in err
    # An MJCF file is not a WCRFX file cablekit wrote: refused, left as it was.
    before = xml.read_text()
    code, _, err = run(capsys, "export", "wcrfx", "cdsmg-b", "--out", xml, "--force")
    assert code == 1 and xml.read_text() == before
    code, out, _ = run(capsys, "export", "mjcf", str(EXAMPLES / "spatial-8.yaml"))
    assert code == 0 and out.startswith("<?xml") and "<freejoint" in out
    assert export_mjcf("cdsmg-b") == mjcf_text(ck.load_robot("cdsmg-b"))


def test_drum_actuators_hold_the_platform_at_another_pose(mujoco):
    # Drum angles theta = (L - L0) / r_w at a new pose, with the free lengths L that pull
    # with cablekit's tensions under the file's stiffness k = EA / L0 (L = l - tau / k):
    # MuJoCo's drums hold the platform still there (the actuators' control is the drum
    # angle).
    r = ck.load_robot(EXAMPLES / "spatial-8.yaml")
    m, d = _model(mujoco, r)
    p = np.array([0.3, -0.2, 1.3])
    R = ck.rotation_from_rpy([0.05, -0.03, 0.1])
    l = np.linalg.norm(p + r.anchors @ R.T - r.exit_points, axis=1)
    tau = ck.solve_tensions(r, p, rotation=R).tensions
    L0 = home_free_lengths(r)
    L = l - tau * L0 / r.stiffness
    d.ctrl[:] = (L - L0) / r.drum_radius[r.drum_of_branch]
    from cablekit.interop.mjcf import _quat

    d.qpos[:3], d.qpos[3:7] = p, _quat(R)
    mujoco.mj_forward(m, d)
    assert np.abs(d.qacc).max() < 1e-8, d.qacc
