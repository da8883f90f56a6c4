"""The work budget (cablekit.budget): every size argument is counted and refused before
anything is allocated, by name, with the count and the bytes; overflowing values are refused
by name; no number leaves the program unflagged.

The command-line reproductions run through ``main(argv)`` with a fixed memory limit (so
that the messages do not depend on the machine), in an empty working folder that must stay
empty, and with ``tracemalloc`` bounding what Python and NumPy allocate.
"""

from __future__ import annotations

import json
import math
import os
import tracemalloc

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cablekit as ck
from cablekit import budget
from cablekit.budget import Budget
from cablekit.cli import main
from cablekit.errors import BudgetError, InputError
from cablekit.trajectory import reference_trajectory
from cablekit.trajectory.polynomial import Trajectory
from cablekit.workspace import evaluate_workspace
from cablekit.workspace.grid import grid_shape, make_grid

LIMIT = "1GiB"
REFUSAL_PEAK = 64 * 2**20
"""A refused request allocates almost nothing: far below this (bytes, tracemalloc's peak)."""


@pytest.fixture
def limits(monkeypatch, tmp_path):
    """A fixed budget and an empty working folder; yields the folder."""
    monkeypatch.setenv(budget.ENV_MEMORY, LIMIT)
    monkeypatch.delenv(budget.ENV_ITEMS, raising=False)
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    return cwd


def run_cli(argv, capsys):
    """(exit code, stdout, stderr, tracemalloc peak) of one CLI call.

    The call is made twice and the second is measured: the first pays for importing the
    command's modules, which is not the request's memory.
    """
    main(argv)
    capsys.readouterr()
    tracemalloc.start()
    try:
        code = main(argv)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    out, err = capsys.readouterr()
    return code, out, err, peak


# --- the module ------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("8GiB", 8 * 2**30),
        ("512 MiB", 512 * 2**20),
        ("2e9", 2 * 10**9),
        ("1.5 GB", 1_500_000_000),
        (4096, 4096),
    ],
)
def test_parse_bytes(text, expected):
    assert budget.parse_bytes(text) == expected


@pytest.mark.parametrize("text", ["", "abc", "8 parsecs", "-1GiB", "inf", "nan", True, "0"])
def test_parse_bytes_refuses(text):
    with pytest.raises(InputError, match="memory"):
        budget.parse_bytes(text, "memory")


def test_formats():
    assert budget.format_count(30888) == "30,888"
    assert budget.format_count(2.8e10) == "2.8e10"
    assert budget.format_bytes(26 * 2**30) == "26 GiB"
    assert budget.format_bytes(512) == "512 bytes"


def test_check_counts_and_bytes():
    b = Budget(memory="1MiB", items=1000)
    assert budget.check(100, what="points", given="step 1", bytes_each=8, budget=b) == 100
    with pytest.raises(BudgetError, match=r"step 1 gives 200,000 points, 1.53 MiB; the limit "):
        budget.check(200_000, what="points", given="step 1", bytes_each=8, budget=b)
    with pytest.raises(BudgetError, match=r"gives 2,000 points; the limit is 2,000|1,000 points"):
        budget.check(2000, what="points", given="step 1", budget=b)
    with pytest.raises(BudgetError, match="more points than can be counted"):
        budget.check(math.inf, what="points", given="step 1", budget=b)


def test_environment_and_keyword(monkeypatch):
    monkeypatch.setenv(budget.ENV_MEMORY, "2MiB")
    monkeypatch.setenv(budget.ENV_ITEMS, "50")
    assert Budget().memory_limit()[0] == 2 * 2**20
    assert Budget().items_limit() == (50, budget.ENV_ITEMS)
    # The keyword wins over the environment.
    assert Budget(memory="4MiB").memory_limit()[0] == 4 * 2**20
    assert Budget(items=60).items_limit()[0] == 60
    monkeypatch.setenv(budget.ENV_MEMORY, "lots")
    with pytest.raises(InputError, match=budget.ENV_MEMORY):
        Budget().memory_limit()
    with pytest.raises(InputError, match="budget.items"):
        Budget(items=0)


def test_default_limit_is_half_the_machine(monkeypatch):
    monkeypatch.delenv(budget.ENV_MEMORY, raising=False)
    total, _ = budget.machine_memory()
    limit, source = Budget().memory_limit()
    if total is not None:
        assert limit == int(budget.DEFAULT_MEMORY_FRACTION * total)
        assert budget.ENV_MEMORY in source


def test_argument_names_scope():
    assert budget.label("step") == "step"
    with budget.argument_names(step="--step"):
        assert budget.label("step") == "--step"
        assert budget.label("rate") == "rate"
    assert budget.label("step") == "step"


# --- the API ---------------------------------------------------------------------------


