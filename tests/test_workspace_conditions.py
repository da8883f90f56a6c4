"""Wrench feasibility and margins: compiled kernels = NumPy reference = hyperplane shifting
= linear programming, and the capacity margin against its closed form."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import null_space

import cablekit as ck
from cablekit.errors import InputError, ShapeError
from cablekit.workspace import (
    build_problem,
    evaluate_positions,
    facets,
    hyperplane_margins,
    lp_feasible,
    vertex_margins,
)
from cablekit.workspace.conditions import reference_wrench_matrix, torque_matrix
from test_workspace_robots import planar_point3, spatial6, spatial8

MARGINS = ("margin", "force_margin", "moment_margin", "tension_margin")
BOX6 = np.array([[-5.0, -5, -5, -0.5, -0.5, -0.5], [5.0, 5, 5, 0.5, 0.5, 0.5]])


def _positions(rng, robot, n):
    b = np.asarray(robot.workspace_bounds)
    return rng.uniform(b[:, 0], b[:, 1], size=(n, 3))


def _close(a, b, rtol=1e-7, atol=1e-8):
    a, b = np.asarray(a, float), np.asarray(b, float)
    same_inf = np.isinf(a) & np.isinf(b) & (np.sign(a) == np.sign(b))
    ok = same_inf | np.isclose(a, b, rtol=rtol, atol=atol)
    return bool(ok.all())


def _check_against_reference(robot, P, n_lp=None, **kw):
    pr = build_problem(robot, **kw)
    res = evaluate_positions(pr, P)
    W = reference_wrench_matrix(pr, P)
    n_lp = len(P) if n_lp is None else n_lp
    lp = np.array([lp_feasible(w, pr.lo, pr.hi, pr.required) for w in W[:n_lp]])
    hp = [
        hyperplane_margins(
            w, pr.lo, pr.hi, pr.required, moment_rows=pr.moment_rows, length=pr.length
        )
        for w in W
    ]
    np.testing.assert_array_equal(res["mask"][:n_lp], lp)
    np.testing.assert_array_equal(res["mask"], [h["feasible"] for h in hp])
    for k in MARGINS:
        assert _close(res[k], [h[k] for h in hp]), k
    if pr.square:
        ref = vertex_margins(W, pr.lo, pr.hi, pr.required, moment_rows=pr.moment_rows)
        np.testing.assert_array_equal(res["mask"], ref["feasible"])
        for k in MARGINS:
            assert _close(res[k], ref[k]), k
    return pr, res


def test_reference_wrench_matrix_is_the_core_one(cdsmg_b, rng):
    P = _positions(rng, cdsmg_b, 50)
    for model in ("full", "translational"):
        pr = build_problem(cdsmg_b, model=model)
        np.testing.assert_allclose(
            reference_wrench_matrix(pr, P), ck.wrench_matrix(cdsmg_b, P, model=model), atol=1e-15
        )


def test_square_kernel_matches_numpy_solve(cdsmg_b, rng):
    """cdsmg-b, full model (7 x 7): the vertex test = numpy.linalg.solve of the core W."""
    P = _positions(rng, cdsmg_b, 400)
    pr, res = _check_against_reference(cdsmg_b, P)
    assert pr.square and len(pr.required) == 2
    W = ck.wrench_matrix(cdsmg_b, P)
    feas = np.ones(len(P), bool)
    for g in (-0.5, 0.5):
        we = ck.external_wrench(cdsmg_b, gamma=g)
        tau = -np.linalg.solve(W, np.broadcast_to(we, (len(P), 7))[..., None])[..., 0]
        feas &= np.all((tau >= 1.0 - 1e-9) & (tau <= 150.0 + 1e-9), axis=-1)
    np.testing.assert_array_equal(res["mask"], feas)
    assert 0.05 < feas.mean() < 0.95


def test_square_vertex_agrees_with_solve_tensions(cdsmg_b):
    """At the home pose the tension margin is that of the design's self-check tensions."""
    res = evaluate_positions(build_problem(cdsmg_b), cdsmg_b.home_position[None])
    t_plus = ck.solve_tensions(cdsmg_b, cdsmg_b.home_position, gamma=0.5).tensions
    t_minus = ck.solve_tensions(cdsmg_b, cdsmg_b.home_position, gamma=-0.5).tensions
    t = np.concatenate([t_plus, t_minus])
    expect = min((t - 1.0).min(), (150.0 - t).min())
    assert res["mask"][0]
    np.testing.assert_allclose(res["tension_margin"][0], expect, rtol=1e-10)


