"""Every example robot file loads, validates and runs inverse/forward kinematics and statics."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
from cablekit.cli import main
from cablekit.model.io import yaml_load
from cablekit.model.spec import json_schema

EXAMPLES = sorted((Path(__file__).resolve().parents[1] / "examples" / "robots").glob("*.yaml"))
EXPECTED = {
    # file: (motion, cables, coordinates, wrench rows)
    "planar-point-3": ("planar-point", 3, ("x", "y"), 2),
    "planar-body-4": ("planar", 4, ("x", "y", "yaw"), 3),
    "spatial-8": ("spatial", 8, ("x", "y", "z", "roll", "pitch", "yaw"), 6),
    "spatial-12": ("spatial", 12, ("x", "y", "z", "roll", "pitch", "yaw"), 6),
}


def test_the_listed_examples_exist():
    assert {p.stem for p in EXAMPLES} >= set(EXPECTED)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_loads_and_validates(path, capsys):
    robot = ck.load_robot(path)
    if path.stem in EXPECTED:
        motion, m, coords, n = EXPECTED[path.stem]
        assert robot.motion == motion and robot.n_cables == m
        assert robot.coordinates == coords and len(robot.wrench_rows()) == n
        assert not robot.has_loop
        np.testing.assert_array_equal(robot.drum_from_motor, np.eye(m))
    assert main(["validate", str(path)]) == 0
    assert capsys.readouterr().out.startswith("ok")
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.validate(yaml_load(path.read_text()), json_schema())
    # Each file says where its numbers come from.
    assert "illustrative" in path.read_text() or "from" in path.read_text().split("name:")[0]


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_runs_ik_fk_statics(path):
    robot = ck.load_robot(path)
    rng = np.random.default_rng(0)
    b = robot.workspace_bounds
    centre = 0.5 * (b[:, 0] + b[:, 1])
    half = 0.25 * (b[:, 1] - b[:, 0])
    p = centre + rng.uniform(-1, 1, (20, 3)) * half
    rpy = None
    if robot.motion == "spatial":
        rpy = rng.uniform(-0.15, 0.15, (20, 3))
    elif robot.motion == "planar":
        rpy = np.zeros((20, 3))
        rpy[:, 2] = rng.uniform(-0.2, 0.2, 20)
    ik = ck.inverse_kinematics(robot, p, rpy=rpy)
    assert ik.reachable.all()
    # The straight round trip (ipanema-8's file asks for catenary cables: test_sag_forward).
    fk = ck.forward_kinematics(robot, ik.motor_angles, cable_model="straight")
    assert fk.success.all()
    np.testing.assert_allclose(fk.position, p, atol=1e-8)
    if rpy is not None:
        np.testing.assert_allclose(fk.rpy, rpy, atol=1e-8)
    # Gravity alone at the centre of the workspace: the redundant robot holds it.
    res = ck.solve_tensions(robot, centre, rpy=None if rpy is None else np.zeros(3))
    assert res.feasible and res.method == "qp"
    cf = ck.solve_tensions(
        robot, centre, rpy=None if rpy is None else np.zeros(3), method="closed-form"
    )
    assert cf.feasible


def test_spatial_example_is_fully_constrained():
    # Wrench closure at home: W has full rank and a strictly positive null-space vector.
    robot = ck.load_robot(EXAMPLES[[p.stem for p in EXAMPLES].index("spatial-8")])
    W = ck.wrench_matrix(robot, robot.home_position, robot.home_rotation)
    assert np.linalg.matrix_rank(W) == 6
    N = np.linalg.svd(W)[2][6:].T  # (8, 2) null-space basis
    from scipy.optimize import linprog

    # max t  s.t.  N lam >= t, -1 <= lam <= 1: t > 0 iff a positive null vector exists.
    k = N.shape[1]
    res = linprog(
        c=np.r_[np.zeros(k), -1.0],
        A_ub=np.c_[-N, np.ones(8)],
        b_ub=np.zeros(8),
        bounds=[(-1, 1)] * k + [(None, 1)],
    )
    assert res.status == 0 and -res.fun > 0.05


DESIGN_SPACES = sorted((EXAMPLES[0].parents[1] / "design").glob("*.yaml"))
DESIGN_BASES = {"cdsmg-b-corners": "cdsmg-b", "cdsmg-c-side-anchors": "cdsmg-c"}


@pytest.mark.parametrize("path", DESIGN_SPACES, ids=lambda p: p.stem)
def test_example_design_space_compiles_and_keeps_its_regions(path):
    pytest.importorskip("optuna")
    from cablekit.design import compile_space, load_space
    from cablekit.model.compile import parallelogram_residual

    robot = ck.load_robot(DESIGN_BASES[path.stem])
    space = compile_space(robot, load_space(path))
    assert space.dimension > 0
    rng = np.random.default_rng(0)
    for _ in range(50):
        A, B = space.decode(rng.random(space.dimension))
        assert np.all(A >= space.exit_regions[..., 0] - 1e-12)
        assert np.all(A <= space.exit_regions[..., 1] + 1e-12)
        assert np.all(B >= space.anchor_regions[..., 0] - 1e-12)
        assert np.all(B <= space.anchor_regions[..., 1] + 1e-12)
        for pg in robot.parallelograms:
            assert parallelogram_residual(A, B, pg.side_a, pg.side_b) < 1e-12
    # The regions written in the file (the loop and cable 3 in the front third).
    if path.stem == "cdsmg-b-corners":
        assert np.all(space.exit_regions[:3, 1, 1] <= -0.6)
        assert np.all(space.exit_regions[3:, 1, 0] >= 0.6)
    if path.stem == "cdsmg-c-side-anchors":
        # Pairs on the side faces x1 = +-0.25, a vertical offset of 0.2 m (design section 8).
        np.testing.assert_array_equal(np.abs(B[3:, 0]), 0.25)
        np.testing.assert_allclose(B[[3, 5], 2] - B[[4, 6], 2], 0.2)
        np.testing.assert_allclose(A[[3, 5], 2] - A[[4, 6], 2], 0.2)
