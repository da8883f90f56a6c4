"""Forward kinematics with stretching or sagging cables (cablekit.sag_forward): round trips
with the catenary statics, the straight limit, an independent SciPy solve of the same
physics written here, finite differences of the assembled Jacobian, statuses and the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
from cablekit.cli import main
from cablekit.errors import InputError
from cablekit.kinematics import paid_out_lengths
from cablekit.sag_forward import equilibrium_rows, home_paid_out, sag_fk_system
from cablekit.spatial import rotation_from_rpy, rotation_from_vector
from cablekit.transmission import motor_angles_from_drum_angles

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"

# Poses of the ipanema-8 example (m, rad): its centre, off-centre and turned, near a corner.
POSES = np.array([[3.0, 1.5, 2.0], [0.0, 0.0, 2.5], [-4.0, 2.0, 1.5], [1.0, -2.5, 3.2]])
RPY = np.array([[0.0, 0.0, 0.0], [0.05, -0.03, 0.1], [0.0, 0.02, 0.0], [-0.04, 0.0, -0.08]])


@pytest.fixture(scope="module")
def ipanema():
    return ck.load_robot(EXAMPLES / "ipanema-8.yaml")


@pytest.fixture(scope="module")
def heavy_b():
    # The paper's cdsmg-b with 0.05 kg/m cables: a loop over the platform's pulley (alpha).
    return ck.load_robot("cdsmg-b").replace(linear_density=np.full(7, 0.05))


def test_round_trip_with_the_catenary_statics(ipanema):
    st = ck.cable_statics(ipanema, POSES, rpy=RPY)
    assert (st.status == "ok").all()
    fk = ck.sag_forward_kinematics(ipanema, st.unstretched_lengths)
    assert (fk.status == "ok").all(), fk.status
    np.testing.assert_allclose(fk.position, POSES, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fk.rotation, rotation_from_rpy(RPY), rtol=0, atol=1e-9)
    # The statics' equilibrium is the one found: its tensions at both ends (its fixed
    # point stops at directions within 1e-10, about 1e-7 N of tension).
    np.testing.assert_allclose(fk.tensions, st.tensions, rtol=0, atol=1e-5)
    np.testing.assert_allclose(fk.exit_tensions, st.exit_tensions, rtol=0, atol=1e-5)
    assert fk.residual.max() < 1e-10 and fk.equilibrium_residual.max() < 1e-8
    assert fk.cable_model == "catenary" and fk.ok.all()


def test_round_trip_through_sag_inverse_kinematics_and_the_motors(ipanema):
    # Given anchor tensions (the statics'), sag_inverse_kinematics gives L0; the motor
    # angles count the drums from the home pose under the same model, as sag_joint_space.
    st = ck.cable_statics(ipanema, POSES, rpy=RPY)
    ik = ck.sag_inverse_kinematics(ipanema, POSES, rpy=RPY, tensions=st.tensions)
    rho = paid_out_lengths(ipanema, ik.unstretched_lengths)
    theta = (rho - home_paid_out(ipanema)) / ipanema.drum_radius
    motors = motor_angles_from_drum_angles(ipanema, theta)
    fk = ck.forward_kinematics(ipanema, motors)  # the file's model: catenary
    assert isinstance(fk, ck.SagForwardKinematicsResult) and fk.ok.all()
    np.testing.assert_allclose(fk.position, POSES, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fk.rpy, RPY, rtol=0, atol=1e-9)
    # The home pose's motor angles are zero under every model.
    home = ck.forward_kinematics(ipanema, np.zeros(8))
    np.testing.assert_allclose(home.position, ipanema.home_position, atol=1e-9)
    straight = ck.forward_kinematics(ipanema, np.zeros(8), cable_model="straight")
    assert type(straight) is ck.ForwardKinematicsResult
    np.testing.assert_allclose(straight.position, ipanema.home_position, atol=1e-9)


@pytest.mark.parametrize("cable_model", ["catenary", "elastic"])
def test_round_trip_with_a_loop(heavy_b, cable_model):
    P = np.array([[0.1, 0.0, 1.2], [0.3, 0.2, 1.5], [-0.4, 0.1, 0.8]])
    alpha = np.array([0.0, 0.7, -1.3])
    st = ck.cable_statics(heavy_b, P, gamma=0.2, cable_model=cable_model)
    assert (st.status == "ok").all()
    rho = paid_out_lengths(heavy_b, st.unstretched_lengths, alpha)
    fk = ck.sag_forward_kinematics(heavy_b, rho, gamma=0.2, cable_model=cable_model)
    assert (fk.status == "ok").all()
    np.testing.assert_allclose(fk.position, P, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fk.alpha, alpha, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fk.tensions, st.tensions, rtol=0, atol=1e-6)
    np.testing.assert_allclose(fk.unstretched_lengths, st.unstretched_lengths, atol=1e-12)


def test_planar_body_round_trip():
    r = ck.load_robot(EXAMPLES / "planar-body-4.yaml").replace(linear_density=np.full(4, 0.05))
    P = r.home_position + np.array([[0.1, 0.05, 0.0], [-0.15, 0.1, 0.0]])
    rpy = np.array([[0.0, 0.0, 0.1], [0.0, 0.0, -0.05]])
    st = ck.cable_statics(r, P, rpy=rpy, cable_model="catenary")
    assert (st.status == "ok").all()
    fk = ck.sag_forward_kinematics(r, st.unstretched_lengths, cable_model="catenary")
    assert (fk.status == "ok").all()
    np.testing.assert_allclose(fk.position, P, atol=1e-9)
    np.testing.assert_allclose(fk.rpy, rpy, atol=1e-9)


def test_straight_limit(ipanema):
    # Lengths that hold a pose p with the straight statics' tensions tau on elastic
    # cables, L0 = l / (1 + tau / EA): as the cables lose their weight the catenary's pose
    # tends to p (its error falling at least as the density) and its tensions to tau; weightless, it
    # is p itself for every stiffness, and as EA -> inf the lengths tend to the rigid ones,
    # whose straight forward kinematics is p.
    p, rpy = POSES[1], RPY[1]
    tau = ck.solve_tensions(ipanema, p, rpy=rpy).tensions
    lengths = ck.inverse_kinematics(ipanema, p, rpy=rpy).branch_lengths
    for EA in (1e6, 1e9, 1e12):
        L0 = lengths / (1.0 + tau / EA)
        r = ipanema.replace(stiffness=np.full(8, EA))
        el = ck.sag_forward_kinematics(r, L0, cable_model="elastic")
        assert el.ok
        np.testing.assert_allclose(el.position, p, rtol=0, atol=1e-9)
        # The tensions to the round-off of the lengths times the cables' stiffness EA / L.
        np.testing.assert_allclose(el.tensions, tau, rtol=1e-7, atol=1e-15 * EA)
        errors = []
        for rho in (1e-4, 1e-6):
            cat = ck.sag_forward_kinematics(
                r.replace(linear_density=np.full(8, rho)), L0, cable_model="catenary"
            )
            assert cat.ok
            errors.append(np.abs(cat.position - p).max())
        # At least as the density: the weight stretches the cable by w L^2 / (2 EA), the sag
        # shortens the chord by (w L / tau)^2 L / 24.
        assert errors[1] < 1e-8 and errors[0] / errors[1] > 50
    straight = ck.sag_forward_kinematics(ipanema, lengths, cable_model="straight")
    assert straight.ok and straight.cable_model == "straight"
    np.testing.assert_allclose(straight.position, p, atol=1e-10)
    np.testing.assert_allclose(straight.tensions, tau, rtol=1e-9)


def _independent_equilibrium(robot, L0, x0):
    """The same physics written from Irvine's printed spans (asinh, sqrt), solved by
    SciPy's least_squares over position, rotation vector and the anchor forces."""
    from scipy.optimize import least_squares

    m = robot.n_cables
    w = robot.linear_density * 9.81
    EA = robot.stiffness
    A, b = robot.exit_points, robot.anchors
    weight = np.array([0.0, 0.0, -9.81 * robot.mass])

    def fun(u):
        p, th, H, V = u[:3], u[3:6], u[6 : 6 + m], u[6 + m :]
        R = rotation_from_vector(th)
        Bw = p + b @ R.T
        d = Bw - A
        z = d[:, 2]
        x = np.hypot(d[:, 0], d[:, 1])
        xc = H * L0 / EA + H / w * (np.arcsinh(V / H) - np.arcsinh((V - w * L0) / H))
        zc = (
            V * L0 / EA
            - w * L0**2 / (2 * EA)
            + (np.sqrt(H**2 + V**2) - np.sqrt(H**2 + (V - w * L0) ** 2)) / w
        )
        hdir = np.column_stack([d[:, 0] / x, d[:, 1] / x, np.zeros(m)])
        f = H[:, None] * hdir + V[:, None] * np.array([0.0, 0.0, 1.0])
        force = weight - f.sum(axis=0)
        moment = -np.cross(Bw - p, f).sum(axis=0)
        return np.concatenate([xc - x, zc - z, force / 100.0, moment / 100.0])

    sol = least_squares(fun, x0, xtol=1e-15, ftol=1e-15, gtol=1e-15, method="lm")
    return sol.x[:3], rotation_from_vector(sol.x[3:6]), sol.x[6 : 6 + m], sol.x[6 + m :]


