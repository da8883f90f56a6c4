"""Reading and writing robot files (YAML or JSON) and the built-in robots.

Every problem in a file is reported as a :class:`RobotDefinitionError` whose message
names the file and the field path (``cables[3].anchor: expected 3 numbers, got 2``), with a
did-you-mean for unknown keys.
"""

from __future__ import annotations

import difflib
import typing
from importlib import resources

from pydantic import BaseModel, ValidationError

from ..errors import InputFileError, RobotDefinitionError
from ..inputs import (
    dump_yaml,
    input_path,
    parse_json,
    parse_yaml,
    path_kind,
    printable,
    read_document,
)
from .robot import Robot
from .spec import RobotSpec

__all__ = [
    "load_robot",
    "load_spec",
    "parse_spec",
    "builtin_names",
    "builtin_text",
    "spec_to_yaml",
]

_LIBRARY = "cablekit.model.library"


def yaml_load(text: str):
    """Parse YAML text with the safe loader of :mod:`cablekit.inputs` (YAML 1.2 floats).

    Raises
    ------
    InputFileError
        With the field path, the line and the column.
    """
    return parse_yaml(text)


def builtin_names() -> list[str]:
    """Names of the built-in robots (``cdsmg-a``, ``cdsmg-b``, ``cdsmg-c``, ...)."""
    files = resources.files(_LIBRARY).iterdir()
    return sorted(f.name[: -len(".yaml")] for f in files if f.name.endswith(".yaml"))


def builtin_text(name: str) -> str:
    """The robot file of a built-in robot, as text.

    Parameters
    ----------
    name : str
        A built-in robot's name (:func:`builtin_names`).

    Returns
    -------
    str
        The YAML text.
    """
    if name not in builtin_names():
        raise RobotDefinitionError(
            f"unknown built-in robot {name!r}; built-in robots are {builtin_names()}"
        )
    return resources.files(_LIBRARY).joinpath(f"{name}.yaml").read_text(encoding="utf-8")


def _path(loc) -> str:
    out = ""
    for item in loc:
        if isinstance(item, int):
            out += f"[{item}]"
        else:
            out += ("." if out else "") + printable(item, 40)
    return out


def _unwrap(tp):
    """Strip Annotated / Optional / Union-with-None from a type."""
    while True:
        origin = typing.get_origin(tp)
        if origin is typing.Annotated:
            tp = typing.get_args(tp)[0]
            continue
        if origin in (typing.Union, getattr(__import__("types"), "UnionType", None)):
            args = [a for a in typing.get_args(tp) if a is not type(None)]
            if len(args) == 1:
                tp = args[0]
                continue
            return args
        return tp


def _resolve(loc) -> tuple[list, type | None]:
    """Walk ``loc`` through the spec classes; drop discriminator tags from it.

    Returns the cleaned location and the model class of its last element's parent.
    """
    clean: list = []
    tp = RobotSpec
    i = 0
    loc = list(loc)
    while i < len(loc):
        item = loc[i]
        tp = _unwrap(tp)
        if isinstance(tp, list):  # a union: the next loc element is its tag
            by_tag = {}
            for a in tp:
                a = _unwrap(a)
                if isinstance(a, type) and issubclass(a, BaseModel) and "type" in a.model_fields:
                    tag = typing.get_args(a.model_fields["type"].annotation)
                    if tag:
                        by_tag[tag[0]] = a
            if isinstance(item, str) and item in by_tag:
                tp = by_tag[item]
                i += 1
                continue
            return clean + loc[i:], None
        if isinstance(item, int):
            if typing.get_origin(tp) is list:
                tp = typing.get_args(tp)[0]
            clean.append(item)
        elif isinstance(tp, type) and issubclass(tp, BaseModel):
            clean.append(item)
            if item in tp.model_fields:
                parent = tp
                tp = tp.model_fields[item].annotation
                if i == len(loc) - 1:
                    return clean, parent
            else:
                return clean + loc[i + 1 :], tp
        else:
            clean.append(item)
        i += 1
    return clean, None


MAX_PROBLEMS = 50
"""Most problems listed for one file; the rest are counted (a file of 100,000 unknown keys
gives 50 lines and a count)."""


def _problems_from_validation(err: ValidationError) -> list[tuple[str, str]]:
    problems = []
    errors = err.errors(include_url=False)
    for e in errors[:MAX_PROBLEMS]:
        loc, parent = _resolve(e["loc"])
        path = _path(loc)
        kind = e["type"]
        if kind == "extra_forbidden":
            key = str(loc[-1]) if loc else ""
            msg = f"unknown key {printable(repr(key), 60)}"
            if parent is not None:
                close = difflib.get_close_matches(key, list(parent.model_fields), n=1)
                if close:
                    msg += f"; did you mean {close[0]!r}?"
                else:
                    msg += f"; expected one of {sorted(parent.model_fields)}"
        elif kind == "missing":
            msg = "missing required key"
        elif kind == "union_tag_invalid":
            ctx = e.get("ctx", {})
            path = path + ".type" if path else "type"
            msg = (
                f"unknown part type {ctx.get('tag')!r}; expected one of {ctx.get('expected_tags')}"
            )
        elif kind == "union_tag_not_found":
            path = path + ".type" if path else "type"
            msg = "missing required key (one of 'direct', 'shaft', 'differential')"
        else:
            msg = e["msg"]
            if msg.startswith("Value error, "):
                msg = msg[len("Value error, ") :]
            if (
                "input" in e
                and kind not in ("value_error",)
                and not isinstance(e["input"], dict | list)
            ):
                msg += f" (got {shown(e['input'])})"
        problems.append((path, msg))
    if len(errors) > MAX_PROBLEMS:
        problems.append(("", f"... and {len(errors) - MAX_PROBLEMS} more problems"))
    return problems


