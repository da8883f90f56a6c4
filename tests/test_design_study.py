"""Design studies: the optimiser improves a poor design; persistence, resume, workers.

Every study here is small (cdsmg-b, 0.2 m WFW grid, a few dozen trials) and lives in
``tmp_path``; seeds are fixed and nothing is timed.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import cablekit as ck
from cablekit.design import default_space, evaluate_design, make_problem, pareto_front
from cablekit.design.optimize import _base_yaml, design_robot_yaml, optimize_design
from cablekit.design.study import counted
from cablekit.errors import InputError
from cablekit.model.compile import parallelogram_residual
from cablekit.statics import solve_tensions
from cablekit.workspace import evaluate_workspace

optuna = pytest.importorskip("optuna")

STEP = 0.2  # WFW grid of these studies (m)


def load_study(res):
    return optuna.load_study(study_name=res.study, storage=res.storage)


def snapshot(study):
    """(number, state, params, values) of every trial."""
    return [
        (t.number, t.state.name, dict(t.params), None if t.values is None else list(t.values))
        for t in study.get_trials(deepcopy=False)
    ]


def assert_valid_design_file(path, space, tol=1e-8):
    """A robot file that reloads, keeps the parallelograms and lies in the design space."""
    r = ck.load_robot(path)
    for pg in r.parallelograms:
        assert parallelogram_residual(r.exit_points, r.anchors, pg.side_a, pg.side_b) < tol
    for regions, X in ((space.exit_regions, r.exit_points), (space.anchor_regions, r.anchors)):
        assert np.all(X >= regions[..., 0] - 1e-9) and np.all(X <= regions[..., 1] + 1e-9)
    A, B = space.decode(space.encode(r.exit_points, r.anchors))
    np.testing.assert_allclose(A, r.exit_points, atol=1e-8)
    np.testing.assert_allclose(B, r.anchors, atol=1e-8)
    return r


# ---------------------------------------------------------------------------- improvement
@pytest.fixture(scope="module")
def poor_base(tmp_path_factory):
    """cdsmg-b with its three parallelograms pushed half way to the middle of the ceiling.

    Each side group moves by one translation, so the parallelogram conditions hold.
    """
    b = ck.load_robot("cdsmg-b")
    A = b.exit_points.copy()
    A[[0, 1, 2]] += [0.0, 0.875, 0.0]
    for grp in ([3, 4], [5, 6]):
        c = A[grp].mean(axis=0)
        A[grp] += np.array([c[0] * 0.5, c[1] * 0.5, 3.0]) - c
    text = design_robot_yaml(
        _base_yaml(b)[0], A, b.anchors, name="cdsmg-b-poor", note="pairs near the middle."
    )
    path = tmp_path_factory.mktemp("poor") / "cdsmg-b-poor.yaml"
    path.write_text(text)
    return path


def test_the_optimiser_improves_a_poor_design(poor_base, tmp_path):
    poor = ck.load_robot(poor_base)
    base_volume = evaluate_workspace(poor, step=STEP).volume_m3
    good_volume = evaluate_workspace(ck.load_robot("cdsmg-b"), step=STEP).volume_m3
    assert solve_tensions(poor, poor.home_position).feasible  # feasible, but poor
    assert base_volume < 0.25 * good_volume

    out = tmp_path / "study"
    res = optimize_design(poor_base, out=out, objectives="volume", trials=50, step=STEP, seed=0)
    assert res.counts["counted"] == 50 and res.counts["complete"] == 50
    assert res.base_values["volume"] == pytest.approx(base_volume, rel=1e-12)
    assert res.best_value > 2.0 * base_volume
    assert res.best_value > base_volume + 1.0  # m^3
    best_row = next(t for t in res.trials if t["number"] == res.best_trial)
    assert best_row["feasible"] and all(c <= 0 for c in best_row["constraints"])
    # The best design is the best of the feasible complete trials.
    feas = [t["values"]["volume"] for t in res.trials if t["state"] == "complete" and t["feasible"]]
    assert res.best_value == max(feas)

    space = default_space(poor)
    assert res.best_robot == out / "best.yaml"
    best = assert_valid_design_file(res.best_robot, space)
    np.testing.assert_allclose(best.exit_points, best_row["exit_points"], atol=1e-9)
    assert solve_tensions(best, best.home_position).feasible
    # Scored again from its file: feasible, and the stored volume (one 0.2 m cell of slack
    # for the file's 1e-9 m rounding of the coordinates).
    problem = make_problem(space, "volume", step=STEP)
    ev = evaluate_design(problem, robot=best)
    assert ev.feasible
    assert ev.values["volume"] == pytest.approx(res.best_value, abs=STEP**3 + 1e-9)

    summary = json.loads((out / "summary.json").read_text())
    assert summary["best_value"] == res.best_value
    assert summary["best_robot"] == str(out / "best.yaml")
    assert summary["trials"] == 50


def test_two_objectives_give_a_feasible_pareto_front(tmp_path):
    out = tmp_path / "pareto"
    res = optimize_design(
        "cdsmg-b",
        out=out,
        objectives=["volume", "lock"],
        sampler="nsga2",
        trials=32,
        step=STEP,
        seed=3,
    )
    space = default_space(ck.load_robot("cdsmg-b"))
    study = load_study(res)
    trials = {t.number: t for t in study.get_trials(deepcopy=False)}
    assert len(res.pareto) >= 1
    # The front is the brute-force non-dominated set of the feasible complete trials (a
    # repeated design, or an equal score, may be listed once).
    feas = [t for t in res.trials if t["state"] == "complete" and t["feasible"]]
    V = np.array([[t["values"]["volume"], t["values"]["lock"]] for t in feas])
    front = {feas[i]["number"] for i in range(len(feas)) if not dominated(V, i)}
    assert {p["trial"] for p in res.pareto} <= front
    scores = {(p["values"]["volume"], p["values"]["lock"]) for p in res.pareto}
    assert scores == {tuple(V[i]) for i in range(len(feas)) if feas[i]["number"] in front}
    members = [p["trial"] for p in res.pareto] + [res.best_trial]
    assert res.best_trial in front
    for number in members:
        t = trials[number]
        assert t.state.name == "COMPLETE"
        result = t.user_attrs["result"]
        assert result["feasible"] is True
        assert all(c <= 0 for c in result["constraint_values"])
        assert all(c <= 0 for c in t.constraints.values())
    for p in res.pareto:
        r = assert_valid_design_file(p["robot"], space)
        np.testing.assert_allclose(
            r.exit_points, trials[p["trial"]].user_attrs["result"]["exit_points"], atol=1e-9
        )
        assert Path(p["robot"]).parent == out / "pareto"
    assert_valid_design_file(res.best_robot, space)
    assert res.best_value == [res.best_values["volume"], res.best_values["lock"]]
    # OUT/pareto/ holds the current front only: a design that left it (a resumed study)
    # is removed; other files stay.
    from cablekit.design.optimize import collect

    stale = out / "pareto" / "trial-99999.yaml"
    stale.write_text(Path(res.pareto[0]["robot"]).read_text())
    (out / "pareto" / "notes.txt").write_text("mine")
    again = collect(out)
    assert not stale.exists() and (out / "pareto" / "notes.txt").exists()
    assert {p.name for p in (out / "pareto").glob("*.yaml")} == {
        Path(p["robot"]).name for p in again.pareto
    }


def dominated(V, i):
    return any(np.all(V[j] >= V[i]) and np.any(V[j] > V[i]) for j in range(len(V)) if j != i)


# ---------------------------------------------------------------------------- persistence
def test_a_study_resumes_where_it_stopped(tmp_path):
    out = tmp_path / "resume"
    first = optimize_design("cdsmg-b", out=out, trials=6, step=STEP, seed=1)
    before = snapshot(load_study(first))
    assert len(before) == 6 and all(s == "COMPLETE" for _, s, _, _ in before)
    again = optimize_design("cdsmg-b", out=out, trials=14, step=STEP, seed=1)
    after = snapshot(load_study(again))
    assert [n for n, *_ in after] == list(range(14))
    assert sum(counted(t) for t in load_study(again).get_trials()) == 14
    assert after[:6] == before  # the stored trials are untouched
    assert again.counts["complete"] == 14
    # Asking for fewer trials than stored runs none.
    third = optimize_design("cdsmg-b", out=out, trials=10, step=STEP, seed=1)
    assert snapshot(load_study(third)) == after


def test_an_interrupted_study_resumes(tmp_path, monkeypatch):
    import cablekit.design.study as study_module

    real = study_module.evaluate_design
    calls = []

    def interrupted(problem, u=None, **kw):
        calls.append(1)
        if len(calls) == 5:
            raise KeyboardInterrupt
        return real(problem, u, **kw)

    monkeypatch.setattr(study_module, "evaluate_design", interrupted)
    out = tmp_path / "interrupt"
    with pytest.raises(KeyboardInterrupt):
        optimize_design("cdsmg-b", out=out, trials=10, step=STEP, seed=2)
    monkeypatch.setattr(study_module, "evaluate_design", real)
    st_ = optuna.load_study(study_name="cdsmg-b-volume", storage=f"sqlite:///{out / 'study.db'}")
    before = snapshot(st_)
    assert [s for _, s, _, _ in before] == ["COMPLETE"] * 4 + ["FAIL"]
    res = optimize_design("cdsmg-b", out=out, trials=10, step=STEP, seed=2)
    study = load_study(res)
    trials = study.get_trials()
    assert snapshot(study)[:5] == before
    assert trials[4].state.name == "FAIL" and "failure" not in trials[4].user_attrs
    assert not counted(trials[4])
    assert sum(counted(t) for t in trials) == 10
    assert len(trials) == 11
    assert all(t.state.name == "COMPLETE" for t in trials if t.number != 4)
    assert res.counts["interrupted"] == 1 and res.counts["complete"] == 10


def test_an_interrupt_inside_the_storage_write_leaves_no_running_trial(tmp_path, monkeypatch):
    # Ctrl-C while Optuna writes a trial's result: Optuna's own clean-up then fails with
    # another error and the trial would stay RUNNING (counted) until its heartbeat is stale.
    from optuna.storages import RDBStorage
    from optuna.trial import TrialState

    real = RDBStorage.set_trial_state_values
    calls = []

    def interrupted(self, trial_id, state, values=None):
        if state == TrialState.COMPLETE:
            calls.append(1)
            if len(calls) == 4:
                raise KeyboardInterrupt
        return real(self, trial_id, state, values)

    monkeypatch.setattr(RDBStorage, "set_trial_state_values", interrupted)
    out = tmp_path / "interrupt"
    with pytest.raises(KeyboardInterrupt):
        optimize_design("cdsmg-b", out=out, trials=10, step=STEP, seed=2)
    monkeypatch.setattr(RDBStorage, "set_trial_state_values", real)
    st_ = optuna.load_study(study_name="cdsmg-b-volume", storage=f"sqlite:///{out / 'study.db'}")
    assert [s for _, s, _, _ in snapshot(st_)] == ["COMPLETE"] * 3 + ["FAIL"]
    assert not counted(st_.get_trials()[3])
    res = optimize_design("cdsmg-b", out=out, trials=6, step=STEP, seed=2)
    assert res.counts["complete"] == 6 and res.counts["running"] == 0


def test_an_interrupt_of_the_parent_alone_stops_the_workers():
    # A SIGINT sent to the parent only (kill -INT, an IDE's stop button) must not leave the
    # workers running the whole study.
    import multiprocessing as mp

    from cablekit.design.study import _interrupt_workers

    ctx = mp.get_context("spawn")
    procs = [ctx.Process(target=time.sleep, args=(120,)) for _ in range(2)]
    for p in procs:
        p.start()
    t0 = time.monotonic()
    _interrupt_workers(procs, wait=0.5)
    assert not any(p.is_alive() for p in procs)
    assert time.monotonic() - t0 < 30


KILLED_WORKER = textwrap.dedent(
    """
    import sys, time
    from pathlib import Path
    import cablekit.design.study as S
    from cablekit.design import optimize_design

    real = S.evaluate_design
    calls = []

    def slow(problem, u=None, **kw):
        calls.append(1)
        if len(calls) == 4:
            Path(sys.argv[2]).write_text("in trial")
            time.sleep(300)  # killed here
        return real(problem, u, **kw)

    S.evaluate_design = slow
    optimize_design("cdsmg-b", out=sys.argv[1], trials=8, step=0.2, seed=4,
                    heartbeat_interval=1, grace_period=2)
    """
)


def test_a_killed_worker_loses_no_finished_trial(tmp_path):
    out = tmp_path / "killed"
    script = tmp_path / "worker.py"
    script.write_text(KILLED_WORKER)
    marker = tmp_path / "marker"
    proc = subprocess.Popen(
        [sys.executable, str(script), str(out), str(marker)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 120
        while not marker.exists():
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "the worker never reached its 4th trial"
            time.sleep(0.1)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    storage = f"sqlite:///{out / 'study.db'}"
    before = snapshot(optuna.load_study(study_name="cdsmg-b-volume", storage=storage))
    assert [s for _, s, _, _ in before] == ["COMPLETE"] * 3 + ["RUNNING"]
    stale = before[3]
    time.sleep(3.5)  # past the grace period of 2 s
    res = optimize_design(
        "cdsmg-b",
        out=out,
        trials=8,
        step=STEP,
        seed=4,
        heartbeat_interval=1,
        grace_period=2,
    )
    study = load_study(res)
    trials = study.get_trials()
    assert snapshot(study)[:3] == before[:3]  # no finished trial lost
    assert trials[3].state.name == "FAIL" and "failure" not in trials[3].user_attrs
    retried = [t for t in trials if t.system_attrs.get("failed_trial") == 3]
    assert len(retried) == 1
    assert retried[0].params == stale[2]  # tried again with the same parameters
    assert retried[0].state.name == "COMPLETE"
    assert sum(counted(t) for t in trials) == 8
    assert all(t.state.name == "COMPLETE" for t in trials if t.number != 3)


def test_two_workers_share_one_sqlite_study(tmp_path):
    n = 40
    res = optimize_design("cdsmg-b", out=tmp_path / "two", trials=n, workers=2, step=STEP)
    trials = load_study(res).get_trials()
    numbers = [t.number for t in trials]
    assert len(numbers) == len(set(numbers)) and sorted(numbers) == list(range(len(trials)))
    # Each design evaluated once; a repeated proposal is marked and reuses the stored result.
    evaluated = [
        tuple(sorted(t.params.items())) for t in trials if "duplicate_of" not in t.user_attrs
    ]
    assert len(evaluated) == len(set(evaluated))
    for t in trials:
        if "duplicate_of" in t.user_attrs:
            assert trials[t.user_attrs["duplicate_of"]].params == t.params
    for t in trials:
        assert t.state.name in ("COMPLETE", "FAIL")
        if t.state.name == "FAIL":
            assert t.user_attrs.get("failure")
    assert n <= sum(counted(t) for t in trials) <= n + 1
    tags = {t.user_attrs["worker"] for t in trials}
    assert len(tags) == 2
    assert {tag.rsplit(":", 1)[1] for tag in tags} == {"0", "1"}
    assert sum(t.user_attrs.get("base", False) for t in trials) == 1


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="reads /proc for the workers")
def test_a_killed_worker_does_not_stop_the_other(tmp_path):
    # One of two workers killed (out of memory, kill -9): the other finishes the study, the
    # run ends normally with a warning, and the dead worker's trial is left to its heartbeat.
    out = tmp_path / "kill-one"
    code = (
        "from cablekit.design import optimize_design; "
        f"optimize_design('cdsmg-b', out={str(out)!r}, trials=80, workers=2, step={STEP})"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True
    )
    storage = f"sqlite:///{out / 'study.db'}"
    victim = None
    t0 = time.monotonic()
    while victim is None and proc.poll() is None and time.monotonic() - t0 < 60:
        time.sleep(0.2)
        try:
            trials = optuna.load_study(study_name="cdsmg-b-volume", storage=storage).trials
        except Exception:  # noqa: BLE001 - not created yet
            continue
        if not any(t.state.name == "COMPLETE" for t in trials):
            continue  # the workers are not up yet (kill early: 80 trials take a few seconds)
        kids = Path(f"/proc/{proc.pid}/task/{proc.pid}/children").read_text().split()
        for pid in kids:
            if b"spawn_main" in Path(f"/proc/{pid}/cmdline").read_bytes():
                victim = int(pid)
                break
    assert victim is not None
    os.kill(victim, signal.SIGKILL)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert "stopped abruptly (exit code -9)" in err
    trials = optuna.load_study(study_name="cdsmg-b-volume", storage=storage).trials
    states = [t.state.name for t in trials]
    assert set(states) <= {"COMPLETE", "RUNNING"} and states.count("RUNNING") <= 1
    assert sum(counted(t) for t in trials) >= 80


def test_a_failed_evaluation_is_recorded_and_the_study_goes_on(tmp_path, monkeypatch):
    import cablekit.design.study as study_module

    real = study_module.evaluate_design
    x0 = default_space(ck.load_robot("cdsmg-b")).encode()

    def fragile(problem, u=None, **kw):
        if u is not None and u[2] > x0[2]:
            raise InputError(f"test: refusing 12-3.exit.x = {u[2]:.6f}")
        return real(problem, u, **kw)

    monkeypatch.setattr(study_module, "evaluate_design", fragile)
    res = optimize_design("cdsmg-b", out=tmp_path / "fail", trials=16, step=STEP, seed=5)
    trials = load_study(res).get_trials()
    failed = [t for t in trials if t.state.name == "FAIL"]
    done = [t for t in trials if t.state.name == "COMPLETE"]
    assert failed and done
    for t in failed:
        assert t.params["12-3.exit.x"] > x0[2]
        assert t.user_attrs["failure"] == (
            f"InputError: test: refusing 12-3.exit.x = {t.params['12-3.exit.x']:.6f}"
        )
        assert counted(t)
    assert all(t.params["12-3.exit.x"] <= x0[2] for t in done)
    assert max(t.number for t in done) > min(t.number for t in failed)  # it went on
    assert sum(counted(t) for t in trials) == len(trials) == 16
    assert res.counts["failed"] == len(failed)
    row = next(r for r in res.trials if r["state"] == "fail")
    assert row["failure"].startswith("InputError: test: refusing")


# ---------------------------------------------------------------------------- bad input
BAD_RUNS = [
    ({"objectives": "vol"}, r"objective: unknown 'vol'"),
    ({"sampler": "annealing"}, r"sampler: expected one of"),
    ({"sampler": "cmaes", "objectives": ["volume", "lock"]}, r"sampler: cmaes optimises one"),
    ({"trials": 0}, r"trials: expected an integer >= 1, got 0"),
    ({"trials": -3}, r"trials: expected an integer >= 1"),
    ({"trials": 2.5}, r"trials: expected an integer >= 1"),
    ({"trials": True}, r"trials: expected an integer >= 1"),
    ({"workers": 0}, r"workers: expected an integer >= 1"),
    ({"seed": -5}, r"seed: expected an integer from 0 to 4294967295, got -5"),
    ({"seed": 2**32 - 1, "workers": 2}, r"seed: expected an integer from 0 to 4294959376"),
    ({"seed": 1.5}, r"seed: expected an integer"),
    ({"scheduler": "bogus"}, r"scheduler: expected"),
    ({"objectives": "margin"}, r"objective margin: needs a task box"),
    ({"task_box": [0, 1, 0, 1, 2, 1]}, r"task_box: empty box"),
    ({"step": 0.0}, r"step: expected a grid step > 0"),
    ({"space": {"fixed": ["zz"]}}, r"fixed\[0\]: unknown part"),
    ({"space": {"exits": "fixed", "anchors": "fixed"}}, r"space: nothing to vary"),
    ({"storage": "sqlite:////nonexistent/dir/x.db"}, r"storage: folder '/nonexistent/dir'"),
    ({"storage": "notaurl"}, r"storage: expected a database URL"),
    ({"storage": "sqlite://"}, r"storage: sqlite:// is an in-memory SQLite database"),
    ({"storage": "sqlite:///:memory:"}, r"storage: .* in-memory SQLite database"),
    ({"task_box": [5, 6, 0, 1, 0, 1]}, r"task_box: .* leaves the WFW grid box"),
    ({"storage": "postgresql://u:secret@127.0.0.1:1/db"}, r"storage: cannot open"),
]


@pytest.mark.parametrize(("kwargs", "match"), BAD_RUNS)
def test_bad_input_fails_before_any_trial(tmp_path, kwargs, match):
    out = tmp_path / "bad"
    kwargs = {"trials": 3, "step": STEP, **kwargs}
    with pytest.raises(InputError, match=match) as info:
        optimize_design("cdsmg-b", out=out, **kwargs)
    assert "secret" not in str(info.value)
    # Nothing stored: no study file, no manifest.
    assert not (out / "study.db").exists()
    assert not (out / "design.json").exists()


def test_a_space_file_path(tmp_path):
    bad = tmp_path / "space.yaml"
    bad.write_text("exits: default\nexits: fixed\n")
    with pytest.raises(InputError, match="duplicate key 'exits'"):
        optimize_design("cdsmg-b", out=tmp_path / "o", space=bad, trials=2, step=STEP)
    assert not (tmp_path / "o" / "study.db").exists()


def test_a_study_name_reused_with_other_settings(tmp_path):
    out = tmp_path / "reuse"
    res = optimize_design("cdsmg-b", out=out, trials=2, step=STEP, study="s")
    before = snapshot(load_study(res))
    with pytest.raises(
        InputError,
        match=r"study: 's' .* was made with other settings \(step 0.2 there, 0.25 here\)",
    ):
        optimize_design("cdsmg-b", out=out, trials=4, step=0.25, study="s")
    with pytest.raises(InputError, match=r"other settings \(design space\)"):
        optimize_design(
            "cdsmg-b", out=out, trials=4, step=STEP, study="s", space={"fixed": ["12-3"]}
        )
    assert snapshot(load_study(res)) == before  # no trial added
    # A foreign Optuna study of that name is refused too.
    optuna.create_study(study_name="foreign", storage=res.storage)
    with pytest.raises(InputError, match=r"study: 'foreign' .* is not a cablekit design study"):
        optimize_design("cdsmg-b", out=out, trials=2, step=STEP, study="foreign")
    assert optuna.load_study(study_name="foreign", storage=res.storage).trials == []


def test_storage_password_is_not_shown(tmp_path):
    from cablekit.design import open_storage

    with pytest.raises(InputError) as info:
        open_storage("postgresql://u:secret@127.0.0.1:1/db")
    assert "secret" not in str(info.value) and "u:***@127.0.0.1" in str(info.value)


# ---------------------------------------------------------------------------- pareto
@settings(max_examples=200, deadline=None)
@given(
    values=st.integers(1, 4).flatmap(
        lambda k: arrays(
            np.float64,
            st.tuples(st.integers(0, 25), st.just(k)),
            elements=st.integers(-3, 3).map(float),
        )
    )
)
def test_pareto_front_against_brute_force(values):
    got = pareto_front(values)
    want = [i for i in range(len(values)) if not dominated(values, i)]
    assert got.tolist() == want
    if len(values):
        assert len(got) >= 1  # a finite set always has a non-dominated member


@pytest.mark.parametrize(
    ("objectives", "sampler"), [(["volume", "lock"], "nsga2"), ("volume", "tpe")]
)
def test_a_small_study_with_a_start_population_runs_its_trials(tmp_path, objectives, sampler):
    res = optimize_design(
        "cdsmg-b",
        out=tmp_path / "small",
        objectives=objectives,
        sampler=sampler,
        trials=6,
        step=STEP,
        seed=0,
    )
    assert res.counts["complete"] == 6
    assert res.best_value is not None


def test_storage_password_in_the_query_is_not_shown():
    from cablekit.design import open_storage

    with pytest.raises(InputError) as info:
        open_storage("postgresql://u@127.0.0.1:1/db?password=secret")
    assert "secret" not in str(info.value)


def test_load_result_reads_a_study_folder(tmp_path):
    from cablekit.design import load_result

    out = tmp_path / "r"
    res = optimize_design("cdsmg-b", out=out, trials=3, step=STEP)
    stamp = (out / "summary.json").stat().st_mtime_ns
    again = load_result(out)
    assert again.counts == res.counts and again.best_value == res.best_value
    assert again.best_robot == out / "best.yaml"
    assert [t["number"] for t in again.trials] == [0, 1, 2]
    assert again.trials[0]["base"] is True
    assert (out / "summary.json").stat().st_mtime_ns == stamp  # nothing written
    manifest = json.loads((out / "design.json").read_text())
    assert manifest["base_source"] == "builtin:cdsmg-b" and manifest["study"] == res.study
    with pytest.raises(InputError, match="not a design-study folder"):
        load_result(tmp_path / "elsewhere")


def test_out_must_be_a_folder(tmp_path):
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(InputError, match="out: .* is not a folder"):
        optimize_design("cdsmg-b", out=f, trials=2, step=STEP)
    with pytest.raises(InputError, match="out: cannot create the folder .*/file/sub"):
        optimize_design("cdsmg-b", out=f / "sub", trials=2, step=STEP)


def test_a_relative_sqlite_file_is_stored_absolute(tmp_path, monkeypatch):
    # The URL is kept in OUT/design.json: read from elsewhere, a relative file would be a new,
    # empty database.
    from cablekit.design import load_result

    (tmp_path / "run").mkdir()
    monkeypatch.chdir(tmp_path / "run")
    res = optimize_design("cdsmg-b", out="out", trials=2, step=STEP, storage="sqlite:///rel.db")
    assert res.storage == f"sqlite:///{tmp_path / 'run' / 'rel.db'}"
    man = json.loads((tmp_path / "run" / "out" / "design.json").read_text())
    assert man["storage"] == res.storage
    monkeypatch.chdir(tmp_path)
    assert load_result(tmp_path / "run" / "out").counts["complete"] == 2
    assert not (tmp_path / "rel.db").exists()


def test_the_counting_rule():
    from optuna.distributions import FloatDistribution
    from optuna.trial import TrialState, create_trial

    d = {"x": FloatDistribution(0.0, 1.0)}

    def trial(state, **attrs):
        values = [1.0] if state == TrialState.COMPLETE else None
        return create_trial(
            state=state, params={"x": 0.5}, distributions=d, values=values, user_attrs=attrs
        )

    assert counted(trial(TrialState.COMPLETE))
    assert counted(trial(TrialState.FAIL, failure="InputError: x"))
    assert not counted(trial(TrialState.FAIL))  # interrupted or stale: tried again
    assert not counted(trial(TrialState.WAITING))  # queued: counted once it runs


def test_a_json_base_names_its_designs_after_the_base(tmp_path):
    from cablekit.model.io import builtin_text, yaml_load

    base = tmp_path / "cdsmg-b.json"
    base.write_text(json.dumps(yaml_load(builtin_text("cdsmg-b")), indent=1))
    res = optimize_design(base, out=tmp_path / "json", trials=2, step=STEP)
    assert ck.load_robot(res.best_robot).name == f"cdsmg-b-opt-{res.best_trial}"


def test_sqlite_transactions_take_the_write_lock_first(tmp_path):
    """Optuna checks that a queued trial is WAITING, then marks it RUNNING. On SQLite that
    read must hold the write lock, or two workers both take the same queued trial (seen as
    "Trial#14 has already finished" in one of four two-worker TPE runs before)."""
    import sqlite3

    from sqlalchemy import text

    from cablekit.design import open_storage

    db = tmp_path / "lock.db"
    storage = open_storage(f"sqlite:///{db}")
    other = sqlite3.connect(db, timeout=0, isolation_level=None)
    with storage.engine.connect() as conn:
        with conn.begin():
            conn.execute(text("SELECT 1")).fetchall()  # a read only, inside a transaction
            with pytest.raises(sqlite3.OperationalError, match="locked"):
                other.execute("BEGIN IMMEDIATE")
    other.execute("BEGIN IMMEDIATE")  # free again once the transaction ends
    other.execute("ROLLBACK")
    other.close()


def test_a_space_without_the_base_still_compares_with_the_base_robot(tmp_path):
    # Exits held to x <= 1 m: the base's 4-5 exits (x = 1.825, 1.975) are outside, so
    # trial 0 is the nearest design of the space, not the base robot.
    ceiling = {"x": [-2.0, 1.0], "y": [-1.75, 1.75], "z": [3.0, 3.0]}
    loop_exit = {"x": [-2.0, 1.0], "y": [-1.79, 1.75], "z": [3.0, 3.0]}
    space = {"exits": ceiling, "cables": {"1": {"exit": loop_exit}}}
    res = optimize_design("cdsmg-b", out=tmp_path / "s", space=space, trials=3, step=STEP)
    from cablekit.workspace import evaluate_workspace

    base = ck.load_robot("cdsmg-b")
    want = evaluate_workspace(base, step=STEP, margins=False).volume_m3
    assert res.base_values["volume"] == pytest.approx(want, rel=1e-12)
    t0 = next(t for t in res.trials if t["number"] == 0)
    assert t0["base"] is False
    assert t0["values"]["volume"] != pytest.approx(want)
