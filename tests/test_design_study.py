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
from cablekit.design.storage import default_storage, open_storage
from cablekit.design.study import counted
from cablekit.errors import InputError
from cablekit.model.compile import parallelogram_residual
from cablekit.statics import solve_tensions
from cablekit.workspace import evaluate_workspace

optuna = pytest.importorskip("optuna")

STEP = 0.2  # WFW grid of these studies (m)


def load_study(res):
    return optuna.load_study(study_name=res.study, storage=open_storage(res.storage))


def stored(out, name="cdsmg-b-volume"):
    """The study of a folder's default storage."""
    return optuna.load_study(study_name=name, storage=open_storage(default_storage(out)))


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
    before = snapshot(stored(out))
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


def _storage_url(out, kind):
    return {"journal": f"journal:///{out}/study.journal", "sqlite": f"sqlite:///{out}/study.db"}[
        kind
    ]


def _storage_class(kind):
    from optuna.storages import JournalStorage, RDBStorage

    return {"journal": JournalStorage, "sqlite": RDBStorage}[kind]


@pytest.mark.parametrize("kind", ["journal", "sqlite"])
def test_ctrl_c_inside_a_storage_write_is_taken_once_the_write_is_done(tmp_path, monkeypatch, kind):
    # A real SIGINT while Optuna stores a trial's result: the trial is stored whole, no
    # other starts, and the run raises KeyboardInterrupt.
    from optuna.trial import TrialState

    cls = _storage_class(kind)
    real = cls.set_trial_state_values
    calls = []

    def interrupted(self, trial_id, state, values=None):
        if state == TrialState.COMPLETE:
            calls.append(1)
            if len(calls) == 4:
                os.kill(os.getpid(), signal.SIGINT)
        return real(self, trial_id, state, values)

    monkeypatch.setattr(cls, "set_trial_state_values", interrupted)
    out = tmp_path / "interrupt"
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            optimize_design(
                "cdsmg-b", out=out, trials=10, step=STEP, seed=2, storage=_storage_url(out, kind)
            )
    finally:
        signal.signal(signal.SIGINT, previous)
    monkeypatch.setattr(cls, "set_trial_state_values", real)
    st_ = optuna.load_study(
        study_name="cdsmg-b-volume", storage=open_storage(_storage_url(out, kind))
    )
    assert [s for _, s, _, _ in snapshot(st_)] == ["COMPLETE"] * 4


@pytest.mark.parametrize("kind", ["journal", "sqlite"])
def test_an_interrupt_raised_inside_the_storage_write_leaves_no_running_trial(
    tmp_path, monkeypatch, kind
):
    # A KeyboardInterrupt raised by the write itself (no signal to defer, as in a thread or
    # under a handler of the caller's): Optuna's own clean-up then fails with another error
    # and the trial would stay RUNNING; the worker fails it.
    from optuna.trial import TrialState

    cls = _storage_class(kind)
    real = cls.set_trial_state_values
    calls = []

    def interrupted(self, trial_id, state, values=None):
        if state == TrialState.COMPLETE:
            calls.append(1)
            if len(calls) == 4:
                raise KeyboardInterrupt
        return real(self, trial_id, state, values)

    monkeypatch.setattr(cls, "set_trial_state_values", interrupted)
    out = tmp_path / "interrupt"
    url = _storage_url(out, kind)
    with pytest.raises(KeyboardInterrupt):
        optimize_design("cdsmg-b", out=out, trials=10, step=STEP, seed=2, storage=url)
    monkeypatch.setattr(cls, "set_trial_state_values", real)
    st_ = optuna.load_study(study_name="cdsmg-b-volume", storage=open_storage(url))
    assert [s for _, s, _, _ in snapshot(st_)] == ["COMPLETE"] * 3 + ["FAIL"]
    assert not counted(st_.get_trials()[3])
    res = optimize_design("cdsmg-b", out=out, trials=6, step=STEP, seed=2, storage=url)
    assert res.counts["complete"] == 6 and res.counts["running"] == 0


