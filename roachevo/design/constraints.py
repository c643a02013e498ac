"""Feasibility of a design from geometry alone (report 3.3), checked before any simulation.

Each redesigned leg's volume (spoke + tip) must stay below ``max_leg_volume_ratio`` of the
body's volume and its mass (spoke + tip) below ``max_leg_mass_ratio`` of the body's mass.
Margins are reported as ``limit - ratio``: positive = feasible, with room to spare.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from roachevo.design.genome import DesignSpace, Genome
from roachevo.design.record import Design
from roachevo.spec.geometry import body_volume, tip_volume
from roachevo.spec.model import Spec, leg_mass_ratio, leg_volume_ratio


@dataclass(frozen=True)
class Feasibility:
    """Constraint ratios of one design and their margins to the limits [-]."""

    volume_ratio: float
    mass_ratio: float
    max_volume_ratio: float
    max_mass_ratio: float

    @property
    def volume_margin(self) -> float:
        """``max_volume_ratio - volume_ratio``; > 0 when feasible."""
        return self.max_volume_ratio - self.volume_ratio

    @property
    def mass_margin(self) -> float:
        """``max_mass_ratio - mass_ratio``; > 0 when feasible."""
        return self.max_mass_ratio - self.mass_ratio

    @property
    def feasible(self) -> bool:
        """Both ratios strictly below their limits."""
        return self.volume_margin > 0.0 and self.mass_margin > 0.0

    @property
    def violation(self) -> float:
        """Sum of the amounts by which the limits are exceeded (0 when feasible) [-]."""
        return max(0.0, -self.volume_margin) + max(0.0, -self.mass_margin)

    def reason(self) -> str | None:
        """Why the design is infeasible, or None."""
        parts = []
        if self.volume_margin <= 0.0:
            parts.append(f"leg volume ratio {self.volume_ratio:.4f} >= {self.max_volume_ratio:g}")
        if self.mass_margin <= 0.0:
            parts.append(f"leg mass ratio {self.mass_ratio:.4f} >= {self.max_mass_ratio:g}")
        return "; ".join(parts) or None

    def as_dict(self) -> dict[str, float | bool]:
        """Ratios, margins and the verdict, for tables and JSON."""
        return {
            "volume_ratio": self.volume_ratio,
            "volume_margin": self.volume_margin,
            "mass_ratio": self.mass_ratio,
            "mass_margin": self.mass_margin,
            "feasible": self.feasible,
        }


def check(design: Design, spec: Spec) -> Feasibility:
    """The constraint ratios of ``design`` on the spec's robot."""
    tip = tip_volume(design.primitive, design.height, design.width)
    return Feasibility(
        volume_ratio=leg_volume_ratio(spec, tip, design.joints),
        mass_ratio=leg_mass_ratio(spec, design.mass),
        max_volume_ratio=spec.constraints.max_leg_volume_ratio,
        max_mass_ratio=spec.constraints.max_leg_mass_ratio,
    )


REPAIR_SLACK = 1e-6


def repair(design: Design, spec: Spec) -> Design:
    """Project an infeasible design onto the feasible set, changing as little as possible.

    The mass is lowered to just under its limit; the tip is shrunk uniformly (height and width
    by the same factor, so the shape is kept) until the leg volume is just under its limit.
    The result is clipped to the design-space bounds, so a space whose smallest design is
    infeasible cannot be repaired (the spec validator refuses such spaces).
    """
    space = spec.design_space
    limits = spec.constraints
    max_tip_mass = limits.max_leg_mass_ratio * spec.robot.body.mass - spec.robot.leg.mass
    mass = min(design.mass, max_tip_mass * (1.0 - REPAIR_SLACK))
    mass = max(mass, space.tip_mass.min)
    b = spec.robot.body
    spoke_ratio = leg_volume_ratio(spec, 0.0, design.joints)
    max_tip_volume = (limits.max_leg_volume_ratio - spoke_ratio) * body_volume(
        b.length, b.width, b.height
    )
    volume = tip_volume(design.primitive, design.height, design.width)
    height, width = design.height, design.width
    if volume >= max_tip_volume > 0.0:
        factor = (max_tip_volume * (1.0 - REPAIR_SLACK) / volume) ** (1.0 / 3.0)
        height = max(height * factor, space.tip_height.min)
        width = height if design.primitive == "sphere" else max(width * factor, space.tip_width.min)
    return replace(design, height=height, width=width, mass=mass)


def sample_feasible(space: DesignSpace, spec: Spec, rng: np.random.Generator) -> Genome:
    """A random genome whose design is feasible, resampled up to ``constraints.max_resamples``."""
    tries = spec.constraints.max_resamples
    for _ in range(tries):
        genome = space.sample(rng)
        if check(space.decode(genome), spec).feasible:
            return genome
    raise RuntimeError(f"no feasible design in {tries} random draws; widen the design space")