def test_grid_is_counted_before_it_is_made():
    b, step, shape = grid_shape([-1.9, 1.9, -1.6, 1.6, 0.3, 2.6], 0.1)
    assert shape == (39, 33, 24)  # design section 8: 30,888 points
    with pytest.raises(BudgetError, match=r"step 0.0001 over bounds .* gives 2.8e13 points"):
        make_grid([-1.9, 1.9, -1.6, 1.6, 0.3, 2.6], 1e-4)
    with pytest.raises(BudgetError, match=r"1,000 points"):
        make_grid([0, 1, 0, 1, 0, 1], 0.05, budget=Budget(items=1000))


def test_workspace_counts_the_memory_of_its_fields():
    robot = ck.load_robot("cdsmg-b")
    # 30,888 points: with the four margins kept (18 bytes a point) and a chunk's scratch,
    # 664 KB; the mask and the reason codes alone (2 bytes a point), 158 KB.
    small = Budget(memory="400KiB")
    with pytest.raises(BudgetError, match=r"30,888 points, .* the limit is 400 KiB"):
        evaluate_workspace(robot, budget=small, chunk_points=1024)
    ws = evaluate_workspace(robot, budget=small, margins=False, keep=False, chunk_points=1024)
    assert ws.grid.size == 30888
    assert ws.feasible_count > 0


def test_trajectory_rate_budget_and_short_segments():
    traj = reference_trajectory()
    assert traj.sample_count(1000.0) == 70001
    with pytest.raises(BudgetError, match=r"rate 1e\+09 over 70 s gives 7e10 samples"):
        traj.sample_times(1e9)
    with pytest.raises(BudgetError, match="more samples than can be counted"):
        traj.sample_times(1e308)
    with pytest.raises(InputError, match="rate: 1e-320 Hz is below the smallest normal"):
        traj.sample_times(1e-320)
    with pytest.raises(InputError, match=r"rate: 0.1 Hz puts no sample inside segment 0"):
        traj.sample_times(0.1)
    fast = Trajectory.from_waypoints([0.0, 1e-9], [[0, 0, 1.2, 0], [0.01, 0, 1.2, 0]])
    with pytest.raises(InputError, match=r"at least 2e\+09 Hz"):
        fast.sample(1000.0)


def test_overflowing_segment_is_refused_by_its_waypoint():
    with pytest.raises(InputError, match=r"times\[1\]: the segment .* too short"):
        Trajectory.from_waypoints([0.0, 1e-300], [[0, 0, 1.2, 0], [0.4, 0, 1.2, 0]])


def test_simulation_steps_are_counted():
    from cablekit.simulation import simulate

    robot = ck.load_robot("cdsmg-b")
    with pytest.raises(BudgetError, match=r"dt 1e-300 over duration 0.2 gives 2e299 integration"):
        simulate(robot, reference_trajectory(), duration=0.2, dt=1e-300)
    with pytest.raises(BudgetError, match=r"drive|samples"):
        simulate(robot, reference_trajectory(), drive_rate=1e12)


def test_frames_are_counted():
    from cablekit.viewer.samples import check_frames

    assert check_frames(300) == 300
    with pytest.raises(BudgetError, match=r"max_frames 100000000 gives 1e8 frames"):
        check_frames(100_000_000)
    with pytest.raises(InputError, match="max_frames: expected an integer"):
        check_frames(3.5)


# --- reproductions through the CLI -----------------------------------------------------

