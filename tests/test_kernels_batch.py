"""Batch solves by method and the thread split of the sequential kernels.

A command compiles only the tension method it uses (checked in a fresh process through the
dispatchers' compiled signatures), and splitting a batch over threads changes no number: the
QP's warm-start runs start at the same poses whatever the thread count, so the results are
identical to the last bit with one thread and with several.
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
import cablekit.kernels.batch as batch
from cablekit.kernels.batch import run_threads
from cablekit.trajectory import joint_space_profile, reference_trajectory

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"


@pytest.mark.parametrize("pieces", [1, 8])
@pytest.mark.parametrize("threads", [1, 2, 3, 5])
@pytest.mark.parametrize(
    ("n", "align", "min_items"), [(0, 1, 1), (10, 1, 1), (1000, 64, 100), (100_000, 64, 256)]
)
def test_run_threads_covers_the_range_once_in_aligned_blocks(
    monkeypatch, threads, n, align, min_items, pieces
):
    monkeypatch.setattr(batch, "thread_count", lambda: threads)
    calls = []
    lock = threading.Lock()

    def fn(a, b):
        with lock:
            calls.append((a, b, threading.get_ident()))

    run_threads(fn, n, align=align, min_items=min_items, pieces=pieces)
    used = {t for _, _, t in calls}
    calls = sorted((a, b) for a, b, _ in calls)
    assert calls[0][0] == 0 and calls[-1][1] == n
    assert all(b0 == a1 for (_, b0), (a1, _) in zip(calls[:-1], calls[1:], strict=True))
    assert all(a % align == 0 and a <= b for a, b in calls)
    assert len(calls) <= max(1, threads * pieces)
    assert len(used) <= max(1, threads)
    if n < 2 * min_items or threads == 1:
        assert calls == [(0, n)]
    elif n == 100_000:
        # enough items for every block asked for: threads x pieces of them
        assert len(calls) == threads * pieces


def test_run_threads_raises_the_first_error(monkeypatch):
    monkeypatch.setattr(batch, "thread_count", lambda: 2)

    def fn(a, b):
        if a > 0:
            raise ValueError("second block")

    with pytest.raises(ValueError, match="second block"):
        run_threads(fn, 100)


def _one_and_many(monkeypatch, compute):
    monkeypatch.setattr(batch, "thread_count", lambda: 1)
    one = compute()
    monkeypatch.setattr(batch, "thread_count", lambda: 3)
    return one, compute()


@pytest.mark.parametrize("method", ["qp", "closed-form", "min-inf-norm"])
def test_tensions_on_threads_equal_one_thread_exactly(monkeypatch, method):
    robot = ck.load_robot(EXAMPLES / "spatial-8.yaml")
    rng = np.random.default_rng(11)
    b = robot.workspace_bounds
    p = rng.uniform(b[:, 0], b[:, 1], (1500, 3))
    rpy = rng.uniform(-0.2, 0.2, (1500, 3))

    def solve():
        return ck.solve_tensions(robot, p, rpy=rpy, method=method, backend="numba")

    one, many = _one_and_many(monkeypatch, solve)
    np.testing.assert_array_equal(one.tensions, many.tensions)
    np.testing.assert_array_equal(one.status, many.status)
    np.testing.assert_array_equal(one.margin, many.margin)
    assert one.feasible.any() and not one.feasible.all()


def test_trajectory_on_threads_equals_one_thread_exactly(monkeypatch):
    robot = ck.load_robot("cdsmg-a")  # redundant: the QP, warm-started along the samples
    traj = reference_trajectory()

    def profile():
        return joint_space_profile(robot, traj, rate=20.0)

    one, many = _one_and_many(monkeypatch, profile)
    assert len(one.t) > 1024
    for name in ("tensions", "cable_lengths", "motor_angles", "motor_torques"):
        np.testing.assert_array_equal(getattr(one, name), getattr(many, name))
    np.testing.assert_array_equal(one.status, many.status)


ONLY_EXACT = """
import numpy as np, cablekit as ck
from cablekit.kernels import batch, solve
res = ck.solve_tensions(ck.load_robot("cdsmg-b"), np.tile([0.0, 0.0, 1.2], (64, 1)), gamma=0.5)
assert res.feasible.all()
# The batch kernels are what Python calls (a kernel loaded from Numba's cache registers its
# signature there, not on the solves it inlines, so those are not counted).
print(len(batch._exact_batch.signatures), len(batch._qp_batch.signatures),
      sum(len(k.signatures) for k in batch._LP_BATCH.values()),
      len(batch._closed_form_batch.signatures),
      len(solve.solve_one.signatures))
