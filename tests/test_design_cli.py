"""The ``cablekit design`` commands through ``main(argv)``, and the study report."""

from __future__ import annotations

import json

import numpy as np
import pytest

import cablekit as ck
from cablekit.cli import main
from cablekit.model.compile import parallelogram_residual

pytest.importorskip("optuna")


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory):
    """A small two-objective study (coarse grid), shared by the report tests."""
    out = tmp_path_factory.mktemp("design") / "study"
    code = main(
        [
            "design", "optimize", "cdsmg-b", "--objective", "volume", "--objective", "lock",
            "--trials", "30", "--step", "0.2", "--out", str(out), "--json",
        ]
    )  # fmt: skip
    assert code == 0
    return out


def test_optimize_json_keys_and_files(study_dir):
    s = json.loads((study_dir / "summary.json").read_text())
    for k in ("best_value", "trials", "best_robot", "pareto"):
        assert k in s
    assert s["trials"] == 30 and s["objectives"] == ["volume", "lock"]
    assert s["counts"]["complete"] + s["counts"]["failed"] == 30
    # The base design is trial 0, scored with the volume of the workspace engine on the
    # same grid (step 0.2 m) and the lock stiffness of the elastic model at home.
    base = ck.load_robot("cdsmg-b")
    from cablekit.design import lock_stiffness
    from cablekit.workspace import evaluate_workspace

    ws = evaluate_workspace(base, step=0.2, margins=False)
    assert s["base_values"]["volume"] == pytest.approx(ws.volume_m3, rel=1e-12)
    assert s["base_values"]["lock"] == pytest.approx(lock_stiffness(base, base.home_position))
    assert s["pareto"], "the base design is feasible, so the front is not empty"
    vals = np.array([[p["values"]["volume"], p["values"]["lock"]] for p in s["pareto"]])
    for i in range(len(vals)):  # nobody on the front dominates another member
        dom = np.all(vals >= vals[i], axis=1) & np.any(vals > vals[i], axis=1)
        assert not dom.any()
    for p in s["pareto"] + [{"robot": s["best_robot"]}]:
        r = ck.load_robot(p["robot"])
        for pg in r.parallelograms:
            assert parallelogram_residual(r.exit_points, r.anchors, pg.side_a, pg.side_b) < 1e-8


