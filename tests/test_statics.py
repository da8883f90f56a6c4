"""Wrench matrix, external wrench and tension distribution."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cablekit as ck
from cablekit.errors import InputError
from cablekit.spatial import rotation_from_rpy
from cablekit.statics import reciprocal_condition, tension_violations

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"
# Design reference section 8: arrangement b, home pose, gamma_e = +0.5 N m, paper's form.
SELF_CHECK = [6.26, 18.76, 27.14, 18.12, 14.21, 19.14, 20.11]

ROBOTS = {
    "cdsmg-a": "cdsmg-a",
    "cdsmg-b": "cdsmg-b",
    "cdsmg-c": "cdsmg-c",
    "planar-point-3": EXAMPLES / "planar-point-3.yaml",
    "planar-body-4": EXAMPLES / "planar-body-4.yaml",
    "spatial-8": EXAMPLES / "spatial-8.yaml",
}
SHAPES = {
    "cdsmg-a": (4, 5),
    "cdsmg-b": (7, 7),
    "cdsmg-c": (7, 7),
    "planar-point-3": (2, 3),
    "planar-body-4": (3, 4),
    "spatial-8": (6, 8),
}


@pytest.fixture(params=list(ROBOTS), scope="module")
def named(request):
    return request.param, ck.load_robot(ROBOTS[request.param])


def random_poses(robot, n, rng, tilt=0.3):
    b = robot.workspace_bounds
    p = rng.uniform(b[:, 0], b[:, 1], (n, 3))
    rpy = None
    if robot.motion == "spatial":
        rpy = rng.uniform(-tilt, tilt, (n, 3))
    elif robot.motion == "planar":
        rpy = np.zeros((n, 3))
        rpy[:, 2] = rng.uniform(-tilt, tilt, n)
    gamma = rng.uniform(-0.5, 0.5, n) if robot.has_loop else 0.0
    return p, rpy, gamma


def methods(robot):
    n = len(robot.wrench_rows())
    return ["exact"] if n == robot.n_cables else ["closed-form", "qp"]


# ----------------------------------------------------------------------------- W and w_e
def test_wrench_matrix_shapes_and_sign(named):
    name, robot = named
    p, rpy, _ = random_poses(robot, 5, np.random.default_rng(0))
    R = None if rpy is None else rotation_from_rpy(rpy)
    W = ck.wrench_matrix(robot, p, R)
    assert W.shape == (5,) + SHAPES[name]
    J = ck.jacobian(robot, p, R)
    np.testing.assert_array_equal(W, -np.swapaxes(J[..., list(robot.wrench_rows())], -1, -2))


def test_translational_model_rows(cdsmg_b):
    W = ck.wrench_matrix(cdsmg_b, [0, 0, 1.2], model="translational")
    assert W.shape == (4, 7)
    assert cdsmg_b.wrench_row_names("translational") == ("fx", "fy", "fz", "pulley")
    with pytest.raises(ck.InputError, match="model: expected one of"):
        ck.wrench_matrix(ck.load_robot("cdsmg-a"), [0, 0, 1.2], model="full")


def test_external_wrench_gravity_and_pulley(cdsmg_b):
    c = np.array([0.01, -0.02, 0.03])
    robot = cdsmg_b.replace(center_of_mass=c)
    R = rotation_from_rpy([0.1, -0.2, 0.3])
    g = np.array([0, 0, -9.81])
    w = ck.external_wrench(robot, R, gamma=0.5)
    np.testing.assert_allclose(w[:3], 8.0 * g)
    np.testing.assert_allclose(w[3:6], 8.0 * np.cross(R @ c, g))
    assert w[6] == 0.5
    env = ck.external_wrench(robot, R, gamma=0.5, pulley_load="environment")
    np.testing.assert_allclose(env[3:6] - w[3:6], 0.5 * R[:, 2])
    extra = ck.external_wrench(robot, gamma=0.0, wrench=[1, 2, 3, 4, 5, 6], gravity=False)
    np.testing.assert_allclose(extra, [1, 2, 3, 4, 5, 6, 0])


def test_external_wrench_bad_input(cdsmg_b):
    with pytest.raises(ck.InputError, match="pulley_load"):
        ck.external_wrench(cdsmg_b, pulley_load="floor")
    with pytest.raises(ck.ShapeError, match=r"wrench: expected shape \(\.\.\., 6\)"):
        ck.external_wrench(cdsmg_b, wrench=[1, 2, 3])
    with pytest.raises(ck.ShapeError, match=r"rotation: expected shape \(\.\.\., 3, 3\)"):
        ck.external_wrench(cdsmg_b, np.eye(2))
    robot = ck.load_robot(EXAMPLES / "spatial-8.yaml")
    with pytest.raises(ck.InputError, match="gamma: spatial-8 has no pulley"):
        ck.external_wrench(robot, gamma=0.5)


# ----------------------------------------------------------------------------- self-check
@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_self_check_tensions(cdsmg_b, backend):
    res = ck.solve_tensions(cdsmg_b, [0.0, 0.0, 1.2], gamma=0.5, backend=backend)
    assert res.feasible and res.status == "ok" and res.method == "exact"
    np.testing.assert_allclose(res.tensions, SELF_CHECK, atol=0.006)
    # Pulley equilibrium r_p (tau1 - tau2) + gamma_e = 0 (design section 5).
    assert 0.04 * (res.tensions[0] - res.tensions[1]) + 0.5 == pytest.approx(0, abs=1e-12)
    rw = 0.02
    t = res.tensions
    np.testing.assert_allclose(
        res.motor_torques, rw * np.array([2 * t[1] + t[2], t[0] - t[1], t[3] + t[4], t[5] + t[6]])
    )


def test_environment_mode_differs(cdsmg_b):
    a = ck.solve_tensions(cdsmg_b, [0.0, 0.0, 1.2], gamma=0.5)
    b = ck.solve_tensions(cdsmg_b, [0.0, 0.0, 1.2], gamma=0.5, pulley_load="environment")
    assert a.feasible and b.feasible
    assert np.abs(a.tensions - b.tensions).max() > 0.1
    # Independent balance from the cable forces -tau_i u_i at B_i (design section 5):
    # the pulley row is the same in both modes, r_p (tau_1 - tau_2) + gamma = 0 ...
    for res in (a, b):
        assert 0.04 * (res.tensions[0] - res.tensions[1]) + 0.5 == pytest.approx(0, abs=1e-10)
    # ... the forces hold the weight in both, and the cables' moment about P is zero in the
    # platform mode (the load is internal) but balances the environment's 0.5 N m about z.
    p = np.array([0.0, 0.0, 1.2])
    v = p + cdsmg_b.anchors - cdsmg_b.exit_points
    u = v / np.linalg.norm(v, axis=1, keepdims=True)
    for res, moment in ((a, [0, 0, 0]), (b, [0, 0, -0.5])):
        f = -res.tensions[:, None] * u
        np.testing.assert_allclose(f.sum(axis=0), [0, 0, 8.0 * 9.81], atol=1e-9)
        np.testing.assert_allclose(np.cross(cdsmg_b.anchors, f).sum(axis=0), moment, atol=1e-9)


# ----------------------------------------------------------------------------- equilibrium
@settings(max_examples=20, deadline=None, derandomize=True)
@given(seed=st.integers(0, 2**32 - 1), backend=st.sampled_from(["numpy", "numba"]))
def test_every_tension_balances_the_wrench(named, seed, backend):
    _, robot = named
    rng = np.random.default_rng(seed)
    p, rpy, gamma = random_poses(robot, 6, rng)
    for method in methods(robot):
        if method == "qp" and backend == "numpy":
            continue  # SLSQP reference: compared separately
        res = ck.solve_tensions(robot, p, rpy=rpy, gamma=gamma, method=method, backend=backend)
        R = None if rpy is None else rotation_from_rpy(rpy)
        W = ck.wrench_matrix(robot, p, R)
        we = ck.external_wrench(robot, R, gamma=gamma)
        eq = np.einsum("nij,nj->ni", W, res.tensions) + we
        ok = res.status != "singular"
        # Backward-stable solves: the equilibrium error scales with the tensions' size.
        scale = 1.0 + np.abs(res.tensions).max(axis=-1, keepdims=True)
        assert np.all(np.abs(eq[ok]) <= 1e-10 * scale[ok] * np.abs(W[ok]).sum(-1).max())
        np.testing.assert_allclose(np.linalg.norm(eq, axis=-1)[ok], res.residual[ok], atol=1e-9)
        lo, hi = robot.tension_limits.T
        f = res.feasible
        assert np.all(res.tensions[f] >= lo - 1e-9) and np.all(res.tensions[f] <= hi + 1e-9)
        np.testing.assert_allclose(
            res.margin[f], np.minimum(res.tensions - lo, hi - res.tensions).min(-1)[f]
        )
        assert np.all(np.isfinite(res.tensions))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_matches_numpy(named, seed):
    _, robot = named
    rng = np.random.default_rng(seed)
    p, rpy, gamma = random_poses(robot, 80, rng)
    for method in methods(robot):
        a = ck.solve_tensions(robot, p, rpy=rpy, gamma=gamma, method=method, backend="numba")
        b = ck.solve_tensions(robot, p, rpy=rpy, gamma=gamma, method=method, backend="numpy")
        np.testing.assert_array_equal(a.status, b.status)
        np.testing.assert_array_equal(a.feasible, b.feasible)
        both = a.feasible & b.feasible
        # The numpy QP reference is SciPy's SLSQP (tolerance 1e-14 on the objective).
        tol = 1e-5 if method == "qp" else 1e-9
        np.testing.assert_allclose(a.tensions[both], b.tensions[both], atol=tol)
        if method != "qp":
            np.testing.assert_allclose(a.tensions, b.tensions, atol=1e-9)
        np.testing.assert_allclose(a.motor_torques[both], b.motor_torques[both], atol=tol)
        np.testing.assert_allclose(a.margin[both], b.margin[both], atol=tol)


@pytest.mark.parametrize("name", ["cdsmg-a", "planar-point-3", "planar-body-4", "spatial-8"])
def test_qp_is_the_minimum_norm(name):
    robot = ck.load_robot(ROBOTS[name])
    rng = np.random.default_rng(9)
    p, rpy, gamma = random_poses(robot, 300, rng)
    qp = ck.solve_tensions(robot, p, rpy=rpy, gamma=gamma, method="qp")
    cf = ck.solve_tensions(robot, p, rpy=rpy, gamma=gamma, method="closed-form")
    # Anything the closed form finds feasible, the exact QP finds feasible, with a
    # smaller (or equal) norm.
    assert np.all(qp.feasible[cf.feasible])
    both = qp.feasible & cf.feasible
    nq = np.linalg.norm(qp.tensions, axis=-1)[both]
    nc = np.linalg.norm(cf.tensions, axis=-1)[both]
    assert np.all(nq <= nc + 1e-9)
    assert qp.feasible.any() and (~qp.feasible).any() or qp.feasible.all()
    # Random feasible points (mixtures of QP solutions at one pose are not available, so
    # perturb the optimum along the null space of W): never a smaller norm.
    R = None if rpy is None else rotation_from_rpy(rpy)
    W = ck.wrench_matrix(robot, p, R)
    lo, hi = robot.tension_limits.T
    for k in np.flatnonzero(qp.feasible)[:40]:
        N = np.linalg.svd(W[k])[2][W.shape[-2] :].T
        for _ in range(20):
            t = qp.tensions[k] + N @ rng.normal(scale=2.0, size=N.shape[1])
            if np.all(t >= lo) and np.all(t <= hi):
                assert t @ t >= qp.tensions[k] @ qp.tensions[k] - 1e-9


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_qp_infeasible_returns_least_norm_equilibrium(backend):
    robot = ck.load_robot("cdsmg-a")
    rng = np.random.default_rng(4)
    p, _, gamma = random_poses(robot, 200, rng)
    res = ck.solve_tensions(robot, p, gamma=gamma, method="qp", backend=backend)
    bad = res.status == "infeasible"
    assert bad.any() and not res.feasible[bad].any()
    W = ck.wrench_matrix(robot, p[bad])
    we = ck.external_wrench(robot, gamma=np.broadcast_to(gamma, (200,))[bad])
    least = -np.einsum("nij,nj->ni", np.linalg.pinv(W), we)
    np.testing.assert_allclose(res.tensions[bad], least, atol=1e-8)


def test_improved_closed_form_fixes_violated_tensions():
    # Pott et al. (2009): where the plain closed form leaves a bound, the improved method
    # fixes that tension at its limit and redistributes.
    robot = ck.load_robot(EXAMPLES / "planar-body-4.yaml")
    rng = np.random.default_rng(3)
    p, rpy, _ = random_poses(robot, 400, rng)
    R = rotation_from_rpy(rpy)
    res = ck.solve_tensions(robot, p, rpy=rpy, method="closed-form")
    W = ck.wrench_matrix(robot, p, R)
    we = ck.external_wrench(robot, R)
    lo, hi = robot.tension_limits.T
    tm = 0.5 * (lo + hi)
    plain = tm - np.einsum("nij,nj->ni", np.linalg.pinv(W), we + W @ tm)
    plain_ok = np.all((plain >= lo - 1e-9) & (plain <= hi + 1e-9), axis=-1)
    np.testing.assert_allclose(res.tensions[plain_ok], plain[plain_ok], atol=1e-9)
    rescued = res.feasible & ~plain_ok
    assert rescued.any()
    at_bound = np.isclose(res.tensions[rescued], lo) | np.isclose(res.tensions[rescued], hi)
    assert at_bound.any(axis=-1).all()


def test_translational_model_of_cdsmg_b(cdsmg_b):
    res = ck.solve_tensions(
        cdsmg_b, [[0, 0, 1.2], [0.5, 0.3, 1.5]], gamma=0.2, model="translational"
    )
    assert res.method == "qp" and res.feasible.all()
    W = ck.wrench_matrix(cdsmg_b, [[0, 0, 1.2], [0.5, 0.3, 1.5]], model="translational")
    we = ck.external_wrench(cdsmg_b, gamma=0.2, model="translational")
    np.testing.assert_allclose(np.einsum("nij,nj->ni", W, res.tensions) + we, 0, atol=1e-9)


def test_batch_equals_loop(named):
    _, robot = named
    rng = np.random.default_rng(5)
    p, rpy, gamma = random_poses(robot, 6, rng)
    shape = (2, 3)
    g = np.broadcast_to(gamma, (6,))
    res = ck.solve_tensions(
        robot,
        p.reshape(shape + (3,)),
        rpy=None if rpy is None else rpy.reshape(shape + (3,)),
        gamma=g.reshape(shape),
        backend="numpy",
    )
    assert res.tensions.shape == shape + (robot.n_cables,)
    flat = res.tensions.reshape(6, -1)
    for i in range(6):
        one = ck.solve_tensions(robot, p[i], rpy=None if rpy is None else rpy[i], gamma=g[i])
        np.testing.assert_allclose(one.tensions, flat[i], atol=1e-6)
        assert one.status == res.status.reshape(-1)[i]


# ----------------------------------------------------------------------------- degenerate
def _singular_robot(cdsmg_b):
    # Cable 5 duplicated onto cable 4: two identical columns of W.
    a, b = cdsmg_b.exit_points.copy(), cdsmg_b.anchors.copy()
    a[4], b[4] = a[3], b[3]
    return cdsmg_b.replace(exit_points=a, anchors=b)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_singular_wrench_matrix_is_flagged(cdsmg_b, backend):
    robot = _singular_robot(cdsmg_b)
    p = np.array([[0.0, 0.0, 1.2], [0.3, 0.2, 1.4]])
    assert np.all(reciprocal_condition(ck.wrench_matrix(robot, p)) < 1e-12)
    res = ck.solve_tensions(robot, p, gamma=0.5, backend=backend)
    np.testing.assert_array_equal(res.status, ["singular", "singular"])
    assert not res.feasible.any()
    np.testing.assert_array_equal(res.tensions, 0.0)
    assert np.all(res.margin == -np.inf) and np.all(np.isfinite(res.residual))


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("method", ["closed-form", "qp"])
def test_singular_redundant_is_flagged(backend, method):
    robot = ck.load_robot("cdsmg-a")
    a, b = robot.exit_points.copy(), robot.anchors.copy()
    a[4], b[4] = a[3], b[3]
    robot = robot.replace(exit_points=a, anchors=b)
    # Now every cable is parallel to one of two directions: W has rank 3 < 4.
    res = ck.solve_tensions(robot, [0.0, 0.0, 1.2], gamma=0.1, method=method, backend=backend)
    assert res.status == "singular" and not res.feasible


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_zero_length_branch_gives_singular(cdsmg_b, backend):
    p = cdsmg_b.exit_points[2] - cdsmg_b.anchors[2]
    res = ck.solve_tensions(cdsmg_b, np.stack([p, [0, 0, 1.2]]), gamma=0.5, backend=backend)
    np.testing.assert_array_equal(res.status, ["singular", "ok"])
    assert np.all(np.isfinite(res.tensions))


# ----------------------------------------------------------------------------- verdicts
def test_violations_list_the_bounds(cdsmg_b):
    robot = cdsmg_b.replace(tension_limits=np.tile([10.0, 20.0], (7, 1)))
    res = ck.solve_tensions(robot, [0.0, 0.0, 1.2], gamma=0.5)
    assert res.status == "out-of-bounds" and not res.feasible
    v = tension_violations(robot, res.tensions)
    kinds = {(x["kind"], x["name"]) for x in v}
    # Self-check tensions: 6.26 < 10 (cable 1), 27.14 > 20 (cable 3), 20.11 > 20 (cable 7).
    assert kinds == {("tension_min", "1"), ("tension_max", "3"), ("tension_max", "7")}
    for x in v:
        assert x["limit"] in (10.0, 20.0)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_motor_torque_limits(cdsmg_b, backend):
    robot = cdsmg_b.replace(motor_torque_limit=np.array([np.inf, np.inf, 0.5, np.inf]))
    res = ck.solve_tensions(robot, [0.0, 0.0, 1.2], gamma=0.5, backend=backend)
    # Gamma_C = r_w (tau4 + tau5) = 0.02 (18.12 + 14.21) = 0.647 N m > 0.5.
    assert res.status == "out-of-bounds" and not res.feasible
    v = tension_violations(robot, res.tensions)
    assert [(x["kind"], x["name"]) for x in v] == [("motor_torque", "C")]
    assert v[0]["value"] == pytest.approx(0.02 * (18.12 + 14.21), abs=1e-3)


def test_bad_arguments(cdsmg_b):
    with pytest.raises(ck.InputError, match="method 'exact' needs a square"):
        ck.solve_tensions(ck.load_robot("cdsmg-a"), [0, 0, 1.2], method="exact")
    with pytest.raises(ck.InputError, match="method: expected"):
        ck.solve_tensions(cdsmg_b, [0, 0, 1.2], method="simplex")
    with pytest.raises(ck.InputError, match="backend: expected"):
        ck.solve_tensions(cdsmg_b, [0, 0, 1.2], backend="cuda")
    with pytest.raises(ck.ShapeError, match="position"):
        ck.solve_tensions(cdsmg_b, [0, 1.2])
    with pytest.raises(ck.ShapeError, match=r"tensions: expected shape \(7,\)"):
        tension_violations(cdsmg_b, np.zeros(5))


@pytest.mark.parametrize("backend", ["numpy", "numba"])
def test_non_finite_input_is_an_error_not_a_nan(cdsmg_b, backend):
    p = [0.0, 0.0, 1.2]
    with pytest.raises(ck.InputError, match=r"position: expected finite .* index \(2,\)"):
        ck.solve_tensions(cdsmg_b, [0.0, 0.0, np.inf], backend=backend)
    with pytest.raises(ck.InputError, match=r"gamma: expected finite .* index \(1,\)"):
        ck.solve_tensions(cdsmg_b, p, gamma=[0.5, np.nan], backend=backend)
    with pytest.raises(ck.InputError, match="wrench: expected finite"):
        ck.solve_tensions(cdsmg_b, p, wrench=[0, 0, np.nan, 0, 0, 0], backend=backend)
    with pytest.raises(ck.InputError, match="rpy: expected finite"):
        ck.solve_tensions(cdsmg_b, p, rpy=[np.nan, 0, 0], backend=backend)
    with pytest.raises(ck.InputError, match="gamma: expected a finite number"):
        ck.external_wrench(cdsmg_b, gamma=np.inf)


@pytest.mark.parametrize("name", ["cdsmg-a", "spatial-8"])
def test_qp_warm_start_does_not_change_results(name):
    # The kernel tries the previous pose's active set first; the answer must not depend on
    # the order of the poses.
    robot = ck.load_robot(ROBOTS[name])
    t = np.linspace(0.0, 1.0, 300)[:, None]
    b = robot.workspace_bounds
    p = b[:, 0] + (0.15 + 0.7 * t) * (b[:, 1] - b[:, 0])
    rpy = np.c_[0.2 * t, -0.1 * t, 0.3 * t] if robot.motion == "spatial" else None
    gamma = 0.4 * np.sin(6 * t[:, 0]) if robot.has_loop else 0.0
    fwd = ck.solve_tensions(robot, p, rpy=rpy, gamma=gamma, method="qp", backend="numba")
    g_rev = gamma[::-1] if robot.has_loop else 0.0
    rev = ck.solve_tensions(
        robot,
        p[::-1],
        rpy=None if rpy is None else rpy[::-1],
        gamma=g_rev,
        method="qp",
        backend="numba",
    )
    np.testing.assert_array_equal(fwd.status, rev.status[::-1])
    np.testing.assert_allclose(fwd.tensions, rev.tensions[::-1], atol=1e-9)
    assert fwd.feasible.any()


@pytest.mark.parametrize(
    "options",
    [
        {"wrench": "batch"},
        {"wrench": "one", "gamma": "batch"},
        {"rpy": True, "gamma": "batch"},
        {"gamma": 0.3, "pulley_load": "environment"},
        {"gamma": "batch", "model": "translational"},
    ],
    ids=["wrench", "wrench+gamma", "rotated", "environment", "translational"],
)
def test_kernel_matches_numpy_with_options(cdsmg_b, options):
    rng = np.random.default_rng(8)
    n = 120
    p = rng.uniform([-1, -1, 0.8], [1, 1, 2], (n, 3))
    kw = dict(options)
    if kw.get("wrench") == "batch":
        kw["wrench"] = rng.normal(size=(n, 6))
    elif kw.get("wrench") == "one":
        kw["wrench"] = rng.normal(size=6)
    if kw.get("gamma") == "batch":
        kw["gamma"] = rng.uniform(-0.5, 0.5, n)
    if kw.get("rpy"):
        kw["rpy"] = rng.uniform(-0.02, 0.02, (n, 3))
    a = ck.solve_tensions(cdsmg_b, p, backend="numba", **kw)
    b = ck.solve_tensions(cdsmg_b, p, backend="numpy", **kw)
    np.testing.assert_array_equal(a.status, b.status)
    both = a.feasible & b.feasible
    assert both.any()
    np.testing.assert_allclose(a.tensions[both], b.tensions[both], atol=1e-7)
    np.testing.assert_allclose(a.residual[both], b.residual[both], atol=1e-8)


# ------------------------------------------------------------------ TensionOptions
def test_tension_options_give_the_same_tensions_as_the_keywords():
    robot = ck.load_robot("cdsmg-b")
    p = np.array([[0.0, 0.0, 1.2], [0.3, -0.2, 1.0]])
    for method in ("qp", "closed-form", "max-margin"):
        by_keywords = ck.solve_tensions(robot, p, gamma=0.3, method=method, model="full")
        opts = ck.TensionOptions(method=method, model="full")
        by_options = ck.solve_tensions(robot, p, gamma=0.3, options=opts)
        np.testing.assert_array_equal(by_options.tensions, by_keywords.tensions)
        np.testing.assert_array_equal(by_options.status, by_keywords.status)


def test_tension_options_are_frozen_and_checked_by_field():
    opts = ck.TensionOptions(method="qp")
    with pytest.raises(dataclasses.FrozenInstanceError):
        opts.method = "exact"
    for field, bad in (
        ("method", "least-squares"),
        ("backend", "gpu"),
        ("model", "rigid"),
        ("pulley_load", "frame"),
        ("method", 3),
    ):
        with pytest.raises(InputError, match=rf"^{field}: expected one of"):
            ck.TensionOptions(**{field: bad})


def test_tension_options_and_keywords_together_are_refused():
    robot = ck.load_robot("cdsmg-b")
    with pytest.raises(InputError, match="options: give method in the TensionOptions"):
        ck.solve_tensions(robot, [0, 0, 1.2], method="qp", options=ck.TensionOptions())
    with pytest.raises(InputError, match="options: expected a TensionOptions, got dict"):
        ck.solve_tensions(robot, [0, 0, 1.2], options={"method": "qp"})
