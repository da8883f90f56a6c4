"""Waypoint files, export formats (CSV, .mat, JSON), reconstruction from motor logs, figures."""

from __future__ import annotations

import csv
import json
import re

import numpy as np
import pytest
import scipy.io
from hypothesis import given
from hypothesis import strategies as st

from cablekit.errors import InputError, ShapeError
from cablekit.trajectory import joint_space_profile, reference_trajectory
from cablekit.trajectory.export import (
    column_units,
    matlab_fields,
    matlab_name,
    profile_columns,
    write_mat,
)
from cablekit.trajectory.reconstruct import read_motor_log, reconstruct_trajectory
from cablekit.trajectory.waypoints import load_waypoints

WP = "waypoints:\n  - "
WP_END = "\n  - {t: 1, position: [0, 0, 1], alpha: 0}\n"
CSV_TEXT = "t,x,y,z,alpha\n0,0,0,1.0,0\n2,0,0,1.4,0\n4,0.4,0.4,1.4,3.0\n"


def test_csv_waypoints(tmp_path):
    f = tmp_path / "w.csv"
    f.write_text(CSV_TEXT)
    traj = load_waypoints(f)
    assert traj.duration == 4.0 and len(traj.segments) == 2
    s = traj.evaluate([0, 2, 4])
    np.testing.assert_allclose(s.position, [[0, 0, 1.0], [0, 0, 1.4], [0.4, 0.4, 1.4]])
    np.testing.assert_allclose(s.alpha, [0, 0, 3.0])
    np.testing.assert_allclose(s.velocity, 0, atol=1e-12)


def test_csv_waypoints_with_velocities(tmp_path):
    f = tmp_path / "w.csv"
    f.write_text(
        "t,x,y,z,alpha,vx,alpha_rate\n0,0,0,1,0,0,0\n1,0.1,0,1,0.5,0.2,1.0\n2,0.3,0,1,1,0,0\n"
    )
    s = load_waypoints(f).evaluate(1.0)
    np.testing.assert_allclose(s.velocity, [0.2, 0, 0], atol=1e-12)
    np.testing.assert_allclose(s.alpha_rate, 1.0)


def test_yaml_waypoints(tmp_path):
    f = tmp_path / "w.yaml"
    f.write_text(
        "name: lift\nwaypoints:\n"
        "  - {t: 0, position: [0, 0, 1.0], alpha: 0}\n"
        "  - {t: 5, position: [0, 0, 1.4], alpha: 6.283185307179586, velocity: [0, 0, 0]}\n"
    )
    traj = load_waypoints(f)
    assert traj.name == "lift"
    np.testing.assert_allclose(traj.evaluate(5.0).alpha, 2 * np.pi)


@pytest.mark.parametrize(
    "text, match",
    [
        ("t,x,y,alpha\n0,0,0,0\n1,0,0,0\n", r"missing column.*'z'"),
        ("t,x,y,alpha\n0,0,0,0\n1,0,0,0\n", r"missing column.*'z'"),
        ("t,x,y,z,alpha\n0,0,0,1,0\n0,0,0,1.2,0\n", r"line 3, column 't'.*strictly increase"),
        ("t,x,y,z,alpha\n0,0,0,1,0\n2,0,0,1.2,0\n1,0,0,1,0\n", r"line 4, column 't'"),
        ("t,x,y,z,alpha\n0,0,0,1,0\n1,0,nan,1.2,0\n", r"line 3, column 'y'.*finite"),
        ("t,x,y,z,alpha\n0,0,0,1,0\n", r"at least 2 waypoints"),
        ("t,x,y,z,alpha,speed\n0,0,0,1,0,1\n1,0,0,1,0,1\n", r"unknown column 'speed'"),
        ("t,x,y,z,alpha\n0,0,0,1,0\n1,0,zero,1,0\n", r"line 3, column 'y'.*not a number"),
    ],
)
def test_bad_csv_waypoints(tmp_path, text, match):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(InputError, match=match):
        load_waypoints(f)


@pytest.mark.parametrize(
    "body, match",
    [
        (
            WP + "{t: 0, position: [0, 0], alpha: 0}" + WP_END,
            r"waypoints\[0\].position: expected 3 numbers.*got 2",
        ),
        (
            WP + "{t: 0, position: [0, 0, 1]}" + WP_END,
            r"waypoints\[1\]: expected the pose fields of waypoints\[0\] \[\]",
        ),
        (
            WP + "{t: 0, position: [0, 0, 1], alpha: .nan}" + WP_END,
            r"waypoints\[0\].alpha: expected a finite number",
        ),
        (
            WP + "{t: 1, position: [0, 0, 1], alpha: 0}" + WP_END,
            r"waypoint 1, column 't'",
        ),
        ("points: []\n", r"'waypoints' list"),
    ],
)
def test_bad_yaml_waypoints(tmp_path, body, match):
    f = tmp_path / "bad.yaml"
    f.write_text(body)
    with pytest.raises(InputError, match=match):
        load_waypoints(f)