# A study whose evaluations can be held, run as a script: its spawned workers import this
# file too (as ``__mp_main__``), so theirs are held the same way. The held process writes its
# id to HOLD/held (one: the first process to get there) or HOLD/held-PID (every process),
# then waits until it is killed or interrupted.
HELD_STUDY = textwrap.dedent(
    """
    import json, os, signal, sys, threading
    from pathlib import Path
    import cablekit.design.study as S

    # Ctrl-C as in a terminal: a background job of a non-interactive shell (CI, a test
    # runner started with &) starts with SIGINT ignored, and its processes inherit that.
    signal.signal(signal.SIGINT, signal.default_int_handler)

    HOLD = Path(os.environ["CABLEKIT_TEST_HOLD"])
    AT = int(os.environ.get("CABLEKIT_TEST_HOLD_AT", "3"))
    EVERY = os.environ.get("CABLEKIT_TEST_HOLD_EVERY") == "1"
    real = S.evaluate_design
    calls = []

    BARRIER = int(os.environ.get("CABLEKIT_TEST_BARRIER", "0"))

    def held(problem, u=None, **kw):
        calls.append(1)
        if BARRIER and len(calls) == 1:
            # Every worker evaluates at least once: each waits at its first evaluation
            # until BARRIER processes are there.
            (HOLD / f"ready-{os.getpid()}").write_text("")
            while len(list(HOLD.glob("ready-*"))) < BARRIER:
                threading.Event().wait(0.05)
        if len(calls) == AT:
            tmp = HOLD / f".{os.getpid()}"
            tmp.write_text(str(os.getpid()))
            try:
                os.link(tmp, HOLD / (f"held-{os.getpid()}" if EVERY else "held"))
            except FileExistsError:
                pass
            else:
                threading.Event().wait()  # until killed or interrupted
        return real(problem, u, **kw)

    S.evaluate_design = held
    if os.environ.get("CABLEKIT_TEST_REMOTE"):
        S._pid_space = lambda: "another machine"  # a worker elsewhere: only its heartbeat

    if __name__ == "__main__":
        from cablekit.design import optimize_design

        optimize_design(**json.loads(sys.argv[1]))
    """
)


_STARTED: list = []  # (process, marker folder) of the held studies of the running test


@pytest.fixture(autouse=True)
def _no_held_study_left():
    """A test that fails while a study is held leaves no process behind."""
    yield
    while _STARTED:
        proc, hold = _STARTED.pop()
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        for pid in held_pids(hold):  # a held worker, only if it is still that process
            try:
                if b"multiprocessing" in Path(f"/proc/{pid}/cmdline").read_bytes():
                    os.kill(pid, signal.SIGKILL)
            except OSError:
                pass


def start_held_study(tmp_path, env=None, **kwargs):
    """The held study in a subprocess; returns the process and the marker folder."""
    script = tmp_path / "held_study.py"
    script.write_text(HELD_STUDY)
    hold = tmp_path / "hold"
    hold.mkdir()
    proc = subprocess.Popen(
        [sys.executable, str(script), json.dumps(kwargs)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "CABLEKIT_TEST_HOLD": str(hold), **(env or {})},
    )
    _STARTED.append((proc, hold))
    return proc, hold


def wait_until(condition, proc, what: str):
    """Wait for an event the study must reach before it can end (a marker, a stored
    count): a study that ended first fails at once. The hour is a guard against a hang
    only; a slow machine waits as long as it needs."""
    deadline = time.monotonic() + 3600
    while not condition():
        if proc.poll() is not None:
            raise AssertionError(f"{what}: the study ended first:\n{proc.stderr.read()}")
        assert time.monotonic() < deadline, f"{what}: nothing after an hour (a hang)"
        time.sleep(0.05)


def held_pids(hold):
    return [int(p.read_text()) for p in sorted(hold.glob("held*"))]


def gone(pid) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def retried_from(trials, number):
    """The queued copies of trial ``number`` (Optuna's retry record)."""
    import warnings

    from optuna.storages import RetryHeartbeatStaleTrialCallback as Retry

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return [t for t in trials if Retry.retried_trial_number(t) == number]


