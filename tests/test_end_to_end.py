"""Every example robot through the whole chain, each step checked by a computation written
here from the geometry (not by the code under test):

validate -> IK/FK round trip (with orientation where the platform turns) -> statics (the
minimum-norm tensions against a bounded least-squares solve) -> wrench-feasible workspace
with an added wrench box (each point against a linear program) -> trajectory with
orientation -> export -> reconstruction from the exported motor angles -> elastic simulation
-> 3-D view.

The robots: a planar body on 4 cables in the x-y plane, a point mass on 3 cables in the x-z
plane, a spatial platform on 8 cables and one on 12 (redundant by two and six).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from scipy import sparse
from scipy.optimize import linprog

import cablekit as ck
from cablekit.cli import main
from cablekit.orientation import robot_rotates
from cablekit.simulation import simulate
from cablekit.trajectory import (
    joint_space_profile,
    load_waypoints,
    read_motor_log,
    reconstruct_trajectory,
)
from cablekit.workspace import evaluate_workspace

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"

# Per robot: waypoints (with orientation where the platform turns), a pose away from home
# for the IK/FK round trip, the added-wrench half-widths on the robot's wrench rows, and a
# small workspace box with its step.
CASES = {
    "planar-body-4": dict(
        waypoints="t,x,y,z,yaw\n0,0,0,0,0\n1.5,0.2,0.1,0,0.25\n3,-0.1,-0.15,0,-0.2\n",
        pose=([0.15, -0.1, 0.0], [0.0, 0.0, 0.2]),
        half_widths={0: 2.0, 1: 2.0, 5: 0.1},
        bounds=[-0.5, 0.5, -0.4, 0.4, 0.0, 0.0],
        step=0.1,
    ),
    "planar-xz-point-3": dict(
        waypoints="t,x,y,z\n0,0,0,0\n1.5,0.3,0,0.2\n3,-0.2,0,-0.3\n",
        pose=([0.25, 0.0, -0.3], None),
        half_widths={0: 3.0, 2: 3.0},
        bounds=[-0.8, 0.8, 0.0, 0.0, -1.0, 0.9],
        step=0.1,
    ),
    "spatial-8": dict(
        waypoints=(
            "t,x,y,z,roll,pitch,yaw\n0,0,0,1.5,0,0,0\n1.5,0.3,0.2,1.7,0.1,-0.05,0.3\n"
            "3,-0.2,-0.1,1.4,-0.08,0.06,-0.2\n"
        ),
        pose=([0.4, -0.3, 1.8], [0.1, -0.15, 0.3]),
        half_widths={0: 10.0, 1: 10.0, 2: 10.0, 3: 1.0, 4: 1.0, 5: 1.0},
        bounds=[-1.5, 1.5, -1.0, 1.0, 0.5, 2.5],
        step=0.5,
    ),
    "spatial-12": dict(
        waypoints=(
            "t,x,y,z,roll,pitch,yaw\n0,0,0,2,0,0,0\n2,0.8,-0.5,2.4,0.1,0.05,0.4\n"
            "4,-0.6,0.4,1.6,-0.1,0.08,-0.3\n"
        ),
        pose=([1.0, 0.6, 2.5], [-0.1, 0.12, -0.4]),
        half_widths={0: 50.0, 1: 50.0, 2: 50.0, 3: 5.0, 4: 5.0, 5: 5.0},
        bounds=[-2.5, 2.5, -1.5, 1.5, 0.5, 3.5],
        step=0.75,
    ),
}


def _robot(name):
    return ck.load_robot(EXAMPLES / f"{name}.yaml")


def _rotation(robot, rpy):
    return np.eye(3) if rpy is None else ck.rotation_from_rpy(rpy)


def _lengths(robot, p, R):
    """|p + R b_i - a_i| (m), from the geometry."""
    return np.linalg.norm(np.asarray(p) + robot.anchors @ R.T - robot.exit_points, axis=-1)


def _wrench_matrix(robot, p, R):
    """The robot's rows of W (cable i pulls the platform along -u_i, with u_i from the exit
    point to the anchor), from the geometry."""
    r = robot.anchors @ R.T
    v = np.asarray(p) + r - robot.exit_points
    u = v / np.linalg.norm(v, axis=1)[:, None]
    full = -np.vstack([u.T, np.cross(r, u).T])
    return full[list(robot.wrench_rows())]


def _gravity_wrench(robot, R):
    """The weight as a force and a moment about P (N, N m), full 6 rows."""
    f = robot.mass * np.asarray(robot.gravity)
    return np.concatenate([f, np.cross(R @ robot.center_of_mass, f)])


def _assert_least_norm(W, w, tau, lo, hi, tol=1e-7):
    """The KKT certificate of min |tau|^2 subject to W tau + w = 0, lo <= tau <= hi (a
    convex QP: the conditions are sufficient): equilibrium, bounds, tau = W^T lam + mu with
    mu = 0 on the free cables, mu >= 0 at the lower and mu <= 0 at the upper limit."""
    np.testing.assert_allclose(W @ tau + w, 0.0, atol=1e-9)
    at_lo, at_hi = np.isclose(tau, lo, atol=tol), np.isclose(tau, hi, atol=tol)
    free = ~(at_lo | at_hi)
    assert np.all(tau >= lo - tol) and np.all(tau <= hi + tol)
    lam = np.linalg.lstsq(W[:, free].T, tau[free], rcond=None)[0]
    np.testing.assert_allclose(W[:, free].T @ lam, tau[free], atol=tol * max(1.0, tau.max()))
    mu = tau - W.T @ lam
    assert np.all(mu[at_lo] >= -tol) and np.all(mu[at_hi] <= tol), mu


def _lp_margin(W, wrenches, lo, hi):
    """The largest t such that every wrench of ``wrenches`` is balanced by tensions in
    [lo + t, hi - t] (each wrench by its own tensions), -inf where there is none.

    One LP over a copy of the tensions per wrench and the common t: maximise t subject to
    W tau_k = -w_k and lo + t <= tau_k <= hi - t for every k. The t that wrench k admits
    alone form a half-line (-inf, t_k] (a smaller t only widens the box), so the optimum is
    the smallest t_k, the margin of the wrench LPs one by one."""
    r, n = W.shape
    k = len(wrenches)
    c = np.zeros(k * n + 1)
    c[-1] = -1.0  # variables (tau_1, ..., tau_k, t): maximise t
    eye, ones = sparse.identity(k * n, format="csr"), sparse.csr_matrix(np.ones((k * n, 1)))
    A_ub = sparse.vstack([sparse.hstack([-eye, ones]), sparse.hstack([eye, ones])], format="csr")
    b_ub = np.concatenate([np.tile(-lo, k), np.tile(hi, k)])
    A_eq = sparse.hstack([sparse.block_diag([W] * k), sparse.csr_matrix((k * r, 1))], format="csr")
    b_eq = -np.concatenate(wrenches)
    free = [(None, None)] * (k * n + 1)
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=free)
    return -res.fun if res.status == 0 else -np.inf


@pytest.fixture(params=sorted(CASES), ids=str)
def case(request):
    return request.param, _robot(request.param), CASES[request.param]


def test_validate(case, capsys):
    name, _, _ = case
    assert main(["validate", str(EXAMPLES / f"{name}.yaml")]) == 0
    assert capsys.readouterr().out.startswith("ok")


def test_inverse_and_forward_kinematics_round_trip(case):
    name, robot, c = case
    p, rpy = c["pose"]
    R = _rotation(robot, rpy)
    ik = ck.inverse_kinematics(robot, p, rotation=None if rpy is None else R)
    assert ik.ok
    np.testing.assert_allclose(ik.branch_lengths, _lengths(robot, p, R), atol=1e-12)
    fk = ck.forward_kinematics(robot, ik.motor_angles)
    assert fk.ok
    np.testing.assert_allclose(fk.position, p, atol=1e-9)
    np.testing.assert_allclose(fk.rotation, R, atol=1e-9)


def test_statics_is_the_least_norm_solution(case):
    name, robot, c = case
    p, rpy = c["pose"]
    R = _rotation(robot, rpy)
    res = ck.solve_tensions(robot, p, rotation=None if rpy is None else R, method="qp")
    assert res.ok
    W = _wrench_matrix(robot, p, R)
    w = _gravity_wrench(robot, R)[list(robot.wrench_rows())]
    lo, hi = robot.tension_limits[:, 0], robot.tension_limits[:, 1]
    _assert_least_norm(W, w, np.asarray(res.tensions), lo, hi)


def test_the_joint_lp_is_the_smallest_of_the_lps_one_wrench_at_a_time(case):
    """The reference margin of the workspace test, one LP for all wrenches, against one LP per
    wrench (the smallest t), at points inside and outside."""
    name, robot, c = case
    rows = list(robot.wrench_rows())
    lo, hi = robot.tension_limits[:, 0], robot.tension_limits[:, 1]
    b = np.reshape(c["bounds"], (3, 2))
    rng = np.random.default_rng(7)
    R = np.eye(3)
    signs = set()
    for p in rng.uniform(b[:, 0], b[:, 1], size=(6, 3)):
        W = _wrench_matrix(robot, p, R)
        wg = _gravity_wrench(robot, R)[rows]
        size = np.abs(wg).max()  # the weight (N)
        wrenches = [wg + s * size * rng.uniform(-1, 1, len(rows)) for s in (0, 0.1, 0.3, 10)]
        one_by_one = []
        for w in wrenches:
            # variables (tau, t): maximise t; W tau = -w; tau - t >= lo; tau + t <= hi.
            n = W.shape[1]
            cost = np.zeros(n + 1)
            cost[-1] = -1.0
            A_ub = np.block([[-np.eye(n), np.ones((n, 1))], [np.eye(n), np.ones((n, 1))]])
            A_eq = np.hstack([W, np.zeros((W.shape[0], 1))])
            res = linprog(
                cost, A_ub, np.concatenate([-lo, hi]), A_eq, -w, bounds=[(None, None)] * (n + 1)
            )
            one_by_one.append(-res.fun if res.status == 0 else -np.inf)
        for k in (2, 4):  # the weight and a small wrench; then a large one as well
            want = min(one_by_one[:k])
            got = _lp_margin(W, wrenches[:k], lo, hi)
            signs.add(np.sign(want))
            if np.isinf(want):
                assert got == want
            else:
                assert abs(got - want) <= 1e-9 * max(1.0, abs(want)), (p, got, want)
    assert {-1, 1} <= signs  # inside and outside (or out of reach) among them


@pytest.mark.slow
def test_wrench_feasible_workspace_with_a_wrench_box_against_linear_programs(case):
    name, robot, c = case
    box = np.zeros((2, 6))
    for k, h in c["half_widths"].items():
        box[:, k] = (-h, h)
    ws = evaluate_workspace(
        robot, bounds=c["bounds"], step=c["step"], wrench_box=box, margins=False
    )
    rows = list(robot.wrench_rows())
    corners = [np.array(v) for v in itertools.product(*[(box[0, k], box[1, k]) for k in range(6)])]
    lo, hi = robot.tension_limits[:, 0], robot.tension_limits[:, 1]
    X, Y, Z = np.meshgrid(ws.x, ws.y, ws.z, indexing="ij")  # the mask's C order
    points = np.stack([X, Y, Z], axis=-1).reshape(-1, 3)
    mask = np.asarray(ws.ok).reshape(-1)
    assert mask.any() and len(points) == mask.size
    R = np.eye(3)
    checked = 0
    for p, inside in zip(points, mask, strict=True):
        W = _wrench_matrix(robot, p, R)
        wg = _gravity_wrench(robot, R)
        wrenches = {tuple((wg + v)[rows]) for v in corners}
        t = _lp_margin(W, [np.array(w) for w in wrenches], lo, hi)
        if abs(t) < 1e-6:  # on the boundary: either answer is right
            continue
        assert inside == (t > 0), (p, t)
        checked += 1
    assert checked >= 0.9 * mask.size


@pytest.mark.slow
def test_trajectory_export_reconstruct_simulate_view(case, tmp_path, capsys):
    name, robot, c = case
    wp = tmp_path / "wp.csv"
    wp.write_text(c["waypoints"])
    traj = load_waypoints(wp, robot)
    prof = joint_space_profile(robot, traj, rate=100.0)
    assert prof.feasible, prof.violations
    s = prof.sample
    # A point mass's sample has no rotation: the identity.
    rot = np.broadcast_to(np.eye(3), (len(s.t), 3, 3)) if s.rotation is None else s.rotation
    # Lengths from the geometry along the whole trajectory.
    lengths = np.linalg.norm(
        s.position[:, None, :] + np.einsum("tij,mj->tmi", rot, robot.anchors) - robot.exit_points,
        axis=-1,
    )
    np.testing.assert_allclose(prof.branch_lengths, lengths, atol=1e-12)
    # Rotation rates against central differences of R(t): [w]x = R' R^T.
    if robot_rotates(robot):
        h = 1e-6
        tq = np.array([0.7, 1.9, 2.6])
        Rp, Rm = traj.evaluate(tq + h).rotation, traj.evaluate(tq - h).rotation
        R0 = traj.evaluate(tq).rotation
        skew = np.einsum("tij,tkj->tik", (Rp - Rm) / (2 * h), R0)
        w_fd = np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], axis=-1)
        np.testing.assert_allclose(traj.evaluate(tq).angular_velocity, w_fd, atol=1e-7)
    # Tensions balance the profile's wrench on the robot's rows (W from the geometry).
    for k in range(0, len(s.t), 60):
        W = _wrench_matrix(robot, s.position[k], rot[k])
        np.testing.assert_allclose(W @ prof.tensions[k] + prof.external_wrench[k], 0.0, atol=1e-8)
    # Export, then reconstruct the poses from the exported motor angles.
    out = prof.save(tmp_path / "traj.csv", rates=True)
    header = out.read_text().splitlines()[0].split(",")
    assert "alpha" not in header
    t_log, motors = read_motor_log(out, robot)
    rec = reconstruct_trajectory(robot, t_log, motors)
    assert rec.success.all()
    np.testing.assert_allclose(rec.position, s.position, atol=1e-8)
    if s.rotation is not None:
        np.testing.assert_allclose(rec.rotation, s.rotation, atol=1e-8)
    # The 3-D view of the robot playing the waypoints.
    html = tmp_path / "view.html"
    assert (
        main(["view", str(EXAMPLES / f"{name}.yaml"), "--waypoints", str(wp), "-o", str(html)]) == 0
    )
    text = html.read_text()
    assert robot.name in text
    # Elastic simulation along it: starts at rest in equilibrium, ends near the command.
    sim = simulate(robot, traj, duration=float(s.t[-1]), output_rate=50.0)
    assert sim.status == "ok", sim.message
    # The drums pay out the rigid lengths (no pre-tension added), so the platform sinks by
    # the cables' stretch and, on a redundant robot, cables that hold it down may go slack;
    # the pose stays within millimetres of the command.
    assert np.isfinite(sim.position).all() and np.isfinite(sim.tensions).all()
    err = np.linalg.norm(sim.position - sim.reference_position, axis=1)
    assert err.max() < 5e-3
