"""Calibration through the elastic static equilibrium: the IMU (and positions) predicted from
the motor angles.

Reference values: central differences of the generalised force and of the equilibrium pose
(the analytic derivatives by the implicit-function theorem), the twin's injected errors
(2 mm exits, 1 mm anchors, 0.2 % drum radii, 3 mm initial lengths; IMU 0.05 deg, encoders
1e-4 rad), and the dynamic simulation of the reference trajectory in docs/simulation.md
(cdsmg-b, seed 0: the IMU's largest roll, pitch, yaw 1.028, 1.008, 0.621 deg, tilt 1.440 deg),
which the twin's static equilibria must reproduce.
"""

from __future__ import annotations

import numpy as np
import pytest

import cablekit as ck
from cablekit.calibration import (
    RobotLog,
    identify,
    tilt_prediction,
    twin_log,
    twin_reference_log,
    twin_states,
    write_calibrated_robot,
)
from cablekit.calibration.elastic import build_elastic_model, wrench_partials
from cablekit.calibration.parameters import default_scales
from cablekit.errors import CablekitError, InputError
from cablekit.kinematics import inverse_kinematics
from cablekit.simulation.stiffness import generalized_forces
from cablekit.spatial import rotation_from_vector, rpy_from_rotation, vector_from_rotation


@pytest.fixture(scope="module")
def cdsmg():
    return ck.load_robot("cdsmg-b")


@pytest.fixture(scope="module")
def cdsmg_pulleys():
    from cablekit.model import builtin_text
    from cablekit.model.compile import compile_spec
    from cablekit.model.io import parse_spec, yaml_load

    data = yaml_load(builtin_text("cdsmg-b"))
    # Every exit at the top of the frame, its cable coming down from above into the wheel.
    data["cable_defaults"]["exit_pulley"] = {"radius": 0.03, "axis": [0.0, 0.0, -1.0]}
    return compile_spec(parse_spec(data))


def _poses(n, seed=1, half=0.3):
    rng = np.random.default_rng(seed)
    P = np.column_stack(
        [rng.uniform(-half, half, n), rng.uniform(-half, half, n), rng.uniform(1.05, 1.45, n)]
    )
    return P, rng.uniform(-3, 3, n)


def _imu_only(log):
    return RobotLog(
        t=log.t, motor_angles=log.motor_angles, imu_rotation=log.imu_rotation, source="imu"
    )


@pytest.fixture(scope="module")
def imu_fit(cdsmg):
    P, al = _poses(40)
    log, truth = twin_log(cdsmg, P, alpha=al, seed=3)
    imu = _imu_only(log)
    return imu, truth, identify(cdsmg, imu)


# ---------------------------------------------------------------- derivatives


@pytest.mark.parametrize(
    ("which", "seed"), [("cdsmg", 0), ("cdsmg", 1), ("cdsmg", 2), ("cdsmg_pulleys", 0)]
)
def test_wrench_partials_match_central_differences(request, which, seed):
    cdsmg = request.getfixturevalue(which)
    rng = np.random.default_rng(seed)
    n = 5
    P = np.column_stack([rng.uniform(-0.4, 0.4, (n, 2)), rng.uniform(1.0, 1.5, n)])
    a = rng.uniform(-2, 2, n)
    R = rotation_from_vector(rng.normal(size=(n, 3)) * 0.03)
    # Paid out 0.3 mm short (taut) with branch 4 paid out long (slack) in the first pose.
    rho = inverse_kinematics(cdsmg, P, alpha=a).cable_lengths - 3e-4
    rho[0, 4] += 0.01
    d_exit, d_anchor, d_rho = wrench_partials(cdsmg, P, R, a, paid_out=rho)
    scale = np.abs(generalized_forces(cdsmg, P, R, a, paid_out=rho)).max()
    h = 1e-7

    def w(robot=cdsmg, rho=rho):
        return generalized_forces(robot, P, R, a, paid_out=rho)

    for i in range(cdsmg.n_cables):
        for c in range(3):
            for attr, D in (("exit_points", d_exit), ("anchors", d_anchor)):
                X = getattr(cdsmg, attr)
                up, dn = X.copy(), X.copy()
                up[i, c] += h
                dn[i, c] -= h
                fd = (w(cdsmg.replace(**{attr: up})) - w(cdsmg.replace(**{attr: dn}))) / (2 * h)
                np.testing.assert_allclose(D[:, :, i, c], fd, rtol=0, atol=1e-6 * scale / 1e-3)
        up, dn = rho.copy(), rho.copy()
        up[:, i] += h
        dn[:, i] -= h
        fd = (w(rho=up) - w(rho=dn)) / (2 * h)
        np.testing.assert_allclose(d_rho[:, :, i], fd, rtol=0, atol=1e-6 * scale / 1e-3)
    assert np.all(d_rho[0, :, 4] == 0) and np.all(d_exit[0, :, 4] == 0)  # slack: no force


