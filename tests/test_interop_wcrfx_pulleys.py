"""Exit pulleys in WireX (WCRFX) files, both ways (docs/interop.md).

The reference for the import is WireX's own pulley kinematics, written out here from its
source, ``WireLib/Kinematics.cpp``, ``CKinematics::doInverseKinematicsPulleyEx``: with the
chain's base frame ``R_base`` (the ``<base>`` attributes ``a_jk = R_base[j-1, k-1]``,
``getOrientationMatrixAttrib``) and radius ``rp``::

    b = R_base^T (r + R p_i - a_i);  bxy = |b_xy|;  bz = b_z
    BM = sqrt((bxy - rp)^2 + bz^2)           (refused: BM < 2 rp or bxy < 1e-6)
    gamma = atan2(b_y, b_x);  lf = sqrt(bz^2 + (bxy - rp)^2 - rp^2)
    beta = acos(lf / BM) + acos(bz / BM);  l = beta rp + lf
    C = a_i + R_base Rz(gamma) ((rp, 0, 0) + Ry(beta) (-rp, 0, 0))
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import cablekit as ck
from cablekit.cli import main
from cablekit.errors import InputFileError
from cablekit.interop import export_wcrfx, import_wcrfx
from cablekit.interop.wcrfx import pulley_frames
from cablekit.model.robot import Robot

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def wirex_pulley_ik(base, R_base, rp, B):
    """WireX's doInverseKinematicsPulleyEx for one chain and one anchor point B (F0):
    (l, beta, gamma, C, valid), as its source computes them."""
    bi = R_base.T @ (B - base)
    bxy = np.sqrt(bi[0] ** 2 + bi[1] ** 2)
    bz = bi[2]
    BM = np.sqrt((bxy - rp) ** 2 + bz**2)
    if BM < 2 * rp or bxy < 1e-6:
        return None, None, None, None, False
    gamma = np.arctan2(bi[1], bi[0])
    lf = np.sqrt(bz * bz + (bxy - rp) * (bxy - rp) - rp * rp)
    beta = np.arccos(lf / BM) + np.arccos(bz / BM)
    C = base + R_base @ (_rz(gamma) @ (np.array([rp, 0, 0]) + _ry(beta) @ np.array([-rp, 0, 0])))
    return beta * rp + lf, beta, gamma, C, True


def _poses(robot, n, seed, spread=0.25):
    rng = np.random.default_rng(seed)
    lo, hi = robot.workspace_bounds[:, 0], robot.workspace_bounds[:, 1]
    return rng.uniform(lo, hi, (n, 3)), rng.uniform(-spread, spread, (n, 3))


def _pulley_robots():
    large = ck.load_robot(EXAMPLES / "large-8-pulleys.yaml")
    # A mixed robot: some straight cables, oblique axes, a wrap range other than pi.
    rng = np.random.default_rng(3)
    axes = rng.normal(size=(8, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    radius = np.array([0.05, 0.0, 0.08, 0.03, 0.0, 0.1, 0.06, 0.04])
    mixed = large.replace(
        name="mixed",
        exit_pulley_radius=radius,
        exit_pulley_axis=axes,
        exit_pulley_max_wrap=np.array([np.pi, np.pi, 2.5, np.pi, np.pi, 3.0, np.pi, 6.0]),
    )
    return {"large-8-pulleys": large, "mixed": mixed}


@pytest.mark.parametrize("name", ["large-8-pulleys", "mixed"])
def test_export_import_round_trips_a_pulley_robot_exactly(tmp_path, name):
    r = _pulley_robots()[name]
    path = tmp_path / "r.wcrfx"
    _, lost = export_wcrfx(r, path)
    back = Robot.from_spec(import_wcrfx(path))
    np.testing.assert_array_equal(back.exit_pulley_radius, r.exit_pulley_radius)
    on = r.exit_pulley_radius > 0
    np.testing.assert_allclose(back.exit_pulley_axis[on], r.exit_pulley_axis[on], atol=1e-15)
    np.testing.assert_array_equal(back.exit_pulley_max_wrap[on], r.exit_pulley_max_wrap[on])
    p, rpy = _poses(r, 300, 1)
    a = ck.inverse_kinematics(r, p, rpy=rpy)
    b = ck.inverse_kinematics(back, p, rpy=rpy)
    np.testing.assert_allclose(b.branch_lengths, a.branch_lengths, rtol=0, atol=1e-12)
    ga = ck.exit_pulley_geometry(r, p, rpy=rpy)
    gb = ck.exit_pulley_geometry(back, p, rpy=rpy)
    for f in ("wrap", "swivel", "tangent_points", "free_unit"):
        np.testing.assert_allclose(getattr(gb, f), getattr(ga, f), rtol=0, atol=1e-12, err_msg=f)
    np.testing.assert_array_equal(gb.status, ga.status)
    if name == "mixed":
        assert any("max_wrap" in x for x in lost)


def test_exported_pulleys_give_wirex_its_own_lengths(tmp_path):
    # WireX's formulas, fed with the <base> attributes the file holds, give cablekit's
    # lengths, tangent points and (with cablekit's frames) swivel angles.
    import xml.etree.ElementTree as ET

    r = _pulley_robots()["mixed"]
    path = tmp_path / "r.wcrfx"
    export_wcrfx(r, path)
    chains = ET.parse(path).getroot().find("robot").find("geometry").findall("chain")
    keys = [f"a{j}{k}" for j in (1, 2, 3) for k in (1, 2, 3)]
    p, rpy = _poses(r, 200, 2)
    g = ck.exit_pulley_geometry(r, p, rpy=rpy)
    R = ck.rotation_from_rpy(rpy)
    checked = 0
    for i, ch in enumerate(chains):
        base = ch.find("base").attrib
        A = np.array([float(base[k]) for k in "xyz"])
        rp = float(base["radius"])
        Rb = np.array([float(base[k]) for k in keys]).reshape(3, 3) if rp > 0 else np.eye(3)
        for k in range(len(p)):
            B = p[k] + R[k] @ r.anchors[i]
            h = np.linalg.norm((Rb.T @ (B - A))[:2])
            l, beta, gamma, C, valid = wirex_pulley_ik(A, Rb, rp, B)
            if not valid or h <= rp:
                continue
            checked += 1
            assert abs(l - g.lengths[k, i]) < 1e-12
            np.testing.assert_allclose(C, g.tangent_points[k, i], rtol=0, atol=1e-12)
            if rp > 0:
                assert abs(beta - g.wrap[k, i]) < 1e-11
                assert abs(np.angle(np.exp(1j * (gamma - g.swivel[k, i])))) < 1e-11
    assert checked > 1000


def _wirex_file(tmp_path, frames, radii, anchors_at, exits, kinematics=None) -> Path:
    """A WCRFX file as WireX's writer lays it out (CRobotData::setXmlNode: the nine a_jk
    and the radius on each <base>)."""
    keys = [f"a{j}{k}" for j in (1, 2, 3) for k in (1, 2, 3)]
    rows = []
    for i, (A, b, Rb, rp) in enumerate(zip(exits, anchors_at, frames, radii, strict=True)):
        o = " ".join(
            f'{k}="{v:.17g}"' for k, v in zip(keys, np.asarray(Rb).reshape(9), strict=True)
        )
        radius = "" if rp is None else f' radius="{rp:.17g}"'
        rows.append(
            f'<chain id="{i + 1}" winchtype="IPAnema-Winch">'
            f'<base x="{A[0]:.17g}" y="{A[1]:.17g}" z="{A[2]:.17g}" {o}{radius}/>'
            f'<platform x="{b[0]:.17g}" y="{b[1]:.17g}" z="{b[2]:.17g}" a11="1" a21="0" a31="0" '
            'a12="0" a22="1" a32="0" a13="0" a23="0" a33="1"/></chain>'
        )
    ud = "" if kinematics is None else f'<User-Data><kinematics model="{kinematics}"/></User-Data>'
    text = f"""<?xml version="1.0"?>
