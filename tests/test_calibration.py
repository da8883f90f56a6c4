"""Calibration from logs: log files, the rigid model's Jacobian, identification on the twin.

Reference values: the twin (:mod:`cablekit.calibration.twin`) injects known set-up errors
(2 mm exits, 1 mm anchors, 0.2 % drum radii, 3 mm initial lengths, 0.5 deg IMU mounting)
and sensor noise (encoders 1e-4 rad, positions 0.1 mm, IMU 0.05 deg, tensions 0.1 N); the
identified parameters must fall within 3 sigma of the injected errors wherever the data
determine them (sigma below half the typical error).
"""

from __future__ import annotations

import numpy as np
import pytest

import cablekit as ck
from cablekit.calibration import (
    CalibrationResult,
    Noise,
    calibrated_robot_yaml,
    identify,
    parameter_names,
    read_log,
    select,
    twin_log,
    write_log,
)
from cablekit.calibration.model import build_model
from cablekit.calibration.parameters import default_scales
from cablekit.errors import CablekitError, InputError

SPATIAL = "examples/robots/spatial-8.yaml"
PULLEYS = "examples/robots/large-8-pulleys.yaml"


@pytest.fixture(scope="module")
def spatial(request):
    root = request.config.rootpath
    return ck.load_robot(root / SPATIAL)


@pytest.fixture(scope="module")
def cdsmg():
    return ck.load_robot("cdsmg-b")


@pytest.fixture(scope="module")
def pulleys(request):
    return ck.load_robot(request.config.rootpath / PULLEYS)


def _pulleys_log(robot, n=60, seed=4):
    # Poses over most of the 15 m x 10 m frame, the platform turned by up to 0.2 rad.
    rng = np.random.default_rng(1)
    P = np.column_stack(
        [rng.uniform(-5, 5, n), rng.uniform(-3.5, 3.5, n), rng.uniform(1.0, 4.0, n)]
    )
    return twin_log(robot, P, rpy=rng.uniform(-0.2, 0.2, (n, 3)), seed=seed)


def _spatial_log(robot, n=60, seed=3):
    rng = np.random.default_rng(1)
    P = np.column_stack(
        [rng.uniform(-1, 1, n), rng.uniform(-0.7, 0.7, n), rng.uniform(0.8, 2.2, n)]
    )
    return twin_log(robot, P, rpy=rng.uniform(-0.2, 0.2, (n, 3)), seed=seed)


def _cdsmg_log(robot, n=40, seed=3):
    rng = np.random.default_rng(1)
    P = np.column_stack(
        [rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 0.3, n), rng.uniform(1.05, 1.5, n)]
    )
    return twin_log(robot, P, alpha=rng.uniform(-3, 3, n), seed=seed)


@pytest.fixture(scope="module")
def spatial_fit(spatial):
    log, truth = _spatial_log(spatial)
    return log, truth, identify(spatial, log)


@pytest.fixture(scope="module")
def cdsmg_fit(cdsmg):
    log, truth = _cdsmg_log(cdsmg)
    return log, truth, identify(cdsmg, log)


# ---------------------------------------------------------------- logs


@pytest.mark.parametrize("orientation", ["rpy", "quaternion"])
def test_log_round_trip(spatial, tmp_path, orientation):
    log, _ = _spatial_log(spatial, n=6)
    path = write_log(log, spatial, tmp_path / "log.csv", orientation=orientation)
    again = read_log(path, spatial)
    np.testing.assert_allclose(again.t, log.t)
    np.testing.assert_allclose(again.motor_angles, log.motor_angles, rtol=0, atol=1e-15)
    np.testing.assert_allclose(again.position, log.position, rtol=0, atol=1e-15)
    np.testing.assert_allclose(again.imu_rotation, log.imu_rotation, rtol=0, atol=1e-12)
    assert again.tensions is None and again.channels == ("imu", "position")


def test_log_with_tensions_round_trip(cdsmg, tmp_path):
    log, _ = _cdsmg_log(cdsmg, n=4)
    again = read_log(write_log(log, cdsmg, tmp_path / "log.csv"), cdsmg)
    np.testing.assert_allclose(again.tensions, log.tensions, rtol=0, atol=1e-12)


