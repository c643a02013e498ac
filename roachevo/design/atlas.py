"""A run's design atlas: the cells of the spec's ``atlas`` section and the elite of each.

An atlas axis (:class:`Axis`) is a categorical gene (one cell per choice), a continuous gene
(``bins`` equal cells of its normalised range ``[0, 1]``, i.e. of ``log(value)`` for a
log-scaled gene) or a metric (``bins`` equal cells of ``[min, max]`` in its unit, values beyond
the ends in the end cells). A design's cell is the tuple of its indices on every axis.

The *elite* of a cell is its search evaluation with the lowest finite objective (on equal
objectives the earlier row): every optimiser's stored evaluations make an atlas, and
``map_elites`` (pyribs) is the optimiser that searches for one, seeing the gene axes as
:class:`~roachevo.optim.base.CellAxis` (:func:`optimiser_cells`). Genes are read from the stored
design (:meth:`DesignSpace.encode`), so a repaired design is placed where it was simulated.
Validation of the elites: ``roachevo.evolve.atlas_validation``; records for ``show``,
``report`` and ``compare``: ``roachevo.report.atlas_records``.

A cell's *key* is its labels joined by commas, e.g. ``sphere,1`` (primitive, joints); a binned
axis labels its cells ``1`` .. ``bins``. ``--pick cell:sphere,1`` names a cell by its key.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from roachevo.design.genome import DesignSpace, reflect
from roachevo.design.record import Design
from roachevo.spec.atlas import AtlasSpec, MetricBins, resolve_gene


class Evaluated(Protocol):
    """What an atlas reads of an evaluation (a ``roachevo.store.EvaluationRow``)."""

    @property
    def design(self) -> dict[str, Any]: ...

    @property
    def objective(self) -> float: ...

    @property
    def metrics(self) -> dict[str, float]: ...

    @property
    def generation(self) -> int: ...

    @property
    def iteration(self) -> int: ...

    @property
    def candidate(self) -> int: ...


@dataclass(frozen=True)
class Axis:
    """One axis of the atlas.

    Attributes:
        name: the gene's full name (``front.primitive``) or the metric's name.
        kind: ``category`` (categorical gene), ``gene`` (binned continuous gene) or ``metric``.
        labels: one label per cell, in index order (a choice, or ``1`` .. ``bins``).
        edges: the ``bins + 1`` cell edges of a binned axis, in the gene's or metric's unit.
        unit: the unit of the edges (``""`` for a category).
        index: the gene's position in the genome's flat list (``-1`` for a metric).
    """

    name: str
    kind: str
    labels: tuple[str, ...]
    edges: tuple[float, ...] = ()
    unit: str = ""
    index: int = -1

    @property
    def bins(self) -> int:
        return len(self.labels)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "kind": self.kind,
            "labels": list(self.labels),
            "edges": list(self.edges),
            "unit": self.unit,
        }


def _edges(space: DesignSpace, j: int, bins: int) -> tuple[float, ...]:
    """SI edges of ``bins`` equal cells of continuous gene ``j``'s normalised range."""
    grid = np.zeros((bins + 1, space.n_cont))
    grid[:, j] = np.linspace(0.0, 1.0, bins + 1)
    return tuple(float(space.to_si(row)[j]) for row in grid)


def axes_of(
    atlas: AtlasSpec, space: DesignSpace, metric_units: Mapping[str, str] | None = None
) -> tuple[Axis, ...]:
    """The atlas's axes over ``space`` (the spec validator has checked every name); a metric
    axis takes its unit from ``metric_units`` (``roachevo.sim.metrics.METRIC_UNITS``)."""
    genes = {g.name: g.categorical for g in space.genes}
    cont = [g.name for g in space.cont_genes]
    cats = [g.name for g in space.cat_genes]
    out = []
    for name in atlas.cells:
        full, _ = resolve_gene(name, genes)
        assert full is not None
        k = cats.index(full)
        labels = tuple(str(c) for c in space.cat_genes[k].choices)
        out.append(Axis(full, "category", labels, index=space.n_cont + k))
    for name, bins in atlas.bins.items():
        labels = tuple(str(i + 1) for i in range(bins if isinstance(bins, int) else bins.count))
        if isinstance(bins, MetricBins):
            edges = tuple(float(v) for v in np.linspace(bins.min, bins.max, bins.count + 1))
            unit = (metric_units or {}).get(name, "")
            out.append(Axis(name, "metric", labels, edges, unit))
            continue
        full, _ = resolve_gene(name, genes)
        assert full is not None
        j = cont.index(full)
        unit = space.cont_genes[j].unit
        out.append(Axis(full, "gene", labels, _edges(space, j, bins), unit, index=j))
    return tuple(out)


