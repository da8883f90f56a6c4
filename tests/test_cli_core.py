"""The core commands through ``cablekit.cli.main(argv)``."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
import yaml

import cablekit as ck
from cablekit.cli import main
from cablekit.model.io import builtin_text, yaml_load

SELF_CHECK = [6.26, 18.76, 27.14, 18.12, 14.21, 19.14, 20.11]


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *argv):
    code, out, err = run(capsys, *argv)
    assert code == 0, err
    return json.loads(out)


def read_csv(text):
    return list(csv.DictReader(io.StringIO(text)))


# ----------------------------------------------------------------------------- robots
def test_robots(capsys):
    rows = run_json(capsys, "robots", "--json")
    assert {r["name"] for r in rows} >= {"cdsmg-a", "cdsmg-b", "cdsmg-c"}
    b = next(r for r in rows if r["name"] == "cdsmg-b")
    assert b["cables"] == 7 and b["motors"] == 4
    code, out, _ = run(capsys, "robots")
    assert code == 0 and "cdsmg-a" in out


def test_show_prints_a_loadable_file(capsys, tmp_path):
    code, out, _ = run(capsys, "show", "cdsmg-c")
    assert code == 0 and out == builtin_text("cdsmg-c")
    path = tmp_path / "c.yaml"
    path.write_text(out)
    np.testing.assert_array_equal(
        ck.load_robot(path).exit_points, ck.load_robot("cdsmg-c").exit_points
    )


def test_show_unknown(capsys):
    code, _, err = run(capsys, "show", "cdsmg-z")
    assert code == 1 and "unknown built-in robot 'cdsmg-z'" in err and "Traceback" not in err


def test_schema(capsys):
    schema = run_json(capsys, "schema")
    assert schema["title"] == "cablekit robot description"
    assert "cables" in schema["properties"]
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.validate(yaml_load(builtin_text("cdsmg-b")), schema)


# ----------------------------------------------------------------------------- validate
def test_validate_ok(capsys):
    # The spec's exact output: `ok` alone (scripts compare it); details on request.
    code, out, err = run(capsys, "validate", "cdsmg-b")
    assert code == 0 and out == "ok\n" and err == ""
    code, out, _ = run(capsys, "validate", "cdsmg-b", "--verbose")
    assert code == 0 and out.splitlines()[0] == "ok"
    assert "parallelogram 4-5: residual 0.000 mm" in out


def test_validate_lists_every_problem(capsys, tmp_path):
    data = yaml_load(builtin_text("cdsmg-b"))
    data["platform"]["mas"] = 8.0
    data["cables"][3]["anchor"] = [0.2, -0.2]
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    code, out, err = run(capsys, "validate", str(path))
    assert code == 1 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 2
    assert any("platform.mas: unknown key 'mas'; did you mean 'mass'?" in s for s in lines)
    assert any("cables[3].anchor: expected 3 numbers, got 2" in s for s in lines)
    assert all(s.startswith(str(path)) for s in lines)


def test_validate_yaml_syntax(capsys, tmp_path):
    path = tmp_path / "broken.yaml"
    path.write_text("name: [\n")
    code, _, err = run(capsys, "validate", str(path))
    assert code == 1 and "YAML syntax error" in err and "Traceback" not in err


def test_bad_robot_file_in_other_commands(capsys, tmp_path):
    data = yaml_load(builtin_text("cdsmg-b"))
    data["cables"][4]["exit"] = [1.9, 1.7, 3.0]
    path = tmp_path / "off.yaml"
    path.write_text(yaml.safe_dump(data))
    code, _, err = run(capsys, "ik", str(path), "--position", "0", "0", "1.2", "--json")
    assert code == 1
    assert err.startswith("error: ") and "parallelograms[1]" in err and "75.000 mm" in err
    assert "Traceback" not in err
    with pytest.raises(ck.RobotDefinitionError):
        main(["--debug", "ik", str(path), "--position", "0", "0", "1.2"])


# ----------------------------------------------------------------------------- ik
def test_ik_json(capsys):
    out = run_json(
        capsys, "ik", "cdsmg-b", "--position", "0.3", "-0.2", "1.5", "--alpha", "1.0", "--json"
    )
    for key in ("branch_lengths", "cable_lengths", "drum_angles", "motor_angles", "reachable"):
        assert key in out
    ik = ck.inverse_kinematics(ck.load_robot("cdsmg-b"), [0.3, -0.2, 1.5], alpha=1.0)
    np.testing.assert_allclose(out["cable_lengths"], ik.cable_lengths)
    np.testing.assert_allclose(out["motor_angles"], ik.motor_angles)
    assert len(out["drum_angles"]) == 7 and len(out["motor_angles"]) == 4
    assert out["reachable"] is True


def test_ik_cdsmg_a_order(capsys):
    out = run_json(capsys, "ik", "cdsmg-a", "--position", "0", "0", "1.5", "--json")
    assert len(out["branch_lengths"]) == 5


def test_ik_rpy_on_spatial(capsys, tmp_path):
    from pathlib import Path

    robot = str(Path(__file__).resolve().parents[1] / "examples/robots/spatial-8.yaml")
    out = run_json(
        capsys, "ik", robot, "--position", "0.1", "0", "1.5", "--rpy", "0.1", "0", "0.2", "--json"
    )
    ik = ck.inverse_kinematics(ck.load_robot(robot), [0.1, 0, 1.5], rpy=[0.1, 0, 0.2])
    np.testing.assert_allclose(out["branch_lengths"], ik.branch_lengths)


def test_ik_rpy_refused_for_locked_orientation(capsys):
    code, _, err = run(
        capsys, "ik", "cdsmg-b", "--position", "0", "0", "1", "--rpy", "0.1", "0", "0"
    )
    assert code == 1 and "--rpy" in err


def test_ik_needs_a_pose(capsys):
    code, _, err = run(capsys, "ik", "cdsmg-b", "--json")
    assert code == 1 and "--position" in err


# ----------------------------------------------------------------------------- fk
def test_fk_json(capsys):
    out = run_json(capsys, "fk", "cdsmg-b", "--motor-angles", "1", "-2", "3", "-4", "--json")
    assert {"position", "alpha", "success", "residual"} <= set(out)
    assert out["success"] is True and out["residual"] < 1e-9
    ik = ck.inverse_kinematics(ck.load_robot("cdsmg-b"), out["position"], alpha=out["alpha"])
    np.testing.assert_allclose(ik.motor_angles, [1, -2, 3, -4], atol=1e-8)


def test_fk_wrong_count(capsys):
    code, _, err = run(capsys, "fk", "cdsmg-b", "--motor-angles", "1", "2")
    assert code == 1 and "expected 4 values (A, B, C, D), got 2" in err


# ----------------------------------------------------------------------------- statics
def test_statics_json_self_check(capsys):
    out = run_json(
        capsys, "statics", "cdsmg-b", "--position", "0", "0", "1.2", "--gamma", "0.5", "--json"
    )
    for key in ("tensions", "motor_torques", "feasible", "violations"):
        assert key in out
    np.testing.assert_allclose(out["tensions"], SELF_CHECK, atol=0.006)
    assert out["feasible"] is True and out["violations"] == []


def test_statics_environment_mode(capsys):
    a = run_json(
        capsys, "statics", "cdsmg-b", "--position", "0", "0", "1.2", "--gamma", "0.5", "--json"
    )
    b = run_json(
        capsys,
        "statics",
        "cdsmg-b",
        "--position",
        "0",
        "0",
        "1.2",
        "--gamma",
        "0.5",
        "--pulley-load",
        "environment",
        "--json",
    )
    assert not np.allclose(a["tensions"], b["tensions"])


def test_statics_violations(capsys):
    out = run_json(capsys, "statics", "cdsmg-b", "--position", "1.8", "1.5", "0.4", "--json")
    assert out["feasible"] is False
    assert out["violations"], out
    for v in out["violations"]:
        assert v["kind"] in ("tension_min", "tension_max", "motor_torque")
        assert v["name"] in list("1234567")


@pytest.mark.parametrize(
    "argv, text",
    [
        (["ik", "cdsmg-b", "--position", "nan", "0", "1.2"], "position: expected finite"),
        (["ik", "cdsmg-b", "--position", "0", "0", "1.2", "--alpha", "inf"], "alpha"),
        (["statics", "cdsmg-b", "--position", "0", "0", "1.2", "--gamma", "nan"], "gamma"),
        (["fk", "cdsmg-b", "--motor-angles", "0", "0", "inf", "0"], "--motor-angles: expected"),
    ],
)
def test_non_finite_numbers_exit_1(capsys, argv, text):
    code, out, err = run(capsys, *argv)
    assert code == 1 and out == ""
    assert err.startswith("error: ") and text in err and "Traceback" not in err


def test_statics_bad_option(capsys):
    code, _, err = run(
        capsys, "statics", "cdsmg-b", "--position", "0", "0", "1", "--pulley-load", "floor"
    )
    assert code == 1 and "pulley_load" in err
    code, _, err = run(
        capsys, "statics", "cdsmg-a", "--position", "0", "0", "1", "--method", "exact"
    )
    assert code == 1 and "square" in err


# ----------------------------------------------------------------------------- --poses
@pytest.fixture
def poses_csv(tmp_path):
    path = tmp_path / "poses.csv"
    path.write_text("x,y,z,alpha,gamma\n0,0,1.2,0,0.5\n0.3,0.2,1.5,1.0,0\n-0.5,0.4,1.0,-2.0,-0.5\n")
    return path


def test_ik_poses_json_in_row_order(capsys, poses_csv):
    out = run_json(capsys, "ik", "cdsmg-b", "--poses", str(poses_csv))
    assert isinstance(out, list) and len(out) == 3
    r = ck.load_robot("cdsmg-b")
    for rec, (p, a) in zip(
        out, [([0, 0, 1.2], 0), ([0.3, 0.2, 1.5], 1.0), ([-0.5, 0.4, 1.0], -2.0)], strict=True
    ):
        np.testing.assert_allclose(
            rec["motor_angles"], ck.inverse_kinematics(r, p, alpha=a).motor_angles
        )


def test_poses_round_trip_ik_fk_ik(capsys, poses_csv, tmp_path):
    code, ik_csv, _ = run(capsys, "ik", "cdsmg-b", "--poses", str(poses_csv), "--csv")
    assert code == 0
    rows = read_csv(ik_csv)
    assert len(rows) == 3 and "motor_angles_A" in rows[0] and "cable_lengths_7" in rows[0]
    # ik --csv output is accepted by fk --poses ...
    ik_path = tmp_path / "ik.csv"
    ik_path.write_text(ik_csv)
    code, fk_csv, _ = run(capsys, "fk", "cdsmg-b", "--poses", str(ik_path), "--csv")
    assert code == 0
    fk_rows = read_csv(fk_csv)
    got = np.array([[float(r[k]) for k in ("x", "y", "z", "alpha")] for r in fk_rows])
    np.testing.assert_allclose(
        got, [[0, 0, 1.2, 0], [0.3, 0.2, 1.5, 1.0], [-0.5, 0.4, 1.0, -2.0]], atol=1e-8
    )
    assert all(r["success"] == "True" for r in fk_rows)
    # ... and fk --csv output by ik --poses.
    fk_path = tmp_path / "fk.csv"
    fk_path.write_text(fk_csv)
    again = run_json(capsys, "ik", "cdsmg-b", "--poses", str(fk_path))
    np.testing.assert_allclose(
        [rec["motor_angles"] for rec in again],
        [[float(r[f"motor_angles_{m}"]) for m in "ABCD"] for r in rows],
        atol=1e-7,
    )


def test_fk_poses_by_motor_name(capsys, tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("A,B,C,D\n0,0,0,0\n1,-2,3,-4\n")
    out = run_json(capsys, "fk", "cdsmg-b", "--poses", str(path))
    np.testing.assert_allclose(out[0]["position"], [0, 0, 1.2], atol=1e-12)
    assert [o["success"] for o in out] == [True, True]


@pytest.mark.parametrize(
    "argv, clash",
    [
        (["ik", "cdsmg-b", "--alpha", "0.3"], "--alpha"),
        (["ik", "cdsmg-b", "--position", "0", "0", "1"], "--position"),
        (["statics", "cdsmg-b", "--gamma", "0.5", "--rpy", "0", "0", "0"], "--rpy, --gamma"),
    ],
)
def test_single_pose_options_clash_with_poses(capsys, poses_csv, argv, clash):
    # A value the file would silently override is refused, naming the option.
    code, out, err = run(capsys, *argv, "--poses", str(poses_csv))
    assert code == 1 and out == "" and f"drop {clash}" in err


def test_fk_motor_angles_clash_with_poses(capsys, tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("A,B,C,D\n0,0,0,0\n")
    code, _, err = run(capsys, "fk", "cdsmg-b", "--poses", str(path), "--motor-angles", "0", "0")
    assert code == 1 and "drop --motor-angles" in err


def test_statics_poses_csv(capsys, poses_csv):
    code, out, _ = run(capsys, "statics", "cdsmg-b", "--poses", str(poses_csv), "--csv")
    assert code == 0
    rows = read_csv(out)
    assert len(rows) == 3
    np.testing.assert_allclose(
        [float(rows[0][f"tensions_{i}"]) for i in "1234567"], SELF_CHECK, atol=0.006
    )
    assert rows[0]["feasible"] == "True"
    assert {"motor_torques_A", "violations", "status"} <= set(rows[0])


@pytest.mark.parametrize(
    "text, message",
    [
        ("x,y\n0,0\n", "missing column(s) ['z']"),
        ("x,y,z,w\n0,0,1,1\n", "unknown column 'w'"),
        ("x,y,z\n0,0,abc\n", "line 2, column 'z': not a number: 'abc'"),
        ("x,y,z\n0,0,nan\n", "expected a finite number"),
        ("x,y,z\n", "no data rows"),
        ("x,y,z,roll\n0,0,1,0\n", "roll, pitch, yaw"),
    ],
)
def test_bad_poses_file(capsys, tmp_path, text, message):
    path = tmp_path / "bad.csv"
    path.write_text(text)
    code, _, err = run(capsys, "ik", "cdsmg-b", "--poses", str(path))
    assert code == 1 and message in err and "Traceback" not in err


def test_missing_poses_file(capsys, tmp_path):
    code, _, err = run(capsys, "ik", "cdsmg-b", "--poses", str(tmp_path / "none.csv"))
    assert code == 1 and "none.csv: no such file" in err


def test_usage_error_exit_code(capsys):
    code, _, _ = run(capsys, "ik")
    assert code == 2


def test_python_dash_m():
    import subprocess
    import sys

    res = subprocess.run(
        [sys.executable, "-m", "cablekit", "robots", "--json"], capture_output=True, text=True
    )
    assert res.returncode == 0 and "cdsmg-b" in res.stdout


def test_bare_cablekit_prints_the_help_and_succeeds(capsys):
    assert main([]) == 0
    out = capsys.readouterr().out
    assert "Usage" in out and "workspace" in out
