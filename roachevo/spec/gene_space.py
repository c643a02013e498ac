"""The declared genes of ``design_space``: ``groups`` (leg pairs) and ``gait``.

Each gene is an optional entry; a gene left out stays at its base value (the robot's standard
leg or gait). A continuous gene is a :class:`GeneRange` (bounds, scaling, optionally its unit
as a check); a categorical one is a list of choices (``joints``: an integer range). The names,
units and physical limits come from :mod:`roachevo.spec.gene_catalog`.
"""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

from pydantic import Field, field_validator, model_validator

from roachevo.spec.base import IntRange, LegShape, Primitive, Range, SpecModel
from roachevo.spec.gene_catalog import GAIT_GENE, LEG_GENE, GeneInfo

Scale = Literal["linear", "log"]


class GeneRange(Range):
    """Bounds of one continuous gene, in its unit (see the gene's description)."""

    scale: Scale | None = Field(
        None,
        description=(
            "How the genome spans the range: 'linear', or 'log' (log-uniform); null = 'log' "
            "when max / min >= 10, else 'linear'."
        ),
    )
    unit: str | None = Field(
        None, description="The gene's unit, as a check: it must match the catalogue's."
    )

    @model_validator(mode="after")
    def _log_positive(self) -> GeneRange:
        if self.scale == "log" and self.min <= 0:
            raise ValueError("a log-scaled gene needs min > 0")
        return self

    def is_log(self) -> bool:
        """Whether the genome maps this range log-uniformly."""
        if self.scale is not None:
            return self.scale == "log"
        return self.min > 0 and self.max / self.min >= 10.0


def unique_list(values: list[str], what: str) -> list[str]:
    """``values`` unchanged, or ValueError naming the repeated entries."""
    dupes = sorted({v for v in values if values.count(v) > 1})
    if dupes:
        raise ValueError(f"each {what} may appear once; repeated: {', '.join(dupes)}")
    return values


def _gene_problems(model: SpecModel, catalogue: dict[str, GeneInfo]) -> list[str]:
    out = []
    for name, info in catalogue.items():
        value = getattr(model, name, None)
        if not isinstance(value, GeneRange):
            continue
        problem = info.problem(value.min, value.max)
        if problem:
            out.append(f"{name}: {problem}")
        if value.unit is not None and value.unit != info.unit:
            out.append(f"{name}: unit is {info.unit!r}, not {value.unit!r}")
    return out


def _desc(name: str, catalogue: dict[str, GeneInfo], what: str) -> str:
    info = catalogue[name]
    unit = f" [{info.unit}]" if info.unit not in ("", "-") else " [-]"
    return f"{what}{unit}; null = not a gene (kept at the standard value)."


class _GeneSection(SpecModel):
    """A mapping of gene names to ranges or choices, checked against its ``catalogue``."""

    catalogue: ClassVar[dict[str, GeneInfo]] = {}

    @model_validator(mode="after")
    def _within_limits(self) -> _GeneSection:
        problems = _gene_problems(self, self.catalogue)
        if problems:
            raise ValueError("; ".join(problems))
        return self


class LegGenes(_GeneSection):
    """The genes of one leg pair (left and right legs identical). Leave a gene out to keep it
    at the standard leg's value."""

    catalogue: ClassVar[dict[str, GeneInfo]] = LEG_GENE

    tip_height: GeneRange | None = Field(
        None, description=_desc("tip_height", LEG_GENE, "Tip extent along the leg")
    )
    tip_width: GeneRange | None = Field(
        None, description=_desc("tip_width", LEG_GENE, "Tip cross-section (not for spheres)")
    )
    tip_mass: GeneRange | None = Field(None, description=_desc("tip_mass", LEG_GENE, "Tip mass"))
    spring_constant: GeneRange | None = Field(
        None, description=_desc("spring_constant", LEG_GENE, "Stiffness of each compliant joint")
    )
    spoke_length: GeneRange | None = Field(
        None, description=_desc("spoke_length", LEG_GENE, "Hip to tip of a straight spoke")
    )
    arc_radius: GeneRange | None = Field(
        None, description=_desc("arc_radius", LEG_GENE, "Radius of a C-leg's arc")
    )
    arc_angle: GeneRange | None = Field(
        None, description=_desc("arc_angle", LEG_GENE, "Angle a C-leg's arc turns through")
    )
    thickness: GeneRange | None = Field(
        None, description=_desc("thickness", LEG_GENE, "Diameter of a C-leg's section")
    )
    primitive: Annotated[list[Primitive], Field(min_length=1)] | None = Field(
        None, description="Allowed tip shapes; null = the standard tip's."
    )
    joints: IntRange | None = Field(
        None, description="Allowed numbers of compliant joints; null = the standard (0)."
    )
    leg_shape: Annotated[list[LegShape], Field(min_length=1)] | None = Field(
        None, description="Allowed leg shapes: 'spoke' (straight) and 'c_leg'; null = spoke."
    )

    @field_validator("primitive", "leg_shape")
    @classmethod
    def _unique(cls, values: list[str] | None) -> list[str] | None:
        return None if values is None else unique_list(values, "choice")


class LegGroups(SpecModel):
    """Leg pairs to redesign, each with its own genes; a pair left out keeps standard legs."""

    front: LegGenes | None = Field(None, description="The front pair (the report's).")
    middle: LegGenes | None = Field(None, description="The middle pair.")
    rear: LegGenes | None = Field(None, description="The rear pair.")


class GaitGenes(_GeneSection):
    """Genes of the open-loop gait, co-designed with the legs. Leave a gene out to keep the
    robot's value."""

    catalogue: ClassVar[dict[str, GeneInfo]] = GAIT_GENE

    frequency: GeneRange | None = Field(
        None, description=_desc("frequency", GAIT_GENE, "Leg revolutions per second")
    )
    duty_factor: GeneRange | None = Field(
        None, description=_desc("duty_factor", GAIT_GENE, "Fraction of a revolution in stance")
    )
    stance_sweep: GeneRange | None = Field(
        None, description=_desc("stance_sweep", GAIT_GENE, "Angle swept in stance")
    )
    steering_gain: GeneRange | None = Field(
        None, description=_desc("steering_gain", GAIT_GENE, "Left/right phase-rate gain")
    )
