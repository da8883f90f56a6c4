"""A safe subset of YAML: PyYAML's safe loader without explicit tags, dates, unbounded
aliases or unbounded nesting, with YAML 1.2 floats; every refusal has its field path,
line and column."""

from __future__ import annotations

import re

import yaml

from ..errors import InputFileError
from .text import FLOAT_MAX, KEY, MAX_INT_CHARS, field_path, line_column, printable, text_problem

__all__ = ["MAX_ALIAS_NODES", "MAX_DEPTH", "DuplicateKeyError", "dump_yaml", "parse_yaml"]

MAX_DEPTH = 64
"""Deepest nesting of lists and mappings in a YAML/JSON document (a robot file needs 5)."""

MAX_ALIAS_NODES = 10_000
"""Most nodes that YAML aliases may repeat in one document (an alias bomb is refused)."""

_INT = "tag:yaml.org,2002:int"
_FLOAT = "tag:yaml.org,2002:float"


class _Refusal(Exception):
    """A node the safe loader refuses; carries the node's mark and field path."""

    def __init__(self, reason: str, mark, field: str):
        super().__init__(reason)
        self.reason, self.mark, self.field = reason, mark, field


class DuplicateKeyError(yaml.MarkedYAMLError):
    """A mapping repeats a key (YAML would silently keep the last value)."""


if yaml.__with_libyaml__:
    # libyaml scans and parses (several times faster); the composer below stays in Python
    # so that every node passes the checks.
    from yaml.cyaml import CParser as _Events

    _BYTE_POSITIONS = True
else:  # pragma: no cover - PyYAML without libyaml

    class _Events(yaml.reader.Reader, yaml.scanner.Scanner, yaml.parser.Parser):
        def __init__(self, stream):
            yaml.reader.Reader.__init__(self, stream)
            yaml.scanner.Scanner.__init__(self)
            yaml.parser.Parser.__init__(self)

    _BYTE_POSITIONS = False


class _SafeLoader(
    yaml.composer.Composer, yaml.constructor.SafeConstructor, yaml.resolver.Resolver, _Events
):
    """PyYAML's safe loader without explicit tags, dates or unbounded aliases and nesting.

    The checks run while the document is composed (before any Python object is built), so
    a refused document costs no more than reading it, and each refusal knows its line,
    column and field path.
    """

    def __init__(self, stream, *, max_depth: int, max_alias_nodes: int):
        _Events.__init__(self, stream)
        yaml.composer.Composer.__init__(self)
        yaml.constructor.SafeConstructor.__init__(self)
        yaml.resolver.Resolver.__init__(self)
        self._labels: list = []
        self._size: dict[int, int] = {}  # id(node) -> nodes it holds, aliases expanded
        self._height: dict[int, int] = {}  # id(node) -> levels below it
        self._repeated = 0
        self._max_depth = max_depth
        self._max_alias_nodes = max_alias_nodes

    def _refuse(self, reason, mark, extra=None):
        labels = self._labels if extra is None else [*self._labels, extra]
        raise _Refusal(reason, mark, field_path(labels))

    def compose_node(self, parent, index):
        if parent is None:
            label = None
        elif isinstance(parent, yaml.MappingNode):
            if index is None:
                label = KEY
            else:
                label = index.value if isinstance(index, yaml.ScalarNode) else "?"
        else:
            label = index
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            return self._compose_alias(event, label)
        if event.tag is not None:
            self._refuse(
                f"explicit YAML tag {printable(event.tag, 60)!r} is not allowed; write the "
                "value plainly",
                event.start_mark,
                label,
            )
        self._labels.append(label)
        try:
            if len(self._labels) - 1 > self._max_depth:
                self._refuse(f"nested deeper than {self._max_depth} levels", event.start_mark)
            node = super().compose_node(parent, index)
            self._measure(node)
            if isinstance(node, yaml.ScalarNode):
                self._check_scalar(node)
        finally:
            self._labels.pop()
        return node

    def _compose_alias(self, event, label):
        name = printable(event.anchor, 40)
        node = self.anchors.get(event.anchor)
        if node is None:
            self._refuse(f"undefined alias *{name}", event.start_mark, label)
        if id(node) not in self._size:
            self._refuse(
                f"recursive alias *{name}: &{name} contains itself", event.start_mark, label
            )
        if len(self._labels) + self._height[id(node)] > self._max_depth:
            self._refuse(
                f"alias *{name} nests the document deeper than {self._max_depth} levels",
                event.start_mark,
                label,
            )
        self._repeated += self._size[id(node)]
        if self._repeated > self._max_alias_nodes:
            self._refuse(
                f"aliases repeat more than {self._max_alias_nodes:,} nodes (an alias bomb?); "
                "write the values out",
                event.start_mark,
                label,
            )
        self.get_event()
        return node

    def _measure(self, node) -> None:
        if isinstance(node, yaml.ScalarNode):
            children = ()
        elif isinstance(node, yaml.SequenceNode):
            children = node.value
        else:
            children = [n for pair in node.value for n in pair]
        self._size[id(node)] = 1 + sum(self._size[id(c)] for c in children)
        self._height[id(node)] = max((self._height[id(c)] + 1 for c in children), default=0)

    def _check_scalar(self, node) -> None:
        bad = text_problem(node.value)
        if bad:
            self._refuse(f"{bad} in a string", node.start_mark)
        if node.tag == _INT:
            if len(node.value) > MAX_INT_CHARS:
                self._refuse(
                    f"integer of {len(node.value)} digits is beyond the range of a float "
                    "(about 1.8e308)",
                    node.start_mark,
                )
            value = self._number(node, self.construct_yaml_int)
            if abs(value) > FLOAT_MAX:
                self._refuse(
                    f"integer {printable(node.value, 24)} is beyond the range of a float "
                    "(about 1.8e308)",
                    node.start_mark,
                )
        elif node.tag == _FLOAT:
            self._number(node, self.construct_yaml_float)

    def _number(self, node, construct):
        try:
            return construct(node)
        except (ValueError, OverflowError):  # '0x_', '._': the resolver's patterns allow them
            self._refuse(f"not a number: {printable(node.value, 40)!r}", node.start_mark)


