"""The ``cablekit trajectory`` and ``cablekit reconstruct`` commands, through ``main(argv)``."""

from __future__ import annotations

import csv
import json

import pytest
import scipy.io

from cablekit.cli import main

SUMMARY_KEYS = (
    "duration_s",
    "samples",
    "max_cable_speed",
    "min_tension",
    "max_tension",
    "feasible",
    "violations",
)


def _json(capsys):
    return json.loads(capsys.readouterr().out)


def test_reference_json_summary(capsys):
    assert main(["trajectory", "cdsmg-b", "--reference", "--rate", "50", "--json"]) == 0
    s = _json(capsys)
    for key in SUMMARY_KEYS:
        assert key in s
    assert s["duration_s"] == 70.0 and s["samples"] == 3501
    assert s["feasible"] is True and s["violations"] == []
    assert 0.1 < s["max_cable_speed"] < 0.2
    assert 1.0 < s["min_tension"] < s["max_tension"] < 150.0


@pytest.mark.parametrize("fmt", ["csv", "mat", "json"])
def test_outputs_under_out(tmp_path, capsys, fmt):
    out = tmp_path / "run"
    args = ["trajectory", "cdsmg-b", "--reference", "--rate", "10", "--out", str(out)]
    assert main(args + ["--format", fmt, "--no-plots", "--json"]) == 0
    s = _json(capsys)
    table = out / f"trajectory.{fmt}"
    assert str(table) in s["files"]
    assert json.loads((out / "summary.json").read_text())["samples"] == 701
    if fmt == "csv":
        with open(table) as fh:
            header = next(csv.reader(fh))
        assert header[:6] == ["t", "x", "y", "z", "alpha", "motor_A"]
        assert header[-2:] == ["tension_7", "equilibrium"]
    elif fmt == "mat":
        m = scipy.io.loadmat(table, simplify_cells=True)
        assert m["trajectory"]["t"].shape == (701,)
        assert m["units"]["rho_1"] == "m"
    else:
        assert json.loads(table.read_text())["columns"][0] == "t"
    assert not (out / "figures").exists()
    # No temporary files left behind.
    assert not [p for p in out.rglob(".*")]


def test_figures_with_plot_extra(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "run"
    args = ["trajectory", "cdsmg-a", "--reference", "--rate", "5", "--out", str(out)]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "feasible         yes" in text
    assert (out / "figures" / "tensions.png").exists()
    assert (out / "figures" / "path3d.png").exists()


def test_waypoints_file(tmp_path, capsys):
    f = tmp_path / "w.csv"
    f.write_text("t,x,y,z,alpha\n0,0,0,1.2,0\n4,0.2,0,1.3,1.0\n")
    assert main(["trajectory", "cdsmg-b", "--waypoints", str(f), "--rate", "100", "--json"]) == 0
    s = _json(capsys)
    assert s["duration_s"] == 4.0 and s["samples"] == 401


def test_violations_exit_1_with_first_time(tmp_path, capsys):
    f = tmp_path / "fast.csv"
    f.write_text("t,x,y,z,alpha\n0,0,0,1.0,0\n0.05,0,0,1.4,0\n")
    out = tmp_path / "run"
    args = ["trajectory", "cdsmg-b", "--waypoints", str(f), "--rate", "2000", "--json"]
    assert main(args + ["--out", str(out), "--no-plots"]) == 1
    s = _json(capsys)
    assert s["feasible"] is False
    speed = [v for v in s["violations"] if v["quantity"] == "cable_speed"]
    assert speed and all(0 < v["first_time"] < 0.05 for v in speed)
    assert set(speed[0]) >= {"quantity", "name", "first_time", "value", "limit", "count"}
    # The outputs are still written.
    assert (out / "trajectory.csv").exists()


@pytest.mark.parametrize(
    "args, match",
    [
        (["--reference", "--rate", "0"], "--rate"),
        (["--reference", "--rate", "-10"], "--rate"),
        (["--reference", "--rate", "nan"], "--rate"),
        (["--reference", "--rate", "inf"], "--rate: expected"),
        (["--waypoints", "/nonexistent/w.csv"], "no such waypoint file"),
        (["--reference", "--waypoints", "w.csv"], "exactly one of --reference or --waypoints"),
        (["--reference", "--format", "xls"], "--format"),
        ([], "exactly one of --reference or --waypoints"),
        (["--reference", "--dynamics", "full"], "dynamics"),
    ],
)
def test_bad_arguments(capsys, args, match):
    assert main(["trajectory", "cdsmg-b", *args]) == 1
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_bad_waypoint_file_is_one_line_error(tmp_path, capsys):
    f = tmp_path / "w.csv"
    f.write_text("t,x,y,z,alpha\n0,0,0,1.2,0\n0,0.2,0,nan,1.0\n")
    assert main(["trajectory", "cdsmg-b", "--waypoints", str(f)]) == 1
    err = capsys.readouterr().err
    assert "line 3" in err and "'z'" in err and "Traceback" not in err


def test_reconstruct_command(tmp_path, capsys):
    out = tmp_path / "run"
    assert (
        main(
            [
                "trajectory",
                "cdsmg-b",
                "--reference",
                "--rate",
                "5",
                "--out",
                str(out),
                "--no-plots",
                "--json",
            ]
        )
        == 0
    )
    capsys.readouterr()
    poses = tmp_path / "poses.csv"
    argv = ["reconstruct", "cdsmg-b", str(out / "trajectory.csv"), "--out", str(poses), "--json"]
    assert main(argv) == 0
    s = _json(capsys)
    assert s["converged"] == s["samples"] == 351
    with open(poses) as fh:
        assert next(csv.reader(fh)) == ["t", "x", "y", "z", "alpha", "success", "residual"]