def test_unknown_waypoint_format(tmp_path):
    f = tmp_path / "w.txt"
    f.write_text(CSV_TEXT)
    with pytest.raises(InputError, match=r"\.csv, \.yaml"):
        load_waypoints(f)
    with pytest.raises(InputError, match="no such"):
        load_waypoints(tmp_path / "missing.csv")


@pytest.fixture(scope="module")
def profile_b(cdsmg_b):
    return joint_space_profile(cdsmg_b, reference_trajectory(), rate=20.0)


def _expected_columns(robot, tensions=True):
    cols = ["t", "x", "y", "z", "alpha"]
    cols += [f"motor_{n}" for n in robot.motor_names]
    cols += [f"rho_{n}" for n in robot.cable_names]
    if tensions:
        cols += [f"tension_{n}" for n in robot.cable_names] + ["equilibrium"]
    return cols


def test_csv_columns_as_documented(tmp_path, profile_b, cdsmg_b):
    path = profile_b.save(tmp_path / "out.csv")
    with open(path) as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == _expected_columns(cdsmg_b)
    assert rows[0][:9] == ["t", "x", "y", "z", "alpha", "motor_A", "motor_B", "motor_C", "motor_D"]
    assert len(rows) == 1 + len(profile_b.t)
    data = np.array(rows[1:], dtype=float)
    np.testing.assert_allclose(data[:, 0], profile_b.t, rtol=1e-11)
    np.testing.assert_allclose(data[:, 5:9], profile_b.motor_angles, rtol=1e-11, atol=1e-11)
    np.testing.assert_allclose(data[:, 9:16], profile_b.cable_lengths, rtol=1e-11)
    np.testing.assert_allclose(data[:, 16:23], profile_b.tensions, rtol=1e-11)
    # the reference trajectory is feasible on cdsmg-b: every sample is an equilibrium (0 ok)
    np.testing.assert_array_equal(data[:, 23], 0.0)


def test_equilibrium_column_marks_placeholder_tensions(tmp_path, cdsmg_b):
    """Samples without an equilibrium carry zero tensions; the export must say so."""
    from cablekit.kernels.status import Status
    from cablekit.trajectory import Trajectory, joint_space_profile

    # From home straight up to the frame ceiling: the top of the path leaves the WFW.
    traj = Trajectory.from_waypoints([0.0, 5.0], [[0.0, 0.0, 1.2, 0.0], [0.0, 0.0, 2.95, 0.0]])
    prof = joint_space_profile(cdsmg_b, traj, rate=20.0)
    cols = profile_columns(prof)
    codes = cols["equilibrium"]
    # The column holds the Status codes of the labels (one code space for every output).
    expected = np.array([Status.from_label(s) for s in prof.tension_status], dtype=float)
    np.testing.assert_array_equal(codes, expected)
    assert (codes != 0).any() and (codes == 0).any()
    placeholder = np.isin(codes, (Status.SINGULAR, Status.NON_FINITE))
    np.testing.assert_array_equal(prof.tensions[placeholder], 0.0)


def test_rate_columns_and_units(profile_b, cdsmg_b):
    cols = profile_columns(profile_b, rates=True)
    units = column_units(cols)
    assert units["motor_A"] == "rad" and units["motor_rate_A"] == "rad/s"
    assert units["rho_1"] == "m" and units["rho_rate_1"] == "m/s"
    assert units["tension_7"] == "N" and units["torque_D"] == "N m"
    assert units["alpha_acceleration"] == "rad/s^2"
    np.testing.assert_array_equal(cols["rho_rate_3"], profile_b.cable_speeds[:, 2])
    # Every documented column appears in the documentation page with its unit.
    from pathlib import Path

    doc = Path(__file__).resolve().parents[1] / "docs" / "trajectories.md"
    text = doc.read_text()
    for generic in (
        "motor_<motor>",
        "rho_<branch>",
        "tension_<branch>",
        "motor_rate_<motor>",
        "rho_rate_<branch>",
        "torque_<motor>",
        "alpha_rate",
        "alpha_acceleration",
    ):
        assert f"`{generic}`" in text, generic


