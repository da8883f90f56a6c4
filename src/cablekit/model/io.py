"""Reading and writing robot files (YAML or JSON) and the built-in robots.

Every problem in a file is reported as a :class:`RobotDefinitionError` whose message
names the file and the field path (``cables[3].anchor: expected 3 numbers, got 2``), with a
did-you-mean for unknown keys.
"""

from __future__ import annotations

import difflib
import json
import re
import typing
from importlib import resources
from pathlib import Path

import yaml
from pydantic import BaseModel, ValidationError

from ..errors import RobotDefinitionError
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


class _Loader(yaml.SafeLoader):
    """SafeLoader that reads YAML 1.2 floats (``1e5``, ``2.0e-4``) as numbers.

    PyYAML follows YAML 1.1, where a float needs a dot and a signed exponent; robot files
    are written by people who type ``1e5``. A subclass, so the global loader is untouched.
    """


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


class DuplicateKeyError(yaml.MarkedYAMLError):
    """A mapping repeats a key (YAML would silently keep the last value)."""


def _construct_mapping(loader, node, deep=False):
    seen: dict = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        try:
            hash(key)
        except TypeError:
            continue  # let the base constructor report an unhashable key
        if key in seen:
            raise DuplicateKeyError(
                problem=f"duplicate key {key!r} (first at line {seen[key] + 1})",
                problem_mark=key_node.start_mark,
            )
        seen[key] = key_node.start_mark.line
    return loader.construct_mapping(node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def yaml_load(text: str):
    """Parse YAML text with YAML 1.2 float syntax."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass


def builtin_names() -> list[str]:
    """Names of the built-in robots (``cdsmg-a``, ``cdsmg-b``, ``cdsmg-c``, ...)."""
    files = resources.files(_LIBRARY).iterdir()
    return sorted(f.name[: -len(".yaml")] for f in files if f.name.endswith(".yaml"))


def builtin_text(name: str) -> str:
    """The robot file of a built-in robot, as text."""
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
            out += ("." if out else "") + str(item)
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


def _problems_from_validation(err: ValidationError) -> list[tuple[str, str]]:
    problems = []
    for e in err.errors(include_url=False):
        loc, parent = _resolve(e["loc"])
        path = _path(loc)
        kind = e["type"]
        if kind == "extra_forbidden":
            key = str(loc[-1]) if loc else ""
            msg = f"unknown key {key!r}"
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
                msg += f" (got {e['input']!r})"
        problems.append((path, msg))
    return problems


def parse_spec(data, source: str | None = None) -> RobotSpec:
    """Validate a mapping (parsed YAML/JSON) into a :class:`RobotSpec`."""
    if not isinstance(data, dict):
        raise RobotDefinitionError(
            f"expected a mapping of robot fields at the top level, got {type(data).__name__}",
            source,
        )
    try:
        return RobotSpec.model_validate(data)
    except ValidationError as err:
        raise RobotDefinitionError(_problems_from_validation(err), source) from None


def _json_object(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise RobotDefinitionError(f"JSON error: duplicate key {k!r} in an object")
        out[k] = v
    return out


def _parse_text(text: str, source: str, is_json: bool):
    try:
        if is_json:
            return json.loads(text, object_pairs_hook=_json_object)
        return yaml_load(text)
    except RobotDefinitionError as exc:  # a duplicate JSON key, without the source yet
        raise RobotDefinitionError(exc.problems, source) from None
    except json.JSONDecodeError as exc:
        raise RobotDefinitionError(
            f"JSON syntax error at line {exc.lineno}, column {exc.colno}: {exc.msg}", source
        ) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        what = getattr(exc, "problem", None) or str(exc)
        kind = "YAML error" if isinstance(exc, DuplicateKeyError) else "YAML syntax error"
        raise RobotDefinitionError(f"{kind}{where}: {what}", source) from None


def load_spec(path_or_name) -> tuple[RobotSpec, str]:
    """Read and validate a robot file or a built-in robot name.

    Returns
    -------
    spec : RobotSpec
    source : str
        The file path or ``builtin:NAME``.
    """
    if isinstance(path_or_name, str) and path_or_name in builtin_names():
        source = f"builtin:{path_or_name}"
        data = _parse_text(builtin_text(path_or_name), source, False)
        return parse_spec(data, source), source
    path = Path(path_or_name)
    source = str(path)
    if not path.exists():
        raise RobotDefinitionError(
            f"no such robot file or built-in robot {str(path_or_name)!r}; built-in robots "
            f"are {builtin_names()}"
        )
    if path.is_dir():
        raise RobotDefinitionError(f"{source} is a directory, expected a robot file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotDefinitionError(f"cannot read the file: {exc}", source) from None
    data = _parse_text(text, source, path.suffix.lower() == ".json")
    return parse_spec(data, source), source


_CACHE: dict[str, Robot] = {}


def load_robot(path_or_name) -> Robot:
    """Load a robot from a YAML/JSON file or a built-in name (``cdsmg-b``).

    A :class:`Robot` passes through unchanged. Built-in robots are compiled once and cached
    (they are immutable).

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
    """A robot file (YAML) for a spec; loading it gives the same robot."""
    data = spec.model_dump(mode="json", exclude_defaults=True)
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)