def test_against_an_independent_least_squares_solve(ipanema):
    # Lengths that no statics gave: the equilibrium's at a pose, each cable 3 mm longer or
    # shorter; the tensions follow from the lengths alone.
    st = ck.cable_statics(ipanema, POSES[0], rpy=RPY[0])
    L0 = st.unstretched_lengths + 3e-3 * np.array([1, -1, 1, -1, -1, 1, -1, 1])
    fk = ck.sag_forward_kinematics(ipanema, L0)
    assert fk.ok
    # SciPy starts from the statics' pose and forces, not from this module's answer.
    x0 = np.concatenate([POSES[0], np.zeros(3), st.horizontal_forces, st.vertical_forces])
    p, R, H, V = _independent_equilibrium(ipanema, L0, x0)
    assert np.abs(fk.position - POSES[0]).max() > 1e-4  # the lengths moved the platform
    np.testing.assert_allclose(fk.position, p, atol=1e-8)
    np.testing.assert_allclose(fk.rotation, R, atol=1e-8)
    np.testing.assert_allclose(fk.horizontal_forces, H, rtol=1e-7)
    np.testing.assert_allclose(fk.vertical_forces, V, rtol=1e-7, atol=1e-6)


def _state(robot, rng, N=3):
    p = robot.home_position + rng.uniform(-0.3, 0.3, (N, 3))
    R = rotation_from_rpy(rng.uniform(-0.2, 0.2, (N, 3)))
    if robot.motion != "spatial":
        R = np.broadcast_to(np.eye(3), (N, 3, 3)).copy()
    alpha = rng.uniform(-1, 1, N)
    H = rng.uniform(20, 200, (N, robot.n_cables))
    V = rng.uniform(-50, 150, (N, robot.n_cables))
    ik = ck.inverse_kinematics(robot, p, rotation=R if robot.motion == "spatial" else None)
    rho = ik.branch_lengths * (1 - 1e-3) + rng.uniform(-0.01, 0.01, (N, robot.n_cables))
    return rho, p, R, alpha, H, V


