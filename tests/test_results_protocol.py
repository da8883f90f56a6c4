"""Meta-tests of the result protocol (cablekit.results) and of the public API's signatures.

In the spirit of python-control's ``kwarg_test`` and docstring tests: every public result
class is found by walking the package (each module's ``__all__``), built from a real call,
and checked for the protocol; every public function is checked for a numpydoc
``Parameters`` section that documents each parameter (with a shape for arrays and a unit
for the physical quantities named in :data:`UNITS`) and for the absence of ``**kwargs``.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import json
import os
import pkgutil
import re
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
from cablekit.kernels.status import Status
from cablekit.results import Result

LABELS = {s.label for s in Status}

NOT_RESULTS = {
    # Collaborators, budgets and output targets (no verdict to report).
    "cablekit.budget.Budget": "a work budget (limits), checked before allocating",
    "cablekit.fileio.OutputFolder": "an output folder being written",
    "cablekit.fileio.OutputTarget": "an output path, checked",
    "cablekit.output_kinds.OutputKind": "a kind of output and how it is recognised",
    "cablekit.workspace.execution.DaskExecutor": "an executor (collaborator)",
    "cablekit.workspace.execution.InProcess": "an executor (collaborator)",
    "cablekit.workspace.execution.ZarrStore": "a store (collaborator)",
    "cablekit.workspace.options.WorkspaceOptions": "options",
    "cablekit.statics.TensionOptions": "options",
    "cablekit.workspace.options.WrenchSet": "options: the added wrench set",
    # Descriptions, options and inputs (frozen, but with no verdict to report).
    "cablekit.model.robot.Robot": "the compiled robot",
    "cablekit.model.robot.Pulley": "part of Robot",
    "cablekit.model.robot.Parallelogram": "part of Robot",
    "cablekit.design.space.DesignSpace": "a design space",
    "cablekit.design.space.Unit": "part of DesignSpace",
    "cablekit.design.objectives.DesignProblem": "the options of a design evaluation",
    "cablekit.design.objectives.DaskClient": "a resource with close()",
    "cablekit.design.study.StudyConfig": "options",
    "cablekit.simulation.errors_model.ErrorModel": "options",
    "cablekit.calibration.logs.RobotLog": "a calibration log (an input)",
    "cablekit.calibration.model.Noise": "options: the sensor noise of a calibration",
    "cablekit.calibration.model.CalibrationModel": "the compiled calibration model",
    "cablekit.calibration.elastic.ElasticModel": "the elastic calibration model",
    "cablekit.calibration.twin.TwinState": "the twin's actual poses (an input of a test)",
    "cablekit.simulation.errors_model.ErrorSample": "one draw of an ErrorModel (an input)",
    "cablekit.simulation.simulator.SimulationOptions": "options",
    "cablekit.simulation.dynamics.Drive": "an input of the dynamics",
    "cablekit.simulation.dynamics.DynamicsModel": "the compiled dynamics",
    "cablekit.simulation.catenary.CatenaryBranches": "the dynamics' per-branch catenary "
    "arrays (statuses per cable; the run reports them)",
    "cablekit.simulation.catenary.RoutedWheels": "the dynamics' per-branch wheel state over "
    "exit pulleys (a warm start; the run reports the statuses)",
    "cablekit.simulation.sensors.ImuReading": "a sensor reading (data, no verdict)",
    "cablekit.trajectory.polynomial.QuinticSegment": "a trajectory description",
    "cablekit.trajectory.polynomial.Trajectory": "a trajectory description",
    "cablekit.trajectory.polynomial.TrajectorySample": "a sampled trajectory (an input)",
    "cablekit.workspace.grid.Grid": "a grid description",
    "cablekit.workspace.conditions.WorkspaceProblem": "the options of a workspace",
    "cablekit.workspace.backends.ChunkJob": "a unit of work",
    "cablekit.workspace.sag.SagJob": "part of ChunkJob: the test with sagging cables",
    "cablekit.workspace.store.ChunkStore": "a store",
    "cablekit.viewer.nodes.Scene": "a view description",
    "cablekit.viewer.nodes.Node": "part of Scene",
    "cablekit.progress.ProgressBar": "a display",
    "cablekit.kernels.status.Status": "the status enum",
    "cablekit.kernels.pulley.PulleyGeometry": "the core's geometry arrays of the routed "
    "branches, like branch vectors (per-branch codes; inverse kinematics gives the verdict)",
    "cablekit.kernels.catenary.CatenarySolution": "the core's catenary arrays (per-cable "
    "codes; cable_statics and sag_inverse_kinematics give the verdict)",
    "cablekit.kernels.catenary_pulley.RoutedCatenary": "the core's arrays of catenaries over "
    "exit pulleys (per-cable codes; cable_statics and sag_inverse_kinematics give the verdict)",
    "cablekit.report.runner.Stage": "the reproduction's machinery",
    "cablekit.report.runner.Context": "the reproduction's machinery",
    "cablekit.report.runner.StageOutput": "the reproduction's machinery",
    "cablekit.report.runner.StageResult": "the reproduction's machinery (in ReproduceResult)",
    "cablekit.report.runner.Comparison": "one row of the reproduction's report",
}
"""Public classes that are not results, each with the reason."""


def _modules():
    mods = [ck]
    for info in pkgutil.walk_packages(ck.__path__, "cablekit."):
        if info.name.startswith("cablekit.cli"):
            continue
        try:
            mods.append(importlib.import_module(info.name))
        except ImportError:  # an optional extra that is not installed
            continue
    return mods


MODULES = _modules()


def _public(kind):
    out = {}
    for mod in MODULES:
        for name in getattr(mod, "__all__", ()):
            obj = getattr(mod, name, None)
            if kind(obj) and getattr(obj, "__module__", "").startswith("cablekit"):
                out[f"{obj.__module__}.{obj.__qualname__}"] = obj
    return out


def _is_public_class(o):
    from pydantic import BaseModel

    # Exceptions and the file schemas (pydantic models of robot and design-space files)
    # are not results.
    return inspect.isclass(o) and not issubclass(o, BaseException | BaseModel)


CLASSES = _public(_is_public_class)
RESULT_CLASSES = {k: c for k, c in CLASSES.items() if issubclass(c, Result) and c is not Result}
FUNCTIONS = _public(inspect.isfunction)


def test_every_public_class_is_a_result_or_says_why_not():
    unclassified = sorted(
        k for k, c in CLASSES.items() if not issubclass(c, Result) and k not in NOT_RESULTS
    )
    assert not unclassified, f"public classes neither Result nor in NOT_RESULTS: {unclassified}"
    stale = sorted(set(NOT_RESULTS) - set(CLASSES))
    assert not stale, f"NOT_RESULTS names classes that are not public: {stale}"


# ------------------------------------------------------------------ one instance of each


@pytest.fixture(scope="module")
def instances(cdsmg_b):
    from cablekit.design import default_space, evaluate_design, make_problem
    from cablekit.design.optimize import DesignResult
    from cablekit.interop.mujoco_sim import compare_simulation, static_check
    from cablekit.report import ReproduceResult
    from cablekit.report.runner import StageOutput, StageResult
    from cablekit.simulation import simulate
    from cablekit.simulation.equilibrium import static_equilibrium, tilt_compliance
    from cablekit.simulation.errors_model import ErrorModel, monte_carlo
    from cablekit.simulation.experiment import TiltExperiment
    from cablekit.simulation.stiffness import modal_analysis
    from cablekit.trajectory import joint_space_profile, reference_trajectory
    from cablekit.trajectory.reconstruct import reconstruct_trajectory
    from cablekit.trajectory.sag import sag_joint_space
    from cablekit.workspace import evaluate_points, evaluate_workspace
    from cablekit.workspace.compare import compare_workspaces
    from cablekit.workspace.interference import interference
    from cablekit.workspace.sag import sag_feasibility

    r = cdsmg_b
    pos = np.array([[0.0, 0.0, 1.2], [0.3, 0.2, 1.5], [9.0, 0.0, 1.2]])
    ik = ck.inverse_kinematics(r, pos, alpha=[0.0, 1.0, 0.0])
    ik_numpy = ck.inverse_kinematics(r, pos, backend="numpy")
    traj = reference_trajectory()
    prof = joint_space_profile(r, traj, rate=5.0)
    small = dict(step=0.4, gamma=(-0.5, 0.5))
    sim = simulate(r, traj, duration=0.05)
    errors = ErrorModel.from_sigma_mm(1.0)
    ws = evaluate_workspace(r, check_interference=True, **small)
    stages = (StageResult("kinematics", "Kinematics", "ok", 0.5, StageOutput()),)
    eq = static_equilibrium(r, ik.cable_lengths[0], initial_position=pos[0])
    out = {
        "TensionResult": ck.solve_tensions(r, pos, gamma=0.5),
        "CableStaticsResult": ck.cable_statics(
            r.replace(linear_density=np.full(7, 0.01)), pos, cable_model="catenary"
        ),
        "SagJointSpace": sag_joint_space(prof, cable_model="elastic"),
        "SagFeasibilityResult": sag_feasibility(
            r.replace(linear_density=np.full(7, 0.01)), pos, cable_model="catenary"
        ),
        "InverseKinematicsResult": ik,
        "InverseKinematicsResult[numpy]": ik_numpy,
        "ForwardKinematicsResult": ck.forward_kinematics(r, ik.motor_angles[:2]),
        "SagForwardKinematicsResult": ck.sag_forward_kinematics(
            r.replace(linear_density=np.full(7, 0.01)),
            ck.cable_statics(
                r.replace(linear_density=np.full(7, 0.01)), pos[:2], cable_model="catenary"
            ).unstretched_lengths,
            cable_model="catenary",
        ),
        "WorkspaceResult": ws,
        "ComparisonResult": compare_workspaces([r, ck.load_robot("cdsmg-a")], **small),
        "InterferenceResult": interference(r, pos),
        "PointsResult": evaluate_points(r, pos),
        "JointSpaceProfile": prof,
        "Reconstruction": reconstruct_trajectory(r, prof.t, prof.motor_angles),
        "SimulationResult": sim,
        "MonteCarloResult": monte_carlo(r, traj, errors, 2, workers=1, duration=0.02),
        "TiltExperiment": TiltExperiment(runs={("cdsmg-b", "ideal"): sim}, errors=errors, seed=0),
        "EquilibriumResult": eq,
        "TiltCompliance": tilt_compliance(r, pos[0]),
        "ModalResult": modal_analysis(r, eq.position, eq.rotation, eq.alpha, paid_out=eq.paid_out),
        "DesignEvaluation": evaluate_design(make_problem(default_space(r), "volume", step=0.4)),
        # A study needs Optuna workers and minutes; the class is checked on its fields.
        "DesignResult": DesignResult(
            out=Path("study"),
            objectives=("volume",),
            best_value=None,
            best_values={},
            best_trial=None,
            best_robot=None,
            base_values={"volume": 4.9},
            base_metrics={},
            best_metrics={},
            trials=[],
            pareto=[],
            counts={"complete": 0, "failed": 0, "running": 0, "feasible": 0},
            storage="journal",
            study="s",
        ),
        "ReproduceResult": ReproduceResult(
            out=Path("results"), status="ok", stages=stages, results={}, report=Path("r.html")
        ),
        "StaticCheck": static_check(r, pos[0]),
        "MujocoComparison": compare_simulation(r, traj, duration=0.05),
        "CalibrationResult": _calibration(r),
        "CalibrationPlan": _plan(r),
    }
    return out


def _calibration(r):
    from cablekit.calibration import identify, twin_log

    rng = np.random.default_rng(0)
    P = np.column_stack([rng.uniform(-0.2, 0.2, 12), rng.uniform(-0.2, 0.2, 12), np.full(12, 1.2)])
    log, _ = twin_log(r, P, seed=0)
    return identify(r, log, params=["drum_radius", "initial_length", "imu_mount"])


def _plan(r):
    from cablekit.calibration.plan import plan_poses

    return plan_poses(r, 3, step=0.4)


def test_every_result_class_has_an_instance(instances):
    built = {type(v) for v in instances.values()}
    missing = sorted(k for k, c in RESULT_CLASSES.items() if c not in built)
    assert not missing, f"result classes without an instance in the fixture: {missing}"


CASES = [
    "TensionResult",
    "CableStaticsResult",
    "SagFeasibilityResult",
    "SagJointSpace",
    "InverseKinematicsResult",
    "InverseKinematicsResult[numpy]",
    "ForwardKinematicsResult",
    "SagForwardKinematicsResult",
    "WorkspaceResult",
    "ComparisonResult",
    "InterferenceResult",
    "PointsResult",
    "JointSpaceProfile",
    "Reconstruction",
    "SimulationResult",
    "MonteCarloResult",
    "TiltExperiment",
    "EquilibriumResult",
    "TiltCompliance",
    "ModalResult",
    "DesignEvaluation",
    "DesignResult",
    "ReproduceResult",
    "StaticCheck",
    "MujocoComparison",
    "CalibrationResult",
    "CalibrationPlan",
]


def _stored_names(res):
    if dataclasses.is_dataclass(res):
        return [f.name for f in dataclasses.fields(res)]
    return [s for s in type(res).__slots__ if not s.startswith("_")]


@pytest.mark.parametrize("case", CASES)
def test_frozen_with_read_only_arrays(instances, case):
    res = instances[case]
    for name in _stored_names(res):
        with pytest.raises((dataclasses.FrozenInstanceError, AttributeError)):
            setattr(res, name, None)
        v = getattr(res, name)
        if isinstance(v, np.ndarray):
            assert not v.flags.writeable, f"{case}.{name} is writeable"
            with pytest.raises(ValueError, match="read-only"):
                v[...] = v


def test_the_callers_array_is_not_frozen():
    mask = np.ones((2, 2, 2), dtype=bool)
    from cablekit.workspace.grid import make_grid
    from cablekit.workspace.result import WorkspaceResult

    g = make_grid([[0, 0.1], [0, 0.1], [0, 0.1]], 0.1)
    res = WorkspaceResult("r", "feasible", "full", "vertex", g, mask, np.zeros_like(mask, "i1"))
    assert mask.flags.writeable and not res.mask.flags.writeable


@pytest.mark.parametrize("case", CASES)
def test_ok_status_and_message(instances, case):
    res = instances[case]
    status = np.asarray(res.status)
    ok = np.asarray(res.ok)
    assert ok.dtype == bool
    assert set(np.unique(status).tolist()) <= LABELS, f"{case}: {np.unique(status)}"
    # ``ok`` is exactly "status is ok", pose by pose.
    np.testing.assert_array_equal(ok, status == "ok")
    assert isinstance(res.message, str) and res.message


@pytest.mark.parametrize("case", CASES)
def test_to_dict_is_strict_json(instances, case):
    res = instances[case]
    d = res.to_dict()
    assert isinstance(d, dict)
    text = json.dumps(d, allow_nan=False)
    back = json.loads(text)
    assert back["message"] == res.message
    if "status" in back:
        flat = np.asarray(back["status"], dtype=object).reshape(-1).tolist()
        assert set(flat) <= LABELS
    assert res.to_json() == json.dumps(d, indent=2, allow_nan=False)


@pytest.mark.parametrize("case", CASES)
def test_plot_returns_axes_and_writes_nothing(instances, case, tmp_path, monkeypatch):
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    res = instances[case]
    sig = inspect.signature(type(res).plot)
    assert "ax" in sig.parameters and sig.parameters["ax"].default is None
    monkeypatch.chdir(tmp_path)
    before = set(os.listdir(tmp_path))
    out = res.plot()
    try:
        assert isinstance(out, Axes | Figure), type(out)
        assert set(os.listdir(tmp_path)) == before
        if isinstance(out, Axes):
            # Drawn into the Axes given.
            _, ax = plt.subplots()
            assert res.plot(ax=ax) is ax
    finally:
        plt.close("all")


SAVE_AS = {"WorkspaceResult": "ws.nc", "JointSpaceProfile": "profile.csv", "PointsResult": "p.csv"}


@pytest.mark.parametrize("case", CASES)
def test_save_writes_under_its_path_only(instances, case, tmp_path):
    if case == "WorkspaceResult":
        pytest.importorskip("xarray")
    res = instances[case]
    target = tmp_path / "out" / SAVE_AS.get(case, "result")
    target.parent.mkdir()
    path = Path(res.save(target))
    assert path.exists()
    assert os.listdir(tmp_path) == ["out"]


def test_reachable_is_ok_alias_and_json_keys_kept(instances):
    ik = instances["InverseKinematicsResult"]
    assert ik.ok is ik.reachable
    rec = ik.records()[0]
    for k in ("branch_lengths", "cable_lengths", "drum_angles", "motor_angles", "reachable"):
        assert k in rec
    t = instances["TensionResult"]
    assert t.ok is t.feasible
    assert instances["WorkspaceResult"].ok is instances["WorkspaceResult"].mask
    assert list(t.records()[2]["status"]) and t.records()[2]["ok"] is False


# ------------------------------------------------------------------ public functions

UNITS = {
    "position": "m",
    "positions": "m",
    "step": "m",
    "gamma": "N m",
    "tensions": "N",
    "dt": "s",
    "duration": "s",
    "rate": "Hz",
    "alpha": "rad",
    "rpy": "rad",
    "motor_angles": "rad",
    "drum_angles": "rad",
    "paid_out": "m",
    "characteristic_length": "m",
}
"""Parameters that are physical quantities, with the unit their doc must state."""


UNDOCUMENTED = frozenset(
    (
        "cablekit.simulation.dynamics.cable_state",
        "cablekit.simulation.dynamics.energy",
        "cablekit.simulation.dynamics.pose_from_state",
        "cablekit.simulation.dynamics.rhs",
        "cablekit.simulation.dynamics.state_from_pose",
        "cablekit.simulation.equilibrium.equilibrium_from_motor_angles",
        "cablekit.simulation.equilibrium.potential_energy",
        "cablekit.simulation.errors_model.distribution",
        "cablekit.simulation.simulator.default_step",
        "cablekit.simulation.stiffness.mass_matrix",
        "cablekit.workspace.kernels.complements",
        "cablekit.simulation.simulator.run_simulation",
    )
)
"""Public functions whose Parameters sections are still incomplete (strict xfail: a fixed
one must leave this list). The top-level API (``cablekit.__all__``) is not in it."""

KWARGS_ALLOWED = {
    "cablekit.inputs.yaml_safe.dump_yaml": "passes **options to yaml.dump: to be made explicit",
    "cablekit.budget.argument_names": (
        "a context manager mapping keyword names to the labels errors use (--step for step)"
    ),
}


def _documented(func):
    from numpydoc.docscrape import FunctionDoc

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        doc = FunctionDoc(func)
    out = {}
    for p in doc["Parameters"]:
        for name in p.name.split(","):
            name = name.strip().lstrip("*").strip()
            if name:
                out[name] = (p.type, " ".join(p.desc))
    return out


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_public_function_documents_every_parameter(name, request):
    pytest.importorskip("numpydoc")
    if name in UNDOCUMENTED:
        request.applymarker(pytest.mark.xfail(strict=True, reason="Parameters incomplete"))
    func = FUNCTIONS[name]
    params = [p for p in inspect.signature(func).parameters if p not in ("self", "cls")]
    doc = _documented(func)
    missing = [p for p in params if p not in doc]
    assert not missing, f"{name}: parameters not in its Parameters section: {missing}"
    for p in params:
        typ, desc = doc[p]
        text = f"{typ} {desc}"
        if re.search(r"\barray", typ) and not re.search(r"shape|\(", text):
            pytest.fail(f"{name}: parameter {p!r} is an array without a shape: {typ!r}")
        unit = UNITS.get(p)
        delegated = ":func:" in desc or typ.strip() == "bool"
        if unit is not None and not delegated and f"({unit}" not in text and f"{unit})" not in text:
            pytest.fail(f"{name}: parameter {p!r} does not state its unit ({unit}): {text!r}")


@pytest.mark.parametrize("name", sorted(FUNCTIONS))
def test_public_function_rejects_unknown_keywords(name):
    if name in KWARGS_ALLOWED:
        pytest.skip(KWARGS_ALLOWED[name])
    sig = inspect.signature(FUNCTIONS[name])
    grab = [p.name for p in sig.parameters.values() if p.kind is p.VAR_KEYWORD]
    assert not grab, f"{name} takes **{grab[0]}: unknown keywords would pass silently"
    with pytest.raises(TypeError, match="unexpected keyword"):
        sig.bind_partial(no_such_option=1)


def test_the_top_level_api_is_fully_documented():
    top = {f"{getattr(ck, n).__module__}.{getattr(ck, n).__qualname__}" for n in ck.__all__}
    assert not sorted(top & UNDOCUMENTED)


def test_the_exception_lists_name_public_functions():
    # A renamed or removed function would otherwise stay listed, and its successor would
    # escape the checks unseen.
    stale = sorted((UNDOCUMENTED | set(KWARGS_ALLOWED)) - set(FUNCTIONS))
    assert not stale, f"listed but not a public function: {stale}"


def test_the_walk_found_the_api():
    assert len(FUNCTIONS) > 100 and "cablekit.statics.solve_tensions" in FUNCTIONS
    assert "cablekit.statics.TensionResult" in RESULT_CLASSES
    assert sys.modules["cablekit.results"]
