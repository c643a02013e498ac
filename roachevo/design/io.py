"""Designs from the places a user names them: ``standard``, ``initial``, ``random``, a file."""

from __future__ import annotations

from dataclasses import fields, replace
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from roachevo.design.constraints import sample_feasible
from roachevo.design.genome import DesignSpace, design_from_tip
from roachevo.design.record import GAIT_FIELDS, STRUCTURE_FIELDS, TIP_FIELDS, Design, LegDesign
from roachevo.seeding import INITIAL, rng_for
from roachevo.spec.design_file import DesignFile, LegFile
from roachevo.spec.errors import SpecError, SpecProblem, problems_from
from roachevo.spec.loader import read_text
from roachevo.spec.model import Spec
from roachevo.spec.robot import TipSpec
from roachevo.spec.yamlio import YamlProblem, dump, parse

NAMED = ("standard", "initial", "random")


def initial_design(spec: Spec) -> Design:
    """The run's starting design: explicit, the standard tip, or drawn from the run seed."""
    initial = spec.design_space.initial
    if isinstance(initial, TipSpec):
        return design_from_tip(initial)
    if initial == "standard":
        return design_from_tip(spec.robot.standard_tip)
    space = DesignSpace.of(spec)
    if spec.constraints.infeasible == "reject":
        return space.decode(sample_feasible(space, spec, rng_for(spec.seed, INITIAL)))
    return space.decode(space.sample(rng_for(spec.seed, INITIAL)))


def load_design_file(path: str | Path) -> Design:
    """A design YAML file (:class:`~roachevo.spec.design_file.DesignFile`): the fields at the
    top level or under ``design:`` (as exported)."""
    source = str(path)
    try:
        doc = parse(read_text(path))
    except YamlProblem as exc:
        raise SpecError(
            source, [SpecProblem("(yaml)", exc.message, exc.line, exc.column)]
        ) from None
    data: Any = doc.data
    if isinstance(data, dict) and isinstance(data.get("design"), dict):
        data = data["design"]
        doc.data = {"design": data}
        prefix: tuple[str, ...] = ("design",)
    else:
        prefix = ()
    try:
        parsed = DesignFile.model_validate(data)
    except ValidationError as exc:
        problems = problems_from(exc, DesignFile, _shifted(doc, prefix), set())
        named = [replace(p, path=".".join((*prefix, p.path))) for p in problems]
        raise SpecError(source, named) from None
    return design_from_file(parsed)


def _leg(leg: LegFile) -> LegDesign:
    tip = design_from_tip(leg)
    extra = {name: getattr(leg, name) for name in STRUCTURE_FIELDS}
    return LegDesign(**{name: getattr(tip, name) for name in TIP_FIELDS}, **extra)


def design_from_file(parsed: DesignFile) -> Design:
    """The :class:`Design` record of a validated design file."""
    front = _leg(parsed)
    return Design(
        **{f.name: getattr(front, f.name) for f in fields(LegDesign)},
        middle=None if parsed.middle is None else _leg(parsed.middle),
        rear=None if parsed.rear is None else _leg(parsed.rear),
        **{name: getattr(parsed, name) for name in GAIT_FIELDS},
    )


def _shifted(doc: Any, prefix: tuple[str, ...]) -> Any:
    """The document seen from ``prefix`` so error lines point into the right mapping."""
    if not prefix:
        return doc
    doc.data = doc.data[prefix[0]]
    doc.key_marks = {k[1:]: v for k, v in doc.key_marks.items() if k[:1] == prefix}
    doc.value_marks = {k[1:]: v for k, v in doc.value_marks.items() if k[:1] == prefix}
    return doc


def design_from_source(spec: Spec, source: str) -> Design:
    """``standard`` | ``initial`` | ``random`` (drawn from the spec seed) | a design file."""
    if source == "standard":
        return design_from_tip(spec.robot.standard_tip)
    if source in ("initial", "random"):
        if source == "random":
            spec = spec.model_copy(
                update={"design_space": spec.design_space.model_copy(update={"initial": "random"})}
            )
        return initial_design(spec)
    return load_design_file(source)


def design_yaml(design: Design) -> str:
    """A design as YAML that :func:`load_design_file` reads back."""
    return dump({"design": design.to_dict()})