<models version="0.32"><robot name="wx" motionpattern="3R3T"><geometry>{"".join(rows)}</geometry>
<platform name="p" mass="40"><inertiatensor Ixx="3" Iyy="4" Izz="5" Ixy="0" Ixz="0" Iyz="0"/>
<centerofgravity x="0" y="0" z="0"/></platform>{ud}</robot>
<cable name="c" id="1" radius="0.002" elasticity="1.1e11" weight="0.064" minimum_load="50"/>
<winch name="w" id="1"><cable nr_cables="1" f_max="3000"/><drum r_drum="0.06"/></winch>
</models>"""
    path = tmp_path / "wx.wcrfx"
    path.write_text(text)
    return path


def _random_wirex(tmp_path, seed=5, kinematics=None, radius_of=None):
    ref = ck.load_robot(EXAMPLES / "large-8-pulleys.yaml")
    frames = Rotation.random(8, random_state=seed).as_matrix()
    radii = [0.04 + 0.01 * i for i in range(8)] if radius_of is None else radius_of
    path = _wirex_file(tmp_path, frames, radii, ref.anchors, ref.exit_points, kinematics)
    return path, frames, radii, ref


def test_a_wirex_pulley_robot_gives_wirex_lengths(tmp_path):
    # Base frames of any orientation: the swivel axis is their z-axis, and WireX's
    # formulas give cablekit's lengths and tangent points wherever WireX's model holds.
    path, frames, radii, ref = _random_wirex(tmp_path)
    r = Robot.from_spec(import_wcrfx(path, home=[0.0, 0.0, 2.5], pulleys=True))
    np.testing.assert_array_equal(r.exit_pulley_radius, radii)
    np.testing.assert_allclose(r.exit_pulley_axis, frames[:, :, 2], atol=1e-15)
    p, rpy = _poses(ref, 300, 7, spread=0.4)
    g = ck.exit_pulley_geometry(r, p, rpy=rpy)
    R = ck.rotation_from_rpy(rpy)
    checked = 0
    for i in range(8):
        for k in range(len(p)):
            B = p[k] + R[k] @ r.anchors[i]
            l, _, _, C, valid = wirex_pulley_ik(r.exit_points[i], frames[i], radii[i], B)
            h = np.linalg.norm((frames[i].T @ (B - r.exit_points[i]))[:2])
            if not valid or h <= radii[i]:
                continue
            checked += 1
            assert abs(l - g.lengths[k, i]) < 1e-12, (i, k)
            np.testing.assert_allclose(C, g.tangent_points[k, i], rtol=0, atol=1e-12)
    assert checked > 2000


def test_where_wirex_pulley_model_differs():
    # Anchors nearer the swivel axis than the wheel's centre (h < r): WireX's
    # acos(bz / BM) drops the side of the wheel's centre line, so its wrap is cablekit's
    # wrap of the anchor mirrored across that line (h -> 2 r - h); cablekit's is the
    # tangent path's (its brute-force tests). Within 2 r of the centre WireX refuses the
    # pose, cablekit gives the length (r < D).
    A, rp = np.zeros(3), 0.1
    for h, bz in [(0.05, 1.0), (0.02, -0.8), (0.09, 0.5)]:
        B = np.array([h, 0.0, bz])
        l, beta, *_, valid = wirex_pulley_ik(A, np.eye(3), rp, B)
        assert valid
        mine = ck.kernels.pulley.exit_pulley_geometry(B[None], A[None], [[0, 0, 1.0]], [rp])
        mirrored = ck.kernels.pulley.exit_pulley_geometry(
            np.array([[2 * rp - h, 0.0, bz]]), A[None], [[0, 0, 1.0]], [rp]
        )
        assert abs(beta - mirrored.wrap[0]) < 1e-12
        assert abs(beta - mine.wrap[0]) > 1e-3
    B = np.array([0.25, 0.0, 0.1])  # D = 0.18 < 2 r: WireX refuses, cablekit does not
    assert not wirex_pulley_ik(A, np.eye(3), rp, B)[-1]
    mine = ck.kernels.pulley.exit_pulley_geometry(B[None], A[None], [[0, 0, 1.0]], [rp])
    assert mine.status[0] == 0 and np.isfinite(mine.lengths[0])


def test_wirex_files_without_the_pulley_setting_keep_fixed_exits(tmp_path):
    path, _, radii, ref = _random_wirex(tmp_path)
    spec = import_wcrfx(path, home=[0.0, 0.0, 2.5])
    r = Robot.from_spec(spec)
    assert not r.has_exit_pulleys and "fixed exit points" in spec.description
    # The setting recorded in the file (as cablekit writes it) turns them on.
    path, *_ = _random_wirex(tmp_path, kinematics="pulley")
    assert Robot.from_spec(import_wcrfx(path, home=[0.0, 0.0, 2.5])).has_exit_pulleys
    assert not Robot.from_spec(import_wcrfx(path, pulleys=False)).has_exit_pulleys


def test_a_missing_radius_is_wirex_default_and_zero_is_straight(tmp_path):
    radii = [None, 0.0, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05]
    path, *_ = _random_wirex(tmp_path, radius_of=radii)
    spec = import_wcrfx(path, home=[0.0, 0.0, 2.5], pulleys=True)
    r = Robot.from_spec(spec)
    np.testing.assert_array_equal(r.exit_pulley_radius, [0.1, 0.0] + [0.05] * 6)
    assert "gives no radius: WireX's 0.1 m" in spec.description


@pytest.mark.parametrize(
    "change, match",
    [
        (lambda f: f.__setitem__(0, 1.01 * f[0]), r"expected a rotation .*\|R\^T R - I\|"),
        (None, r"expected all of a11..a33 .* missing a23"),
        ("radius", r"radius': expected a pulley radius >= 0"),
    ],
    ids=["sheared", "partial", "negative-radius"],
)
def test_wirex_pulleys_cablekit_cannot_represent_are_refused(tmp_path, capsys, change, match):
    path, frames, *_ = _random_wirex(tmp_path)
    text = path.read_text()
    if change == "radius":
        text = text.replace('radius="0.040000000000000001"', 'radius="-0.04"', 1)
    elif change is None:
        text = text.replace(' a23="', ' x23="', 1)
    else:
        f = frames.copy()
        change(f)
        keys = [f"a{j}{k}" for j in (1, 2, 3) for k in (1, 2, 3)]
        old = " ".join(f'{k}="{v:.17g}"' for k, v in zip(keys, frames[0].reshape(9), strict=True))
        new = " ".join(f'{k}="{v:.17g}"' for k, v in zip(keys, f[0].reshape(9), strict=True))
        assert old in text
        text = text.replace(old, new, 1)
    path.write_text(text)
    with pytest.raises(InputFileError, match=match) as info:
        import_wcrfx(path, pulleys=True)
    assert "<chain id='1'>/<base>" in str(info.value)
    out = tmp_path / "r.yaml"
    code = main(["import", "wcrfx", str(path), "--pulleys", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1 and not out.exists()


def test_cli_reads_pulleys(tmp_path, capsys):
    path, *_ = _random_wirex(tmp_path)
    out = tmp_path / "r.yaml"
    code = main(["import", "wcrfx", str(path), "--pulleys", "--home", "0", "0", "2.5",
                 "--out", str(out)])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    assert ck.load_robot(out).has_exit_pulleys


def test_frames_are_rotations_with_the_axis_last():
    u = np.random.default_rng(0).normal(size=(50, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    F = pulley_frames(u)
    np.testing.assert_allclose(
        np.einsum("nji,njk->nik", F, F), np.broadcast_to(np.eye(3), F.shape), atol=1e-15
    )
    np.testing.assert_allclose(np.linalg.det(F), 1.0, atol=1e-14)
    np.testing.assert_array_equal(F[:, :, 2], u)


def test_export_names_cables_where_wirex_model_differs_at_home(tmp_path):
    r = _pulley_robots()["large-8-pulleys"]
    assert not [x for x in export_wcrfx(r, tmp_path / "a.wcrfx")[1] if "home pose" in x]
    # A wheel so large that the home anchor of cable 1 lies within 2 r of its centre.
    big = r.replace(exit_pulley_radius=np.r_[4.0, r.exit_pulley_radius[1:]])
    lost = export_wcrfx(big, tmp_path / "b.wcrfx")[1]
    assert any("at the home pose, cable(s) 1 reach within 2 r" in x for x in lost), lost