def test_mat_log_equals_csv(cdsmg, tmp_path):
    from scipy.io import savemat

    log, _ = _cdsmg_log(cdsmg, n=4)
    csv = read_log(write_log(log, cdsmg, tmp_path / "log.csv"), cdsmg)
    savemat(
        tmp_path / "log.mat",
        {
            "log": {
                "t": log.t,
                "motor_angles": log.motor_angles,
                "rpy": ck.spatial.rpy_from_rotation(log.imu_rotation),
                "position": log.position,
                "tensions": log.tensions,
            }
        },
    )
    mat = read_log(tmp_path / "log.mat", cdsmg)
    for f in ("t", "motor_angles", "position", "tensions", "imu_rotation"):
        np.testing.assert_allclose(getattr(mat, f), getattr(csv, f), rtol=0, atol=1e-12)


def test_mat_log_of_another_robot(cdsmg, tmp_path):
    from scipy.io import savemat

    savemat(tmp_path / "log.mat", {"log": {"t": np.arange(3.0), "motor_angles": np.zeros((3, 8))}})
    with pytest.raises(InputError, match=r"'motor_angles'.*\(T, 4\), got \(3, 8\).*another robot"):
        read_log(tmp_path / "log.mat", cdsmg)


def _csv(path, header, rows):
    path.write_text(",".join(header) + "\n" + "\n".join(",".join(map(str, r)) for r in rows))
    return path


def test_log_errors(cdsmg, spatial, tmp_path):
    motors = [f"motor_{n}" for n in cdsmg.motor_names]
    good = [[k * 0.1, 0, 0, 0, 0] for k in range(5)]
    with pytest.raises(InputError, match="missing column 'motor_D'"):
        read_log(_csv(tmp_path / "a.csv", ["t", *motors[:3]], [r[:4] for r in good]), cdsmg)
    other = [f"motor_{n}" for n in spatial.motor_names]
    with pytest.raises(InputError, match=r"8 motor_\* channels.*cdsmg-b has 4 motors.*another"):
        read_log(
            _csv(tmp_path / "b.csv", ["t", *other], [[0.1 * k] + [0] * 8 for k in range(3)]), cdsmg
        )
    bad_t = [r.copy() for r in good]
    bad_t[3][0] = 0.1
    with pytest.raises(InputError, match="line 5, column 't': times must strictly increase"):
        read_log(_csv(tmp_path / "c.csv", ["t", *motors], bad_t), cdsmg)
    gap = [r.copy() for r in good]
    gap[4][0] = 9.0
    with pytest.raises(InputError, match="line 6: a gap of 8.7 s"):
        read_log(_csv(tmp_path / "d.csv", ["t", *motors], gap), cdsmg)
    assert read_log(tmp_path / "d.csv", cdsmg, max_gap=np.inf).n_samples == 5
    with pytest.raises(InputError, match=r"missing channel\(s\) \['yaw'\]"):
        read_log(
            _csv(tmp_path / "e.csv", ["t", *motors, "roll", "pitch"], [r + [0, 0] for r in good]),
            cdsmg,
        )
    with pytest.raises(InputError, match=r"unknown channel\(s\) \['bogus'\]"):
        read_log(_csv(tmp_path / "f.csv", ["t", *motors, "bogus"], [r + [0] for r in good]), cdsmg)


# ---------------------------------------------------------------- parameters and model


def test_select_patterns(cdsmg):
    names = parameter_names(cdsmg)
    pick = lambda p: [n for n, m in zip(names, select(cdsmg, p), strict=True) if m]  # noqa: E731
    assert pick(["exit[3].x"]) == ["exit[3].x"]
    assert pick(["exit[3]"]) == ["exit[3].x", "exit[3].y", "exit[3].z"]
    assert pick("drum_radius[1] imu_mount") == [
        "drum_radius[1]",
        "imu_mount.x",
        "imu_mount.y",
        "imu_mount.z",
    ]
    assert len(pick(["exit[*].z"])) == cdsmg.n_cables
    with pytest.raises(InputError, match=r"params: 'exit\[9\]' names no parameter"):
        select(cdsmg, ["exit[9]"])