@pytest.mark.slow
def test_an_interrupt_of_the_parent_alone_stops_the_workers(tmp_path):
    # A SIGINT sent to the parent only (kill -INT, an IDE's stop button) must not leave the
    # workers running the whole study: both, held inside an evaluation, stop there.
    out = tmp_path / "parent"
    kwargs = dict(base="cdsmg-b", out=str(out), trials=12, workers=2, step=STEP)
    proc, hold = start_held_study(
        tmp_path, {"CABLEKIT_TEST_HOLD_AT": "2", "CABLEKIT_TEST_HOLD_EVERY": "1"}, **kwargs
    )
    wait_until(lambda: len(list(hold.glob("held-*"))) == 2, proc, "both workers held")
    os.kill(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=3600)
    assert proc.returncode != 0 and "KeyboardInterrupt" in err
    assert all(gone(pid) for pid in held_pids(hold))
    trials = stored(out).get_trials()
    assert not [t for t in trials if t.state.name == "RUNNING"]
    interrupted = [t for t in trials if t.state.name == "FAIL"]
    assert len(interrupted) == 2 and not any("failure" in t.user_attrs for t in interrupted)
    assert {int(t.user_attrs["worker"].split(":")[1]) for t in interrupted} == set(held_pids(hold))
    res = optimize_design(**kwargs)
    assert res.counts["counted"] >= 12 and res.counts["running"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["journal", "sqlite"])
def test_two_workers_share_one_study(tmp_path, kind):
    # Both workers evaluate (each waits for the other at its first evaluation), however
    # long one takes to start.
    n = 40
    out = tmp_path / "two"
    url = _storage_url(out, kind)
    kwargs = dict(base="cdsmg-b", out=str(out), trials=n, workers=2, step=STEP, storage=url)
    env = {"CABLEKIT_TEST_BARRIER": "2", "CABLEKIT_TEST_HOLD_AT": "0"}
    proc, _ = start_held_study(tmp_path, env, **kwargs)
    _, err = proc.communicate(timeout=3600)
    assert proc.returncode == 0, err
    trials = optuna.load_study(study_name="cdsmg-b-volume", storage=open_storage(url)).get_trials()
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


class Stepped:
    """Workers of one study, each a thread running the real ``run_worker`` with a storage
    object of its own (as separate processes have), stopped at chosen points.

    A stop is ``(worker, trial number, side)``: that worker waits just ``"before"`` or
    ``"after"`` it writes its tag to that trial, until :meth:`release`. The test steps the
    workers from stop to stop, so the interleaving is the same on every run. Evaluations
    return one fixed result (the stop rule is what is tested, not the design).
    """

    def __init__(self, monkeypatch, config, stops):
        import threading

        import cablekit.design.study as study_module

        self.config = config
        self.changed = threading.Condition()  # notified at each arrival, release and end
        self.arrived = set()
        self.released = set()
        self.stops = set(stops)
        self.ended = set()
        self.errors = []
        evaluation = evaluate_design(config.problem, config.problem.space.encode())
        monkeypatch.setattr(study_module, "evaluate_design", lambda *a, **kw: evaluation)
        real = optuna.trial.Trial.set_user_attr

        def set_user_attr(trial, key, value):
            if key == "worker":
                self._stop(trial.number, "before")
            real(trial, key, value)
            if key == "worker":
                self._stop(trial.number, "after")

        monkeypatch.setattr(optuna.trial.Trial, "set_user_attr", set_user_attr)
        self.threads = {
            name: threading.Thread(target=self._work, args=(w,), name=name, daemon=True)
            for w, name in enumerate("AB")
        }

    def _work(self, worker):
        import threading

        from cablekit.design.study import run_worker

        try:
            run_worker(self.config, worker)
        except BaseException as exc:  # noqa: BLE001 - raised in the test's thread
            self.errors.append(exc)
        finally:
            with self.changed:
                self.ended.add(threading.current_thread().name)
                self.changed.notify_all()

    def _stop(self, number, side):
        import threading

        key = (threading.current_thread().name, number, side)
        if key not in self.stops:
            return
        with self.changed:
            self.arrived.add(key)
            self.changed.notify_all()
            self.changed.wait_for(lambda: key in self.released)

    def _until(self, done, what):
        # Woken by each change; the hour only guards against a hang.
        with self.changed:
            ok = self.changed.wait_for(lambda: done() or self.errors, timeout=3600)
        if self.errors:
            raise self.errors[0]
        assert ok, f"{what}: nothing after an hour (a hang)"

    def start(self, name):
        self.threads[name].start()

    def reach(self, stop):
        self._until(lambda: stop in self.arrived or stop[0] in self.ended, str(stop))
        assert stop in self.arrived, f"worker {stop[0]} ended before {stop}"

    def release(self, stop):
        with self.changed:
            self.released.add(stop)
            self.changed.notify_all()

    def finish(self, name):
        self._until(lambda: name in self.ended, f"worker {name} to end")

    def study(self):
        return optuna.load_study(study_name=self.config.study, storage=self.config.open())


