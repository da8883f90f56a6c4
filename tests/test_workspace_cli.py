"""The ``cablekit workspace`` command, through ``main(argv)``."""

from __future__ import annotations

import json

import pytest

from cablekit.cli import main


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_json_keys_and_defaults(capsys):
    code, out, _ = _run(capsys, "workspace", "cdsmg-b", "--json", "--quiet")
    assert code == 0
    d = json.loads(out)
    for k in ("volume_m3", "feasible_count", "total_count", "bounds", "step"):
        assert k in d
    assert d["total_count"] == 30888 and d["step"] == 0.1  # design section 8
    assert d["bounds"] == [[-1.9, 1.9], [-1.6, 1.6], [0.3, 2.6]]
    assert d["settings"]["gamma"] == [-0.5, 0.5]
    # docs/workspace.md (0.1 m grid); the workspace reaches the grid box, where points
    # count part of their cell, so the volume is below points x step^3.
    assert d["volume_m3"] == pytest.approx(4.6538, abs=1e-4)
    assert d["volume_m3"] < d["feasible_count"] * 1e-3
    assert d["home_feasible"] is True


def test_options_as_written_in_the_spec(capsys):
    code, out, _ = _run(
        capsys,
        *"workspace cdsmg-b --step 0.2 --bounds -1.0 1.0 -1.0 1.0 0.5 2.5 --gamma -0.2 0.2 "
        "--model translational --condition feasible --json".split(),
    )
    assert code == 0
    d = json.loads(out)
    assert d["bounds"] == [[-1.0, 1.0], [-1.0, 1.0], [0.5, 2.5]] and d["step"] == 0.2
    assert d["model"] == "translational" and d["total_count"] == 11 * 11 * 11
    assert d["settings"]["gamma"] == [-0.2, 0.2]
    code, out, _ = _run(
        capsys, "workspace", "cdsmg-b", "--condition", "closure", "--json", "--step", "0.4"
    )
    assert code == 0 and json.loads(out)["feasible_count"] == 0
    code, out, _ = _run(capsys, "workspace", "cdsmg-b", "--condition", "static", "--step", "0.4")
    assert code == 0 and "static workspace" in out


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--step", "0"], "step"),
        (["--step", "-1"], "step"),
        (["--bounds", "1", "0", "0", "1", "0", "1"], "bounds"),
        (["--bounds", "0", "1", "0", "nan", "0", "1"], "bounds"),
        (["--gamma", "1", "-1"], "gamma"),
        (["--gamma", "nan", "1"], "gamma"),
        (["--model", "rigid"], "model"),
        (["--condition", "nope"], "condition"),
        (["--scheduler", "local:0"], "scheduler"),
        (["--resume"], "resume"),
        (["--condition", "static", "--gamma", "-1", "1"], "gamma: applies to condition"),
    ],
)
def test_bad_input_exits_1_without_traceback(capsys, argv, match):
    code, out, err = _run(capsys, "workspace", "cdsmg-b", *argv)
    assert code == 1
    assert err.startswith("error: ") and match in err and "Traceback" not in err


def test_unknown_robot_and_wrong_arity(capsys):
    code, _, err = _run(capsys, "workspace", "no-such-robot")
    assert code == 1 and "Traceback" not in err
    code, _, err = _run(capsys, "workspace", "cdsmg-a", "cdsmg-b")
    assert code == 1 and "one ROBOT" in err
    code, _, err = _run(capsys, "workspace", "compare")
    assert code == 1 and "compare" in err


def test_out_and_resume(capsys, tmp_path):
    out = tmp_path / "b.zarr"
    argv = ["workspace", "cdsmg-b", "--step", "0.3", "--out", str(out), "--json"]
    code, text, _ = _run(capsys, *argv)
    assert code == 0 and out.is_dir()
    first = json.loads(text)
    code, text, _ = _run(capsys, *argv, "--resume")  # nothing partial: computes again
    assert code == 0 and json.loads(text)["feasible_count"] == first["feasible_count"]
    nc = tmp_path / "b.nc"
    code, _, _ = _run(capsys, "workspace", "cdsmg-b", "--step", "0.3", "--out", str(nc))
    assert code == 0 and nc.is_file()
    code, _, err = _run(capsys, "workspace", "cdsmg-b", "--out", str(nc), "--resume")
    assert code == 1 and "resume" in err