_MERGE = "tag:yaml.org,2002:merge"


def _construct_mapping(loader, node, deep=False):
    seen: dict = {}
    for key_node, _ in node.value:
        if key_node.tag == _MERGE:  # `<<: *base`: merged keys may be overridden
            continue
        key = loader.construct_object(key_node, deep=True)
        try:
            hash(key)
        except TypeError:
            continue  # the base constructor reports an unhashable key
        if key in seen:
            raise DuplicateKeyError(
                problem=f"duplicate key {printable(repr(key), 60)} (first at line {seen[key] + 1})",
                problem_mark=key_node.start_mark,
            )
        seen[key] = key_node.start_mark.line
    return loader.construct_mapping(node, deep=deep)


# Implicit types: PyYAML's safe set without dates (a date is text here: no robot field is a
# date, and '2021-02-30' would raise inside PyYAML) and without the '=' value tag.
_DROPPED = {"tag:yaml.org,2002:timestamp", "tag:yaml.org,2002:value"}
_SafeLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in items if tag not in _DROPPED]
    for first, items in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
# YAML 1.2 floats: PyYAML follows YAML 1.1, where a float needs a dot and a signed
# exponent; people type 1e5 and 5.0e4.
_SafeLoader.add_implicit_resolver(
    _FLOAT,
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
_SafeLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


class _SafeDumper(getattr(yaml, "CSafeDumper", yaml.SafeDumper)):
    """PyYAML's safe dumper that resolves plain scalars as :class:`_SafeLoader` reads them,
    so a string such as ``1e5`` (a float in YAML 1.2) is written quoted."""


_SafeDumper.yaml_implicit_resolvers = {
    first: list(items) for first, items in yaml.SafeDumper.yaml_implicit_resolvers.items()
}
for _first, _items in _SafeLoader.yaml_implicit_resolvers.items():
    for _item in _items:
        if _item not in _SafeDumper.yaml_implicit_resolvers.setdefault(_first, []):
            _SafeDumper.yaml_implicit_resolvers[_first].append(_item)


def dump_yaml(data, **options) -> str:
    """YAML text of plain data (mappings, lists, strings, numbers, booleans, None) that
    :func:`parse_yaml` reads back as the same data, whatever the strings hold.

    Parameters
    ----------
    data : object
    **options
        Passed to :func:`yaml.dump` (``sort_keys``, ``default_flow_style``, ``width`` ...).
    """
    options.setdefault("allow_unicode", True)
    return yaml.dump(data, Dumper=_SafeDumper, **options)


def parse_yaml(
    text: str,
    source: str | None = None,
    *,
    max_depth: int = MAX_DEPTH,
    max_alias_nodes: int = MAX_ALIAS_NODES,
):
    """Parse YAML text with the safe subset of this module.

    Parameters
    ----------
    text : str
        The YAML document.
    source : str, optional
        Where it came from, named in errors.
    max_depth : int
        Deepest nesting of lists and mappings accepted.
    max_alias_nodes : int
        Most nodes that aliases may repeat in the document.

    Returns
    -------
    object
        ``None`` for an empty document.

    Raises
    ------
    InputFileError
        With the field path, the line and the column.
    """
    loader = None
    try:
        loader = _SafeLoader(text, max_depth=max_depth, max_alias_nodes=max_alias_nodes)
        return loader.get_single_data()
    except _Refusal as r:
        raise InputFileError(
            r.reason, source, field=r.field, line=r.mark.line + 1, column=r.mark.column + 1
        ) from None
    except yaml.reader.ReaderError as exc:
        buf = text.encode("utf-8", "surrogatepass") if _BYTE_POSITIONS else text
        line, col = line_column(buf, exc.position)
        ch = exc.character
        what = f"U+{ord(ch) if isinstance(ch, str) else ch:04X}" if ch not in (None, -1) else ""
        raise InputFileError(
            f"character {what} is not allowed in YAML text".replace("  ", " "),
            source,
            line=line,
            column=col,
        ) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = exc.problem or exc.context or "not YAML"
        kind = (
            "YAML error"
            if isinstance(exc, DuplicateKeyError | yaml.constructor.ConstructorError)
            else "YAML syntax error"
        )
        kw = {"line": mark.line + 1, "column": mark.column + 1} if mark else {}
        raise InputFileError(f"{kind}: {printable(what, 200)}", source, **kw) from None
    except yaml.YAMLError as exc:
        raise InputFileError(f"YAML error: {printable(exc, 200)}", source) from None
    except RecursionError:  # pragma: no cover - the depth limit comes first
        raise InputFileError(f"nested deeper than {max_depth} levels", source) from None
    finally:
        if loader is not None:
            loader.dispose()