def _steps(robot):
    return 1e-4 * default_scales(robot)


@pytest.mark.parametrize(
    ("which", "channels"),
    [("cdsmg", "imu"), ("cdsmg", "imu+position"), ("cdsmg", "position"), ("cdsmg_pulleys", "imu")],
)
def test_elastic_jacobian_matches_finite_differences(request, which, channels):
    cdsmg = request.getfixturevalue(which)
    P, al = _poses(6, seed=4)
    log, truth = twin_log(cdsmg, P, alpha=al, seed=5)
    if channels == "imu":
        log = _imu_only(log)
    elif channels == "position":
        log = RobotLog(t=log.t, motor_angles=log.motor_angles, position=log.position)
    model = build_elastic_model(cdsmg, log)
    # At the nominal robot and at a corrected one (half the injected errors).
    for x in (np.zeros(model.n_params), 0.5 * truth):
        y, J = model.branch_rows(x, jacobian=True)
        assert np.all(model.converged(x))
        h = _steps(cdsmg)
        fd = np.empty_like(J)
        for k in range(model.n_params):
            up, dn = x.copy(), x.copy()
            up[k] += h[k]
            dn[k] -= h[k]
            fd[..., k] = (model.rows(up) - model.rows(dn)) / (2 * h[k])
        # Columns in units of each parameter's typical error: rad or m per typical error.
        err = np.abs((fd - J) * default_scales(cdsmg)).max()
        assert err < 1e-6 * np.abs(J * default_scales(cdsmg)).max()


def test_equilibrium_pose_derivative_by_implicit_function(cdsmg):
    """dq/dx = K^-1 dw/dx against re-solved equilibria of perturbed robots."""
    P, al = _poses(4, seed=6)
    log, _ = twin_log(cdsmg, P, alpha=al, seed=7)
    model = build_elastic_model(cdsmg, _imu_only(log))
    x0 = np.zeros(model.n_params)
    dq, dq_rho = model.pose_derivatives(x0)
    h = _steps(cdsmg)
    names = model.names
    for name in ("exit[3].y", "anchor[0].z", "drum_radius[1]", "initial_length[5]"):
        k = names.index(name)
        sols = []
        for s in (1.0, -1.0):
            x = x0.copy()
            x[k] = s * h[k]
            p, R, a, *_ = model.equilibria(x)
            sols.append((p.copy(), R.copy(), a.copy()))
        (p1, R1, a1), (p0, R0, a0) = sols
        dp = (p1 - p0) / (2 * h[k])
        dth = vector_from_rotation(R1 @ np.swapaxes(R0, -1, -2)) / (2 * h[k])
        da = (a1 - a0) / (2 * h[k])
        scale = np.abs(dq[..., k]).max()
        np.testing.assert_allclose(dq[:, 0:3, k], dp, rtol=0, atol=1e-5 * scale)
        np.testing.assert_allclose(dq[:, 3:6, k], dth, rtol=0, atol=1e-5 * scale)
        np.testing.assert_allclose(dq[:, 6, k], da, rtol=0, atol=1e-5 * scale)
    # d q / d rho is the offset column: initial_length[i] enters rho_i with unit weight.
    i = names.index("initial_length[0]")
    np.testing.assert_allclose(dq_rho, dq[..., i : i + cdsmg.n_cables], rtol=1e-12, atol=0)