@pytest.mark.parametrize("name", ["cdsmg-a", "cdsmg-b", "cdsmg-c"])
def test_redundant_translational_model_matches_lp(name, rng):
    robot = ck.load_robot(name)
    _, res = _check_against_reference(robot, _positions(rng, robot, 150), model="translational")
    assert 0.1 < res["mask"].mean() < 0.9  # both outcomes are checked


def test_spatial8_box_of_64_vertices_matches_lp(rng):
    robot = spatial8()
    # Positions over the whole frame (exits at |x| = 2, |y| = 1.5, z = 0 and 3), so that the
    # LP-checked poses are feasible and infeasible.
    frame = np.array([[-1.95, 1.95], [-1.45, 1.45], [0.05, 2.95]])
    P = rng.uniform(frame[:, 0], frame[:, 1], size=(50, 3))
    pr, res = _check_against_reference(robot, P, n_lp=15, wrench_box=BOX6)
    assert 0 < res["mask"][:15].sum() < 15
    assert pr.is_box and len(pr.required) == 64 and not pr.square
    # The same set given as a list of vertices (no box shortcut) gives the same margins.
    prv = build_problem(robot, wrench_vertices=-pr.required - ck.external_wrench(robot))
    assert not prv.is_box or len(prv.required) == 64
    P = _positions(rng, robot, 60)
    a = evaluate_positions(pr, P)
    prv = type(prv)(**{**prv.__dict__, "is_box": False})
    b = evaluate_positions(prv, P)
    for k in MARGINS:
        assert _close(a[k], b[k]), k


def test_square_spatial_robot_vertex_equals_hyperplane_equals_lp(rng):
    robot = spatial6()
    box = BOX6 * 0.2
    box[:, 3:] = 0  # 8 vertices (forces only), to keep the LP reference quick
    pr, res = _check_against_reference(robot, _positions(rng, robot, 120), n_lp=60, wrench_box=box)
    assert pr.square and len(pr.required) == 8
    assert 0.2 < res["mask"].mean() < 0.8


def test_capacity_margin_closed_form_square():
    """Square W: the zonotope is a parallelotope; its facets are spanned by n-1 columns, at
    the offsets of the remaining column's limits. Distance of each wrench to each facet,
    computed here from the geometry (null spaces), against the kernel."""
    rng = np.random.default_rng(7)
    robot = spatial6()
    pr = build_problem(robot)
    P = _positions(rng, robot, 40)
    res = evaluate_positions(pr, P)
    W = reference_wrench_matrix(pr, P)
    assert res["mask"].any() and not res["mask"].all()
    for k in range(len(P)):
        dist = []
        for j in range(6):
            c = null_space(np.delete(W[k], j, axis=1).T)[:, 0]  # unit, normal to the others
            cw = c @ W[k][:, j]
            for w in pr.required:
                # c.z ranges over [lo_j c.w_j, hi_j c.w_j] on the parallelotope.
                dist += [max(pr.hi[j] * cw, pr.lo[j] * cw) - c @ w]
                dist += [c @ w - min(pr.hi[j] * cw, pr.lo[j] * cw)]
        assert np.isclose(min(dist), res["margin"][k], rtol=1e-8, atol=1e-9)


def test_force_and_moment_parts_and_length(rng):
    robot = spatial8()
    P = _positions(rng, robot, 30)
    for L in (0.5, 1.0, 3.0):
        pr = build_problem(robot, wrench_box=BOX6, characteristic_length=L)
        res = evaluate_positions(pr, P)
        inside = res["mask"]
        # Per facet s / |(c_f, L c_m)| <= s / |c_f| and <= s / (L |c_m|) when s >= 0.
        assert np.all(res["margin"][inside] <= res["force_margin"][inside] + 1e-9)
        assert np.all(res["margin"][inside] <= res["moment_margin"][inside] / L + 1e-9)
        assert np.all(np.sign(res["margin"]) == np.sign(res["tension_margin"]))


