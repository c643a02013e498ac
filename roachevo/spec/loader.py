"""Load a spec file: safe YAML, ``--set`` overrides, validation with located errors, hashing.

Every problem of a file is reported at once as ``field.path (line N, column M): message``.
"""

from __future__ import annotations

import copy
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path as FsPath
from typing import Any

from pydantic import ValidationError

from roachevo.spec.errors import SpecError, SpecProblem, dotted, locate, problems_from
from roachevo.spec.model import DEFER_CROSS_CHECKS, Spec, cross_field_problems
from roachevo.spec.yamlio import Document, Where, YamlProblem, dump, parse, parse_value


@dataclass(frozen=True)
class LoadedSpec:
    """A validated spec with its fully resolved canonical form and the hash of that form."""

    spec: Spec
    source: str

    @property
    def resolved(self) -> dict[str, Any]:
        """Every field, defaults filled in, as plain JSON-compatible data."""
        return self.spec.model_dump(mode="json")

    def canonical_yaml(self) -> str:
        """The resolved spec as YAML; loading it gives back the same spec and hash."""
        return dump(self.resolved)

    @property
    def hash(self) -> str:
        """SHA-256 of the canonical JSON (sorted keys) of the resolved spec."""
        return spec_hash(self.spec)


# Fields added later, as (section, key, value): left out of the hash when they hold the value
# that gives the behaviour from before they existed, so an older spec keeps its hash. A
# section may be dotted ("conditions.terrain") for a nested one, or None for a top-level
# section (the key), left out when it is its default dump.
HASH_NEUTRAL: tuple[tuple[str | None, str, Any], ...] = (
    ("objective", "kind", "weighted"),
    ("evolution", "restart", "per_generation"),
    ("design_space", "groups", None),
    ("design_space", "gait", None),
    ("conditions.terrain", "correlation_length", None),
    ("conditions.terrain", "step_height", None),
    ("conditions.terrain", "slope", None),
    ("robot", "drivetrain", {"kind": "servo", "standby_power": 0.0}),
    ("robot", "joint_placement", "extend"),
    ("constraints", "min_speed", 0.0),
    (None, "contact", {"timeconst": 0.004, "dampratio": 1.0, "condim": 3}),
    (None, "atlas", None),
    ("validation", "racing", False),
    ("optimiser", "noise_handling", False),
)


def spec_hash(spec: Spec) -> str:
    """Stable hash of a spec: SHA-256 hex of its resolved form as sorted, compact JSON
    (without the :data:`HASH_NEUTRAL` fields at their neutral values)."""
    return _sha256(_hashed(spec.model_dump(mode="json")))


def _hashed(data: dict[str, Any]) -> dict[str, Any]:
    for section, key, neutral in HASH_NEUTRAL:
        part = data
        for name in section.split(".") if section else ():
            part = part[name]
        if key in part and part[key] == neutral:
            part.pop(key)
    return data


# Fields added after roachevo 0.1, as (section or None, key): absent from 0.1's resolved specs.
ADDED_AFTER_0_1 = (
    (None, "conditions"),
    (None, "metrics"),
    (None, "validation"),
    ("evaluation", "aggregate"),
    ("evaluation", "alpha"),
    ("evaluation", "common_conditions"),
    ("constraints", "max_payload_ratio"),
)


def legacy_spec_hash(spec: Spec) -> str:
    """The hash roachevo 0.1 gave this spec: its resolved form without the later fields."""
    data = _hashed(spec.model_dump(mode="json"))
    for section, key in ADDED_AFTER_0_1:
        (data if section is None else data[section]).pop(key, None)
    return _sha256(data)


def _sha256(data: dict[str, Any]) -> str:
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def read_text(path: str | FsPath, kind: str = "spec") -> str:
    """Read a ``kind`` file (spec, study, ...) as UTF-8 text, turning OS problems into a
    :class:`SpecError`."""
    p = FsPath(path)
    try:
        if p.is_dir():
            raise SpecError(str(p), [SpecProblem("(file)", f"is a directory, not a {kind} file")])
        raw = p.read_bytes()
    except FileNotFoundError:
        raise SpecError(str(p), [SpecProblem("(file)", "no such file")]) from None
    except PermissionError:
        raise SpecError(str(p), [SpecProblem("(file)", "permission denied")]) from None
    except OSError as exc:
        raise SpecError(str(p), [SpecProblem("(file)", f"cannot read: {exc.strerror}")]) from None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        message = f"not UTF-8 text (byte {exc.start} is 0x{raw[exc.start]:02x}); is it a {kind}?"
        raise SpecError(str(p), [SpecProblem("(file)", message)]) from None


