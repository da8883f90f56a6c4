"""Design objectives and constraints against the workspace engine and independent models.

Reference values: the WFW volume of cdsmg-b at the paper's loads (m = 8 kg, gamma in
[-0.5, 0.5] N m, tau in [1, 150] N) on the default 0.1 m grid of design section 8 is
4.654 m^3 (docs/workspace.md, "The paper's comparison": 4.65 m^3 at 0.1 m); the orientation-lock
matrix is the one of design section 4; the lock stiffness is recomputed by central finite
differences of the elastic generalised forces (design section 7) at the static tensions.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import cablekit as ck
from cablekit.design import (
    DesignProblem,
    compile_space,
    default_space,
    evaluate_design,
    lock_stiffness,
    make_problem,
)
from cablekit.errors import InputError
from cablekit.simulation.stiffness import generalized_forces
from cablekit.statics import solve_tensions
from cablekit.workspace import evaluate_workspace
from conftest import EXAMPLES

SPATIAL8 = str(EXAMPLES / "robots" / "spatial-8.yaml")
TASK = [[-0.3, 0.3], [-0.3, 0.3], [1.0, 1.4]]


@pytest.fixture(scope="module")
def space_b(cdsmg_b):
    return default_space(cdsmg_b)


# ---------------------------------------------------------------------------- volume
def test_base_volume_is_the_workspace_engines(cdsmg_b, space_b):
    problem = make_problem(space_b, "volume")  # default grid: workspace box, step 0.1
    ev = evaluate_design(problem)
    ws = evaluate_workspace(cdsmg_b, step=0.1)
    assert ws.mask.size == 30888  # design section 8
    assert ev.values["volume"] == pytest.approx(ws.volume_m3, rel=1e-12)
    assert ev.values["volume"] == pytest.approx(4.654, abs=5e-4)
    assert ev.metrics["home_feasible"] is True
    # The task region defaults to the home position, which is inside.
    assert ev.metrics["task_points"] == 1
    assert ev.constraints["task_outside"] == 0.0
    assert ev.feasible
    np.testing.assert_allclose(ev.exit_points, cdsmg_b.exit_points, atol=1e-12)
    np.testing.assert_allclose(ev.anchors, cdsmg_b.anchors, atol=1e-12)


def test_volume_of_a_variant_is_the_workspace_engines(cdsmg_b, space_b, rng):
    problem = make_problem(space_b, "volume", step=0.2)
    for _ in range(3):
        u = rng.random(space_b.dimension)
        ev = evaluate_design(problem, u)
        variant = space_b.robot_for(u)
        A, B = space_b.decode(u)
        np.testing.assert_array_equal(ev.exit_points, A)
        np.testing.assert_array_equal(ev.anchors, B)
        ws = evaluate_workspace(variant, step=0.2)
        assert ev.values["volume"] == pytest.approx(ws.volume_m3, rel=1e-12)
        assert ev.metrics["home_feasible"] == bool(ws.home_feasible)
        # The same design given as a robot.
        ev2 = evaluate_design(problem, robot=variant)
        assert ev2.values == ev.values


def test_volume_at_other_loads(cdsmg_b, space_b):
    """gamma reaches the engine: a wider pulley-moment interval shrinks the WFW."""
    wide = make_problem(space_b, "volume", step=0.2, gamma=[-2.0, 2.0])
    v_wide = evaluate_design(wide).values["volume"]
    ws = evaluate_workspace(cdsmg_b, step=0.2, gamma=[-2.0, 2.0])
    assert v_wide == pytest.approx(ws.volume_m3, rel=1e-12)
    v_paper = evaluate_design(make_problem(space_b, "volume", step=0.2)).values["volume"]
    assert v_wide < v_paper


# ---------------------------------------------------------------------------- margin
def test_margin_is_the_engines_minimum_over_the_task_grid(cdsmg_b, space_b):
    problem = make_problem(space_b, ["margin"], task_box=TASK, task_step=0.1, step=0.2)
    ev = evaluate_design(problem)
    ws = evaluate_workspace(cdsmg_b, bounds=TASK, step=0.1, margins=True)
    assert ev.metrics["task_points"] == ws.mask.size == 7 * 7 * 5
    assert ws.mask.all()
    assert ev.values["margin"] == pytest.approx(float(ws.margin.min()), rel=1e-5)
    assert ev.values["margin"] > 0
    assert ev.constraints["task_outside"] == 0.0


def test_margin_and_task_outside_on_a_box_partly_outside(cdsmg_b, space_b):
    box = [[-0.4, 1.2], [-0.4, 0.4], [1.0, 2.2]]
    problem = make_problem(space_b, ["margin"], task_box=box, task_step=0.2, step=0.2)
    ev = evaluate_design(problem)
    ws = evaluate_workspace(cdsmg_b, bounds=box, step=0.2, margins=True)
    assert 0 < ws.mask.sum() < ws.mask.size
    assert np.all(np.isfinite(ws.margin))  # no singular point in this box
    assert ev.constraints["task_outside"] == pytest.approx(1.0 - ws.mask.mean(), abs=1e-12)
    assert ev.values["margin"] == pytest.approx(float(ws.margin.min()), rel=1e-5)
    assert ev.values["margin"] < 0
    assert not ev.feasible


# ---------------------------------------------------------------------------- lock
def lock_stiffness_fd(robot, p, h=1e-6, coords=None):
    """Smallest eigenvalue of the effective rotational stiffness, by finite differences.

    Free lengths ``L_i = EA l_i / (EA + tau_i)`` make the elastic branch tensions equal the
    static tensions tau at the pose; K = -dw/dx by central differences of the generalised
    force (rotations ``exp([dtheta]x)``, moments about P); translations (and the pulley)
    follow freely: the Schur complement of the rotation block.
    """
    p = np.asarray(p, dtype=float)
    st = solve_tensions(robot, p)
    assert st.feasible
    tau = st.tensions
    length = np.linalg.norm(p + robot.anchors - robot.exit_points, axis=1)
    rho = robot.stiffness * length / (robot.stiffness + tau)
    n = 7 if robot.has_loop else 6
    # The coordinates the cables hold (default all of them); their rotations are ``r``.
    keep = list(range(n)) if coords is None else list(coords)

    def w(x):
        R = Rotation.from_rotvec(x[3:6]).as_matrix()
        a = x[6] if n == 7 else 0.0
        return generalized_forces(robot, p + x[:3], R, a, paid_out=rho)[keep]

    assert np.abs(w(np.zeros(7))).max() < 1e-6  # an equilibrium
    K = np.empty((len(keep), len(keep)))
    for j, c in enumerate(keep):
        e = np.zeros(7)
        e[c] = h
        K[:, j] = -(w(e) - w(-e)) / (2 * h)
    assert np.abs(K - K.T).max() < 1e-6 * np.abs(K).max()
    K = 0.5 * (K + K.T)
    r = [j for j, c in enumerate(keep) if c in (3, 4, 5)]
    o = [i for i in range(len(keep)) if i not in r]
    S = K[np.ix_(r, r)] - K[np.ix_(r, o)] @ np.linalg.solve(K[np.ix_(o, o)], K[np.ix_(o, r)])
    return float(np.linalg.eigvalsh(S)[0])


@pytest.mark.parametrize("name", ["cdsmg-b", "cdsmg-c", SPATIAL8], ids=lambda n: n[-14:])
def test_lock_stiffness_against_finite_differences(name):
    robot = ck.load_robot(name)
    candidates = np.array([robot.home_position, [0.3, -0.2, 1.5], [-0.2, 0.25, 1.0]])
    points = candidates[solve_tensions(robot, candidates).feasible]
    assert len(points) >= 2
    for p in points:
        ref = lock_stiffness_fd(robot, p)
        got = lock_stiffness(robot, [p])
        assert ref > 0
        # k_i = EA / l_i (design section 7) against EA / L_i: relative O(tau / EA) ~ 1e-3.
        assert got == pytest.approx(ref, rel=2e-3)


def test_lock_stiffness_is_the_minimum_and_zero_where_infeasible(cdsmg_b):
    inside = np.array([[0.0, 0.0, 1.2], [0.3, -0.2, 1.5], [0.0, 0.0, 2.4]])
    outside = np.array([1.9, -1.6, 2.6])  # a corner of the workspace box
    assert solve_tensions(cdsmg_b, inside).feasible.all()
    assert not solve_tensions(cdsmg_b, outside).feasible
    each = [lock_stiffness(cdsmg_b, [p]) for p in inside]
    assert min(each) > 0
    assert lock_stiffness(cdsmg_b, inside) == pytest.approx(min(each), rel=1e-12)
    assert lock_stiffness(cdsmg_b, [outside]) == 0.0
    assert lock_stiffness(cdsmg_b, np.vstack([inside, outside])) == 0.0


def test_lock_objective_stiffness_over_the_task_box(cdsmg_b, space_b):
    problem = make_problem(space_b, ["lock"], task_box=TASK, task_step=0.2, step=0.2)
    ev = evaluate_design(problem)
    P = problem.task_points
    assert len(P) == 4 * 4 * 3
    assert ev.values["lock"] == pytest.approx(lock_stiffness(cdsmg_b, P), rel=1e-12)
    # It is the minimum over the task points, one of which is the FD value at that point.
    each = np.array([lock_stiffness(cdsmg_b, [p]) for p in P])
    k = int(np.argmin(each))
    assert ev.values["lock"] == pytest.approx(lock_stiffness_fd(cdsmg_b, P[k]), rel=2e-3)


def lock_matrix_sv(robot, p):
    """Smallest singular value of the design section 4 matrix, written out for cdsmg-b."""
    a, b = robot.exit_points, robot.anchors
    p = np.asarray(p, dtype=float)

    def u(ai, bi):
        v = p + bi - ai
        return v / np.linalg.norm(v)

    a12, b12 = (a[0] + a[1]) / 2, (b[0] + b[1]) / 2
    M = np.array(
        [
            np.cross(b[2] - b12, u(a12, b12)),
            np.cross(b[4] - b[3], u(a[3], b[3])),
            np.cross(b[6] - b[5], u(a[5], b[5])),
        ]
    )
    return float(np.linalg.svd(M, compute_uv=False)[-1])


def test_lock_rank_measure(cdsmg_a, cdsmg_b, space_b):
    pb = make_problem(space_b, ["lock"], lock_measure="rank", step=0.2)
    vb = evaluate_design(pb).values["lock"]
    assert vb > 0.05
    assert vb == pytest.approx(lock_matrix_sv(cdsmg_b, cdsmg_b.home_position), rel=1e-10)
    # One parallelogram (cdsmg-a): one row, the third singular value is zero for every
    # design, so it is no objective (the metric is still reported).
    with pytest.raises(
        InputError, match=r"cdsmg-a declares 1 parallelogram\(s\); the lock rank needs 3"
    ):
        make_problem(default_space(cdsmg_a), ["lock"], lock_measure="rank", step=0.2)
    pa = make_problem(default_space(cdsmg_a), ["volume"], step=0.2)
    assert evaluate_design(pa).metrics["lock_singular_value"] == 0.0


def test_lock_rank_is_zero_when_every_cable_is_vertical(cdsmg_b):
    """All-parallel cables give rank 2 (design section 4): yaw is free."""
    A = cdsmg_b.exit_points.copy()
    A[:, :2] = cdsmg_b.anchors[:, :2]  # every exit point straight above its anchor
    robot = cdsmg_b.replace(exit_points=A)
    space = compile_space(robot, {})
    ev = evaluate_design(make_problem(space, ["lock"], lock_measure="rank", step=0.2))
    assert ev.values["lock"] == pytest.approx(0.0, abs=1e-12)
    assert ev.metrics["lock_singular_value"] == pytest.approx(0.0, abs=1e-12)


def test_several_objectives_at_once(cdsmg_b, space_b):
    problem = make_problem(space_b, ["volume", "margin", "lock"], task_box=TASK, step=0.2)
    ev = evaluate_design(problem)
    assert list(ev.values) == ["volume", "margin", "lock"]
    assert ev.values["volume"] == ev.metrics["volume_m3"]
    assert ev.values["margin"] == ev.metrics["task_min_margin"]
    assert ev.values["lock"] == ev.metrics["lock_stiffness"]
    assert ev.value_tuple(problem.objectives) == tuple(ev.values.values())
    assert set(ev.constraints) == {"task_outside", "interference"}


def test_interference_constraint(cdsmg_b, space_b):
    """An anchor dragged across the platform makes its branch run through the box."""
    problem = make_problem(space_b, "volume", step=0.2)
    assert problem.constraint_names == ("task_outside", "interference")
    ev = evaluate_design(problem)
    assert ev.constraints["interference"] == 0.0
    B = cdsmg_b.anchors.copy()
    # Branch 4 (exit at x = 1.975, y = 1.3 on the ceiling) to the bottom corner opposite its
    # exit: from there it runs up through the platform box.
    B[3] = [-0.25, -0.25, -0.1]
    robot = cdsmg_b.replace(anchors=B)
    from cablekit.workspace import interference

    itf = interference(robot, np.asarray(cdsmg_b.home_position)[None])
    assert itf.platform_branches(0) == ["4"]
    ev2 = evaluate_design(problem, robot=robot)
    assert ev2.constraints["interference"] == pytest.approx(float(np.mean(itf.any)))
    assert ev2.constraints["interference"] == 1.0
    assert not ev2.feasible
    off = make_problem(space_b, "volume", step=0.2, interference=False)
    assert "interference" not in evaluate_design(off, robot=robot).constraints


# ---------------------------------------------------------------------------- errors
BAD_PROBLEMS = [
    ({"objectives": "vol"}, r"objective: unknown 'vol'"),
    ({"objectives": ["volume", "wrench"]}, r"objective: unknown 'wrench'"),
    ({"objectives": []}, r"objective: give at least one"),
    ({"objectives": ["volume", "volume"]}, r"objective: each objective once"),
    ({"objectives": "margin"}, r"objective margin: needs a task box"),
    ({"task_box": [[0, -1], [0, 1], [0, 1]]}, r"task_box: empty box"),
    ({"task_box": [0, 1, 0, 1]}, r"task_box: expected XMIN XMAX"),
    ({"task_box": [0, 1, 0, 1, 0, np.nan]}, r"task_box: expected finite"),
    ({"bounds": [[0, 1], [1, 0], [0, 1]]}, r"bounds: empty box"),
    ({"bounds": [0, 0, -1, 1, 0.5, 2]}, r"bounds: expected min < max along x \(a grid box"),
    ({"task_box": [5, 6, 0, 1, 0, 1]}, r"task_box: .* leaves the WFW grid box .* along x, z"),
    ({"task_box": [-0.3, 0.3, -0.3, 0.3, 1.0, 2.8]}, r"task_box: .* along z \(m\)"),
    (
        {"task_box": [-0.3, 0.3, -0.3, 0.3, 1.0, 2.8], "bounds": [-1, 1, -1, 1, 0.5, 2.5]},
        r"task_box: .* leaves the WFW grid box \{x: \[-1, 1\], y: \[-1, 1\], z: \[0.5, 2.5\]\}",
    ),
    ({"step": 0}, r"step: expected a grid step > 0"),
    ({"step": -0.1}, r"step: expected a grid step > 0"),
    ({"step": np.nan}, r"step: expected a grid step > 0"),
    ({"task_step": 0.0}, r"task_step: expected a grid step > 0"),
    ({"gamma": [1.0, -1.0]}, r"gamma: expected GMIN <= GMAX"),
    ({"gamma": [1.0, 2.0, 3.0]}, r"gamma: expected GMIN <= GMAX"),
    ({"gamma": [-np.inf, 1.0]}, r"gamma: expected GMIN <= GMAX"),
    ({"lock_measure": "svd"}, r"lock_measure: expected one of"),
    ({"model": "rigid"}, r"model: expected one of"),
    ({"characteristic_length": 0.0}, r"characteristic_length"),
    ({"wrench_box": np.zeros((2, 5))}, r"wrench_box: expected shape \(2, 6\)"),
    ({"scheduler": "bogus"}, r"scheduler: expected 'local', 'local:N' or 'tcp://HOST:PORT'"),
    ({"scheduler": "local:0"}, r"scheduler: expected 'local:N' with N >= 1"),
]


@pytest.mark.parametrize(("kwargs", "match"), BAD_PROBLEMS)
def test_make_problem_errors_name_the_argument(space_b, kwargs, match):
    kwargs = dict(kwargs)
    objectives = kwargs.pop("objectives", "volume")
    with pytest.raises(InputError, match=match):
        make_problem(space_b, objectives, **kwargs)


def test_lock_rank_needs_parallelograms():
    robot = ck.load_robot(SPATIAL8)
    space = default_space(robot)
    with pytest.raises(InputError, match=r"objective lock: spatial-8 declares no parallelograms"):
        make_problem(space, "lock", lock_measure="rank")
    make_problem(space, "lock", lock_measure="stiffness")  # the stiffness needs none


def test_lock_needs_an_orientation():
    robot = ck.load_robot(str(EXAMPLES / "robots" / "planar-point-3.yaml"))
    with pytest.raises(InputError, match=r"objective lock: .*point platform"):
        make_problem(default_space(robot), "lock")


PLANAR_BODY = str(EXAMPLES / "robots" / "planar-body-4.yaml")


def test_planar_volume_is_the_area_in_the_plane():
    # One grid layer: points x step^3 would halve with the step; the area (m^2) does not.
    robot = ck.load_robot(PLANAR_BODY)
    space = default_space(robot)
    values = {}
    for step in (0.1, 0.05):
        ev = evaluate_design(make_problem(space, "volume", step=step))
        ws = evaluate_workspace(robot, step=step)
        assert ws.mask.shape[2] == 1
        assert ev.metrics["area_m2"] == pytest.approx(ws.area_m2, rel=1e-12)
        assert ev.values["volume"] == ev.metrics["area_m2"]
        values[step] = ev.values["volume"]
    assert values[0.05] == pytest.approx(values[0.1], rel=0.1)
    assert (
        "area_m2"
        not in evaluate_design(
            make_problem(default_space(ck.load_robot("cdsmg-b")), "volume", step=0.2)
        ).metrics
    )


def test_planar_bounds_stay_in_the_plane():
    space = default_space(ck.load_robot(PLANAR_BODY))
    with pytest.raises(InputError, match=r"bounds: planar-body-4 is planar \(z = 0\)"):
        make_problem(space, "volume", bounds=[-0.5, 0.5, -0.5, 0.5, 0.0, 1.0])
    with pytest.raises(InputError, match=r"task_box: .* along z"):
        make_problem(space, "volume", task_box=[-0.1, 0.1, -0.1, 0.1, 0.0, 0.1])


def test_planar_lock_stiffness_against_finite_differences():
    # The mechanism holds a planar body in its plane: K on x, y, yaw, the yaw stiffness.
    robot = ck.load_robot(PLANAR_BODY)
    points = np.array([robot.home_position, [0.2, -0.1, 0.0]])
    assert solve_tensions(robot, points).feasible.all()
    for p in points:
        ref = lock_stiffness_fd(robot, p, coords=[0, 1, 5])
        assert ref > 0
        assert lock_stiffness(robot, [p]) == pytest.approx(ref, rel=2e-3)


def test_an_all_fixed_space_scores_the_base(cdsmg_b):
    space = compile_space(cdsmg_b, {"exits": "fixed", "anchors": "fixed"})
    assert space.dimension == 0
    assert {u.kind for u in space.units} == {"fixed"}
    ev = evaluate_design(make_problem(space, "volume", step=0.2))
    np.testing.assert_array_equal(ev.exit_points, cdsmg_b.exit_points)
    assert ev.values["volume"] == pytest.approx(evaluate_workspace(cdsmg_b, step=0.2).volume_m3)


def test_not_a_space():
    with pytest.raises(InputError, match="space: expected a DesignSpace"):
        make_problem("cdsmg-b", "volume")


def test_problem_settings_are_plain_data(space_b):
    import json

    problem = make_problem(space_b, ["volume", "margin"], task_box=TASK, step=0.2)
    assert isinstance(problem, DesignProblem)
    s = json.loads(json.dumps(problem.settings()))
    assert s["objectives"] == ["volume", "margin"]
    assert s["task_box"] == TASK
    assert s["step"] == 0.2
    assert s["parameters"] == list(space_b.names)
    other = make_problem(space_b, ["volume", "margin"], task_box=TASK, step=0.25)
    assert other.settings() != problem.settings()


def test_a_singular_task_point_has_the_lowest_margin(cdsmg_c):
    """cdsmg-c at y = 1.6 m: the vertical pairs' anchors reach the plane y = 1.5 m of their
    exit points, W is singular there (docs/workspace.md); the margin is -sum(tau_max)."""
    box = [[-0.2, 0.2], [1.4, 1.6], [1.0, 1.4]]
    ws = evaluate_workspace(cdsmg_c, bounds=box, step=0.1, margins=True)
    assert np.any(ws.reason == 1) and np.any(np.isfinite(ws.margin))
    floor = -float(cdsmg_c.tension_limits[:, 1].sum())
    assert floor == -1050.0  # 7 branches, tau_max = 150 N
    assert np.nanmin(ws.margin[np.isfinite(ws.margin)]) > floor
    problem = make_problem(default_space(cdsmg_c), "margin", task_box=box, step=0.2)
    ev = evaluate_design(problem)
    assert ev.values["margin"] == floor
    assert ev.constraints["task_outside"] == 1.0


def test_a_dask_scheduler_gives_the_same_scores_through_one_explicit_client():
    pytest.importorskip("dask.distributed")
    from cablekit.design import DaskClient

    sp = default_space(ck.load_robot("cdsmg-b"))
    local = make_problem(sp, ("volume",), step=0.2)
    dask = make_problem(sp, ("volume",), step=0.2, scheduler="local:1")
    u = np.random.default_rng(11).random(sp.dimension)
    with DaskClient(dask.scheduler) as resource:
        client = resource.client
        assert client.status == "running"
        for v in (None, u):
            got = evaluate_design(dask, v, client=client)
            assert got.values == evaluate_design(local, v).values
        # Both evaluations went to the one client (a cluster per trial costs seconds).
        assert resource.client is client
    assert resource.client is None and client.status == "closed"
    resource.close()  # closing twice is harmless
    assert DaskClient(None).client is None


def test_a_problem_round_trips_through_its_settings():
    # What a study stores (and a report rebuilds) is the same problem.
    from cablekit.design import DesignProblem

    robot = ck.load_robot("cdsmg-b")
    p = make_problem(
        default_space(robot),
        ("volume", "margin", "lock"),
        step=0.2,
        task_box=[-0.3, 0.3, -0.3, 0.3, 1.0, 1.4],
        task_step=0.2,
        gamma=[-0.2, 0.3],
        lock_measure="rank",
        interference=False,
        characteristic_length=0.5,
    )
    q = DesignProblem.from_settings(robot, p.settings())
    assert q.settings() == p.settings()
    u = np.random.default_rng(5).random(p.space.dimension)
    assert evaluate_design(q, u).values == evaluate_design(p, u).values