def test_batched_equilibria_are_the_simulations(cdsmg):
    """The model's batched Newton solve against the damped search of static_equilibrium."""
    from cablekit.simulation.equilibrium import static_equilibrium

    P, al = _poses(6, seed=8)
    log, truth = twin_log(cdsmg, P, alpha=al, seed=9)
    model = build_elastic_model(cdsmg, _imu_only(log))
    for x in (np.zeros(model.n_params), truth):  # a cold start, then a warm one
        p, R, a, K, ok, actual, rho = model.equilibria(x)
        assert ok.all()
        for k in range(len(P)):
            eq = static_equilibrium(actual, rho[k], initial_position=P[k], tolerance=1e-11)
            np.testing.assert_allclose(p[k], eq.position, rtol=0, atol=1e-9)
            np.testing.assert_allclose(R[k], eq.rotation, rtol=0, atol=1e-9)
            assert a[k] == pytest.approx(eq.alpha, abs=1e-8)
    # At the injected errors, from the noiseless motor angles, the model reproduces the twin.
    st = twin_states(cdsmg, P, alpha=al, seed=9)
    clean = RobotLog(t=log.t, motor_angles=st.motor_angles, imu_rotation=st.imu_rotation)
    p, R, *_ = build_elastic_model(cdsmg, clean).equilibria(st.truth)
    np.testing.assert_allclose(p, st.position, rtol=0, atol=1e-9)
    np.testing.assert_allclose(R, st.rotation, rtol=0, atol=1e-9)


# ---------------------------------------------------------------- the twin


def test_twin_states_are_the_twin_logs(cdsmg):
    P, al = _poses(5)
    log, truth = twin_log(cdsmg, P, alpha=al, seed=2)
    st = twin_states(cdsmg, P, alpha=al, seed=2)
    np.testing.assert_array_equal(st.truth, truth)
    # The log is the state plus the sensor noise (encoders 1e-4 rad, positions 0.1 mm).
    assert np.abs(log.motor_angles - st.motor_angles).max() < 6e-4
    assert np.abs(log.position - st.position).max() < 6e-4


def test_twin_reference_tilt_is_the_simulations(cdsmg):
    """Static equilibria along the reference trajectory against the dynamic simulation
    (docs/simulation.md, seed 0: roll, pitch, yaw up to 1.028, 1.008, 0.621 deg, tilt 1.440)."""
    log, st = twin_reference_log(cdsmg, seed=0, samples=141)
    assert log.position is None and log.n_samples == 141
    rpy = np.rad2deg(np.abs(rpy_from_rotation(st.rotation))).max(axis=0)
    np.testing.assert_allclose(rpy, [1.028, 1.008, 0.621], atol=2e-3)
    assert st.tilt_deg.max() == pytest.approx(1.440, abs=2e-3)


# ---------------------------------------------------------------- identification


def test_tilt_only_identified_within_3_sigma(cdsmg, imu_fit):
    log, truth, res = imu_fit
    assert res.ok and res.model == "elastic" and res.quantity == "orientation"
    # From the IMU alone the data determine combinations of parameters rather than single
    # ones: the eigenvectors of the covariance (in units of the typical errors) with sigma
    # below one half. Along each, the estimate is within 3 sigma of the injected error.
    s = default_scales(cdsmg)[res.free]
    lam, V = np.linalg.eigh(res.covariance / np.outer(s, s))
    keep = lam < 0.25
    assert keep.sum() >= 5
    err = (res.estimate - truth)[res.free] / s
    z = np.abs(V[:, keep].T @ err) / np.sqrt(lam[keep])
    assert z.max() < 3.0
    # The weighted residual has unit variance; the held-out orientation mismatch falls from
    # the tilt the errors cause to the IMU's noise (0.05 deg per axis).
    assert 0.6 < res.reduced_chi2 < 1.5
    assert np.degrees(res.heldout_rms_before) > 0.2
    assert np.degrees(res.heldout_rms_after) < 0.07