def test_report_writes_figures(capsys, study_dir):
    code, out, _ = _run(capsys, "design", "report", study_dir, "--json")
    assert code == 0
    d = json.loads(out)
    assert set(d["figures"]) == {"history", "pareto", "workspace"}
    for path in d["figures"].values():
        with open(path, "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    rep = json.loads((study_dir / "report" / "report.json").read_text())
    assert rep["best_trial"] == json.loads((study_dir / "summary.json").read_text())["best_trial"]


def test_workspace_figure_compares_on_one_scale():
    # Side by side, equal colours must mean equal sizes, and each pixel sits on its grid point.
    pytest.importorskip("matplotlib")
    import matplotlib.pyplot as plt

    from cablekit.design import default_space, make_problem
    from cablekit.design.report import plot_workspaces
    from cablekit.workspace import evaluate_workspace

    base = ck.load_robot("cdsmg-b")
    space = default_space(base)
    u = space.encode()
    u[:2] = [0.1, 0.9]
    other = space.robot_for(u)
    problem = make_problem(space, "volume", step=0.4)
    fig = plot_workspaces([("base", base), ("other", other)], problem=problem)
    axes = np.array(fig.axes[:4]).reshape(2, 2)  # then the four colour bars
    g = problem.grid
    for row in range(2):
        lims = [axes[row, k].images[0].get_clim() for k in range(2)]
        assert lims[0] == lims[1]
    tops = [
        evaluate_workspace(r, grid=g, margins=False).mask.sum(axis=2) * g.step
        for r in (base, other)
    ]
    assert lims and axes[0, 0].images[0].get_clim() == (0.0, max(float(t.max()) for t in tops))
    x0, x1, y0, y1 = axes[0, 0].images[0].get_extent()
    assert (x0, x1) == pytest.approx((g.x[0] - 0.2, g.x[-1] + 0.2))
    assert (y0, y1) == pytest.approx((g.y[0] - 0.2, g.y[-1] + 0.2))
    plt.close(fig)


def test_planar_study_reports_an_area(capsys, tmp_path):
    pytest.importorskip("matplotlib")
    from conftest import EXAMPLES

    out = tmp_path / "planar"
    robot = EXAMPLES / "robots" / "planar-body-4.yaml"
    code, _, err = _run(
        capsys, "design", "optimize", robot, "--trials", "3", "--out", out, "--json"
    )
    assert code == 0, err
    s = json.loads((out / "summary.json").read_text())
    assert s["base_values"]["volume"] == s["base_metrics"]["area_m2"]
    from cablekit.design import load_result
    from cablekit.design.report import _label

    assert _label("volume", load_result(out)) == "WFW area (m²)"
    code, out_, _ = _run(capsys, "design", "report", out, "--json")
    assert code == 0 and "workspace" in json.loads(out_)["figures"]


def test_history_legend_hides_no_trial_and_a_projected_front_says_so(study_dir):
    pytest.importorskip("matplotlib")
    import dataclasses

    import matplotlib.pyplot as plt

    from cablekit.design import load_result
    from cablekit.design.report import plot_history, plot_pareto

    res = load_result(study_dir)
    ax = plot_history(res)
    ax.figure.canvas.draw()
    assert ax.get_legend().get_window_extent().x0 >= ax.get_window_extent().x1
    plt.close(ax.figure)
    ax = plot_pareto(res)
    assert ax.get_title() == ""
    plt.close(ax.figure)
    three = dataclasses.replace(res, objectives=(*res.objectives, "margin"))
    ax = plot_pareto(three)
    assert "Pareto front of 3 objectives" in ax.get_title()
    plt.close(ax.figure)


def test_rerun_resumes_to_a_larger_size(capsys, tmp_path):
    out = tmp_path / "s"
    argv = ["design", "optimize", "cdsmg-b", "--step", "0.2", "--out", out, "--json"]
    assert _run(capsys, *argv, "--trials", "6")[0] == 0
    code, text, _ = _run(capsys, *argv, "--trials", "10")
    assert code == 0
    d = json.loads(text)
    assert d["trials"] == 10
    # Other settings on the same study are refused, naming them.
    code, _, err = _run(capsys, *argv, "--trials", "12", "--gamma", "-0.2", "0.2")
    assert code == 1 and "other settings" in err and "Traceback" not in err


def test_space_and_evaluate(capsys):
    code, out, _ = _run(capsys, "design", "space", "cdsmg-b", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["dimension"] == 12 and d["symmetry"] == "yz"
    assert {p["unit"]: p["kind"] for p in d["parts"]} == {
        "12-3": "free", "4-5": "free", "6-7": "mirror"
    }  # fmt: skip
    # Exits on the ceiling (z = 3 m), anchors on the top face (z1 = 0.1 m): design §8.
    assert all(r[2] == [3.0, 3.0] for r in d["exit_regions"].values())
    assert all(r[2] == [0.1, 0.1] for r in d["anchor_regions"].values())
    code, out, _ = _run(capsys, "design", "space", "cdsmg-b", "--yaml")
    assert code == 0 and "symmetry:" in out and "mirror:" in out
    code, out, _ = _run(capsys, "design", "evaluate", "cdsmg-b", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["volume_m3"] == pytest.approx(4.65375, abs=1e-9)  # docs/workspace.md, step 0.1
    assert d["feasible"] is True and d["task_points"] == 1


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--objective", "speed"], "objective"),
        (["--objective", "margin"], "task box"),
        (["--sampler", "annealing"], "sampler"),
        (["--objective", "volume,lock", "--sampler", "cmaes"], "cmaes"),
        (["--trials", "0"], "trials"),
        (["--workers", "0"], "workers"),
        (["--storage", "notaurl"], "storage"),
        (["--storage", "sqlite:////nonexistent-dir/x/study.db"], "storage"),
        (["--task-box", "1", "0", "0", "1", "0", "1"], "task_box"),
    ],
)
def test_bad_input_is_one_line_before_any_trial(capsys, tmp_path, args, needle):
    out = tmp_path / "s"
    code, _, err = _run(capsys, "design", "optimize", "cdsmg-b", "--out", out, *args)
    assert code == 1, err
    assert needle in err and "Traceback" not in err
    assert not (out / "study.journal").exists() or _n_trials(out) == 0


def _n_trials(out) -> int:
    import optuna

    from cablekit.design.storage import default_storage, open_storage

    storage = open_storage(default_storage(out))
    names = optuna.study.get_all_study_names(storage)
    return sum(len(optuna.load_study(study_name=n, storage=storage).trials) for n in names)


def test_bad_space_file(capsys, tmp_path):
    f = tmp_path / "space.yaml"
    f.write_text("exits: {x: [1.0, -1.0], y: [0, 1], z: [3, 3]}\n")
    code, _, err = _run(capsys, "design", "optimize", "cdsmg-b", "--space", f, "--out",
                        tmp_path / "s")  # fmt: skip
    assert code == 1 and "exits.x" in err and "empty interval" in err
    code, _, err = _run(capsys, "design", "space", "cdsmg-b", "--space", tmp_path / "none.yaml")
    assert code == 1 and "--space" in err


def test_report_on_a_folder_that_is_not_a_study(capsys, tmp_path):
    code, _, err = _run(capsys, "design", "report", tmp_path)
    assert code == 1 and "not a design-study folder" in err


def test_evaluate_a_written_design(capsys, tmp_path):
    """A design written to a file (coordinates rounded to 1e-9 m) scores as it did in the
    study: its pinned parallelograms are one offset within the file's tolerance."""
    from cablekit.design import default_space, evaluate_design, make_problem
    from cablekit.design.optimize import _base_yaml, design_robot_yaml

    base = ck.load_robot("cdsmg-b")
    sp = default_space(base)
    u = np.random.default_rng(3).random(sp.dimension)
    A, B = sp.decode(u)
    path = tmp_path / "d.yaml"
    path.write_text(design_robot_yaml(_base_yaml(base)[0], A, B, name="d", note="test."))
    code, out, err = _run(capsys, "design", "evaluate", path, "--step", "0.2", "--json")
    assert code == 0, err
    want = evaluate_design(make_problem(sp, ("volume",), step=0.2), u)
    assert json.loads(out)["volume_m3"] == pytest.approx(want.metrics["volume_m3"], abs=1e-9)


def test_space_yaml_of_a_robot_without_a_frame_box(capsys, tmp_path):
    from conftest import EXAMPLES

    text = (EXAMPLES / "robots" / "spatial-8.yaml").read_text()
    robot = tmp_path / "noframe.yaml"
    robot.write_text("\n".join(ln for ln in text.splitlines() if not ln.startswith("frame:")))
    space = tmp_path / "space.yaml"
    space.write_text("exits: {x: [-2, 2], y: [-1.5, 1.5], z: [0, 3]}\n")
    code, out, err = _run(capsys, "design", "space", robot, "--space", space, "--yaml")
    assert code == 0, err
    assert (
        "#   1: [[-2.0, 2.0], [-1.5, 1.5], [0.0, 3.0]] | [[-0.2, 0.2], [-0.15, 0.15], [0.1, 0.1]]"
        in out
    )
    code, _, err = _run(capsys, "design", "space", robot)
    assert code == 1 and "exits: spatial-8 declares no frame box" in err and "Traceback" not in err


def test_report_of_a_study_without_a_feasible_design(capsys, tmp_path):
    # A best.yaml put into the folder by someone else is not this study's best design.
    pytest.importorskip("matplotlib")
    out = tmp_path / "none"
    out.mkdir()
    from cablekit.design.optimize import _base_yaml

    other = _base_yaml(ck.load_robot("cdsmg-a"))[0]
    (out / "best.yaml").write_text(other)
    corner = ["1.5", "1.9", "1.2", "1.6", "2.2", "2.6"]  # outside the WFW of every trial
    args = ["design", "optimize", "cdsmg-b", "--trials", "2", "--step", "0.4"]
    args += ["--task-box", *corner, "--out", out, "--json"]
    # A folder of something else is no study folder: refused, the file left alone.
    code, _, err = _run(capsys, *args)
    assert code == 1 and "not a design-study folder written by cablekit" in err
    assert (out / "best.yaml").read_text() == other
    (out / "best.yaml").unlink()
    code, stdout, err = _run(capsys, *args)
    assert code == 0, err
    (out / "best.yaml").write_text(other)
    s = json.loads(stdout)
    assert s["best_robot"] is None and s["counts"]["feasible"] == 0
    code, stdout, err = _run(capsys, "design", "report", out, "--json")
    assert code == 0, err
    assert set(json.loads(stdout)["figures"]) == {"history"}


def test_report_when_the_study_database_is_gone(capsys, tmp_path):
    out = tmp_path / "gone"
    code, _, err = _run(
        capsys, "design", "optimize", "cdsmg-b", "--trials", "2", "--step", "0.4", "--out", out
    )
    assert code == 0, err
    man = json.loads((out / "design.json").read_text())
    (out / "design.json").write_text(json.dumps({**man, "study": "other"}))
    code, _, err = _run(capsys, "design", "report", out)
    assert code == 1 and "study: no study 'other' in journal:///" in err
    assert "Traceback" not in err
    (out / "design.json").write_text(json.dumps(man))
    (out / "study.journal").unlink()
    code, _, err = _run(capsys, "design", "report", out)
    assert code == 1 and "storage: the study database" in err and "does not exist" in err
    assert not (out / "study.journal").exists()  # not created empty in its place


def test_trials_left_running_are_reported(capsys, tmp_path):
    import optuna

    out = tmp_path / "left"
    argv = ["design", "optimize", "cdsmg-b", "--trials", "2", "--step", "0.4", "--out", out]
    code, stdout, err = _run(capsys, *argv)
    assert code == 0, err
    assert "still marked running" not in stdout
    from cablekit.design import open_storage

    storage = open_storage(json.loads((out / "design.json").read_text())["storage"])
    # A trial of a worker elsewhere that died: tagged, its process not known here.
    trial = optuna.load_study(study_name="cdsmg-b-volume", storage=storage).ask()
    trial.set_user_attr("worker", "elsewhere:1:0")
    code, stdout, err = _run(capsys, *argv)
    assert code == 0, err
    assert "1 trial(s) still marked running" in stdout