REPRODUCTIONS = [
    (["workspace", "cdsmg-b", "--step", "1e-3"], r"--step 0\.001 over .* gives 2\.8e10 points"),
    (["workspace", "cdsmg-b", "--step", "1e-4"], r"--step 0\.0001 .* gives 2\.8e13 points"),
    (["workspace", "cdsmg-b", "--step", "1e-5"], r"--step 1e-05 .* gives 2\.8e16 points"),
    (["workspace", "cdsmg-b", "--step", "1e-6"], r"--step 1e-06 .* gives 2\.8e19 points"),
    (["workspace", "cdsmg-b", "--step", "1e308"], r"--step: 1e\+308 m is too large"),
    (["workspace", "cdsmg-b", "--step", "1e-320"], r"--step: 1e-320 m is below"),
    (
        ["workspace", "cdsmg-b", "--bounds", "-1e10", "1e10", "-1", "1", "0.3", "2.6"],
        r"--step 0\.1 over --bounds \[-1e\+10, 1e\+10, .*\] gives 1e14 points",
    ),
    (
        ["workspace", "cdsmg-b", "--bounds", "-1e154", "1e154", "-1", "1", "0.3", "2.6"],
        r"--bounds: expected coordinates within \+-1e\+12 m",
    ),
    (
        ["workspace", "cdsmg-b", "--bounds", "-1e308", "1e308", "-1", "1", "0.3", "2.6"],
        r"--bounds: expected coordinates within \+-1e\+12 m",
    ),
    (
        ["workspace", "cdsmg-b", "--bounds", "1e308", "1e308", "-1", "1", "0.3", "2.6"],
        r"--bounds: expected coordinates within \+-1e\+12 m",
    ),
    (["workspace", "cdsmg-b", "--scheduler", "tcp://"], r"--scheduler: expected 'tcp://HOST:PORT'"),
    (["trajectory", "cdsmg-b", "--reference", "--rate", "1e9"], r"--rate 1e\+09 over 70 s gives"),
    (["trajectory", "cdsmg-b", "--reference", "--rate", "1e12"], r"--rate 1e\+12 .* 7e13 samples"),
    (["trajectory", "cdsmg-b", "--reference", "--rate", "1e154"], r"--rate 1e\+154 .* samples"),
    (
        ["simulate", "cdsmg-b", "--reference", "--duration", "0.2", "--dt", "1e-300"],
        r"--dt 1e-300 over --duration 0\.2 gives 2e299 integration steps",
    ),
    (
        ["view", "cdsmg-b", "--reference", "--frames", "100000000"],
        r"--frames 100000000 gives 1e8 frames, .* TiB; the limit is 1 GiB",
    ),
    (
        ["simulate", "cdsmg-b", "--reference", "--errors", "0.1", "--samples", "10000000000"],
        r"--samples 10000000000 gives 1e10 samples",
    ),
    (
        ["design", "optimize", "cdsmg-b", "--out", "study", "--trials", "100000000000"],
        r"--trials 100000000000 gives 1e11 trials; the limit is 1e10",
    ),
    (
        ["design", "optimize", "cdsmg-b", "--out", "study", "--step", "1e-4"],
        r"--step 0\.0001 over --bounds .* gives 2\.8e13 points",
    ),
    (["fk", "cdsmg-b", "--motor-angles", "1e308", "0", "0", "0"], r"^error: --motor-angles: "),
]


@pytest.mark.parametrize(("argv", "message"), REPRODUCTIONS, ids=lambda a: " ".join(a)[:60])
def test_reproduction_is_refused_by_name(argv, message, limits, capsys):
    code, out, err, peak = run_cli(argv, capsys)
    assert code == 1, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("error: ")
    assert __import__("re").search(message, lines[0]), lines[0]
    assert "Traceback" not in err and out == ""
    assert os.listdir(limits) == []  # nothing written
    assert peak < REFUSAL_PEAK


def test_motor_log_overflow_names_the_log(limits, capsys):
    log = limits.parent / "log.csv"
    log.write_text("t,A,B,C,D\n0,0,0,0,0\n0.1,1e308,0,0,0\n")
    code, _, err, _ = run_cli(["reconstruct", "cdsmg-b", str(log)], capsys)
    assert code == 1
    assert err.startswith(f"error: {log}: motor angles: [1e+308, 0.0, 0.0, 0.0] rad at sample 1")
    assert "initial_guess" not in err


@pytest.mark.parametrize(
    ("rows", "message"),
    [
        ("0,0,0,1.2,0\n1e-300,0.4,0,1.2,0\n", r"line 3, column 't': the segment .* too short"),
        ("0,0,0,1.2,0\n1e-9,0.01,0,1.2,0\n", r"--rate: 1000 Hz puts no sample inside segment 0"),
    ],
)
def test_short_waypoint_steps_are_refused(rows, message, limits, capsys):
    f = limits.parent / "w.csv"
    f.write_text("t,x,y,z,alpha\n" + rows)
    code, out, err, _ = run_cli(["trajectory", "cdsmg-b", "--waypoints", str(f), "--json"], capsys)
    assert code == 1 and out == ""
    assert __import__("re").search(message, err), err


@pytest.mark.parametrize("robot", ["cdsmg-a", "cdsmg-b"])
@pytest.mark.parametrize("gamma", ["1e308", "1e200"])
def test_huge_pulley_load_is_flagged(robot, gamma, limits, capsys):
    """A load no tension can balance: a non-ok status on the record, never ok with NaN."""
    argv = ["statics", robot, "--position", "0", "0", "1.2", "--gamma", gamma]
    code, out, err, _ = run_cli(argv + ["--json"], capsys)
    assert code == 0, err
    rec = json.loads(out)
    assert rec["status"] != "ok" and rec["feasible"] is False
    assert all(v is not None for v in rec["tensions"])
    code, out, _, _ = run_cli(argv + ["--csv"], capsys)
    header, row = out.strip().splitlines()
    cells = dict(zip(header.split(","), row.split(","), strict=False))
    assert cells["status"] in ("non-finite", "infeasible", "out-of-bounds")
    assert "inf" not in row.lower() and "nan" not in row.lower()


