"""Grids, workspace metrics, interference and the result object."""

from __future__ import annotations

import numpy as np
import pytest

import cablekit as ck
from cablekit.errors import InputError, ShapeError
from cablekit.workspace import (
    evaluate_workspace,
    interference,
    make_grid,
    orientation_lock_rank,
)
from cablekit.workspace.interference import segment_distance
from cablekit.workspace.metrics import home_component


def test_default_grid_of_the_design():
    g = make_grid([-1.9, 1.9, -1.6, 1.6, 0.3, 2.6], 0.1)
    assert g.shape == (39, 33, 24) and g.size == 30888  # design section 8
    assert g.x[0] == -1.9 and g.x[-1] == 1.9 and g.z[-1] == 2.6
    np.testing.assert_allclose(np.diff(g.x), 0.1, atol=1e-12)


@pytest.mark.parametrize(
    ("lo", "hi", "step", "n"),
    [
        (0.0, 0.3, 0.1, 4),
        (0.0, 0.35, 0.1, 4),
        (0.3, 2.6, 0.1, 24),
        (0.0, 0.0, 0.1, 1),
        (-1.0, 1.0, 0.7, 3),
        (0.0, 1.0, 1e-3, 1001),
    ],
)
def test_point_counts_without_round_off(lo, hi, step, n):
    g = make_grid([lo, hi, 0, 0, 0, 0], step)
    assert len(g.x) == n
    assert g.x[-1] <= hi + 1e-12


def test_chunks_cover_the_grid_once():
    g = make_grid([-1.9, 1.9, -1.6, 1.6, 0.3, 2.6], 0.1, chunk_points=5000)
    seen = np.zeros(g.shape, int)
    for k in range(g.n_chunks):
        sl = g.chunk_slices(k)
        seen[sl] += 1
        P = g.chunk_positions(k)
        np.testing.assert_allclose(P[0], [g.x[sl[0]][0], g.y[sl[1]][0], g.z[0]])
        assert len(P) == seen[sl].size <= 5000
    assert (seen == 1).all() and g.n_chunks > 1
    big = make_grid([0, 1, 0, 1, 0, 1], 0.001, chunk_points=100_000)  # ny * nz > chunk
    assert big.chunk_shape[0] == 1 and big.chunk_shape[1] * big.chunk_shape[2] <= 100_000


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"bounds": [1, 0, 0, 1, 0, 1]}, "bounds: x range is inverted"),
        ({"bounds": [0, 1, 0, 1, 2, 1]}, "bounds: z range is inverted"),
        ({"bounds": [0, 1, 0, 1]}, "bounds: expected 6 numbers"),
        ({"bounds": []}, "bounds: expected 6 numbers"),
        ({"bounds": [0, np.nan, 0, 1, 0, 1]}, "bounds: expected finite"),
        ({"bounds": [0, 1, 0, 1, 0, 1], "step": 0}, "step: expected a positive"),
        ({"bounds": [0, 1, 0, 1, 0, 1], "step": -0.1}, "step: expected a positive"),
        ({"bounds": [0, 1, 0, 1, 0, 1], "step": np.nan}, "step: expected a positive"),
        ({"bounds": "abc"}, "bounds"),
    ],
)
def test_bad_grids(kw, match):
    with pytest.raises(InputError, match=match):
        make_grid(kw.pop("bounds"), **kw)


@pytest.mark.parametrize("chunk_points", [0, -5, 2.5, float("nan"), True, "many"])
def test_bad_chunk_points(chunk_points):
    with pytest.raises(InputError, match="chunk_points: expected a positive integer"):
        make_grid([0, 1, 0, 1, 0, 1], 0.5, chunk_points=chunk_points)
    assert make_grid([0, 1, 0, 1, 0, 1], 0.5, chunk_points=np.int64(4)).chunk_shape == (1, 1, 3)