@pytest.mark.parametrize("name", ["ipanema", "cdsmg"])
def test_jacobian_against_central_differences(ipanema, heavy_b, name):
    # Away from equilibrium (random forces and lengths), with the centre of mass off P so
    # that the weight's moment turns with the platform, and a pulley moment on the loop.
    rng = np.random.default_rng(3)
    if name == "ipanema":
        robot = ipanema.replace(center_of_mass=np.array([0.05, 0.02, -0.1]))
        kw = {"wrench": np.array([5.0, -3.0, 2.0, 0.4, 0.1, -0.2])}
    else:
        robot = heavy_b.replace(pulley_load="environment")
        kw = {"gamma": 0.3}
    rho, p, R, alpha, H, V = _state(robot, rng)
    m = robot.n_cables
    rows = equilibrium_rows(robot)
    n = len(rows)
    f, J = sag_fk_system(robot, rho, p, R, alpha, H, V, cable_model="catenary", **kw)
    assert f.shape == (3, 2 * m + n) and J.shape == (3, 2 * m + n, n + 2 * m)

    def moved(k, h):
        tw = np.zeros(7)
        dH = np.zeros(m)
        dV = np.zeros(m)
        if k < n:
            tw[rows[k]] = h
        elif k < n + m:
            dH[k - n] = h
        else:
            dV[k - n - m] = h
        Rn = rotation_from_vector(tw[3:6]) @ R
        return sag_fk_system(
            robot, rho, p + tw[:3], Rn, alpha + tw[6], H + dH, V + dV, cable_model="catenary", **kw
        )[0]

    for k in range(n + 2 * m):
        h = 1e-6 if k < n else 1e-4
        fd = (moved(k, h) - moved(k, -h)) / (2 * h)
        scale = np.abs(J[..., k]).max() + 1e-12
        np.testing.assert_allclose(J[..., k], fd, rtol=0, atol=2e-6 * scale + 1e-9)


