"""The ``atlas`` section: an archive of the best design in every cell of a grid of designs.

A single-best search answers "what is the best leg?"; a designer also asks "I want a rounded
tip, or a knee, for other reasons: what does it cost me?". An atlas keeps, for every cell of a
grid, the best design the search evaluated there (its *elite*), and validates every elite on
the held-out episodes, paired with the standard leg and with the atlas's best
(``roachevo.evolve.atlas``). Its axes, in this order:

- ``cells``: categorical genes, one cell per choice (``primitive``, ``joints``, or their full
  names ``front.primitive``, ``front.joints``; a short name must name one gene);
- ``bins``: binned continuous genes or metrics. A gene takes a count of equal cells over its
  normalised range (so a log-scaled gene such as ``tip_mass`` gets log-spaced cells in SI
  units); a metric takes ``{count, min, max}`` in its unit, values beyond the ends falling into
  the end cells.

Any optimiser keeps the atlas of its own evaluations. ``optimiser.kind: map_elites`` searches
for it (pyribs' MAP-Elites), over gene axes only: a metric is known only after an episode, and
MAP-Elites places a design in its cell when it is asked.

This module lists the gene names a design space declares without importing ``design/``
(:func:`declared_genes`, checked against ``roachevo.design.genes.genes_of`` by a test).
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import Discriminator, Field, Tag, model_validator

from roachevo.spec.base import SpecModel
from roachevo.spec.gene_catalog import GAIT_GENES, LEG_GENES
from roachevo.spec.search import METRICS, DesignSpace

# Metrics an atlas can bin: the objective's metrics and the episode's scalars
# (``roachevo.sim.evaluate.SCALARS``, checked by a test).
ATLAS_METRICS = (*METRICS, "distance", "energy", "speed")
MAX_CELLS = 4096

Count = Annotated[int, Field(ge=1, le=64)]


def _bins_tag(value: Any) -> str:
    return "metric" if isinstance(value, (dict, MetricBins)) else "gene"


class MetricBins(SpecModel):
    """Equal cells of a metric between ``min`` and ``max`` (in the metric's unit)."""

    count: Count = Field(description="Number of cells [-].")
    min: float = Field(description="Lower end of the first cell [metric unit].")
    max: float = Field(description="Upper end of the last cell [metric unit].")

    @model_validator(mode="after")
    def _ordered(self) -> MetricBins:
        if not self.max > self.min:
            raise ValueError(f"max ({self.max:g}) must be above min ({self.min:g})")
        return self


Bins = Annotated[
    Annotated[Count, Tag("gene")] | Annotated[MetricBins, Tag("metric")],
    Discriminator(
        _bins_tag,
        custom_error_type="bins",
        custom_error_message="expected a count of cells (a gene) or {count, min, max} (a metric)",
    ),
]


class AtlasSpec(SpecModel):
    """The cells of the design atlas (module docs); validated like the search's top_k."""

    cells: Annotated[list[str], Field(max_length=4)] = Field(
        default_factory=lambda: ["primitive", "joints"],
        description=(
            "Categorical genes whose choices make the cells (e.g. primitive, joints, or "
            "front.primitive)."
        ),
    )
    bins: dict[str, Bins] = Field(
        default_factory=dict,
        description=(
            "Binned axes after the cells: a continuous gene and a count of equal cells over "
            "its normalised range (e.g. tip_mass: 4), or a metric and {count, min, max} in its "
            "unit (e.g. speed: {count: 3, min: 0, max: 0.3})."
        ),
    )
    validate_elites: bool = Field(
        True,
        description=(
            "Validate every cell's elite on validation.episodes held-out episodes, paired with "
            "the standard leg and the atlas's best (cost: cells x episodes)."
        ),
    )

    @model_validator(mode="after")
    def _axes(self) -> AtlasSpec:
        names = [*self.cells, *self.bins]
        if not names:
            raise ValueError("an atlas needs at least one axis (cells or bins)")
        if len(set(names)) != len(names):
            raise ValueError(f"an axis is named twice: {', '.join(names)}")
        return self

    @property
    def axis_names(self) -> list[str]:
        """The axes in order: the cells, then the bins."""
        return [*self.cells, *self.bins]


def declared_genes(space: DesignSpace) -> dict[str, bool]:
    """Every gene of ``space`` by full name (``front.tip_mass``), True for a categorical one,
    in genome order (continuous genes, then categorical ones)."""
    found: list[tuple[str, bool]] = []
    if not space.declared:
        cont = ["tip_height", "tip_width", "tip_mass", "spring_constant"]
        found = [(f"front.{n}", False) for n in cont]
        found += [("front.primitive", True), ("front.joints", True)]
    for group in ("front", "middle", "rear"):
        genes = getattr(space.groups, group) if space.groups is not None else None
        for info in LEG_GENES if genes is not None else ():
            if getattr(genes, info.name) is not None:
                found.append((f"{group}.{info.name}", info.categorical))
    for info in GAIT_GENES if space.gait is not None else ():
        if getattr(space.gait, info.name) is not None:
            found.append((f"gait.{info.name}", False))
    ordered = [f for f in found if not f[1]] + [f for f in found if f[1]]
    return dict(ordered)


def resolve_gene(name: str, genes: dict[str, bool]) -> tuple[str | None, str | None]:
    """``(full name, None)`` for a gene named fully or by a unique short name, else
    ``(None, why)``."""
    if name in genes:
        return name, None
    matches = [full for full in genes if full.split(".", 1)[1] == name]
    if len(matches) == 1:
        return matches[0], None
    if matches:
        return None, f"{name!r} names {len(matches)} genes ({', '.join(matches)}): use one"
    return None, f"{name!r} is not a gene of this design space ({', '.join(genes)})"


def atlas_problems(atlas: AtlasSpec, space: DesignSpace, optimiser: str) -> list[tuple[str, str]]:
    """Problems of an atlas against its design space and optimiser, as ``(field, message)``
    (``field`` under ``atlas``); empty when the atlas is sound."""
    genes = declared_genes(space)
    out: list[tuple[str, str]] = []
    cells = 1
    for name in atlas.cells:
        full, why = resolve_gene(name, genes)
        if full is None:
            out.append(("cells", f"{why}"))
        elif not genes[full]:
            out.append(("cells", f"{name!r} is continuous: bin it under atlas.bins"))
    for name, bins in atlas.bins.items():
        count = bins if isinstance(bins, int) else bins.count
        cells *= count
        if isinstance(bins, MetricBins):
            if name not in ATLAS_METRICS:
                out.append(("bins", f"{name!r} is not a metric ({', '.join(ATLAS_METRICS)})"))
            elif optimiser == "map_elites":
                out.append(
                    ("bins", f"map_elites places designs by their genes; {name!r} is a metric")
                )
            continue
        full, why = resolve_gene(name, genes)
        if full is None:
            hint = " (a metric needs {count, min, max})" if name in ATLAS_METRICS else ""
            out.append(("bins", f"{why}{hint}"))
        elif genes[full]:
            out.append(("bins", f"{name!r} is categorical: list it under atlas.cells"))
    if cells > MAX_CELLS:
        out.append(("bins", f"{cells} binned cells is more than {MAX_CELLS}"))
    return out