def test_bad_orientations(cdsmg_b):
    with pytest.raises(InputError, match="rotation"):
        evaluate_workspace(cdsmg_b, step=0.5, rotation=np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(InputError, match="rpy"):
        evaluate_workspace(cdsmg_b, step=0.5, rpy=[np.nan, 0, 0])
    with pytest.raises(InputError, match="robot"):
        evaluate_workspace("cdsmg-b")
    with pytest.raises(ShapeError, match=r"rotation: expected shape \(3, 3\)"):
        evaluate_workspace(cdsmg_b, step=0.5, rotation=np.eye(2))
    with pytest.raises(InputError, match="rotations"):
        evaluate_workspace(cdsmg_b, step=0.5, rotations=np.eye(3))
    with pytest.raises(InputError, match="one of rotation, rotations or rpy"):
        evaluate_workspace(cdsmg_b, step=0.5, rotation=np.eye(3), rpy=[0, 0, 0])


def test_loads_only_with_the_feasible_condition(cdsmg_b):
    """static balances the weight alone and closure the origin: a load given with them
    would be ignored, so it is an error naming it."""
    box = np.array([[-1.0, 0, 0, 0, 0, 0], [1.0, 0, 0, 0, 0, 0]])
    for condition in ("static", "closure"):
        for kw, name in (
            ({"gamma": [-0.5, 0.5]}, "gamma"),
            ({"wrench_box": box}, "wrench_box"),
            ({"wrench_vertices": box}, "wrench_vertices"),
        ):
            with pytest.raises(InputError, match=f"{name}: applies to condition 'feasible'"):
                evaluate_workspace(cdsmg_b, step=0.5, condition=condition, **kw)
    with pytest.raises(InputError, match="grid: given with bounds"):
        evaluate_workspace(cdsmg_b, grid=make_grid([0, 1, 0, 1, 1, 2], 0.5), bounds=[0] * 6)
    with pytest.raises(InputError, match="grid: expected a Grid"):
        evaluate_workspace(cdsmg_b, grid=[0, 1, 0, 1, 1, 2])
    with pytest.raises(InputError, match="scheduler or client"):
        evaluate_workspace(cdsmg_b, step=0.5, scheduler="local:1", client=object())


def test_orientation_sets_intersect():
    from test_workspace_robots import spatial8

    robot = spatial8()
    a = evaluate_workspace(robot, step=0.25)
    b = evaluate_workspace(robot, step=0.25, rpy=[0.0, 0.0, 0.3])
    both = evaluate_workspace(robot, step=0.25, rpy=[[0.0, 0.0, 0.0], [0.0, 0.0, 0.3]])
    np.testing.assert_array_equal(both.mask, a.mask & b.mask)
    np.testing.assert_allclose(both.margin, np.minimum(a.margin, b.margin))
    assert b.feasible_count != a.feasible_count


def test_result_metrics(cdsmg_b):
    ws = evaluate_workspace(cdsmg_b, step=0.2)
    s = ws.summary()
    assert s["feasible_count"] == int(ws.mask.sum()) > 0
    assert s["total_count"] == ws.grid.size
    # Each point stands for its 0.2 m cell clipped to the grid box: half a cell on a face,
    # a quarter on an edge, an eighth on a corner.
    ends = sum(
        np.isin(idx, (0, n - 1)) for idx, n in zip(np.nonzero(ws.mask), ws.grid.shape, strict=True)
    )
    assert np.isclose(s["volume_m3"], float(np.sum(0.2**3 / 2.0**ends)))
    assert s["home_feasible"]
    bb = np.asarray(s["extents"])
    inside = ws.grid.all_positions()[ws.mask.ravel()]
    np.testing.assert_allclose(bb, np.stack([inside.min(0), inside.max(0)], axis=1))
    assert sum(s["reasons"].values()) == ws.grid.size
    # Margin > 0 exactly inside (feasible: tension margin >= -1e-9).
    assert np.all(ws.margin[ws.mask] >= -1e-6) and np.all(ws.margin[~ws.mask] < 1e-6)


def test_home_component_is_connected_part():
    mask = np.zeros((5, 5, 1), bool)
    mask[0:2, 0:2] = True
    mask[4, 4] = True
    comp = home_component(mask, (0, 0, 0))
    assert comp.sum() == 4 and not comp[4, 4, 0]
    assert not home_component(mask, (3, 3, 0)).any()
    assert not home_component(mask, None).any()


def test_orientation_lock_rank(cdsmg_a, cdsmg_b, cdsmg_c):
    P = np.array([[0.0, 0.0, 1.2], [0.5, -0.3, 0.8], [-1.0, 1.0, 2.0]])
    assert orientation_lock_rank(cdsmg_b, P).tolist() == [3, 3, 3]
    assert orientation_lock_rank(cdsmg_c, P).tolist() == [3, 3, 3]
    assert orientation_lock_rank(cdsmg_a, P).tolist() == [1, 1, 1]
    # All parallelogram cables parallel (exits straight above the anchors): yaw is free.
    a = cdsmg_b.exit_points.copy()
    a[:, :2] = cdsmg_b.anchors[:, :2]
    vertical = cdsmg_b.replace(exit_points=a)
    assert orientation_lock_rank(vertical, [[0.0, 0.0, 1.0]]).tolist() == [2]
    from test_workspace_robots import spatial8

    with pytest.raises(InputError, match="parallelograms"):
        orientation_lock_rank(spatial8(), P)
    with pytest.raises(ShapeError, match="positions"):
        orientation_lock_rank(cdsmg_b, [0.0, 0.0, 1.2, 0.0])
    assert orientation_lock_rank(cdsmg_b, [0.0, 0.0, 1.2]).tolist() == [3]
    # Side 4 of zero length (the platform on its exit point): no direction, no exception;
    # there every cable is horizontal (anchors at the exits' height): rank 1.
    p4 = cdsmg_b.exit_points[3] - cdsmg_b.anchors[3]
    assert orientation_lock_rank(cdsmg_b, p4[None]).tolist() == [1]


def test_orientation_lock_rank_is_the_design_formula(cdsmg_b, rng):
    """Design section 4, written out with the branch numbers: rank of
    [(b_3 - b_12) x u_12; (b_5 - b_4) x u_4; (b_7 - b_6) x u_6] (numpy.linalg.matrix_rank)."""
    a, b = cdsmg_b.exit_points, cdsmg_b.anchors
    P = rng.uniform([-1.9, -1.6, 0.3], [1.9, 1.6, 2.6], size=(30, 3))
    P[0] = [0.0, 0.0, 2.9]  # every cable horizontal: rank 1
    expect = []
    for p in P:

        def u(i, p=p):
            v = p + b[i] - a[i]
            return v / np.linalg.norm(v)

        b12, a12 = b[:2].mean(0), a[:2].mean(0)
        v12 = p + b12 - a12
        M = np.array(
            [
                np.cross(b[2] - b12, v12 / np.linalg.norm(v12)),
                np.cross(b[4] - b[3], u(3)),
                np.cross(b[6] - b[5], u(5)),
            ]
        )
        expect.append(np.linalg.matrix_rank(M, tol=1e-6 * np.linalg.norm(M, 2)))
    got = orientation_lock_rank(cdsmg_b, P)
    assert got.tolist() == expect and expect[0] == 1 and set(expect[1:]) == {3}
    with pytest.raises(InputError, match="positions: expected finite"):
        orientation_lock_rank(cdsmg_b, [[0.0, np.nan, 1.2]])


def test_segment_distance_hand_cases():
    z = np.zeros(3)
    # Crossing skew segments 0.3 apart.
    d = segment_distance([-1, 0, 0], [1, 0, 0], [0, -1, 0.3], [0, 1, 0.3])
    assert np.isclose(d, 0.3)
    # Parallel, overlapping.
    assert np.isclose(segment_distance(z, [1, 0, 0], [0.5, 0.2, 0], [2, 0.2, 0]), 0.2)
    # Parallel, disjoint along the line: end to end.
    assert np.isclose(segment_distance(z, [1, 0, 0], [2, 0.0, 0], [3, 0, 0]), 1.0)
    # Closest points at an end of one segment.
    assert np.isclose(segment_distance(z, [1, 0, 0], [2, 1, 0], [2, -1, 0]), 1.0)
    # Against brute force on random segments.
    rng = np.random.default_rng(5)
    for _ in range(50):
        p0, p1, q0, q1 = rng.normal(size=(4, 3))
        t = np.linspace(0, 1, 401)
        a = p0 + t[:, None] * (p1 - p0)
        b = q0 + t[:, None] * (q1 - q0)
        brute = np.linalg.norm(a[:, None] - b[None], axis=-1).min()
        assert segment_distance(p0, p1, q0, q1) <= brute + 1e-12
        assert segment_distance(p0, p1, q0, q1) > brute - 2e-2


def test_two_cable_interference_hand_computed():
    """Two skew cables, diameters 0.02 m. At p = 0, cable a runs along the x axis and
    cable b from (0, -1, h) to (0, 2, 0.005) in the plane x = 0. Their distance is that of
    two skew lines, |(0, -1, h) . n| / |n| with n = (1, 0, 0) x (0, 3, 0.005 - h)."""
    from test_workspace_robots import robot_from_text

    text = """
name: crossing
platform: {motion: spatial, mass: 1.0, inertia: [0.01, 0.01, 0.01]}
home: {position: [0.0, 0.0, 0.0]}
cable_defaults: {tension_limits: [1.0, 100.0], stiffness: 1.0e4, drum_radius: 0.02,
                 diameter: 0.02}
cables:
  - {name: a, exit: [-1.0, 0.0, 0.0], anchor: [2.0, 0.0, 0.0]}
  - {name: b, exit: [0.0, -1.0, 0.0], anchor: [0.0, 2.0, 0.005]}
  # Four cables far above the two (z >= 1) so that statics has the 6 it needs.
  - {name: c, exit: [1.0, 1.0, 3.0], anchor: [0.1, 0.1, 1.0]}
  - {name: d, exit: [-1.0, 1.0, 3.0], anchor: [-0.1, 0.3, 1.0]}
  - {name: e, exit: [-1.0, -1.0, 3.0], anchor: [-0.3, -0.1, 1.0]}
  - {name: f, exit: [1.0, -1.0, 3.0], anchor: [0.1, -0.1, 1.2]}
"""
    robot = robot_from_text(text)

    def expected(h):
        n = np.array([0.0, -(0.005 - h), 3.0])
        return abs(np.array([0.0, -1.0, h]) @ n) / np.linalg.norm(n)

    assert np.isclose(expected(0.0), 0.005 / np.sqrt(9 + 0.005**2))
    it = interference(robot, [[0.0, 0.0, 0.0]])
    assert it.cable_cable.tolist() == [True] and expected(0.0) < 0.02
    assert it.colliding_pairs(0) == [("a", "b")]
    a = robot.exit_points.copy()
    a[1, 2] = 0.09
    d = segment_distance(a[0], [2.0, 0, 0], a[1], [0, 2.0, 0.005])
    np.testing.assert_allclose(d, expected(0.09), rtol=1e-12)  # 0.0616 m
    far = interference(robot.replace(exit_points=a), [[0.0, 0.0, 0.0]])
    assert far.cable_cable.tolist() == [False] and far.colliding_pairs(0) == []
    assert not it.cable_platform.any()  # no platform box: no cable-platform check


def test_cable_platform_interference(cdsmg_b, cdsmg_c):
    """Arrangement c anchors 5 and 7 on the bottom plane: those cables rise through the box."""
    P = np.array([[0.0, 0.0, 1.2], [0.5, 0.5, 1.0]])
    it = interference(cdsmg_c, P)
    assert it.cable_platform.all()
    assert it.platform_branches(0) == ["5", "7"]
    assert not interference(cdsmg_b, P).cable_platform.any()
    # Anchor 5 moved to the edge so that the cable leaves outwards: no interference.
    b = cdsmg_c.anchors.copy()
    b[4] = [0.25, -0.10, -0.10]
    b[6] = [-0.25, -0.10, -0.10]
    assert not interference(cdsmg_c.replace(anchors=b), P[:1]).cable_platform.any()


def test_interference_in_workspace(cdsmg_c):
    ws = evaluate_workspace(cdsmg_c, step=0.3, check_interference=True)
    assert ws.cable_pairs is not None and ws.platform_branches.all()
    ex = evaluate_workspace(cdsmg_c, step=0.3, exclude_interference=True)
    assert not ex.mask.any() and (ex.reason[ws.mask] == 4).all()


def test_plot_slices(cdsmg_b):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ws = evaluate_workspace(cdsmg_b, step=0.3)
    fig = ws.plot()
    assert len(fig.axes) == 2
    # A mask has a legend, and the slices say they go through the home position.
    labels = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    assert labels == ["in the workspace", "outside"]
    assert fig.axes[0].get_title().endswith("(home)")
    fig2 = ws.plot(field="margin", z=1.0)
    assert len(fig2.axes) == 3  # two slices and one colour bar: one scale for both
    assert fig2.axes[2].get_ylabel() == "margin (N)"
    assert not fig2.axes[0].get_title().endswith("(home)")
    lims = {tuple(a.get_images()[0].get_clim()) for a in fig2.axes[:2]}
    assert len(lims) == 1
    with pytest.raises(InputError, match="field"):
        ws.plot(field="nope")
    plt.close("all")


def test_condition_number_field(cdsmg_b):
    ws = evaluate_workspace(cdsmg_b, step=0.4, condition_number=True)
    P = ws.grid.all_positions()
    W = ck.wrench_matrix(cdsmg_b, P)
    np.testing.assert_allclose(
        ws.condition_number.ravel(), np.linalg.cond(W).astype(np.float32), rtol=1e-5
    )


def test_progress_bar_runs(cdsmg_b, capsys):
    ws = evaluate_workspace(cdsmg_b, step=0.3, progress=True, chunk_points=200)
    assert ws.grid.n_chunks > 1 and ws.feasible_count > 0
    assert capsys.readouterr().out == ""  # the bar goes to stderr


def test_lock_rank_field(cdsmg_b, cdsmg_c, tmp_path):
    ws = evaluate_workspace(cdsmg_b, step=0.4, lock_rank=True)
    assert ws.lock_rank.dtype == np.int8 and (ws.lock_rank == 3).all()
    wc = evaluate_workspace(cdsmg_c, step=0.2, lock_rank=True)
    # Where the lock rank drops, W is singular (reason 1), and conversely on this grid.
    np.testing.assert_array_equal(wc.lock_rank < 3, wc.reason == 1)
    back = type(wc).load(wc.save(tmp_path / "c.zarr"))
    np.testing.assert_array_equal(back.lock_rank, wc.lock_rank)
    from test_workspace_robots import spatial8

    with pytest.raises(InputError, match="lock_rank"):
        evaluate_workspace(spatial8(), step=0.5, lock_rank=True)


def test_keep_false_holds_the_mask_only(cdsmg_b):
    full = evaluate_workspace(cdsmg_b, step=0.3)
    lean = evaluate_workspace(cdsmg_b, step=0.3, keep=False, margins=False)
    np.testing.assert_array_equal(full.mask, lean.mask)
    assert lean.margin is None and lean.tension_margin is None
    assert lean.summary()["volume_m3"] == full.summary()["volume_m3"]


def test_boundary_mesh_is_the_zero_level_of_the_margin():
    """A synthetic margin 0.5 - |p - c|: the iso-surface is the sphere of radius 0.5."""
    from cablekit.workspace import WorkspaceResult
    from cablekit.workspace.compare import boundary_mesh

    g = make_grid([-1, 1, -1, 1, 0, 2], 0.05)
    P = g.all_positions().reshape(g.shape + (3,))
    c = np.array([0.1, -0.1, 1.0])
    margin = (0.5 - np.linalg.norm(P - c, axis=-1)).astype(np.float32)
    res = WorkspaceResult(
        robot="synthetic",
        condition="feasible",
        model="full",
        method="vertex",
        grid=g,
        mask=margin >= 0,
        reason=np.where(margin >= 0, 0, 2).astype(np.int8),
        margin=margin,
    )
    v, f = boundary_mesh(res)
    assert len(f) > 100
    np.testing.assert_allclose(np.linalg.norm(v - c, axis=1), 0.5, atol=0.01)
    # A workspace touching the grid's faces is closed by the padding.
    margin2 = np.ones(g.shape, np.float32)
    res2 = WorkspaceResult(
        robot="s",
        condition="feasible",
        model="full",
        method="vertex",
        grid=g,
        mask=margin2 > 0,
        reason=np.zeros(g.shape, np.int8),
        margin=margin2,
    )
    v2, _ = boundary_mesh(res2)
    assert v2[:, 0].min() < g.x[0] and v2[:, 0].max() > g.x[-1]
    empty = WorkspaceResult(
        robot="s",
        condition="feasible",
        model="full",
        method="vertex",
        grid=g,
        mask=np.zeros(g.shape, bool),
        reason=np.full(g.shape, 2, np.int8),
        margin=-margin2,
    )
    assert len(boundary_mesh(empty)[1]) == 0