def test_tension_margin_is_the_shrunk_box_feasibility(rng):
    """Tensions in [lo + d, hi - d] balance every vertex iff d <= tension margin (by LP)."""
    robot = ck.load_robot("cdsmg-a")
    pr = build_problem(robot)
    P = _positions(rng, robot, 40)
    res = evaluate_positions(pr, P)
    W = reference_wrench_matrix(pr, P)
    for k in np.flatnonzero(res["mask"])[:10]:
        d = res["tension_margin"][k]
        assert lp_feasible(W[k], pr.lo + 0.999 * d, pr.hi - 0.999 * d, pr.required)
        assert not lp_feasible(W[k], pr.lo + 1.001 * d + 1e-6, pr.hi - 1.001 * d, pr.required)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    scale=st.floats(0.5, 2.0),
    gmax=st.floats(0.0, 2.0),
)
def test_kernels_match_reference_on_random_robots(seed, scale, gmax):
    """Random perturbations of the exit points and anchors, random loads."""
    rng = np.random.default_rng(seed)
    base = ck.load_robot("cdsmg-b")
    robot = base.replace(
        exit_points=base.exit_points * scale + rng.normal(0, 0.05, (7, 3)),
        anchors=base.anchors + rng.normal(0, 0.02, (7, 3)),
    )
    P = _positions(rng, base, 40)
    for model in ("full", "translational"):
        pr = build_problem(robot, model=model, gamma=[-gmax, gmax])
        res = evaluate_positions(pr, P)
        W = reference_wrench_matrix(pr, P)
        if pr.square:
            ref = vertex_margins(W, pr.lo, pr.hi, pr.required, moment_rows=pr.moment_rows)
            np.testing.assert_array_equal(res["mask"], ref["feasible"])
            for k in MARGINS:
                assert _close(res[k], ref[k], rtol=1e-6, atol=1e-7), k
        hp = [
            hyperplane_margins(w, pr.lo, pr.hi, pr.required, moment_rows=pr.moment_rows) for w in W
        ]
        np.testing.assert_array_equal(res["mask"], [h["feasible"] for h in hp])
        for k in MARGINS:
            assert _close(res[k], [h[k] for h in hp], rtol=1e-6, atol=1e-7), k


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), f=st.floats(0.0, 20.0), yaw=st.floats(-0.5, 0.5))
def test_hyperplane_kernel_matches_reference_on_random_spatial_robots(seed, f, yaw):
    """Perturbed 8-cable robots, random box sizes and orientations (6 x 8 W)."""
    from cablekit.spatial import rotation_from_rpy

    rng = np.random.default_rng(seed)
    base = spatial8()
    robot = base.replace(
        exit_points=base.exit_points + rng.normal(0, 0.1, (8, 3)),
        anchors=base.anchors + rng.normal(0, 0.02, (8, 3)),
    )
    box = np.array(
        [[-f, -f, -f, -0.1 * f, -0.1 * f, -0.1 * f], [f, f, f, 0.1 * f, 0.1 * f, 0.1 * f]]
    )
    pr = build_problem(robot, wrench_box=box, rotation=rotation_from_rpy([0.0, 0.1, yaw]))
    P = _positions(rng, base, 15)
    res = evaluate_positions(pr, P)
    W = reference_wrench_matrix(pr, P)
    hp = [hyperplane_margins(w, pr.lo, pr.hi, pr.required, moment_rows=pr.moment_rows) for w in W]
    np.testing.assert_array_equal(res["mask"], [h["feasible"] for h in hp])
    for k in MARGINS:
        assert _close(res[k], [h[k] for h in hp], rtol=1e-6, atol=1e-6), k


def test_degenerate_subsets_parallel_and_dependent_columns():
    """Duplicated (parallel) columns and a rank-deficient W, against LP."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        W = rng.normal(size=(3, 4))
        W = np.column_stack([W, W[:, 0] * 0.5])  # a column parallel to column 0
        lo, hi = np.full(5, 1.0), np.full(5, 10.0)
        req = rng.normal(size=(2, 3)) * 5
        h = hyperplane_margins(W, lo, hi, req, moment_rows=np.zeros(3, bool))
        assert h["feasible"] == lp_feasible(W, lo, hi, req)
    # Rank 2 in R^3: singular, infeasible, no exception.
    W = np.array([[1.0, 0, 1, 2], [0, 1, 1, 1], [0, 0, 0, 0]])
    h = hyperplane_margins(W, np.zeros(4), np.ones(4), np.zeros((1, 3)), moment_rows=[0, 0, 0])
    assert h["singular"] and not h["feasible"] and h["margin"] == -np.inf
    _, _, _, full = facets(W, np.zeros(4), np.ones(4))
    assert not full


def test_singular_poses_are_marked_not_raised(cdsmg_b):
    """A position on an exit point (zero-length branch): reason 1, -inf margins."""
    P = np.array([cdsmg_b.exit_points[3] - cdsmg_b.anchors[3], cdsmg_b.home_position])
    for model in ("full", "translational"):
        res = evaluate_positions(build_problem(cdsmg_b, model=model), P)
        assert res["reason"].tolist()[0] == 1 and res["mask"].tolist() == [False, True]
        assert np.isneginf(res["margin"][0]) and np.isfinite(res["margin"][1])


def test_singular_square_w_reason_code():
    """A 3-cable point robot whose cables lie in one plane: W (3x3) is singular."""
    from test_workspace_robots import robot_from_text

    text = """