def test_mat_round_trip(tmp_path, profile_b, cdsmg_b):
    path = profile_b.save(tmp_path / "out.mat", rates=True)
    m = scipy.io.loadmat(path, simplify_cells=True)
    traj, units = m["trajectory"], m["units"]
    cols = profile_columns(profile_b, rates=True)
    # The cell "columns" gives each column's name and its field, in order.
    assert list(m["columns"][:, 0]) == list(cols)
    fields = dict(m["columns"])
    assert fields == matlab_fields(cols)
    assert m["cablekit"].startswith("trajectory table, cablekit ")
    for name, values in cols.items():
        field = fields[name]
        np.testing.assert_array_equal(traj[field], values)
        assert units[field] == column_units([name])[name]
    assert m["robot"] == "cdsmg-b"
    assert m["rate_hz"] == pytest.approx(20.0)
    # Column vectors (T x 1) in the file, as MATLAB expects.
    raw = scipy.io.loadmat(path)
    assert raw["trajectory"]["motor_A"][0, 0].shape == (len(profile_b.t), 1)


def test_matlab_names():
    assert matlab_name("rho_4'") == "rho_4p"
    assert matlab_name("tension_a-b") == "tension_a_b"
    assert matlab_name("1x") == "c_1x"


def test_mat_with_primed_branch_names(tmp_path, cdsmg_a):
    prof = joint_space_profile(cdsmg_a, reference_trajectory(), rate=5.0)
    m = scipy.io.loadmat(prof.save(tmp_path / "a.mat"), simplify_cells=True)
    assert "rho_4p" in m["trajectory"] and dict(m["columns"])["rho_4'"] == "rho_4p"


def _valid_field(f: str) -> bool:
    # MATLAB: a letter, then letters, digits or underscores; at most namelengthmax (31).
    return re.fullmatch(r"[A-Za-z][A-Za-z0-9_]{0,30}", f) is not None


def test_matlab_fields_of_long_clashing_and_non_ascii_names():
    names = [
        "t",
        "tension_upper_left_front_cable_1",  # 32 characters: over MATLAB's 31
        "tension_upper_left_front_cable_2",  # the same first 31 characters
        "rho_a-b",
        "rho_a_b",  # valid as it is: keeps its name, rho_a-b gets another
        "tension_é",
        "tension_e",
        "motor_Ω",
        "1st",
        "x" * 200,
    ]
    fields = matlab_fields(names)
    assert list(fields) == names
    assert all(_valid_field(f) for f in fields.values()), fields
    assert len(set(fields.values())) == len(names)
    assert (
        fields["t"] == "t" and fields["rho_a_b"] == "rho_a_b" and fields["tension_e"] == "tension_e"
    )
    assert fields["1st"] == "c_1st"
    long1, long2 = (
        fields["tension_upper_left_front_cable_1"],
        fields["tension_upper_left_front_cable_2"],
    )
    assert long1.startswith("tension_upper_left_front_") and len(long1) == 31 and long1 != long2
    assert fields["rho_a-b"].startswith("rho_a_b_") and fields["tension_é"].startswith("tension_e_")
    # Deterministic: the same names give the same fields, whatever else is in the table.
    assert matlab_fields(names) == fields
    assert (
        matlab_fields(["t", "tension_upper_left_front_cable_1"])["tension_upper_left_front_cable_1"]
        == long1
    )


@given(
    st.lists(
        st.text(alphabet=st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=40),
        min_size=1,
        max_size=12,
        unique=True,
    )
)
def test_matlab_fields_are_valid_and_distinct(names):
    fields = matlab_fields(names)
    assert all(_valid_field(f) for f in fields.values()), fields
    assert len(set(fields.values())) == len(names)


def test_mat_export_of_a_robot_with_long_cable_names(tmp_path, profile_b):
    # A cable "upper_left_front_cable_1" made the export fail ("Field names are restricted
    # to 31 characters"); every column is now in the file under a valid field.
    cols = {
        k.replace("_1", "_upper_left_front_cable_1"): v
        for k, v in profile_columns(profile_b, rates=True).items()
    }
    assert max(len(k) for k in cols) > 31
    path = write_mat(tmp_path / "long.mat", cols, robot="cdsmg-b")
    m = scipy.io.loadmat(path, simplify_cells=True)
    mapping = dict(m["columns"])
    assert list(m["columns"][:, 0]) == list(cols)
    for name, values in cols.items():
        np.testing.assert_array_equal(m["trajectory"][mapping[name]], values)
    raw = scipy.io.loadmat(path)
    assert all(len(f) <= 31 for f in raw["trajectory"].dtype.names)


def test_json_export(tmp_path, profile_b, cdsmg_b):
    doc = json.loads(profile_b.save(tmp_path / "out.json").read_text())
    assert doc["columns"] == _expected_columns(cdsmg_b)
    assert doc["units"]["tension_1"] == "N"
    np.testing.assert_allclose(doc["data"]["motor_B"], profile_b.motor_angles[:, 1])
    assert doc["summary"]["feasible"] is True


