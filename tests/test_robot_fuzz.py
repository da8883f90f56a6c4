"""Robot files that can never crash, hang or lie: the fuzz classes of the hardening campaign,
each with a regression test, and property tests over mutated robot files.

Every outcome of ``load_robot`` is a robot or a ``CablekitError`` naming the file (and the
field, where the problem is inside the file); a robot that loads gives, at its home pose,
inverse kinematics and statics whose numbers are finite or carry a flag that says why.
"""

from __future__ import annotations

import copy
import functools
import json
import math
import re
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cablekit as ck
from cablekit.cli import main
from cablekit.errors import CablekitError, RobotDefinitionError
from cablekit.inputs import parse_yaml, read_yaml
from cablekit.model.io import builtin_names, builtin_text, parse_spec, spec_to_yaml
from cablekit.model.spec import MAX_CABLES, MAX_MAGNITUDE, MIN_POSITIVE, json_schema

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples" / "robots").glob("*.yaml"))
SOURCES = {f"builtin:{n}": builtin_text(n) for n in builtin_names()} | {
    p.stem: p.read_text() for p in EXAMPLES
}
BASE_DOCS = {k: parse_yaml(v) for k, v in SOURCES.items()}


def write(tmp: Path, doc, name="robot.yaml", as_json=False) -> Path:
    p = tmp / (Path(name).stem + (".json" if as_json else ".yaml"))
    p.write_text(json.dumps(doc) if as_json else _dump(doc, as_json=False))
    return p


def problems(tmp, doc):
    with pytest.raises(RobotDefinitionError) as info:
        ck.load_robot(write(tmp, doc))
    return info.value.problems


def assert_flagged(robot):
    """IK and statics at the home pose: every number finite, or the record flagged."""
    ik = ck.inverse_kinematics(
        robot,
        robot.home_position,
        alpha=robot.home_alpha,
        rpy=robot.home_rpy if robot.motion in ("spatial", "planar") else None,
    )
    finite = all(
        np.all(np.isfinite(a))
        for a in (ik.branch_lengths, ik.cable_lengths, ik.drum_angles, ik.motor_angles)
    )
    assert finite or not bool(ik.reachable) or bool(ik.degenerate), "IK: NaN without a flag"
    res = ck.solve_tensions(
        robot,
        robot.home_position,
        rpy=robot.home_rpy if robot.motion in ("spatial", "planar") else None,
    )
    ok = np.asarray(res.status) == "ok"
    finite = np.isfinite(res.tensions).all(-1) & np.isfinite(res.margin)
    assert np.all(finite | ~ok), f"statics: status ok with {res.tensions}"
    assert np.all(finite | ~np.asarray(res.feasible)), "statics: feasible with NaN"


# ----------------------------------------------------------------------------- bounds
def cdsmg_b():
    return copy.deepcopy(BASE_DOCS["builtin:cdsmg-b"])