@pytest.mark.parametrize("which", ["spatial", "cdsmg", "pulleys"])
def test_model_jacobian_matches_finite_differences(which, spatial, cdsmg, pulleys):
    robot = {"spatial": spatial, "cdsmg": cdsmg, "pulleys": pulleys}[which]
    make = {"spatial": _spatial_log, "cdsmg": _cdsmg_log, "pulleys": _pulleys_log}[which]
    log, truth = make(robot, n=5)
    model = build_model(robot, log)
    x = 0.7 * truth  # a point away from the nominal geometry, IMU mounting included
    _, J = model.residuals(x, jacobian=True)
    h = 1e-7 * np.maximum(default_scales(robot) / 1e-3, 1.0)
    fd = np.empty_like(J)
    for j in range(x.size):
        e = np.zeros(x.size)
        e[j] = h[j]
        fd[:, j] = (model.residuals(x + e) - model.residuals(x - e)) / (2 * h[j])
    scale = np.abs(J).max()
    np.testing.assert_allclose(J, fd, rtol=0, atol=1e-6 * scale)


# ---------------------------------------------------------------- identification on the twin


def _check_within_3_sigma(robot, truth, res):
    assert res.ok, res.message
    err = res.estimate - truth
    ident = res.free & (res.sigma < 0.5 * default_scales(robot))
    assert ident.sum() >= 10
    z = np.abs(err[ident]) / res.sigma[ident]
    bad = [
        (n, e, s)
        for n, e, s, k in zip(res.names, err, res.sigma, ident, strict=True)
        if k and abs(e) > 3 * s
    ]
    assert z.max() < 3.0, bad
    # The noise model is right: the weighted residual has unit variance.
    assert 0.7 < res.reduced_chi2 < 1.4
    return ident


def test_spatial_identified_within_3_sigma(spatial, spatial_fit):
    _, truth, res = spatial_fit
    ident = _check_within_3_sigma(spatial, truth, res)
    # A platform that turns shows every exit point and encoder offset.
    for n in parameter_names(spatial):
        if n.startswith(("exit", "initial_length", "drum_radius")):
            assert ident[res.names.index(n)], n
    # Rotating every anchor about P together with the IMU mounting changes nothing: the
    # three directions of that rotation are reported and kept at nominal.
    assert len(res.unobservable) == 3
    assert res.rms_after < 0.1 * res.rms_before
    assert res.heldout_rms_after < 0.1 * res.heldout_rms_before


def test_cdsmg_identified_within_3_sigma(cdsmg, cdsmg_fit):
    _, truth, res = cdsmg_fit
    ident = _check_within_3_sigma(cdsmg, truth, res)
    names = [n for n, k in zip(res.names, ident, strict=True) if k]
    for n in ("drum_radius[2]", "initial_length[2]", "imu_mount.x", "imu_mount.y"):
        assert n in names
    # The loop's two branches are one row: their encoder offsets' difference is unseen.
    combos = [set(u["combination"]) for u in res.unobservable]
    assert any({"initial_length[0]", "initial_length[1]"} <= c for c in combos)
    assert res.heldout_rms_after < 0.2 * res.heldout_rms_before


def _pulleys_variant(root, tmp_path, name, edit):
    import yaml

    data = yaml.safe_load((root / PULLEYS).read_text())
    edit(data)
    data["name"] = name
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data))
    return ck.load_robot(path)


def _tilted(data):
    # A tilted swivel axis and one straight cable beside the pulleys.
    default = data["cable_defaults"].pop("exit_pulley")
    for c in data["cables"]:
        c.setdefault("exit_pulley", default)
    data["cables"][1]["exit_pulley"] = {"radius": 0.08, "axis": [0.3, -0.2, 1.0]}
    del data["cables"][2]["exit_pulley"]


