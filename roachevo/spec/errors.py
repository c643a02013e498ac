"""Turn pydantic validation errors into ``field.path (line N, column M): message`` problems."""

from __future__ import annotations

import difflib
import re
import typing
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel, ValidationError

from roachevo.errors import RoachevoError
from roachevo.spec.base import union_members
from roachevo.spec.yamlio import Document, Where

_PLAIN_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


@dataclass(frozen=True)
class SpecProblem:
    """One problem of a spec: where it is and what is wrong."""

    path: str
    message: str
    line: int | None = None
    column: int | None = None
    origin: str = "file"

    def __str__(self) -> str:
        if self.origin == "--set":
            return f"{self.path} (--set): {self.message}"
        if self.line is not None:
            return f"{self.path} (line {self.line}, column {self.column}): {self.message}"
        return f"{self.path}: {self.message}"


class SpecError(RoachevoError):
    """A spec that cannot be used; ``problems`` lists every problem found, in file order."""

    def __init__(self, source: str, problems: list[SpecProblem]):
        self.source = source
        self.problems = problems
        super().__init__(f"{source}: {len(problems)} problem(s)\n" + self.report())

    def report(self) -> str:
        """One line per problem."""
        return "\n".join(str(p) for p in self.problems)

    def lines(self) -> list[str]:
        """``SOURCE: PROBLEM``, one line per problem (what the CLI prints)."""
        return [f"{self.source}: {p}" for p in self.problems]


def dotted(where: Where) -> str:
    """``('a', 0, 'b')`` -> ``a.0.b``; odd keys are quoted; the root is ``(root)``."""
    return ".".join(_part(part) for part in where) or "(root)"


def _part(part: str | int) -> str:
    text = str(part)
    return text if _PLAIN_KEY.fullmatch(text) else ascii(text)


def locate(doc: Document, where: Where, *, key: bool, overrides: set[Where]) -> SpecProblem:
    """A problem shell at ``where``: its line from the source, or marked as from ``--set``."""
    for depth in range(len(where), -1, -1):
        prefix = where[:depth]
        if prefix in overrides:
            return SpecProblem(dotted(where), "", origin="--set")
        marks = doc.key_marks if (key and depth == len(where)) else doc.value_marks
        mark = marks.get(prefix) or doc.key_marks.get(prefix)
        if mark is not None:
            return SpecProblem(dotted(where), "", mark[0], mark[1])
    return SpecProblem(dotted(where), "")


def data_path(data: Any, loc: tuple[str | int, ...], names_key: bool) -> Where:
    """Drop the union tags pydantic inserts in ``loc`` so it names keys of the data.

    ``names_key``: the last part of ``loc`` is a key (missing or unknown), never a tag.
    """
    out: list[str | int] = []
    node = data
    for i, part in enumerate(loc):
        last = i == len(loc) - 1
        if _has(node, part):
            node = node[part]
            out.append(part)
        elif isinstance(node, (bool, int, float, str)) and not isinstance(part, int):
            continue  # a union tag or constraint inside a scalar value: the value is the place
        elif (last and names_key) or not isinstance(node, (dict, list)):
            out.append(part)
            node = None
    return tuple(out)


def _has(node: Any, part: str | int) -> bool:
    if isinstance(node, dict):
        return part in node
    return isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node)


def problems_from(
    exc: ValidationError, root: type[BaseModel], doc: Document, overrides: set[Where]
) -> list[SpecProblem]:
    """Every error of a pydantic ``ValidationError``, located and explained."""
    out = []
    for err in exc.errors(include_url=False):
        loc = tuple(err["loc"])
        kind = err["type"]
        where = data_path(doc.data, loc, kind in ("missing", "extra_forbidden"))
        if kind == "union_tag_invalid":
            where += (str(err["ctx"]["discriminator"]).strip("'"),)
        shell = locate(doc, where, key=kind == "extra_forbidden", overrides=overrides)
        out.append(_with_message(shell, _message(err, loc, root)))
    return out


