"""The workspace's option objects and collaborators, and the simulation's one options path.

evaluate_workspace takes its settings as frozen option objects (WrenchSet,
WorkspaceOptions) and its executor, store and progress display as objects; the keyword form
builds the same objects, so both give bit-identical results. A keyword that would be
ignored is an error.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
from cablekit.errors import InputError
from cablekit.workspace import (
    PAPER_GAMMA,
    InProcess,
    WorkspaceOptions,
    WrenchSet,
    ZarrStore,
    build_problem,
    compute_workspace,
    default_gamma,
    evaluate_workspace,
    make_grid,
)


@pytest.fixture(scope="module")
def robot():
    return ck.load_robot("cdsmg-b")


def _same(a, b):
    assert np.array_equal(a.reason, b.reason)
    for f in ("margin", "force_margin", "moment_margin", "tension_margin"):
        assert np.array_equal(getattr(a, f), getattr(b, f), equal_nan=True), f
    assert a.settings == b.settings


def test_default_gamma_is_decided_once(robot):
    # The paper's wrench set (design section 8): gamma_e in [-0.5, 0.5] N m with a loop.
    assert PAPER_GAMMA == (-0.5, 0.5)
    assert default_gamma(robot) == PAPER_GAMMA
    examples = Path(__file__).resolve().parents[1] / "examples" / "robots"
    planar = ck.load_robot(str(examples / "planar-point-3.yaml"))
    assert default_gamma(planar) == (0.0, 0.0)
    # The problem's builder and the result's settings use the same default.
    pr_default = build_problem(robot)
    pr_given = build_problem(robot, gamma=list(PAPER_GAMMA))
    assert np.array_equal(pr_default.required, pr_given.required)
    ws = evaluate_workspace(robot, step=0.4)
    assert ws.settings["gamma"] == list(PAPER_GAMMA)


def test_option_objects_are_frozen():
    w = WrenchSet(gamma=[-0.2, 0.3])
    with pytest.raises(dataclasses.FrozenInstanceError):
        w.gamma = None
    with pytest.raises(ValueError):
        w.gamma[0] = 1.0  # read-only array
    o = WorkspaceOptions(exclude_interference=True)
    assert o.interference  # implied
    with pytest.raises(dataclasses.FrozenInstanceError):
        o.margins = False
    with pytest.raises(InputError, match="condition: expected one of"):
        WorkspaceOptions(condition="reachable")
    with pytest.raises(InputError, match="margins: expected True or False"):
        WorkspaceOptions(margins="yes")
    with pytest.raises(InputError, match="pulley_load"):
        WrenchSet(pulley_load="ceiling")


def test_objects_and_keywords_give_the_same_workspace(robot):
    kw = evaluate_workspace(robot, step=0.3, gamma=[-0.2, 0.4], model="translational")
    obj = evaluate_workspace(
        robot,
        step=0.3,
        wrenches=WrenchSet(gamma=[-0.2, 0.4]),
        options=WorkspaceOptions(model="translational"),
        executor=InProcess(),
    )
    _same(kw, obj)
    core = compute_workspace(
        robot,
        make_grid(robot.workspace_bounds, 0.3),
        wrenches=WrenchSet(gamma=[-0.2, 0.4]),
        options=WorkspaceOptions(model="translational"),
    )
    _same(kw, core)


@pytest.mark.parametrize(
    ("keywords", "message"),
    [
        ({"grid": "GRID", "step": 0.3}, "grid: given with step"),
        ({"grid": "GRID", "chunk_points": 100}, "grid: given with chunk_points"),
        ({"grid": "GRID", "bounds": [0, 1, 0, 1, 0, 1]}, "grid: given with bounds"),
        ({"wrenches": WrenchSet(), "gamma": [0, 0]}, "wrenches: given together with gamma"),
        ({"wrenches": WrenchSet(), "wrench_box": np.zeros((2, 6))}, "with wrench_box"),
        ({"options": WorkspaceOptions(), "margins": False}, "options: given together with"),
        ({"options": WorkspaceOptions(), "check_interference": True}, "check_interference"),
        ({"executor": InProcess(), "scheduler": "local:2"}, "executor, or scheduler"),
        ({"store": ZarrStore("x.zarr"), "resume": True}, "resume: give it to the ZarrStore"),
        ({"resume": True}, "resume: needs a store"),
        ({"executor": object()}, "executor: expected"),
        ({"wrenches": {"gamma": [0, 0]}}, "wrenches: expected a WrenchSet"),
        ({"progress": "loud"}, "progress: expected"),
    ],
)
def test_a_keyword_that_would_be_ignored_is_an_error(robot, keywords, message, tmp_path):
    kw = dict(keywords)
    if kw.get("grid") == "GRID":
        kw["grid"] = make_grid(robot.workspace_bounds, 0.5)
    with pytest.raises(InputError, match=message):
        evaluate_workspace(robot, **kw)
    assert not (tmp_path / "x.zarr").exists()


class RecordingBar:
    def __init__(self, total):
        self.total = total
        self.done = 0
        self.entered = False

    def __enter__(self):
        self.entered = True
        return self

    def __exit__(self, *exc):
        return None

    def advance(self, n=1):
        self.done += n


class RecordingExecutor(InProcess):
    def __init__(self):
        self.calls = []

    def run(self, job, grid, chunks, on_chunk):
        chunks = list(chunks)
        self.calls.append(chunks)
        super().run(job, grid, chunks, on_chunk)


def test_collaborators_are_used(robot):
    bars = []

    def factory(total):
        bars.append(RecordingBar(total))
        return bars[-1]

    ex = RecordingExecutor()
    ws = evaluate_workspace(robot, step=0.2, chunk_points=2000, executor=ex, progress=factory)
    assert len(bars) == 1 and bars[0].entered
    assert bars[0].total == bars[0].done == ws.grid.size
    assert ex.calls == [list(range(ws.grid.n_chunks))] and ws.grid.n_chunks > 1
    _same(ws, evaluate_workspace(robot, step=0.2, chunk_points=2000))


def test_zarr_store_collaborator(robot, tmp_path):
    pytest.importorskip("zarr")
    a = evaluate_workspace(robot, step=0.3, store=tmp_path / "a.zarr")
    b = evaluate_workspace(robot, step=0.3, store=ZarrStore(tmp_path / "b.zarr"))
    _same(a, b)
    resumed = evaluate_workspace(robot, step=0.3, store=ZarrStore(tmp_path / "b.zarr", True))
    _same(a, resumed)


def test_simulation_has_one_options_path():
    import cablekit.simulation as sim
    from cablekit.simulation import SimulationOptions, simulate
    from cablekit.simulation.simulator import run_simulation
    from cablekit.trajectory import reference_trajectory

    assert not hasattr(sim.simulator, "merge_options")
    robot = ck.load_robot("cdsmg-b")
    traj = reference_trajectory()
    opts = SimulationOptions(duration=0.05, output_rate=100.0)
    a = simulate(robot, traj, duration=0.05, output_rate=100.0)
    b = simulate(robot, traj, options=opts)
    c = run_simulation(robot, traj, opts)
    for r in (b, c):
        assert np.array_equal(a.states, r.states) and np.array_equal(a.tensions, r.tensions)
    with pytest.raises(InputError, match="options: given together with dt"):
        simulate(robot, traj, options=opts, dt=1e-4)
    with pytest.raises(InputError, match="options: expected a SimulationOptions"):
        run_simulation(robot, traj, {"duration": 0.05})
