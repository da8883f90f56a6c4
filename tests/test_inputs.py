"""The safe loader of every input file (cablekit.inputs), and the input-file reproductions of
the fuzz campaigns through the CLI's main(argv): exit code 1 and one line naming the file,
the field and the reason, promptly, never a traceback or a hang."""

from __future__ import annotations

import io
import json
import os
import re
import socket
import stat
import sys
import threading
import time
import zipfile

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cablekit as ck
from cablekit import inputs
from cablekit.cli import main
from cablekit.errors import CablekitError, InputError, InputFileError, RobotDefinitionError
from cablekit.inputs import files as input_files
from cablekit.inputs import parse_json, parse_yaml, read_text, read_yaml
from cablekit.model.io import builtin_text

BOMB = (
    "a: &a [x, x, x, x, x, x, x, x, x, x]\n"
    "b: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
    "c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\n"
    "d: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]\n"
    "e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]\n"
    "f: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e, *e]\n"
    "g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f, *f]\n"
    "h: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g, *g]\n"
    "i: [*h, *h, *h, *h, *h, *h, *h, *h, *h, *h]\n"  # 1e9 strings once expanded
)


def finishes(fn, seconds=10.0, release=None):
    """Run ``fn`` in a thread; fail (and unblock it with ``release``) if it takes too long."""
    out = {}

    def target():
        try:
            out["value"] = fn()
        except BaseException as exc:  # noqa: BLE001 - handed to the test
            out["error"] = exc

    th = threading.Thread(target=target, daemon=True)
    t0 = time.perf_counter()
    th.start()
    th.join(seconds)
    if th.is_alive():
        if release is not None:
            release()
        th.join(5)
        pytest.fail(f"did not finish within {seconds} s")
    out["seconds"] = time.perf_counter() - t0
    return out


def cli(argv, capsys):
    """main(argv) -> (exit code, stdout, stderr lines)."""
    code = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return code, cap.out, [line for line in cap.err.splitlines() if line.strip()]


def one_line_error(argv, capsys, *needles):
    code, _, err = cli(argv, capsys)
    assert code == 1, err
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    for n in needles:
        assert n in err[0], err[0]
    return err[0]


def fifo(tmp_path, name="poses.csv"):
    if not hasattr(os, "mkfifo"):
        pytest.skip("no FIFOs on this system")
    p = tmp_path / name
    os.mkfifo(p)
    return p


def unblock(path):
    def release():
        try:
            os.close(os.open(path, os.O_WRONLY | os.O_NONBLOCK))
        except OSError:
            pass

    return release


# ----------------------------------------------------------------------------- YAML
def test_alias_bomb_is_refused_quickly():
    out = finishes(lambda: parse_yaml(BOMB, "bomb.yaml"), 10)
    err = out["error"]
    assert isinstance(err, InputFileError)
    assert "aliases repeat more than 10,000 nodes" in str(err)
    assert str(err).startswith("bomb.yaml: ") and err.line is not None
    assert out["seconds"] < 5


def test_aliases_within_the_budget_and_merge_keys_work():
    text = (
        "lim: &lim [1.0, 150.0]\n"
        "base: &base {stiffness: 1e5, tension_limits: *lim}\n"
        "cable: {<<: *base, stiffness: 2e5}\n"
    )
    data = parse_yaml(text)
    assert data["cable"] == {"stiffness": 2e5, "tension_limits": [1.0, 150.0]}
    # One more repetition than allowed is refused; the budget is a keyword.
    many = "a: &a [1, 2, 3, 4]\nb: [" + ", ".join(["*a"] * 3) + "]\n"
    assert parse_yaml(many, max_alias_nodes=15)["b"][2] == [1, 2, 3, 4]
    with pytest.raises(InputFileError, match=r"b\[2\]: aliases repeat more than 14"):
        parse_yaml(many, max_alias_nodes=14)


