"""Orientation inputs (the CLI's pose options, pose CSVs, a robot file's home) in every form,
and the fields a robot file may leave out (stiffness, inertia) until an analysis needs them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

import cablekit as ck
from cablekit.cli import main
from cablekit.errors import InputError, RobotDefinitionError

ROOT = Path(__file__).resolve().parents[1]
SPATIAL_8 = ROOT / "examples" / "robots" / "spatial-8.yaml"


def _rot(axis, angle):
    c, s = np.cos(angle), np.sin(angle)
    i = "xyz".index(axis)
    j, k = (i + 1) % 3, (i + 2) % 3
    R = np.eye(3)
    R[j, j], R[j, k], R[k, j], R[k, k] = c, -s, s, c
    return R


# An orientation written out from elementary rotations: yaw 0.4, pitch -0.2, roll 0.1.
R_REF = _rot("z", 0.4) @ _rot("y", -0.2) @ _rot("x", 0.1)


def _quaternion(R):
    """[w, x, y, z] of R (Shepperd's method for a trace > 0), written here."""
    w = 0.5 * np.sqrt(1 + np.trace(R))
    return np.array([w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w),
                     (R[1, 0] - R[0, 1]) / (4 * w)])  # fmt: skip


def _statics(capsys, *args):
    assert main(["statics", str(SPATIAL_8), "--position", "0.1", "0", "1.5", *args, "--json"]) == 0
    return np.array(json.loads(capsys.readouterr().out)["tensions"])


def test_every_cli_form_gives_the_same_pose(capsys):
    ref = _statics(capsys, "--rpy", "0.1", "-0.2", "0.4")
    forms = [
        ("--euler", "ZYX", "--rpy", "0.4", "-0.2", "0.1"),
        ("--euler", "xyz", "--rpy", "0.1", "-0.2", "0.4"),
        ("--rpy", *(str(float(np.degrees(a))) for a in (0.1, -0.2, 0.4)),
         "--degrees"),
        ("--quaternion", *map(str, _quaternion(R_REF).tolist())),
        ("--rotation", *map(str, R_REF.ravel().tolist())),
    ]  # fmt: skip
    for args in forms:
        np.testing.assert_allclose(_statics(capsys, *args), ref, rtol=1e-9, err_msg=str(args))
    # And the pose is the one written out above: the tensions at R_REF from the API.
    res = ck.solve_tensions(ck.load_robot(SPATIAL_8), [0.1, 0.0, 1.5], rotation=R_REF)
    np.testing.assert_allclose(ref, res.tensions, rtol=1e-9)


def test_pose_csv_forms(tmp_path, capsys):
    robot = ck.load_robot(SPATIAL_8)
    q = _quaternion(R_REF)
    files = {
        "rpy.csv": "x,y,z,roll,pitch,yaw\n0.1,0,1.5,0.1,-0.2,0.4\n",
        "q.csv": "x,y,z,qw,qx,qy,qz\n0.1,0,1.5," + ",".join(map(str, q.tolist())) + "\n",
        "m.csv": "x,y,z," + ",".join(f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))
        + "\n0.1,0,1.5," + ",".join(map(str, R_REF.ravel().tolist())) + "\n",
    }  # fmt: skip
    ref = ck.inverse_kinematics(robot, [0.1, 0, 1.5], rotation=R_REF).branch_lengths
    for name, text in files.items():
        f = tmp_path / name
        f.write_text(text)
        assert main(["ik", str(SPATIAL_8), "--poses", str(f), "--json"]) == 0
        got = json.loads(capsys.readouterr().out)[0]["branch_lengths"]
        np.testing.assert_allclose(got, ref, rtol=1e-12, err_msg=name)
    f = tmp_path / "e.csv"
    f.write_text("x,y,z,euler1,euler2,euler3\n0.1,0,1.5,22.918311805232928,-11.459155902616464,"
                 "5.729577951308232\n")  # fmt: skip
    assert main(["ik", str(SPATIAL_8), "--poses", str(f), "--euler", "ZYX", "--degrees",
                 "--json"]) == 0  # fmt: skip
    got = json.loads(capsys.readouterr().out)[0]["branch_lengths"]
    np.testing.assert_allclose(got, ref, rtol=1e-12)


@pytest.mark.parametrize(
    "args, match",
    [
        (("--euler", "xyx", "--rpy", "0", "0", "0"), None),
        (("--euler", "abc", "--rpy", "0", "0", "0"), "--euler: expected an Euler sequence"),
        (("--euler", "xxy", "--rpy", "0", "0", "0"), "--euler: expected an Euler sequence"),
        (("--rpy", "0", "0", "30"), "--rpy: 30 rad is more than a full turn.*--degrees"),
        (("--quaternion", "2", "0", "0", "0"), "--quaternion: expected a unit quaternion"),
        (("--rotation", "1", "0", "0", "0", "1", "0", "0", "0", "-1"), "--rotation: expected a"),
        (("--rpy", "0", "0", "0.1", "--quaternion", "1", "0", "0", "0"), "give one orientation"),
    ],
)
def test_bad_orientation_options(capsys, args, match):
    argv = ["ik", str(SPATIAL_8), "--position", "0", "0", "1.5", *args]
    if match is None:
        assert main(argv) == 0
        capsys.readouterr()
        return
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    import re

    assert re.search(match, err[0]), err[0]


