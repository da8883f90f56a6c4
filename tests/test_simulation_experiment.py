"""Error models, Monte Carlo, IMU, the tilt experiment, results and the simulate command."""

from __future__ import annotations

import json

import numpy as np
import pytest

import cablekit as ck
from cablekit.cli import main
from cablekit.errors import InputError
from cablekit.simulation import (
    DEFAULT_ERRORS,
    SUMMARY_KEYS,
    ErrorModel,
    imu_angles,
    monte_carlo,
    perturb_robot,
    run_tilt_experiment,
    simulate,
)
from cablekit.spatial import rotation_from_rpy
from cablekit.trajectory import reference_trajectory


def test_error_samples_are_seeded_and_sized(cdsmg_b):
    em = ErrorModel(2e-3, 1e-3, 2e-3, 3e-3)
    a = em.sample(cdsmg_b, 7)
    b = em.sample(cdsmg_b, 7)
    c = em.sample(cdsmg_b, 8)
    np.testing.assert_array_equal(a.exit_offsets, b.exit_offsets)
    assert not np.allclose(a.exit_offsets, c.exit_offsets)
    big = ErrorModel(2e-3, 1e-3, 2e-3, 3e-3).sample(cdsmg_b.replace(), 1)
    assert big.exit_offsets.shape == (7, 3) and big.length_offsets.shape == (7,)
    # the standard deviations are what was asked (many draws)
    draws = [em.sample(cdsmg_b, np.random.default_rng(s)) for s in range(300)]
    assert np.std([d.exit_offsets for d in draws]) == pytest.approx(2e-3, rel=0.05)
    assert np.std([d.length_offsets for d in draws]) == pytest.approx(3e-3, rel=0.08)
    actual = a.apply(cdsmg_b)
    np.testing.assert_allclose(actual.exit_points - cdsmg_b.exit_points, a.exit_offsets)
    np.testing.assert_allclose(actual.drum_radius / cdsmg_b.drum_radius - 1, a.drum_radius_scale)
    assert ErrorModel.from_sigma_mm(2.0).exit_sigma == pytest.approx(2e-3)


def test_error_model_bad_input(cdsmg_b):
    with pytest.raises(InputError, match="exit_sigma"):
        ErrorModel(exit_sigma=-1.0)
    with pytest.raises(InputError, match="exit_offsets"):
        perturb_robot(cdsmg_b, exit_offsets=np.zeros((3, 3)))
    with pytest.raises(InputError, match=r"drum_radius_scale: expected shape"):
        perturb_robot(cdsmg_b, drum_radius_scale=np.zeros(cdsmg_b.n_drums + 1))
    with pytest.raises(InputError, match=r"drum_radius_scale: expected values > -1"):
        perturb_robot(cdsmg_b, drum_radius_scale=-np.ones(cdsmg_b.n_drums))
    with pytest.raises(InputError, match="n_samples"):
        monte_carlo(cdsmg_b, reference_trajectory(), DEFAULT_ERRORS, 0)
    with pytest.raises(InputError, match="rng: expected a seed"):
        DEFAULT_ERRORS.sample(cdsmg_b, None)


def test_simulation_options_are_explicit_and_checked(cdsmg_b):
    from cablekit.simulation import SimulationOptions

    opts = SimulationOptions(duration=0.5, output_rate=100.0)
    assert opts.as_kwargs()["duration"] == 0.5 and opts.as_kwargs()["engine"] == "numba"
    with pytest.raises(AttributeError):
        opts.duration = 1.0  # frozen
    for bad, match in (
        ({"duration": -1.0}, "duration"),
        ({"dt": 0.0}, "dt"),
        ({"output_rate": float("nan")}, "output_rate"),
        ({"drive_rate": 0.0}, "drive_rate"),
        ({"engine": "euler"}, "engine"),
        ({"pulley_load": "floor"}, "pulley_load"),
        ({"gamma": float("inf")}, "gamma"),
    ):
        with pytest.raises(InputError, match=match):
            SimulationOptions(**bad)
    traj = reference_trajectory()
    # a misspelt setting is refused, not silently forwarded or dropped
    with pytest.raises(TypeError):
        monte_carlo(cdsmg_b, traj, DEFAULT_ERRORS, 1, durration=0.1)
    with pytest.raises(TypeError):
        run_tilt_experiment(("cdsmg-b",), outputrate=10.0)
    # two sources for one setting are refused
    with pytest.raises(InputError, match="options: given together with duration"):
        monte_carlo(cdsmg_b, traj, DEFAULT_ERRORS, 1, duration=0.1, options=opts)
    with pytest.raises(InputError, match="n_samples"):
        monte_carlo(cdsmg_b, traj, DEFAULT_ERRORS, 1.5)
    with pytest.raises(InputError, match="workers"):
        monte_carlo(cdsmg_b, traj, DEFAULT_ERRORS, 1, workers=0)
    with pytest.raises(InputError, match="errors: expected an ErrorModel"):
        monte_carlo(cdsmg_b, traj, 2.0, 1)


