"""The elastic simulation with catenary cables (cablekit.simulation.catenary).

Reference values: the catenary statics (cable_statics, sag_inverse_kinematics, tested
against Irvine's closed forms and discretised chains in test_sag.py / test_catenary.py),
the straight spring of the simulation (the limit w -> 0), central differences of the
generalised forces and of the potential energy, and the NumPy reference of every compiled
function.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import cablekit as ck
from cablekit.errors import InputError
from cablekit.kernels.catenary import solve_catenary
from cablekit.kernels.catenary_compiled import solve_spans_batch
from cablekit.kernels.status import Status
from cablekit.model import Robot
from cablekit.model.io import parse_spec
from cablekit.simulation import (
    Drive,
    SimulationOptions,
    dynamics_model,
    energy,
    generalized_forces,
    potential_energy,
    rhs,
    simulate,
    state_from_pose,
    static_equilibrium,
    stiffness_matrix,
)
from cablekit.simulation.catenary import catenary_branches, catenary_parameters
from cablekit.trajectory import Trajectory

sys.path.insert(0, str(Path(__file__).parent))
from test_sag import _spec  # noqa: E402

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"
HOLD = [1.0, 0.5, 2.5]


@pytest.fixture(scope="module")
def ipanema():
    # 8 cables of 0.064 kg/m, EA = 1e6 N, statics: {cable_model: catenary}; some damping so
    # that the damping term is exercised too.
    return ck.load_robot(EXAMPLES / "ipanema-8.yaml").replace(damping=np.full(8, 200.0))


@pytest.fixture(scope="module")
def heavy_pulley():
    # cdsmg-b (a pulley loop on the platform) with heavy cables: the pulley's terms.
    return ck.load_robot("cdsmg-b").replace(linear_density=np.full(7, 0.5))


def _rotated(p, rv):
    return np.asarray(p, float), Rotation.from_rotvec(rv).as_matrix()


# ------------------------------------------------------------------ compiled solve
def test_compiled_span_solve_matches_reference():
    rng = np.random.default_rng(3)
    N = 3000
    x = rng.uniform(0.05, 15.0, N)
    z = rng.uniform(-6.0, 6.0, N)
    chord = np.hypot(x, z)
    L0 = chord * rng.uniform(0.9, 1.02, N)
    w = rng.choice([0.0, 0.1, 1.0, 5.0], N)
    EA = rng.choice([1e4, 1e6, np.inf], N)
    ref = solve_catenary(x, z, L0, w, EA)
    H, V, st, res, it = solve_spans_batch(x, z, L0, w, EA)
    np.testing.assert_array_equal(st, ref.status)
    ok = st == Status.OK
    assert ok.sum() > 2000 and (st == Status.INFEASIBLE).any()
    scale = np.maximum(np.hypot(ref.H, ref.V), 1.0)
    assert np.max(np.abs(H - ref.H)[ok] / scale[ok]) < 1e-9
    assert np.max(np.abs(V - ref.V)[ok] / scale[ok]) < 1e-9
    # Warm starts (a previous step's solution, 1 % off) find the same catenaries.
    H2, V2, st2, _, _ = solve_spans_batch(x, z, L0, w, EA, 1.01 * H, 0.99 * V)
    np.testing.assert_array_equal(st2, st)
    assert np.max(np.abs(H2 - H)[ok] / scale[ok]) < 1e-8
    assert np.max(np.abs(V2 - V)[ok] / scale[ok]) < 1e-8


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(0.01, 20.0),
    z=st.floats(-10.0, 10.0),
    ratio=st.floats(0.95, 1.5),
    w=st.sampled_from([0.0, 0.01, 0.6, 5.0]),
    EA=st.sampled_from([1e3, 1e6, np.inf]),
)
def test_compiled_span_solve_property(x, z, ratio, w, EA):
    # Any cable: the compiled solve (cold and warm) gives the reference's status and forces.
    L0 = ratio * np.hypot(x, z)
    ref = solve_catenary(x, z, L0, w, EA)
    H, V, status, _, _ = solve_spans_batch([x], [z], [L0], [w], [EA])
    assert status[0] == ref.status
    scale = max(np.hypot(ref.H, ref.V), 1.0)
    if status[0] == Status.OK:
        assert abs(H[0] - ref.H) < 1e-9 * scale and abs(V[0] - ref.V) < 1e-9 * scale
        H2, V2, s2, _, _ = solve_spans_batch([x], [z], [L0], [w], [EA], 1.3 * H, V - 0.1 * scale)
        assert s2[0] == Status.OK
        assert abs(H2[0] - ref.H) < 1e-8 * scale and abs(V2[0] - ref.V) < 1e-8 * scale


@settings(max_examples=20, deadline=None)
@given(angle=st.floats(-np.pi, np.pi))
def test_forces_turn_with_the_robot(ipanema, angle):
    # The whole robot turned about the vertical: the catenary forces and moments turn with
    # it, the anchor tensions stay.
    Q = Rotation.from_rotvec([0.0, 0.0, angle]).as_matrix()
    p, R = _rotated([1.0, 0.5, 2.5], [0.02, -0.01, 0.03])
    rho = ck.cable_statics(ipanema, HOLD).unstretched_lengths
    turned = ipanema.replace(exit_points=ipanema.exit_points @ Q.T)
    w0 = generalized_forces(ipanema, p, R, 0.0, paid_out=rho, cable_model="catenary")
    w1 = generalized_forces(turned, Q @ p, Q @ R, 0.0, paid_out=rho, cable_model="catenary")
    np.testing.assert_allclose(w1[0:3], Q @ w0[0:3], atol=1e-8 * np.abs(w0).max())
    np.testing.assert_allclose(w1[3:6], Q @ w0[3:6], atol=1e-8 * np.abs(w0).max())


# ------------------------------------------------------------------ stiffness and energy
def _fd(robot, p, R, a, rho, **kw):
    """Central differences of the generalised force and of the energy on [dp; dtheta; da]."""
    h = 1e-6
    K = np.zeros((7, 7))
    grad = np.zeros(7)
    n = 7 if robot.has_loop else 6
    for j in range(n):
        d = np.zeros(7)
        d[j] = h
        pair = []
        for s in (1.0, -1.0):
            Rn = Rotation.from_rotvec(s * d[3:6]).as_matrix() @ R
            args = (robot, p + s * d[:3], Rn, a + s * d[6])
            pair.append(
                (
                    generalized_forces(*args, paid_out=rho, cable_model="catenary", **kw),
                    potential_energy(
                        *args, paid_out=rho, cable_model="catenary", gamma=kw.get("gamma", 0.0)
                    ),
                )
            )
        K[:, j] = -(pair[0][0] - pair[1][0]) / (2 * h)
        grad[j] = -(pair[0][1] - pair[1][1]) / (2 * h)
    return K, grad


def test_catenary_stiffness_against_finite_differences(ipanema, heavy_pulley):
    # The tangent stiffness (analytic Jacobian of the spans) against central differences
    # of the generalised forces, and the forces against the gradient of the potential.
    p, R = _rotated([1.01, 0.52, 2.47], [0.02, -0.03, 0.05])
    rho = ck.cable_statics(ipanema, HOLD).unstretched_lengths
    K = stiffness_matrix(ipanema, p, R, 0.0, paid_out=rho, cable_model="catenary")
    Kfd, grad = _fd(ipanema, p, R, 0.0, rho)
    w = generalized_forces(ipanema, p, R, 0.0, paid_out=rho, cable_model="catenary")
    assert np.abs(K[:6, :6] - Kfd[:6, :6]).max() < 1e-6 * np.abs(K).max()
    assert np.abs(grad[:6] - w[:6]).max() < 1e-6 * np.abs(w).max()
    # With the pulley loop (alpha's rows and columns), an offset centre of mass and an
    # environment load.
    r = heavy_pulley
    p, R = _rotated([0.101, 0.052, 1.197], [0.02, -0.03, 0.05])
    rho = ck.inverse_kinematics(r, [0.1, 0.05, 1.2], alpha=0.3).cable_lengths * (1 - 2e-4)
    kw = {"gamma": 0.3, "pulley_load": "environment"}
    K = stiffness_matrix(r, p, R, 0.3, paid_out=rho, cable_model="catenary", **kw)
    Kfd, _ = _fd(r, p, R, 0.3, rho, **kw)
    assert np.abs(K - Kfd).max() < 1e-6 * np.abs(K).max()
    Kfd, grad = _fd(r, p, R, 0.3, rho, gamma=0.3)
    w = generalized_forces(r, p, R, 0.3, paid_out=rho, cable_model="catenary", gamma=0.3)
    assert np.abs(grad - w).max() < 1e-6 * np.abs(w).max()


def test_weightless_catenary_is_the_straight_spring(ipanema):
    # w = 0: the catenary's forces, energy and stiffness are the straight spring's, slack
    # branches (longer than their chord) included.
    r = ipanema.replace(linear_density=np.zeros(8))
    p, R = _rotated([1.0, 0.5, 2.5], [0.01, 0.02, -0.01])
    rho = ck.inverse_kinematics(r, p, rotation=R).cable_lengths * (1 - 1e-4)
    rho[5] *= 1.01  # slack
    for f in (generalized_forces, stiffness_matrix):
        cat = f(r, p, R, 0.0, paid_out=rho, cable_model="catenary")
        straight = f(r, p, R, 0.0, paid_out=rho)
        assert np.abs(cat - straight).max() < 1e-9 * np.abs(straight).max()
    e_cat = potential_energy(r, p, R, 0.0, paid_out=rho, cable_model="catenary")
    e_str = potential_energy(r, p, R, 0.0, paid_out=rho)
    assert e_cat == pytest.approx(e_str, rel=1e-9)


# ------------------------------------------------------------------ equilibrium
def test_equilibrium_is_the_catenary_statics(ipanema):
    # Drums at the catenaries' unstretched lengths of cable_statics at a pose: the elastic
    # equilibrium, searched from 5 mm and 0.5 degrees away, is that pose with those anchor
    # tensions; sag_inverse_kinematics at the equilibrium's tensions gives back the drums.
    for pose in ([1.0, 0.5, 2.5], [-3.0, 2.0, 1.5], [4.0, -2.5, 3.5]):
        st = ck.cable_statics(ipanema, pose)
        assert st.status == "ok"
        rho = st.unstretched_lengths
        start = np.asarray(pose) + [0.005, -0.004, 0.003]
        R0 = Rotation.from_rotvec([0.005, 0.008, -0.006]).as_matrix()
        eq = static_equilibrium(
            ipanema, rho, initial_position=start, initial_rotation=R0, cable_model="catenary"
        )
        assert eq.success
        np.testing.assert_allclose(eq.position, pose, atol=1e-8)
        np.testing.assert_allclose(eq.rotation, np.eye(3), atol=1e-8)
        np.testing.assert_allclose(eq.tensions, st.tensions, rtol=1e-6, atol=1e-6)
        back = ck.sag_inverse_kinematics(
            ipanema, eq.position, tensions=eq.tensions, rotation=eq.rotation
        )
        np.testing.assert_allclose(back.unstretched_lengths, rho, atol=1e-9)
        # positive definite there
        K = 0.5 * (eq.stiffness + eq.stiffness.T)[:6, :6]
        assert np.all(np.linalg.eigvalsh(K) > 0)


# ------------------------------------------------------------------ compiled right-hand side
def test_compiled_rhs_matches_numpy(ipanema, heavy_pulley):
    from cablekit.simulation.catenary_kernels import rhs_catenary_state

    rng = np.random.default_rng(5)
    for robot, home, alpha in ((ipanema, HOLD, 0.0), (heavy_pulley, [0.1, 0.05, 1.2], 0.3)):
        m = robot.n_cables
        model = dynamics_model(robot, gamma=0.2, cable_model="catenary")
        for _ in range(10):
            R = Rotation.from_rotvec(rng.normal(0, 0.03, 3)).as_matrix()
            p = np.asarray(home) + rng.normal(0, 0.003, 3)
            y = state_from_pose(
                model,
                p,
                R,
                alpha,
                velocity=rng.normal(0, 0.05, 3),
                angular_velocity=rng.normal(0, 0.05, 3),
                alpha_rate=rng.normal(0, 0.1),
            )
            rho = ck.inverse_kinematics(robot, p, rotation=R, alpha=alpha).cable_lengths
            rho = rho * (1 + rng.normal(0, 2e-4, m))
            rate = rng.normal(0, 0.01, m)
            # A linear drive: its Hermite interpolant at t = 0.5 is rho + rate / 2 and rate.
            drive = Drive(0.0, 1.0, np.stack([rho, rho + rate]), np.stack([rate, rate]))
            ref = rhs(model, 0.5, y, drive)
            dy, tau, slack, fail = rhs_catenary_state(model, y, rho + 0.5 * rate, rate)
            assert fail[0] == 0
            scale = np.abs(ref).max()
            assert np.abs(dy - ref).max() < 1e-9 * scale
            # the same again from the solutions of that call (warm start)
            cold = dy.copy()
            warm = np.zeros((m, 2))
            rhs_catenary_state(model, y, rho + 0.5 * rate, rate, warm)
            dy, _, _, _ = rhs_catenary_state(model, y, rho + 0.5 * rate, rate, warm)
            assert np.abs(dy - cold).max() < 1e-9 * scale


# ------------------------------------------------------------------ runs
def _hold(duration=0.2, at=HOLD):
    return Trajectory.from_waypoints([0.0, duration], [list(at) + [0.0], list(at) + [0.0]])


def _move():
    return Trajectory.from_waypoints([0.0, 0.25], [[0.9, 0.4, 2.45, 0.0], [1.0, 0.5, 2.5, 0.0]])


def test_run_at_rest_stays_on_the_catenary_statics(ipanema):
    # A run held at a pose, with the catenary pre-tension (the drums at cable_statics'
    # unstretched lengths), starts on that equilibrium and stays there.
    res = simulate(ipanema, _hold(), cable_model="catenary")
    st = ck.cable_statics(ipanema, HOLD)
    assert res.status == "ok" and "on catenary cables" in res.message
    assert np.abs(res.position - HOLD).max() < 1e-8
    np.testing.assert_allclose(
        res.tensions, np.broadcast_to(st.tensions, res.tensions.shape), rtol=1e-6
    )
    assert not res.slack.any() and res.slack_events.sum() == 0
    # the default is the robot file's model (statics: {cable_model: catenary})
    default = simulate(ipanema, _hold(0.05))
    np.testing.assert_allclose(default.tensions[0], st.tensions, rtol=1e-6)


def test_straight_spring_recovered_as_the_cables_lose_their_weight(ipanema):
    # A moving, damped run: catenary cables of 1e-9 kg/m follow the straight spring's
    # trajectory within 1e-9 m and 1e-6 N; of exactly 0 kg/m, within round-off.
    straight = simulate(ipanema, _move(), cable_model="straight")
    assert straight.status == "ok"
    for rho, tol in ((1e-9, 1e-9), (0.0, 1e-11)):
        r = ipanema.replace(linear_density=np.full(8, rho))
        cat = simulate(r, _move(), cable_model="catenary")
        assert cat.status == "ok" and cat.dt == straight.dt
        assert np.abs(cat.position - straight.position).max() < tol
        assert np.abs(cat.tensions - straight.tensions).max() < 1e3 * tol
    # the tracking is the straight spring's (pre-tension: commanded poses held)
    assert np.abs(cat.position - cat.reference_position).max() < 1e-4


def test_compiled_run_matches_scipy_reference(ipanema):
    # The compiled RK4 against SciPy's DOP853 on the NumPy right-hand side, damped (the
    # drive's rate at t0 is its first sample's, tests/test_simulation_drive.py: held at 0
    # there, the two differed by O(h), 1e-7 m); the damping (200 N s over 2.5 m) turns the
    # engines' 1e-6 m/s apart into 1e-4 N.
    num = simulate(ipanema, _move(), cable_model="catenary", duration=0.01, dt=5e-4)
    ref = simulate(
        ipanema, _move(), cable_model="catenary", duration=0.01, engine="scipy", rtol=1e-8
    )
    assert num.status == ref.status == "ok"
    assert np.abs(num.position - ref.position).max() < 1e-9
    assert np.abs(num.tensions - ref.tensions).max() < 1e-3


def test_hanging_platform_sits_lower_on_sagging_cables(ipanema):
    # The same commanded lengths (the rigid ones: no pre-tension) on straight and on
    # catenary cables: the sagging cables let the platform down; the catenary equilibrium
    # is consistent with the statics' inverse kinematics at its tensions, and the run
    # stays on it.
    home = [0.0, 0.0, 2.5]
    cat = simulate(ipanema, _hold(0.2, home), cable_model="catenary", pretension=False)
    straight = simulate(ipanema, _hold(0.2, home), cable_model="straight", pretension=False)
    assert cat.status == straight.status == "ok"
    drop = straight.position[-1, 2] - cat.position[-1, 2]
    assert 2e-3 < drop < 5e-3  # docs/simulation.md: 3.2 mm lower
    # (the straight platform itself sits 9.1 mm low: the cables' stretch at rigid lengths)
    eq = cat.initial_equilibrium
    back = ck.sag_inverse_kinematics(
        ipanema, eq.position, tensions=eq.tensions, rotation=eq.rotation
    )
    rigid = ck.inverse_kinematics(ipanema, home).cable_lengths
    np.testing.assert_allclose(back.unstretched_lengths, rigid, atol=1e-9)
    assert np.abs(cat.position - eq.position).max() < 1e-8


def test_energy_is_conserved_at_fixed_drums(heavy_pulley):
    # Undamped, drums still, released 3 mm off its equilibrium: kinetic + gravity +
    # catenary potential (the pulley's loop moving heavy cable between its branches)
    # stays constant to the integrator's error.
    from cablekit.simulation.catenary_kernels import integrate_catenary

    r = heavy_pulley.replace(damping=np.zeros(7))
    model = dynamics_model(r, cable_model="catenary")
    p0 = np.array([0.1, 0.05, 1.2])
    rho = ck.inverse_kinematics(r, p0, alpha=0.3).cable_lengths * (1 - 2e-4)
    y0 = state_from_pose(model, p0 + [0.003, 0.0, 0.0], None, 0.3)
    drive = Drive.constant(rho)
    code, t, y, *_ = integrate_catenary(
        model, y0, 0.0, 5e-5, 4000, 40, drive, 0.2, np.zeros((7, 2))
    )
    assert code == Status.OK
    E = energy(model, y, np.broadcast_to(rho, (len(t), 7)))
    kinetic = energy(model, y, np.broadcast_to(rho, (len(t), 7))) - energy(
        model, np.where(np.arange(15) >= 7, 0.0, y), np.broadcast_to(rho, (len(t), 7))
    )
    assert kinetic.max() > 1e-3  # it moves
    assert np.ptp(E) < 1e-6 * kinetic.max()


# ------------------------------------------------------------------ statuses and bad input
def test_failed_catenary_is_a_status_not_nan(ipanema):
    # The drums pay in below zero length on cable 3 at t = 0.05 s: the run stops there with
    # the status ``infeasible``, the cable, the time, and finite recorded numbers.
    from cablekit.simulation.catenary import run_compiled

    model = dynamics_model(ipanema, cable_model="catenary")
    rho = ck.cable_statics(ipanema, HOLD).unstretched_lengths
    rhos = np.tile(rho, (101, 1))
    rhos[50:, 2] = -1.0
    drive = Drive(0.0, 1e-3, rhos, np.zeros_like(rhos))
    y0 = state_from_pose(model, np.asarray(HOLD), None, 0.0)
    code, t, y, tau, slack, _, steps, _, message = run_compiled(
        model, y0, 0.0, 1e-3, 100, 1, drive, 0.2
    )
    assert code == Status.INFEASIBLE
    assert 0.045 < t[-1] <= 0.05 and np.all(np.isfinite(y)) and np.all(np.isfinite(tau))
    assert "cable 3" in message and "infeasible" in message and "t = 0.049" in message
    cb = catenary_branches(
        ipanema.exit_points, ipanema.anchors + HOLD, np.where(np.arange(8) == 2, -1.0, rho),
        *catenary_parameters(ipanema)[:1], ipanema.stiffness, catenary_parameters(ipanema)[1],
    )  # fmt: skip
    assert cb.status[2] == Status.INFEASIBLE and np.all(cb.force[2] == 0.0)
    assert np.all(np.isfinite(cb.force))
    # The SciPy engine's run reports the first recorded state with a failed catenary.
    from cablekit.simulation.catenary import first_failure

    tt = np.linspace(0.0, 0.1, 11)
    yy = np.tile(y0, (11, 1))
    (label, text), k = first_failure(model, tt, yy, drive.evaluate(tt)[0])
    assert label == "infeasible" and k == 5 and "cable 3" in text and "t = 0.05 s" in text
    assert first_failure(model, tt[:5], yy[:5], drive.evaluate(tt[:5])[0]) == ("", 5)


def test_bad_input_names_the_field(ipanema):
    # A robot file without stiffness cannot ask for the catenary (refused at load,
    # test_sag.py); asked per call, the simulation refuses it with the same line.
    bare = Robot.from_spec(parse_spec(_spec()))
    hold = Trajectory.from_waypoints([0.0, 0.1], [[0.1, 0.0, 0.0, 0.0]] * 2)
    with pytest.raises(InputError, match="cable_model: 'catenary' needs the cables' stiffness"):
        simulate(bare, hold, cable_model="catenary")
    with pytest.raises(InputError, match="cable_model: 'catenary' needs the cables' stiffness"):
        static_equilibrium(bare, np.ones(3), cable_model="catenary")
    with pytest.raises(InputError, match="needs the cables' stiffness EA"):
        dynamics_model(bare, cable_model="catenary")
    with pytest.raises(InputError, match=r"cable_model: expected one of .* or None, got 'rope'"):
        SimulationOptions(cable_model="rope")
    with pytest.raises(InputError, match="cable_model: expected one of"):
        stiffness_matrix(ipanema, HOLD, paid_out=np.ones(8), cable_model="rope")
    # Exit pulleys are taken (test_simulation_catenary_pulleys.py), a negative density not.
    pulleys = ck.load_robot(EXAMPLES / "ipanema-8-pulleys.yaml")
    assert pulleys.cable_model == "catenary"
    model = dynamics_model(pulleys, cable_model="catenary")
    assert model.exit_pulleys is not None and model.catenary is not None


def test_cli_cable_model(capsys, tmp_path):
    import json

    from cablekit.cli import main

    path = tmp_path / "hold.csv"
    path.write_text("t,x,y,z\n0,1.0,0.5,2.5\n0.1,1.0,0.5,2.5\n")
    robot = str(EXAMPLES / "ipanema-8.yaml")
    assert (
        main(["simulate", robot, "--trajectory", str(path), "--cable-model", "catenary", "--json"])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert out["status"] == "ok" and out["slack_events"] == 0
    assert main(["simulate", robot, "--trajectory", str(path), "--cable-model", "rope"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--cable-model: expected one of" in err[0]


@pytest.mark.slow
def test_straight_run_compiles_no_catenary_code():
    # The catenary's compiled modules are imported (and so compiled) by catenary runs only.
    import subprocess

    code = (
        "import sys, cablekit as ck\n"
        "from cablekit.simulation import simulate\n"
        "from cablekit.trajectory import Trajectory\n"
        "r = ck.load_robot('cdsmg-b')\n"
        "res = simulate(r, Trajectory.from_waypoints([0, 0.02], [[0, 0, 1.2, 0]] * 2))\n"
        "assert res.status == 'ok'\n"
        "bad = {'cablekit.simulation.catenary_kernels', 'cablekit.kernels.catenary_compiled'}\n"
        "print(sorted(bad & set(sys.modules)))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