@pytest.mark.parametrize(
    ("mutate", "path", "text"),
    [
        (lambda d: d["platform"].update(mass=1.0e308), "platform.mass", "at most 1e+12"),
        (lambda d: d["platform"].update(mass=1.0e13), "platform.mass", "at most 1e+12"),
        (lambda d: d["platform"].update(mass=1e-300), "platform.mass", ">= 1e-12"),
        (lambda d: d["platform"].update(mass=10**400), "platform.mass", "beyond the range"),
        (lambda d: d["platform"].update(inertia=[1e308, 1, 1]), "platform.inertia", "1e+308"),
        (
            lambda d: d["platform"].update(center_of_mass=[0, 0, 1e308]),
            "platform.center_of_mass",
            "",
        ),
        (lambda d: d["cables"][3].update(exit=[1e200, 0, 3]), "cables[3].exit", "at most 1e+12"),
        (
            lambda d: d["cables"][0].update(anchor=[0, 0, -1e13]),
            "cables[0].anchor",
            "at most 1e+12",
        ),
        (lambda d: d["drums"][2].update(radius=1e-320), "drums[2].radius", ">= 1e-12"),
        (lambda d: d["cable_defaults"].update(stiffness=1e300), "cable_defaults.stiffness", ""),
        (
            lambda d: d["cable_defaults"].update(tension_limits=[1.0, 1e308]),
            "cable_defaults.tension_limits",
            "at most 1e+12",
        ),
        (lambda d: d.update(gravity=[0, 0, -1e300]), "gravity", "at most 1e+12"),
        (lambda d: d["home"].update(position=[0, 0, 1e13]), "home.position", ""),
        (lambda d: d["home"].update(alpha=1e300), "home.alpha", ""),
        (lambda d: d["transmission"][0].update(ratio=1e308), "transmission[0].ratio", "1e+308"),
        (lambda d: d["transmission"][0].update(ratio=1e-300), "transmission[0].ratio", "non-zero"),
        (lambda d: d.update(parallelogram_tolerance=1e-300), "parallelogram_tolerance", ""),
        (lambda d: d["loops"][0]["pulley"].update(radius=5e-324), "loops[0].pulley.radius", ""),
        (lambda d: d["frame"].update(x=[-1e300, 1e300]), "frame.x", "at most 1e+12"),
        (lambda d: d["motors"][0].update(torque_limit=1e200), "motors[0].torque_limit", ""),
    ],
)
def test_physically_absurd_values_are_refused_by_field(tmp_path, mutate, path, text):
    d = cdsmg_b()
    mutate(d)
    probs = problems(tmp_path, d)
    assert any(p == path and text in m for p, m in probs), probs


def test_huge_integers_given_to_parse_spec_are_refused_by_field():
    for big in (10**400, 10**5000):
        d = cdsmg_b()
        d["platform"]["mass"] = big
        d["cables"][0]["name"] = big
        with pytest.raises(RobotDefinitionError) as info:
            parse_spec(d)
        got = dict(info.value.problems)
        assert "an integer of about" in got["platform.mass"]
        assert "at most 200 characters" in got["cables[0].name"]


def test_huge_and_tiny_values_within_the_bounds_are_flagged_not_nan(tmp_path):
    # The extremes the format allows: every result finite or flagged.
    variants = [
        lambda d: d["platform"].update(mass=MAX_MAGNITUDE),
        lambda d: d["platform"].update(mass=MIN_POSITIVE),
        lambda d: d["platform"].update(inertia=[MAX_MAGNITUDE] * 3, center_of_mass=[0, 0, 1e6]),
        lambda d: [c.update(exit=[x * 1e9 for x in c["exit"]]) for c in d["cables"]],
        lambda d: d["cable_defaults"].update(tension_limits=[MIN_POSITIVE, MAX_MAGNITUDE]),
        lambda d: d.update(gravity=[0, 0, -MAX_MAGNITUDE]),
        lambda d: [dr.update(radius=MIN_POSITIVE) for dr in d["drums"]],
    ]
    for mutate in variants:
        d = cdsmg_b()
        d.pop("parallelograms")  # scaled exits break them; not the point here
        mutate(d)
        try:
            robot = ck.load_robot(write(tmp_path, d))
        except RobotDefinitionError as exc:  # a rank or geometry problem: named, fine
            assert exc.problems and exc.source
            continue
        assert_flagged(robot)


def test_pulley_axis_is_normalised_safely(tmp_path):
    for axis, expected in [
        ([1e308, 1e308, 0], [2**-0.5, 2**-0.5, 0]),
        ([1e-310, 0, 0], [1, 0, 0]),
        ([0, 0, 3], [0, 0, 1]),
    ]:
        d = cdsmg_b()
        d["loops"][0]["pulley"]["axis"] = axis
        robot = ck.load_robot(write(tmp_path, d))
        np.testing.assert_allclose(robot.pulley.axis, expected, rtol=1e-15, atol=1e-15)
    d = cdsmg_b()
    d["loops"][0]["pulley"]["axis"] = [0, 0, 0]
    assert ("loops[0].pulley.axis", "expected a non-zero vector") in problems(tmp_path, d)


# ----------------------------------------------------------------------------- size of the work
def many_cables(m):
    d = copy.deepcopy(BASE_DOCS["spatial-8"])
    rng = np.random.default_rng(m)
    cables = []
    for i in range(m):
        c = dict(d["cables"][i % 8])
        c["name"] = f"c{i}"
        c["exit"] = [float(x) for x in np.array(c["exit"]) + rng.normal(0, 0.05, 3)]
        cables.append(c)
    d["cables"] = cables
    return d