def test_routed_length_gradients_match_finite_differences(request, tmp_path):
    from cablekit.calibration.model import routed_lengths

    robot = _pulleys_variant(request.config.rootpath, tmp_path, "tilted", _tilted)
    assert robot.exit_pulley_radius[2] == 0 and robot.exit_pulley_radius[1] == 0.08
    rng = np.random.default_rng(7)
    P = np.column_stack(
        [rng.uniform(-5, 5, 20), rng.uniform(-3.5, 3.5, 20), rng.uniform(1.0, 4.0, 20)]
    )
    B = P[:, None, :] + robot.anchors  # (20, m, 3)
    A = robot.exit_points
    lk, t, status = routed_lengths(robot, B, A)
    assert np.all(status == 0)
    # The lengths are the kinematics' routed ones (a separate implementation).
    np.testing.assert_allclose(lk, ck.branch_lengths(robot, P), rtol=0, atol=1e-12)
    h = 1e-6
    for c in range(3):
        e = np.zeros(3)
        e[c] = h
        dB = (routed_lengths(robot, B + e, A)[0] - routed_lengths(robot, B - e, A)[0]) / (2 * h)
        np.testing.assert_allclose(dB, t[..., c], rtol=0, atol=1e-8)
        # Moving an exit point moves its wheel with it: the gradient is -t (not assumed).
        for i in range(robot.n_cables):
            Ap, Am = A.copy(), A.copy()
            Ap[i, c] += h
            Am[i, c] -= h
            dA = (routed_lengths(robot, B, Ap)[0] - routed_lengths(robot, B, Am)[0]) / (2 * h)
            np.testing.assert_allclose(dA[:, i], -t[:, i, c], rtol=0, atol=1e-8)
            assert np.all(np.delete(dA, i, axis=1) == 0)
    # The wraps are not trivial: the free direction is not the chord's.
    chord = (B - A) / np.linalg.norm(B - A, axis=-1, keepdims=True)
    assert np.abs(t - chord)[:, robot.exit_pulley_radius > 0].max() > 1e-3


def test_pulleys_identified_within_3_sigma(pulleys, request, tmp_path):
    log, truth = _pulleys_log(pulleys)
    res = identify(pulleys, log)
    ident = _check_within_3_sigma(pulleys, truth, res)
    for n in parameter_names(pulleys):
        if n.startswith(("exit", "initial_length", "drum_radius")):
            assert ident[res.names.index(n)], n
    assert len(res.unobservable) == 3
    assert res.heldout_rms_after < 0.1 * res.heldout_rms_before
    # The calibrated file keeps the pulleys, with the identified exit points.
    (tmp_path / "cal.yaml").write_text(calibrated_robot_yaml(pulleys, res))
    again = ck.load_robot(tmp_path / "cal.yaml")
    np.testing.assert_allclose(again.exit_points, res.robot.exit_points, atol=1e-9)
    for f in ("exit_pulley_radius", "exit_pulley_axis", "exit_pulley_max_wrap"):
        np.testing.assert_array_equal(getattr(again, f), getattr(pulleys, f))
    # Straight cables cannot explain the routed lengths of the same log.
    straight = _pulleys_variant(
        request.config.rootpath,
        tmp_path,
        "straight",
        lambda d: [c.pop("exit_pulley", None) for c in [d["cable_defaults"], *d["cables"]]],
    )
    assert not straight.has_exit_pulleys
    assert identify(straight, log).reduced_chi2 > 100


def test_pulleys_degenerate_sample_refused(pulleys):
    # Cable 1's anchor on its exit's vertical swivel axis: the wheel's plane is undefined.
    P = np.array([[0.0, 0.0, 2.5], [-7.0, -5.4, 3.0]])
    log, _ = twin_log(pulleys, P, rpy=np.zeros((2, 3)), noise=Noise(position=1e-12), seed=1)
    exact = type(log)(
        t=log.t,
        motor_angles=log.motor_angles,
        position=P,
        imu_rotation=np.broadcast_to(np.eye(3), (2, 3, 3)),
    )
    with pytest.raises(InputError, match=r"sample 1: cable 1's anchor is on its exit pulley"):
        build_model(pulleys, exact)


