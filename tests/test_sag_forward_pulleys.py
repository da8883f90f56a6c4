"""Forward kinematics with sagging cables over swivel exit pulleys
(cablekit.sag_forward_pulleys, docs/cable-models.md)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
import cablekit.sag_forward_pulleys as sfp
from cablekit.cli import main
from cablekit.kernels.catenary import catenary_end_tensions
from cablekit.kernels.catenary_pulley import TANGENT_TOLERANCE, solve_routed_catenary
from cablekit.kernels.status import Status
from cablekit.sag_forward import fk_cable_model, sag_fk_system
from cablekit.spatial import rotation_from_vector

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"
# Poses over the workspace of ipanema-8-pulleys, some turned.
POSITIONS = np.array([[3.0, 1.5, 2.0], [-4.0, 2.5, 1.5], [0.0, 0.0, 2.5], [-2.0, -1.0, 3.0]])
RPY = np.array([[0.05, -0.03, 0.1], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [-0.04, 0.02, 0.03]])


@pytest.fixture(scope="module")
def routed():
    return ck.load_robot(EXAMPLES / "ipanema-8-pulleys.yaml")


@pytest.fixture(scope="module")
def round_trip(routed):
    R = ck.rotation_from_rpy(RPY)
    st = ck.cable_statics(routed, POSITIONS, rotation=R, cable_model="catenary")
    assert (st.status == "ok").all()
    fk = ck.sag_forward_kinematics(routed, st.unstretched_lengths)
    return R, st, fk


def test_round_trip_statics(routed, round_trip):
    # pose -> L0 (the catenary statics over the pulleys) -> pose.
    R, st, fk = round_trip
    assert type(fk) is ck.SagForwardKinematicsResult and fk.cable_model == "catenary"
    assert (fk.status == "ok").all()
    np.testing.assert_allclose(fk.position, POSITIONS, rtol=0, atol=1e-9)
    np.testing.assert_allclose(fk.rotation, R, rtol=0, atol=1e-9)
    # The equilibrium's tensions are the statics' (the statics' distribution is the only
    # one that the stretch and sag admit at these lengths).
    np.testing.assert_allclose(fk.tensions, st.tensions, rtol=1e-6)
    np.testing.assert_allclose(fk.exit_tensions, st.exit_tensions, rtol=1e-6)
    np.testing.assert_allclose(fk.unstretched_lengths, st.unstretched_lengths, rtol=0, atol=1e-15)
    assert np.isfinite(fk.residual).all() and (fk.residual < 1e-10).all()


def test_round_trip_inverse(routed, round_trip):
    # The pose and anchor tensions found -> the inverse kinematics over the pulleys gives
    # back the lengths given, and the kernel's tangent points are tangent to the catenary.
    _, st, fk = round_trip
    ik = ck.sag_inverse_kinematics(
        routed, fk.position, tensions=fk.tensions, rotation=fk.rotation, cable_model="catenary"
    )
    assert (ik.status == "ok").all()
    np.testing.assert_allclose(ik.unstretched_lengths, st.unstretched_lengths, rtol=0, atol=1e-9)
    B = fk.position[:, None, :] + routed.anchors @ np.swapaxes(fk.rotation, -1, -2)
    w = routed.linear_density * float(np.linalg.norm(routed.gravity))
    rc = solve_routed_catenary(
        B, routed.exit_points, routed.exit_pulley_axis, routed.exit_pulley_radius,
        [0.0, 0.0, 1.0], fk.tensions, w, routed.stiffness,
    )  # fmt: skip
    assert (rc.status == Status.OK).all()
    np.testing.assert_allclose(rc.unstretched_lengths, st.unstretched_lengths, atol=1e-9)
    np.testing.assert_allclose(rc.free.H, fk.horizontal_forces, rtol=1e-6)


def test_outer_fixed_point(routed, round_trip):
    # The tangent points settle with the catenary leaving each wheel tangentially, in a
    # few outer iterations (contraction about r / L_f).
    R, st, _ = round_trip
    N = len(POSITIONS)
    start = ck.sag_forward_kinematics(routed, st.unstretched_lengths, cable_model="straight")
    out = sfp.pulley_newton(
        routed, "catenary", st.unstretched_lengths, start.position, start.rotation,
        start.alpha, np.zeros(N), None, None, 50,
    )  # fmt: skip
    assert (out["status"] == Status.OK).all()
    assert (out["outer_iterations"] >= 2).all() and (out["outer_iterations"] <= 8).all()
    # The free catenary's tangent at T against the wheel's tangent there.
    B = out["p"][:, None, :] + routed.anchors @ np.swapaxes(out["R"], -1, -2)
    w = routed.linear_density * 9.81
    TA, _ = catenary_end_tensions(out["H"], out["V"], out["free_lengths"], w)
    d = B - out["tangent_points"]
    h = d.copy()
    h[..., 2] = 0.0
    h /= np.linalg.norm(h, axis=-1, keepdims=True)
    t = out["H"][..., None] * h + (out["V"] - w * out["free_lengths"])[..., None] * [0, 0, 1]
    t /= TA[..., None]
    T, A = out["tangent_points"], routed.exit_points
    # The wheel's centre C = A + r e with e normal to the axis; T on the rim, t normal to CT.
    u, r = routed.exit_pulley_axis, routed.exit_pulley_radius[0]
    along = np.einsum("nmi,mi->nm", t, u)
    e = t - along[..., None] * u
    e /= np.linalg.norm(e, axis=-1, keepdims=True)
    C = A + r * e
    np.testing.assert_allclose(np.linalg.norm(T - C, axis=-1), r, atol=1e-12)
    assert np.abs(np.einsum("nmi,nmi->nm", T - C, t)).max() <= 10 * r * TANGENT_TOLERANCE
    # The cable's unstretched length: the free catenary's and the wrap's.
    arc = r * out["wrap"] / (1 + TA / routed.stiffness)
    np.testing.assert_allclose(out["free_lengths"] + arc, st.unstretched_lengths, atol=1e-12)


def test_elastic_round_trip(routed):
    st = ck.cable_statics(routed, POSITIONS[:2], rpy=RPY[:2], cable_model="elastic")
    fk = ck.sag_forward_kinematics(routed, st.unstretched_lengths, cable_model="elastic")
    assert (fk.status == "ok").all()
    np.testing.assert_allclose(fk.position, POSITIONS[:2], atol=1e-9)


def test_weightless_stiff_limit_is_straight(routed):
    # Density -> 0 and stiffness -> infinity: the straight pulley forward kinematics of
    # the same lengths.
    light = routed.replace(linear_density=np.full(8, 1e-9), stiffness=np.full(8, 1e13))
    st = ck.cable_statics(light, POSITIONS, rpy=RPY, cable_model="catenary")
    fk = ck.sag_forward_kinematics(light, st.unstretched_lengths, cable_model="catenary")
    straight = ck.sag_forward_kinematics(light, st.unstretched_lengths, cable_model="straight")
    assert (fk.status == "ok").all() and (straight.status == "ok").all()
    np.testing.assert_allclose(fk.position, straight.position, atol=1e-7)
    np.testing.assert_allclose(fk.rotation, straight.rotation, atol=1e-7)
    # ... and the sag FK of the real cables moves away from it (centimetres).
    heavy = ck.sag_forward_kinematics(routed, st.unstretched_lengths, cable_model="catenary")
    assert np.abs(heavy.position - straight.position).max() > 1e-3


def test_small_wheels_limit_is_no_pulleys(routed):
    # Radius -> 0: the catenary forward kinematics from the exit points.
    bare = routed.replace(exit_pulley_radius=np.zeros(8))
    small = routed.replace(exit_pulley_radius=np.full(8, 1e-7))
    st = ck.cable_statics(bare, POSITIONS, rpy=RPY, cable_model="catenary")
    ref = ck.sag_forward_kinematics(bare, st.unstretched_lengths)
    fk = ck.sag_forward_kinematics(small, st.unstretched_lengths)
    assert (ref.status == "ok").all() and (fk.status == "ok").all()
    np.testing.assert_allclose(fk.position, ref.position, atol=1e-5)
    np.testing.assert_allclose(fk.rotation, ref.rotation, atol=1e-5)
    np.testing.assert_allclose(fk.tensions, ref.tensions, rtol=1e-4)


def test_degenerate_and_not_converged(routed, monkeypatch):
    # An anchor on a swivel axis at the start: degenerate, finite, no solve.
    b = routed.anchors[0]
    p = (routed.exit_points[0] - b + [0.0, 0.0, -2.0])[None]
    R = np.eye(3)[None]
    rho = np.full((1, 8), 10.0)
    out = sfp.pulley_newton(routed, "catenary", rho, p, R, np.zeros(1), np.zeros(1), None,
                            None, 50)  # fmt: skip
    assert out["status"][0] == Status.DEGENERATE
    for k in ("p", "R", "H", "V", "span_residual", "equilibrium_residual"):
        assert np.isfinite(out[k]).all()
    # The tangent points given too few outer iterations: not-converged, never NaN.
    st = ck.cable_statics(routed, POSITIONS[:2], rpy=RPY[:2], cable_model="catenary")
    monkeypatch.setattr(sfp, "MAX_TANGENT_ITERATIONS", 1)
    fk = ck.sag_forward_kinematics(routed, st.unstretched_lengths)
    assert (fk.status == "not-converged").all() and not fk.success.any()
    for a in (fk.position, fk.tensions, fk.residual, fk.equilibrium_residual):
        assert np.isfinite(a).all()


def test_newton_limit_and_no_equilibrium(routed):
    st = ck.cable_statics(routed, POSITIONS[:2], rpy=RPY[:2], cable_model="catenary")
    fk = ck.sag_forward_kinematics(routed, st.unstretched_lengths, max_iterations=1)
    assert (fk.status == "not-converged").all()
    assert np.isfinite(fk.position).all() and np.isfinite(fk.tensions).all()
    # Lifted by 5 kN: the upper cables would have to push (as without pulleys,
    # tests/test_sag_forward.py); flagged with the residual left, not a pose.
    lift = [0.0, 0.0, 5000.0, 0.0, 0.0, 0.0]
    fk = ck.sag_forward_kinematics(routed, st.unstretched_lengths, wrench=lift)
    assert set(fk.status) <= {"slack", "no-equilibrium"} and not fk.success.any()
    assert (fk.equilibrium_residual > 1e-3).all()
    assert np.isfinite(fk.position).all() and np.isfinite(fk.tensions).all()
    # One cable 5 cm longer, weightless: slack; with its weight: a deeper catenary.
    el = ck.cable_statics(routed, POSITIONS[0], rpy=RPY[0], cable_model="elastic")
    longer = np.array([0.05, 0, 0, 0, 0, 0, 0, 0])
    fk = ck.sag_forward_kinematics(routed, el.unstretched_lengths + longer, cable_model="elastic")
    assert fk.status == "slack" and fk.tensions[0] < 1e-6 * fk.tensions.max()
    cat = ck.sag_forward_kinematics(routed, st.unstretched_lengths[0] + longer)
    assert cat.status == "ok" and 0 < cat.tensions[0] < 0.5 * st.tensions[0, 0]


def test_default_model_and_motor_angles(routed):
    # The file's catenary model is the default over exit pulleys too; the drums count
    # from the home pose's equilibrium.
    assert fk_cable_model(routed) == "catenary"
    fk = ck.forward_kinematics(routed, np.zeros(8))
    assert type(fk) is ck.SagForwardKinematicsResult and (fk.status == "ok").all()
    np.testing.assert_allclose(fk.position, routed.home_position, atol=1e-9)
    straight = ck.forward_kinematics(routed, np.zeros(8), cable_model="straight")
    assert type(straight) is ck.ForwardKinematicsResult


def test_cli(routed, capsys):
    path = str(EXAMPLES / "ipanema-8-pulleys.yaml")
    assert main(["fk", path, "--motor-angles=0,0,0,0,0,0,0,0", "--json"]) == 0
    out, err = capsys.readouterr()
    rec = json.loads(out)
    assert rec["status"] == "ok" and len(rec["exit_tensions"]) == 8 and "note" not in err
    np.testing.assert_allclose(rec["position"], routed.home_position, atol=1e-9)


def test_jacobian_at_fixed_tangent_points_by_finite_differences(routed, round_trip):
    # The system that Newton solves with the tangent points held fixed, against central
    # differences in the twist and the end forces.
    R, st, fk = round_trip
    N, m = 2, 8
    out = sfp.pulley_newton(
        routed, "catenary", st.unstretched_lengths[:N], fk.position[:N], fk.rotation[:N],
        fk.alpha[:N], np.zeros(N), None, None, 50,
    )  # fmt: skip
    T, free = out["tangent_points"], out["free_lengths"]
    p, Rm, a = out["p"] + 0.01, out["R"], out["alpha"]
    H, V = out["H"] * 1.01, out["V"] * 0.99
    f, J = sag_fk_system(routed, free, p, Rm, a, H, V, tangent_points=T)
    # At the solution the residual vanishes (the fixed point's last solve).
    f0, _ = sag_fk_system(routed, free, out["p"], Rm, a, out["H"], out["V"], tangent_points=T)
    assert np.abs(f0[:, : 2 * m]).max() < 1e-10 and np.abs(f0[:, 2 * m :]).max() < 1e-7
    n = 6

    def moved(k, h):
        tw = np.zeros(6)
        dH, dV = np.zeros(m), np.zeros(m)
        if k < n:
            tw[k] = h
        elif k < n + m:
            dH[k - n] = h
        else:
            dV[k - n - m] = h
        Rn = rotation_from_vector(tw[3:6]) @ Rm
        return sag_fk_system(routed, free, p + tw[:3], Rn, a, H + dH, V + dV,
                             tangent_points=T)[0]  # fmt: skip

    for k in range(n + 2 * m):
        h = 1e-6 if k < n else 1e-3
        fd = (moved(k, h) - moved(k, -h)) / (2 * h)
        scale = np.abs(J[..., k]).max() + 1e-12
        np.testing.assert_allclose(J[..., k], fd, rtol=0, atol=2e-6 * scale + 1e-9)


def test_wrap_beyond_the_range_is_unreachable(routed, round_trip):
    # The upper cables wrap their wheels by about 100 degrees: beyond a 60-degree range
    # the equilibrium is found but flagged, as in the inverse kinematics over pulleys.
    _, st, fk = round_trip
    narrow = routed.replace(exit_pulley_max_wrap=np.full(8, np.pi / 3))
    out = ck.sag_forward_kinematics(narrow, st.unstretched_lengths)
    assert (out.status == "unreachable").all() and not out.success.any()
    np.testing.assert_allclose(out.position, fk.position, atol=1e-12)