def test_recursive_alias_is_refused():
    with pytest.raises(InputFileError, match=r"a\[1\]: recursive alias \*a"):
        parse_yaml("a: &a [1, *a]\n")


@pytest.mark.parametrize(
    "text",
    [
        "x: " + "[" * 1000 + "]" * 1000,
        "x: " + "{a: " * 1000 + "}" * 1000,
        "".join("  " * i + "a:\n" for i in range(100)) + "  " * 100 + "1\n",
    ],
    ids=["flow-lists", "flow-maps", "block"],
)
def test_deep_nesting_is_refused_without_recursion_error(text):
    out = finishes(lambda: parse_yaml(text, "deep.yaml"), 20)
    assert isinstance(out["error"], InputFileError), out
    assert "nested deeper than 64 levels" in str(out["error"])


def test_alias_that_nests_too_deep_is_refused():
    inner = "[" * 40 + "1" + "]" * 40
    text = f"a: &a {inner}\nb: " + "[" * 30 + "*a" + "]" * 30
    with pytest.raises(InputFileError, match="alias \\*a nests the document deeper than 64"):
        parse_yaml(text)


@pytest.mark.parametrize(
    "value",
    [
        "!!int abc",
        "!!float abc",
        "!!bool maybe",
        "!!timestamp 2021-02-30",
        "!!python/object/apply:os.system ['true']",
        "!!binary aGVsbG8=",
        "!!set {a, b}",
        "!custom 1",
        "! 1",
    ],
)
def test_explicit_tags_are_refused_by_field(value):
    with pytest.raises(InputFileError) as info:
        parse_yaml(f"platform:\n  mass: {value}\n", "tags.yaml")
    err = info.value
    assert err.field == "platform.mass" and (err.line, err.column) == (2, 9)
    assert "explicit YAML tag" in str(err) and "is not allowed" in str(err)


def test_dates_are_text():
    assert parse_yaml("t: 2021-02-30\nu: 2021-02-03 10:00:00\n") == {
        "t": "2021-02-30",
        "u": "2021-02-03 10:00:00",
    }


@pytest.mark.parametrize("digits", [400, 4301, 100_000])
def test_integers_beyond_the_float_range_are_refused_by_field(digits):
    text = "platform:\n  mass: " + "9" * digits + "\n"
    with pytest.raises(InputFileError, match=rf"platform\.mass: integer of {digits} digits"):
        parse_yaml(text, "big.yaml")
    with pytest.raises(InputFileError, match=rf"platform\.mass: integer of {digits} digits"):
        parse_json('{"platform": {"mass": ' + "9" * digits + "}}", "big.json")


def test_integers_in_range_and_hex_beyond_it():
    assert parse_yaml("a: " + "9" * 300) == {"a": int("9" * 300)}  # < 1.8e308
    with pytest.raises(InputFileError, match="a: integer 0xfff"):
        parse_yaml("a: 0x" + "f" * 300)


@pytest.mark.parametrize("value", ["0x_", "0b_", "._"])
def test_malformed_numbers_that_pyyaml_resolves_are_refused(value):
    with pytest.raises(InputFileError, match=f"x: not a number: '{value}'"):
        parse_yaml(f"x: {value}")


@pytest.mark.parametrize(
    ("text", "what"),
    [
        ('name: "a\\e]0;title\\a"', "control character U+001B"),
        # libyaml refuses the escape itself; PyYAML's parser makes a lone surrogate of it.
        ('name: "\\ud800"', "lone surrogate U+D800|invalid Unicode character escape"),
        ('name: "a\\x85b"', "control character U+0085"),
    ],
)
def test_escaped_control_characters_are_refused(text, what):
    pattern = "|".join(
        re.escape(f"name: {w} in a string") if w.startswith(("lone", "control")) else re.escape(w)
        for w in what.split("|")
    )
    with pytest.raises(InputFileError, match=pattern):
        parse_yaml(text)