def test_result_protocol(cdsmg_fit, tmp_path):
    import json

    _, _, res = cdsmg_fit
    assert isinstance(res, CalibrationResult) and res.status == "ok"
    d = json.loads(res.to_json())
    assert d["ok"] and d["unobservable"] and d["parameters"][0]["name"] == "exit[0].x"
    assert (res.save(tmp_path / "r") / "result.json").is_file()
    est, sig = res.value("drum_radius[2]")
    assert sig > 0 and np.isfinite(est)


def test_calibrated_file_reloads(cdsmg, cdsmg_fit, tmp_path):
    _, _, res = cdsmg_fit
    text = calibrated_robot_yaml(cdsmg, res)
    (tmp_path / "cal.yaml").write_text(text)
    again = ck.load_robot(tmp_path / "cal.yaml")
    np.testing.assert_allclose(again.exit_points, res.robot.exit_points, atol=1e-9)
    np.testing.assert_allclose(again.anchors, res.robot.anchors, atol=1e-9)
    np.testing.assert_allclose(again.drum_radius, res.robot.drum_radius, atol=1e-12)


def test_calibrated_spatial_file_keeps_drum_radii(spatial, spatial_fit, tmp_path):
    _, _, res = spatial_fit
    (tmp_path / "cal.yaml").write_text(calibrated_robot_yaml(spatial, res))
    again = ck.load_robot(tmp_path / "cal.yaml")
    np.testing.assert_allclose(again.drum_radius, res.robot.drum_radius, atol=1e-12)
    np.testing.assert_allclose(again.drum_from_motor, spatial.drum_from_motor)


def test_failed_fit_writes_nothing(cdsmg):
    log, _ = _cdsmg_log(cdsmg, n=12)
    res = identify(cdsmg, log, max_evaluations=1)
    assert res.status == "not-converged" and not res.ok
    assert "no calibrated robot" in res.message
    with pytest.raises(CablekitError, match="calibration failed"):
        calibrated_robot_yaml(cdsmg, res)


def test_identify_bad_input(cdsmg):
    log, _ = _cdsmg_log(cdsmg, n=12)
    no_imu = type(log)(t=log.t, motor_angles=log.motor_angles, position=log.position)
    with pytest.raises(InputError, match="imu_mount is not observable without IMU channels"):
        identify(cdsmg, no_imu, params=["exit", "imu_mount"])
    no_pos = type(log)(t=log.t, motor_angles=log.motor_angles)
    with pytest.raises(InputError, match=r"needs the IMU orientation .* or measured positions"):
        identify(cdsmg, no_pos)
    with pytest.raises(InputError, match=r"needs measured platform positions \(channels x, y, z\)"):
        identify(cdsmg, no_pos, model="rigid")
    with pytest.raises(InputError, match="loss: expected"):
        identify(cdsmg, log, loss="l2")
    with pytest.raises(InputError, match="noise.encoder"):
        Noise(encoder=0.0)


def test_priors_and_fixed_parameters(cdsmg):
    log, truth = _cdsmg_log(cdsmg, n=20)
    res = identify(
        cdsmg, log, params=["drum_radius", "initial_length"], priors={"drum_radius": 1e-6}
    )
    assert res.ok
    fixed = ~res.free
    assert np.all(res.estimate[fixed] == 0) and np.all(res.sigma[fixed] == 0)
    k = res.names.index("drum_radius[3]")
    assert res.sigma[k] < 1e-6  # the prior bounds it


# ---------------------------------------------------------------- command line


