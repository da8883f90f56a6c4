"""Arguments past what a machine can do are refused at once, in one line, before any work:
an integer count beyond the float range, a worker count beyond the memory, a wrench beyond
the robot file's bounds (it would overflow the wrench set), a result folder that is not
cablekit's."""

from __future__ import annotations

import time

import pytest

from cablekit.cli import main
from cablekit.errors import InputError


def _one_error_line(capsys, argv, *words):
    t0 = time.perf_counter()
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: "), err
    for w in words:
        assert w in err[0], err
    assert "Warning" not in err[0]
    assert time.perf_counter() - t0 < 30
    return err[0]


def test_points_beyond_the_float_range(capsys):
    huge = "1" + "0" * 400
    _one_error_line(
        capsys, ["workspace", "cdsmg-b", "--points", huge, "2", "2"], "--points", "overflow"
    )


@pytest.mark.parametrize(
    "argv",
    [
        ["workspace", "cdsmg-b", "-q", "--step", "0.5", "--scheduler", "local:99999999999"],
        [
            "design",
            "optimize",
            "cdsmg-b",
            "--out",
            "{tmp}/study",
            "--trials",
            "1",
            "--workers",
            "100000",
        ],
    ],  # fmt: skip
    ids=["scheduler", "design-workers"],
)
def test_worker_processes_beyond_the_memory(capsys, tmp_path, argv):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    _one_error_line(capsys, argv, "worker processes", "limit")
    assert not (tmp_path / "study").exists()


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--samples", "200", "--workers", "100000"], ["--workers 200", "worker processes"]),
        (["--samples", "2", "--seed", "-1"], ["--seed", ">= 0"]),
    ],
)
def test_monte_carlo_arguments_refused_before_sampling(capsys, extra, words):
    argv = ["simulate", "cdsmg-b", "--reference", "--errors", "1", *extra]
    _one_error_line(capsys, argv, *words)


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--step", "1e-6"], ["--step 1e-06", "candidate points", "limit"]),
        (["--step", "1e-320"], ["--step", "smallest normal"]),
        (["--segment-time", "1e308"], ["--segment-time", "at most"]),
    ],
)
def test_calibration_plan_arguments_refused_before_the_grid(capsys, tmp_path, extra, words):
    out = tmp_path / "plan.csv"
    argv = ["calibrate", "plan", "cdsmg-b", "--poses", "4", "--out", str(out), *extra]
    _one_error_line(capsys, argv, *words)
    assert not out.exists()


def test_calibration_prior_beyond_the_bounds(capsys, tmp_path):
    log = tmp_path / "log.csv"
    log.write_text(
        "t,motor_A,motor_B,motor_C,motor_D,x,y,z\n"
        + "".join(f"{0.1 * i},0,0,0,0,0,0,1\n" for i in range(20))
    )
    argv = ["calibrate", "cdsmg-b", str(log), "--out", str(tmp_path / "cal.yaml")]
    _one_error_line(capsys, [*argv, "--prior", "exit[0].x=1e308"], "priors", "1e+12")


@pytest.mark.parametrize(
    "box", [["1e308", "0", "0", "0", "0", "0"], ["0", "0", "0", "0", "0", "2e12"]]
)
def test_wrench_box_beyond_the_bounds(capsys, box):
    _one_error_line(
        capsys, ["workspace", "cdsmg-b", "-q", "--step", "0.5", "--wrench-box", *box],
        "--wrench-box", "at most 1e+12",
    )  # fmt: skip


def test_wrench_vertices_beyond_the_bounds():
    import cablekit as ck
    from cablekit.workspace.conditions import build_problem

    with pytest.raises(InputError, match="wrench_vertices: expected wrenches of at most"):
        build_problem(ck.load_robot("cdsmg-b"), wrench_vertices=[[1e300, 0, 0, 0, 0, 0]])


@pytest.mark.parametrize(
    ("option", "values"),
    [
        ("--quaternion", ["1e308", "0", "0", "0"]),
        ("--rotation", ["1e308", "0", "0", "0", "1", "0", "0", "0", "1"]),
        ("--rotation", ["1e308", "1e308", "0", "0", "1", "0", "0", "0", "1"]),
    ],
)
def test_orientations_that_overflow_are_refused_without_a_warning(capsys, option, values):
    import warnings

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        line = _one_error_line(
            capsys, ["ik", "cdsmg-c", "--position", "0", "0", "1", option, *values], option
        )
    assert "inf" in line
    assert [str(w.message) for w in caught] == []