def test_raw_control_characters_are_refused_with_their_place():
    with pytest.raises(InputFileError, match=r"U\+001B is not allowed .*\(line 2, column 4\)"):
        parse_yaml("a: 1\nb: \x1b[31mred\n")


def test_yaml_1_2_floats_and_duplicate_keys():
    assert parse_yaml("a: 1e5\nb: 5.0e4\nc: -2.5E-3\n") == {"a": 1e5, "b": 5e4, "c": -2.5e-3}
    with pytest.raises(InputFileError, match=r"duplicate key 'a' .*\(line 2, column 1\)"):
        parse_yaml("a: 1\na: 2\n")


# ----------------------------------------------------------------------------- JSON
def test_json_depth_is_checked_before_parsing():
    text = "[" * 100_000 + "]" * 100_000
    with pytest.raises(InputFileError, match=r"nested deeper than 64 levels \(line 1, column 65"):
        parse_json(text)
    # Brackets inside strings do not count.
    assert parse_json('{"a": "' + "[" * 100 + '"}') == {"a": "[" * 100}


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('{"a": [1, NaN]}', r"a\[1\]: NaN is not a JSON number"),
        ('{"a": {"b": -Infinity}}', r"a\.b: -Infinity is not a JSON number"),
        ('{"a": {"x": 1, "x": 2}}', r"a: duplicate key 'x' in an object"),
        ('{"n": "\\u001b]0;t"}', r"n: control character U\+001B in a string"),
        ('{"n": ["\\udc80"]}', r"n\[0\]: lone surrogate U\+DC80"),
        ('{"a": 1,}', r"JSON syntax error: .*\(line 1, column 9\)"),
    ],
)
def test_json_values_are_refused_by_field(text, message):
    with pytest.raises(InputFileError, match=message):
        parse_json(text, "x.json")


# ----------------------------------------------------------------------------- files
def test_encoding_errors_name_the_place(tmp_path):
    p = tmp_path / "latin1.yaml"
    p.write_bytes(b"name: x\ndescription: caf\xe9\n")
    with pytest.raises(InputFileError, match=r"not UTF-8 text: byte 0xe9 .*\(line 2, column 17\)"):
        read_text(p)
    p.write_bytes("name: x\n".encode("utf-16"))
    with pytest.raises(InputFileError, match="UTF-16 text; save the file as UTF-8"):
        read_text(p)
    p.write_bytes(b"\x7fELF\x02\x01\x01\x00\x00binary")
    with pytest.raises(InputFileError, match=r"a NUL byte: a binary file.*\(line 1, column 8\)"):
        read_text(p)
    p.write_bytes(b"\xef\xbb\xbfname: x\n")  # a byte-order mark is fine
    assert read_yaml(p) == {"name": "x"}


def test_fifo_is_refused_without_opening_it(tmp_path):
    p = fifo(tmp_path, "robot.yaml")
    out = finishes(lambda: read_text(p), 10, release=unblock(p))
    assert isinstance(out["error"], InputFileError)
    assert "is a FIFO (named pipe), expected an input file (a regular file)" in str(out["error"])


def test_a_file_swapped_for_a_fifo_after_the_check_is_refused(tmp_path, monkeypatch):
    # The check before opening saw a regular file; the path is a FIFO when it is opened
    # (non-blocking, so no hang) and the check after opening refuses it.
    p = fifo(tmp_path, "swapped.csv")
    regular = tmp_path / "regular.csv"
    regular.write_text("x\n1\n")
    real_stat = os.stat
    monkeypatch.setattr(
        input_files.os, "stat", lambda q, *a, **k: real_stat(regular if str(q) == str(p) else q)
    )
    out = finishes(lambda: read_text(p), 10, release=unblock(p))
    assert isinstance(out["error"], InputFileError)
    assert "is a FIFO" in str(out["error"])


