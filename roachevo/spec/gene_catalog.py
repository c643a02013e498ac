"""The catalogue of design genes: every gene a spec may declare, with its unit and limits.

A gene is a spec entry (``design_space.groups.<group>.<name>`` for a leg pair, or
``design_space.gait.<name>``) plus its effect in the walker. This module holds the data both
the spec validator and :mod:`roachevo.design.genes` (the runtime gene list) read: names,
the :class:`~roachevo.design.record.Design` field each sets, units, labels and the physical
limits a range must stay within. It lives in ``spec/`` because the validator needs it and
``spec/`` imports nothing above itself; the behaviour (encoding, activity) lives in
``design/genes.py``. Adding a gene: one entry here, one field in the spec model of its
section, and its effect in ``sim/walker.py``.

The order of each tuple is the order of the genome (continuous genes first, then the
categorical ones); it never changes for existing genes, so old genomes keep their meaning.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class GeneInfo:
    """One gene kind.

    Attributes:
        name: the key in the spec (``tip_height``, ``frequency``, ...).
        field: the :class:`~roachevo.design.record.Design` / ``LegDesign`` attribute it sets.
        unit: SI unit as printed in tables (``"-"`` for none).
        label: short human name for tables and axes.
        categorical: True for a gene with a list of choices.
        low, high: physical limits of a continuous range; ``low_open`` excludes ``low``.
        default: a gait gene's value when it is not a gene (the walker's default).
    """

    name: str
    field: str
    unit: str
    label: str
    categorical: bool = False
    low: float = 0.0
    high: float = math.inf
    low_open: bool = True
    default: float | None = None

    def problem(self, lo: float, hi: float) -> str | None:
        """Why the range ``[lo, hi]`` breaks this gene's physical limits, or ``None``."""
        if (lo <= self.low if self.low_open else lo < self.low) or hi > self.high:
            left = "(" if self.low_open else "["
            return f"must lie within {left}{self.low:g}, {self.high:g}] {self.unit}".rstrip()
        return None


# fmt: off
LEG_GENES: tuple[GeneInfo, ...] = (
    GeneInfo("tip_height", "height", "m", "tip height", high=0.2),
    GeneInfo("tip_width", "width", "m", "tip width", high=0.2),
    GeneInfo("tip_mass", "mass", "kg", "tip mass", high=1.0),
    GeneInfo("spring_constant", "spring_constant", "N m/rad", "spring constant", high=100.0),
    GeneInfo("spoke_length", "spoke_length", "m", "spoke length", high=0.2),
    GeneInfo("arc_radius", "arc_radius", "m", "C-leg arc radius", high=0.2),
    GeneInfo("arc_angle", "arc_angle", "rad", "C-leg arc angle", high=2.0 * math.pi),
    GeneInfo("thickness", "thickness", "m", "C-leg thickness", high=0.05),
    GeneInfo("primitive", "primitive", "", "tip primitive", categorical=True),
    GeneInfo("joints", "joints", "", "joints", categorical=True),
    GeneInfo("leg_shape", "shape", "", "leg shape", categorical=True),
)
GAIT_GENES: tuple[GeneInfo, ...] = (
    GeneInfo("frequency", "gait_frequency", "Hz", "gait frequency", high=8.0, default=3.0),
    GeneInfo("duty_factor", "duty", "-", "duty factor", low=0.1, high=0.9, low_open=False,
             default=0.55),
    GeneInfo("stance_sweep", "stance_sweep", "rad", "stance sweep", high=2.0 * math.pi - 0.1,
             default=1.0),
    GeneInfo("steering_gain", "steer_gain", "-", "steering gain", high=1.0, low_open=False,
             default=0.3),
)
# fmt: on
LEG_GENE = {g.name: g for g in LEG_GENES}
GAIT_GENE = {g.name: g for g in GAIT_GENES}
LEGACY_FIELDS = ("tip_height", "tip_width", "tip_mass", "spring_constant", "primitives", "joints")
"""``design_space`` fields of the report's front-tip space (kept: old specs stay valid)."""