def test_cli_calibrate(cdsmg, tmp_path, capsys):
    import json

    from cablekit.cli import main

    log, _ = _cdsmg_log(cdsmg, n=20)
    path = write_log(log, cdsmg, tmp_path / "log.csv")
    out, rep = tmp_path / "cal.yaml", tmp_path / "rep"
    argv = ["calibrate", "cdsmg-b", str(path), "--out", str(out), "--report", str(rep)]
    assert main([*argv, "--params", "drum_radius initial_length imu_mount", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["ok"] and str(out) in d["files"]
    again = ck.load_robot(out)
    assert again.name == "cdsmg-b" and again.n_cables == cdsmg.n_cables
    assert (
        d["tilt"]["converged"]
        and d["tilt"]["max_error_calibrated"] < d["tilt"]["max_error_nominal"]
    )
    for f in ("result.json", "parameters.csv", "report.md", "tilt.json"):
        assert (rep / f).is_file()
    # The outputs are not replaced without --force.
    assert main(argv) == 1
    assert "pass --force" in capsys.readouterr().err
    assert main([*argv[:3], "--out", str(tmp_path / "x.yaml"), "--params", "exit[12]"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'exit[12]' names no parameter" in err


def test_cli_failed_fit_writes_no_file(cdsmg, tmp_path, capsys, monkeypatch):
    from cablekit.calibration import identify as real
    from cablekit.cli import main

    log, _ = _cdsmg_log(cdsmg, n=12)
    path = write_log(log, cdsmg, tmp_path / "log.csv")
    monkeypatch.setattr(
        "cablekit.calibration.identify",
        lambda *a, **k: real(*a, **{**k, "max_evaluations": 1}),
    )
    out = tmp_path / "cal.yaml"
    assert main(["calibrate", "cdsmg-b", str(path), "--out", str(out)]) == 1
    assert "did not converge" in capsys.readouterr().err
    assert not out.exists()


# ---------------------------------------------------------------- pose planning


@pytest.fixture(scope="module")
def cdsmg_plan(cdsmg):
    from cablekit.calibration import plan_poses

    return plan_poses(cdsmg, 8, step=0.3)


def test_plan_beats_random_and_keeps_limits(cdsmg, cdsmg_plan):
    from cablekit.calibration.plan import _candidates, _information_rows, _logdet

    plan = cdsmg_plan
    assert plan.ok and plan.profile.feasible
    assert plan.logdet > plan.random_logdet
    assert plan.random_poses_to_match is None or plan.random_poses_to_match > 8
    # Every pose is wrench-feasible and the trajectory rests at each one.
    assert np.all(ck.solve_tensions(cdsmg, plan.positions, gamma=0.0).feasible)
    # The greedy first choice is the best single pose (brute force over the candidates).
    grid = _candidates(cdsmg, 0.3)
    tight = cdsmg.tension_limits + np.array([2.0, -2.0])
    P = grid[ck.solve_tensions(cdsmg.replace(tension_limits=tight), grid, gamma=0.0).feasible]
    J = _information_rows(cdsmg, P, Noise())
    single = np.array([_logdet(J, [k]) for k in range(P.shape[0])])
    best = P[int(np.argmax(single))]
    assert np.any(np.all(np.isclose(plan.positions, best), axis=1))
    # The index of the chosen set, recomputed from scratch, is the reported one.
    idx = [int(np.flatnonzero(np.all(np.isclose(P, p), axis=1))[0]) for p in plan.positions]
    assert _logdet(J, idx) == pytest.approx(plan.logdet, rel=1e-9)


def test_cli_plan_writes_a_runnable_trajectory(cdsmg, tmp_path, capsys):
    import json

    from cablekit.cli import main
    from cablekit.trajectory import read_motor_log

    out = tmp_path / "plan.csv"
    argv = ["calibrate", "plan", "cdsmg-b", "--poses", "5", "--step", "0.3", "--out", str(out)]
    assert main([*argv, "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["ok"] and len(d["poses"]) == 5 and d["limits_ok"]
    t, th = read_motor_log(out, cdsmg)  # the robot can run it: motor angles over time
    assert th.shape == (t.size, 4) and t[-1] == pytest.approx(25.0)
    assert main([*argv[:3], "--poses", "0", "--out", str(tmp_path / "x.csv")]) == 1
    assert "--poses: expected a positive number" in capsys.readouterr().err


def test_calibration_predicts_the_measured_tilt(cdsmg, cdsmg_fit):
    from cablekit.calibration import tilt_prediction

    log, _, res = cdsmg_fit
    tilt = tilt_prediction(cdsmg, res, log)
    assert tilt["converged"]
    # The nominal robot predicts a level platform; the twin tilts by most of a degree.
    assert tilt["max_error_nominal"] > 0.5
    assert tilt["max_error_calibrated"] < 0.25 * tilt["max_error_nominal"]
    assert tilt["rms_error_calibrated"] < 0.1