def test_vectorised_over_poses(ipanema):
    st = ck.cable_statics(ipanema, POSES, rpy=RPY)
    L0 = st.unstretched_lengths.reshape(2, 2, 8)
    fk = ck.sag_forward_kinematics(ipanema, L0)
    assert fk.position.shape == (2, 2, 3) and fk.tensions.shape == (2, 2, 8)
    assert fk.status.shape == (2, 2) and fk.rotation.shape == (2, 2, 3, 3)
    one = ck.sag_forward_kinematics(ipanema, L0[1, 0])
    assert one.position.shape == (3,)
    np.testing.assert_allclose(one.position, fk.position[1, 0], atol=1e-12)
    rec = fk.records()
    assert len(rec) == 4 and len(rec[0]["tensions"]) == 8
    json.loads(fk.to_json())


def test_statuses(ipanema):
    st = ck.cable_statics(ipanema, POSES[0], rpy=RPY[0])
    short = ck.sag_forward_kinematics(ipanema, st.unstretched_lengths, max_iterations=1)
    assert short.status == "not-converged" and short.residual > 0
    # Rigid lengths on weightless elastic cables: the platform sinks by the stretch and
    # the lower cables go slack (no tension), which is not modelled.
    lengths = ck.inverse_kinematics(ipanema, POSES[1], rpy=RPY[1]).branch_lengths
    fk = ck.sag_forward_kinematics(ipanema, lengths, cable_model="elastic")
    assert fk.status == "slack" and not fk.ok
    assert fk.horizontal_forces.min() < 1e-6 * fk.tensions.max()
    # One cable 5 cm longer: weightless it goes slack; with its weight it hangs in a deeper
    # catenary, with less tension: an equilibrium.
    el = ck.cable_statics(ipanema, POSES[0], cable_model="elastic")
    longer = np.array([0.05, 0, 0, 0, 0, 0, 0, 0])
    fk = ck.sag_forward_kinematics(ipanema, el.unstretched_lengths + longer, cable_model="elastic")
    assert fk.status == "slack" and fk.tensions[0] < 1e-6
    st = ck.cable_statics(ipanema, POSES[0])
    cat = ck.sag_forward_kinematics(ipanema, st.unstretched_lengths + longer)
    assert cat.status == "ok" and 0 < cat.tensions[0] < 0.5 * st.tensions[0]
    # Lifted by 5 kN: the upper cables would have to push; no equilibrium with every cable
    # taut, flagged with the residual left (0.2 N here), not a pose.
    up = ck.sag_forward_kinematics(
        ipanema, st.unstretched_lengths, wrench=np.array([0.0, 0, 5000, 0, 0, 0])
    )
    assert up.status in ("no-equilibrium", "slack") and not up.ok
    assert up.equilibrium_residual > 1e-3
    # A 100 kN pull down has one: the platform sinks 1.5 m on the stretching cables.
    down = ck.sag_forward_kinematics(
        ipanema, st.unstretched_lengths, wrench=np.array([0.0, 0, -1e5, 0, 0, 0])
    )
    assert down.ok and down.position[2] < 1.0 and down.equilibrium_residual < 1e-9