name: flat
platform: {motion: point, mass: 1.0}
home: {position: [0.0, 0.0, 0.0]}
cable_defaults: {tension_limits: [1.0, 100.0], stiffness: 1.0e4, drum_radius: 0.02}
cables:
  - {name: a, exit: [1.0, 0.0, 0.0], anchor: [0, 0, 0]}
  - {name: b, exit: [-1.0, 1.0, 0.0], anchor: [0, 0, 0]}
  - {name: c, exit: [-1.0, -1.0, 0.0], anchor: [0, 0, 0]}
"""
    robot = robot_from_text(text)
    res = evaluate_positions(build_problem(robot), np.array([[0.0, 0.0, 0.0], [0, 0, 1.0]]))
    assert res["reason"][0] == 1
    assert res["reason"][1] == 2  # three cables below a hanging mass pull it down: infeasible


def test_motor_torque_limits_square(cdsmg_b, rng):
    P = _positions(rng, cdsmg_b, 300)
    free = evaluate_positions(build_problem(cdsmg_b), P)
    G = torque_matrix(cdsmg_b)
    robot = cdsmg_b.replace(motor_torque_limit=np.full(4, 1.2))
    res = evaluate_positions(build_problem(robot), P)
    W = reference_wrench_matrix(build_problem(robot), P)
    pr = build_problem(robot)
    lp = np.array(
        [
            lp_feasible(w, pr.lo, pr.hi, pr.required, torque_matrix=G, torque_limit=pr.torque_limit)
            for w in W
        ]
    )
    np.testing.assert_array_equal(res["mask"], lp)
    assert (res["reason"] == 3).any() and res["mask"].sum() < free["mask"].sum()
    # The matrix is the transmission's: Gamma = G tau.
    tau = rng.uniform(1, 100, 7)
    np.testing.assert_allclose(G @ tau, ck.motor_torques(cdsmg_b, tau))


def test_motor_torque_limits_redundant(cdsmg_a, rng):
    robot = cdsmg_a.replace(motor_torque_limit=np.full(4, 1.0))
    pr = build_problem(robot)
    P = _positions(rng, robot, 60)
    res = evaluate_positions(pr, P)
    W = reference_wrench_matrix(pr, P)
    lp = np.array(
        [
            lp_feasible(
                w,
                pr.lo,
                pr.hi,
                pr.required,
                torque_matrix=pr.torque_matrix,
                torque_limit=pr.torque_limit,
            )
            for w in W
        ]
    )
    np.testing.assert_array_equal(res["mask"], lp)
    assert (res["reason"] == 3).any()


def test_closure_empty_for_cdsmg_and_matches_lp_for_spatial8(cdsmg_b, rng):
    from scipy.optimize import linprog

    P = _positions(rng, cdsmg_b, 100)
    res = evaluate_positions(build_problem(cdsmg_b, condition="closure"), P)
    assert not res["mask"].any()  # design erratum 10: relies on gravity
    robot = spatial8()
    pr = build_problem(robot, condition="closure")
    P = _positions(rng, robot, 30)
    res = evaluate_positions(pr, P)
    W = reference_wrench_matrix(pr, P)
    for k in range(len(P)):
        # max t s.t. W tau = 0, t <= tau <= 1: closure iff t > 0.
        m = W.shape[2]
        c = np.zeros(m + 1)
        c[-1] = -1
        A_ub = np.hstack([-np.eye(m), np.ones((m, 1))])
        lp = linprog(
            c,
            A_ub=A_ub,
            b_ub=np.zeros(m),
            A_eq=np.hstack([W[k], np.zeros((6, 1))]),
            b_eq=np.zeros(6),
            bounds=[(0, 1)] * m + [(None, None)],
        )
        t = lp.x[-1]
        assert (t > 1e-7) == res["mask"][k]
        # W tau = 0 is homogeneous: tau in [t, 1] scales to the symmetric [d, 1 - d] with
        # d / (1 - d) = t.
        np.testing.assert_allclose(res["tension_margin"][k], t / (1 + t), atol=1e-7)
    assert res["mask"].mean() > 0.5


def test_planar_point_static_and_feasible_against_lp():
    """The planar point-mass example: static and wrench-feasible regions vs an LP."""
    from cablekit.workspace import evaluate_workspace

    robot = planar_point3()
    box = np.array([[-4.0, -4, 0, 0, 0, 0], [4.0, 4, 0, 0, 0, 0]])
    for condition, kw in (("static", {}), ("feasible", {"wrench_box": box})):
        # The grid reaches outside the triangle of exit points (and misses the exits).
        bounds = [-1.25, 1.25, -1.45, 1.25, 0.0, 0.0]
        ws = evaluate_workspace(robot, bounds=bounds, step=0.2, condition=condition, **kw)
        assert ws.grid.shape[2] == 1
        P = ws.grid.all_positions()
        m = 2.0 * np.array([0.0, -9.81])
        corners = (
            [np.zeros(2)]
            if condition == "static"
            else [np.array([a, b]) for a in (-4, 4) for b in (-4, 4)]
        )
        expect = []
        for p in P:
            v = robot.exit_points[:, :2] - p[:2]
            U = v / np.linalg.norm(v, axis=1, keepdims=True)  # cables pull towards the exits
            ok = True
            for f in corners:
                ok &= lp_feasible(U.T, np.full(3, 1.0), np.full(3, 200.0), [-(m + f)])
            expect.append(ok)
        np.testing.assert_array_equal(ws.mask.ravel(), expect)
        assert 0.1 < ws.fraction < 0.95


def test_bad_wrench_sets(cdsmg_b):
    with pytest.raises(ShapeError, match="wrench_box"):
        build_problem(cdsmg_b, wrench_box=np.zeros((2, 5)))
    with pytest.raises(ShapeError, match="wrench_vertices"):
        build_problem(cdsmg_b, wrench_vertices=np.zeros((4, 7)))
    with pytest.raises(InputError, match="wrench_box"):
        build_problem(cdsmg_b, wrench_box=[[1, 0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 0]])
    with pytest.raises(InputError, match="wrench_vertices"):
        build_problem(cdsmg_b, wrench_vertices=[[np.nan, 0, 0, 0, 0, 0]])
    with pytest.raises(ShapeError, match="gamma"):
        build_problem(cdsmg_b, gamma=[0, 1, 2])
    with pytest.raises(InputError, match="gamma"):
        build_problem(cdsmg_b, gamma=[np.nan, 1])
    with pytest.raises(InputError, match="gamma"):
        build_problem(spatial8(), gamma=[-1, 1])
    with pytest.raises(InputError, match="condition"):
        build_problem(cdsmg_b, condition="stiff")
    with pytest.raises(InputError, match="model"):
        build_problem(ck.load_robot("cdsmg-a"), model="full")
    with pytest.raises(InputError, match="rotation"):
        build_problem(cdsmg_b, rotation=np.diag([1.0, -1.0, -1.0]) @ np.diag([1, 1, 1.0]) * 2)
    with pytest.raises(InputError, match="characteristic_length"):
        build_problem(cdsmg_b, characteristic_length=0)


def test_bad_positions(cdsmg_b):
    pr = build_problem(cdsmg_b)
    with pytest.raises(ShapeError, match=r"positions: expected shape \(N, 3\)"):
        evaluate_positions(pr, np.zeros((4, 2)))
    with pytest.raises(ShapeError, match="positions"):
        evaluate_positions(pr, np.zeros(3))
    P = np.tile(cdsmg_b.home_position, (3, 1))
    P[1, 2] = np.nan
    with pytest.raises(InputError, match="positions: expected finite"):
        evaluate_positions(pr, P)
    assert evaluate_positions(pr, np.zeros((0, 3)))["mask"].shape == (0,)


def test_kernel_degenerate_subsets_duplicated_cable(rng):
    """A ninth cable identical to cable 1 (a parallel column in every W): the subsets that
    hold both columns have rank < n - 1 and span no facet. The compiled kernel = the NumPy
    hyperplane shifting = LP on every pose, margins included."""
    from test_workspace_robots import SPATIAL_8, robot_from_text

    head, tail = SPATIAL_8.split("workspace:")
    text = head + '  - {name: "9", exit: [-2.0, -1.5, 3.0], anchor: [-0.2, 0.15, 0.1]}\n'
    robot = robot_from_text(text + "workspace:" + tail)
    assert robot.n_cables == 9
    P = _positions(rng, robot, 40)
    pr, res = _check_against_reference(robot, P, n_lp=12, wrench_box=BOX6 * 4)
    assert len(pr.combos) == 126 and 0 < res["mask"].sum() < len(res["mask"])
    W = reference_wrench_matrix(pr, robot.home_position[None])[0]
    np.testing.assert_allclose(W[:, 0], W[:, 8])