def test_orientation_for_a_fixed_orientation_robot_is_refused(capsys):
    q = ["0.9950041652780258", "0", "0", "0.09983341664682815"]
    assert main(["ik", "cdsmg-b", "--position", "0", "0", "1.2", "--quaternion", *q]) == 1
    assert "fixed orientation" in capsys.readouterr().err


def _robot_doc(**home):
    doc = yaml.safe_load(SPATIAL_8.read_text())
    doc["home"] = {"position": [0.0, 0.0, 1.5], **home}
    return doc


@pytest.mark.parametrize(
    "home",
    [
        {"rpy": [0.1, -0.2, 0.4]},
        {"rpy": [float(np.degrees(0.1)), float(np.degrees(-0.2)), float(np.degrees(0.4))],
         "degrees": True},
        {"quaternion": list(map(float, _quaternion(R_REF)))},
        {"rotation": R_REF.tolist()},
        {"euler": {"sequence": "ZYX", "angles": [0.4, -0.2, 0.1]}},
    ],
)  # fmt: skip
def test_home_in_every_form(tmp_path, home):
    f = tmp_path / "r.yaml"
    f.write_text(yaml.safe_dump(_robot_doc(**home)))
    robot = ck.load_robot(f)
    np.testing.assert_allclose(robot.home_rotation, R_REF, atol=1e-12)


@pytest.mark.parametrize(
    "home, match",
    [
        ({"rpy": [0.0, 0.0, 20.0]}, r"home.rpy: 20 rad is more than a full turn"),
        ({"rpy": [0.1, 0, 0], "quaternion": [1, 0, 0, 0]}, "give one orientation"),
        ({"euler": {"sequence": "zzx", "angles": [0, 0, 0]}}, "home.euler.sequence"),
        ({"quaternion": [1, 1, 0, 0]}, "home.quaternion: expected a unit quaternion"),
    ],
)
def test_bad_home(tmp_path, home, match):
    f = tmp_path / "r.yaml"
    f.write_text(yaml.safe_dump(_robot_doc(**home)))
    with pytest.raises(RobotDefinitionError, match=match):
        ck.load_robot(f)


def test_only_the_analyses_that_need_them_ask_for_stiffness_and_inertia(tmp_path):
    from cablekit.simulation import simulate, stiffness_matrix
    from cablekit.trajectory import QuinticSegment, Trajectory, joint_space_profile

    doc = yaml.safe_load(SPATIAL_8.read_text())
    del doc["cable_defaults"]["stiffness"]
    del doc["platform"]["size"]
    f = tmp_path / "bare.yaml"
    f.write_text(yaml.safe_dump(doc))
    bare = ck.load_robot(f)
    full = ck.load_robot(SPATIAL_8)
    p = [0.1, 0.0, 1.5]
    # Kinematics, statics and the wrench-feasible workspace need neither.
    np.testing.assert_array_equal(
        ck.inverse_kinematics(bare, p, rotation=R_REF).motor_angles,
        ck.inverse_kinematics(full, p, rotation=R_REF).motor_angles,
    )
    np.testing.assert_array_equal(
        ck.solve_tensions(bare, p, rotation=R_REF).tensions,
        ck.solve_tensions(full, p, rotation=R_REF).tensions,
    )
    from cablekit.workspace import evaluate_workspace

    box = np.array([[-0.4, 0.4], [-0.3, 0.3], [1.2, 1.8]])
    ws_bare = evaluate_workspace(bare, bounds=box, step=0.2)
    ws_full = evaluate_workspace(full, bounds=box, step=0.2)
    assert ws_bare.mask.any() and np.array_equal(ws_bare.mask, ws_full.mask)
    seg = QuinticSegment.rest_to_rest(0.0, 1.0, [0, 0, 1.5], [0, 0, 1.6])
    joint_space_profile(bare, Trajectory([seg]), rate=50, dynamics="static")
    # The analyses that need them say which field.
    with pytest.raises(InputError, match="elastic simulation needs the cables' stiffness"):
        simulate(bare, Trajectory([seg]))
    with pytest.raises(InputError, match="stiffness matrix needs the cables' stiffness"):
        stiffness_matrix(bare, p, tensions=np.ones(8))
    from cablekit.interop.wcrfx import wcrfx_text

    with pytest.raises(InputError, match="a WireX file needs the cables' stiffness"):
        wcrfx_text(bare)
    no_inertia = bare.replace(stiffness=full.stiffness)
    with pytest.raises(InputError, match="needs the platform's inertia.*platform.size"):
        simulate(no_inertia, Trajectory([seg]))
