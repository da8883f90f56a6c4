"""Conformance of the engines that share the kinetostatic core (in the spirit of
scikit-learn's ``check_estimator``).

On random robots built through the spec API (planar and spatial, point masses and rigid
bodies, square and redundant wrench matrices, with near-singular and degenerate poses):

- :func:`cablekit.solve_tensions`, the static workspace (:mod:`cablekit.workspace`) and
  :func:`cablekit.trajectory.joint_space_profile` agree pose by pose on feasibility and on
  the status (``ok``, ``singular`` and ``non-finite`` are the same status everywhere; a pose
  whose limits cannot be met is ``out-of-bounds`` / ``infeasible`` for a tension solve and
  ``tension-limits`` for the workspace: one class, :data:`TENSION_LIMIT_STATUSES`);
- every compiled kernel agrees with its NumPy reference on every flag;
- status codes and labels round-trip through JSON.

Poses whose singularity measure lies within 2 % of the threshold are left out: there the
verdict depends on round-off, which differs between the scalar kernels and the lane kernels
(fused multiply-adds). Motor-torque limits are off in the random robots: a workspace asks
whether *some* tensions satisfy them, a tension solve whether *its* tensions do; the square
case, where the two questions coincide, is checked separately.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

import cablekit as ck
from cablekit.kernels.reference import reciprocal_condition
from cablekit.kernels.status import TENSION_LIMIT_STATUSES, Status, codes, labels
from cablekit.kernels.tolerances import SINGULAR_RCOND
from cablekit.model.io import parse_spec
from cablekit.model.robot import Robot
from cablekit.spatial import rotation_from_rpy
from cablekit.trajectory import joint_space_profile
from cablekit.trajectory.polynomial import TrajectorySample
from cablekit.workspace import build_problem, evaluate_positions

ROWS = {"planar-point": 2, "planar": 3, "point": 3, "spatial": 6}
LIMIT_LABELS = {s.label for s in TENSION_LIMIT_STATUSES}


def random_robot(rng, motion: str, m: int, *, duplicate: float | None = None) -> Robot:
    """A robot of ``m`` cables: exits around and above the workspace, random anchors.

    ``duplicate``: cable 1 copies cable 0 with its exit moved by this distance (m): a pair
    of nearly parallel columns of W (singular for square W when tiny).
    """
    planar = motion.startswith("planar")
    body = motion in ("planar", "spatial")
    cables = []
    for i in range(m):
        if planar:
            ang = 2 * np.pi * (i + rng.uniform(-0.3, 0.3)) / m
            exit_ = [2.0 * np.cos(ang), 1.6 * np.sin(ang) + 0.4, 0.0]
            anchor = [*rng.uniform(-0.1, 0.1, 2), 0.0] if body else [0.0, 0.0, 0.0]
        else:
            ang = 2 * np.pi * (i + rng.uniform(-0.3, 0.3)) / m
            z = 3.0 if (i % 2 == 0 or m <= 4) else rng.uniform(0.0, 1.0)
            exit_ = [2.0 * np.cos(ang), 1.5 * np.sin(ang), z]
            anchor = list(rng.uniform(-0.15, 0.15, 3)) if body else [0.0, 0.0, 0.0]
        cables.append({"name": f"c{i}", "exit": exit_, "anchor": anchor})
    spec = {
        "name": f"random-{motion}-{m}",
        "gravity": [0.0, -9.81, 0.0] if planar else [0.0, 0.0, -9.81],
        "platform": {"motion": motion, "mass": float(rng.uniform(1.0, 8.0))},
        "home": {"position": [0.0, 0.0, 0.0] if planar else [0.0, 0.0, 1.5]},
        "cable_defaults": {
            "tension_limits": [float(rng.uniform(0.5, 2.0)), float(rng.uniform(80, 300))],
            "stiffness": 1.0e5,
            "drum_radius": 0.02,
        },
        "cables": cables,
    }
    if body:
        spec["platform"]["size"] = [0.3, 0.3, 0.0 if planar else 0.2]
    robot = Robot.from_spec(parse_spec(spec, source="<conformance>"))
    if duplicate is None:
        return robot
    # A nearly duplicated cable makes a square W singular at and near home, which a robot
    # file may not declare (the loader checks the static model's rank): the pair is made on
    # the compiled robot instead.
    exits = robot.exit_points.copy()
    anchors = robot.anchors.copy()
    exits[1] = exits[0] + [0.0, duplicate, 0.0]
    anchors[1] = anchors[0]
    return robot.replace(exit_points=exits, anchors=anchors)


def random_poses(rng, robot: Robot, n: int):
    """Positions (n, 3): random, plus degenerate (on an exit) and near-degenerate ones."""
    planar = robot.is_planar
    lo = np.array([-1.2, -0.6, 0.0]) if planar else np.array([-1.2, -1.0, 0.5])
    hi = np.array([1.2, 1.2, 0.0]) if planar else np.array([1.2, 1.0, 2.6])
    P = rng.uniform(lo, hi, (n, 3))
    on_exit = robot.exit_points[0] - robot.anchors[0]
    P[:4] = on_exit + np.array([[0, 0, 0], [1e-10, 0, 0], [1e-6, 0, 0], [1e-3, 0, 0]])
    if planar:
        P[:, 2] = 0.0
    return P


CASES = [
    ("planar-point", 2),
    ("planar-point", 3),
    ("planar-point", 4),
    ("planar", 3),
    ("planar", 4),
    ("planar-point", 6),
    ("point", 3),
    ("point", 4),
    ("point", 7),
    ("spatial", 6),
    ("spatial", 7),
    ("spatial", 8),
]


def _status_class(label: str) -> str:
    return "limits" if label in LIMIT_LABELS else label


def _unambiguous(robot, P, R):
    """Poses whose singularity measure is not within 2 % of the threshold."""
    W = ck.wrench_matrix(robot, P, R)
    rc = reciprocal_condition(W)
    return ~((rc > SINGULAR_RCOND / 1.02) & (rc < SINGULAR_RCOND * 1.02))


def _check_engines(robot, P, R=None):
    """solve_tensions (both backends), the static workspace and, at R = I, the trajectory
    engine agree pose by pose."""
    n = len(P)
    Rb = None if R is None else np.broadcast_to(R, (n, 3, 3))
    a = ck.solve_tensions(robot, P, rotation=Rb, backend="numba")
    b = ck.solve_tensions(robot, P, rotation=Rb, backend="numpy")
    keep = _unambiguous(robot, P, Rb)
    np.testing.assert_array_equal(a.status[keep], b.status[keep])
    np.testing.assert_array_equal(a.feasible[keep], b.feasible[keep])
    np.testing.assert_array_equal(a.feasible, a.status == "ok")
    pr = build_problem(robot, condition="static", rotation=R)
    ws = evaluate_positions(pr, P)
    ws_labels = labels(ws["reason"])
    np.testing.assert_array_equal(ws["mask"][keep], a.feasible[keep])
    cls_a = np.array([_status_class(s) for s in a.status])
    cls_w = np.array([_status_class(s) for s in ws_labels])
    np.testing.assert_array_equal(cls_a[keep], cls_w[keep])
    if R is None:
        z = np.zeros(n)
        sample = TrajectorySample(
            np.arange(n, dtype=float), P, np.zeros((n, 3)), np.zeros((n, 3)), z, z, z
        )
        prof = joint_space_profile(robot, sample, dynamics="static")
        # One dispatch: the same statuses exactly, and the same tensions.
        np.testing.assert_array_equal(prof.tension_status, a.status)
        np.testing.assert_allclose(prof.tensions, a.tensions, rtol=1e-12, atol=1e-9)
    return a, ws_labels


@pytest.mark.parametrize(("motion", "m"), CASES)
@pytest.mark.parametrize("seed", [0, 1])
def test_engines_agree_pose_by_pose(motion, m, seed):
    rng = np.random.default_rng(1000 * seed + 17 * m + len(motion))
    robot = random_robot(rng, motion, m)
    assert len(robot.wrench_rows()) == ROWS[motion]
    P = random_poses(rng, robot, 160)
    a, ws = _check_engines(robot, P)
    # The degenerate pose and the one 0.1 nm from it are singular everywhere.
    assert list(a.status[:2]) == ["singular", "singular"] and list(ws[:2]) == ["singular"] * 2
    if motion in ("planar", "spatial"):
        for rpy in ([0.0, 0.0, 0.3], [0.2, -0.1, 0.0]):
            if motion == "planar" and rpy[0]:
                continue
            _check_engines(robot, P, rotation_from_rpy(np.array(rpy)))


@pytest.mark.parametrize(("motion", "m"), [("planar-point", 2), ("point", 3), ("spatial", 6)])
@pytest.mark.parametrize("delta", [1e-14, 1e-11, 1e-6, 1e-3])
def test_engines_agree_near_singular(motion, m, delta):
    """Two nearly parallel cables: square W from clearly singular (delta = 1e-14 m) to
    merely ill-conditioned; the engines share one singularity test."""
    rng = np.random.default_rng(5)
    robot = random_robot(rng, motion, m, duplicate=delta)
    P = random_poses(rng, robot, 120)
    a, ws = _check_engines(robot, P)
    if delta <= 1e-11:
        # Away from the exits the two columns are parallel to ~delta / l: singular (near an
        # exit, poses 2 and 3, the angle between them is larger).
        assert set(a.status[4:].tolist()) == {"singular"}
        assert set(ws[4:].tolist()) == {"singular"}


@pytest.mark.parametrize(("motion", "m"), [("point", 4), ("spatial", 7), ("spatial", 8)])
def test_redundant_with_a_duplicated_cable_is_not_singular(motion, m):
    """A repeated column leaves a redundant W of full rank: nothing singular from it."""
    rng = np.random.default_rng(11)
    robot = random_robot(rng, motion, m, duplicate=0.0)
    P = random_poses(rng, robot, 100)[4:]
    a, ws = _check_engines(robot, P)
    assert "singular" not in set(a.status.tolist()) | set(ws.tolist())


def test_motor_torque_limits_agree_for_square_w(cdsmg_b):
    """Square W: one tension solution, so the torque verdicts coincide (the weight alone:
    the ``feasible`` condition at gamma = 0, which applies the torque limits)."""
    robot = cdsmg_b.replace(motor_torque_limit=np.full(4, 1.2))
    rng = np.random.default_rng(2)
    b = robot.workspace_bounds
    P = rng.uniform(b[:, 0], b[:, 1], (400, 3))
    st = ck.solve_tensions(robot, P)
    ws = evaluate_positions(build_problem(robot, gamma=[0.0, 0.0]), P)
    np.testing.assert_array_equal(st.feasible, ws["mask"])
    torque = labels(ws["reason"]) == "motor-torque"
    assert torque.any() and np.all(st.status[torque] == "out-of-bounds")


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_overflow_is_non_finite_everywhere(cdsmg_b, backend):
    robot = cdsmg_b.replace(mass=1e308)
    P = np.tile(robot.home_position, (70, 1))
    a = ck.solve_tensions(robot, P, gamma=0.5, backend=backend)
    ws = evaluate_positions(build_problem(robot, condition="static"), P)
    assert set(a.status.tolist()) == {"non-finite"} and not a.feasible.any()
    assert set(labels(ws["reason"]).tolist()) == {"non-finite"} and not ws["mask"].any()
    assert np.all(ws["margin"] == -np.inf)
    z = np.zeros(70)
    sample = TrajectorySample(np.arange(70.0), P, np.zeros((70, 3)), np.zeros((70, 3)), z, z, z)
    prof = joint_space_profile(robot, sample, dynamics="static")
    assert set(prof.tension_status.tolist()) == {"non-finite"} and not prof.feasible


def test_statuses_round_trip_through_json(cdsmg_b):
    rng = np.random.default_rng(4)
    b = cdsmg_b.workspace_bounds
    P = rng.uniform(b[:, 0] - 0.5, b[:, 1] + 0.5, (300, 3))
    P[0] = cdsmg_b.exit_points[2] - cdsmg_b.anchors[2]
    res = ck.solve_tensions(cdsmg_b, P)
    ws = evaluate_positions(build_problem(cdsmg_b), P)
    for lab in (res.status, labels(ws["reason"])):
        back = np.array(json.loads(json.dumps(lab.tolist())))
        np.testing.assert_array_equal(back, lab)
        np.testing.assert_array_equal(labels(codes(back)), lab)
        assert {Status.from_label(s).label for s in back} <= {s.label for s in Status}
    np.testing.assert_array_equal(codes(labels(ws["reason"])), ws["reason"])
