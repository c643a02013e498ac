"""The ``design_space``, ``constraints`` and ``objective`` sections: what is searched, how."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import Discriminator, Field, Tag, field_validator, model_validator

from roachevo.spec.base import (
    REPORT_PRIMITIVES,
    IntRange,
    NonNegative,
    PositiveRange,
    Primitive,
    SpecModel,
)
from roachevo.spec.gene_catalog import LEGACY_FIELDS
from roachevo.spec.gene_space import GaitGenes, LegGroups, unique_list
from roachevo.spec.robot import TipSpec

METRICS = (
    "deviation",
    "normalized_deviation",
    "cost_of_transport",
    "cross_track_error",
    "progress",
    "electrical_energy",
    "electrical_cot",
    "electrical_per_metre",
)
Metric = Literal[
    "deviation",
    "normalized_deviation",
    "cost_of_transport",
    "cross_track_error",
    "progress",
    "electrical_energy",
    "electrical_cot",
    "electrical_per_metre",
]


def _initial_tag(value: Any) -> str:
    return "values" if isinstance(value, (dict, TipSpec)) else "name"


InitialDesign = Annotated[
    Annotated[Literal["random", "standard"], Tag("name")] | Annotated[TipSpec, Tag("values")],
    Discriminator(
        _initial_tag,
        custom_error_type="initial_design",
        custom_error_message="expected 'random', 'standard' or a mapping of tip values",
    ),
]


def _range(lo: float, hi: float) -> PositiveRange:
    return PositiveRange(min=lo, max=hi)


class DesignSpace(SpecModel):
    """The genes searched and where the search starts.

    The leg genes are either the report's front-tip space (``tip_height`` ... ``joints``, the
    default) or the declared genes of ``groups`` (leg pairs); not both. Declared ``gait``
    genes are added to either: without ``groups`` they join the report's tip genes (gait
    alone: ``groups: {}``, no leg pair redesigned).
    """

    tip_height: PositiveRange = Field(
        default_factory=lambda: _range(0.004, 0.05),
        description="Tip extent along the leg [m] (sphere: diameter).",
    )
    tip_width: PositiveRange = Field(
        default_factory=lambda: _range(0.004, 0.05),
        description="Tip cross-section: cube side, cylinder diameter [m] (unused by spheres).",
    )
    tip_mass: PositiveRange = Field(
        default_factory=lambda: _range(0.001, 0.05), description="Tip mass [kg]."
    )
    spring_constant: PositiveRange = Field(
        default_factory=lambda: _range(0.01, 1.0),
        description="Rotational stiffness of each compliant joint [N m/rad].",
    )
    primitives: Annotated[list[Primitive], Field(min_length=1)] = Field(
        default_factory=lambda: list(REPORT_PRIMITIVES), description="Allowed tip shapes."
    )
    joints: IntRange = Field(
        default_factory=IntRange, description="Allowed numbers of compliant joints per leg."
    )
    groups: LegGroups | None = Field(
        None,
        description=(
            "Declared leg genes per leg pair (front, middle, rear); replaces the tip_* fields "
            "above. null = the report's front-tip space given by those fields."
        ),
    )
    gait: GaitGenes | None = Field(
        None,
        description=(
            "Declared gait genes (frequency, duty factor, ...), added to the leg genes (the "
            "tip fields above, or groups); null = none."
        ),
    )
    initial: InitialDesign = Field(
        "random",
        description=(
            "Starting design: 'random' (drawn from the run seed), 'standard' (the robot's "
            "standard legs and gait) or explicit front-tip values."
        ),
    )

    @field_validator("primitives")
    @classmethod
    def _unique_primitives(cls, prims: list[str]) -> list[str]:
        return unique_list(prims, "primitive")

    @model_validator(mode="after")
    def _one_way_of_declaring(self) -> DesignSpace:
        defaults = DesignSpace.model_construct()
        legacy = sorted(
            name
            for name in set(LEGACY_FIELDS) & self.model_fields_set
            if getattr(self, name) != getattr(defaults, name)
        )
        if self.groups is not None and legacy:
            raise ValueError(
                f"{', '.join(legacy)}: with design_space.groups, declare the front genes under "
                "groups.front (e.g. groups.front.tip_mass), not here"
            )
        return self

    @property
    def declared(self) -> bool:
        """Whether the leg genes come from ``groups`` rather than the report's tip fields
        (``gait`` genes are added in both cases)."""
        return self.groups is not None


class Constraints(SpecModel):
    """Feasibility of a design, checked from geometry before any simulation (report 3.3)."""

    max_leg_volume_ratio: Annotated[float, Field(gt=0, le=1)] = Field(
        0.25, description="Largest allowed volume of one redesigned leg / body volume [-]."
    )
    max_leg_mass_ratio: Annotated[float, Field(gt=0, le=1)] = Field(
        0.20, description="Largest allowed mass of one redesigned leg / body mass [-]."
    )
    infeasible: Literal["reject", "penalty", "repair"] = Field(
        "reject",
        description=(
            "What to do with an infeasible design: 'reject' and resample it, add a 'penalty' to "
            "its objective, or 'repair' it by projection onto the feasible set."
        ),
    )
    penalty: Annotated[float, Field(gt=0)] = Field(
        100.0, description="Objective added per unit of ratio violation under 'penalty' [-]."
    )
    max_payload_ratio: Annotated[float, Field(ge=0, le=10)] = Field(
        1.0,
        description=(
            "Largest payload (conditions.robot.payload) / body mass [-]; OpenRoACH carries "
            "about its own mass."
        ),
    )
    max_resamples: Annotated[int, Field(ge=1, le=100_000)] = Field(
        1000, description="Resampling attempts per design under 'reject' before giving up."
    )
    min_speed: NonNegative = Field(
        0.0,
        description=(
            "Slowest accepted speed along the path [m/s], its episodes' speeds aggregated by "
            "evaluation.aggregate (slower counting as worse): a slower design is refused, "
            "whatever its objective (0: off)."
        ),
    )


class ObjectiveTerm(SpecModel):
    """One weighted metric of the objective (lower is better)."""

    metric: Metric = Field(description="Metric name (see docs/metrics.md).")
    weight: Annotated[float, Field(gt=0, le=1e6)] = Field(
        description="Multiplier of the metric in the weighted sum [1/metric unit]."
    )


def _thesis_objective() -> list[ObjectiveTerm]:
    return [
        ObjectiveTerm(metric="cost_of_transport", weight=0.025),
        ObjectiveTerm(metric="deviation", weight=1.0),
    ]


class WeightedObjective(SpecModel):
    """One minimised number: a weighted sum of metrics (report: 0.025 CoT + 1.0 Eq. 3.1)."""

    kind: Literal["weighted"] = Field(
        "weighted",
        description="'weighted': one number, the sum below; 'pareto': a front of 2-3 metrics.",
    )
    terms: Annotated[list[ObjectiveTerm], Field(min_length=1)] = Field(
        default_factory=_thesis_objective, description="Weighted metrics, summed."
    )

    @field_validator("terms")
    @classmethod
    def _unique_metrics(cls, terms: list[ObjectiveTerm]) -> list[ObjectiveTerm]:
        unique_list([t.metric for t in terms], "metric")
        return terms


class ParetoObjective(SpecModel):
    """Two or three metrics minimised together: the result is their non-dominated front.

    The hypervolume of a front is measured against ``reference``, a point worse than any design
    worth keeping. Left out, it is resolved when the run starts as twice the standard leg's
    metrics on episodes whose seeds do not depend on the run seed (``roachevo.seeding``
    stream ``REFERENCE``), so every run of a scenario shares it and their hypervolumes compare.
    The resolved point is written into the run's spec. Each design also gets one summary
    number, ``objective = mean_i(metric_i / reference_i)`` (0.5 for a design exactly half the
    reference in every metric), which progress tables show; the front is the result.
    """

    kind: Literal["pareto"] = Field(
        description="'pareto': the non-dominated front of `metrics`; 'weighted': one sum."
    )
    metrics: Annotated[list[Metric], Field(min_length=2, max_length=3)] = Field(
        description="The metrics traded off, each minimised (see docs/metrics.md)."
    )
    reference: dict[Metric, Annotated[float, Field(gt=0, le=1e9)]] | None = Field(
        None,
        description=(
            "Hypervolume reference point, one value per metric in its unit; null = twice the "
            "standard leg's metrics, resolved at run start."
        ),
    )

    @field_validator("metrics")
    @classmethod
    def _unique(cls, metrics: list[str]) -> list[str]:
        return unique_list(metrics, "metric")

    @model_validator(mode="after")
    def _reference_matches(self) -> ParetoObjective:
        if self.reference is not None and set(self.reference) != set(self.metrics):
            raise ValueError(
                f"reference needs exactly the metrics {', '.join(self.metrics)}, "
                f"got {', '.join(sorted(self.reference)) or 'none'}"
            )
        return self

    def reference_point(self) -> tuple[float, ...]:
        """The reference in ``metrics`` order; ValueError when not yet resolved."""
        if self.reference is None:
            raise ValueError(
                "objective.reference is not resolved yet: a run resolves it at start "
                "(roachevo.runs.reference.resolve_reference), or set it in the spec"
            )
        return tuple(float(self.reference[m]) for m in self.metrics)


def _objective_tag(value: Any) -> str | None:
    if isinstance(value, dict):
        kind = value.get("kind", "weighted")
    elif isinstance(value, (WeightedObjective, ParetoObjective)):
        kind = value.kind
    else:
        return None  # not a mapping: the custom error below
    return kind if kind in ("weighted", "pareto") else "weighted"


Objective = Annotated[
    Annotated[WeightedObjective, Tag("weighted")] | Annotated[ParetoObjective, Tag("pareto")],
    Discriminator(
        _objective_tag,
        custom_error_type="objective",
        custom_error_message="expected a mapping: {kind: weighted, terms: [...]} or "
        "{kind: pareto, metrics: [...]}",
    ),
]


def objective_terms(
    objective: WeightedObjective | ParetoObjective,
) -> tuple[tuple[str, float], ...]:
    """(metric, weight) pairs of the scalar objective: the weighted terms, or for a front
    ``1 / (k reference_i)`` per metric (the summary number of :class:`ParetoObjective`)."""
    if isinstance(objective, WeightedObjective):
        return tuple((t.metric, t.weight) for t in objective.terms)
    point = objective.reference_point()
    k = len(point)
    return tuple((m, 1.0 / (k * r)) for m, r in zip(objective.metrics, point, strict=True))
