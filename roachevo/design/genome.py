"""The design <-> vector map the optimisers work on.

A :class:`Genome` has two parts:

- ``cont``: the continuous genes (tip height, width, mass, spring constant) as unbounded reals.
  Inside ``[0, 1]`` a gene is the normalised position within its bounds; outside, the value is
  reflected back (a triangle wave), so *every* real vector decodes to a design inside the
  bounds and a step of 0.1 means "a tenth of the range" everywhere. Genes whose bounds span
  a factor of 10 or more (mass, spring constant by default) are mapped log-uniformly.
- ``cat``: the categorical genes as indices: the primitive (into ``design_space.primitives``)
  and the joint count (offset from ``design_space.joints.min``).

Optimisers see genomes only (vectors and numbers); :class:`DesignSpace` turns them into
:class:`~roachevo.design.record.Design` records in SI units.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from roachevo.design.record import Design
from roachevo.spec.robot import TipSpec
from roachevo.spec.search import DesignSpace as DesignSpaceSpec

CONTINUOUS = ("height", "width", "mass", "spring_constant")
CATEGORICAL = ("primitive", "joints")
LOG_SCALE_RATIO = 10.0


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
    def from_list(cls, values: list[float | int], n_cont: int = len(CONTINUOUS)) -> Genome:
        """Inverse of :meth:`to_list`."""
        return cls(np.asarray(values[:n_cont], dtype=float), tuple(int(v) for v in values[n_cont:]))


def reflect(z: np.ndarray) -> np.ndarray:
    """Triangle-wave map of the reals onto ``[0, 1]``, the identity inside ``[0, 1]``."""
    t = np.mod(z, 2.0)
    return np.where(t > 1.0, 2.0 - t, t)


class DesignSpace:
    """Encode, decode, sample and mutate designs within a spec's ``design_space``."""

    def __init__(self, spec: DesignSpaceSpec):
        self.spec = spec
        self.primitives = tuple(spec.primitives)
        self.joint_choices = tuple(range(spec.joints.min, spec.joints.max + 1))
        bounds = [spec.tip_height, spec.tip_width, spec.tip_mass, spec.spring_constant]
        self.lo = np.array([b.min for b in bounds])
        self.hi = np.array([b.max for b in bounds])
        self.log = self.hi / self.lo >= LOG_SCALE_RATIO

    @property
    def n_cont(self) -> int:
        """Number of continuous genes."""
        return len(CONTINUOUS)

    @property
    def cat_sizes(self) -> tuple[int, ...]:
        """Number of choices of each categorical gene."""
        return (len(self.primitives), len(self.joint_choices))

    def to_si(self, cont: np.ndarray) -> np.ndarray:
        """Continuous genes (any reals) to SI values inside the bounds."""
        g = reflect(np.asarray(cont, dtype=float))
        linear = self.lo + g * (self.hi - self.lo)
        logged = self.lo * (self.hi / self.lo) ** g
        return np.clip(np.where(self.log, logged, linear), self.lo, self.hi)

    def from_si(self, values: np.ndarray) -> np.ndarray:
        """SI values inside the bounds to normalised genes in ``[0, 1]``."""
        v = np.clip(np.asarray(values, dtype=float), self.lo, self.hi)
        span = np.where(self.hi > self.lo, self.hi - self.lo, 1.0)
        linear = (v - self.lo) / span
        ratio = np.where(self.hi > self.lo, np.log(self.hi / self.lo), 1.0)
        logged = np.log(v / self.lo) / ratio
        return np.where(self.log, logged, linear)

    def decode(self, genome: Genome) -> Design:
        """The design, in SI units, that a genome stands for."""
        height, width, mass, spring = (float(v) for v in self.to_si(genome.cont))
        primitive = self.primitives[genome.cat[0] % len(self.primitives)]
        joints = self.joint_choices[genome.cat[1] % len(self.joint_choices)]
        if primitive == "sphere":
            width = height
        return Design(primitive, height, width, mass, spring, joints)

    def encode(self, design: Design) -> Genome:
        """The genome of a design (values outside the bounds are clipped)."""
        cont = self.from_si(
            np.array([design.height, design.width, design.mass, design.spring_constant])
        )
        if design.primitive not in self.primitives:
            raise ValueError(f"primitive {design.primitive!r} is not in the design space")
        if design.joints not in self.joint_choices:
            raise ValueError(f"{design.joints} joints is not in the design space")
        cat = (self.primitives.index(design.primitive), self.joint_choices.index(design.joints))
        return Genome(cont, cat)

    def sample(self, rng: np.random.Generator) -> Genome:
        """A uniformly random genome (uniform in normalised units, log-uniform in SI)."""
        cont = rng.uniform(0.0, 1.0, self.n_cont)
        cat = tuple(int(rng.integers(n)) for n in self.cat_sizes)
        return Genome(cont, cat)

    def mutate(self, genome: Genome, rng: np.random.Generator, scale: float, flip: float) -> Genome:
        """Gaussian step of std ``scale`` on continuous genes (reflected into the box);
        each categorical gene redrawn uniformly among the *other* choices with prob. ``flip``."""
        cont = reflect(genome.cont + rng.normal(0.0, scale, self.n_cont))
        cat = list(genome.cat)
        for i, n in enumerate(self.cat_sizes):
            if n > 1 and rng.uniform() < flip:
                cat[i] = int((cat[i] + 1 + rng.integers(n - 1)) % n)
        return Genome(cont, tuple(cat))

    def clip(self, genome: Genome) -> Genome:
        """The same design with its continuous genes folded into ``[0, 1]``."""
        return Genome(reflect(genome.cont), genome.cat)


def design_from_tip(tip: TipSpec) -> Design:
    """A spec tip (``robot.standard_tip`` or ``design_space.initial``) as a Design record."""
    return Design(
        tip.primitive, tip.height, tip.tip_width, tip.mass, tip.spring_constant, tip.joints
    )