def test_compare_table_and_figures(capsys, tmp_path):
    figs = tmp_path / "figs"
    code, out, _ = _run(
        capsys,
        "workspace",
        "compare",
        "cdsmg-a",
        "cdsmg-b",
        "cdsmg-c",
        "--step",
        "0.3",
        "--figures",
        str(figs),
    )
    assert code == 0
    assert "model not available" in out  # cdsmg-a has no full model
    for name in ("cdsmg-a", "cdsmg-b", "cdsmg-c"):
        assert name in out
    pngs = sorted(p.name for p in figs.glob("*.png"))
    assert pngs == [
        "wfw-3d-full.png",
        "wfw-3d-translational.png",
        "wfw-slices-full.png",
        "wfw-slices-translational.png",
    ]
    for p in figs.glob("*.png"):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    code, out, _ = _run(
        capsys,
        "workspace",
        "compare",
        "cdsmg-a",
        "cdsmg-b",
        "--step",
        "0.4",
        "--json",
        "--figures",
        str(tmp_path / "f2"),
    )
    rows = json.loads(out)["rows"]
    assert [(r["robot"], r["model"], r["available"]) for r in rows] == [
        ("cdsmg-a", "full", False),
        ("cdsmg-a", "translational", True),
        ("cdsmg-b", "full", True),
        ("cdsmg-b", "translational", True),
    ]


def test_orientation_wrench_vertices_and_interference(capsys, tmp_path):
    from test_workspace_robots import SPATIAL_8

    robot = tmp_path / "s8.yaml"
    robot.write_text(SPATIAL_8)
    csv = tmp_path / "v.csv"
    csv.write_text("fx,fy,fz,mx,my,mz\n5,0,0,0,0,0\n-5,0,0,0,0,0\n")
    code, out, _ = _run(
        capsys,
        "workspace",
        str(robot),
        "--rpy",
        "0",
        "0",
        "0.2",
        "--wrench-vertices",
        str(csv),
        "--step",
        "0.5",
        "--json",
    )
    assert code == 0
    d = json.loads(out)
    assert d["settings"]["wrench_vertices"] == [[5, 0, 0, 0, 0, 0], [-5, 0, 0, 0, 0, 0]]
    assert d["settings"]["rotations"] is not None
    code, out, _ = _run(capsys, "workspace", "cdsmg-c", "--interference", "--step", "0.4")
    assert code == 0 and "cable 5 through the platform" in out
    code, _, err = _run(capsys, "workspace", "cdsmg-b", "--rpy", "0", "0", "0.2")
    assert code == 1 and "cdsmg-b has a fixed orientation" in err
    bad = tmp_path / "bad.csv"
    bad.write_text("fx,fy\n1,2\n")
    code, _, err = _run(capsys, "workspace", "cdsmg-b", "--wrench-vertices", str(bad))
    assert code == 1 and "missing column" in err


def test_compare_rows_are_the_single_robot_runs(capsys, monkeypatch):
    """Each row of the comparison is the workspace of that robot under that model, with the
    paper's loads; one cluster serves every evaluation."""
    import contextlib

    import cablekit as ck
    import cablekit.workspace.backends as backends
    from cablekit.errors import InputError
    from cablekit.workspace import evaluate_workspace
    from cablekit.workspace.compare import compare_workspaces

    robots = [ck.load_robot("cdsmg-a"), ck.load_robot("cdsmg-c")]
    opened = []

    @contextlib.contextmanager
    def fake_client(scheduler):
        opened.append(scheduler)
        yield None  # in-process

    monkeypatch.setattr(backends, "open_client", fake_client)
    cmp = compare_workspaces(robots, step=0.3, scheduler="local:2", progress=False)
    assert opened == ["local:2"]
    for r in cmp.rows:
        if not r["available"]:
            assert (r["robot"], r["model"]) == ("cdsmg-a", "full")
            continue
        robot = ck.load_robot(r["robot"])
        single = evaluate_workspace(robot, model=r["model"], step=0.3, gamma=[-0.5, 0.5])
        assert r["feasible_count"] == single.feasible_count > 0
        assert r["volume_m3"] == single.volume_m3 and r["extents"] == single.summary()["extents"]
    with pytest.raises(InputError, match="models"):
        compare_workspaces(robots, models=("full", "rigid"), step=0.5)
    with pytest.raises(InputError, match="robots"):
        compare_workspaces([], step=0.5)
    code, _, err = _run(capsys, "workspace", "compare", "cdsmg-b", "--model", "full")
    assert code == 1 and "both static models" in err
