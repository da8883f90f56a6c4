"""Orientation options beyond ik/statics: the workspace's fixed orientation (--quaternion,
--rotation, --euler, --degrees, an --orientations file in any form), fk's output in the
convention asked for, and `workspace compare` / `workspace --positions` on lists of points
and point grids (with the per-point table of --out).

Rotations are built here from elementary rotations and the quaternion formula, not by the
code under test.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

import cablekit as ck
from cablekit.cli import main
from cablekit.workspace import evaluate_points, evaluate_workspace
from cablekit.workspace.compare import compare_workspaces

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"
S8 = str(EXAMPLES / "spatial-8.yaml")
P4 = str(EXAMPLES / "planar-body-4.yaml")


def Rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def Ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def from_quaternion(w, x, y, z):
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *args):
    code, out, err = run(capsys, *args, "--json")
    assert code == 0, err
    return json.loads(out)


def one_line_error(capsys, *args, match):
    code, out, err = run(capsys, *args)
    lines = err.strip().splitlines()
    assert code == 1 and len(lines) == 1, err
    assert match in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def s8():
    return ck.load_robot(S8)


@pytest.fixture()
def points_file(tmp_path):
    path = tmp_path / "p.csv"
    rng = np.random.default_rng(3)
    P = rng.uniform([-1.4, -1.0, 0.6], [1.4, 1.0, 2.4], (40, 3))
    path.write_text("x,y,z\n" + "".join(f"{a!r},{b!r},{c!r}\n" for a, b, c in P.tolist()))
    return path, P


# --------------------------------------------------------------------------- workspace
# A turn of 0.3 rad about z, then 0.1 about y, then -0.2 about x, in every form.
ANGLES = (-0.2, 0.1, 0.3)  # roll, pitch, yaw
R_TURN = Rz(0.3) @ Ry(0.1) @ Rx(-0.2)


def _quaternion(R):
    w = 0.5 * np.sqrt(1 + np.trace(R))
    return (
        w,
        (R[2, 1] - R[1, 2]) / (4 * w),
        (R[0, 2] - R[2, 0]) / (4 * w),
        (R[1, 0] - R[0, 1]) / (4 * w),
    )


FORMS = {
    "rpy": ["--rpy", *ANGLES],
    "degrees": ["--rpy", *np.degrees(ANGLES), "--degrees"],
    "intrinsic ZYX": ["--euler", "ZYX", "--rpy", 0.3, 0.1, -0.2],
    "quaternion": ["--quaternion", *_quaternion(R_TURN)],
    "rotation": ["--rotation", *R_TURN.ravel()],
}


@pytest.mark.parametrize("form", FORMS)
def test_workspace_fixed_orientation_in_every_form(capsys, s8, points_file, form):
    path, P = points_file
    np.testing.assert_allclose(from_quaternion(*_quaternion(R_TURN)), R_TURN, atol=1e-15)
    d = run_json(capsys, "workspace", S8, "--positions", path, *FORMS[form])
    ref = evaluate_points(s8, P, rotations=R_TURN[None])
    assert d["ok"] == ref.mask.tolist()
    np.testing.assert_allclose(d["settings"]["rotations"][0], R_TURN, atol=1e-12)
    # The turn matters here: some point changes side.
    assert ref.mask.tolist() != evaluate_points(s8, P).mask.tolist()
    # On a grid, the same as the API with the matrix.
    g = run_json(capsys, "workspace", S8, "--step", 0.5, *FORMS[form])
    assert g["feasible_count"] == evaluate_workspace(s8, step=0.5, rotation=R_TURN).feasible_count


def test_workspace_orientation_file_in_any_form(capsys, s8, points_file, tmp_path):
    path, P = points_file
    q = _quaternion(R_TURN)
    o = tmp_path / "o.csv"
    o.write_text("qw,qx,qy,qz\n1,0,0,0\n" + ",".join(repr(float(v)) for v in q) + "\n")
    d = run_json(capsys, "workspace", S8, "--positions", path, "--orientations", o)
    both = evaluate_points(s8, P, rotations=np.stack([np.eye(3), R_TURN]))
    assert d["ok"] == both.mask.tolist()
    e = tmp_path / "e.csv"
    e.write_text(
        "euler1,euler2,euler3\n0,0,0\n17.188733853924695,5.729577951308232,-11.459155902616464\n"
    )
    d2 = run_json(
        capsys, "workspace", S8, "--positions", path, "--orientations", e, "--euler", "ZYX",
        "--degrees",
    )  # fmt: skip
    assert d2["ok"] == both.mask.tolist()


def test_workspace_orientation_bad_input(capsys, tmp_path):
    one_line_error(
        capsys, "workspace", S8, "--quaternion", 1, 0, 0, 0, "--rpy", 0, 0, 0,
        match="give one orientation, not --rpy and --quaternion",
    )  # fmt: skip
    one_line_error(capsys, "workspace", S8, "--euler", "xyy", "--rpy", 0, 0, 0, match="--euler")
    one_line_error(capsys, "workspace", S8, "--rpy", 0, 0, 30, match="--degrees")
    one_line_error(capsys, "workspace", S8, "--quaternion", 0, 0, 0, 0, match="--quaternion")
    one_line_error(
        capsys, "workspace", "cdsmg-b", "--quaternion", 0.9, 0, 0, 0.43589, match="cdsmg-b"
    )
    o = tmp_path / "o.csv"
    o.write_text("roll,pitch,yaw\n0,nan,0\n")
    one_line_error(capsys, "workspace", S8, "--orientations", o, match="pitch")
    one_line_error(
        capsys, "workspace", S8, "--orientations", o, "--rpy", 0, 0, 0,
        match="--orientations: give --rpy or --orientations, not both",
    )  # fmt: skip
    o.write_text("x,y\n0,0\n")
    one_line_error(capsys, "workspace", S8, "--orientations", o, match="unknown column 'x'")


# --------------------------------------------------------------------------- fk
@pytest.fixture(scope="module")
def turned_motors(s8):
    ik = ck.inverse_kinematics(s8, [0.2, 0.1, 1.6], rotation=R_TURN)
    return [str(v) for v in ik.motor_angles]


def test_fk_json_carries_the_rotation_matrix(capsys, turned_motors):
    d = run_json(capsys, "fk", S8, "--motor-angles", *turned_motors)
    np.testing.assert_allclose(d["rotation"], R_TURN, atol=1e-9)
    np.testing.assert_allclose(d["rpy"], ANGLES, atol=1e-9)
    assert d["angle_unit"] == "rad"


def test_fk_prints_the_convention_asked_for(capsys, turned_motors):
    d = run_json(capsys, "fk", S8, "--motor-angles", *turned_motors, "--euler", "ZYX", "--degrees")
    a, b, c = np.radians(d["euler"])
    np.testing.assert_allclose(Rz(a) @ Ry(b) @ Rx(c), R_TURN, atol=1e-9)  # intrinsic z-y'-x''
    assert d["euler_sequence"] == "ZYX" and d["angle_unit"] == "deg" and "rpy" not in d
    d = run_json(capsys, "fk", S8, "--motor-angles", *turned_motors, "--euler", "zxz")
    a, b, c = d["euler"]
    np.testing.assert_allclose(Rz(c) @ Rx(b) @ Rz(a), R_TURN, atol=1e-9)  # extrinsic
    d = run_json(capsys, "fk", S8, "--motor-angles", *turned_motors, "--quaternion")
    np.testing.assert_allclose(from_quaternion(*d["quaternion"]), R_TURN, atol=1e-9)
    assert d["quaternion"][0] >= 0
    code, out, _ = run(capsys, "fk", S8, "--motor-angles", *turned_motors, "--rotation")
    assert code == 0
    rows = {ln.split()[0]: float(ln.split()[1]) for ln in out.splitlines() if ln[:1] == "r"}
    got = np.array([[rows[f"r{i}{j}"] for j in (1, 2, 3)] for i in (1, 2, 3)])
    np.testing.assert_allclose(got, R_TURN, atol=1e-5)
    code, out, _ = run(capsys, "fk", S8, "--motor-angles", *turned_motors, "--degrees")
    yaw = next(ln for ln in out.splitlines() if ln.startswith("yaw"))
    assert yaw.split()[-1] == "deg" and float(yaw.split()[1]) == pytest.approx(
        np.degrees(0.3), rel=1e-5
    )


def test_fk_csv_feeds_ik_in_each_form(capsys, tmp_path, s8, turned_motors):
    motors = tmp_path / "m.csv"
    motors.write_text(",".join(s8.motor_names) + "\n" + ",".join(turned_motors) + "\n")
    for extra, back in (
        ([], []),
        (["--euler", "ZYX", "--degrees"], ["--euler", "ZYX", "--degrees"]),
        (["--quaternion"], []),
        (["--rotation"], []),
    ):
        code, out, err = run(capsys, "fk", S8, "--poses", motors, "--csv", *extra)
        assert code == 0, err
        poses = tmp_path / "poses.csv"
        poses.write_text(out)
        header = next(csv.reader(out.splitlines()))
        assert "rotation" not in " ".join(header)
        d = run_json(capsys, "ik", S8, "--poses", poses, *back)
        np.testing.assert_allclose(
            [float(v) for v in d[0]["motor_angles"]], [float(v) for v in turned_motors], atol=1e-8
        )


def test_fk_orientation_bad_input(capsys, turned_motors):
    one_line_error(
        capsys, "fk", S8, "--motor-angles", *turned_motors, "--quaternion", "--rotation",
        match="give one orientation form, not --quaternion and --rotation",
    )  # fmt: skip
    one_line_error(
        capsys, "fk", S8, "--motor-angles", *turned_motors, "--quaternion", "--degrees",
        match="--degrees: --quaternion has no angles",
    )  # fmt: skip
    one_line_error(
        capsys, "fk", S8, "--motor-angles", *turned_motors, "--euler", "abc", match="--euler"
    )
    one_line_error(
        capsys, "fk", "cdsmg-b", "--motor-angles", 0, 0, 0, 0, "--quaternion",
        match="cdsmg-b has a fixed orientation",
    )  # fmt: skip


def test_fk_planar_robot_angle(capsys):
    robot = ck.load_robot(P4)
    ik = ck.inverse_kinematics(robot, [0.1, -0.05, 0.0], rotation=Rz(0.25))
    d = run_json(capsys, "fk", P4, "--motor-angles", *map(str, ik.motor_angles), "--quaternion")
    np.testing.assert_allclose(from_quaternion(*d["quaternion"]), Rz(0.25), atol=1e-9)


# --------------------------------------------------------------------------- compare, points
def test_compare_on_a_point_grid_and_a_list(capsys, points_file, tmp_path):
    path, P = points_file
    a, b = ck.load_robot("cdsmg-a"), ck.load_robot("cdsmg-b")
    figs = tmp_path / "figs"
    d = run_json(
        capsys, "workspace", "compare", "cdsmg-a", "cdsmg-b", "--points", 5, 4, 3,
        "--figures", figs,
    )  # fmt: skip
    assert len(d["figures"]) == 4 and all(Path(f).is_file() for f in d["figures"])
    rows = {(r["robot"], r["model"]): r for r in d["rows"] if r["available"]}
    for robot in (a, b):
        for model in robot.static_models:
            ref = evaluate_workspace(robot, model=model, points=(5, 4, 3))
            assert rows[(robot.name, model)]["volume_m3"] == pytest.approx(
                ref.summary()["volume_m3"]
            )
            assert rows[(robot.name, model)]["total_count"] == 60
    d = run_json(capsys, "workspace", "compare", S8, str(EXAMPLES / "spatial-12.yaml"),
                 "--positions", path, "--rpy", *ANGLES)  # fmt: skip
    for r in d["rows"]:
        robot = ck.load_robot(S8 if r["robot"] == "spatial-8" else EXAMPLES / "spatial-12.yaml")
        from cablekit.workspace import WorkspaceOptions

        ref = evaluate_points(
            robot, P, rotations=R_TURN[None], options=WorkspaceOptions(model=r["model"])
        )
        assert r["feasible_count"] == ref.feasible_count and r["total_count"] == len(P)
        assert r["volume_m3"] is None and r["home_feasible"] is None
        inside = P[ref.mask]
        np.testing.assert_allclose(
            r["extents"], np.stack([inside.min(0), inside.max(0)], -1), atol=1e-12
        )
    code, out, _ = run(capsys, "workspace", "compare", S8, "--positions", path)
    assert code == 0 and "n/a" in out and "40 positions" in out
    # No pulley torque range for a robot without an embedded pulley.
    assert "gamma" not in out
    code, out, _ = run(capsys, "workspace", "compare", "cdsmg-b", S8, "--positions", path)
    assert code == 0 and "gamma in [-0.5, 0.5] N m (cdsmg-b)," in out


def test_compare_positions_bad_input(capsys, points_file, tmp_path, s8):
    path, P = points_file
    one_line_error(
        capsys, "workspace", "compare", S8, "--positions", path, "--figures", tmp_path / "f",
        match="--figures: the comparison figures need a grid",
    )  # fmt: skip
    assert not (tmp_path / "f").exists()
    one_line_error(
        capsys, "workspace", "compare", S8, "--positions", path, "--step", 0.2,
        match="--positions: evaluates a list of points",
    )  # fmt: skip
    with pytest.raises(ck.InputError, match="positions: a list of points has no grid; step"):
        compare_workspaces([s8], positions=P, step=0.2)
    with pytest.raises(ck.InputError, match="positions"):
        compare_workspaces([s8], positions=np.full((2, 3), np.nan))


def test_positions_out_writes_a_table(capsys, points_file, tmp_path, s8):
    path, P = points_file
    out = tmp_path / "pts.csv"
    d = run_json(capsys, "workspace", S8, "--positions", path, "--out", out)
    assert d["out"] == str(out)
    ref = evaluate_points(s8, P)
    with out.open() as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0])[:5] == ["x", "y", "z", "inside", "reason"]
    np.testing.assert_array_equal([[float(r[c]) for c in "xyz"] for r in rows], P)
    assert [int(r["inside"]) for r in rows] == ref.mask.astype(int).tolist()
    assert [int(r["reason"]) for r in rows] == ref.reason.tolist()
    np.testing.assert_allclose([float(r["margin"]) for r in rows], ref.margin, rtol=1e-7)
    # Written earlier: refused without --force, replaced with it.
    one_line_error(
        capsys, "workspace", S8, "--positions", path, "--out", out, match="written earlier"
    )
    assert run(capsys, "workspace", S8, "--positions", path, "--out", out, "--force")[0] == 0
    # Anything else is never replaced, even with --force.
    notes = tmp_path / "notes.csv"
    notes.write_text("a,b\n1,2\n")
    one_line_error(
        capsys, "workspace", S8, "--positions", path, "--out", notes, "--force",
        match="cablekit replaces only its own outputs",
    )  # fmt: skip
    assert notes.read_text() == "a,b\n1,2\n"
    one_line_error(
        capsys, "workspace", S8, "--positions", path, "--out", tmp_path / "p.zarr",
        match="--out: the per-point results of --positions are a CSV table",
    )  # fmt: skip
    assert not (tmp_path / "p.zarr").exists()
    with pytest.raises(ck.InputError, match="expected a .csv file"):
        ref.save(tmp_path / "x.txt")