def test_monte_carlo_is_reproducible_across_worker_counts(cdsmg_b):
    traj = reference_trajectory()
    one = monte_carlo(cdsmg_b, traj, DEFAULT_ERRORS, 3, seed=4, workers=1, duration=0.3)
    two = monte_carlo(cdsmg_b, traj, DEFAULT_ERRORS, 3, seed=4, workers=2, duration=0.3)
    np.testing.assert_array_equal(one.values("max_tilt_deg"), two.values("max_tilt_deg"))
    # the same settings as one SimulationOptions give the same runs (the Monte Carlo's
    # default drive is the rigid one, the options' the pre-tensioned one: said explicitly)
    from cablekit.simulation import SimulationOptions

    three = monte_carlo(
        cdsmg_b, traj, DEFAULT_ERRORS, 3, seed=4, workers=1,
        options=SimulationOptions(duration=0.3, pretension=False),
    )  # fmt: skip
    np.testing.assert_array_equal(one.values("max_tilt_deg"), three.values("max_tilt_deg"))
    assert all(su["simulated_s"] == pytest.approx(0.3) for su in one.summaries)
    # seed=None draws fresh entropy and records it: the run repeats from the recorded seed
    fresh = monte_carlo(cdsmg_b, traj, DEFAULT_ERRORS, 1, seed=None, workers=1, duration=0.1)
    again = monte_carlo(cdsmg_b, traj, DEFAULT_ERRORS, 1, seed=fresh.seed, workers=1, duration=0.1)
    assert isinstance(fresh.seed, int)
    np.testing.assert_array_equal(fresh.values("max_tilt_deg"), again.values("max_tilt_deg"))
    s = two.summary()
    for k in SUMMARY_KEYS:
        assert set(s[k]) == {"mean", "p95", "max"}
    assert s["samples"] == 3 and s["failed"] == 0
    v = one.values("max_tilt_deg")
    assert s["max_tilt_deg"]["max"] == pytest.approx(v.max())
    assert s["max_tilt_deg"]["mean"] == pytest.approx(v.mean())


def test_set_up_errors_tilt_the_six_cable_platform_more_than_the_ideal(cdsmg_b):
    traj = reference_trajectory()
    ideal = simulate(cdsmg_b, traj, duration=1.0)
    err = ErrorModel(2e-3, 1e-3, 2e-3, 3e-3).sample(cdsmg_b, 0)
    pert = simulate(
        cdsmg_b, traj, actual=err.apply(cdsmg_b), length_offsets=err.length_offsets, duration=1.0
    )
    assert ideal.success and pert.success
    assert pert.max_tilt_deg > 3 * ideal.max_tilt_deg


def test_imu_noise_free_noise_and_bias(rng):
    rpy = rng.uniform(-0.3, 0.3, (20000, 3))
    R = rotation_from_rpy(rpy)
    t = np.arange(len(rpy)) * 1e-3
    clean = imu_angles(t, R)
    np.testing.assert_allclose(clean.rpy, rpy, atol=1e-12)
    noisy = imu_angles(t, R, noise_std=[0.01, 0.02, 0.0], bias=0.005, seed=3)
    again = imu_angles(t, R, noise_std=[0.01, 0.02, 0.0], bias=0.005, seed=3)
    np.testing.assert_array_equal(noisy.rpy, again.rpy)
    err = noisy.rpy - rpy
    np.testing.assert_allclose(err.mean(axis=0), 0.005, atol=5e-4)
    np.testing.assert_allclose(err.std(axis=0), [0.01, 0.02, 0.0], atol=1e-3)
    with pytest.raises(InputError, match="noise_std"):
        imu_angles(t, R, noise_std=-1.0)
    with pytest.raises(ck.ShapeError, match="rotation"):
        imu_angles(t, R[:10])