def test_devices_folders_and_sockets_are_refused(tmp_path):
    with pytest.raises(InputFileError, match="is a character device"):
        read_text("/dev/null")
    with pytest.raises(InputFileError, match="is a directory"):
        read_text(tmp_path)
    if hasattr(socket, "AF_UNIX"):
        path = tmp_path / "s"
        with socket.socket(socket.AF_UNIX) as s:
            try:
                s.bind(str(path))
            except OSError:
                pytest.skip("cannot bind a unix socket here")
            with pytest.raises(InputFileError, match="is a socket"):
                read_text(path)


def test_size_limit_and_its_overrides(tmp_path, monkeypatch):
    p = tmp_path / "huge.yaml"
    with open(p, "wb") as f:  # sparse: 5 MiB of size, no data written
        f.truncate(5 * 2**20)
    with pytest.raises(InputFileError, match="5.0 MiB is over the 4.0 MiB limit for a robot"):
        read_text(p, what="robot file")
    with pytest.raises(InputFileError, match="a NUL byte"):  # read when allowed
        read_text(p, max_bytes=6 * 2**20)
    monkeypatch.setenv(inputs.MAX_BYTES_ENV, "1k")
    small = tmp_path / "small.yaml"
    small.write_text("a: " + "x" * 2000)
    with pytest.raises(InputFileError, match="over the 1.0 KiB limit"):
        read_text(small)
    monkeypatch.setenv(inputs.MAX_BYTES_ENV, "lots")
    with pytest.raises(InputError, match="CABLEKIT_MAX_INPUT_BYTES: expected a positive number"):
        read_text(small)


def test_a_proc_file_of_size_zero_is_read_within_the_limit():
    if not os.path.exists("/proc/self/status"):
        pytest.skip("no /proc")
    assert os.stat("/proc/self/status").st_size == 0
    with pytest.raises(InputFileError, match="over the 10 bytes limit"):
        read_text("/proc/self/status", max_bytes=10)


def test_too_long_and_odd_paths(tmp_path):
    with pytest.raises(InputFileError, match="file name too long for the system"):
        read_text(tmp_path / ("a" * 300 + ".yaml"))
    with pytest.raises(InputError, match="contains a NUL character"):
        read_text("a\x00b.yaml")
    for bad in (123, None, 1.5, ["a.yaml"], object()):
        with pytest.raises(InputError, match="expected a file path"):
            read_text(bad)
    with pytest.raises(InputFileError, match=r"no such file \(expected an input file\)"):
        read_text(tmp_path / "missing.yaml")


def test_file_names_with_escapes_are_shown_escaped(tmp_path):
    p = tmp_path / "\x1b]0;owned\x07.yaml"
    with pytest.raises(InputFileError) as info:
        read_text(p)
    assert "\x1b" not in str(info.value) and "\\x1b]0;owned\\x07.yaml" in str(info.value)


def test_path_kind(tmp_path):
    (tmp_path / "f").write_text("")
    os.symlink(tmp_path / "nowhere", tmp_path / "dangling")
    assert inputs.path_kind(tmp_path / "f") == "file"
    assert inputs.path_kind(tmp_path) == "directory"
    assert inputs.path_kind(tmp_path / "missing") == "missing"
    assert inputs.path_kind(tmp_path / "dangling") == "broken symbolic link"
    assert inputs.path_kind("/dev/null") == "character device"


# ----------------------------------------------------------------------------- robot files
def test_robot_file_problems_name_the_file_and_the_field(tmp_path):
    p = tmp_path / "r.yaml"
    p.write_text(builtin_text("cdsmg-b").replace("mass: 8.0", "mass: !!int abc", 1))
    with pytest.raises(RobotDefinitionError) as info:
        ck.load_robot(p)
    assert info.value.source == str(p)
    assert info.value.problems[0][0] == "platform.mass"
    for text, reason in [("", "the file is empty"), ("\n# only a comment\n", "the file is empty")]:
        p.write_text(text)
        with pytest.raises(RobotDefinitionError, match=f"r.yaml: {reason}"):
            ck.load_robot(p)
    p.write_text("just some words")
    with pytest.raises(RobotDefinitionError, match="got a string 'just some words'"):
        ck.load_robot(p)