def test_bad_input(ipanema):
    with pytest.raises(InputError, match="paid_out"):
        ck.sag_forward_kinematics(ipanema)
    with pytest.raises(InputError, match="paid_out"):
        ck.sag_forward_kinematics(ipanema, np.ones(8), motor_angles=np.zeros(8))
    with pytest.raises(ck.errors.ShapeError, match="paid_out"):
        ck.sag_forward_kinematics(ipanema, np.ones(7))
    with pytest.raises(InputError, match="cable_model"):
        ck.sag_forward_kinematics(ipanema, np.ones(8), cable_model="sagging")
    # A catenary file over exit pulleys: straight cables when asked for
    # (tests/test_sag_forward_pulleys.py for its catenaries).
    routed = ck.load_robot(EXAMPLES / "ipanema-8-pulleys.yaml")
    assert routed.cable_model == "catenary"
    fk = ck.forward_kinematics(routed, np.zeros(8), cable_model="straight")
    assert type(fk) is ck.ForwardKinematicsResult and fk.ok
    np.testing.assert_allclose(fk.position, routed.home_position, atol=1e-9)


def test_cli(ipanema, capsys):
    path = str(EXAMPLES / "ipanema-8.yaml")
    assert main(["fk", path, "--motor-angles=0,0,0,0,0,0,0,0", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(rec["position"], ipanema.home_position, atol=1e-9)
    assert rec["status"] == "ok" and len(rec["exit_tensions"]) == 8
    theta = np.array([1.0, 0, 0, 0, 0, 0, 0, 0])
    assert main(["fk", path, f"--motor-angles={','.join(map(str, theta))}", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    api = ck.forward_kinematics(ipanema, theta)
    np.testing.assert_allclose(rec["position"], api.position, atol=1e-12)
    assert main(["fk", path, "--motor-angles=0,0,0,0,0,0,0,0", "--cable-model", "straight",
                 "--json"]) == 0  # fmt: skip
    rec = json.loads(capsys.readouterr().out)
    assert "tensions" not in rec
    assert main(["fk", path, "--motor-angles=0,0,0,0,0,0,0,0"]) == 0
    out = capsys.readouterr().out
    assert "tension 1" in out and "exit" in out
    assert main(["fk", "cdsmg-b", "--motor-angles=0,0,0,0", "--cable-model", "bad"]) == 1
    assert "cable_model" in capsys.readouterr().err
    routed = str(EXAMPLES / "ipanema-8-pulleys.yaml")
    assert main(["fk", routed, "--motor-angles=0,0,0,0,0,0,0,0", "--json"]) == 0
    out, err = capsys.readouterr()
    assert "tensions" in json.loads(out) and "note" not in err
    args = ["fk", routed, "--motor-angles=0,0,0,0,0,0,0,0", "--cable-model", "straight"]
    assert main([*args, "--json"]) == 0
    assert "tensions" not in json.loads(capsys.readouterr().out)