def gene_axes(axes: Sequence[Axis]) -> tuple[tuple[int, int], ...]:
    """``(genome index, bins)`` of every gene axis: what an optimiser sees as its
    :class:`~roachevo.optim.base.CellAxis` (a metric is not known at ask time)."""
    return tuple((a.index, a.bins) for a in axes if a.kind != "metric")


def _bin(value: float, lo: float, hi: float, bins: int) -> int:
    return min(max(math.floor((value - lo) / (hi - lo) * bins), 0), bins - 1)


def cell_of(
    axes: Sequence[Axis], space: DesignSpace, design: Design, metrics: dict[str, float]
) -> tuple[int, ...] | None:
    """The cell of an evaluated design, or ``None`` when a metric axis has no finite value
    or a gene is outside the design space."""
    try:
        genome = space.encode(design)
    except ValueError:
        return None
    flat = genome.to_list()
    out = []
    for axis in axes:
        if axis.kind == "category":
            out.append(int(flat[axis.index]))
        elif axis.kind == "gene":
            g = float(reflect(np.array([float(flat[axis.index])]))[0])
            out.append(_bin(g, 0.0, 1.0, axis.bins))
        else:
            value = metrics.get(axis.name)
            if value is None or not math.isfinite(value):
                return None
            out.append(_bin(float(value), axis.edges[0], axis.edges[-1], axis.bins))
    return tuple(out)


def cell_key(axes: Sequence[Axis], cell: Sequence[int]) -> str:
    """The cell's labels joined by commas (``sphere,1``)."""
    return ",".join(axis.labels[i] for axis, i in zip(axes, cell, strict=True))


@dataclass(frozen=True)
class Elite:
    """The best search evaluation of one cell, and how many evaluations the cell had."""

    cell: tuple[int, ...]
    key: str
    row: Evaluated
    evaluations: int  # search evaluations placed in the cell, failed ones included
    failures: int


def elites(axes: Sequence[Axis], space: DesignSpace, rows: Iterable[Evaluated]) -> list[Elite]:
    """The elite of every cell that holds a successful search evaluation, in cell order.

    A failed or infeasible evaluation has no metrics to place it by, so it counts in its gene
    cell only when every axis is a gene."""
    best: dict[tuple[int, ...], Evaluated] = {}
    counts: dict[tuple[int, ...], list[int]] = {}
    for row in rows:
        ok = math.isfinite(row.objective)
        cell = cell_of(axes, space, Design.from_dict(row.design), row.metrics if ok else {})
        if cell is None:
            continue
        tally = counts.setdefault(cell, [0, 0])
        tally[0] += 1
        tally[1] += 0 if ok else 1
        if ok and (cell not in best or row.objective < best[cell].objective):
            best[cell] = row
    return [
        Elite(cell, cell_key(axes, cell), best[cell], counts[cell][0], counts[cell][1])
        for cell in sorted(best)
    ]


def n_cells(axes: Sequence[Axis]) -> int:
    """The number of cells of the grid."""
    return math.prod(a.bins for a in axes)


def search_record(axes: Sequence[Axis], found: Sequence[Elite]) -> dict[str, Any]:
    """The atlas of the search alone (``"validated": false``): its axes and every elite with
    where it was evaluated; the best cell is the lowest search objective. The start of
    ``atlas.json`` (``roachevo.evolve.atlas_validation``) and of ``show``'s unfinished atlas."""
    cells = [
        {
            "key": e.key,
            "cell": list(e.cell),
            "labels": [axis.labels[i] for axis, i in zip(axes, e.cell, strict=True)],
            "design": e.row.design,
            "search_objective": e.row.objective,
            "search_metrics": e.row.metrics,
            "generation": e.row.generation,
            "iteration": e.row.iteration,
            "candidate": e.row.candidate,
            "evaluations": e.evaluations,
            "failures": e.failures,
        }
        for e in found
    ]
    best = min(found, key=lambda e: e.row.objective).key if found else None
    return {
        "axes": [a.to_dict() for a in axes],
        "cells_total": n_cells(axes),
        "cells": cells,
        "validated": False,
        "best": best,
    }