def test_result_summary_save_and_plot(tmp_path, cdsmg_b):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    res = simulate(cdsmg_b, reference_trajectory(), duration=0.5, output_rate=100.0)
    s = res.summary()
    for k in SUMMARY_KEYS:
        assert k in s
    assert s["simulated_s"] == pytest.approx(0.5)
    assert s["max_tilt_deg"] >= max(s["max_roll_deg"], s["max_pitch_deg"]) - 1e-9
    folder = res.save(tmp_path / "run")
    data = np.genfromtxt(folder / "timeseries.csv", delimiter=",", names=True)
    np.testing.assert_allclose(data["pitch"], res.rpy[:, 1], rtol=1e-8, atol=1e-12)
    assert json.loads((folder / "summary.json").read_text())["status"] == "ok"
    fig = res.plot()
    assert len(fig.axes) == 3
    reading = res.imu(noise_std=1e-3, seed=2)
    assert reading.rpy.shape == res.rpy.shape
    assert 5e-4 < np.std(reading.rpy - res.rpy) < 2e-3
    np.testing.assert_array_equal(res.imu().rpy, res.rpy)


def test_tilt_experiment_short(tmp_path):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    ex = run_tilt_experiment(duration=0.5, output_rate=100.0)
    rows = ex.table()
    assert [(r["robot"], r["case"]) for r in rows] == [
        ("cdsmg-b", "ideal"),
        ("cdsmg-b", "errors"),
        ("cdsmg-a", "ideal"),
        ("cdsmg-a", "errors"),
    ]
    assert all(r["status"] == "ok" for r in rows)
    tilt = {(r["robot"], r["case"]): r["max_tilt_deg"] for r in rows}
    # the 4-cable platform's orientation is set by gravity alone: it tilts by degrees
    assert tilt[("cdsmg-a", "ideal")] > 10 * tilt[("cdsmg-b", "ideal")]
    # the 'errors' case of robot k is the draw of SeedSequence([seed, k]), nothing else
    # (the experiment drives the rigid lengths, as the paper's set-up)
    b = ck.load_robot("cdsmg-b")
    draw = DEFAULT_ERRORS.sample(b, np.random.default_rng(np.random.SeedSequence([0, 0])))
    alone = simulate(
        b, reference_trajectory(), actual=draw.apply(b), length_offsets=draw.length_offsets,
        duration=0.5, output_rate=100.0, pretension=False,
    )  # fmt: skip
    np.testing.assert_array_equal(ex.runs[("cdsmg-b", "errors")].rpy, alone.rpy)
    assert tilt[("cdsmg-b", "errors")] > 2 * tilt[("cdsmg-b", "ideal")]
    assert "cdsmg-a" in ex.format_table()
    folder = ex.save(tmp_path / "exp")
    assert (folder / "fig12.png").stat().st_size > 1000
    assert len(json.loads((folder / "table.json").read_text())) == 4


# ------------------------------------------------------------------------------ CLI
def run_cli(capsys, *args):
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_cli_reference_json(capsys):
    code, out, err = run_cli(
        capsys, "simulate", "cdsmg-b", "--reference", "--duration", "0.3", "--json"
    )
    assert code == 0, err
    data = json.loads(out)
    for k in SUMMARY_KEYS:
        assert isinstance(data[k], int | float)
    assert data["simulated_s"] == pytest.approx(0.3)
    assert data["real_time_factor"] > 0


def test_cli_monte_carlo_json(capsys, tmp_path):
    code, out, err = run_cli(
        capsys,
        "simulate",
        "cdsmg-b",
        "--reference",
        "--errors",
        "2",
        "--samples",
        "2",
        "--seed",
        "1",
        "--duration",
        "0.2",
        "--workers",
        "1",
        "--out",
        str(tmp_path / "mc"),
        "--json",
    )
    assert code == 0, err
    data = json.loads(out)
    for k in SUMMARY_KEYS:
        assert set(data[k]) == {"mean", "p95", "max"}
    assert (tmp_path / "mc" / "samples.csv").read_text().count("\n") == 3


