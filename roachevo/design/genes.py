"""The gene list of a design space: names, units, bounds, scaling, and what each gene sets.

One :class:`Gene` per searched quantity, built from the spec's ``design_space``
(:func:`genes_of`): the report's six front-tip genes by default, or the declared
``groups.<group>.<gene>`` entries, plus any declared ``gait.<gene>`` entries (catalogue:
:mod:`roachevo.spec.gene_catalog`). The genome (:mod:`roachevo.design.genome`), the tables,
``compare``'s ranges, the gene plots and export all read this list, so a new gene needs no
code outside the catalogue, the spec model and the walker.

Order: every continuous gene, then every categorical one; within each, groups front, middle,
rear, then gait, and the catalogue's order inside a group. The report's space is therefore
``[height, width, mass, spring_constant] + [primitive, joints]``, as before genes were declared,
and with gait genes ``[height, width, mass, spring_constant, gait...] + [primitive, joints]``.

A gene can have no effect in a design (:meth:`Gene.active`): the spring constant of a rigid
tip, a sphere's width, the spoke length of a C-leg, a spoke's arc genes. Tables show such a
value as "-", and :meth:`DesignSpace.same` ignores it.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from roachevo.design.record import Design, LegDesign
from roachevo.spec.gene_catalog import GAIT_GENES, LEG_GENE, LEG_GENES, GeneInfo
from roachevo.spec.gene_space import GaitGenes, GeneRange, LegGenes
from roachevo.spec.search import DesignSpace as DesignSpaceSpec

GENE_GROUPS = ("front", "middle", "rear", "gait")

_ACTIVE: dict[str, Callable[[LegDesign], bool]] = {
    "tip_width": lambda leg: leg.primitive != "sphere",
    "spring_constant": lambda leg: leg.joints > 0,
    "spoke_length": lambda leg: leg.shape == "spoke",
    "arc_radius": lambda leg: leg.shape == "c_leg",
    "arc_angle": lambda leg: leg.shape == "c_leg",
    "thickness": lambda leg: leg.shape == "c_leg",
}


@dataclass(frozen=True)
class Gene:
    """One searched quantity of a design space.

    Attributes:
        group: ``front`` | ``middle`` | ``rear`` (a leg pair) or ``gait``.
        info: the catalogue entry (field, unit, label).
        lo, hi: bounds of a continuous gene, in its unit.
        log: whether the genome maps ``[lo, hi]`` log-uniformly.
        choices: the values of a categorical gene, in genome-index order.
    """

    group: str
    info: GeneInfo
    lo: float = 0.0
    hi: float = 0.0
    log: bool = False
    choices: tuple[Any, ...] = ()

    @property
    def name(self) -> str:
        """``group.gene``, e.g. ``front.tip_mass`` or ``gait.frequency``."""
        return f"{self.group}.{self.info.name}"

    @property
    def unit(self) -> str:
        return self.info.unit

    @property
    def categorical(self) -> bool:
        return self.info.categorical

    @property
    def label(self) -> str:
        """Human name with its group, e.g. ``front tip mass``; the report's space drops the
        group (it has one)."""
        return self.info.label if self.group == "gait" else f"{self.group} {self.info.label}"

    def read(self, design: Design) -> Any:
        """The gene's field in ``design`` (``None`` where the design leaves it to the robot:
        a group with standard legs, a gait value or spoke length not set)."""
        holder = _holder(design, self.group)
        return None if holder is None else getattr(holder, self.info.field)

    def active(self, design: Design) -> bool:
        """Whether the gene changes the robot built from ``design``."""
        if self.group == "gait":
            return True
        leg = _holder(design, self.group)
        if leg is None:
            return False
        rule = _ACTIVE.get(self.info.name)
        return True if rule is None else rule(leg)


def _holder(design: Design, group: str) -> Any:
    if group == "gait":
        return design
    return design.group(group)


def _range_gene(group: str, info: GeneInfo, bounds: GeneRange) -> Gene:
    return Gene(group, info, float(bounds.min), float(bounds.max), bounds.is_log())


def _legacy_genes(space: DesignSpaceSpec) -> tuple[Gene, ...]:
    cont = [
        ("tip_height", space.tip_height),
        ("tip_width", space.tip_width),
        ("tip_mass", space.tip_mass),
        ("spring_constant", space.spring_constant),
    ]
    out = [
        _range_gene("front", LEG_GENE[name], GeneRange(min=b.min, max=b.max)) for name, b in cont
    ]
    joints = tuple(range(space.joints.min, space.joints.max + 1))
    out.append(Gene("front", LEG_GENE["primitive"], choices=tuple(space.primitives)))
    out.append(Gene("front", LEG_GENE["joints"], choices=joints))
    return tuple(out)


def _declared(
    group: str, genes: LegGenes | GaitGenes, catalogue: tuple[GeneInfo, ...]
) -> tuple[list[Gene], list[Gene]]:
    cont: list[Gene] = []
    cat: list[Gene] = []
    for info in catalogue:
        entry = getattr(genes, info.name)
        if entry is None:
            continue
        if isinstance(entry, GeneRange):
            cont.append(_range_gene(group, info, entry))
        elif info.name == "joints":
            cat.append(Gene(group, info, choices=tuple(range(entry.min, entry.max + 1))))
        else:
            cat.append(Gene(group, info, choices=tuple(entry)))
    return cont, cat


def genes_of(space: DesignSpaceSpec) -> tuple[Gene, ...]:
    """The genes of a spec's ``design_space``, in genome order."""
    cont: list[Gene] = []
    cat: list[Gene] = []
    if not space.declared:
        for gene in _legacy_genes(space):
            (cat if gene.categorical else cont).append(gene)
    sections: list[tuple[str, LegGenes | GaitGenes | None, tuple[GeneInfo, ...]]] = [
        (g, getattr(space.groups, g) if space.groups else None, LEG_GENES)
        for g in ("front", "middle", "rear")
    ]
    sections.append(("gait", space.gait, GAIT_GENES))
    for group, genes, catalogue in sections:
        if genes is not None:
            c, k = _declared(group, genes, catalogue)
            cont += c
            cat += k
    return tuple(cont + cat)


def redesigned_groups(space: DesignSpaceSpec) -> tuple[str, ...]:
    """The leg pairs a design space redesigns (the report's: the front pair only)."""
    if space.groups is None:
        return ("front",)
    return tuple(g for g in ("front", "middle", "rear") if getattr(space.groups, g) is not None)


def _canonical_leg(values: dict[str, Any]) -> dict[str, Any]:
    leg = LegDesign.from_dict(values)
    out = dict(values)
    for info in LEG_GENES:
        rule = _ACTIVE.get(info.name)
        if rule is not None and not rule(leg):
            out.pop(info.field, None)
    return out


def design_key(design: dict[str, Any]) -> str:
    """A stored design dict as a canonical string that leaves out every field without effect
    (:meth:`Gene.active`), so two designs that build the same robot get the same key."""
    fields = LegDesign.__dataclass_fields__
    out = {k: v for k, v in design.items() if k not in fields}
    out.update(_canonical_leg({k: v for k, v in design.items() if k in fields}))
    for group in ("middle", "rear"):
        if isinstance(design.get(group), dict):
            out[group] = _canonical_leg(design[group])
    return json.dumps(out, sort_keys=True)