"""


def test_a_square_robot_compiles_the_exact_solve_only():
    env = dict(os.environ, PYTHONPATH=str(Path(ck.__file__).resolve().parents[1]))
    out = subprocess.run(
        [sys.executable, "-c", ONLY_EXACT], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.split() == ["1", "0", "0", "0", "0"]


LIMITS = """
import numpy as np
from cablekit.kernels import batch
from cablekit.kernels.solve import METHODS
rng = np.random.default_rng(5)
N, n, m = 40, 3, 5
W, w = rng.normal(size=(N, n, m)), 0.1 * rng.normal(size=(N, n))
lo, hi = np.full(m, 0.5), np.full(m, 20.0)
for method in ("qp", "max-margin"):
    for lims in ((lo, hi), (np.tile(lo, (N, 1)), np.tile(hi, (N, 1)) + rng.uniform(0, 1, (N, m)))):
        out = (np.zeros((N, m)), np.zeros(N, np.int8), np.zeros(N), np.zeros(N), np.zeros((N, 0)))
        batch.solve_batch(METHODS[method], W, w, np.full(N, batch.SOLVE, np.int8), *lims,
                          np.zeros((0, m)), np.zeros(0), 64, *out)
lp = [batch._LP_BATCH[METHODS[k]] for k in ("min-1-norm", "min-inf-norm", "max-margin")]
print(len(batch._qp_batch.signatures), *(len(k.signatures) for k in lp))
"""


def test_shared_and_per_pose_limits_share_one_compiled_kernel():
    # The catenary statics and workspace pass limits per pose, the straight ones shared
    # limits: one specialisation of each method's kernel for both, and only the LP
    # distribution used is compiled.
    env = dict(os.environ, PYTHONPATH=str(Path(ck.__file__).resolve().parents[1]))
    out = subprocess.run(
        [sys.executable, "-c", LIMITS], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.split() == ["1", "0", "0", "1"]


SHARED = """
import numpy as np, cablekit as ck
from cablekit.kernels import batch, ik, tensions
from cablekit.simulation import drive_from_trajectory
from cablekit.trajectory import _kernels, joint_space_profile, reference_trajectory
robot, traj = ck.load_robot("cdsmg-b"), reference_trajectory()
joint_space_profile(robot, traj, rate=20.0)  # read-only torque limits of the robot file
ck.solve_tensions(robot, np.tile([0.0, 0.0, 1.2], (64, 1)), gamma=0.5)
drive_from_trajectory(robot, traj, rate=20.0, pretension=True)
print(len(batch._exact_batch.signatures), len(_kernels.joint_space_geometry.signatures),
      len(ik.inverse_kinematics_kernel.signatures), len(tensions.wrench_batch.signatures))
"""


def test_trajectory_statics_and_pretension_share_one_compiled_solve():
    # One specialisation of the exact solve for the statics and the trajectory paths, and
    # the pre-tensioned drive of a simulation through the trajectory's own joint-space
    # pass: no inverse-kinematics or statics wrench kernel of its own.
    env = dict(os.environ, PYTHONPATH=str(Path(ck.__file__).resolve().parents[1]))
    out = subprocess.run(
        [sys.executable, "-c", SHARED], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.split() == ["1", "1", "0", "1"]
