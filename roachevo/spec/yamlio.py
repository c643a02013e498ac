"""Safe YAML reading with source positions, and canonical YAML writing.

Only PyYAML's safe loader is used, so no tag can construct a Python object. Numbers such as
``1e-3`` are read as floats (YAML 1.2 style), not strings as YAML 1.1 would. Alias "bombs"
are refused by bounding the size of the document once aliases are expanded.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import yaml

from roachevo.errors import RoachevoError

MAX_BYTES = 1_000_000
MAX_EXPANDED_NODES = 100_000

Key = str | int
Where = tuple[Key, ...]


class YamlProblem(RoachevoError):
    """The text is not a readable YAML document; carries a 1-based position when known."""

    def __init__(self, message: str, line: int | None = None, column: int | None = None):
        super().__init__(message)
        self.message = message
        self.line = line
        self.column = column


FLOAT = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)
"""Also floats: ``1e-3``, ``5E+2`` and ``.5`` (YAML 1.2 style)."""


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader, reading :data:`FLOAT` as floats; its error messages name the
    offending character or alias, so a document libyaml refuses is read again with it."""


class _FastLoader(getattr(yaml, "CSafeLoader", _Loader)):  # type: ignore[misc]
    """The same rules on libyaml's parser where PyYAML was built with it: the same nodes and
    marks, terser messages, 7x faster (flat-straight.yaml: 5.2 -> 0.7 ms)."""


for _cls in {_Loader, _FastLoader}:
    _cls.add_implicit_resolver("tag:yaml.org,2002:float", FLOAT, list("-+0123456789."))


@dataclass
class Document:
    """Parsed data plus the 1-based (line, column) of every key and value in the source."""

    data: Any
    key_marks: dict[Where, tuple[int, int]]
    value_marks: dict[Where, tuple[int, int]]


def parse(text: str) -> Document:
    """Parse one YAML document safely, recording where each key and value starts."""
    if len(text) > MAX_BYTES:
        raise YamlProblem(f"file is larger than {MAX_BYTES // 1000} kB; a spec is much smaller")
    if _FastLoader is not _Loader:
        try:
            return _parse_with(_FastLoader, text)
        except YamlProblem:
            pass  # the problem is said in PyYAML's words, which name what was found
    return _parse_with(_Loader, text)


def _parse_with(loader_class: type[yaml.SafeLoader], text: str) -> Document:
    try:
        loader = loader_class(text)
    except yaml.YAMLError as exc:
        raise YamlProblem(f"invalid YAML: {exc}") from None
    try:
        node = loader.get_single_node()
        if node is None:
            return Document(None, {}, {})
        _check_size(node)
        data = loader.construct_document(node)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        reason = " ".join(str(p) for p in (exc.context, exc.problem) if p)
        if mark is None:
            raise YamlProblem(f"invalid YAML: {reason}") from None
        raise YamlProblem(f"invalid YAML: {reason}", mark.line + 1, mark.column + 1) from None
    except yaml.YAMLError as exc:
        raise YamlProblem(f"invalid YAML: {exc}") from None
    finally:
        loader.dispose()
    doc = Document(data, {}, {})
    _record_marks(node, (), doc)
    return doc


def _check_size(root: yaml.Node) -> None:
    """Refuse documents whose alias-expanded size is absurd (the "billion laughs")."""
    sizes: dict[int, int] = {}

    def size(node: yaml.Node, depth: int) -> int:
        if depth > 64:
            raise YamlProblem("YAML nesting is deeper than 64 levels")
        if id(node) in sizes:
            return sizes[id(node)]
        total = 1
        if isinstance(node, yaml.MappingNode):
            total += sum(size(k, depth + 1) + size(v, depth + 1) for k, v in node.value)
        elif isinstance(node, yaml.SequenceNode):
            total += sum(size(v, depth + 1) for v in node.value)
        sizes[id(node)] = total
        if total > MAX_EXPANDED_NODES:
            raise YamlProblem(
                f"document expands to more than {MAX_EXPANDED_NODES} nodes (alias bomb?)"
            )
        return total

    size(root, 0)


def _record_marks(node: yaml.Node, where: Where, doc: Document) -> None:
    doc.value_marks.setdefault(where, (node.start_mark.line + 1, node.start_mark.column + 1))
    if isinstance(node, yaml.MappingNode):
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode):
                continue
            key = key_node.value
            mark = key_node.start_mark
            doc.key_marks.setdefault(where + (key,), (mark.line + 1, mark.column + 1))
            _record_marks(value_node, where + (key,), doc)
    elif isinstance(node, yaml.SequenceNode):
        for index, item in enumerate(node.value):
            _record_marks(item, where + (index,), doc)


def parse_value(text: str) -> Any:
    """Parse a command-line value (``--set key=VALUE``) with the same rules as a file."""
    return parse(text).data if text.strip() else ""


def dump(data: Any) -> str:
    """Block-style YAML, keys in model order, readable by :func:`parse` to the same data."""
    return yaml.dump(
        data, Dumper=yaml.SafeDumper, sort_keys=False, default_flow_style=False, allow_unicode=True
    )