def stepped_config(tmp_path, kind, n):
    from cablekit.design.optimize import _base_yaml
    from cablekit.design.study import StudyConfig, create_or_load

    robot = ck.load_robot("cdsmg-b")
    problem = make_problem(default_space(robot), "volume", step=STEP)
    config = StudyConfig(
        problem=problem,
        storage=_storage_url(tmp_path, kind),
        study="stepped",
        trials=n,
        sampler="random",
        seed=0,
        grace_period=3600,  # no heartbeat goes stale while a worker waits at a stop
    )
    yaml_text, source = _base_yaml(robot)
    create_or_load(config, base_yaml=yaml_text, base_source=source)
    return config


def workers_of(trials):
    """The worker index (``W`` of the tag) of each trial, by number."""
    return {t.number: t.user_attrs["worker"].rsplit(":", 1)[1] for t in trials}


@pytest.mark.parametrize("kind", ["journal", "sqlite"])
def test_a_trial_ending_in_a_full_study_starts_no_other(tmp_path, monkeypatch, kind):
    # N = 6. A runs trials 0-3 and creates trial 4, but has not tagged it when B runs trial
    # 5 and reads the count: 5 (trial 4 untagged), so B starts trial 6. Then A tags and
    # finishes trial 4 in a full study. The stop rule read the count only after trials
    # numbered N - 1 or more: A went on to trial 7, and the study held N + 2 = 8 counted
    # trials. A reads after every trial and stops: N + 1 (each other worker's last trial:
    # the bound N + K - 1, reached).
    n = 6
    config = stepped_config(tmp_path, kind, n)
    run = Stepped(monkeypatch, config, [("A", n - 2, "before"), ("B", n, "after")])
    run.start("A")
    run.reach(("A", n - 2, "before"))
    run.start("B")
    run.reach(("B", n, "after"))
    trials = run.study().get_trials()
    assert [t.state.name for t in trials] == ["COMPLETE"] * (n - 2) + [
        "RUNNING",
        "COMPLETE",
        "RUNNING",
    ]
    assert "worker" not in trials[n - 2].user_attrs
    assert sum(counted(t) for t in trials) == n  # B read n - 1 after trial n - 1
    run.release(("A", n - 2, "before"))
    run.finish("A")
    run.release(("B", n, "after"))
    run.finish("B")
    trials = run.study().get_trials()
    assert sum(counted(t) for t in trials) == n + 1  # the number-gated read gave n + 2
    assert [t.state.name for t in trials] == ["COMPLETE"] * (n + 1)
    assert workers_of(trials) == {**{i: "0" for i in range(n - 1)}, n - 1: "1", n: "1"}
    assert trials[0].user_attrs["base"] is True


@pytest.mark.parametrize("kind", ["journal", "sqlite"])
def test_a_tagged_running_trial_of_another_worker_is_counted(tmp_path, monkeypatch, kind):
    # As above, but A has tagged trial 4 when B reads the count after trial 5: B sees the
    # study full and stops, A stops after trial 4, and the study holds exactly N trials.
    n = 6
    config = stepped_config(tmp_path, kind, n)
    run = Stepped(monkeypatch, config, [("A", n - 2, "after")])
    run.start("A")
    run.reach(("A", n - 2, "after"))
    run.start("B")
    run.finish("B")
    run.release(("A", n - 2, "after"))
    run.finish("A")
    trials = run.study().get_trials()
    assert sum(counted(t) for t in trials) == n  # the number-gated read gave n + 1
    assert [t.state.name for t in trials] == ["COMPLETE"] * n
    assert workers_of(trials) == {**{i: "0" for i in range(n - 1)}, n - 1: "1"}


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["journal", "sqlite"])
def test_a_killed_worker_loses_no_finished_trial(tmp_path, kind):
    # kill -9 in the 4th trial; the resumed run, started once the process is gone, fails that
    # trial and runs it again with its parameters, at once (no heartbeat to wait for).
    out = tmp_path / "killed"
    kwargs = dict(base="cdsmg-b", out=str(out), trials=8, step=STEP, seed=4)
    kwargs["storage"] = _storage_url(out, kind)
    proc, hold = start_held_study(tmp_path, {"CABLEKIT_TEST_HOLD_AT": "4"}, **kwargs)
    wait_until(lambda: (hold / "held").exists(), proc, "the 4th trial")
    assert held_pids(hold) == [proc.pid]
    proc.kill()
    proc.wait()
    proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL
    url = kwargs["storage"]
    before = snapshot(optuna.load_study(study_name="cdsmg-b-volume", storage=open_storage(url)))
    assert [s for _, s, _, _ in before] == ["COMPLETE"] * 3 + ["RUNNING"]
    stale = before[3]
    res = optimize_design(**kwargs)
    study = load_study(res)
    trials = study.get_trials()
    assert snapshot(study)[:3] == before[:3]  # no finished trial lost
    assert trials[3].state.name == "FAIL" and "failure" not in trials[3].user_attrs
    retried = retried_from(trials, 3)
    assert len(retried) == 1
    assert retried[0].params == stale[2]  # tried again with the same parameters
    assert retried[0].state.name == "COMPLETE"
    assert retried[0].user_attrs["worker"] != trials[3].user_attrs["worker"]
    assert sum(counted(t) for t in trials) == 8
    assert all(t.state.name == "COMPLETE" for t in trials if t.number != 3)