# --- hypothesis: every size argument, any number --------------------------------------

NUMBERS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([1e-320, 5e-324, 1e-300, 1e-9, 1e154, 1e308, -1.0, 0.0]),
    st.floats(min_value=1e-3, max_value=1e3),
)

SMALL = {budget.ENV_MEMORY: "16MiB", budget.ENV_ITEMS: "20000"}


def _settings(n):
    return settings(
        max_examples=n,
        deadline=None,
        suppress_health_check=[HealthCheck.function_scoped_fixture],
    )


def _outcome(argv, tmp_path, capsys, names, out_dir=None, env=SMALL):
    """Run one call; check it is a result or one error line naming an argument, and that
    nothing was written outside ``out_dir``."""
    cwd = tmp_path / "cwd"
    cwd.mkdir(exist_ok=True)
    before = set(os.listdir(tmp_path))
    old = os.getcwd()
    os.chdir(cwd)
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)
    try:
        code = main(argv)
    finally:
        os.chdir(old)
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    assert code in (0, 1, 2), (argv, code, err)
    if code == 1:
        line = err.strip().splitlines()[-1]
        assert line.startswith("error: ") and any(n in line for n in names), (argv, err)
    if code == 2:
        assert err.strip(), argv  # a usage error from the parser, with its message
    assert os.listdir(cwd) == [], argv
    assert set(os.listdir(tmp_path)) <= before | {"cwd", out_dir}
    return code


@_settings(25)
@given(step=NUMBERS)
def test_workspace_step_any_number(step, tmp_path, capsys):
    _outcome(["workspace", "cdsmg-b", "--step", repr(step), "-q", "--json"], tmp_path, capsys,
             ("--step",))  # fmt: skip


@_settings(20)
@given(lo=NUMBERS, hi=NUMBERS)
def test_workspace_bounds_any_number(lo, hi, tmp_path, capsys):
    argv = ["workspace", "cdsmg-b", "--step", "0.2", "--bounds", repr(lo), repr(hi)]
    argv += ["-1", "1", "0.3", "2.6", "-q", "--json"]
    _outcome(argv, tmp_path, capsys, ("--bounds", "--step"))


@_settings(15)
@given(rate=NUMBERS)
def test_trajectory_rate_any_number(rate, tmp_path, capsys):
    _outcome(["trajectory", "cdsmg-b", "--reference", "--rate", repr(rate), "--json"],
             tmp_path, capsys, ("--rate",))  # fmt: skip


@_settings(8)
@given(dt=NUMBERS)
def test_simulate_dt_any_number(dt, tmp_path, capsys):
    argv = ["simulate", "cdsmg-b", "--reference", "--duration", "0.02", "--dt", repr(dt)]
    # The drive samples the whole 70-s trajectory at 1 kHz: 70,001 samples.
    env = {budget.ENV_MEMORY: "256MiB", budget.ENV_ITEMS: "100000"}
    _outcome(argv + ["--json"], tmp_path, capsys, ("--dt", "--duration"), env=env)


@_settings(8)
@given(frames=st.one_of(st.integers(), st.sampled_from([10**8, 10**30, 2, 1, 0])))
def test_view_frames_any_integer(frames, tmp_path, capsys):
    out = tmp_path / "v.html"
    out.unlink(missing_ok=True)
    argv = ["view", "cdsmg-b", "--reference", "--frames", str(frames), "--out", str(out)]
    code = _outcome(argv, tmp_path, capsys, ("--frames",), out_dir="v.html")
    assert out.exists() == (code == 0)


@_settings(15)
@given(scheduler=st.one_of(st.text(max_size=12), st.from_regex(r"tcp://[a-z]{0,3}:?[0-9]{0,6}")))
def test_scheduler_any_text(scheduler, tmp_path, capsys):
    """Malformed schedulers are refused before any work (no server is contacted: the
    addresses that parse are refused by the budget of the huge step first)."""
    argv = ["workspace", "cdsmg-b", "--step", "1e-4", "--scheduler", scheduler, "-q"]
    code = _outcome(argv, tmp_path, capsys, ("--scheduler", "--step"))
    assert code in (1, 2)


def test_numbers_in_outputs_are_finite_or_flagged(limits, capsys):
    """A result printed with exit 0 has no null unless its record says why."""
    code, out, _, _ = run_cli(
        ["trajectory", "cdsmg-b", "--reference", "--rate", "20", "--json"], capsys
    )
    assert code == 0
    summary = json.loads(out)
    assert summary["feasible"] is True
    assert all(v is not None for k, v in summary.items() if k.startswith("max_"))
    assert np.isfinite([summary["min_tension"], summary["max_tension"]]).all()