@pytest.mark.parametrize("bad", [123, None, 2.5, ["cdsmg-b"], {"name": "x"}])
def test_load_robot_refuses_non_paths(bad):
    with pytest.raises(InputError, match="robot: expected a file path"):
        ck.load_robot(bad)


def test_load_robot_accepts_bytes_and_pathlike(tmp_path):
    p = tmp_path / "r.yaml"
    p.write_text(builtin_text("cdsmg-b"))
    assert ck.load_robot(os.fsencode(p)).name == "cdsmg-b"
    assert ck.load_robot(p).name == "cdsmg-b"


def test_robot_fifo_huge_file_and_long_name(tmp_path, capsys):
    p = fifo(tmp_path, "robot.yaml")
    out = finishes(lambda: cli(["validate", p], capsys), 10, release=unblock(p))
    code, _, err = out["value"]
    assert code == 1 and len(err) == 1 and "is a FIFO" in err[0] and "robot.yaml" in err[0]
    huge = tmp_path / "huge.yaml"
    with open(huge, "wb") as f:
        f.truncate(2**31)
    one_line_error(["validate", huge], capsys, "huge.yaml", "2048.0 MiB is over the 4.0 MiB")
    one_line_error(["ik", "a" * 5000, "--position", 0, 0, 1.2], capsys, "file name too long")


# ----------------------------------------------------------------------------- CLI reproductions
def robot_file(tmp_path, old, new, name="r.yaml"):
    text = builtin_text("cdsmg-b")
    assert old in text
    p = tmp_path / name
    p.write_text(text.replace(old, new, 1))
    return p


def test_validate_an_integer_of_400_digits(tmp_path, capsys):
    p = robot_file(tmp_path, "mass: 8.0", "mass: " + "7" * 400)
    line = one_line_error(["validate", p], capsys, str(p), "platform.mass", "integer of 400")
    assert "(line " in line


def test_validate_int_tag(tmp_path, capsys):
    p = robot_file(tmp_path, "mass: 8.0", "mass: !!int abc")
    one_line_error(["validate", p], capsys, str(p), "platform.mass: explicit YAML tag")


def test_validate_nesting_1000_deep(tmp_path, capsys):
    p = robot_file(tmp_path, "mass: 8.0", "mass: " + "[" * 1000 + "]" * 1000)
    one_line_error(["validate", p], capsys, str(p), "nested deeper than 64 levels")
    j = tmp_path / "deep.json"
    j.write_text('{"name": ' + "[" * 1000 + "]" * 1000 + "}")
    one_line_error(["validate", j], capsys, str(j), "nested deeper than 64 levels")


def test_validate_alias_bomb(tmp_path, capsys):
    p = tmp_path / "bomb.yaml"
    p.write_text(BOMB.replace("i: [", "description: [") + builtin_text("cdsmg-b"))
    out = finishes(lambda: cli(["validate", p], capsys), 15)
    code, _, err = out["value"]
    assert code == 1 and len(err) == 1 and "alias bomb" in err[0]


def test_trajectory_waypoints_with_an_impossible_date(tmp_path, capsys):
    p = tmp_path / "wp.yaml"
    p.write_text(
        "waypoints:\n"
        "  - {t: 0, position: [0, 0, 1.0], alpha: 0}\n"
        "  - {t: 2021-02-30, position: [0, 0, 1.4], alpha: 0}\n"
    )
    one_line_error(
        ["trajectory", "cdsmg-b", "--waypoints", p, "--json"],
        capsys,
        str(p),
        "waypoints[1].t: expected a number, got '2021-02-30'",
    )
    p.write_text(p.read_text().replace("t: 2021-02-30", "t: !!timestamp 2021-02-30"))
    one_line_error(
        ["trajectory", "cdsmg-b", "--waypoints", p, "--json"],
        capsys,
        "waypoints[1].t: explicit YAML tag",
    )