@pytest.mark.slow
def test_a_dead_remote_workers_trial_is_retried_once_its_heartbeat_is_stale(tmp_path):
    # A worker of another machine cannot be looked up here: its trial counts as running
    # until Optuna's heartbeat (every second here) is a second stale, then it is queued
    # again by the retry callback.
    out = tmp_path / "remote"
    kwargs = dict(base="cdsmg-b", out=str(out), trials=8, step=STEP, seed=4)
    kwargs.update(storage=_storage_url(out, "sqlite"), heartbeat_interval=1, grace_period=1)
    env = {"CABLEKIT_TEST_HOLD_AT": "4", "CABLEKIT_TEST_REMOTE": "1"}
    proc, hold = start_held_study(tmp_path, env, **kwargs)
    wait_until(lambda: (hold / "held").exists(), proc, "the 4th trial")
    proc.kill()
    proc.wait()
    proc.stderr.close()
    res = optimize_design(**kwargs)
    while res.counts["running"]:  # resumed until the heartbeat is stale (about a second)
        assert res.counts["counted"] == 8 and res.counts["complete"] == 7
        res = optimize_design(**kwargs)
    trials = load_study(res).get_trials()
    assert trials[3].state.name == "FAIL"
    retried = retried_from(trials, 3)
    assert len(retried) == 1 and retried[0].state.name == "COMPLETE"
    assert retried[0].params == trials[3].params
    assert res.counts["complete"] == 8 and sum(counted(t) for t in trials) == 8


@pytest.mark.slow
def test_a_killed_worker_does_not_stop_the_other(tmp_path, caplog):
    # One of two workers killed (out of memory, kill -9) after the other has finished the
    # study: the run ends normally with a warning, and the dead worker's trial is run again
    # with its parameters by the parent.
    out = tmp_path / "kill-one"
    n = 12
    kwargs = dict(base="cdsmg-b", out=str(out), trials=n, workers=2, step=STEP)
    proc, hold = start_held_study(tmp_path, **kwargs)
    wait_until(lambda: (hold / "held").exists(), proc, "a worker's 3rd trial")
    (victim,) = held_pids(hold)
    wait_until(lambda: sum(counted(t) for t in stored(out).trials) >= n, proc, "the other's")
    os.kill(victim, signal.SIGKILL)
    _, err = proc.communicate(timeout=3600)
    assert proc.returncode == 0, err
    assert "stopped abruptly (exit code -9)" in err
    trials = stored(out).get_trials()
    (dead,) = [t for t in trials if t.state.name == "FAIL"]
    assert "failure" not in dead.user_attrs
    assert int(dead.user_attrs["worker"].split(":")[1]) == victim
    (again,) = retried_from(trials, dead.number)
    assert again.state.name == "COMPLETE" and again.params == dead.params
    # Run by the other worker if it was still there, else by the parent (worker 2).
    assert int(again.user_attrs["worker"].split(":")[1]) != victim
    assert all(t.state.name == "COMPLETE" for t in trials if t.number != dead.number)
    assert n <= sum(counted(t) for t in trials) <= n + 1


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
    ({"storage": "notaurl"}, r"storage: expected a storage URL"),
    ({"storage": "sqlite://"}, r"storage: sqlite:// is an in-memory database"),
    ({"storage": "sqlite:///:memory:"}, r"storage: .* in-memory database"),
    ({"storage": "journal://"}, r"storage: journal:// is an in-memory database"),
    ({"storage": "journal:////nonexistent/dir/s.journal"}, r"storage: folder '/nonexistent/dir'"),
    ({"heartbeat_interval": 0}, r"heartbeat_interval: expected an integer >= 1 \(s\), got 0"),
    ({"grace_period": 1.5}, r"grace_period: expected an integer >= 1 \(s\), got 1.5"),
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
    assert not (out / "study.db").exists() and not (out / "study.journal").exists()
    assert not (out / "design.json").exists()


