"""The designs a validation re-scores: the search's best distinct designs, or its front's.

:func:`distinct_best` picks the ``top_k`` best distinct designs of a scalar search (of the
rows ``roachevo.store.unpruned`` keeps);
:func:`front_candidates` thins a pareto search's final front. Both return :class:`Candidate`
records for ``roachevo.evolve.validation.validate``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from roachevo.design.genes import design_key
from roachevo.design.record import Design


@dataclass(frozen=True)
class Candidate:
    """A design to validate, with where it came from in the search."""

    design: Design
    role: str  # "search" or "standard"
    search_objective: float | None = None  # its objective during the search
    generation: int | None = None


def distinct_best(rows: Sequence[tuple[dict[str, Any], float, int]], k: int) -> list[Candidate]:
    """The ``k`` lowest-objective distinct designs of ``(design, objective, generation)`` rows
    (finite objectives only; on equal objectives the earlier row first). Designs that differ
    only in genes without effect (a rigid tip's spring constant) are the same design."""
    order = sorted(
        (i for i, r in enumerate(rows) if math.isfinite(r[1])), key=lambda i: (rows[i][1], i)
    )
    seen: set[str] = set()
    out: list[Candidate] = []
    for i in order:
        design, value, generation = rows[i]
        key = design_key(design)
        if key in seen:
            continue
        seen.add(key)
        out.append(Candidate(Design.from_dict(design), "search", value, generation))
        if len(out) == k:
            break
    return out


def front_candidates(members: Sequence[dict[str, Any]], metric: str, k: int) -> list[Candidate]:
    """Distinct front members sorted by ``metric``, thinned to ``k`` evenly spaced ones."""
    seen: set[str] = set()
    distinct = []
    for m in sorted(members, key=lambda m: float(m["metrics"][metric])):
        key = design_key(m["design"])
        if key not in seen:
            seen.add(key)
            distinct.append(m)
    if len(distinct) > k:
        picks = sorted({round(i * (len(distinct) - 1) / max(k - 1, 1)) for i in range(k)})
        distinct = [distinct[i] for i in picks]
    return [
        Candidate(Design.from_dict(m["design"]), "search", m.get("objective"), m["generation"])
        for m in distinct
    ]
