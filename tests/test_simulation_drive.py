"""The drums' drive at its first and last samples, and the order of the integration error.

A pre-tensioned drive (the drums pay out ``l / (1 + tau / EA)``) starts with a non-zero
rate: the planned tensions change with the acceleration, and the jerk of a trajectory that
starts at rest is not 0 (0.074 m/s on ipanema-8's straight cables, 0.50 m/s on its
catenaries, for the 0.25-s move below). The drive is the interpolant of its samples on
``[t0, t_end]``, the samples' own rates included, and holds still only outside. Were it held
still at ``t0`` itself, the first RK4 stage would see the wrong cable speed and the damping
force an error of O(1) for one stage: an error proportional to the step in the whole run.

Reference values: the samples themselves (the interpolant's definition), SciPy's DOP853 on
the NumPy right-hand side at a tight tolerance (an independent integrator), and the order
of the classical RK4 (the error of steps h and h/2 in the ratio 2^4 = 16).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
from cablekit.simulation import Drive, drive_from_trajectory, simulate
from cablekit.simulation.kernels import _drive_at
from cablekit.trajectory import Trajectory

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"


@pytest.fixture(scope="module")
def ipanema():
    # 8 cables of 0.064 kg/m, EA = 1e6 N; damped, so that the drums' rate acts.
    return ck.load_robot(EXAMPLES / "ipanema-8.yaml").replace(damping=np.full(8, 200.0))


def _move():
    return Trajectory.from_waypoints([0.0, 0.25], [[0.9, 0.4, 2.45, 0.0], [1.0, 0.5, 2.5, 0.0]])


def _kernel(drive, t):
    m = drive.rho.shape[1]
    rho, rate = np.empty(m), np.empty(m)
    _drive_at(t, drive.t0, drive.dt, drive.rho, drive.rho_rate, rho, rate)
    return rho, rate


def test_drive_is_its_samples_at_both_ends_and_holds_outside(rng):
    rho = rng.normal(size=(5, 3))
    rate = rng.normal(size=(5, 3))
    drive = Drive(0.5, 0.1, rho, rate)
    end = drive.end_time
    for evaluate in (drive.evaluate, lambda t: _kernel(drive, t)):
        r, d = evaluate(0.5)
        np.testing.assert_array_equal(r, rho[0])
        np.testing.assert_allclose(d, rate[0], rtol=1e-14)
        r, d = evaluate(end)
        np.testing.assert_allclose(r, rho[-1], rtol=1e-14)
        np.testing.assert_allclose(d, rate[-1], rtol=1e-14)
        for t, k in ((0.5 - 1e-9, 0), (0.2, 0), (end + 1e-9, -1), (end + 1.0, -1)):
            r, d = evaluate(t)
            np.testing.assert_array_equal(r, rho[k])
            np.testing.assert_array_equal(d, 0.0)
        # just inside: continuous with the samples' rates
        _, d = evaluate(0.5 + 1e-12)
        np.testing.assert_allclose(d, rate[0], atol=1e-8)
        _, d = evaluate(end - 1e-12)
        np.testing.assert_allclose(d, rate[-1], atol=1e-8)


@pytest.mark.parametrize("cable_model", ["straight", "catenary"])
def test_pre_tensioned_run_converges_at_the_fourth_order(ipanema, cable_model):
    drive, _, _ = drive_from_trajectory(
        ipanema, _move(), rate=1000.0, pretension=True, cable_model=cable_model
    )
    assert np.abs(drive.rho_rate[0]).max() > 0.05  # the case in point: not 0 at t0
    ends = []
    for h in (1e-3, 5e-4, 2.5e-4):
        res = simulate(ipanema, _move(), cable_model=cable_model, duration=0.01, dt=h)
        assert res.status == "ok" and res.t[-1] == pytest.approx(0.01)
        ends.append(res.position[-1])
    d1 = np.abs(ends[0] - ends[1]).max()
    d2 = np.abs(ends[1] - ends[2]).max()
    # RK4: d1 / d2 = 16 (17 to 19 here); a first-order term left by the drive gives 2
    # (the rate held at 0 at t0: 2.0, with d1 = 5e-8 m straight and 3e-7 m on catenaries).
    assert d1 / d2 > 8.0, (d1, d2)
    assert d1 < 1e-9
    if cable_model == "straight":
        # Against an independent integrator on the NumPy right-hand side (the catenary's
        # takes 15 s at this tolerance; tests/test_simulation_catenary.py compares the two).
        ref = simulate(
            ipanema, _move(), cable_model="straight", duration=0.01, engine="scipy", rtol=1e-10
        )
        assert ref.status == "ok"
        assert np.abs(ends[2] - ref.position[-1]).max() < 1e-11