def shown(value, limit: int = 80) -> str:
    """A short, printable repr of a user's value for a message (any size, any characters)."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 1000:
        return f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"
    return printable(repr(value), limit)


def _kind_of(data) -> str:
    words = {list: "a list", str: "a string", int: "an integer", float: "a number"}
    word = words.get(type(data), f"a {type(data).__name__}")
    return f"{word} {shown(data, 40)}" if isinstance(data, str | int | float) else word


def parse_spec(data, source: str | None = None) -> RobotSpec:
    """Validate a mapping (parsed YAML/JSON) into a :class:`RobotSpec`.

    Parameters
    ----------
    data : dict
        The parsed robot file.
    source : str, optional
        Where it came from (a path or ``builtin:NAME``), named in errors.

    Returns
    -------
    RobotSpec
    """
    if not isinstance(data, dict):
        raise RobotDefinitionError(
            "expected a mapping of robot fields (name, platform, home, cables, ...) at the "
            f"top level, got {_kind_of(data)}",
            source,
        )
    try:
        return RobotSpec.model_validate(data)
    except ValidationError as err:
        raise RobotDefinitionError(_problems_from_validation(err), source) from None


def _definition_error(exc: InputFileError, source: str) -> RobotDefinitionError:
    return RobotDefinitionError([(exc.field or "", exc.detail)], source)


def _parse_text(text: str, source: str, is_json: bool):
    """Parse robot-file text (JSON or YAML); problems as a :class:`RobotDefinitionError`."""
    try:
        return parse_json(text, source) if is_json else parse_yaml(text, source)
    except InputFileError as exc:
        raise _definition_error(exc, source) from None


def load_spec(path_or_name) -> tuple[RobotSpec, str]:
    """Read and validate a robot file or a built-in robot name.

    The file is read with the safe loader of :mod:`cablekit.inputs` (regular files only,
    at most :data:`~cablekit.inputs.DOCUMENT_MAX_BYTES`, no YAML tags, bounded aliases and
    nesting, integers within the float range).

    Parameters
    ----------
    path_or_name : str or path-like
        A robot file (YAML or JSON), or the name of a built-in robot.

    Returns
    -------
    spec : RobotSpec
    source : str
        The file path or ``builtin:NAME``.

    Raises
    ------
    RobotDefinitionError
        A missing or unreadable file, or every problem in it with its field path.
    InputError
        ``path_or_name`` is not a path or a name (an ``int``, ``None`` ...).
    """
    if isinstance(path_or_name, str) and path_or_name in builtin_names():
        source = f"builtin:{path_or_name}"
        data = _parse_text(builtin_text(path_or_name), source, False)
        return parse_spec(data, source), source
    path = input_path(path_or_name, "robot")
    source = printable(path, 300)
    kind = path_kind(path)
    if kind in ("missing", "broken symbolic link"):
        raise RobotDefinitionError(
            f"no such robot file or built-in robot {source!r}; built-in robots are "
            f"{builtin_names()}"
        )
    try:
        data = read_document(path, what="robot file")
    except InputFileError as exc:
        raise _definition_error(exc, source) from None
    if data is None:
        raise RobotDefinitionError(
            "the file is empty; expected a mapping of robot fields (name, platform, home, "
            "cables, ...)",
            source,
        )
    return parse_spec(data, source), source


_CACHE: dict[str, Robot] = {}


def load_robot(path_or_name) -> Robot:
    """Load a robot from a YAML/JSON file or a built-in name (``cdsmg-b``).

    A :class:`Robot` passes through unchanged. Built-in robots are compiled once and cached
    (they are immutable).

    Parameters
    ----------
    path_or_name : str, path-like or Robot
        A robot file (YAML or JSON), a built-in name (:func:`builtin_names`) or a robot.

    Raises
    ------
    RobotDefinitionError
        With the source and every problem found, each with its field path.
    """
    if isinstance(path_or_name, Robot):
        return path_or_name
    if isinstance(path_or_name, str) and path_or_name in _CACHE:
        return _CACHE[path_or_name]
    spec, source = load_spec(path_or_name)
    robot = Robot.from_spec(spec, source=source)
    if source.startswith("builtin:"):
        _CACHE[str(path_or_name)] = robot
    return robot


def spec_to_yaml(spec: RobotSpec) -> str:
    """A robot file (YAML) for a spec; loading it gives the same robot.

    Parameters
    ----------
    spec : RobotSpec
        A validated robot description.

    Returns
    -------
    str
    """
    data = spec.model_dump(mode="json", exclude_defaults=True)
    # The dumper quotes every string the loader would read as something else (1e5, 0x10).
    return dump_yaml(data, sort_keys=False, default_flow_style=None, width=100)