def test_a_space_file_path(tmp_path):
    bad = tmp_path / "space.yaml"
    bad.write_text("exits: default\nexits: fixed\n")
    with pytest.raises(InputError, match="duplicate key 'exits'"):
        optimize_design("cdsmg-b", out=tmp_path / "o", space=bad, trials=2, step=STEP)
    assert not (tmp_path / "o" / "study.journal").exists()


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
    optuna.create_study(study_name="foreign", storage=open_storage(res.storage))
    with pytest.raises(InputError, match=r"study: 'foreign' .* is not a cablekit design study"):
        optimize_design("cdsmg-b", out=out, trials=2, step=STEP, study="foreign")
    assert optuna.load_study(study_name="foreign", storage=open_storage(res.storage)).trials == []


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
    with pytest.raises(InputError, match="out: .* is a regular file .*not written by cablekit"):
        optimize_design("cdsmg-b", out=f, trials=2, step=STEP)
    assert f.read_text() == "x"
    with pytest.raises(InputError, match="out: cannot create .*/file/sub: .*file is a regular"):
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
    # Running: counted once its worker has tagged it (an untagged trial's worker died
    # before it drew a parameter).
    running = create_trial(state=TrialState.RUNNING, params={}, distributions={})
    assert not counted(running)
    running.user_attrs = {"worker": "host:1:0"}
    assert counted(running)


def test_retry_orphans_fails_and_queues_the_trials_of_dead_processes_only(tmp_path):
    import multiprocessing as mp

    from optuna.trial import TrialState

    from cablekit.design.study import PROCESS_ATTR, _this_process, retry_orphans

    study = optuna.create_study(storage=open_storage(f"journal:///{tmp_path}/s.journal"))
    dead = mp.get_context("spawn").Process(target=int)
    dead.start()
    dead.join()  # a process that existed and is gone (reaped)
    me = _this_process()
    workers = {
        "h:1:0": {**me, "pid": dead.pid, "start": "1"},  # dead
        "h:2:0": me,  # alive: this process
        "h:3:0": {**me, "start": "0"},  # this id, but another process (a reused id)
        "h:4:0": {**me, "space": "another machine"},  # not known here: its heartbeat
    }
    for tag, ident in workers.items():
        study.set_user_attr(PROCESS_ATTR + tag, ident)
    numbers = {}
    for tag in [*workers, None]:
        t = study.ask()
        t.suggest_float("x", 0.0, 1.0)
        if tag is not None:
            t.set_user_attr("worker", tag)
        t.set_user_attr("base", tag == "h:1:0")
        numbers[tag] = t.number
    assert retry_orphans(study) == [numbers["h:1:0"], numbers["h:3:0"]]
    assert retry_orphans(study) == []  # once only
    trials = study.get_trials()
    states = {tag: trials[n].state for tag, n in numbers.items()}
    assert states == {
        "h:1:0": TrialState.FAIL,
        "h:2:0": TrialState.RUNNING,
        "h:3:0": TrialState.FAIL,
        "h:4:0": TrialState.RUNNING,
        None: TrialState.RUNNING,
    }
    queued = [t for t in trials if t.state == TrialState.WAITING]
    assert [t.params for t in queued] == [
        trials[numbers["h:1:0"]].params,
        trials[numbers["h:3:0"]].params,
    ]
    assert [t.user_attrs for t in queued] == [{"base": True}, {"base": False}]  # no dead tag
    assert [len(retried_from(trials, numbers[k])) for k in ("h:1:0", "h:3:0")] == [1, 1]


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


# ---------------------------------------------------------------------------- files
HOSTILE_NAMES = [
    "b\nstatics: {model: translational}\n#",  # a line break out of a comment
    "b\r\nplatform: {motion: spatial}",
    'it\'s "quoted" # not a comment',
    "key: value, [list], {map}, &anchor *alias !tag",
    "---\n...\n%YAML 1.2",
    "Schönflies-Motion 機械 🤖",
    "tab\there\u2028line separator\u0085next line",
    "bell\x07 escape\x1b[31m nul\x00",
]