def test_tilt_only_with_exit_pulleys_identified_within_3_sigma(cdsmg_pulleys):
    """The routed cables' elastic equilibrium: the same criterion as without pulleys."""
    P, al = _poses(40)
    log, truth = twin_log(cdsmg_pulleys, P, alpha=al, seed=3)
    imu = _imu_only(log)
    res = identify(cdsmg_pulleys, imu)
    assert res.ok and res.model == "elastic"
    s = default_scales(cdsmg_pulleys)[res.free]
    lam, V = np.linalg.eigh(res.covariance / np.outer(s, s))
    keep = lam < 0.25
    assert keep.sum() >= 5
    err = (res.estimate - truth)[res.free] / s
    z = np.abs(V[:, keep].T @ err) / np.sqrt(lam[keep])
    assert z.max() < 3.0
    assert 0.6 < res.reduced_chi2 < 1.5
    assert np.degrees(res.heldout_rms_before) > 0.2
    assert np.degrees(res.heldout_rms_after) < 0.07


def test_tilt_only_names_what_it_cannot_see(cdsmg, imu_fit):
    _, _, res = imu_fit
    assert res.unobservable
    assert "not observable from imu alone" in res.message
    assert "adding positions (x, y, z) would make" in res.message
    assert any(u["hint"] == "add positions (x, y, z)" for u in res.unobservable)
    d = res.to_dict()
    assert d["model"] == "elastic" and all("hint" in u for u in d["unobservable"])


def test_unobservable_subset_from_the_imu(cdsmg):
    """Exit 3's y offset barely turns the platform over these 16 poses (homing absorbs it at
    the home pose): from the IMU alone it is not observable, and positions make it so."""
    P, al = _poses(16)
    log, _ = twin_log(cdsmg, P, alpha=al, seed=3)
    res = identify(cdsmg, _imu_only(log), params=["exit[2].y"], holdout=0)
    assert res.ok and len(res.unobservable) == 1
    u = res.unobservable[0]
    assert list(u["combination"]) == ["exit[2].y"] and u["hint"] == "add positions (x, y, z)"
    assert "not observable from imu alone" in res.message and "led by exit[2].y" in res.message
    # With the positions it is observable.
    again = identify(cdsmg, log, params=["exit[2].y"], model="elastic", holdout=0)
    assert again.ok and not again.unobservable


def test_positions_and_imu_through_the_equilibrium(cdsmg):
    P, al = _poses(30)
    log, truth = twin_log(cdsmg, P, alpha=al, seed=3)
    res = identify(cdsmg, log, model="elastic")
    assert res.ok and res.row_names == ("imu.x", "imu.y", "imu.z", "x", "y", "z")
    ident = res.free & (res.sigma < 0.5 * default_scales(cdsmg))
    z = np.abs(res.estimate - truth)[ident] / res.sigma[ident]
    assert ident.sum() >= 10 and z.max() < 3.0
    # the positions' mismatch after calibration is at their noise (0.1 mm)
    assert np.sqrt(np.mean(res.rows_after[:, 3:] ** 2)) < 2e-4


@pytest.mark.slow
def test_tilt_along_the_reference_trajectory(cdsmg):
    """Issue target: calibrated from the IMU alone (its mounting known), the tilt predicted
    along the reference trajectory is within 0.1 deg of the simulated one where the
    nominal model is off by more than 1 deg (seed 1)."""
    P, al = _poses(40, half=0.4)
    log, _ = twin_log(cdsmg, P, alpha=al, seed=1, imu_mount_sigma=0.0)
    res = identify(cdsmg, _imu_only(log), params="exit anchor drum_radius initial_length")
    ref, st = twin_reference_log(cdsmg, seed=1, imu_mount_sigma=0.0, samples=71)
    tilt = tilt_prediction(cdsmg, res, ref)
    assert tilt["converged"]
    np.testing.assert_allclose(tilt["measured"], st.tilt_deg, atol=1e-9)
    assert tilt["max_error_nominal"] > 1.0
    assert tilt["max_error_calibrated"] < 0.1


# ---------------------------------------------------------------- bad input


