"""Cable models in statics and inverse kinematics (cablekit.sag): the catenary statics
against discretised chains, the straight and elastic limits, rigid-motion invariance, model
selection and bad input."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cablekit as ck
from cablekit.errors import InputError, RobotDefinitionError
from cablekit.kernels.catenary import solve_catenary_for_tension
from cablekit.model import Robot
from cablekit.model.io import parse_spec
from cablekit.sag import cable_geometry, cable_statics, sag_inverse_kinematics

sys.path.insert(0, str(Path(__file__).parent))
from test_catenary import chain_end_force  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"


@pytest.fixture(scope="module")
def ipanema():
    return ck.load_robot(EXAMPLES / "ipanema-8.yaml")


@pytest.fixture(scope="module")
def heavy_xz():
    # The planar x-z example with heavy cables (1 N/m, the cable's weight a tenth of the
    # platform's) and tension limits that keep every cable taut.
    r = ck.load_robot(EXAMPLES / "planar-xz-point-3.yaml")
    return r.replace(
        linear_density=np.full(3, 0.1),
        tension_limits=np.tile([8.0, 200.0], (3, 1)),
        stiffness=np.full(3, 2.0e3),
    )


def test_catenary_statics_against_discretised_chains(heavy_xz):
    # Each cable of the solved equilibrium rebuilt as a chain of 60 elastic segments with
    # its unstretched length L0 between its fixed ends, solved with SciPy: the chains'
    # forces on the platform balance its weight, and their end tensions are the statics'.
    r = heavy_xz
    p = np.array([0.2, 0.0, 0.1])
    res = cable_statics(r, p, cable_model="catenary", backend="numpy")
    # The bottom cable sits at its minimum tension at its lower exit (the winch, where the
    # limits are stated), its anchor tension higher by the weight of the height difference.
    assert res.status == "ok"
    assert res.exit_tensions[2] == pytest.approx(8.0, abs=1e-6) and res.tensions[2] > 8.0
    assert res.residual < 1e-7
    x, z, e, up = cable_geometry(r, p)
    w = 0.1 * 9.81
    total = r.mass * r.gravity
    for i in range(3):
        H, V, sol = chain_end_force(
            (0.0, 0.0), (x[i], z[i]), res.unstretched_lengths[i], w, r.stiffness[i]
        )
        assert sol.success or np.abs(sol.jac).max() < 1e-6
        assert np.hypot(H, V) == pytest.approx(res.tensions[i], rel=3e-4)
        total = total - (H * e[i] + V * up)
    assert np.linalg.norm(total) < 3e-4 * r.mass * 9.81


def test_elastic_and_straight_models(ipanema):
    p = [1.0, -0.5, 2.0]
    straight = ck.solve_tensions(ipanema, p)
    for cm in ("straight", "elastic"):
        res = cable_statics(ipanema, p, cable_model=cm)
        np.testing.assert_allclose(res.tensions, straight.tensions, rtol=1e-12)
        np.testing.assert_allclose(res.exit_tensions, res.tensions)
    el = cable_statics(ipanema, p, cable_model="elastic")
    l = ck.branch_lengths(ipanema, p)
    np.testing.assert_allclose(el.unstretched_lengths, l / (1 + el.tensions / 1.0e6))
    np.testing.assert_allclose(cable_statics(ipanema, p, cable_model="straight").length_change, 0)


def test_catenary_recovers_the_straight_cable_as_weight_and_compliance_vanish(ipanema):
    r = ipanema.replace(linear_density=np.full(8, 1e-12), stiffness=np.full(8, 1e15))
    P = np.array([[0.0, 0.0, 2.5], [3.0, 2.0, 1.5], [-4.0, 1.0, 3.5]])
    cat = cable_statics(r, P, cable_model="catenary", backend="numpy")
    straight = ck.solve_tensions(r, P, backend="numpy")
    assert np.all(cat.status == straight.status)
    np.testing.assert_allclose(cat.tensions, straight.tensions, rtol=1e-7, atol=1e-7)
    np.testing.assert_allclose(cat.unstretched_lengths, ck.branch_lengths(r, P), atol=1e-9)
    u = ck.inverse_kinematics(r, P, backend="numpy").unit_vectors
    np.testing.assert_allclose(cat.anchor_directions, u, atol=1e-9)


def test_catenary_statics_equilibrium_and_both_end_tensions(ipanema):
    P = np.array([[0.0, 0.0, 2.5], [4.0, 2.0, 1.5], [-5.0, 3.0, 3.5]])
    res = cable_statics(ipanema, P, cable_model="catenary", backend="numpy")
    assert set(res.status) <= {"ok", "out-of-bounds"}
    assert np.all(res.residual < 1e-6)
    # The platform's weight against the cables' pulls along their anchor tangents.
    pull = -(res.tensions[..., None] * res.anchor_directions).sum(axis=-2)
    np.testing.assert_allclose(pull + 20.0 * ipanema.gravity, 0.0, atol=1e-6)
    # The exit tension differs from the anchor's by the weight of the cable's height
    # difference (an inextensible cable exactly: T_B - T_A = w (z_B - z_A)).
    x, z, _, _ = cable_geometry(ipanema, P)
    w = 0.064 * 9.81
    np.testing.assert_allclose(res.tensions - res.exit_tensions, w * z, rtol=2e-3)
    # Given those tensions, inverse kinematics gives the same lengths.
    ik = sag_inverse_kinematics(ipanema, P, tensions=res.tensions)
    np.testing.assert_allclose(ik.unstretched_lengths, res.unstretched_lengths, rtol=1e-12)
    assert np.all(ik.status == "ok")


def test_given_tensions_use_the_catenary_solve(ipanema):
    p = np.array([2.0, 1.0, 3.0])
    T = np.linspace(100.0, 800.0, 8)
    ik = sag_inverse_kinematics(ipanema, p, tensions=T, cable_model="catenary")
    x, z, _, _ = cable_geometry(ipanema, p)
    ref = solve_catenary_for_tension(x, z, T, 0.064 * 9.81, 1.0e6)
    np.testing.assert_allclose(ik.unstretched_lengths, ref.L0)
    np.testing.assert_allclose(np.linalg.norm(ik.anchor_directions, axis=-1), 1.0)


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@settings(max_examples=10, deadline=None, derandomize=True)
@given(
    angle=st.floats(-np.pi, np.pi),
    shift=st.tuples(*[st.floats(-5.0, 5.0)] * 3),
    seed=st.integers(0, 2**31 - 1),
)
def test_invariant_under_a_rigid_motion_about_the_vertical(ipanema, angle, shift, seed):
    rng = np.random.default_rng(seed)
    p = rng.uniform([-4.0, -3.0, 1.5], [4.0, 3.0, 3.5])
    rpy = rng.uniform(-0.1, 0.1, 3)
    Rz, t = _rot_z(angle), np.asarray(shift)
    moved = ipanema.replace(exit_points=ipanema.exit_points @ Rz.T + t)
    R0 = ck.rotation_from_rpy(rpy)
    a = cable_statics(ipanema, p, rotation=R0, cable_model="catenary", backend="numpy")
    b = cable_statics(moved, Rz @ p + t, rotation=Rz @ R0, cable_model="catenary", backend="numpy")
    assert a.status == b.status
    np.testing.assert_allclose(b.tensions, a.tensions, rtol=1e-7, atol=1e-6)
    np.testing.assert_allclose(b.exit_tensions, a.exit_tensions, rtol=1e-7, atol=1e-6)
    np.testing.assert_allclose(b.unstretched_lengths, a.unstretched_lengths, atol=1e-9)
    np.testing.assert_allclose(b.anchor_directions, a.anchor_directions @ Rz.T, atol=1e-8)


def test_not_converged_is_a_status_with_a_residual(ipanema):
    res = cable_statics(ipanema, [0.0, 0.0, 2.5], cable_model="catenary", max_iterations=1)
    assert res.status == "not-converged"
    assert res.residual > 0 and np.isfinite(res.tensions).all()


def _spec(**statics):
    return {
        "name": "t",
        "gravity": [0.0, -9.81, 0.0],
        "platform": {"motion": "planar-point", "mass": 2.0},
        "home": {"position": [0.0, 0.0, 0.0]},
        "cable_defaults": {
            "tension_limits": [1.0, 200.0],
            "linear_density": 0.05,
            "drum_radius": 0.03,
        },
        "cables": [
            {"name": "a", "exit": [-1.0, 1.0, 0.0], "anchor": [0.0, 0.0, 0.0]},
            {"name": "b", "exit": [1.0, 1.0, 0.0], "anchor": [0.0, 0.0, 0.0]},
            {"name": "c", "exit": [0.0, -1.2, 0.0], "anchor": [0.0, 0.0, 0.0]},
        ],
        "statics": statics,
    }


def test_bad_input_names_the_field():
    with pytest.raises(RobotDefinitionError, match=r"cables\[0\]\.stiffness.*catenary"):
        Robot.from_spec(parse_spec(_spec(cable_model="catenary")))
    bad = _spec()
    bad["cables"][1]["linear_density"] = -0.1
    with pytest.raises(RobotDefinitionError, match=r"cables\[1\]\.linear_density.*>= 0"):
        Robot.from_spec(parse_spec(bad))
    with pytest.raises(RobotDefinitionError, match=r"statics\.cable_model"):
        Robot.from_spec(parse_spec(_spec(cable_model="sagging")))
    r = Robot.from_spec(parse_spec(_spec()))
    assert r.cable_model == "straight"
    with pytest.raises(InputError, match="cable_model: 'catenary' needs the cables' stiffness"):
        cable_statics(r, [0.1, 0.0, 0.0], cable_model="catenary")
    with pytest.raises(InputError, match="cable_model: expected one of"):
        cable_statics(r, [0.1, 0.0, 0.0], cable_model="rope")


def test_cli_cable_model(capsys):
    import json

    from cablekit.cli import main

    path = str(EXAMPLES / "ipanema-8.yaml")
    assert main(["statics", path, "--position", "1", "2", "2.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    ref = cable_statics(ck.load_robot(path), [1.0, 2.0, 2.5])
    assert out["cable_model"] == "catenary" and out["status"] == str(ref.status)
    np.testing.assert_allclose(out["exit_tensions"], ref.exit_tensions)
    # The exit tensions are the winches' load: the distribution keeps them within the
    # limits (cables 5 and 6 at their 50 N minimum there, above it at the anchor).
    assert out["violations"] == [] and out["status"] == "ok"
    t_exit, t_anchor = np.array(out["exit_tensions"]), ref.tensions
    np.testing.assert_allclose(t_exit[[4, 5]], 50.0, atol=1e-6)
    assert np.all(t_anchor[[4, 5]] > 50.0) and np.all(t_exit >= 50.0 - 1e-6)
    assert (
        main(
            ["statics", path, "--position", "1", "2", "2.5", "--cable-model", "straight", "--json"]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert "exit_tensions" not in out and out["status"] == "ok"
    assert main(["ik", path, "--position", "1", "2", "2.5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(out["sag_unstretched_lengths"], ref.unstretched_lengths)
    assert main(["ik", "cdsmg-b", "--position", "0", "0", "1.2", "--cable-model", "rope"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: cable_model: expected one of") and err.count("\n") == 1
    # Weightless cables (linear_density 0): the catenary is the elastic straight cable.
    planar = str(EXAMPLES / "planar-point-3.yaml")
    assert main(["statics", planar, "--position", "0.1", "0", "0", "--json"]) == 0
    straight = json.loads(capsys.readouterr().out)
    argv = ["statics", planar, "--position", "0.1", "0", "0", "--cable-model", "catenary"]
    assert main([*argv, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(out["tensions"], straight["tensions"], rtol=1e-9)
    np.testing.assert_allclose(out["exit_tensions"], straight["tensions"], rtol=1e-9)


# ------------------------------------------------------------------ the workspace test


def _grid(robot, step):
    b = robot.workspace_bounds
    axes = [np.arange(lo, hi + 1e-9, step) for lo, hi in b]
    return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)


def test_workspace_test_straight_equals_the_workspace_and_approximate_the_exact(ipanema):
    from cablekit.workspace import evaluate_points
    from cablekit.workspace.options import WorkspaceOptions, WrenchSet
    from cablekit.workspace.sag import sag_feasibility

    G = _grid(ipanema, 2.0)
    counts = []
    for box in (None, [30.0, 30.0, 30.0, 0.0, 0.0, 0.0]):
        s = sag_feasibility(ipanema, G, cable_model="straight", wrench_box=box)
        ws = None if box is None else WrenchSet(box=np.array([-np.array(box), box]))
        grid = evaluate_points(
            ipanema, G, wrenches=ws, options=WorkspaceOptions(cable_model="straight")
        )
        np.testing.assert_array_equal(s.feasible, grid.mask)
        # The tension margin is the straight test's (float32 there).
        np.testing.assert_allclose(
            s.tension_margin[s.feasible], grid.tension_margin[s.feasible], rtol=1e-6, atol=1e-3
        )
        a = sag_feasibility(ipanema, G, wrench_box=box)
        e = sag_feasibility(ipanema, G, wrench_box=box, solve="exact")
        assert a.cable_model == "catenary" and set(e.status) <= {"ok", "tension-limits"}
        # On this grid the approximation agrees with the exact solve everywhere.
        np.testing.assert_array_equal(a.feasible, e.feasible)
        both = a.feasible & e.feasible
        assert np.all(a.tension_margin[both] >= 0) and np.all(e.tension_margin[both] >= 0)
        assert np.all(np.isneginf(a.tension_margin[~a.feasible]))
        counts.append((int(s.feasible.sum()), int(e.feasible.sum())))
    # Under gravity alone the sag shrinks the static workspace (64 -> 60 positions): the
    # lower cables, at their minimum tension, sag most.
    assert counts[0][1] < counts[0][0]


def test_workspace_test_bad_input(ipanema):
    from cablekit.workspace.sag import sag_feasibility

    with pytest.raises(InputError, match="solve: expected one of"):
        sag_feasibility(ipanema, [[0.0, 0.0, 2.5]], solve="fast")
    with pytest.raises(InputError, match="wrench_box: expected 6 half-widths"):
        sag_feasibility(ipanema, [[0.0, 0.0, 2.5]], wrench_box=[1.0, 2.0])


# ------------------------------------------------------------------ trajectories


def test_joint_space_with_sag(ipanema):
    from cablekit.trajectory import Trajectory, joint_space_profile
    from cablekit.trajectory.sag import sag_joint_space

    traj = Trajectory.from_waypoints(
        [0.0, 4.0, 8.0],
        [[0.0, 0.0, 2.5, 0.0], [4.0, 2.0, 2.0, 0.0], [-3.0, 1.0, 3.0, 0.0]],
    )
    prof = joint_space_profile(ipanema, traj, rate=10.0, backend="numpy")
    straight = sag_joint_space(prof, cable_model="straight")
    np.testing.assert_allclose(straight.cable_lengths, prof.cable_lengths, atol=1e-12)
    np.testing.assert_allclose(straight.motor_angles, prof.motor_angles, atol=1e-9)
    np.testing.assert_allclose(straight.length_change, 0.0, atol=1e-12)
    cat = sag_joint_space(prof)  # the robot's model: catenary
    assert cat.cable_model == "catenary"
    # The sag-corrected lengths are the catenary statics' at every sample.
    ref = cable_statics(ipanema, prof.sample.position, cable_model="catenary")
    np.testing.assert_allclose(cat.cable_lengths, ref.unstretched_lengths)
    assert 1e-3 < np.abs(cat.length_change).max() < 0.05  # millimetres to centimetres
    # At home the angles are zero; the speeds follow the straight profile's closely (the
    # sag changes slowly along the path).
    np.testing.assert_allclose(cat.motor_angles[0], 0.0, atol=1e-9)
    top = np.abs(prof.cable_speeds).max()
    np.testing.assert_allclose(cat.cable_speeds, prof.cable_speeds, atol=0.03 * top)


def test_compiled_fixed_point_equals_the_numpy_reference(ipanema):
    rng = np.random.default_rng(3)
    b = ipanema.workspace_bounds
    P = rng.uniform(b[:, 0], b[:, 1], (64, 3))
    fast = cable_statics(ipanema, P, backend="numba")
    ref = cable_statics(ipanema, P[:8], backend="numpy")
    np.testing.assert_array_equal(fast.status[:8], ref.status)
    np.testing.assert_allclose(fast.tensions[:8], ref.tensions, rtol=1e-9, atol=1e-8)
    np.testing.assert_allclose(fast.unstretched_lengths[:8], ref.unstretched_lengths, atol=1e-12)
    # Inverse kinematics at given tensions: compiled for the batch, NumPy for one pose.
    ik = sag_inverse_kinematics(ipanema, P, tensions=fast.tensions + 1.0)
    one = sag_inverse_kinematics(ipanema, P[5], tensions=fast.tensions[5] + 1.0)
    np.testing.assert_array_equal(ik.status[5], one.status)
    np.testing.assert_allclose(ik.unstretched_lengths[5], one.unstretched_lengths, atol=1e-12)
    np.testing.assert_allclose(ik.anchor_directions[5], one.anchor_directions, atol=1e-12)


def test_cli_trajectory_with_sag(tmp_path, capsys, ipanema):
    import csv
    import json

    from cablekit.cli import main
    from cablekit.trajectory import joint_space_profile
    from cablekit.trajectory.sag import sag_joint_space
    from cablekit.trajectory.waypoints import load_waypoints
    from cablekit.transmission import torque_matrix

    path = str(EXAMPLES / "ipanema-8.yaml")
    wp = tmp_path / "w.csv"
    wp.write_text("t,x,y,z\n0,0,0,2.5\n4,3,1.5,2.0\n8,-2,1,3.0\n")

    def run(folder, *extra):
        args = ["trajectory", path, "--waypoints", str(wp), "--rate", "5", "--out"]
        args += [str(tmp_path / folder), "--dynamics", "static", "--rates", "--no-plots"]
        code = main([*args, *extra, "--json"])
        summary = json.loads(capsys.readouterr().out)
        with open(tmp_path / folder / "trajectory.csv") as f:
            rows = list(csv.DictReader(f))
        return code, summary, {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}

    code, summary, cat = run("cat")  # the file's model: catenary
    assert code == 0 and summary["cable_model"] == "catenary" and summary["feasible"]
    _, straight_summary, straight = run("straight", "--cable-model", "straight")
    assert straight_summary["cable_model"] == "straight"
    assert list(cat) == list(straight)  # the same export columns
    # Against the library: the profile's joint space under the catenary model.
    prof = joint_space_profile(ipanema, load_waypoints(wp, ipanema), rate=5.0, dynamics="static")
    sj = sag_joint_space(prof)
    names = ipanema.cable_names
    rho = np.stack([cat[f"rho_{n}"] for n in names], axis=-1)
    # (The CSV carries 10 decimals.)
    np.testing.assert_allclose(rho, sj.cable_lengths, rtol=0, atol=1e-9)
    speeds = np.stack([cat[f"rho_rate_{n}"] for n in names], axis=-1)
    np.testing.assert_allclose(speeds, sj.cable_speeds, rtol=0, atol=1e-9)
    motors = np.stack([cat[f"motor_{n}"] for n in ipanema.motor_names], axis=-1)
    np.testing.assert_allclose(motors, sj.motor_angles, rtol=0, atol=1e-9)
    # The tensions are the winches' (exit) tensions of the catenary statics, computed here
    # directly at the samples, and the motor torques follow from them.
    ref = cable_statics(ipanema, prof.sample.position)
    tau = np.stack([cat[f"tension_{n}"] for n in names], axis=-1)
    np.testing.assert_allclose(tau, ref.exit_tensions, rtol=0, atol=1e-9)
    G = torque_matrix(ipanema)
    assert summary["max_motor_torque"] == pytest.approx(np.abs(ref.exit_tensions @ G.T).max())
    # The straight export is the straight profile's; the sag changes lengths by millimetres.
    np.testing.assert_allclose(
        np.stack([straight[f"rho_{n}"] for n in names], axis=-1), prof.cable_lengths, atol=1e-9
    )
    assert 1e-3 < np.abs(rho - prof.cable_lengths).max() < 0.05
    # Limits are checked on the catenary's profile: a speed limit below its top speed.
    slow = ipanema.replace(max_cable_speed=np.full(8, 0.5 * np.abs(sj.cable_speeds).max()))
    from cablekit.trajectory.sag import sag_profile

    checked = sag_profile(joint_space_profile(slow, load_waypoints(wp, slow), rate=5.0))
    assert not checked.feasible
    assert {v["quantity"] for v in checked.violations} == {"cable_speed"}
    assert main(["trajectory", path, "--waypoints", str(wp), "--cable-model", "rope"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cable_model" in err[0] and "rope" in err[0]