def test_cli_trajectory_file(capsys, tmp_path):
    # samples at 100 Hz: used as they are
    t = np.arange(0, 0.5001, 0.01)
    z = 1.0 + 0.02 * t**2
    path = tmp_path / "traj.csv"
    rows = ["t,x,y,z,alpha"] + [f"{a:.3f},0,0,{b:.6f},0" for a, b in zip(t, z, strict=True)]
    path.write_text("\n".join(rows) + "\n")
    code, out, err = run_cli(
        capsys,
        "simulate",
        "cdsmg-b",
        "--trajectory",
        str(path),
        "--json",
        "--out",
        str(tmp_path / "o"),
    )
    assert code == 0, err
    assert json.loads(out)["simulated_s"] == pytest.approx(0.5)
    assert (tmp_path / "o" / "timeseries.csv").exists()
    # waypoints (1 s apart): rest-to-rest quintics through them
    wp = tmp_path / "wp.csv"
    wp.write_text("t,x,y,z\n0,0,0,1.0\n1,0.05,0,1.0\n")
    code, out, err = run_cli(capsys, "simulate", "cdsmg-b", "--trajectory", str(wp), "--json")
    assert code == 0, err
    assert json.loads(out)["simulated_s"] == pytest.approx(1.0)


def test_cli_reads_the_motion_layers_formats(capsys, tmp_path):
    from cablekit.trajectory import Trajectory
    from cablekit.trajectory.export import write_json

    yml = tmp_path / "wp.yaml"
    yml.write_text(
        "waypoints:\n"
        "  - {t: 0, position: [0, 0, 1.0], alpha: 0}\n"
        "  - {t: 0.5, position: [0, 0, 1.02], alpha: 0.5}\n"
    )
    code, out, err = run_cli(capsys, "simulate", "cdsmg-b", "--trajectory", str(yml), "--json")
    assert code == 0, err
    assert json.loads(out)["simulated_s"] == pytest.approx(0.5)
    seg = reference_trajectory().segments[0]
    s = Trajectory((seg,)).evaluate(np.arange(0.0, 0.4001, 0.002))
    cols = {"t": s.t, "x": s.position[:, 0], "y": s.position[:, 1], "z": s.position[:, 2],
            "alpha": s.alpha, "vx": s.velocity[:, 0], "vy": s.velocity[:, 1],
            "vz": s.velocity[:, 2], "alpha_rate": s.alpha_rate}  # fmt: skip
    path = write_json(tmp_path / "profile.json", cols, robot="cdsmg-b")
    code, out, err = run_cli(capsys, "simulate", "cdsmg-b", "--trajectory", str(path), "--json")
    assert code == 0, err
    assert json.loads(out)["simulated_s"] == pytest.approx(0.4)
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    code, out, err = run_cli(capsys, "simulate", "cdsmg-b", "--trajectory", str(bad))
    assert code == 1 and "data" in err


@pytest.mark.parametrize(
    "args,match",
    [
        (["simulate", "cdsmg-b"], "exactly one of --reference or --trajectory"),
        (["simulate", "cdsmg-b", "--reference", "--samples", "2"], "--samples needs --errors"),
        (["simulate", "cdsmg-b", "--reference", "--errors", "-1"], "--errors"),
        (["simulate", "cdsmg-b", "--trajectory", "/nonexistent.csv"], "no such file"),
        (["simulate", "nosuchrobot", "--reference"], "nosuchrobot"),
        (["simulate", "cdsmg-b", "--reference", "--duration", "0"], "--duration: expected"),
        (["simulate", "cdsmg-b", "--reference", "--duration", "nan"], "--duration: expected"),
        (["simulate", "cdsmg-b", "--reference", "--dt", "-1e-4"], "--dt: expected"),
        (["simulate", "cdsmg-b", "--reference", "--errors", "nan"], "--errors"),
        (
            [
                "simulate",
                "cdsmg-b",
                "--reference",
                "--errors",
                "1",
                "--samples",
                "2",
                "--workers",
                "0",
            ],
            "--workers: expected",
        ),  # fmt: skip
        (["simulate", "cdsmg-b", "--reference", "--errors", "1", "--samples", "0"], "--samples"),
    ],
)
def test_cli_bad_input(capsys, args, match):
    code, out, err = run_cli(capsys, *args)
    assert code == 1
    assert match in err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_cli_blow_up_exits_non_zero_with_advice(capsys):
    code, out, err = run_cli(
        capsys, "simulate", "cdsmg-b", "--reference", "--dt", "0.01", "--duration", "1", "--json"
    )
    assert code == 1
    assert "dt <=" in err
    assert json.loads(out)["simulated_s"] < 1.0