@pytest.mark.parametrize("name", HOSTILE_NAMES)
def test_a_written_design_reloads_to_the_spec_it_was_written_from(name, tmp_path):
    import yaml

    from cablekit.design.optimize import _write_design, design_spec
    from cablekit.errors import CablekitError
    from cablekit.model.io import builtin_text, load_spec, parse_spec, yaml_load

    data = yaml_load(builtin_text("cdsmg-b"))
    data["name"] = name
    data["description"] = name
    try:
        parse_spec(data, "hostile base")
    except CablekitError:
        # The loader refuses names with control, format or line-separator characters
        # (line breaks included): then no design of it can be written either.
        assert any(not c.isprintable() for c in name)
        return
    base_yaml = yaml.safe_dump(data, sort_keys=False, allow_unicode=True)
    b = ck.load_robot("cdsmg-b")
    row = {"number": 7, "values": {"volume": 1.5}, "exit_points": b.exit_points.tolist()}
    row["anchors"] = b.anchors.tolist()
    path = _write_design(tmp_path / "best.yaml", base_yaml, row, ("volume",), {})
    spec, _ = load_spec(path)
    want = design_spec(
        base_yaml,
        b.exit_points,
        b.anchors,
        name=f"{name}-opt-7",
        note="optimised design (trial 7: volume 1.5).",
    )
    assert spec == want
    assert spec.name == f"{name}-opt-7" and spec.description.startswith(name)
    assert spec.statics == parse_spec(yaml_load(builtin_text("cdsmg-b"))).statics
    assert spec.platform == parse_spec(yaml_load(builtin_text("cdsmg-b"))).platform
    assert not path.read_text(encoding="utf-8").lstrip().startswith("#")  # no comment


def test_the_newline_name_of_the_reliability_report_is_refused_before_any_trial(tmp_path):
    # A base named "b\nstatics: {model: translational}\n#" wrote its name into the comment
    # heading best.yaml, and the reloaded design had the translational static model. Such a
    # name is now refused on load (a line break in a name), before a study is created; a
    # YAML-looking name that is allowed keeps the static model through the study.
    import yaml

    from cablekit.errors import CablekitError
    from cablekit.model.io import builtin_text, yaml_load

    data = yaml_load(builtin_text("cdsmg-b"))
    data["name"] = "b\nstatics: {model: translational}\n#"
    base = tmp_path / "base.yaml"
    base.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    with pytest.raises(CablekitError, match="name"):
        optimize_design(base, out=tmp_path / "o", trials=2, step=STEP)
    assert not (tmp_path / "o").exists()
    data["name"] = "b # statics: {model: translational}"
    base.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    res = optimize_design(base, out=tmp_path / "o2", trials=2, step=STEP)
    best = ck.load_robot(res.best_robot)
    assert best.name == f"{data['name']}-opt-{res.best_trial}"
    assert best.static_model == ck.load_robot("cdsmg-b").static_model


def test_a_study_folder_of_an_earlier_version_resumes_in_its_sqlite_file(tmp_path):
    # Earlier versions kept every study in OUT/study.db (SQLite); the same command continues
    # there, and no journal file appears.
    out = tmp_path / "old"
    out.mkdir()
    first = optimize_design(
        "cdsmg-b", out=out, trials=4, step=STEP, storage=f"sqlite:///{out / 'study.db'}"
    )
    (out / "design.json").unlink()
    before = snapshot(load_study(first))
    res = optimize_design("cdsmg-b", out=out, trials=7, step=STEP)
    assert res.storage == f"sqlite:///{(out / 'study.db').resolve()}"
    assert not (out / "study.journal").exists()
    assert snapshot(load_study(res))[:4] == before and res.counts["complete"] == 7


def test_the_library_prints_nothing_and_leaves_optunas_logging_alone(tmp_path, capsys):
    # Earlier versions set Optuna's verbosity to ERROR for the whole process.
    before = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        optimize_design("cdsmg-b", out=tmp_path / "quiet", trials=3, step=STEP)
        assert optuna.logging.get_verbosity() == optuna.logging.WARNING
        assert capsys.readouterr().out == ""
    finally:
        optuna.logging.set_verbosity(before)