def test_elastic_bad_input(cdsmg, tmp_path):
    P, al = _poses(10)
    log, _ = twin_log(cdsmg, P, alpha=al, seed=3)
    motors = RobotLog(t=log.t, motor_angles=log.motor_angles, source="m.csv")
    with pytest.raises(InputError, match=r"m.csv: the elastic identification needs the IMU"):
        identify(cdsmg, motors)
    with pytest.raises(InputError, match=r"needs measured platform positions \(channels x, y, z\)"):
        identify(cdsmg, _imu_only(log), model="rigid")
    with pytest.raises(InputError, match="model: expected auto, rigid or elastic, got 'tilt'"):
        identify(cdsmg, log, model="tilt")
    # A fit stopped early: a status and the residual, no calibrated robot file.
    res = identify(cdsmg, _imu_only(log), max_evaluations=1)
    assert res.status == "not-converged" and "no calibrated robot" in res.message
    assert "RMS orientation mismatch" in res.message
    with pytest.raises(CablekitError, match="calibration failed"):
        write_calibrated_robot(cdsmg, res, tmp_path / "cal.yaml")
    assert not (tmp_path / "cal.yaml").exists()


def test_cli_calibrate_from_the_imu_alone(cdsmg, tmp_path, capsys):
    import json

    from cablekit.calibration import write_log
    from cablekit.cli import main

    P, al = _poses(15)
    log, _ = twin_log(cdsmg, P, alpha=al, seed=3)
    path = write_log(_imu_only(log), cdsmg, tmp_path / "log.csv")
    out, rep = tmp_path / "cal.yaml", tmp_path / "rep"
    argv = ["calibrate", "cdsmg-b", str(path), "--out", str(out), "--report", str(rep)]
    assert main([*argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["ok"] and d["model"] == "elastic" and d["quantity"] == "orientation"
    assert d["tilt"]["max_error_calibrated"] < d["tilt"]["max_error_nominal"]
    assert "deg" in (rep / "report.md").read_text()
    assert ck.load_robot(out).n_cables == cdsmg.n_cables
    assert main([*argv[:3], "--out", str(tmp_path / "x.yaml"), "--model", "rigid"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "needs measured platform positions" in err


def test_plan_for_the_imu_alone(cdsmg):
    from cablekit.calibration import plan_poses
    from cablekit.calibration.plan import _candidates, _information_rows

    plan = plan_poses(cdsmg, 6, step=0.3, channels="imu")
    assert plan.ok and plan.channels == "imu" and plan.to_dict()["channels"] == "imu"
    assert plan.logdet > plan.random_logdet
    # Three IMU rows per pose; the rows at the nominal pose are the elastic model's.
    P = _candidates(cdsmg, 0.3)[:2]
    J = _information_rows(cdsmg, P, ck.calibration.Noise(), "imu")
    assert J.shape == (2, 3, len(ck.calibration.parameter_names(cdsmg)))
    with pytest.raises(InputError, match="channels: expected position\\+imu or imu, got 'x'"):
        plan_poses(cdsmg, 3, channels="x")


def test_cli_plan_for_the_imu_alone(tmp_path, capsys):
    import json

    from cablekit.cli import main

    out = tmp_path / "plan.csv"
    argv = ["calibrate", "plan", "cdsmg-b", "--poses", "4", "--step", "0.3", "--out", str(out)]
    assert main([*argv, "--channels", "imu", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["ok"] and d["channels"] == "imu" and len(d["poses"]) == 4 and out.is_file()
    assert main([*argv[:-1], str(tmp_path / "x.csv"), "--channels", "tilt"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "channels: expected position+imu or imu" in err


def test_no_equilibrium_at_the_estimate_is_a_status(cdsmg, monkeypatch, tmp_path):
    from cablekit.calibration.elastic import ElasticModel

    P, al = _poses(10)
    log, _ = twin_log(cdsmg, P, alpha=al, seed=3)
    real = ElasticModel.converged

    def first_fails(self, x):
        ok = real(self, x).copy()
        if np.any(x != 0):  # at the estimate, not at the nominal robot
            ok[0] = False
        return ok

    monkeypatch.setattr(ElasticModel, "converged", first_fails)
    res = identify(cdsmg, _imu_only(log))
    assert res.status == "not-converged" and not res.ok
    assert "no elastic equilibrium at the estimate for sample(s) 0" in res.message
    assert "no calibrated robot" in res.message
    with pytest.raises(CablekitError, match="calibration failed"):
        write_calibrated_robot(cdsmg, res, tmp_path / "cal.yaml")
