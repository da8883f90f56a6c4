"""Any grid: steps per axis, numbers of points per axis (linspace), lists of points; the
volume of a grid's points (each point's cell clipped to the grid box), with references
computed by hand here."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

from cablekit.cli import main
from cablekit.errors import BudgetError, InputError, ShapeError
from cablekit.workspace import (
    WorkspaceOptions,
    WorkspaceResult,
    evaluate_points,
    evaluate_workspace,
    make_grid,
)
from cablekit.workspace.grid import grid_from_definition


def _run(capsys, *argv):
    capsys.readouterr()
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _full(grid) -> WorkspaceResult:
    """A result with every grid point inside (a wholly feasible box)."""
    return WorkspaceResult(
        robot="box",
        condition="feasible",
        model="translational",
        method="vertex",
        grid=grid,
        mask=np.ones(grid.shape, bool),
        reason=np.zeros(grid.shape, np.int8),
    )


@pytest.mark.parametrize(
    "kw",
    [{"step": 0.1}, {"step": (0.1, 0.2, 0.05)}, {"points": (51, 31, 23)}, {"points": (2, 7, 4)}],
)
def test_a_wholly_feasible_box_reports_its_own_volume(kw):
    # 5 m x 3 m x 2.2 m = 33 m^3; counting whole cells at 0.1 m gives 51 * 31 * 23 * 1e-3.
    grid = make_grid([0, 5, 0, 3, 0, 2.2], **kw)
    ws = _full(grid)
    assert ws.volume_m3 == pytest.approx(5 * 3 * 2.2, rel=1e-12)
    assert ws.home_component_volume_m3 == pytest.approx(33.0, rel=1e-12)  # one piece
    assert ws.summary()["volume_m3"] == pytest.approx(33.0, rel=1e-12)
    if kw == {"step": 0.1}:
        assert ws.feasible_count * 0.1**3 == pytest.approx(36.363)  # the old count


def test_a_one_layer_box_reports_its_area():
    grid = make_grid([0, 5, 0, 3, 1.0, 1.0], 0.25)
    ws = _full(grid)
    assert ws.area_m2 == pytest.approx(15.0, rel=1e-12) and ws.volume_m3 == 0.0


def test_a_ball_is_measured_within_one_cell_layer():
    # A ball of radius 0.8 m inside a 2 m cube: the estimate is within one cell layer
    # (surface 4 pi r^2 times the step) of 4/3 pi r^3.
    r, h = 0.8, 0.05
    grid = make_grid([-1, 1, -1, 1, -1, 1], h)
    P = grid.all_positions().reshape(grid.shape + (3,))
    inside = np.linalg.norm(P, axis=-1) <= r
    exact = 4.0 / 3.0 * math.pi * r**3
    assert abs(grid.measure(inside) - exact) < 4 * math.pi * r**2 * h
    # The octant x, y, z <= 0 (1 m^3): the grid's faces count half cells, the octant's
    # three inner faces (x = 0, ...) whole ones, half a step beyond: (1 + h / 2)^3.
    corner = (P[..., 0] <= 0) & (P[..., 1] <= 0) & (P[..., 2] <= 0)
    assert grid.measure(corner) == pytest.approx((1 + h / 2) ** 3, rel=1e-12)


def test_linspace_axes_include_both_end_points():
    g = make_grid([-1.9, 1.9, -1.6, 1.6, 0.3, 2.6], points=(7, 5, 3))
    assert g.shape == (7, 5, 3) and g.size == 105
    np.testing.assert_allclose(g.x, np.linspace(-1.9, 1.9, 7), atol=1e-12)
    assert (g.x[0], g.x[-1], g.z[0], g.z[-1]) == (-1.9, 1.9, 0.3, 2.6)
    np.testing.assert_allclose(g.spacing, (3.8 / 6, 3.2 / 4, 2.3 / 2))
    assert g.points == (7, 5, 3) and not g.uniform
    one = make_grid([0, 1, 0, 1, 0.5, 0.5], points=(3, 3, 1))
    assert one.shape == (3, 3, 1) and one.dimension == 2
    assert one.describe() == "3 x 3 x 1 points (end points included)"


def test_steps_per_axis():
    g = make_grid([0, 1, 0, 1, 0, 1], (0.5, 0.25, 0.1))
    assert g.shape == (3, 5, 11) and g.spacing == (0.5, 0.25, 0.1) and g.step == 0.5
    assert g.describe() == "steps 0.5, 0.25, 0.1 m"
    same = make_grid([0, 1, 0, 1, 0, 1], (0.25, 0.25, 0.25))
    assert same.uniform and same.describe() == "step 0.25 m"


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"points": (0, 5, 5)}, r"points: expected whole numbers >= 1 .* got \[0\.0, 5\.0, 5\.0\]"),
        ({"points": (5, 5)}, "points: expected 3 whole numbers"),
        ({"points": (5, 5.5, 5)}, "points: expected whole numbers"),
        ({"points": (1, 5, 5)}, "points: 1 point on x needs xmin == xmax"),
        ({"points": (5, 5, 5), "step": 0.1}, "points: given with step"),
        ({"step": (0.1, 0.1)}, r"step: expected one step or three"),
        ({"step": (0.1, 0.0, 0.1)}, "step: expected positive grid steps"),
    ],
)
def test_bad_grids_name_the_argument(kw, match):
    with pytest.raises(InputError, match=match):
        make_grid([0, 1, 0, 1, 0, 1], **kw)


def test_repeated_points_are_refused():
    with pytest.raises(InputError, match="points: 4 points on z need zmin < zmax"):
        make_grid([0, 1, 0, 1, 1, 1], points=(2, 2, 4))


def test_a_grid_beyond_the_memory_says_points_and_bytes(cdsmg_b):
    with pytest.raises(BudgetError, match=r"points \[2000, 2000, 2000\] over bounds .* gives 8e9 "
                       r"points, [0-9.]+ GiB"):  # fmt: skip
        evaluate_workspace(cdsmg_b, bounds=[0, 1, 0, 1, 1, 2], points=(2000, 2000, 2000))


def test_definitions_rebuild_the_grid():
    for g in (
        make_grid([0, 1, 0, 2, 0, 3], 0.5),
        make_grid([0, 1, 0, 2, 0, 3], (0.5, 0.25, 1.0)),
        make_grid([0, 1, 0, 2, 0, 3], points=(3, 4, 5)),
    ):
        h = grid_from_definition(json.loads(json.dumps(g.definition())))
        for a, b in zip(g.axes, h.axes, strict=True):
            np.testing.assert_array_equal(a, b)
        assert h.spacing == g.spacing and h.points == g.points


def test_linspace_and_per_axis_grids_round_trip_through_files(cdsmg_b, tmp_path):
    pytest.importorskip("xarray")
    for kw in ({"points": (5, 4, 3)}, {"step": (0.4, 0.5, 0.6)}):
        ws = evaluate_workspace(cdsmg_b, bounds=[-1, 1, -1, 1, 0.8, 2.0], **kw)
        path = ws.save(tmp_path / f"w{len(kw['points' if 'points' in kw else 'step'])}.nc")
        back = WorkspaceResult.load(path)
        for a, b in zip(ws.grid.axes, back.grid.axes, strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(back.mask, ws.mask)
        assert back.volume_m3 == pytest.approx(ws.volume_m3)
        path.unlink()


def test_a_box_inside_the_cdsmg_workspace_reports_its_volume(cdsmg_b):
    # A 0.4 m cube around the home pose lies inside cdsmg-b's WFW (docs/workspace.md):
    # its volume is 0.4^3 = 0.064 m^3 at any step.
    for kw in ({"step": 0.1}, {"points": (3, 5, 9)}):
        ws = evaluate_workspace(cdsmg_b, bounds=[-0.2, 0.2, -0.2, 0.2, 1.2, 1.6], **kw)
        assert ws.mask.all()
        assert ws.volume_m3 == pytest.approx(0.4**3, rel=1e-12)
        assert ws.home_component_volume_m3 == pytest.approx(0.4**3, rel=1e-12)


def test_points_agree_with_the_grid(cdsmg_b):
    ws = evaluate_workspace(cdsmg_b, points=(6, 5, 4))
    pts = evaluate_points(cdsmg_b, ws.grid.all_positions())
    np.testing.assert_array_equal(pts.mask, ws.mask.ravel())
    np.testing.assert_array_equal(pts.reason, ws.reason.ravel())
    np.testing.assert_allclose(pts.margin, ws.margin.ravel(), rtol=1e-6)
    d = pts.to_dict()
    assert d["feasible_count"] == ws.feasible_count and len(d["status"]) == ws.grid.size
    assert "volume_m3" not in d  # a list of points has no volume
    quick = evaluate_points(
        cdsmg_b, ws.grid.all_positions()[:7], options=WorkspaceOptions(margins=False)
    )
    assert quick.margin is None and quick.tension_margin.shape == (7,)


@pytest.mark.parametrize(
    ("positions", "error", "match"),
    [
        (np.zeros((0, 3)), InputError, "positions: expected at least one position"),
        (np.zeros((4, 2)), ShapeError, r"positions: expected shape \(N, 3\)"),
        ([[0, 0, 1], [0, np.nan, 1]], InputError, r"positions: .* in row 2"),
    ],
)
def test_bad_positions(cdsmg_b, positions, error, match):
    with pytest.raises(error, match=match):
        evaluate_points(cdsmg_b, positions)


def test_cli_grids(capsys):
    code, out, _ = _run(capsys, "workspace", "cdsmg-b", "--points", 5, 4, 3, "--json", "-q")
    assert code == 0
    d = json.loads(out)
    assert d["shape"] == [5, 4, 3] and d["points"] == [5, 4, 3]
    code, out, _ = _run(capsys, "workspace", "cdsmg-b", "--step", 0.4, 0.5, 0.3, "--json", "-q")
    assert code == 0 and json.loads(out)["spacing"] == [0.4, 0.5, 0.3]
    code, out, _ = _run(capsys, "workspace", "cdsmg-b", "--step", 0.4, 0.5, 0.3, "-q")
    assert code == 0 and "steps 0.4, 0.5, 0.3 m" in out


def test_cli_positions(capsys, tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("x,y,z\n0,0,1.4\n0,0,0.3\n3,0,1\n")
    code, out, _ = _run(capsys, "workspace", "cdsmg-b", "--positions", f, "--json")
    assert code == 0
    d = json.loads(out)
    assert d["total_count"] == 3 and d["ok"][0] is True and d["status"][2] != "ok"
    assert d["positions"][0] == [0, 0, 1.4]
    code, out, _ = _run(capsys, "workspace", "cdsmg-b", "--positions", f)
    assert code == 0 and "of 3 positions inside" in out


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("x,y,z\n0,nan,1\n", r"--positions: .*line 2, column 'y': expected a finite number"),
        ("x,y\n0,1\n", r"--positions: .*missing column"),
        ("x,y,z,w\n0,1,1,1\n", r"--positions: .*unknown column 'w'"),
        ("x,y,z\n", r"--positions: .*no data rows"),
        ("x,y,z\n0,a,1\n", r"--positions: .*not a number"),
    ],
)
def test_cli_bad_points_files(capsys, tmp_path, text, match):
    f = tmp_path / "p.csv"
    f.write_text(text)
    code, out, err = _run(capsys, "workspace", "cdsmg-b", "--positions", f)
    assert code == 1 and out == ""
    assert len(err.strip().splitlines()) == 1 and re.search(match, err)


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--points", 0, 5, 5], r"error: --points: expected whole numbers >= 1"),
        (["--points", 5, 5, 5, "--step", 0.1], r"error: --points: given with --step"),
        (["--step", 0.1, 0.2], r"error: --step: expected 1 step or 3"),
        (["--step", 1e-4], r"error: --step 0\.0001 over .* gives 2\.8e13 points, [0-9.]+ TiB"),
        (["--points", 5000, 5000, 5000], r"error: --points \[5000, 5000, 5000\] over .* GiB"),
    ],
)
def test_cli_bad_grids_write_nothing(capsys, tmp_path, argv, match):
    out_path = tmp_path / "w.zarr"
    code, out, err = _run(capsys, "workspace", "cdsmg-b", *argv, "--out", out_path)
    assert code == 1 and out == ""
    assert len(err.strip().splitlines()) == 1 and re.search(match, err)
    assert not out_path.exists() and list(tmp_path.iterdir()) == []


def test_cli_positions_refuse_grid_options(capsys, tmp_path):
    f = tmp_path / "p.csv"
    f.write_text("x,y,z\n0,0,1.4\n")
    code, _, err = _run(capsys, "workspace", "cdsmg-b", "--positions", f, "--step", 0.2)
    assert code == 1 and "--positions: evaluates a list of points; --step apply" in err


@pytest.mark.parametrize("robot", ["cdsmg-a", "cdsmg-b"])
def test_read_only_positions_use_the_compiled_kernel_already_there(robot):
    # A frozen result's positions are read-only: Numba would type them apart and compile
    # the whole kernel again. The same verdicts, and no new specialisation.
    from cablekit import load_robot
    from cablekit.workspace import kernels

    def compiled():
        return len(kernels.square_kernel.signatures) + len(kernels.hyperplane_kernel.signatures)

    r = load_robot(robot)
    P = np.array([[0.0, 0.0, 1.0], [0.1, -0.1, 1.2], [5.0, 5.0, 5.0]])
    writable = evaluate_points(r, P)
    before = compiled()
    frozen = P.copy()
    frozen.flags.writeable = False
    read_only = evaluate_points(r, frozen)
    assert compiled() == before
    np.testing.assert_array_equal(read_only.reason, writable.reason)
