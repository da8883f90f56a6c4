"""Importing CASPR and WireX (WCRFX) models: mappings, conventions and bad input.

The fixtures in ``tests/data/interop`` are written for these tests from the formats'
descriptions (CASPR's ``data/model_config`` models and its loaders in ``src/Model``; WireX's
``doc/XmlFormat.tex`` and ``WireLib/RobotData.cpp``), with the numbers of cablekit's own
example robots, so that each import has a reference robot file to be compared with.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

import cablekit as ck
from cablekit.cli import main
from cablekit.errors import InputFileError, RobotDefinitionError
from cablekit.interop.caspr import import_caspr, rotation_from_caspr_euler_xyz
from cablekit.interop.wcrfx import import_wcrfx
from cablekit.model.robot import Robot

DATA = Path(__file__).parent / "data" / "interop"
CASPR = DATA / "caspr"
EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "robots"


def caspr_robot(stem: str, **kw) -> Robot:
    spec = import_caspr(CASPR / f"{stem}_bodies.xml", CASPR / f"{stem}_cables.xml", **kw)
    return Robot.from_spec(spec)


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


# ---------------------------------------------------------------------------- CASPR


def test_point_mass_tutorial_model_is_the_xz_example():
    # The CASPR point mass (P_XZ joint, linear-spring cables) written with the numbers of
    # examples/robots/planar-xz-point-3.yaml: the import is that robot.
    r = caspr_robot("point_mass_xz", drum_radius=0.03)
    ref = ck.load_robot(EXAMPLES / "planar-xz-point-3.yaml")
    assert (r.motion, r.plane) == ("planar-point", "xz")
    assert r.cable_names == ref.cable_names
    np.testing.assert_array_equal(r.exit_points, ref.exit_points)
    np.testing.assert_array_equal(r.anchors, ref.anchors)
    np.testing.assert_array_equal(r.tension_limits, ref.tension_limits)
    np.testing.assert_array_equal(r.stiffness, ref.stiffness)
    np.testing.assert_array_equal(r.gravity, ref.gravity)  # CASPR: -9.81 along -z
    assert r.mass == ref.mass
    pos = [[0.1, 0.0, 0.2], [-0.3, 0.0, -0.4]]
    np.testing.assert_allclose(
        ck.solve_tensions(r, pos).tensions, ck.solve_tensions(ref, pos).tensions, atol=1e-9
    )


def test_spatial_model_conventions():
    r = caspr_robot("spatial8", drum_radius=0.04, stiffness=2e5)
    ref = ck.load_robot(EXAMPLES / "spatial-8.yaml")
    assert r.motion == "spatial"
    np.testing.assert_array_equal(r.exit_points, ref.exit_points)
    # attachment_reference="com": the file gives b - c; the anchor in the joint frame is b.
    np.testing.assert_allclose(r.anchors, ref.anchors, atol=1e-15)
    c = np.array([0.01, -0.02, 0.03])
    np.testing.assert_array_equal(r.center_of_mass, c)
    # Home: parent location (0, 0, 0.5) + q_initial (0.1, -0.05, 1.0).
    np.testing.assert_allclose(r.home_position, [0.1, -0.05, 1.5], atol=1e-15)
    # XYZ-Euler q = (0.1, -0.2, 0.3): R = Rx Ry Rz, SciPy's intrinsic "XYZ".
    R = Rotation.from_euler("XYZ", [0.1, -0.2, 0.3]).as_matrix()
    np.testing.assert_allclose(r.home_rotation, R, atol=1e-13)
    # <inertia ref="joint">: I_G = I_O - m (|c|^2 E - c c^T) (parallel axes).
    I_O = np.diag([0.0583333333333333, 0.0833333333333333, 0.1041666666666667])
    I_G = I_O - 5.0 * (c @ c * np.eye(3) - np.outer(c, c))
    np.testing.assert_allclose(r.inertia, I_G, atol=1e-15)
    np.testing.assert_array_equal(r.tension_limits, ref.tension_limits)
    np.testing.assert_array_equal(r.stiffness, np.full(8, 2e5))


def test_several_cable_sets():
    crossed = caspr_robot("spatial8", drum_radius=0.04, stiffness=2e5)
    assert "'crossed'" in crossed.description  # the file's default_cable_set
    wide = caspr_robot("spatial8", drum_radius=0.04, stiffness=2e5, cable_set="wide")
    np.testing.assert_allclose(wide.exit_points, crossed.exit_points * [1.25, 1.25, 1.0])
    np.testing.assert_allclose(wide.anchors, crossed.anchors)
    with pytest.raises(
        InputFileError,
        match=r"cable set 'loose' does not exist; the cable "
        r"sets are \['crossed', 'wide'\]",
    ):
        caspr_robot("spatial8", drum_radius=0.04, stiffness=2e5, cable_set="loose")


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3))
def test_euler_xyz_is_intrinsic_xyz(angles):
    R = rotation_from_caspr_euler_xyz(angles)
    np.testing.assert_allclose(R, Rotation.from_euler("XYZ", angles).as_matrix(), atol=1e-12)
    # cablekit's home rpy of that rotation gives it back.
    np.testing.assert_allclose(ck.rotation_from_rpy(ck.rpy_from_rotation(R)), R, atol=1e-12)


def _write(tmp_path, name, text) -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


BODIES = (CASPR / "spatial8_bodies.xml").read_text()
CABLES = (CASPR / "spatial8_cables.xml").read_text()


@pytest.mark.parametrize(
    "bodies, cables, match",
    [
        (
            BODIES.replace("</physical>", "</physics>"),
            CABLES,
            r"malformed XML: mismatched tag.*line",
        ),
        (
            '<?xml version="1.0"?>\n<!DOCTYPE b [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;'
            '&a;&a;&a;&a;&a;&a;&a;">]>\n<bodies_system>&b;</bodies_system>',
            CABLES,
            r"declares the entity 'a'",
        ),
        (
            BODIES,
            '<?xml version="1.0"?>\n<!DOCTYPE c [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
            "<cables>&x;</cables>",
            r"declares the entity 'x'",
        ),
        (
            BODIES,
            CABLES.replace("<link>1</link>", "<link>3</link>", 1),
            r"<cable_ideal name='1'>/<attachment> 2/<link>: references link 3, which the bodies "
            r"file does not define",
        ),
        (
            BODIES.replace("<num>0</num>", "<num>2</num>"),
            CABLES,
            r"<parent>/<num>: references body 2, which is not defined",
        ),
        (
            BODIES.replace('type="SPATIAL_EULER_XYZ"', 'type="R_X"'),
            CABLES,
            r"joint type 'R_X' is not a cablekit motion",
        ),
        (
            BODIES.replace(
                "</links>",
                BODIES[BODIES.index("<link_rigid") : BODIES.index("</links>")].replace(
                    'num="1" name="platform"', 'num="2" name="arm"'
                )
                + "</links>",
            ),
            CABLES,
            r"2 links .*multi-link",
        ),
        (
            BODIES.replace("</bodies_system>", "<operational_spaces/></bodies_system>"),
            CABLES,
            r"operational spaces are not supported",
        ),
        (
            BODIES,
            CABLES.replace("cable_ideal", "cable_vsd_flexure_linear"),
            r"unsupported cable model <cable_vsd_flexure_linear>",
        ),
    ],
    ids=[
        "malformed",
        "entity-bomb",
        "external-entity",
        "undefined-link",
        "undefined-parent",
        "joint-type",
        "multi-link",
        "operational-space",
        "cable-model",
    ],
)
def test_bad_caspr_files_one_line_nothing_written(tmp_path, capsys, bodies, cables, match):
    b = _write(tmp_path, "m_bodies.xml", bodies)
    c = _write(tmp_path, "m_cables.xml", cables)
    with pytest.raises(InputFileError, match=match) as exc:
        import_caspr(b, c, stiffness=2e5, drum_radius=0.04)
    assert str(b) in str(exc.value) or str(c) in str(exc.value)
    out = tmp_path / "robot.yaml"
    code, _, err = run(
        capsys, "import", "caspr", b, c, "--stiffness", 2e5, "--drum-radius", 0.04, "--out", out
    )
    assert code == 1 and err.startswith("error: ") and err.count("\n") == 1, err
    assert "Traceback" not in err and not out.exists()


def test_missing_physical_values_are_named():
    # CASPR's ideal cables are rigid: without --stiffness they carry none, and what needs
    # one names the field.
    rigid = caspr_robot("spatial8", drum_radius=0.04)
    assert np.all(np.isnan(rigid.stiffness))
    from cablekit.errors import InputError
    from cablekit.interop import mjcf_text

    with pytest.raises(InputError, match=r"an MJCF model needs the cables' stiffness EA \(N\)"):
        mjcf_text(rigid)
    # No drum radius either: the robot loads, its kinematics work, and what needs the
    # radius names it.
    bare = caspr_robot("spatial8", stiffness=2e5)
    assert not bare.has_drum_radius
    assert bare.home_paid_out.shape == (8,)
    with pytest.raises(InputError, match=r"an MJCF model needs the drum radius r_w \(m\)"):
        mjcf_text(bare)


def test_cli_import_caspr_writes_a_loadable_file(tmp_path, capsys):
    out = tmp_path / "r.yaml"
    args = (
        "import",
        "caspr",
        CASPR / "spatial8_bodies.xml",
        CASPR / "spatial8_cables.xml",
        "--cable-set",
        "wide",
        "--stiffness",
        2e5,
        "--drum-radius",
        0.04,
        "--out",
        out,
    )
    code, _, err = run(capsys, *args)
    assert code == 0, err
    r = ck.load_robot(out)
    np.testing.assert_allclose(r.exit_points[0], [-2.5, -1.875, 3.0])
    # A second run does not replace it without --force; with --force it does.
    code, _, err = run(capsys, *args)
    assert code == 1 and "--force" in err
    assert run(capsys, *args, "--force")[0] == 0
    # Someone else's file is never replaced.
    mine = tmp_path / "mine.yaml"
    mine.write_text("name: mine\n")
    code, _, err = run(capsys, *args[:-1], mine, "--force")
    assert code == 1 and mine.read_text() == "name: mine\n"


# ---------------------------------------------------------------------------- WCRFX

WCRFX_SPEC_EXAMPLE = """<?xml version="1.0"?>
<!-- Written after the example of WireX's doc/XmlFormat.tex (section Geometry and
     Layout), completed with a platform, a cable and a winch as WireX's writer lays them
     out (WireLib/RobotData.cpp): eight chains of cablekit's spatial-8 example. -->