def parse_document(text: str, source: str) -> Document:
    """Safe YAML with the line of every key; a YAML problem as a :class:`SpecError`."""
    try:
        return parse(text)
    except YamlProblem as exc:
        raise SpecError(
            source, [SpecProblem("(yaml)", exc.message, exc.line, exc.column)]
        ) from None


def load_spec(path: str | FsPath, *, overrides: list[str] | None = None) -> LoadedSpec:
    """Read, override and validate a spec file; raise :class:`SpecError` listing every problem."""
    return load_text(read_text(path), str(path), overrides=overrides)


def load_text(
    text: str, source: str = "<text>", *, overrides: list[str] | None = None
) -> LoadedSpec:
    """Validate spec text (see :func:`load_spec`)."""
    doc = parse_document(text, source)
    if doc.data is None:
        message = "the spec is empty; `roachevo init` writes a starter spec"
        raise SpecError(source, [SpecProblem("(root)", message, 1, 1)])
    if not isinstance(doc.data, dict):
        kind = type(doc.data).__name__
        message = f"a spec is a mapping of sections (name:, robot:, ...), not a {kind}"
        raise SpecError(source, [SpecProblem("(root)", message, 1, 1)])
    problems, touched = _apply_overrides(doc, overrides or [])
    if problems:
        raise SpecError(source, problems)
    spec = _validate(doc, source, touched)
    return LoadedSpec(spec, source)


def _validate(doc: Document, source: str, touched: set[Where]) -> Spec:
    try:
        spec = Spec.model_validate(doc.data, context={DEFER_CROSS_CHECKS: True})
    except ValidationError as exc:
        problems = problems_from(exc, Spec, doc, touched)
        raise SpecError(source, _in_file_order(problems)) from None
    cross = [
        _located(doc, where, message, touched) for where, message in cross_field_problems(spec)
    ]
    if cross:
        raise SpecError(source, _in_file_order(cross))
    return spec


def _located(doc: Document, where: Where, message: str, touched: set[Where]) -> SpecProblem:
    shell = locate(doc, where, key=False, overrides=touched)
    return SpecProblem(shell.path, message, shell.line, shell.column, shell.origin)


def _in_file_order(problems: list[SpecProblem]) -> list[SpecProblem]:
    return sorted(problems, key=lambda p: (p.line is None, p.line or 0, p.column or 0))


def _apply_overrides(doc: Document, overrides: list[str]) -> tuple[list[SpecProblem], set[Where]]:
    """Apply ``key.path=value`` overrides in order; returns problems and the touched paths."""
    problems: list[SpecProblem] = []
    touched: set[Where] = set()
    doc.data = copy.deepcopy(doc.data)
    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            problems.append(SpecProblem(item or "''", "expected key.path=value", origin="--set"))
            continue
        try:
            value = parse_value(raw)
        except YamlProblem as exc:
            problems.append(SpecProblem(key, f"value is not valid YAML: {exc}", origin="--set"))
            continue
        where, error = _assign(doc.data, key.strip().split("."), value)
        if error:
            problems.append(SpecProblem(key, error, origin="--set"))
        else:
            touched.add(where)
    return problems, touched


def _assign(data: dict[str, Any], parts: list[str], value: Any) -> tuple[Where, str | None]:
    node: Any = data
    where: list[str | int] = []
    for i, part in enumerate(parts):
        here = dotted(tuple(where))
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                return tuple(where), f"{here} has no item {part!r} (it has {len(node)})"
            index: str | int = int(part)
        elif isinstance(node, dict):
            index = part
        elif node is None:
            hint = "set the whole list" if part.isdigit() else "set the whole section"
            return tuple(where), f"{here} is not in the file; {hint}, e.g. --set '{here}=...'"
        else:
            return tuple(where), f"{here} is a value, not a section"
        where.append(index)
        if i == len(parts) - 1:
            node[index] = value
        elif isinstance(node, dict) and index not in node and not parts[i + 1].isdigit():
            node[index] = {}
            node = node[index]
        else:
            node = node.get(index) if isinstance(node, dict) else node[int(index)]
    return tuple(where), None
