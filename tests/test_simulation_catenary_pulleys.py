"""The elastic simulation with catenary cables over swivel exit pulleys.

Reference values: the catenary statics over pulleys (cable_statics, tested against a
brute-force tangent search with Irvine's equations in test_sag_pulleys.py), the catenary
simulation without pulleys (the limit r -> 0), the straight pulley simulation (the limit
w -> 0), central differences of the generalised forces, SciPy's DOP853 on the NumPy
right-hand side, and the NumPy reference of the compiled right-hand side.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import cablekit as ck
from cablekit.kernels.catenary_pulley import solve_routed_catenary
from cablekit.kernels.status import Status
from cablekit.simulation import (
    Drive,
    dynamics_model,
    energy,
    generalized_forces,
    rhs,
    simulate,
    state_from_pose,
    stiffness_matrix,
)
from cablekit.simulation.catenary import robot_branches, routed_catenary_branches
from cablekit.trajectory import Trajectory

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"
HOLD = [1.0, 0.5, 2.5]


@pytest.fixture(scope="module")
def routed():
    # ipanema-8-pulleys: 8 cables of 0.064 kg/m, EA = 1e6 N over 0.06 m swivel pulleys,
    # statics: {cable_model: catenary}; some damping so that its term is exercised.
    return ck.load_robot(EXAMPLES / "ipanema-8-pulleys.yaml").replace(damping=np.full(8, 200.0))


def _hold(duration=0.2, at=HOLD):
    return Trajectory.from_waypoints([0.0, duration], [list(at) + [0.0], list(at) + [0.0]])


def _move():
    return Trajectory.from_waypoints([0.0, 0.1], [[0.95, 0.45, 2.47, 0.0], HOLD + [0.0]])


# ------------------------------------------------------------------ forces and stiffness
def test_branches_at_the_statics_lengths_balance_the_platform(routed):
    # Drums at cable_statics' unstretched lengths: the branches' forces are the statics'
    # tensions (to its fixed point's 1e-7 N) and balance the platform's weight.
    st = ck.cable_statics(routed, HOLD)
    assert st.status == "ok"
    cb, _, _, wh = robot_branches(
        routed, HOLD, np.eye(3), 0.0, paid_out=st.unstretched_lengths, wheels=True
    )
    assert (cb.status == Status.OK).all()
    np.testing.assert_allclose(cb.tension, st.tensions, rtol=0, atol=1e-6)
    w = generalized_forces(
        routed, HOLD, np.eye(3), 0.0, paid_out=st.unstretched_lengths, cable_model="catenary"
    )
    assert np.abs(w).max() < 1e-6 * routed.mass * 9.81
    # the wheels are those of the catenaries at the statics' tensions
    np.testing.assert_allclose(wh.exit_tension, st.exit_tensions, rtol=0, atol=1e-6)
    B = np.asarray(HOLD) + routed.anchors
    rc = solve_routed_catenary(
        B[None], routed.exit_points, routed.exit_pulley_axis, routed.exit_pulley_radius,
        [0.0, 0.0, 1.0], st.tensions[None], 0.064 * 9.81, routed.stiffness,
    )  # fmt: skip
    np.testing.assert_allclose(wh.tangent_points, rc.tangent_points[0], atol=1e-9)
    np.testing.assert_allclose(wh.wrap, rc.wrap[0], atol=1e-9)


def test_routed_stiffness_against_finite_differences(routed):
    # K = -dw/dq (7 x 7 in position, rotation vector and alpha) against central
    # differences of the generalised forces at fixed drums, off the equilibrium.
    p, R = np.array([0.9, 0.45, 2.4]), Rotation.from_rotvec([0.02, -0.03, 0.05]).as_matrix()
    rho = ck.cable_statics(routed, HOLD).unstretched_lengths
    K = stiffness_matrix(routed, p, R, 0.0, paid_out=rho, cable_model="catenary")

    def w(q):
        Rq = Rotation.from_rotvec(q[3:6]).as_matrix() @ R
        return generalized_forces(routed, p + q[:3], Rq, 0.0, paid_out=rho, cable_model="catenary")

    h = 1e-5
    fd = np.zeros((7, 6))
    for k in range(6):
        dq = np.zeros(6)
        dq[k] = h
        fd[:, k] = -(w(dq) - w(-dq)) / (2 * h)
    scale = np.abs(K).max()
    assert np.abs(K[:6, :6] - fd[:6]).max() < 1e-5 * scale
    # the translational block (a sum of the branches' dF/dB) nearly symmetric: the wrap's
    # weight borne by the wheel makes it not exactly so
    Kt = K[:3, :3]
    assert np.abs(Kt - Kt.T).max() < 1e-6 * scale


# ------------------------------------------------------------------ compiled right-hand side
def test_compiled_rhs_matches_numpy(routed):
    from cablekit.simulation.catenary_kernels import WARM_SIZE, rhs_catenary_state

    rng = np.random.default_rng(7)
    model = dynamics_model(routed, cable_model="catenary")
    rho0 = ck.cable_statics(routed, HOLD).unstretched_lengths
    for _ in range(8):
        R = Rotation.from_rotvec(rng.normal(0, 0.03, 3)).as_matrix()
        p = np.asarray(HOLD) + rng.normal(0, 0.01, 3)
        y = state_from_pose(
            model,
            p,
            R,
            0.0,
            velocity=rng.normal(0, 0.05, 3),
            angular_velocity=rng.normal(0, 0.05, 3),
        )
        rho = rho0 * (1 + rng.normal(0, 2e-4, 8))
        rate = rng.normal(0, 0.01, 8)
        drive = Drive(0.0, 1.0, np.stack([rho, rho + rate]), np.stack([rate, rate]))
        ref = rhs(model, 0.5, y, drive)
        dy, tau, slack, fail = rhs_catenary_state(model, y, rho + 0.5 * rate, rate)
        assert fail[0] == 0
        scale = np.abs(ref).max()
        assert np.abs(dy - ref).max() < 1e-9 * scale
        # again from that call's wheels and forces (the warm start)
        warm = np.zeros((8, WARM_SIZE))
        rhs_catenary_state(model, y, rho + 0.5 * rate, rate, warm)
        assert np.all(warm[:, 5] > 0)
        again, _, _, _ = rhs_catenary_state(model, y, rho + 0.5 * rate, rate, warm)
        assert np.abs(again - dy).max() < 1e-9 * scale


def test_degenerate_wrap_is_a_status_not_nan(routed):
    # The anchor on cable 1's swivel axis (straight above its exit): no wheel plane.
    from cablekit.simulation.catenary_kernels import rhs_catenary_state

    model = dynamics_model(routed, cable_model="catenary")
    rho = ck.cable_statics(routed, HOLD).unstretched_lengths
    p = routed.exit_points[0] + [0.0, 0.0, 0.5] - routed.anchors[0]
    y = state_from_pose(model, p)
    dy, tau, _, fail = rhs_catenary_state(model, y, rho, np.zeros(8))
    assert fail[0] == Status.DEGENERATE and fail[1] == 0
    assert np.isfinite(dy).all() and np.isfinite(tau).all()
    cb, _ = routed_catenary_branches(
        routed.exit_points, routed.exit_pulley_axis, routed.exit_pulley_radius,
        y[None, 0:3] + (routed.anchors - routed.center_of_mass),
        rho, np.full(8, 0.064 * 9.81), routed.stiffness, [0.0, 0.0, 1.0],
    )  # fmt: skip
    assert cb.status[0] == Status.DEGENERATE and np.isfinite(cb.force).all()


# ------------------------------------------------------------------ runs
def test_run_held_at_the_statics_stays(routed):
    # The drums at cable_statics' unstretched lengths (the catenary pre-tension): the run
    # starts on that pose and those tensions and stays there.
    res = simulate(routed, _hold(), cable_model="catenary")
    st = ck.cable_statics(routed, HOLD)
    assert res.status == "ok" and "on catenary cables" in res.message
    assert np.abs(res.position - HOLD).max() < 1e-8
    assert np.abs(res.tensions - st.tensions).max() < 1e-4
    assert not res.slack.any()


def test_vanishing_wheels_recover_the_catenary_simulation(routed):
    # Wheels of 1e-6 m: the catenary simulation without pulleys (the same exit points)
    # within 1e-6 m and 1e-2 N (the wrap moves the tangent point by up to 2 r).
    bare = simulate(routed.replace(exit_pulley_radius=np.zeros(8)), _move(), cable_model="catenary")
    tiny = simulate(
        routed.replace(exit_pulley_radius=np.full(8, 1e-6)), _move(), cable_model="catenary"
    )
    assert bare.status == tiny.status == "ok" and bare.dt == tiny.dt
    assert np.abs(bare.position - tiny.position).max() < 1e-6
    assert np.abs(bare.tensions - tiny.tensions).max() < 1e-2


def test_weightless_cables_recover_the_straight_pulley_simulation(routed):
    # Catenary cables of 1e-9 kg/m and of 0 kg/m over the pulleys follow the straight
    # spring routed over them (cablekit.simulation.dynamics) within 1e-9 m and 1e-5 N
    # (3e-8 of the tensions: the tolerances of the statics that set the drums and of the
    # tangent point's fixed point).
    straight = simulate(routed, _move(), cable_model="straight")
    assert straight.status == "ok"
    for density in (1e-9, 0.0):
        r = routed.replace(linear_density=np.full(8, density))
        cat = simulate(r, _move(), cable_model="catenary")
        assert cat.status == "ok" and cat.dt == straight.dt
        assert np.abs(cat.position - straight.position).max() < 1e-9
        assert np.abs(cat.tensions - straight.tensions).max() < 1e-5


@pytest.mark.slow
def test_compiled_run_matches_scipy_reference(routed):
    # The compiled RK4 against SciPy's DOP853 on the NumPy right-hand side, undamped; a
    # step of 1.25e-4 s (RK4's error, fourth order: 8e-9, 6e-10, 4e-11 m at 5e-4, 2.5e-4,
    # 1.25e-4 s, as without pulleys).
    r = routed.replace(damping=np.zeros(8))
    num = simulate(r, _move(), cable_model="catenary", duration=0.01, dt=1.25e-4)
    ref = simulate(r, _move(), cable_model="catenary", duration=0.01, engine="scipy", rtol=1e-8)
    assert num.status == ref.status == "ok"
    assert np.abs(num.position - ref.position).max() < 2e-10
    assert np.abs(num.tensions - ref.tensions).max() < 5e-5


def test_energy_at_fixed_drums(routed):
    # Undamped, drums still, released 5 mm off the equilibrium: kinetic + gravity + the
    # catenaries' potential (strain and weight of the free segments, the wraps' strain and
    # weight at the tangent points) stays constant within 5e-5 of the kinetic energy's
    # swing (1.5e-5 measured). The model is not exactly conservative: the frictionless
    # wheel bears the wrap's weight with one tension along the wrap, so the forces differ
    # from that potential's gradient by O(w r beta) per cable (1e-2 N of 1.3e3 N here).
    from cablekit.simulation.catenary_kernels import WARM_SIZE, integrate_catenary

    r = routed.replace(damping=np.zeros(8))
    model = dynamics_model(r, cable_model="catenary")
    rho = ck.cable_statics(r, HOLD).unstretched_lengths
    y0 = state_from_pose(model, np.asarray(HOLD) + [0.005, -0.003, 0.002])
    drive = Drive.constant(rho)
    code, t, y, *_ = integrate_catenary(
        model, y0, 0.0, 2e-4, 1000, 10, drive, 0.2, np.zeros((8, WARM_SIZE))
    )
    assert code == Status.OK
    rr = np.broadcast_to(rho, (len(t), 8))
    E = energy(model, y, rr)
    kinetic = E - energy(model, np.where(np.arange(15) >= 7, 0.0, y), rr)
    assert kinetic.max() > 1e-2  # it moves
    assert np.ptp(E) < 5e-5 * kinetic.max()