def test_a_thousand_cables_are_refused_at_once(tmp_path, capsys):
    p = write(tmp_path, many_cables(1000))
    t0 = time.perf_counter()
    assert main(["validate", str(p)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"{p}: cables: at most {MAX_CABLES} cable branches are supported, got 1000"]
    assert time.perf_counter() - t0 < 10
    assert main(["statics", str(p), "--position", "0", "0", "1.5", "--rpy", "0", "0", "0"]) == 1


def test_the_largest_robot_allowed_runs_ik_and_statics(tmp_path):
    robot = ck.load_robot(write(tmp_path, many_cables(MAX_CABLES)))
    assert robot.n_cables == MAX_CABLES
    assert_flagged(robot)


def test_the_largest_robot_allowed_has_its_workspace_refused_before_the_work(tmp_path, capsys):
    # 64 branches against 6 wrench components are C(64, 5) = 7.6e6 column subsets of W, a
    # facet test each at every point (about a day for a small grid): refused at once, by
    # the library and the CLI, before the subsets (5 GB) are made.
    from cablekit.errors import BudgetError
    from cablekit.workspace import evaluate_points, evaluate_workspace
    from cablekit.workspace.conditions import MAX_COLUMN_SUBSETS

    p = write(tmp_path, many_cables(MAX_CABLES))
    robot = ck.load_robot(p)
    n = len(robot.wrench_rows(None))
    assert math.comb(MAX_CABLES, n - 1) > MAX_COLUMN_SUBSETS
    t0 = time.perf_counter()
    for run in (
        lambda: evaluate_workspace(robot, points=(2, 2, 2), progress=False),
        lambda: evaluate_points(robot, [robot.home_position]),
    ):
        with pytest.raises(BudgetError, match=r"64 cable branches against 6 wrench components"):
            run()
    assert main(["workspace", str(p), "--points", "2", "2", "2", "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "7.6e6 column subsets" in err[0], err
    assert time.perf_counter() - t0 < 10


def test_a_file_of_many_problems_lists_fifty(tmp_path):
    d = cdsmg_b()
    d["cable_defaults"].update({f"k{i}": 1 for i in range(2000)})
    probs = problems(tmp_path, d)
    assert len(probs) == 51 and probs[-1] == ("", "... and 1950 more problems")
    fields = sorted(ck.model.spec.CableDefaults.model_fields)
    assert probs[0] == ("cable_defaults.k0", f"unknown key 'k0'; expected one of {fields}")


# ----------------------------------------------------------------------------- rank condition
def test_planar_body_with_spatial_motion_is_refused_with_the_fix(tmp_path, capsys):
    text = (ROOT / "examples/robots/planar-body-4.yaml").read_text()
    p = tmp_path / "pb.yaml"
    p.write_text(text.replace("motion: planar", "motion: spatial"))
    assert main(["validate", str(p)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert "statics: the full static model has 6 wrench rows" in err[0]
    assert "4 cable branches cannot balance them (it needs cables >= rows)" in err[0]
    assert "fix: give platform.motion: planar" in err[0]
    assert main(["statics", str(p), "--position", "0", "0", "0"]) == 1
    assert "LinAlgError" not in capsys.readouterr().err


def test_cdsmg_a_without_its_statics_block(tmp_path, capsys):
    text = re.sub(r"statics:\n(  .*\n)+", "", builtin_text("cdsmg-a"))
    p = tmp_path / "a.yaml"
    p.write_text(text)
    assert main(["validate", str(p)]) == 1
    err = capsys.readouterr().err.strip()
    assert "the full static model has 7 wrench rows (fx, fy, fz, mx, my, mz, pulley)" in err
    assert "fix: give statics: {model: translational, models: [translational]}" in err
    assert main(["statics", str(p), "--position", "0", "0", "1.2"]) == 1


def test_structural_rank_loss_is_refused(tmp_path):
    # Eight cables, but every anchor at P: no moment about P can be balanced.
    d = copy.deepcopy(BASE_DOCS["spatial-8"])
    for c in d["cables"]:
        c["anchor"] = [0.0, 0.0, 0.0]
    probs = problems(tmp_path, d)
    assert probs[0][0] == "statics"
    assert "wrench matrix has rank 3 < 6 rows (fx, fy, fz, mx, my, mz)" in probs[0][1]
    d["statics"] = {"model": "translational", "models": ["translational"]}
    assert ck.load_robot(write(tmp_path, d)).static_models == ("translational",)


def test_transmission_rank_names_the_motors(tmp_path):
    d = cdsmg_b()
    d["transmission"][3] = {"type": "shaft", "motor": "C", "drums": ["4", "5"], "ratio": 1e-6}
    d["transmission"][4] = {"type": "shaft", "motor": "D", "drums": ["6", "7"], "ratio": 1e6}
    assert ck.load_robot(write(tmp_path, d)).n_motors == 4  # ratios do not change the rank
    d = cdsmg_b()
    d["motors"].append({"name": "E"})
    d["transmission"][0] = {"type": "differential", "carrier": "E", "sun": "B", "output": "1"}
    d["transmission"][1] = {"type": "differential", "carrier": "E", "sun": "B", "output": "2"}
    d["transmission"][2] = {"type": "direct", "motor": "A", "drum": "3"}
    probs = problems(tmp_path, d)
    (msg,) = [m for p, m in probs if p == "transmission"]
    assert "rank 4 < 5 motors: the motor combination" in msg and "moves no drum" in msg


# ----------------------------------------------------------------------------- names
@pytest.mark.parametrize(
    ("name", "what"),
    [
        ("a\x1b]0;owned\x07", "control character U+001B"),
        ("b\nstatics: {model: translational}\n#", "control character U+000A"),
        ("tab\there", "control character U+0009"),
        ("evil\u202etxt", "invisible format character U+202E"),
        ("zero\u200bwidth", "invisible format character U+200B"),
        ("line\u2028sep", "line separator U+2028"),
        ("x" * 201, "at most 200 characters"),
    ],
)
def test_unsafe_names_are_refused_with_the_field(tmp_path, name, what):
    for where in ("name", "cable"):
        d = cdsmg_b()
        if where == "name":
            d["name"] = name
            path = "name"
        else:
            d["cables"][2]["name"] = name
            path = "cables[2].name"
        probs = problems(tmp_path, d)
        assert any(p == path and what in m for p, m in probs), probs
        assert all("\x1b" not in m and "\n" not in m for _, m in probs)


def test_a_surrogate_in_a_cable_name_is_refused_on_load(tmp_path, capsys):
    d = cdsmg_b()
    d["cables"][2]["name"] = "\udc80"
    p = tmp_path / "s.json"
    p.write_text(json.dumps(d))  # JSON escapes it as \udc80
    assert main(["ik", str(p), "--position", "0", "0", "1.2", "--csv"]) == 1
    err = capsys.readouterr().err
    assert "lone surrogate U+DC80" in err and "cables[2].name" in err
    with pytest.raises(RobotDefinitionError, match=r"cables\[2\]\.name: a name may not"):
        parse_spec(d)


def test_unicode_names_reach_csv_output(tmp_path, capsys):
    d = cdsmg_b()
    d["cables"][2]["name"] = "câble-3 ✓"
    d["parallelograms"][0]["sides"][1] = ["câble-3 ✓"]
    d["drums"][2]["name"] = "câble-3 ✓"
    d["transmission"][2]["drum"] = "câble-3 ✓"
    p = write(tmp_path, d)
    assert main(["ik", str(p), "--position", "0", "0", "1.2", "--csv"]) == 0
    assert "branch_lengths_câble-3 ✓" in capsys.readouterr().out


HOSTILE = st.text(
    alphabet=st.characters(
        blacklist_categories=("Cc", "Cf", "Cs", "Zl", "Zp"),
        blacklist_characters="",
    ),
    min_size=1,
    max_size=30,
).filter(lambda s: s.strip()) | st.sampled_from(
    [
        "b: {model: translational} #",
        "'quoted'",
        '"double"',
        "# comment",
        "key: value",
        "- item",
        "&anchor",
        "*alias",
        "!tag",
        "%directive",
        "@at",
        "`tick`",
        "{flow}",
        "[list]",
        "null",
        "true",
        "no",
        "1e5",
        "0x10",
        "~",
        " leading",
        "trailing ",
        "ünïcødé 名前 🚀",
        "...",
        "---",
    ]
)


@settings(max_examples=60, deadline=None)
@given(robot_name=HOSTILE, cable_name=HOSTILE, description=st.text(max_size=40))
def test_spec_to_yaml_round_trips_hostile_names(robot_name, cable_name, description):
    d = cdsmg_b()
    d["name"] = robot_name
    if cable_name in {c["name"] for c in d["cables"]}:
        cable_name = cable_name + "!"
    for c in d["cables"]:
        if c["name"] == "3":
            c["name"] = cable_name
    d["parallelograms"][0]["sides"][1] = [cable_name]
    d["drums"][2]["name"] = cable_name
    d["transmission"][2]["drum"] = cable_name
    try:
        spec = parse_spec(d)
    except RobotDefinitionError as exc:  # a description with a control character
        assert all(p == "description" for p, _ in exc.problems), exc.problems
        return
    text = spec_to_yaml(spec)
    again = parse_spec(yaml.safe_load(text))
    assert again == spec
    assert parse_spec(parse_yaml(text)) == spec
    # One robot file line per line of YAML: nothing the name held became a line of its own.
    assert all(not line.startswith("statics: {model: translational}") for line in text.splitlines())


# ----------------------------------------------------------------------------- properties
SPECIAL_NUMBERS = [
    0,
    -0.0,
    1,
    -1,
    5e-324,
    1e-320,
    1e-12,
    1e12,
    1e13,
    1e154,
    1e308,
    -1e308,
    float("inf"),
    float("-inf"),
    float("nan"),
    10**400,
    -(10**400),
    2**1024,
]
SPECIAL_TEXT = ["", " ", "\x1b]0;x\x07", "a\nb", "\u202e", "\udc80", "1e5", "2021-02-30", "~"]
SCALARS = st.one_of(
    st.sampled_from(SPECIAL_NUMBERS),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(10**20), max_value=10**20),
    st.booleans(),
    st.none(),
    st.sampled_from(SPECIAL_TEXT),
    st.text(max_size=8),
)
VALUES = st.recursive(
    SCALARS,
    lambda children: (
        st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=6), children, max_size=3)
    ),
    max_leaves=10,
)


def _paths(doc, prefix=()):
    yield prefix
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _paths(v, (*prefix, i))


def _mutate(doc, path, op, value):
    if not path:
        return value if op == "replace" else doc
    parent = doc
    for k in path[:-1]:
        parent = parent[k]
    last = path[-1]
    if op == "replace":
        parent[last] = value
    elif op == "delete":
        del parent[last]
    elif op == "duplicate" and isinstance(parent, list):
        parent.insert(last, copy.deepcopy(parent[last]))
    elif op == "extra" and isinstance(parent, dict):
        parent[f"extra_{last}"] = value
    elif (
        op == "scale"
        and isinstance(parent[last], int | float)
        and not isinstance(parent[last], bool)
    ):
        parent[last] = parent[last] * (value if isinstance(value, int | float) else 1e300)
    return doc


def _dump(doc, as_json: bool) -> str:
    if as_json:
        return json.dumps(doc)  # NaN and Infinity as JSON's non-standard words
    return yaml.dump(doc, Dumper=getattr(yaml, "CSafeDumper", yaml.SafeDumper), sort_keys=False)


def check_outcome(path: Path):
    """One load: a robot (then IK + statics finite or flagged) or an error naming the file."""
    try:
        robot = ck.load_robot(path)
    except RobotDefinitionError as exc:
        assert exc.source == str(path), exc
        assert exc.problems and all(isinstance(m, str) and m for _, m in exc.problems)
        assert "\x1b" not in str(exc)
        return None
    except CablekitError as exc:
        assert str(path) in str(exc), exc
        return None
    assert_flagged(robot)
    return robot


@settings(
    max_examples=50,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(data=st.data(), as_json=st.booleans())
def test_mutated_robot_files_load_or_fail_cleanly(data, as_json):
    name = data.draw(st.sampled_from(sorted(BASE_DOCS)), label="base")
    doc = copy.deepcopy(BASE_DOCS[name])
    for _ in range(data.draw(st.integers(1, 3), label="mutations")):
        path = data.draw(st.sampled_from(list(_paths(doc))), label="path")
        op = data.draw(
            st.sampled_from(["replace", "replace", "delete", "duplicate", "extra", "scale"]),
            label="op",
        )
        doc = _mutate(doc, path, op, data.draw(VALUES, label="value"))
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / ("robot.json" if as_json else "robot.yaml")
        try:
            text = _dump(doc, as_json)
        except (ValueError, TypeError):  # not dumpable (e.g. an int JSON cannot print)
            return
        p.write_text(text, encoding="utf-8", errors="surrogatepass")
        robot = check_outcome(p)
        if robot is not None and not as_json:
            # What the loader accepts, the schema accepts.
            validator().validate(read_yaml(p))


SNIPPETS = [
    b"&a ",
    b"*a",
    b"!!int ",
    b"!!python/object:os.system ",
    b"[" * 80,
    b"{",
    b"\x00",
    b"\x1b",
    b"\xed\xa0\x80",
    b"\xff",
    b"9" * 400,
    b"9" * 5000,
    b": ",
    b"- ",
    b"\n  ",
    b"#",
    b'"',
    b"'",
    b"<<: *a\n",
    b"~",
    b"1e400",
    b"-.inf",
    b"2021-02-30",
    b"? ",
    b"|\n",
    b"\t",
    b"\r",
    b"\xef\xbb\xbf",
]


@settings(
    max_examples=80,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
@given(data=st.data())
def test_damaged_robot_files_load_or_fail_cleanly(data):
    name = data.draw(st.sampled_from(sorted(SOURCES)), label="base")
    raw = bytearray(SOURCES[name].encode())
    for _ in range(data.draw(st.integers(1, 4), label="edits")):
        pos = data.draw(st.integers(0, len(raw)), label="at")
        op = data.draw(st.sampled_from(["insert", "delete", "truncate", "byte"]), label="op")
        if op == "insert":
            raw[pos:pos] = data.draw(st.sampled_from(SNIPPETS), label="snippet")
        elif op == "delete":
            del raw[pos : pos + data.draw(st.integers(1, 40), label="n")]
        elif op == "truncate":
            del raw[pos:]
        else:
            raw[pos:pos] = bytes([data.draw(st.integers(0, 255), label="byte")])
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / data.draw(st.sampled_from(["robot.yaml", "robot.json"]), label="file")
        p.write_bytes(bytes(raw))
        check_outcome(p)


# ----------------------------------------------------------------------------- schema
SCHEMA = json_schema()


@functools.cache
def validator():
    """A JSON Schema validator of the robot format (the schema is checked once)."""
    jsonschema = pytest.importorskip("jsonschema")
    cls = jsonschema.validators.validator_for(SCHEMA)
    cls.check_schema(SCHEMA)
    return cls(SCHEMA)


@pytest.mark.parametrize("source", sorted(SOURCES), ids=str)
def test_schema_accepts_every_example_and_builtin_as_the_loader_reads_it(source):
    validator().validate(BASE_DOCS[source])


def test_the_documented_validation_path(tmp_path):
    # docs/robot-format.md: validate what the loader reads, not PyYAML's YAML 1.1 reading.
    jsonschema = pytest.importorskip("jsonschema")
    p = ROOT / "examples/robots/planar-point-3.yaml"
    validator().validate(read_yaml(p))
    with pytest.raises(jsonschema.ValidationError, match="'5.0e4' is not valid"):
        validator().validate(yaml.safe_load(p.read_text()))


def test_schema_bounds_match_the_loader():
    jsonschema = pytest.importorskip("jsonschema")
    d = cdsmg_b()
    d["platform"]["mass"] = 1e13
    with pytest.raises(jsonschema.ValidationError):
        validator().validate(d)
    d["platform"]["mass"] = 1e12
    validator().validate(d)
    d["cables"] = many_cables(MAX_CABLES + 1)["cables"]
    with pytest.raises(jsonschema.ValidationError):
        validator().validate(d)
