"""Robot files: the built-in robots, round trips, the schema and every bad-input case."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import yaml

import cablekit as ck
from cablekit.errors import RobotDefinitionError
from cablekit.model import builtin_names, builtin_text, json_schema, load_spec, spec_to_yaml
from cablekit.model.compile import box_inertia, parallelogram_residual
from cablekit.model.io import yaml_load

# Design reference, erratum 1: the corrected J_DD* (drum 1 = B, drum 2 = 2A - B, drum 3 = A,
# drums 4, 5 = C, drums 6, 7 = D).
JDD = np.array(
    [
        [0, 1, 0, 0],
        [2, -1, 0, 0],
        [1, 0, 0, 0],
        [0, 0, 1, 0],
        [0, 0, 1, 0],
        [0, 0, 0, 1],
        [0, 0, 0, 1],
    ],
    dtype=float,
)


@pytest.fixture
def base():
    return yaml_load(builtin_text("cdsmg-b"))


def write(tmp_path, data, name="robot.yaml"):
    path = tmp_path / name
    if name.endswith(".json"):
        path.write_text(json.dumps(data))
    else:
        path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def problems_of(tmp_path, data):
    with pytest.raises(RobotDefinitionError) as info:
        ck.load_robot(write(tmp_path, data))
    return info.value


# ----------------------------------------------------------------------------- built-ins
def test_builtin_names():
    assert {"cdsmg-a", "cdsmg-b", "cdsmg-c"} <= set(builtin_names())


@pytest.mark.parametrize("name", ["cdsmg-b", "cdsmg-c"])
def test_cdsmg_transmission_is_corrected_jdd(name):
    r = ck.load_robot(name)
    np.testing.assert_array_equal(r.drum_from_motor, JDD)
    assert r.motor_names == ("A", "B", "C", "D")
    assert r.cable_names == tuple("1234567")
    np.testing.assert_allclose(r.motor_from_drum @ r.drum_from_motor, np.eye(4), atol=1e-12)


def test_cdsmg_a_layout(cdsmg_a):
    assert cdsmg_a.cable_names == ("1", "2", "3", "4'", "6'")
    assert cdsmg_a.static_models == ("translational",)
    assert cdsmg_a.wrench_rows() == (0, 1, 2, 6)
    np.testing.assert_array_equal(cdsmg_a.drum_from_motor, JDD[[0, 1, 2, 3, 5]])


def test_cdsmg_b_reference_geometry(cdsmg_b):
    # Design reference section 8, arrangement b.
    np.testing.assert_allclose(cdsmg_b.exit_points[3], [1.975, 1.30, 3.0])
    np.testing.assert_allclose(cdsmg_b.anchors[4], [0.05, 0.20, 0.10])
    np.testing.assert_allclose(cdsmg_b.tension_limits, [[1.0, 150.0]] * 7)
    np.testing.assert_allclose(cdsmg_b.stiffness, 1e5)
    np.testing.assert_allclose(cdsmg_b.loop_sign, [-1, 1, 0, 0, 0, 0, 0])
    assert cdsmg_b.pulley.radius == 0.04
    np.testing.assert_allclose(cdsmg_b.drum_radius, 0.02)
    np.testing.assert_allclose(cdsmg_b.inertia, np.diag([0.1933, 0.1933, 0.3333]))
    np.testing.assert_allclose(cdsmg_b.home_position, [0, 0, 1.2])
    assert cdsmg_b.mass == 8.0


@pytest.mark.parametrize("name", ["cdsmg-a", "cdsmg-b", "cdsmg-c"])
def test_parallelograms_hold_exactly(name):
    r = ck.load_robot(name)
    assert r.parallelograms
    for pg in r.parallelograms:
        res = parallelogram_residual(r.exit_points, r.anchors, pg.side_a, pg.side_b)
        assert res < 1e-12


def test_box_inertia_matches_design():
    # Uniform 8 kg box 0.5 x 0.5 x 0.2 m: diag(0.1933, 0.1933, 0.3333) (design section 8).
    np.testing.assert_allclose(
        np.diag(box_inertia(8.0, [0.5, 0.5, 0.2])), [0.19333, 0.19333, 0.33333], atol=1e-5
    )


def test_robot_is_immutable(cdsmg_b):
    with pytest.raises(ValueError):
        cdsmg_b.exit_points[0, 0] = 1.0
    with pytest.raises(AttributeError):
        cdsmg_b.mass = 3.0


@pytest.mark.parametrize("name", ["cdsmg-a", "cdsmg-b", "cdsmg-c"])
def test_yaml_round_trip(name, tmp_path):
    spec, _ = load_spec(name)
    path = tmp_path / "copy.yaml"
    path.write_text(spec_to_yaml(spec))
    a, b = ck.load_robot(name), ck.load_robot(path)
    for field in ("exit_points", "anchors", "tension_limits", "drum_from_motor", "loop_sign"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))


def test_json_is_accepted(base, tmp_path):
    r = ck.load_robot(write(tmp_path, base, "robot.json"))
    np.testing.assert_array_equal(r.drum_from_motor, JDD)


def test_yaml_12_floats(base, tmp_path):
    text = builtin_text("cdsmg-b").replace("stiffness: 1.0e5", "stiffness: 1e5")
    assert "stiffness: 1e5" in text
    path = tmp_path / "r.yaml"
    path.write_text(text)
    np.testing.assert_allclose(ck.load_robot(path).stiffness, 1e5)


def test_schema_validates_builtin_files():
    jsonschema = pytest.importorskip("jsonschema")
    schema = json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    for name in builtin_names():
        jsonschema.validate(yaml_load(builtin_text(name)), schema)


def test_schema_rejects_unknown_key(base):
    jsonschema = pytest.importorskip("jsonschema")
    base["platform"]["mas"] = 1.0
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(base, json_schema())


def test_variant_by_replace(cdsmg_b):
    moved = cdsmg_b.exit_points + [0.0, 0.0, 0.01]
    v = cdsmg_b.replace(exit_points=moved)
    expected = np.linalg.norm(cdsmg_b.home_position + cdsmg_b.anchors - moved, axis=1)
    np.testing.assert_allclose(v.home_branch_lengths, expected, rtol=1e-14)
    assert np.all(v.home_branch_lengths > cdsmg_b.home_branch_lengths)
    assert cdsmg_b.exit_points[0, 2] == 3.0


def test_replace_checks_its_changes(cdsmg_b):
    with pytest.raises(ck.InputError, match=r"unknown attribute\(s\) \['exits'\]"):
        cdsmg_b.replace(exits=cdsmg_b.exit_points)
    with pytest.raises(ck.ShapeError, match=r"anchors: expected shape \(7, 3\), got \(5, 3\)"):
        cdsmg_b.replace(anchors=cdsmg_b.anchors[:5])
    with pytest.raises(ck.ShapeError, match=r"drum_from_motor: expected shape \(7, 4\)"):
        cdsmg_b.replace(drum_from_motor=np.eye(4))
    bad = cdsmg_b.stiffness.copy()
    bad[2] = np.nan
    with pytest.raises(ck.InputError, match="stiffness: expected finite"):
        cdsmg_b.replace(stiffness=bad)
    # "No limit" is inf, and stays allowed.
    v = cdsmg_b.replace(motor_torque_limit=np.full(4, np.inf))
    assert np.all(np.isinf(v.motor_torque_limit))


# ----------------------------------------------------------------------------- bad input
def test_yaml_syntax_error(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("name: x\ncables: [a, b\n")
    with pytest.raises(
        RobotDefinitionError, match=r"bad\.yaml: YAML syntax error: .* \(line \d+, column \d+\)"
    ):
        ck.load_robot(path)


def test_yaml_duplicate_key(tmp_path):
    # YAML itself keeps the last of two equal keys: a silent overwrite, refused here.
    text = builtin_text("cdsmg-b").replace("  mass: 8.0\n", "  mass: 8.0\n  mass: 80.0\n", 1)
    path = tmp_path / "dup.yaml"
    path.write_text(text)
    line = text.splitlines().index("  mass: 80.0") + 1
    with pytest.raises(RobotDefinitionError, match=rf"duplicate key 'mass' .*\(line {line}, "):
        ck.load_robot(path)


def test_json_duplicate_key(tmp_path):
    path = tmp_path / "dup.json"
    path.write_text('{"name": "a", "name": "b"}')
    with pytest.raises(RobotDefinitionError, match=r"dup.json: duplicate key 'name' in an object"):
        ck.load_robot(path)


def test_json_syntax_error(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{"name": "x",')
    with pytest.raises(RobotDefinitionError, match=r"JSON syntax error: .* \(line 1, column \d+\)"):
        ck.load_robot(path)


def test_not_a_mapping(tmp_path):
    path = tmp_path / "list.yaml"
    path.write_text("- 1\n- 2\n")
    with pytest.raises(RobotDefinitionError, match="expected a mapping"):
        ck.load_robot(path)


def test_missing_file():
    with pytest.raises(RobotDefinitionError, match="no such robot file or built-in robot"):
        ck.load_robot("does-not-exist.yaml")


@pytest.mark.parametrize(
    "where, key, suggestion",
    [
        (("platform",), "mas", "mass"),
        (("cables", 3), "ancor", "anchor"),
        ((), "gravty", "gravity"),
        (("loops", 0, "pulley"), "radious", "radius"),
    ],
)
def test_unknown_key_did_you_mean(base, tmp_path, where, key, suggestion):
    node = base
    for w in where:
        node = node[w]
    node[key] = 1.0
    err = problems_of(tmp_path, base)
    path = "".join(f"[{w}]" if isinstance(w, int) else f".{w}" for w in where).lstrip(".")
    full = f"{path}.{key}" if path else key
    assert f"{full}: unknown key {key!r}; did you mean {suggestion!r}?" in str(err)


def test_missing_key(base, tmp_path):
    del base["platform"]["mass"]
    err = problems_of(tmp_path, base)
    assert err.problems == [("platform.mass", "missing required key")]


def test_missing_cable_exit(base, tmp_path):
    del base["cables"][2]["exit"]
    assert ("cables[2].exit", "missing required key") in problems_of(tmp_path, base).problems


@pytest.mark.parametrize(
    "mutate, path, text",
    [
        (
            lambda d: d["cables"][3].update(anchor=[0, 0]),
            "cables[3].anchor",
            "expected 3 numbers, got 2",
        ),
        (lambda d: d["cables"][0].update(exit="abc"), "cables[0].exit", "expected 3 numbers"),
        (lambda d: d.update(gravity=[0, 0, -9.81, 0]), "gravity", "expected 3 numbers, got 4"),
        (
            lambda d: d["platform"].update(inertia=[[1, 0], [0, 1]]),
            "platform.inertia",
            "expected 3 principal moments or a 3x3 matrix",
        ),
        (lambda d: d.update(transmission={"a": 1}), "transmission", "valid list"),
    ],
)
def test_wrong_shape(base, tmp_path, mutate, path, text):
    mutate(base)
    err = problems_of(tmp_path, base)
    assert any(p == path and text in m for p, m in err.problems), err.problems


@pytest.mark.parametrize("value", [float("nan"), float("inf"), float("-inf")])
def test_non_finite_number(base, tmp_path, value):
    base["cables"][3]["anchor"] = [0.0, value, 0.1]
    base["platform"]["mass"] = value
    err = problems_of(tmp_path, base)
    paths = {p for p, m in err.problems if "finite" in m}
    assert paths == {"cables[3].anchor", "platform.mass"}


@pytest.mark.parametrize(
    "mutate, path",
    [
        (lambda d: d["platform"].update(mass=-1.0), "platform.mass"),
        (lambda d: d["platform"].update(mass=0.0), "platform.mass"),
        (lambda d: d["drums"][2].update(radius=-0.02), "drums[2].radius"),
        (lambda d: d["loops"][0]["pulley"].update(radius=0.0), "loops[0].pulley.radius"),
        (lambda d: d["cables"][1].update(stiffness=-5.0), "cables[1].stiffness"),
        (lambda d: d["cable_defaults"].update(stiffness=-1.0), "cable_defaults.stiffness"),
        (lambda d: d["cable_defaults"].update(damping=-1.0), "cable_defaults.damping"),
        (lambda d: d["platform"].update(size=[0.5, -0.5, 0.2]), "platform.size"),
    ],
)
def test_negative_physical_quantity(base, tmp_path, mutate, path):
    mutate(base)
    err = problems_of(tmp_path, base)
    assert path in [p for p, _ in err.problems], err.problems


def test_tension_limits_order(base, tmp_path):
    base["cables"][1]["tension_limits"] = [10.0, 5.0]
    err = problems_of(tmp_path, base)
    ((path, msg),) = err.problems
    assert path == "cables[1].tension_limits"
    assert "tau_min <= tau_max" in msg and "[10.0, 5.0]" in msg


def test_negative_tension_min(base, tmp_path):
    base["cable_defaults"]["tension_limits"] = [-1.0, 150.0]
    err = problems_of(tmp_path, base)
    assert err.problems[0][0] == "cable_defaults.tension_limits"


def test_zero_tension_max(base, tmp_path):
    base["cables"][2]["tension_limits"] = [0.0, 0.0]
    ((path, msg),) = problems_of(tmp_path, base).problems
    assert path == "cables[2].tension_limits" and "tau_max must be > 0" in msg


def test_not_a_parallelogram_reports_mm(base, tmp_path):
    base["cables"][4]["exit"] = [1.830, 1.70, 3.0]  # 5 mm off in x
    err = problems_of(tmp_path, base)
    ((path, msg),) = err.problems
    assert path == "parallelograms[1]"
    assert "4-5 is not a parallelogram" in msg and "5.000 mm" in msg and "1 mm" in msg


def test_parallelogram_within_tolerance_loads(base, tmp_path):
    base["cables"][4]["exit"] = [1.8255, 1.70, 3.0]  # 0.5 mm < 1 mm tolerance
    ck.load_robot(write(tmp_path, base))


def test_parallelogram_unknown_cable(base, tmp_path):
    base["parallelograms"][1]["sides"] = [["4"], ["9"]]
    err = problems_of(tmp_path, base)
    assert err.problems[0][0] == "parallelograms[1].sides[1][0]"


@pytest.mark.parametrize(
    "mutate, path, text",
    [
        (lambda d: d["transmission"].pop(), "transmission", "drums not driven by any part"),
        (
            lambda d: d["transmission"].append({"type": "direct", "motor": "A", "drum": "7"}),
            "transmission[5].drum",
            "already driven by transmission[4]",
        ),
        (
            lambda d: d["transmission"][0].update(motor="E"),
            "transmission[0].motor",
            "unknown motor 'E'",
        ),
        (
            lambda d: d["transmission"][3].update(drums=["4", "8"]),
            "transmission[3].drums",
            "unknown drum '8'",
        ),
        (lambda d: d["transmission"][0].update(type="belt"), "transmission[0].type", "belt"),
        (lambda d: d.pop("transmission"), "transmission", "4 motors for 7 drums"),
        (
            lambda d: d["motors"].append({"name": "E"}),
            "transmission",
            "motor(s) ['E'] drive no drum",
        ),
        # A zero ratio would disconnect the drum: an error, never a silent default.
        (
            lambda d: d["transmission"][0].update(ratio=0),
            "transmission[0].ratio",
            "expected a non-zero number",
        ),
    ],
)
def test_transmission_of_the_wrong_shape(base, tmp_path, mutate, path, text):
    mutate(base)
    err = problems_of(tmp_path, base)
    assert any(p == path and text in m for p, m in err.problems), err.problems


@pytest.mark.parametrize(
    "mutate, path",
    [
        (lambda d: d["cables"][1].update(name="1"), "cables[1].name"),
        (lambda d: d["motors"].append({"name": "A"}), "motors[4].name"),
        (lambda d: d["drums"][1].update(name="1"), "drums[1].name"),
    ],
)
def test_duplicate_names(base, tmp_path, mutate, path):
    mutate(base)
    err = problems_of(tmp_path, base)
    assert any(p == path and "duplicate" in m for p, m in err.problems), err.problems


def test_loop_signs_must_differ(base, tmp_path):
    base["loops"][0]["signs"] = [1, 1]
    err = problems_of(tmp_path, base)
    assert err.problems[0][0] == "loops[0].signs"


def test_every_problem_is_reported(base, tmp_path):
    base["cables"][4]["exit"] = [1.9, 1.70, 3.0]
    base["transmission"][0]["motor"] = "E"
    err = problems_of(tmp_path, base)
    paths = {p for p, _ in err.problems}
    assert {"parallelograms[1]", "transmission[0].motor"} <= paths
    assert str(err).startswith(str(tmp_path / "robot.yaml"))


def test_zero_branch_length_at_home(base, tmp_path):
    # Put exit point 3 exactly at anchor 3 of the home pose.
    base["cables"][2]["exit"] = [0.2, 0.0, 1.3]
    base["parallelograms"] = base["parallelograms"][1:]
    err = problems_of(tmp_path, base)
    assert err.problems == [("cables[2]", "zero branch length at the home pose")]


def test_errors_are_value_errors(base, tmp_path):
    base["platform"]["mass"] = -1
    with pytest.raises(ValueError):
        ck.load_robot(write(tmp_path, copy.deepcopy(base)))
