"""Sagging cables over swivel exit pulleys (docs/cable-models.md): the elastic catenary
from the tangent point, which follows the catenary's exit-end tangent."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import fsolve, least_squares

import cablekit as ck
from cablekit.kernels.catenary_pulley import TANGENT_TOLERANCE, solve_routed_catenary
from cablekit.kernels.pulley import exit_pulley_geometry, reference_directions
from cablekit.kernels.status import Status

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"
UP = np.array([0.0, 0.0, 1.0])
POSITIONS = np.array([[3.0, 1.5, 2.0], [-4.0, 2.5, 1.5], [0.0, 0.0, 2.5], [5.0, -3.0, 3.8]])


@pytest.fixture(scope="module")
def robot():
    return ck.load_robot(EXAMPLES / "ipanema-8-pulleys.yaml")


def _w(r):
    return r.linear_density * float(np.linalg.norm(r.gravity))


def _anchor_points(r, p, rpy=None):
    R = np.eye(3) if rpy is None else ck.rotation_from_rpy(rpy)
    return np.asarray(p)[..., None, :] + r.anchors @ np.swapaxes(R, -1, -2)


# --------------------------------------------------------------- an independent solve
def irvine_for_tension(x, z, Tb, w, EA):
    """The catenary with tension Tb at B from Irvine's eqs. 2.21-2.22 as printed (SciPy's
    fsolve on the angle of the tension at B and L0): (H, V, L0)."""

    def spans(th, L0):
        H, V = Tb * np.cos(th), Tb * np.sin(th)
        c = w * L0
        xs = H * L0 / EA + H / w * (np.arcsinh(V / H) - np.arcsinh((V - c) / H))
        zs = V * L0 / EA - c * L0 / (2 * EA) + (np.hypot(H, V) - np.hypot(H, V - c)) / w
        return xs, zs

    def f(q):
        xs, zs = spans(q[0], q[1])
        return [xs - x, zs - z]

    chord = np.hypot(x, z)
    th0 = np.arctan2(z, x) + w * chord / (2 * Tb)
    with warnings.catch_warnings():  # fsolve's note when it stops at round-off
        warnings.simplefilter("ignore", RuntimeWarning)
        th, L0 = fsolve(f, [th0, chord / (1 + Tb / EA)], xtol=1e-13)
    return Tb * np.cos(th), Tb * np.sin(th), L0


def brute_force_tangent(A, u, r, B, Tb, w, EA):
    """The point of the wheel where the catenary to B (tension Tb there) leaves
    tangentially: a grid over the swivel and wrap angles, then least squares on the
    mismatch between the catenary's exit-end tangent and the wheel's tangent."""
    n0 = reference_directions(u[None])[0]
    n1 = np.cross(u, n0)

    def wheel(q):
        g, b = q
        n = np.cos(g) * n0 + np.sin(g) * n1
        T = A + r * (1 - np.cos(b)) * n + r * np.sin(b) * u
        return T, np.sin(b) * n + np.cos(b) * u

    def exit_tangent(T):
        d = B - T
        z = d @ UP
        dh = d - z * UP
        x = np.linalg.norm(dh)
        H, V, L0 = irvine_for_tension(x, z, Tb, w, EA)
        c = w * L0
        TA = np.hypot(H, V - c)
        return (H * dh / x + (V - c) * UP) / TA, L0, TA

    def mismatch(q):
        T, tw = wheel(q)
        return exit_tangent(T)[0] - tw

    grid = [(g, b) for g in np.linspace(-np.pi, np.pi, 24, endpoint=False)
            for b in np.linspace(0.05, np.pi - 0.05, 12)]  # fmt: skip
    q0 = min(grid, key=lambda q: np.linalg.norm(mismatch(q)))
    q = least_squares(mismatch, q0, xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    T, _ = wheel(q)
    _, L0, TA = exit_tangent(T)
    beta = q[1] % (2 * np.pi)
    return T, beta, L0 + r * beta / (1 + TA / EA), np.linalg.norm(mismatch(q))


def test_the_tangent_point_against_a_brute_force_search(robot):
    # At the statics' anchor tensions of two poses, every cable's tangent point, wrap and
    # unstretched length against the grid-and-least-squares search over the wheel with
    # Irvine's catenary written above.
    p = POSITIONS[:2]
    res = ck.cable_statics(robot, p)
    assert (res.status == "ok").all()
    B = _anchor_points(robot, p)
    w, EA = _w(robot), robot.stiffness
    rc = solve_routed_catenary(
        B, robot.exit_points, robot.exit_pulley_axis, robot.exit_pulley_radius, UP,
        res.tensions, w[None], EA[None],
    )  # fmt: skip
    assert (rc.status == Status.OK).all()
    for k in range(len(p)):
        for i in range(robot.n_cables):
            T, beta, L0, miss = brute_force_tangent(
                robot.exit_points[i], robot.exit_pulley_axis[i], robot.exit_pulley_radius[i],
                B[k, i], res.tensions[k, i], w[i], EA[i],
            )  # fmt: skip
            assert miss < 1e-12
            np.testing.assert_allclose(rc.tangent_points[k, i], T, rtol=0, atol=1e-10)
            assert abs(rc.wrap[k, i] - beta) < 1e-9
            assert abs(rc.unstretched_lengths[k, i] - L0) < 1e-9
            assert abs(res.unstretched_lengths[k, i] - L0) < 1e-9


def test_the_catenary_leaves_the_wheel_tangentially_and_reaches_the_anchor(robot):
    p = np.array([[1.0, -2.0, 3.0], [-5.0, -3.5, 1.2]])
    res = ck.cable_statics(robot, p)
    B = _anchor_points(robot, p)
    rc = solve_routed_catenary(
        B, robot.exit_points, robot.exit_pulley_axis, robot.exit_pulley_radius, UP,
        res.tensions, _w(robot)[None], robot.stiffness[None],
    )  # fmt: skip
    u, r = robot.exit_pulley_axis, robot.exit_pulley_radius
    e, beta, T = rc.swivel_direction, rc.wrap, rc.tangent_points
    # The tangent point lies on the wheel (radius r about A + r e, in the plane of e, u).
    C = robot.exit_points + r[:, None] * e
    np.testing.assert_allclose(np.linalg.norm(T - C, axis=-1), np.broadcast_to(r, beta.shape))
    np.testing.assert_allclose(np.einsum("kmi,kmi->km", T - C, np.cross(e, u)), 0, atol=1e-15)
    # The catenary's exit-end tangent is the wheel's tangent there.
    tw = np.sin(beta)[..., None] * e + np.cos(beta)[..., None] * u
    assert np.abs(rc.exit_tangent - tw).max() < 2 * TANGENT_TOLERANCE
    # The catenary's shape from T ends at B.
    sh = ck.kernels.catenary.catenary_shape(
        rc.free.H, rc.free.V, rc.free.L0, _w(robot)[None], robot.stiffness[None], n=3
    )
    xs, zs = sh[1][..., -1], sh[2][..., -1]
    end = T + xs[..., None] * rc.horizontal + zs[..., None] * UP
    np.testing.assert_allclose(end, B, rtol=0, atol=1e-9)
    # The wrap's unstretched length carries the exit-end tension.
    arc = rc.unstretched_lengths - rc.free.L0
    np.testing.assert_allclose(arc, r * beta / (1 + rc.exit_tension / robot.stiffness))
    # The winch's tension is the catenary's at T.
    np.testing.assert_allclose(res.exit_tensions, rc.exit_tension, rtol=1e-9)


def test_zero_density_is_the_straight_pulley_model(robot):
    r0 = robot.replace(linear_density=np.zeros(8))
    rng = np.random.default_rng(4)
    p = rng.uniform([-5, -3, 1.2], [5, 3, 3.8], (6, 3))
    rpy = rng.uniform(-0.1, 0.1, (6, 3))
    cat = ck.cable_statics(r0, p, rpy=rpy, cable_model="catenary")
    el = ck.cable_statics(r0, p, rpy=rpy, cable_model="elastic")
    assert (cat.status == el.status).all() and (cat.status == "ok").all()
    np.testing.assert_allclose(cat.tensions, el.tensions, rtol=0, atol=1e-7)
    np.testing.assert_allclose(cat.unstretched_lengths, el.unstretched_lengths, atol=1e-12)
    np.testing.assert_allclose(cat.anchor_directions, el.anchor_directions, atol=1e-12)
    np.testing.assert_allclose(cat.straight_lengths, el.straight_lengths, atol=0)
    # The tangent points and wraps are the straight pulleys'.
    B = _anchor_points(r0, p, rpy)
    g = exit_pulley_geometry(B, r0.exit_points, r0.exit_pulley_axis, r0.exit_pulley_radius)
    rc = solve_routed_catenary(
        B, r0.exit_points, r0.exit_pulley_axis, r0.exit_pulley_radius, UP,
        cat.tensions, 0.0, r0.stiffness[None],
    )  # fmt: skip
    np.testing.assert_allclose(rc.tangent_points, g.tangent_points, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rc.wrap, g.wrap, rtol=0, atol=1e-12)
    # Inextensible too: the rigid routed lengths.
    rigid = r0.replace(stiffness=np.full(8, 1e16))
    ik = ck.sag_inverse_kinematics(rigid, p, rpy=rpy, tensions=cat.tensions)
    straight = ck.inverse_kinematics(rigid, p, rpy=rpy).branch_lengths
    np.testing.assert_allclose(ik.unstretched_lengths, straight, rtol=0, atol=1e-10)


def test_a_vanishing_wheel_is_the_catenary_without_pulley(robot):
    p = POSITIONS
    bare = ck.cable_statics(robot.replace(exit_pulley_radius=np.zeros(8)), p)
    errors = []
    for r in (1e-2, 1e-3, 1e-4, 1e-5):
        res = ck.cable_statics(robot.replace(exit_pulley_radius=np.full(8, r)), p)
        assert (res.status == "ok").all()
        errors.append(
            (
                np.abs(res.unstretched_lengths - bare.unstretched_lengths).max(),
                np.abs(res.tensions - bare.tensions).max(),
                np.abs(res.anchor_directions - bare.anchor_directions).max(),
            )
        )
    errors = np.array(errors)
    # First order in r: each tenfold smaller wheel, about ten times closer.
    assert (errors[1:] < 0.2 * errors[:-1]).all(), errors
    assert errors[-1, 0] < 1e-4 and errors[-1, 1] < 5e-2 and errors[-1, 2] < 1e-5


def test_inverse_kinematics_at_given_tensions_is_the_statics(robot):
    res = ck.cable_statics(robot, POSITIONS)
    ik = ck.sag_inverse_kinematics(robot, POSITIONS, tensions=res.tensions)
    assert (ik.status == "ok").all()
    np.testing.assert_allclose(ik.unstretched_lengths, res.unstretched_lengths, atol=1e-10)
    np.testing.assert_allclose(ik.anchor_directions, res.anchor_directions, atol=1e-10)
    np.testing.assert_allclose(ik.exit_tensions, res.exit_tensions, rtol=1e-10)
    # The equilibrium holds with the catenaries' anchor directions.
    assert (res.residual < 1e-6).all()
    # Sag over a pulley against pulley-only and sag-only: centimetres, both ways.
    el = ck.cable_statics(robot, POSITIONS, cable_model="elastic")
    bare = ck.cable_statics(robot.replace(exit_pulley_radius=np.zeros(8)), POSITIONS)
    assert 1e-3 < np.abs(res.unstretched_lengths - el.unstretched_lengths).max() < 0.1
    assert 1e-2 < np.abs(res.unstretched_lengths - bare.unstretched_lengths).max() < 0.2


def test_invariant_under_a_turn_of_the_whole_robot_about_the_vertical(robot):
    c, s = np.cos(0.7), np.sin(0.7)
    Q = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    turned = robot.replace(
        exit_points=robot.exit_points @ Q.T, exit_pulley_axis=robot.exit_pulley_axis @ Q.T
    )
    p = POSITIONS[:2]
    a = ck.cable_statics(robot, p, rpy=[0.0, 0.0, 0.0])
    b = ck.cable_statics(turned, p @ Q.T, rotation=Q)
    np.testing.assert_allclose(b.unstretched_lengths, a.unstretched_lengths, atol=1e-9)
    np.testing.assert_allclose(b.tensions, a.tensions, rtol=1e-7)
    np.testing.assert_allclose(b.anchor_directions, a.anchor_directions @ Q.T, atol=1e-9)


def test_degenerate_and_not_converged_poses_have_statuses_never_nan(robot):
    # The anchor of cable 1 straight below its upper exit, on the swivel axis (+z).
    p_axis = robot.exit_points[0] - [0.0, 0.0, 2.5] - robot.anchors[0]
    p = np.array([p_axis, POSITIONS[0]])
    res = ck.cable_statics(robot, p)
    assert list(res.status) == ["singular", "ok"]
    for f in ("tensions", "unstretched_lengths", "anchor_directions", "exit_tensions"):
        assert np.isfinite(getattr(res, f)).all(), f
    ik = ck.sag_inverse_kinematics(robot, p, tensions=np.full((2, 8), 300.0))
    assert ik.status[0] == "degenerate" and np.isfinite(ik.unstretched_lengths).all()
    # The fixed point stopped early.
    short = ck.cable_statics(robot, POSITIONS[:1], max_iterations=1)
    assert short.status[0] == "not-converged" and np.isfinite(short.residual).all()
    B = _anchor_points(robot, POSITIONS[:1])
    rc = solve_routed_catenary(
        B, robot.exit_points, robot.exit_pulley_axis, robot.exit_pulley_radius, UP,
        np.full((1, 8), 300.0), _w(robot)[None], robot.stiffness[None], max_iterations=0,
    )  # fmt: skip
    assert (rc.status == Status.NOT_CONVERGED).all()
    assert np.isfinite(rc.unstretched_lengths).all()


def test_a_wrap_beyond_the_range_is_unreachable(robot):
    tight = robot.replace(exit_pulley_max_wrap=np.full(8, 0.5))
    ik = ck.sag_inverse_kinematics(tight, POSITIONS[:1], tensions=np.full((1, 8), 300.0))
    assert ik.status[0] == "unreachable" and np.isfinite(ik.unstretched_lengths).all()


def test_cli_statics_and_ik_with_catenaries_over_pulleys(capsys):
    import json

    from cablekit.cli import main

    path = str(EXAMPLES / "ipanema-8-pulleys.yaml")
    assert main(["statics", path, "--position", "3", "1.5", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    res = ck.cable_statics(ck.load_robot(path), [3.0, 1.5, 2.0])
    assert out["status"] == "ok"
    assert main(["ik", path, "--position", "3", "1.5", "2", "--json"]) == 0
    ik = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(ik["sag_unstretched_lengths"], res.unstretched_lengths)
    np.testing.assert_allclose(ik["sag_exit_tensions"], res.exit_tensions)
