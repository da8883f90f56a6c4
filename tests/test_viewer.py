"""The scene model (no browser) and its plotly rendering."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cablekit as ck
from cablekit.cli import main
from cablekit.errors import InputError, ShapeError
from cablekit.spatial import rotation_from_rpy
from cablekit.trajectory import reference_trajectory
from cablekit.viewer import build_scene, trajectory_samples, workspace_samples, write_html
from cablekit.viewer.catenary import CATENARY_POINTS
from cablekit.viewer.inputs import read_trajectory, read_workspace
from cablekit.viewer.scene import WRAP_POINTS, box_corners, pointer_length

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# Design page section 8: arrangement b, home pose, gamma_e = +0.5 N m.
SELF_CHECK_TENSIONS = np.array([6.26, 18.76, 27.14, 18.12, 14.21, 19.14, 20.11])

EXPECTED_NODES = {
    "frame",
    "exit_points",
    "cables",
    "anchors",
    "platform",
    "platform_edges",
    "pulley",
    "alpha_pointer",
    "alpha_arc",
}


def _pieces(points):
    """Split a NaN-separated polyline into its pieces."""
    out, cur = [], []
    for row in points:
        if np.isnan(row).any():
            out.append(np.array(cur))
            cur = []
        else:
            cur.append(row)
    if cur:
        out.append(np.array(cur))
    return out


def test_home_scene_nodes_and_cables(cdsmg_b):
    scene = build_scene(cdsmg_b, gamma=0.5)
    assert set(scene.names) == EXPECTED_NODES
    assert scene.n_frames == 1 and not scene.animated
    cables = scene.node("cables")
    assert cables.points.shape == (3 * 7, 3) and not cables.dynamic
    pieces = _pieces(cables.points)
    assert len(pieces) == 7
    home = cdsmg_b.home_position
    for i, seg in enumerate(pieces):
        np.testing.assert_allclose(seg[0], cdsmg_b.exit_points[i])
        np.testing.assert_allclose(seg[1], home + cdsmg_b.anchors[i])
    # Colour values are the statically balancing tensions: the design's self-check.
    np.testing.assert_allclose(scene.tensions[0], SELF_CHECK_TENSIONS, atol=0.01)
    np.testing.assert_allclose(cables.values[0::3], SELF_CHECK_TENSIONS, atol=0.01)
    lo, hi = cables.value_range
    assert lo == 1.0 and SELF_CHECK_TENSIONS.max() <= hi <= 150.0
    assert cables.value_label == "tension (N)"
    np.testing.assert_allclose(scene.node("exit_points").points, cdsmg_b.exit_points)
    assert scene.node("exit_points").labels[0] == "A1"
    assert scene.tension_status.tolist() == ["ok"]


def test_frame_box_matches_frame_bounds(cdsmg_b):
    pts = build_scene(cdsmg_b).node("frame").points
    finite = pts[~np.isnan(pts).any(axis=1)]
    np.testing.assert_allclose(finite.min(0), cdsmg_b.frame_bounds[:, 0])
    np.testing.assert_allclose(finite.max(0), cdsmg_b.frame_bounds[:, 1])
    assert len(_pieces(pts)) == 12  # twelve edges


@settings(max_examples=30, deadline=None, derandomize=True)
@given(
    rpy=st.tuples(*[st.floats(-0.3, 0.3)] * 3),
    pos=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(0.5, 2.5)),
)
def test_platform_box_follows_pose(cdsmg_b, rpy, pos):
    R = rotation_from_rpy(np.array(rpy))
    p = np.array(pos)
    scene = build_scene(cdsmg_b, p, rotation=R, tensions=np.full(7, 10.0))
    corners = scene.node("platform").points
    assert corners.shape == (8, 3)
    np.testing.assert_allclose(corners.mean(axis=0), p, atol=1e-12)
    # In the platform frame the corners are the box's +-size/2.
    local = (corners - p) @ R
    np.testing.assert_allclose(np.abs(local), np.broadcast_to(cdsmg_b.box_size / 2, (8, 3)))
    np.testing.assert_allclose(scene.node("anchors").points, p + cdsmg_b.anchors @ R.T)
    assert scene.tension_status.tolist() == ["given"]


@settings(max_examples=40, deadline=None, derandomize=True)
@given(alpha=st.floats(-7.0, 7.0))
def test_alpha_pointer_and_arc_show_alpha(cdsmg_b, alpha):
    p = np.array([0.3, -0.2, 1.4])
    scene = build_scene(cdsmg_b, p, alpha=alpha, tensions=np.full(7, 10.0))
    c = p + cdsmg_b.pulley.center
    ptr = scene.node("alpha_pointer").points
    np.testing.assert_allclose(ptr[0], c)
    d = ptr[1] - c
    assert np.isclose(np.linalg.norm(d), pointer_length(cdsmg_b))
    assert abs(d[2]) < 1e-12  # in the pulley plane (axis z1)
    # Counter-clockwise about z1 from x1 (design section 2).
    np.testing.assert_allclose(
        [d[0], d[1]], pointer_length(cdsmg_b) * np.array([np.cos(alpha), np.sin(alpha)]), atol=1e-12
    )
    # The arrow head: two barbs from the tip, a quarter of the length back along the shaft,
    # 30 deg either side of it, in the pulley plane.
    assert ptr.shape == (6, 3) and np.isnan(ptr[2]).all()
    np.testing.assert_allclose(ptr[4], ptr[1])
    u = d / np.linalg.norm(d)
    for barb in (ptr[3], ptr[5]):
        b = barb - ptr[1]
        assert np.isclose(np.linalg.norm(b), 0.25 * pointer_length(cdsmg_b))
        assert np.isclose(b @ u, -np.cos(np.pi / 6) * np.linalg.norm(b))
        assert abs(b[2]) < 1e-12
    side = np.cross([0.0, 0.0, 1.0], u)
    assert (ptr[3] - ptr[1]) @ side > 0 > (ptr[5] - ptr[1]) @ side
    arc = scene.node("alpha_arc").points
    r = 0.7 * pointer_length(cdsmg_b)
    np.testing.assert_allclose(arc[0] - c, [r, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(arc[-1] - c, 0.7 * d, atol=1e-12)
    # The arc sweeps the signed angle alpha: its unwrapped polar angle ends at alpha.
    ang = np.unwrap(np.arctan2(arc[:, 1] - c[1], arc[:, 0] - c[0]))
    assert np.isclose(ang[-1], alpha, atol=1e-9)
    rim = scene.node("pulley").points
    np.testing.assert_allclose(np.linalg.norm(rim - c, axis=1), cdsmg_b.pulley.radius)


def test_animated_scene_resampled(cdsmg_b):
    T = 1000
    t = np.linspace(0.0, 20.0, T)
    p = np.stack([0.5 * np.sin(t / 3), 0.4 * np.cos(t / 3), 1.2 + 0.1 * t / 20], axis=-1)
    scene = build_scene(cdsmg_b, p, alpha=t / 3, times=t, max_frames=120)
    assert scene.n_frames == 120
    np.testing.assert_allclose(scene.times[[0, -1]], [0.0, 20.0])
    assert np.all(np.diff(scene.times) > 0)
    cables = scene.node("cables")
    assert cables.dynamic and cables.points.shape == (120, 21, 3)
    assert cables.values.shape == (120, 21)
    assert not scene.node("frame").dynamic and not scene.node("exit_points").dynamic
    assert "path" in scene and scene.node("path").points.shape == (120, 3)
    # Each frame's platform is centred on that frame's position.
    np.testing.assert_allclose(scene.node("platform").points.mean(axis=1), scene.position)
    k = 57
    np.testing.assert_allclose(
        scene.tensions[k], ck.solve_tensions(cdsmg_b, scene.position[k]).tensions
    )
    assert scene.notes and "1000 poses" in scene.notes[0]


def test_reference_trajectory_samples():
    t, p, a = trajectory_samples(reference_trajectory(), max_frames=281)
    assert len(t) == 281 and np.isclose(t[0], 0.0) and np.isclose(t[-1], 70.0)
    # Design section 9: starts at P0, ends at P2; alpha reaches +2 pi at the end of segment 6.
    np.testing.assert_allclose(p[0], [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(p[-1], [0.4, 0.4, 1.4], atol=1e-12)
    np.testing.assert_allclose(a[np.argmin(np.abs(t - 60.0))], 2 * np.pi, atol=1e-9)
    # A dense sampled mapping is resampled to at most max_frames frames.
    tt = np.linspace(0, 1, 5000)
    t2, p2, a2 = trajectory_samples({"t": tt, "position": np.zeros((5000, 3))}, max_frames=50)
    assert len(t2) == 50 and np.all(a2 == 0)


def test_workspace_cloud_keeps_feasible_points_with_margins(cdsmg_b, rng):
    x, y, z = np.linspace(-1, 1, 5), np.linspace(-1, 1, 4), np.linspace(0.5, 2, 3)
    margin = rng.normal(size=(5, 4, 3))
    mask = margin > 0
    ws = {"x": x, "y": y, "z": z, "mask": mask, "margin": margin}
    pts, m = workspace_samples(ws)
    assert len(pts) == mask.sum()
    i, j, k = np.nonzero(mask)
    np.testing.assert_allclose(pts, np.stack([x[i], y[j], z[k]], axis=-1))
    np.testing.assert_allclose(m, margin[mask])
    scene = build_scene(cdsmg_b, workspace=ws)
    node = scene.node("workspace")
    np.testing.assert_allclose(node.values, margin[mask])
    assert node.value_range == (margin[mask].min(), margin[mask].max())
    thin, _ = workspace_samples(ws, max_points=10)
    assert 5 <= len(thin) <= 10
    empty = build_scene(cdsmg_b, workspace=dict(ws, mask=np.zeros_like(mask)))
    assert "workspace" not in empty and any("no feasible" in n for n in empty.notes)


def test_bad_inputs_name_the_argument(cdsmg_b):
    with pytest.raises(ShapeError, match=r"position: expected shape \(3,\) or \(T, 3\)"):
        build_scene(cdsmg_b, np.zeros((4, 2)))
    with pytest.raises(ShapeError, match="tensions: expected shape"):
        build_scene(cdsmg_b, tensions=np.zeros(3))
    with pytest.raises(ShapeError, match="rotation"):
        build_scene(cdsmg_b, np.zeros((2, 3)), rotation=np.eye(2))
    with pytest.raises(InputError, match="finite"):
        build_scene(cdsmg_b, [np.nan, 0, 1])
    with pytest.raises(ShapeError, match="mask: expected shape"):
        workspace_samples({"x": [0, 1], "y": [0], "z": [0], "mask": np.ones((3, 1, 1))})
    with pytest.raises(InputError, match="max_frames"):
        trajectory_samples(reference_trajectory(), max_frames=1)
    with pytest.raises(InputError, match="robot: expected a cablekit Robot"):
        build_scene("cdsmg-b")


def test_frames_without_balancing_tensions_are_noted(cdsmg_b):
    # A pulley moment of 5 N m drives branch 1 below zero at home (the closed-form solve of
    # the design's self-check scales with gamma), and a pose on a corner of the frame, next
    # to the exit points, makes W singular.
    scene = build_scene(cdsmg_b, gamma=5.0)
    assert scene.tension_status.tolist() == ["out-of-bounds"]
    assert scene.tensions[0].min() < cdsmg_b.tension_limits[0, 0]
    assert any("1 of 1 frames have no tensions within the limits" in n for n in scene.notes)
    corner = cdsmg_b.frame_bounds[:, 1] - 0.1
    scene = build_scene(cdsmg_b, np.stack([cdsmg_b.home_position, corner]), alpha=[0, 0])
    assert scene.tension_status.tolist() == ["ok", "singular"]
    assert any(n.endswith("1 singular") for n in scene.notes)
    ok = build_scene(cdsmg_b, gamma=0.5)
    assert not any("no tensions" in n for n in ok.notes)


def test_scene_to_dict_is_json(cdsmg_a):
    scene = build_scene(cdsmg_a, np.array([[0, 0, 1.0], [0.2, 0, 1.2]]), alpha=[0, 1])
    d = scene.to_dict()
    text = json.dumps(d, allow_nan=False)
    assert '"cables"' in text and d["robot"] == "cdsmg-a"
    assert len(d["nodes"][2]["points"]) == 2  # cables: two frames


def test_box_corners_shape_and_extent():
    c = box_corners([2.0, 4.0, 6.0], np.zeros((5, 3)), np.broadcast_to(np.eye(3), (5, 3, 3)))
    assert c.shape == (5, 8, 3)
    np.testing.assert_allclose(c[0].max(axis=0), [1, 2, 3])


# ---------------------------------------------------------------------------- rendering
def test_figure_has_frames_play_pause_and_slider(cdsmg_b):
    from cablekit.viewer.render import scene_figure

    t, p, a = trajectory_samples(reference_trajectory(), max_frames=40)
    scene = build_scene(cdsmg_b, p, alpha=a, times=t)
    fig = scene_figure(scene)
    assert len(fig.data) == len(scene.nodes)
    assert len(fig.frames) == 40
    labels = [b.label for b in fig.layout.updatemenus[0].buttons]
    assert labels == ["Play", "Pause"]
    assert len(fig.layout.sliders[0].steps) == 40
    dyn = [i for i, n in enumerate(scene.nodes) if n.dynamic]
    assert list(fig.frames[5].traces) == dyn
    ci = scene.names.index("cables")
    k = dyn.index(ci)
    np.testing.assert_allclose(
        np.asarray(fig.frames[5].data[k].x, dtype=float),
        np.round(scene.node("cables").points[5, :, 0], 5),
    )


def test_html_is_self_contained(cdsmg_b, tmp_path):
    scene = build_scene(cdsmg_b)
    out = write_html(scene, tmp_path / "v.html")
    text = out.read_text()
    assert text.lstrip().lower().startswith("<!doctype html>")
    assert "alpha = 0.0 deg" in text  # the scene's notes are shown beside the view
    assert 'id="cablekit-view"' in text
    assert '<script src="http' not in text  # plotly.js embedded, no network
    assert len(text) > 1_000_000
    assert not list(tmp_path.glob(".*part"))


# ---------------------------------------------------------------------------- inputs and CLI
def test_read_trajectory_csv(tmp_path):
    f = tmp_path / "traj.csv"
    f.write_text("t,x,y,z,alpha,vx\n0,0,0,1,0,0\n1,0.1,0,1,0.5,0\n2,0.2,0,1,1.0,0\n")
    d = read_trajectory(f)
    np.testing.assert_allclose(d["position"][:, 0], [0, 0.1, 0.2])
    np.testing.assert_allclose(d["alpha"], [0, 0.5, 1.0])
    f.write_text("t,x,y\n0,0,0\n1,0,0\n")
    with pytest.raises(InputError, match=r"missing column\(s\) \['z'\]"):
        read_trajectory(f)
    f.write_text("t,x,y,z\n0,0,0,1\n0,0,0,1\n")
    with pytest.raises(InputError, match="increasing"):
        read_trajectory(f)


def test_read_workspace_npz(tmp_path):
    f = tmp_path / "ws.npz"
    np.savez(f, x=np.arange(2.0), y=np.arange(3.0), z=np.arange(4.0), mask=np.ones((2, 3, 4)))
    assert set(read_workspace(f)) == {"x", "y", "z", "mask"}
    np.savez(f, x=np.arange(2.0))
    with pytest.raises(InputError, match="missing array"):
        read_workspace(f)
    f.write_bytes(b"not a zip")
    with pytest.raises(InputError, match="--workspace: .*: not a cablekit workspace file"):
        read_workspace(f)
    with pytest.raises(InputError, match="--workspace: no such file"):
        read_workspace(tmp_path / "nope.nc")
    (tmp_path / "ws.txt").write_text("x")
    with pytest.raises(InputError, match=r"expected a saved workspace \(\.nc, \.zarr, \.npz\)"):
        read_workspace(tmp_path / "ws.txt")
    (tmp_path / "bad.nc").write_text("not netcdf")
    with pytest.raises(InputError, match="--workspace: .*bad.nc: not a cablekit workspace file"):
        read_workspace(tmp_path / "bad.nc")


def test_saved_workspace_is_shown_by_its_margins(cdsmg_b, tmp_path, capsys):
    # A workspace saved by the workspace module (NetCDF) round-trips into the view: the cloud
    # is the feasible grid points with their capacity margins.
    from cablekit.workspace import evaluate_workspace

    res = evaluate_workspace(cdsmg_b, step=0.4, progress=False)
    path = res.save(tmp_path / "ws.nc")
    scene = build_scene(cdsmg_b, workspace=read_workspace(path))
    node = scene.node("workspace")
    mask = np.asarray(res.mask, bool)
    assert len(node.points) == mask.sum() > 0
    np.testing.assert_allclose(np.sort(node.values), np.sort(np.asarray(res.margin)[mask]))
    out = tmp_path / "v.html"
    assert main(["view", "cdsmg-b", "--workspace", str(path), "-o", str(out)]) == 0
    assert out.is_file() and "computed for" not in capsys.readouterr().out
    # The view written just before is cablekit's: --force replaces it.
    assert main(["view", "cdsmg-c", "--workspace", str(path), "-o", str(out)]) == 1
    assert "pass --force" in capsys.readouterr().err
    assert main(["view", "cdsmg-c", "--workspace", str(path), "-o", str(out), "--force"]) == 0
    assert "the workspace was computed for cdsmg-b, not cdsmg-c" in capsys.readouterr().out


def test_cli_view(tmp_path, capsys):
    out = tmp_path / "v.html"
    assert main(["view", "cdsmg-b", "--out", str(out)]) == 0
    assert out.exists() and "still" in capsys.readouterr().out
    f = tmp_path / "traj.csv"
    f.write_text("t,x,y,z,alpha\n0,0,0,1,0\n1,0.1,0,1.1,0.5\n2,0.2,0,1.2,1.0\n")
    ws = tmp_path / "ws.npz"
    np.savez(
        ws,
        x=np.linspace(-1, 1, 3),
        y=np.linspace(-1, 1, 3),
        z=np.linspace(0.5, 2, 3),
        mask=np.ones((3, 3, 3), bool),
        margin=np.ones((3, 3, 3)),
    )
    out2 = tmp_path / "t.html"
    rc = main(["view", "cdsmg-a", "--trajectory", str(f), "--workspace", str(ws), "-o", str(out2)])
    assert rc == 0 and "3 frames" in capsys.readouterr().out
    assert main(["view", "cdsmg-b", "--reference", "--trajectory", str(f)]) == 1
    assert "give one of" in capsys.readouterr().err
    wp = tmp_path / "wp.csv"
    wp.write_text("t,x,y,z,alpha\n0,0,0,1.2,0\n2,0.3,0,1.2,1.0\n4,0.3,0.3,1.4,0\n")
    out3 = tmp_path / "w.html"
    assert main(["view", "cdsmg-b", "--waypoints", str(wp), "--frames", "50", "-o", str(out3)]) == 0
    assert "50 frames" in capsys.readouterr().out
    yml = tmp_path / "t.yaml"
    yml.write_text("x: 1\n")
    assert main(["view", "cdsmg-b", "--trajectory", str(yml)]) == 1
    assert "--waypoints" in capsys.readouterr().err
    assert main(["view", "cdsmg-b", "--trajectory", str(tmp_path / "nope.csv")]) == 1
    assert "no such file" in capsys.readouterr().err
    assert main(["view", "no-such-robot"]) == 1
    capsys.readouterr()
    for args, msg in (
        (["--reference", "--frames", "1"], "--frames: expected an integer >= 2, got 1"),
        (["--workspace", str(tmp_path / "nope.nc")], "--workspace: no such file"),
        (["--waypoints", str(tmp_path / "nope.csv")], "--waypoints: no such file"),
        (["--gamma", "nan"], "gamma: expected a finite number"),
    ):
        assert main(["view", "cdsmg-b", *args, "-o", str(tmp_path / "x.html")]) == 1
        err = capsys.readouterr().err
        assert msg in err and "Traceback" not in err
    assert not (tmp_path / "x.html").exists()
    (tmp_path / "afile").write_text("x")
    for target, msg in (
        (tmp_path, "is a folder with"),
        (tmp_path / "afile" / "v.html", "afile is a regular file (1 byte), not a folder"),
    ):
        assert main(["view", "cdsmg-b", "-o", str(target)]) == 1
        err = capsys.readouterr().err
        assert "--out: " in err and msg in err and "Traceback" not in err


@pytest.mark.parametrize(
    "name",
    ck.builtin_names() + sorted(str(p) for p in (EXAMPLES / "robots").glob("*.yaml")),
)
def test_every_robot_has_a_view(name, tmp_path):
    robot = ck.load_robot(name)
    scene = build_scene(robot, np.stack([robot.home_position] * 3), alpha=[0.0, 0.5, 1.0])
    assert {"frame", "exit_points", "cables", "anchors"} <= set(scene.names)
    # Two vertices and a separator per cable; over exit pulleys, the wrap's points too; a
    # sagging cable (ipanema-8's file asks for catenaries) its curve's points.
    per = WRAP_POINTS + 3 if robot.has_exit_pulleys else 3
    if robot.cable_model == "catenary":
        per = CATENARY_POINTS + 1 + (WRAP_POINTS if robot.has_exit_pulleys else 0)
    assert scene.node("cables").points.shape == (3, per * robot.n_cables, 3)
    assert ("exit_pulleys" in scene) == robot.has_exit_pulleys
    assert ("alpha_pointer" in scene) == (robot.pulley is not None)
    write_html(scene, tmp_path / "v.html")


def test_recorded_run_draws_its_orientation_and_tensions(cdsmg_a, tmp_path, capsys):
    # A table like the simulation's timeseries.csv: pose with roll, pitch, yaw and tensions.
    T = 400
    t = np.linspace(0.0, 4.0, T)
    rpy = np.stack([0.05 * np.sin(t), 0.1 * np.sin(2 * t), 0.02 * t], axis=-1)
    tens = 10.0 + np.arange(5)[None, :] + t[:, None]
    cols = {"t": t, "x": 0.1 * t, "y": 0 * t, "z": 1.2 + 0 * t, "roll": rpy[:, 0]}
    cols.update(pitch=rpy[:, 1], yaw=rpy[:, 2], alpha=0.2 * t)
    cols.update({f"tension_{c}": tens[:, i] for i, c in enumerate(cdsmg_a.cable_names)})
    cols["slack_1"] = 0 * t
    f = tmp_path / "timeseries.csv"
    f.write_text(
        ",".join(cols)
        + "\n"
        + "\n".join(",".join(f"{v:.12g}" for v in row) for row in zip(*cols.values(), strict=True))
    )
    run = read_trajectory(f, cdsmg_a)
    np.testing.assert_allclose(run["rotation"], rotation_from_rpy(rpy), atol=1e-10)
    np.testing.assert_allclose(run["tensions"], tens)
    from cablekit.viewer import write_view

    scene = write_view(cdsmg_a, tmp_path / "v.html", trajectory=run, max_frames=50)
    assert scene.n_frames == 50 and set(scene.tension_status) == {"given"}
    k = 17
    i = int(np.argmin(np.abs(t - scene.times[k])))
    assert np.isclose(t[i], scene.times[k])  # frames are samples, not interpolations
    np.testing.assert_allclose(scene.tensions[k], tens[i])
    local = (scene.node("platform").points[k] - scene.position[k]) @ rotation_from_rpy(rpy[i])
    np.testing.assert_allclose(np.abs(local), np.broadcast_to(cdsmg_a.box_size / 2, (8, 3)))
    args = ["--trajectory", str(f), "--frames", "20"]
    assert main(["view", "cdsmg-a", *args, "-o", str(tmp_path / "c.html")]) == 0
    # A table written for another robot: its tensions are not drawn on this robot's cables.
    other = read_trajectory(f, ck.load_robot("cdsmg-b"))
    assert "tensions" not in other and "do not name the cables of cdsmg-b" in other["notes"][0]
    assert run["notes"] == []
    assert main(["view", "cdsmg-b", *args, "-o", str(tmp_path / "d.html")]) == 0
    assert "tensions are solved instead" in capsys.readouterr().out
    f.write_text("t,x,y,z,roll\n0,0,0,1,0\n1,0,0,1,0\n")
    with pytest.raises(InputError, match="roll, pitch, yaw"):
        read_trajectory(f)


# ---------------------------------------------------------------------------- sagging cables
def _ipanema():
    return ck.load_robot(EXAMPLES / "robots" / "ipanema-8.yaml")


def test_catenary_cables_are_drawn_as_their_curves():
    from cablekit.kernels.catenary import catenary_sag

    robot = _ipanema()  # statics: {cable_model: catenary}
    P = np.array([robot.home_position, [3.0, 1.5, 2.0]])
    R = rotation_from_rpy(np.array([[0.0, 0.0, 0.0], [0.05, -0.03, 0.1]]))
    scene = build_scene(robot, P, rotation=R, times=[0.0, 1.0])
    node = scene.node("cables")
    n = CATENARY_POINTS
    assert node.points.shape == (2, 8 * (n + 1), 3) and node.hover.shape == (2, 8 * (n + 1))
    st = ck.cable_statics(robot, P, rotation=R)
    np.testing.assert_allclose(scene.tensions, st.tensions)
    w = robot.linear_density * 9.81
    sag, _ = catenary_sag(
        st.horizontal_forces, st.vertical_forces, st.unstretched_lengths, w, robot.stiffness
    )
    assert sag.min() > 5e-3  # centimetres on this robot
    B = P[:, None, :] + np.einsum("tij,mj->tmi", R, robot.anchors)
    for k in range(2):
        for i, piece in enumerate(_pieces(node.points[k])):
            A = robot.exit_points[i]
            assert piece.shape == (n, 3)
            np.testing.assert_allclose(piece[0], A, atol=1e-12)
            np.testing.assert_allclose(piece[-1], B[k, i], atol=1e-9)  # the spans close
            # In the vertical plane through A and B ...
            d = B[k, i] - A
            normal = np.cross(d, [0.0, 0.0, 1.0])
            np.testing.assert_allclose((piece - A) @ normal, 0.0, atol=1e-9)
            # ... below the chord by the catenary's sag at its deepest vertex (the curve's
            # vertices are 1/40 of the cable apart: the deepest one is within 1e-3 of it).
            h = np.hypot(*d[:2])
            below = d[2] / h * np.hypot(*(piece - A)[:, :2].T) - (piece - A)[:, 2]
            assert below.max() <= sag[k, i] + 1e-12
            assert below.max() >= sag[k, i] * (1 - 1e-3)
            text = node.hover[k, i * (n + 1)]
            assert text.startswith(f"cable {robot.cable_names[i]}: ")
            assert f"sag {1e3 * sag[k, i]:.1f} mm" in text
        # The colour is the tension along the cable: the exit end's and the anchor's.
        v = node.values[k].reshape(8, n + 1)
        np.testing.assert_allclose(v[:, 0], st.exit_tensions[k], rtol=1e-9)
        np.testing.assert_allclose(v[:, n - 1], st.tensions[k], rtol=1e-9)
    assert any("sag up to" in note for note in scene.notes)


def test_catenary_sag_against_a_dense_curve():
    from cablekit.kernels.catenary import catenary_sag, catenary_shape, catenary_spans

    H = np.array([60.0, 5.0, 300.0, 40.0])
    V = np.array([20.0, -3.0, 150.0, 45.0])
    L0, w, EA = 12.0, 0.63, 1e6
    sag, s = catenary_sag(H, V, L0, w, EA)
    ss, x, z = catenary_shape(H, V, L0, w, EA, n=200_001)
    xb, zb = catenary_spans(H, V, L0, w, EA)
    dense = zb[:, None] / xb[:, None] * x - z
    np.testing.assert_allclose(sag, dense.max(axis=1), rtol=1e-9)
    np.testing.assert_allclose(s, ss[np.arange(4), dense.argmax(axis=1)], atol=1e-4)
    assert (catenary_sag(H, V, L0, 0.0, EA)[0] == 0).all()  # weightless: straight


def test_catenary_view_html_and_cli(tmp_path, capsys):
    from cablekit.viewer.render import scene_figure

    robot = _ipanema()
    scene = build_scene(robot)
    fig = scene_figure(scene)
    k = scene.names.index("cables")
    assert len(fig.data[k].x) == 8 * (CATENARY_POINTS + 1)
    assert fig.data[k].text[0] == scene.node("cables").hover[0]
    path = str(EXAMPLES / "robots" / "ipanema-8.yaml")
    out = tmp_path / "v.html"
    assert main(["view", path, "-o", str(out)]) == 0
    text = out.read_text()
    assert "sag " in text and "catenary cables: sag up to" in capsys.readouterr().out
    # Straight on request: two vertices per cable, no sag.
    out2 = tmp_path / "s.html"
    assert main(["view", path, "--cable-model", "straight", "-o", str(out2)]) == 0
    assert "sag up to" not in capsys.readouterr().out
    straight = build_scene(robot, cable_model="straight")
    assert straight.node("cables").points.shape == (24, 3)
    assert straight.node("cables").hover is None
    # A straight robot asked for catenaries draws them (its cables given a weight).
    heavy = ck.load_robot("cdsmg-b").replace(linear_density=np.full(7, 0.05))
    assert build_scene(heavy, cable_model="catenary").node("cables").points.shape == (
        7 * (CATENARY_POINTS + 1),
        3,
    )
    assert main(["view", "cdsmg-b", "--cable-model", "bent", "-o", str(tmp_path / "x.html")]) == 1
    assert "cable_model" in capsys.readouterr().err


def test_catenary_cables_over_exit_pulleys():
    # The wrap from the exit point over the wheel, then the free catenary from the tangent
    # point to the anchor, in the vertical plane through them, below its chord by its sag.
    from cablekit.kernels.catenary import catenary_sag
    from cablekit.kernels.catenary_pulley import solve_routed_catenary

    robot = ck.load_robot(EXAMPLES / "robots" / "ipanema-8-pulleys.yaml")
    assert robot.cable_model == "catenary" and robot.has_exit_pulleys
    P = np.array([robot.home_position, robot.home_position + [1.5, -1.0, 0.4]])
    scene = build_scene(robot, P, times=[0.0, 1.0])
    node = scene.node("cables")
    n, k = CATENARY_POINTS, WRAP_POINTS
    assert node.points.shape == (2, 8 * (n + k + 1), 3)
    st = ck.cable_statics(robot, P)
    np.testing.assert_allclose(scene.tensions, st.tensions)
    B = P[:, None, :] + robot.anchors
    rc = solve_routed_catenary(
        B,
        robot.exit_points,
        robot.exit_pulley_axis,
        robot.exit_pulley_radius,
        np.array([0.0, 0.0, 1.0]),
        st.tensions,
        np.full((2, 8), 0.064 * 9.81),
        np.broadcast_to(robot.stiffness, (2, 8)),
    )
    f = rc.free
    sag, _ = catenary_sag(f.H, f.V, f.L0, 0.064 * 9.81, robot.stiffness)
    r = robot.exit_pulley_radius
    for t in range(2):
        for i, piece in enumerate(_pieces(node.points[t])):
            T = rc.tangent_points[t, i]
            np.testing.assert_allclose(piece[0], robot.exit_points[i], atol=1e-12)
            np.testing.assert_allclose(piece[k], T, atol=1e-12)
            np.testing.assert_allclose(piece[-1], B[t, i], atol=1e-8)
            # The wrap stays on the wheel: r from its centre.
            C = robot.exit_points[i] + r[i] * rc.swivel_direction[t, i]
            np.testing.assert_allclose(np.linalg.norm(piece[: k + 1] - C, axis=1), r[i])
            free = piece[k:] - T
            d = B[t, i] - T
            np.testing.assert_allclose(free @ np.cross(d, [0.0, 0.0, 1.0]), 0.0, atol=1e-9)
            below = d[2] / np.hypot(*d[:2]) * np.hypot(*free[:, :2].T) - free[:, 2]
            assert sag[t, i] * (1 - 1e-3) <= below.max() <= sag[t, i] + 1e-12
            assert f"sag {1e3 * sag[t, i]:.1f} mm" in node.hover[t, i * (n + k + 1)]
    assert scene.node("exit_pulleys").points.shape == (2, 8 * (4 * k + 2), 3)


def test_catenary_view_of_a_recorded_run_uses_its_tensions():
    robot = _ipanema()
    P = np.array([robot.home_position, [1.0, 0.5, 2.2]])
    tau = np.array([[300.0] * 4 + [60.0] * 4, [250.0] * 4 + [80.0] * 4])
    scene = build_scene(robot, P, times=[0.0, 0.5], tensions=tau)
    ik = ck.sag_inverse_kinematics(robot, P, tensions=tau)
    n = CATENARY_POINTS
    v = scene.node("cables").values.reshape(2, 8, n + 1)
    np.testing.assert_allclose(v[..., n - 1], tau, rtol=1e-9)
    np.testing.assert_allclose(v[..., 0], ik.exit_tensions, rtol=1e-9)
    assert (scene.tension_status == "given").all()
