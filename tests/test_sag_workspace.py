"""The grid workspace with sagging cables: evaluate_workspace / evaluate_points /
``cablekit workspace`` with ``cable_model`` and ``sag_solve``, against the test at
positions (sag_feasibility), the straight kernels and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
from cablekit.errors import InputError
from cablekit.kernels.status import Status
from cablekit.sag import cable_statics
from cablekit.workspace import (
    WorkspaceOptions,
    WorkspaceResult,
    WrenchSet,
    build_problem,
    evaluate_points,
    evaluate_positions,
    evaluate_workspace,
)
from cablekit.workspace.sag import sag_feasibility

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"
IPANEMA = EXAMPLES / "ipanema-8.yaml"


@pytest.fixture(scope="module")
def ipanema():
    return ck.load_robot(IPANEMA)


def _positions(ws: WorkspaceResult) -> np.ndarray:
    return np.stack(np.meshgrid(ws.x, ws.y, ws.z, indexing="ij"), -1).reshape(-1, 3)


def _codes(status) -> np.ndarray:
    return np.array([int(Status.from_label(s)) for s in status], dtype=np.int8)


@pytest.mark.parametrize(
    ("solve", "step", "half"),
    [
        ("approximate", 1.0, None),
        # Two fixed points per wrench vertex and position (about 15 s).
        pytest.param("exact", 2.0, [0.0, 0.0, 60.0, 0.0, 0.0, 0.0], marks=pytest.mark.slow),
    ],
)
def test_grid_equals_the_test_at_positions(ipanema, solve, step, half):
    # The grid, in chunks of 24 points (several chunks and a ragged last one), against
    # sag_feasibility at the same positions: the same verdict and the same tension margin
    # at every point (float32 in the grid).
    box = None if half is None else np.array([-np.array(half), half])
    ws = evaluate_workspace(
        ipanema, step=step, sag_solve=solve, wrench_box=box, chunk_points=24, progress=False
    )
    assert ws.grid.n_chunks > 2
    assert (ws.cable_model, ws.sag_solve, ws.method) == ("catenary", solve, f"catenary-{solve}")
    ref = sag_feasibility(ipanema, _positions(ws), solve=solve, wrench_box=half)
    np.testing.assert_array_equal(ws.reason.reshape(-1), _codes(ref.status))
    assert ws.mask.any() and not ws.mask.all()
    ok = ref.feasible
    np.testing.assert_allclose(
        ws.tension_margin.reshape(-1)[ok], ref.tension_margin[ok], rtol=1e-6, atol=1e-3
    )
    assert np.all(np.isneginf(ws.tension_margin.reshape(-1)[~ok]))
    # What sag does not define is left out, and the result says so.
    assert ws.margin is None and ws.force_margin is None and ws.condition_number is None
    s = ws.to_dict()
    assert s["cable_model"] == "catenary" and s["sag_solve"] == solve
    assert s["settings"]["not_computed"] == [
        "margin",
        "force_margin",
        "moment_margin",
        "condition_number",
    ]
    assert s["volume_m3"] == pytest.approx(ws.grid.measure(ws.mask))


def test_exact_tension_margin_is_the_largest_margin_fixed_point(ipanema):
    # At one feasible position, independently: the fixed point of the largest-margin
    # distribution, the least distance of its exit tensions to the limits.
    p = np.array([[1.0, 1.0, 2.5]])
    res = sag_feasibility(ipanema, p, solve="exact")
    st = cable_statics(ipanema, p[0], method="max-margin")
    lo, hi = ipanema.tension_limits.T
    t = st.exit_tensions
    assert res.feasible[0] and st.status == "ok"
    assert res.tension_margin[0] == pytest.approx(np.minimum(t - lo, hi - t).min(), abs=1e-9)
    # A margin larger than any the minimum-norm tensions leave (those sit at the 50 N floor).
    assert res.tension_margin[0] > 100.0


def test_straight_cables_reproduce_the_straight_grid_exactly(ipanema):
    # cable_model='straight' on a robot whose file says catenary, the same robot with a
    # straight file and the default, and the compiled kernels called directly at the grid's
    # positions: the same arrays to the bit. Elastic cables have the straight directions
    # and one tension along each cable: the same workspace, under their own name.
    straight_file = ipanema.replace(cable_model="straight")
    kw = dict(step=1.0, margins=True, condition_number=True, progress=False)
    a = evaluate_workspace(ipanema, cable_model="straight", **kw)
    b = evaluate_workspace(straight_file, **kw)
    c = evaluate_workspace(ipanema, cable_model="elastic", **kw)
    direct = evaluate_positions(build_problem(ipanema), _positions(a), margins=True)
    for name in ("reason", "margin", "force_margin", "moment_margin", "tension_margin"):
        va = getattr(a, name)
        np.testing.assert_array_equal(va, getattr(b, name))
        np.testing.assert_array_equal(va, getattr(c, name))
        np.testing.assert_array_equal(va.reshape(-1), direct[name].astype(va.dtype))
    np.testing.assert_array_equal(a.condition_number, c.condition_number)
    assert (a.cable_model, a.sag_solve, a.method) == ("straight", None, "hyperplane-shifting")
    assert (c.cable_model, c.sag_solve) == ("elastic", None)
    assert a.message == b.message and "cables" not in a.message
    # The sag shrinks the workspace of this robot (454 -> 450 points at 1 m).
    cat = evaluate_workspace(ipanema, step=1.0, progress=False)
    assert (a.feasible_count, cat.feasible_count) == (454, 450)
    assert not np.any(cat.mask & ~a.mask)


def test_a_built_in_robot_keeps_its_grid(tmp_path):
    # cdsmg-b (straight cables, a loop: the pulley moments of the paper's wrench set).
    robot = ck.load_robot("cdsmg-b")
    a = evaluate_workspace(robot, step=0.5, progress=False)
    b = evaluate_workspace(robot, step=0.5, cable_model="straight", progress=False)
    np.testing.assert_array_equal(a.reason, b.reason)
    np.testing.assert_array_equal(a.tension_margin, b.tension_margin)
    assert a.home_feasible and a.cable_model == "straight"


def test_points_and_rotations(ipanema):
    # evaluate_points takes the cable model the same way; a set of orientations keeps a
    # position when it is inside for each.
    P = np.array([[0.0, 0.0, 2.5], [5.0, 3.0, 1.2], [-6.0, -4.0, 1.0], [2.0, -1.0, 3.5]])
    pts = evaluate_points(ipanema, P)
    ref = sag_feasibility(ipanema, P)
    np.testing.assert_array_equal(pts.reason, _codes(ref.status))
    assert (pts.cable_model, pts.sag_solve, pts.margin) == ("catenary", "approximate", None)
    assert pts.to_dict()["cable_model"] == "catenary" and "catenary" in pts.message
    Rs = [np.eye(3), ck.spatial.rotation_from_rpy([0.0, 0.0, 0.3])]
    both = evaluate_points(ipanema, P, rotations=Rs)
    each = [sag_feasibility(ipanema, P, rotation=R) for R in Rs]
    np.testing.assert_array_equal(both.mask, each[0].feasible & each[1].feasible)
    first_bad = np.where(each[0].feasible, _codes(each[1].status), _codes(each[0].status))
    np.testing.assert_array_equal(both.reason, first_bad)


def test_store_records_the_cable_model(ipanema, tmp_path):
    pytest.importorskip("zarr")
    counted = []

    class Bar:
        def __init__(self, total):
            counted.append(total)

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return None

        def advance(self, n):
            counted.append(-n)

    out = tmp_path / "ws.zarr"
    ws = evaluate_workspace(ipanema, step=2.0, store=out, chunk_points=20, progress=Bar)
    assert counted[0] == ws.total_count == -sum(counted[1:])
    back = WorkspaceResult.load(out)
    assert (back.cable_model, back.sag_solve, back.method) == (
        "catenary",
        "approximate",
        "catenary-approximate",
    )
    np.testing.assert_array_equal(back.reason, ws.reason)
    np.testing.assert_array_equal(back.tension_margin, ws.tension_margin)
    import xarray as xr

    meta = json.loads(xr.open_zarr(str(out), consolidated=False).attrs["cablekit_workspace"])
    assert meta["cable_model"] == "catenary" and meta["sag_solve"] == "approximate"
    # Another test is another store: resuming it with the exact solve is refused.
    with pytest.raises(InputError):
        evaluate_workspace(ipanema, step=2.0, store=out, sag_solve="exact", chunk_points=20)


def test_cli_workspace_with_sag(tmp_path, capsys):
    from cablekit.cli import main

    path = str(IPANEMA)
    assert main(["workspace", path, "--step", "2", "--json", "-q"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["cable_model"], out["sag_solve"]) == ("catenary", "approximate")
    ref = evaluate_workspace(ck.load_robot(IPANEMA), step=2.0, progress=False)
    assert out["feasible_count"] == ref.feasible_count == 60
    assert main(["workspace", path, "--step", "2", "--sag-solve", "exact", "-q"]) == 0
    text = capsys.readouterr().out
    assert "catenary cables (exact test with sag)" in text and "60 of 70 points" in text
    assert main(["workspace", path, "--step", "2", "--cable-model", "straight", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert (out["cable_model"], out["sag_solve"], out["feasible_count"]) == ("straight", None, 64)
    csv = tmp_path / "p.csv"
    csv.write_text("x,y,z\n0,0,2.5\n-6,-4,1\n")
    assert main(["workspace", path, "--positions", str(csv), "--sag-solve", "exact", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == ["ok", "tension-limits"] and out["sag_solve"] == "exact"


@pytest.mark.parametrize(
    ("argv", "start"),
    [
        (["--sag-solve", "fast"], "error: --sag-solve: expected one of ['approximate', 'exact']"),
        (["--cable-model", "rope"], "error: --cable-model: expected one of ['straight', "),
        (
            ["--cable-model", "straight", "--sag-solve", "exact"],
            "error: --sag-solve: applies to cable_model 'catenary', got 'exact' with 'straight'",
        ),
        (["--condition", "closure"], "error: condition: 'closure' (the unit tension box)"),
        (
            ["--interference"],
            "error: --interference: tests straight cable segments, not sagging ones (the "
            "robot file's statics.cable_model 'catenary')",
        ),
        (
            ["--interference", "--cable-model", "catenary", "--robot", "large-8-pulleys"],
            "error: --interference: tests straight cable segments, not sagging ones "
            "(--cable-model 'catenary')",
        ),
        (["--no-gravity"], "error: --no-gravity: sagging cables"),
        (["compare", "--sag-solve", "exact"], "error: compare: --sag-solve applies to a single"),
    ],
)
def test_cli_bad_options_are_one_line(capsys, argv, start):
    from cablekit.cli import main

    # The catenary comes from ipanema-8's file, or from the option on a straight-file robot.
    robot = str(IPANEMA)
    if "--robot" in argv:
        i = argv.index("--robot")
        robot, argv = str(IPANEMA.parent / f"{argv[i + 1]}.yaml"), argv[:i] + argv[i + 2 :]
    if argv[0] == "compare":
        args = ["workspace", "compare", robot, *argv[1:]]
    else:
        args = ["workspace", robot, "--step", "2", *argv]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert err.startswith(start) and err.count("\n") == 1, err


def test_bad_options_in_the_library(ipanema, tmp_path):
    with pytest.raises(InputError, match=r"^sag_solve: expected one of \['approximate', 'exact'\]"):
        WorkspaceOptions(sag_solve="newton")
    with pytest.raises(InputError, match=r"^cable_model: expected one of"):
        WorkspaceOptions(cable_model=3)
    with pytest.raises(InputError, match="^condition_number: the condition number of W"):
        evaluate_workspace(ipanema, step=2.0, condition_number=True)
    with pytest.raises(InputError, match="^sag_solve: applies to cable_model 'catenary'"):
        evaluate_points(
            ck.load_robot("cdsmg-b"), [[0.0, 0.0, 1.2]], options=WorkspaceOptions(sag_solve="exact")
        )
    # A catenary needs the cables' stiffness: the robot's own check, naming the field.
    text = IPANEMA.read_text().replace("  stiffness: 1.0e6\n", "")
    (tmp_path / "soft.yaml").write_text(text.replace("statics: {cable_model: catenary}\n", ""))
    soft = ck.load_robot(tmp_path / "soft.yaml")
    with pytest.raises(InputError, match="^cable_model: 'catenary' needs the cables' stiffness"):
        evaluate_workspace(soft, step=2.0, cable_model="catenary")
    with pytest.raises(InputError, match="options: given together with sag_solve"):
        evaluate_workspace(ipanema, step=2.0, options=WorkspaceOptions(), sag_solve="exact")
    # A wrench set of the straight problem is checked first, as for straight cables.
    with pytest.raises(InputError, match="^gamma: ipanema-8 has no pulley"):
        evaluate_workspace(ipanema, step=2.0, gamma=[-0.5, 0.5])
    assert isinstance(WrenchSet(), WrenchSet)
