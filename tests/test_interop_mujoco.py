"""The exported models checked in MuJoCo: static equilibrium under cablekit's tensions, and
driven trajectories against cablekit's elastic simulation (same stiffness, same damping).

MuJoCo integrates the bodies (free joint, pulley hinge, gravity, gyroscopic terms) and the
tendons' geometry on its own; agreement to round-off says that cablekit's hand-derived
dynamics (docs/simulation.md) are MuJoCo's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
from cablekit.interop.mujoco_sim import compare_simulation, load_model, static_check
from cablekit.trajectory import QuinticSegment, Trajectory, reference_trajectory

pytest.importorskip("mujoco", reason="the mujoco package (the [mujoco] extra)")

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"

STATIC_TOLERANCE = 1e-8
"""m/s^2 and rad/s^2: tensions are solved to ~1e-12 relative; 8 kg, 20 N cables, lever
arms of 0.2 m and a pulley of 2e-4 kg m^2 put round-off far below this bound."""


@pytest.mark.parametrize(
    "position, alpha, gamma",
    [([0.0, 0.0, 1.2], 0.0, 0.0), ([0.3, 0.2, 1.5], 0.7, 0.5), ([-0.4, 0.4, 1.4], 4.0, -0.5)],
)
def test_cdsmg_static_equilibrium_under_cablekits_tensions(cdsmg_b, position, alpha, gamma):
    c = static_check(cdsmg_b, position, alpha=alpha, gamma=gamma, tolerance=STATIC_TOLERANCE)
    assert c.feasible and c.ok, c.message


def test_static_check_fails_for_wrong_tensions(cdsmg_b):
    # The check can fail: 1 % more tension in one cable accelerates the platform.
    import mujoco

    model, data = load_model(cdsmg_b)
    c = static_check(cdsmg_b, [0.3, 0.2, 1.5])
    tau = c.tensions.copy()
    tau[3] *= 1.01
    from cablekit.interop.mujoco_sim import _set_pose, tendon_jacobian

    _set_pose(cdsmg_b, model, data, "physical", [0.3, 0.2, 1.5], np.eye(3), 0.0)
    data.qfrc_applied[:] = -(tendon_jacobian(model, data).T @ tau)
    dof = model.jnt_dofadr[model.joint("pulley").id]
    data.qfrc_applied[dof] += -float(cdsmg_b.loop_sign * cdsmg_b.pulley_radius @ tau)
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION
    mujoco.mj_forward(model, data)
    assert np.abs(data.qacc[:3]).max() > 1e-3


@pytest.mark.parametrize(
    "name, position, rpy, joints",
    [
        ("spatial-8.yaml", [0.2, -0.1, 1.4], [0.05, -0.1, 0.2], "physical"),
        ("spatial-16.yaml", None, [0.0, 0.0, 0.1], "physical"),
        ("planar-xz-point-3.yaml", [0.1, 0.0, 0.2], None, "physical"),
        ("planar-body-4.yaml", [0.1, -0.2, 0.0], None, "physical"),
        ("planar-point-3.yaml", [0.2, 0.1, 0.0], None, "physical"),
    ],
)
def test_examples_static_equilibrium(name, position, rpy, joints):
    r = ck.load_robot(EXAMPLES / name)
    pos = r.home_position if position is None else position
    rot = None if rpy is None else ck.rotation_from_rpy(rpy)
    c = static_check(r, pos, rotation=rot, joints=joints, tolerance=STATIC_TOLERANCE)
    assert c.feasible and c.ok, c.message


def test_translational_static_model_on_slides(cdsmg_a):
    # cdsmg-a's statics balance forces only (the mechanism holds the orientation): on the
    # joints of its motion (three slides) MuJoCo finds it static.
    c = static_check(cdsmg_a, [0.2, 0.1, 1.3], joints="motion", tolerance=STATIC_TOLERANCE)
    assert c.ok, c.message


def test_short_reference_run_agrees(cdsmg_b):
    cmp = compare_simulation(cdsmg_b, reference_trajectory(), duration=0.5)
    assert cmp.ok
    assert cmp.max_position_error < 1e-9  # m
    assert cmp.max_tilt_error < 1e-9  # rad
    assert cmp.max_tension_error < 1e-4  # N
    d = cmp.to_dict()
    assert d["max_position_error_m"] == cmp.max_position_error


@pytest.mark.slow
def test_pulley_turn_of_the_reference_trajectory_agrees(cdsmg_b):
    # Segment 6: the pulley turns a full revolution at P1 while the platform holds still.
    seg = reference_trajectory().segments[5]
    cmp = compare_simulation(cdsmg_b, Trajectory([seg]), duration=10.0)
    assert np.ptp(cmp.alpha) > 6.0
    assert cmp.max_alpha_error < 1e-8  # rad
    assert cmp.max_position_error < 1e-8  # m
    assert cmp.max_tilt_error < 1e-8  # rad


def spatial_tour(robot) -> Trajectory:
    """A rest-to-rest tour of the spatial example that turns the platform (4 s per leg):
    home -> (+0.5, +0.3, 0) m turned (roll 0.1, pitch -0.05, yaw 0.3) rad -> (-0.4, +0.3,
    -0.3) m turned (-0.1, 0.08, -0.2) rad -> home."""
    h = np.asarray(robot.home_position)
    pts = [h, h + [0.5, 0.3, 0.0], h + [-0.4, 0.3, -0.3], h]
    rots = [np.eye(3), ck.rotation_from_rpy([0.1, -0.05, 0.3]),
            ck.rotation_from_rpy([-0.1, 0.08, -0.2]), np.eye(3)]  # fmt: skip
    return Trajectory(
        [
            QuinticSegment.rest_to_rest(
                4.0 * k,
                4.0 * (k + 1),
                pts[k],
                pts[k + 1],
                start_rotation=rots[k],
                end_rotation=rots[k + 1],
            )  # fmt: skip
            for k in range(3)
        ]
    )


def damped_spatial_8():
    from cablekit.model.io import load_spec
    from cablekit.model.robot import Robot

    spec, _ = load_spec(EXAMPLES / "spatial-8.yaml")
    spec = spec.model_copy(
        update={"cable_defaults": spec.cable_defaults.model_copy(update={"damping": 40.0})}
    )
    return Robot.from_spec(spec)


@pytest.mark.slow
def test_spatial_tour_agrees():
    r = damped_spatial_8()
    cmp = compare_simulation(r, spatial_tour(r), duration=12.0)
    assert cmp.max_position_error < 1e-8  # m
    assert cmp.max_rpy_error < 1e-8  # rad
    # The tour moves and turns the platform: the agreement is not on a still platform.
    assert np.ptp(cmp.position[:, 0]) > 0.8 and np.ptp(cmp.rpy[:, 2]) > 0.4