def test_bad_format(tmp_path, profile_b):
    with pytest.raises(InputError, match="format"):
        profile_b.save(tmp_path / "out.xlsx")


def test_reconstruction_recovers_the_trajectory(tmp_path, cdsmg_b):
    prof = joint_space_profile(cdsmg_b, reference_trajectory(), rate=50.0, tensions=False)
    # An exported trajectory is a valid motor log.
    t, th = read_motor_log(prof.save(tmp_path / "log.csv"), cdsmg_b)
    rec = reconstruct_trajectory(cdsmg_b, t, th, block=400)
    assert rec.success.all()
    np.testing.assert_allclose(rec.position, prof.sample.position, atol=1e-9)
    np.testing.assert_allclose(rec.alpha, prof.sample.alpha, atol=1e-9)
    # Warm starts: a handful of iterations per sample.
    assert rec.iterations.mean() < 5


def test_reconstruction_with_noise_and_bare_motor_names(tmp_path, cdsmg_b, rng):
    prof = joint_space_profile(cdsmg_b, reference_trajectory(), rate=5.0, tensions=False)
    noisy = prof.motor_angles + rng.normal(scale=1e-4, size=prof.motor_angles.shape)
    f = tmp_path / "log.csv"
    lines = ["t,A,B,C,D"] + [
        ",".join(map(repr, map(float, [t, *row]))) for t, row in zip(prof.t, noisy, strict=True)
    ]
    f.write_text("\n".join(lines) + "\n")
    t, th = read_motor_log(f, cdsmg_b)
    rec = reconstruct_trajectory(cdsmg_b, t, th)
    # 1e-4 rad on 0.02 m drums is 2 um of cable: the pose moves by micrometres.
    assert rec.success.all()
    np.testing.assert_allclose(rec.position, prof.sample.position, atol=2e-5)


def test_bad_motor_logs(tmp_path, cdsmg_b):
    f = tmp_path / "log.csv"
    f.write_text("t,motor_A,motor_B,motor_C\n0,0,0,0\n")
    with pytest.raises(InputError, match="motor_D"):
        read_motor_log(f, cdsmg_b)
    f.write_text("t,A,B,C,D\n0,0,0,0,0\n0,0,0,0,0\n")
    with pytest.raises(InputError, match="line 3.*increase"):
        read_motor_log(f, cdsmg_b)
    f.write_text("t,A,B,C,D\n0,0,0,0,0\n0.001,0,nan,0,0\n")
    with pytest.raises(InputError, match=r"line 3, column 'B'"):
        read_motor_log(f, cdsmg_b)
    th = np.zeros((3, 4))
    th[1, 2] = np.nan
    with pytest.raises(InputError, match="motor_angles: expected finite.*sample 1"):
        reconstruct_trajectory(cdsmg_b, [0.0, 0.1, 0.2], th)
    with pytest.raises(ShapeError, match="motor_angles: expected shape"):
        reconstruct_trajectory(cdsmg_b, [0.0, 0.1, 0.2], np.zeros((3, 3)))
    with pytest.raises(InputError, match="residual_tolerance"):
        reconstruct_trajectory(cdsmg_b, [0.0, 0.1], np.zeros((2, 4)), residual_tolerance=0.0)
    with pytest.raises(InputError, match="block"):
        reconstruct_trajectory(cdsmg_b, [0.0, 0.1], np.zeros((2, 4)), block=0)


def test_inconsistent_motor_angles_are_reported(cdsmg_b):
    t = np.array([0.0, 0.1])
    th = np.array([[0.0, 0, 0, 0], [200.0, -200.0, 300.0, -300.0]])
    rec = reconstruct_trajectory(cdsmg_b, t, th)
    assert rec.success[0] and not rec.success[1]
    assert rec.summary()["first_failure_time"] == 0.1


def test_figures(tmp_path, profile_b):
    pytest.importorskip("matplotlib")
    from cablekit.trajectory.plot import FIGURES, plot_profile

    figs = plot_profile(profile_b, directory=tmp_path)
    # The CDSMG has a pulley and a fixed orientation: every figure but the orientation's.
    assert set(figs) == set(FIGURES) - {"orientation"}
    for name in figs:
        assert (tmp_path / f"{name}.png").stat().st_size > 1000
    ax = figs["tensions"].axes[0]
    levels = {line.get_ydata()[0] for line in ax.lines if line.get_linestyle() == "--"}
    assert levels == {1.0, 150.0}
