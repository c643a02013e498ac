"""The design <-> vector map the optimisers work on.

A :class:`Genome` has two parts, following the space's gene list (:mod:`roachevo.design.genes`;
the report's space: tip height, width, mass, spring constant; primitive, joints):

- ``cont``: the continuous genes as unbounded reals. Inside ``[0, 1]`` a gene is the
  normalised position within its bounds; outside, the value is reflected back (a triangle
  wave), so *every* real vector decodes to a design inside the bounds and a step of 0.1 means
  "a tenth of the range" everywhere. A gene is mapped log-uniformly when its ``scale`` says so
  (by default when its bounds span a factor of 10 or more: mass, spring constant).
- ``cat``: the categorical genes as indices into their choices (the primitive into
  ``design_space.primitives``, the joint count offset from ``design_space.joints.min``).

Optimisers see genomes only (vectors and numbers); :class:`DesignSpace` turns them into
:class:`~roachevo.design.record.Design` records in SI units.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from dataclasses import fields as dataclass_fields
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from roachevo.design.genes import GENE_GROUPS, Gene, genes_of, redesigned_groups
from roachevo.design.record import Design, LegDesign
from roachevo.spec.robot import TipSpec
from roachevo.spec.search import DesignSpace as DesignSpaceSpec

if TYPE_CHECKING:
    from roachevo.spec.model import Spec


@dataclass(frozen=True, eq=False)
class Genome:
    """One point of the search space: continuous genes and categorical indices."""

    cont: np.ndarray
    cat: tuple[int, ...]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Genome):
            return NotImplemented
        return self.cat == other.cat and bool(np.array_equal(self.cont, other.cont))

    def __hash__(self) -> int:
        return hash((self.cat, self.cont.tobytes()))

    def to_list(self) -> list[float | int]:
        """Flat JSON-friendly form: continuous genes then categorical indices."""
        return [float(v) for v in self.cont] + list(self.cat)

    @classmethod
    def from_list(cls, values: list[float | int], n_cont: int = 4) -> Genome:
        """Inverse of :meth:`to_list`."""
        return cls(np.asarray(values[:n_cont], dtype=float), tuple(int(v) for v in values[n_cont:]))


class GeneCounts(Protocol):
    """Anything that knows a genome's shape (a :class:`DesignSpace`, an optimiser's
    ``SearchSpace``)."""

    @property
    def n_cont(self) -> int: ...

    @property
    def cat_sizes(self) -> tuple[int, ...]: ...


def uniform_genome(space: GeneCounts, rng: np.random.Generator) -> Genome:
    """A genome uniform over the normalised box and the categorical choices (uniform in
    normalised units, so log-uniform in SI for a log-scaled gene)."""
    cont = rng.uniform(0.0, 1.0, space.n_cont)
    return Genome(cont, tuple(int(rng.integers(n)) for n in space.cat_sizes))


def mutate_genome(
    genome: Genome, space: GeneCounts, rng: np.random.Generator, scale: float, flip: float
) -> Genome:
    """Gaussian step of std ``scale`` on the continuous genes (reflected into [0, 1]); each
    categorical gene redrawn uniformly among its *other* choices with probability ``flip``."""
    cont = reflect(np.asarray(genome.cont, dtype=float) + rng.normal(0.0, scale, space.n_cont))
    cat = list(genome.cat)
    for i, n in enumerate(space.cat_sizes):
        if n > 1 and rng.uniform() < flip:
            cat[i] = int((cat[i] + 1 + rng.integers(n - 1)) % n)
    return Genome(cont, tuple(cat))


def reflect(z: np.ndarray) -> np.ndarray:
    """Triangle-wave map of the reals onto ``[0, 1]``, the identity inside ``[0, 1]``."""
    t = np.mod(z, 2.0)
    return np.where(t > 1.0, 2.0 - t, t)


class DesignSpace:
    """Encode, decode, sample and mutate designs over a design space's genes.

    ``base`` is the design every decoded design starts from (its non-gene values): the
    robot's standard legs, for every redesigned group. :meth:`of` builds it from a spec;
    without one, the default robot's standard tip and 3 Hz gait are used.
    """

    def __init__(
        self,
        spec: DesignSpaceSpec,
        base: Design | None = None,
        leg_length: float = 0.035,
        gait_frequency: float = 3.0,
    ):
        self.spec = spec
        self.genes: tuple[Gene, ...] = genes_of(spec)
        self.cont_genes = tuple(g for g in self.genes if not g.categorical)
        self.cat_genes = tuple(g for g in self.genes if g.categorical)
        self.groups = redesigned_groups(spec)
        standard = base if base is not None else Design()
        self.base = _with_groups(standard, self.groups)
        self._fallback = {"spoke_length": leg_length, "gait_frequency": gait_frequency}
        self.lo = np.array([g.lo for g in self.cont_genes])
        self.hi = np.array([g.hi for g in self.cont_genes])
        self.log = np.array([g.log for g in self.cont_genes], dtype=bool)
        legacy = {g.name: g for g in self.genes}
        self.primitives = legacy["front.primitive"].choices if "front.primitive" in legacy else ()
        self.joint_choices = legacy["front.joints"].choices if "front.joints" in legacy else ()

    @classmethod
    def of(cls, spec: Spec) -> DesignSpace:
        """The design space of a spec, based on its robot's standard legs and gait."""
        return cls(
            spec.design_space,
            design_from_tip(spec.robot.standard_tip),
            spec.robot.leg.length,
            spec.robot.gait_frequency,
        )

    @property
    def n_cont(self) -> int:
        """Number of continuous genes."""
        return len(self.cont_genes)

    @property
    def cat_sizes(self) -> tuple[int, ...]:
        """Number of choices of each categorical gene."""
        return tuple(len(g.choices) for g in self.cat_genes)

    def to_si(self, cont: np.ndarray) -> np.ndarray:
        """Continuous genes (any reals) to SI values inside the bounds."""
        g = reflect(np.asarray(cont, dtype=float))
        linear = self.lo + g * (self.hi - self.lo)
        with np.errstate(divide="ignore", invalid="ignore"):
            logged = self.lo * (self.hi / self.lo) ** g
        return np.clip(np.where(self.log, logged, linear), self.lo, self.hi)

    def from_si(self, values: np.ndarray) -> np.ndarray:
        """SI values inside the bounds to normalised genes in ``[0, 1]``."""
        v = np.clip(np.asarray(values, dtype=float), self.lo, self.hi)
        span = np.where(self.hi > self.lo, self.hi - self.lo, 1.0)
        linear = (v - self.lo) / span
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(self.hi > self.lo, np.log(self.hi / self.lo), 1.0)
            logged = np.log(v / self.lo) / ratio
        return np.where(self.log, logged, linear)

    def decode(self, genome: Genome) -> Design:
        """The design, in SI units, that a genome stands for."""
        values: dict[str, dict[str, Any]] = {g: {} for g in GENE_GROUPS}
        for gene, v in zip(self.cont_genes, self.to_si(genome.cont), strict=True):
            values[gene.group][gene.info.field] = float(v)
        for gene, index in zip(self.cat_genes, genome.cat, strict=True):
            values[gene.group][gene.info.field] = gene.choices[index % len(gene.choices)]
        legs = {}
        for group in ("front", "middle", "rear"):
            leg = self.base.group(group)
            legs[group] = None if leg is None else _shaped(leg, values[group])
        front = legs["front"]
        assert front is not None
        fields = {f.name: getattr(front, f.name) for f in dataclass_fields(LegDesign)}
        return replace(
            self.base, **fields, middle=legs["middle"], rear=legs["rear"], **values["gait"]
        )

    def value(self, gene: Gene, design: Design) -> Any:
        """A gene's value in ``design``, the robot's where the design leaves it unset."""
        value = gene.read(design)
        if value is None and gene.group != "gait":
            value = gene.read(self.base)
        if value is None:
            value = self._fallback.get(gene.info.field, gene.info.default)
        return value

    def encode(self, design: Design) -> Genome:
        """The genome of a design (values outside the bounds are clipped)."""
        cont = self.from_si(np.array([float(self.value(g, design)) for g in self.cont_genes]))
        cat = []
        for gene in self.cat_genes:
            value = self.value(gene, design)
            if value not in gene.choices:
                raise ValueError(f"{gene.name} {value!r} is not in the design space")
            cat.append(gene.choices.index(value))
        return Genome(cont, tuple(cat))

    def same(self, a: Design, b: Design) -> bool:
        """Whether two designs agree on every gene that has an effect in them."""
        for gene in self.genes:
            active_a, active_b = gene.active(a), gene.active(b)
            if active_a != active_b:
                return False
            if active_a and self.value(gene, a) != self.value(gene, b):
                return False
        return True

    def sample(self, rng: np.random.Generator) -> Genome:
        """A uniformly random genome (:func:`uniform_genome`)."""
        return uniform_genome(self, rng)

    def mutate(self, genome: Genome, rng: np.random.Generator, scale: float, flip: float) -> Genome:
        """A neighbour of ``genome`` (:func:`mutate_genome`)."""
        return mutate_genome(genome, self, rng, scale, flip)

    def clip(self, genome: Genome) -> Genome:
        """The same design with its continuous genes folded into ``[0, 1]``."""
        return Genome(reflect(genome.cont), genome.cat)


def _with_groups(standard: Design, groups: tuple[str, ...]) -> Design:
    """``standard`` with the standard leg filled in for every redesigned middle/rear group."""
    leg = standard.leg()
    middle = leg if "middle" in groups else standard.middle
    rear = leg if "rear" in groups else standard.rear
    return replace(standard, middle=middle, rear=rear)


def _shaped(leg: LegDesign, values: dict[str, Any]) -> LegDesign:
    """``leg`` with gene ``values``, made consistent: a sphere's width is its height, a
    capsule's at most its height."""
    merged = {f.name: getattr(leg, f.name) for f in dataclass_fields(LegDesign)} | values
    if merged["primitive"] == "sphere":
        merged["width"] = merged["height"]
    elif merged["primitive"] == "capsule":
        merged["width"] = min(merged["width"], merged["height"])
    return LegDesign(**merged)


def design_from_tip(tip: TipSpec) -> Design:
    """A spec tip (``robot.standard_tip`` or ``design_space.initial``) as a Design record."""
    width = tip.tip_width
    if tip.primitive == "capsule":
        width = min(width, tip.height)
    return Design(tip.primitive, tip.height, width, tip.mass, tip.spring_constant, tip.joints)