def test_waypoint_name_with_a_terminal_escape(tmp_path):
    p = tmp_path / "wp.yaml"
    p.write_text(
        'name: "a\\nb"\nwaypoints:\n  - {t: 0, position: [0, 0, 1.0], alpha: 0}\n'
        "  - {t: 1, position: [0, 0, 1.4], alpha: 0}\n"
    )
    from cablekit.trajectory.waypoints import load_waypoints

    with pytest.raises(InputError, match="name: a name may not contain a control character"):
        load_waypoints(p)


def truncated_npz(tmp_path):
    x = np.linspace(-1, 1, 5)
    buf = io.BytesIO()
    np.savez_compressed(
        buf, x=x, y=x, z=x + 1.5, mask=np.ones((5, 5, 5), bool), margin=np.ones((5, 5, 5))
    )
    whole = tmp_path / "whole.npz"
    whole.write_bytes(buf.getvalue())
    cut = tmp_path / "truncated.npz"
    cut.write_bytes(buf.getvalue()[: len(buf.getvalue()) // 2])
    return whole, cut


def test_view_a_truncated_workspace(tmp_path, capsys):
    pytest.importorskip("plotly")
    whole, cut = truncated_npz(tmp_path)
    out = tmp_path / "view.html"
    one_line_error(
        ["view", "cdsmg-b", "--workspace", cut, "--out", out],
        capsys,
        str(cut),
        "not a cablekit workspace file",
    )
    assert not out.exists()
    foreign = tmp_path / "foreign.npz"
    foreign.write_bytes(b"PK\x03\x04 not really a zip file at all")
    one_line_error(
        ["view", "cdsmg-b", "--workspace", foreign, "--out", out],
        capsys,
        "not a cablekit workspace file",
    )


def test_workspace_files_that_are_not_workspaces(tmp_path):
    from cablekit.viewer.inputs import read_workspace

    whole, _ = truncated_npz(tmp_path)
    assert set(read_workspace(whole)) >= {"x", "y", "z", "mask", "margin"}
    bad = tmp_path / "bad.npz"
    np.savez(bad, x=np.zeros((2, 2)), y=np.zeros(2), z=np.zeros(2), mask=np.ones((2, 2, 2)))
    with pytest.raises(InputFileError, match="x: expected a 1-D array of finite numbers"):
        read_workspace(bad)
    np.savez(bad, x=np.zeros(2), y=np.zeros(2), z=np.zeros(2), mask=np.ones((2, 2)))
    with pytest.raises(InputFileError, match=r"mask: expected shape \(2, 2, 2\)"):
        read_workspace(bad)
    np.save(tmp_path / "single.npy", np.zeros(3))
    os.replace(tmp_path / "single.npy", tmp_path / "single.npz")
    with pytest.raises(InputFileError, match="not a zip archive"):
        read_workspace(tmp_path / "single.npz")
    # A small archive that unpacks to more than the limit is refused before unpacking.
    zbomb = tmp_path / "zbomb.npz"
    with zipfile.ZipFile(zbomb, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("mask.npy", b"\x00" * (3 * 2**20))
    os.environ[inputs.MAX_BYTES_ENV] = "1M"
    try:
        with pytest.raises(InputFileError, match="unpacks to 3.0 MiB, over the 1.0 MiB"):
            read_workspace(zbomb)
    finally:
        del os.environ[inputs.MAX_BYTES_ENV]
    folder = tmp_path / "ws.zarr"
    folder.mkdir()
    with pytest.raises(InputFileError, match="not a cablekit workspace file"):
        read_workspace(folder)
    nc = fifo(tmp_path, "ws.nc")
    with pytest.raises(InputFileError, match="is a FIFO"):
        read_workspace(nc)


def test_ik_poses_from_a_fifo(tmp_path, capsys):
    p = fifo(tmp_path)
    out = finishes(lambda: cli(["ik", "cdsmg-b", "--poses", p, "--json"], capsys), 10, unblock(p))
    code, _, err = out["value"]
    assert code == 1 and len(err) == 1, err
    assert "poses.csv" in err[0] and "is a FIFO" in err[0]


@pytest.mark.parametrize(
    ("content", "needle"),
    [
        (b"x,y,z\n" + b"\xff\xfe\n", "not UTF-8 text"),
        (b"x,y,z\n0,0,1.2\n0,0,\x1b[2J\n", "control character U+001B"),
        (b'x,y,z\n"0,0,1.2\n' + b"1" * 200_000 + b"\n", "not a CSV table"),
        (b"x,y,z\n0,0,1" + b"0" * 400 + b"\n", "expected a finite number"),
    ],
    ids=["encoding", "escape", "huge-field", "overflow"],
)
def test_pose_tables_with_bad_content(tmp_path, capsys, content, needle):
    p = tmp_path / "poses.csv"
    p.write_bytes(content)
    one_line_error(["ik", "cdsmg-b", "--poses", p, "--json"], capsys, str(p), needle)


def test_fk_and_motor_logs_read_safely(tmp_path, capsys):
    p = fifo(tmp_path, "angles.csv")
    out = finishes(lambda: cli(["fk", "cdsmg-b", "--poses", p], capsys), 10, unblock(p))
    assert out["value"][0] == 1 and "is a FIFO" in out["value"][2][0]
    from cablekit.trajectory.reconstruct import read_motor_log

    with pytest.raises(InputError, match="motor log: expected a file path"):
        read_motor_log(42, ck.load_robot("cdsmg-b"))


def test_design_space_alias_bomb(tmp_path, capsys):
    p = tmp_path / "space.yaml"
    p.write_text(BOMB)
    out = finishes(
        lambda: cli(
            ["design", "optimize", "cdsmg-b", "--space", p, "--out", tmp_path / "o"], capsys
        ),
        15,
    )
    code, _, err = out["value"]
    assert code == 1 and len(err) == 1, err
    assert str(p) in err[0] and "alias bomb" in err[0]
    assert out["seconds"] < 10
    assert not (tmp_path / "o").exists()


def test_simulate_profile_json_is_read_safely(tmp_path):
    from cablekit.cli.simulate import load_trajectory_file

    p = tmp_path / "profile.json"
    p.write_text('{"data": {"t": [0, 1], "x": [0, NaN]}}')
    with pytest.raises(InputFileError, match=r"data\.x\[1\]: NaN is not a JSON number"):
        load_trajectory_file(p)
    p.write_text(json.dumps({"data": {"t": [0, 1]}}) + "[" * 100)
    with pytest.raises(InputFileError, match="nested deeper|JSON syntax error"):
        load_trajectory_file(p)


def test_every_input_error_is_a_cablekit_error():
    assert issubclass(InputFileError, CablekitError) and issubclass(InputFileError, ValueError)
    assert stat.S_ISREG(os.stat(__file__).st_mode)
    assert sys.float_info.max < 10**309


@settings(max_examples=200, deadline=None)
@given(
    st.dictionaries(
        st.text(alphabet=st.characters(blacklist_categories=("Cc", "Cs")), max_size=12),
        st.text(alphabet=st.characters(blacklist_categories=("Cc", "Cs")), max_size=12)
        | st.sampled_from(["1e5", "5.0e4", "0x10", "2021-02-30", "=", "no", "~", "1:30", ".5"]),
        max_size=4,
    )
)
def test_dump_yaml_reads_back_as_written(data):
    # Strings the YAML 1.2 loader would read as numbers, dates or booleans come out quoted.
    assert parse_yaml(inputs.dump_yaml(data)) == data