<models version="0.32">
  <robot name="IPAnema-like" id="1" motionpattern="3R3T">
    <geometry>
{chains}
    </geometry>
    <platform name="mp" mass="5.0" swing_angle="0">
      <inertiatensor Ixx="0.0541666666666667" Iyy="0.0833333333333333" Izz="0.1041666666666667"
                     Ixy="0" Ixz="0" Iyz="0"/>
      <centerofgravity x="0" y="0" z="0"/>
    </platform>
  </robot>
  <cable name="Dyneema" id="1" radius="0.0015" elasticity="{e}" weight="0.002"
         damping="0" minimum_load="5.0" breaking_load="4000"/>
  <winch name="IPAnema-Winde" id="1">
    <cable nr_cables="1" f_max="500" max_velocity="3.0"/>
    <drum r_drum="0.04"/>
  </winch>
</models>
"""


def _wcrfx_fixture(tmp_path, ea=2e5) -> Path:
    ref = ck.load_robot(EXAMPLES / "spatial-8.yaml")
    chains = "\n".join(
        f'      <chain id="{i + 1}" winchtype="IPAnema-Winch">\n'
        f'        <base x="{a[0]:.17g}" y="{a[1]:.17g}" z="{a[2]:.17g}" radius="0.0"/>\n'
        f'        <platform x="{b[0]:.17g}" y="{b[1]:.17g}" z="{b[2]:.17g}"/>\n'
        "      </chain>"
        for i, (a, b) in enumerate(zip(ref.exit_points, ref.anchors, strict=True))
    )
    text = WCRFX_SPEC_EXAMPLE.format(chains=chains, e=repr(ea / (np.pi * 0.0015**2)))
    return _write(tmp_path, "robot.wcrfx", text)


def test_wcrfx_spec_layout_is_the_spatial_example(tmp_path):
    spec = import_wcrfx(_wcrfx_fixture(tmp_path), home=[0.0, 0.0, 1.5])
    r, ref = Robot.from_spec(spec), ck.load_robot(EXAMPLES / "spatial-8.yaml")
    assert r.motion == "spatial"
    np.testing.assert_array_equal(r.exit_points, ref.exit_points)
    np.testing.assert_array_equal(r.anchors, ref.anchors)
    np.testing.assert_array_equal(r.tension_limits, ref.tension_limits)  # minimum_load, f_max
    # elasticity is the Young modulus (WireX's E_wire): EA = E pi r^2.
    np.testing.assert_allclose(r.stiffness, ref.stiffness, rtol=1e-14)
    np.testing.assert_allclose(r.inertia, ref.inertia, rtol=1e-14)
    np.testing.assert_array_equal(r.drum_radius, ref.drum_radius)
    np.testing.assert_array_equal(r.cable_diameter, np.full(8, 0.003))
    np.testing.assert_array_equal(r.linear_density, np.full(8, 0.002))
    np.testing.assert_array_equal(r.max_cable_speed, ref.max_cable_speed)


def test_wcrfx_default_home_hangs_below_a_ceiling(tmp_path):
    b = ck.load_robot("cdsmg-b")
    from cablekit.interop.wcrfx import default_home

    home = default_home(np.asarray(b.exit_points), None)
    assert home[2] < 3.0 and abs(home[0]) < 1e-12


@pytest.mark.parametrize(
    "replace, match",
    [
        (
            {'motionpattern="3R3T"': 'motionpattern="2R3T"'},
            r"motion pattern '2R3T' has no cablekit",
        ),
        (
            {'<chain id="3" winchtype="IPAnema-Winch">': '<chain id="3" cable_id="4">'},
            r"<chain id='3'>: cable_id 4 references an undefined <cable>",
        ),
        ({'mass="5.0"': ""}, r"<platform name='mp'>: missing attribute 'mass'"),
        ({"</models>": ""}, r"malformed XML"),
    ],
    ids=["motion-pattern", "undefined-cable", "no-mass", "malformed"],
)
def test_bad_wcrfx_files(tmp_path, capsys, replace, match):
    path = _wcrfx_fixture(tmp_path)
    text = path.read_text()
    for k, v in replace.items():
        assert k in text
        text = text.replace(k, v)
    path.write_text(text)
    with pytest.raises(InputFileError, match=match):
        import_wcrfx(path)
    out = tmp_path / "r.yaml"
    code, _, err = run(capsys, "import", "wcrfx", path, "--out", out)
    assert code == 1 and err.count("\n") == 1 and str(path) in err and not out.exists()


def _caspr_pair(tmp_path, com, ref, inertia_ref, anchors, q):
    I_G = np.diag([0.2, 0.3, 0.4])
    c = np.asarray(com)
    I = I_G + 2.0 * (c @ c * np.eye(3) - np.outer(c, c)) if inertia_ref == "joint" else I_G
    fmt = lambda v: " ".join(f"{float(x):.17g}" for x in v)  # noqa: E731
    bodies = f"""<bodies_system><links><link_rigid num="1" name="p">
      <joint type="SPATIAL_EULER_XYZ" q_initial="{fmt(q)}"/>
      <physical><mass>2.0</mass><com_location>{fmt(c)}</com_location>
        <end_location>0 0 0</end_location><inertia ref="{inertia_ref}">
        <Ixx>{I[0, 0]:.17g}</Ixx><Iyy>{I[1, 1]:.17g}</Iyy><Izz>{I[2, 2]:.17g}</Izz>
        <Ixy>{I[0, 1]:.17g}</Ixy><Ixz>{I[0, 2]:.17g}</Ixz><Iyz>{I[1, 2]:.17g}</Iyz></inertia>
      </physical><parent><num>0</num><location>0 0 0</location></parent>
    </link_rigid></links></bodies_system>"""
    exits = [[-2, -2, 3], [2, -2, 3], [2, 2, 3], [-2, 2, 3], [-2, -2, 0], [2, -2, 0], [2, 2, 0]]
    cables = ['<cables default_cable_set="s"><cable_set id="s">']
    for i, (a, b) in enumerate(zip(exits, anchors, strict=True)):
        loc = np.asarray(b) - (c if ref == "com" else 0.0)
        cables.append(
            f'<cable_ideal name="{i}" attachment_reference="{ref}"><properties>'
            "<force_min>1</force_min><force_max>100</force_max></properties><attachments>"
            f"<attachment><link>0</link><location>{fmt(a)}</location></attachment>"
            f"<attachment><link>1</link><location>{fmt(loc)}</location></attachment>"
            "</attachments></cable_ideal>"
        )
    cables.append("</cable_set></cables>")
    tag = f"{ref}-{inertia_ref}"
    return (
        _write(tmp_path, f"{tag}_bodies.xml", bodies),
        _write(tmp_path, f"{tag}_cables.xml", "\n".join(cables)),
    )


@settings(max_examples=15, deadline=None)
@given(
    st.lists(st.floats(-0.05, 0.05), min_size=3, max_size=3),
    st.lists(st.lists(st.floats(-0.2, 0.2), min_size=3, max_size=3), min_size=7, max_size=7),
    st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3),
)
def test_attachment_and_inertia_references_describe_the_same_robot(
    tmp_path_factory, com, anchors, angles
):
    # The same robot written with joint- and com-referenced attachments and inertias about
    # the joint or the centre of mass: one robot on import.
    tmp = tmp_path_factory.mktemp("refs")
    q = [0.1, 0.2, 1.5, *angles]
    robots = []
    for ref, iref in (("joint", "com"), ("com", "joint")):
        b, c = _caspr_pair(tmp, com, ref, iref, anchors, q)
        try:
            robots.append(Robot.from_spec(import_caspr(b, c, stiffness=1e5, drum_radius=0.05)))
        except RobotDefinitionError:  # a rank-deficient draw: not a robot
            return
    a, b = robots
    np.testing.assert_allclose(a.anchors, b.anchors, atol=1e-15)
    np.testing.assert_allclose(a.anchors, anchors, atol=1e-15)
    np.testing.assert_allclose(a.inertia, b.inertia, atol=1e-14)
    np.testing.assert_allclose(a.home_rotation, b.home_rotation, atol=0)