def _with_message(shell: SpecProblem, message: str) -> SpecProblem:
    return SpecProblem(shell.path, message, shell.line, shell.column, shell.origin)


def _message(err: Any, loc: tuple[str | int, ...], root: type[BaseModel]) -> str:
    kind = err["type"]
    if kind == "extra_forbidden":
        return _unknown_key(str(loc[-1]), loc[:-1], root)
    if kind == "union_tag_invalid":
        tags = err["ctx"]["expected_tags"].replace("'", "").split(", ")
        return (
            f"unknown kind {err['ctx']['tag']!a}{_suggest(str(err['ctx']['tag']), tags)}; "
            f"expected one of {', '.join(tags)}"
        )
    if kind == "union_tag_not_found":
        return f"missing {err['ctx']['discriminator'].strip(chr(39))!r}: which kind is it?"
    if kind == "missing":
        return "required field is missing"
    if kind == "string_pattern_mismatch":
        return (
            f"use letters, digits, '.', '_' and '-' only, starting with a letter or digit "
            f"(got {err['input']!a})"
        )
    if kind == "literal_error":
        options = [
            o.strip().strip("'") for o in err["ctx"]["expected"].replace(" or ", ", ").split(",")
        ]
        got = str(err["input"])
        return f"{got!a} is not one of {', '.join(options)}{_suggest(got, options)}"
    message = str(err["msg"])
    if message.startswith("Value error, "):
        message = message[len("Value error, ") :]
    given = err.get("input")
    if kind not in ("model_type", "dict_type", "list_type") and _short(given):
        message += f" (got {given!a})"
    return message


def _short(value: Any) -> bool:
    return isinstance(value, (int, float, str, bool)) and len(ascii(value)) <= 40


def _suggest(word: str, options: list[str]) -> str:
    close = difflib.get_close_matches(word, options, n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _unknown_key(key: str, parent: tuple[str | int, ...], root: type[BaseModel]) -> str:
    model, siblings = _model_at(root, parent)
    if model is None:
        return f"unknown key {key!a}"
    fields = list(model.model_fields)
    message = f"unknown key {key!a}{_suggest(key, fields)}"
    owners = [_kind(m) for m in siblings if m is not model and key in m.model_fields]
    if owners and _kind(model):
        message += f"; it is an option of {', '.join(owners)}, not of {_kind(model)}"
    elif not _suggest(key, fields):
        message += f"; valid keys: {', '.join(fields)}"
    return message


def _kind(model: type[BaseModel]) -> str:
    field = model.model_fields.get("kind")
    return str(field.default) if field is not None else ""


def _model_at(
    root: type[BaseModel], loc: tuple[str | int, ...]
) -> tuple[type[BaseModel] | None, list[type[BaseModel]]]:
    """The model class at a pydantic ``loc`` (union tags included), and its union siblings."""
    current: list[Any] = [root]
    siblings: list[type[BaseModel]] = []
    for part in loc:
        models = [m for m in current if isinstance(m, type) and issubclass(m, BaseModel)]
        mappings = [typing.get_args(m)[1] for m in current if typing.get_origin(m) is dict]
        if mappings and not models:  # a key of a {name: model} mapping
            current = [m for arg in mappings for m in union_members(arg)]
            continue
        if isinstance(part, int):
            lists = [typing.get_args(m)[0] for m in current if typing.get_origin(m) is list]
            current = [m for arg in lists for m in union_members(arg)]
            continue
        tagged = [m for m in models if _kind(m) == part]
        if not tagged and part == "values" and len(current) > 1 and len(models) == 1:
            tagged = models
        if tagged:
            siblings, current = models, tagged
            continue
        owner = next((m for m in models if part in m.model_fields), None)
        if owner is None:
            return None, []
        current = union_members(owner.model_fields[part].annotation)
    models = [m for m in current if isinstance(m, type) and issubclass(m, BaseModel)]
    return (models[0] if len(models) == 1 else None), siblings
