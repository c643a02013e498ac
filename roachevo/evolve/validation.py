"""Held-out validation: the search's best designs and the standard leg on fresh conditions.

A search ranks designs by the episodes it drew; with conditions that vary, the best of them is
partly a fit to those draws. Validation re-scores the ``top_k`` distinct best designs of the
search and the standard leg on the same ``N`` held-out episodes, whose seeds
``derive_seed(run_seed, VALIDATION, e)`` come from a stream disjoint from every search seed
(``roachevo.seeding``), so every comparison is paired. For each design:

* ``objective``: the mean of its episodes' objectives (failed episodes excluded, and counted in
  ``failures``), with a 95 % confidence interval ``mean +- t_{0.975, n-1} s / sqrt(n)``;
* ``metrics``: the mean of each metric over its successful episodes;
* ``vs_standard``: the paired difference ``d_e = J_design,e - J_standard,e`` over the episodes
  where both succeeded: its mean, 95 % t-interval and the two-sided paired t-test's p-value
  (Student 1908; ``scipy.stats.ttest_rel``). ``verdict`` is ``better`` / ``worse`` when the
  interval excludes 0, else ``within noise``; with fewer than 2 pairs it is ``not tested``.

The run's validated best is the design with the fewest failed episodes, then the lowest mean.
When no condition varies every episode is the same, so one episode is run and nothing is tested.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from roachevo.backends.base import Backend
from roachevo.design.genes import design_key
from roachevo.design.genome import design_from_tip
from roachevo.design.record import Design
from roachevo.seeding import VALIDATION, derive_seed
from roachevo.sim.evaluate import SCALARS, Evaluation
from roachevo.spec.model import Spec
from roachevo.spec.search import ParetoObjective

FORMAT_VERSION = 1
LEVEL = 0.95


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


def validation_seeds(spec: Spec, episodes: int, first: int = 0) -> list[int]:
    """The held-out episode seeds ``first .. first + episodes - 1`` of the validation stream
    (one when no condition varies)."""
    n = episodes if spec.episodes_vary else min(episodes, 1)
    return [derive_seed(spec.seed, VALIDATION, e) for e in range(first, first + n)]


def t_interval(values: Sequence[float]) -> tuple[float, float] | None:
    """95 % Student-t confidence interval of the mean; ``None`` for fewer than 2 values."""
    from scipy import stats

    if len(values) < 2:
        return None
    arr = np.asarray(values, dtype=float)
    half = float(stats.t.ppf(0.5 + LEVEL / 2, len(arr) - 1)) * float(arr.std(ddof=1))
    half /= math.sqrt(len(arr))
    mean = float(arr.mean())
    return mean - half, mean + half


def paired_difference(design: Sequence[float], standard: Sequence[float]) -> dict[str, Any]:
    """Mean, 95 % CI, paired t-test p and verdict of ``design - standard`` (finite pairs)."""
    from scipy import stats

    pairs = [
        (a, b)
        for a, b in zip(design, standard, strict=True)
        if math.isfinite(a) and math.isfinite(b)
    ]
    diffs = [a - b for a, b in pairs]
    out: dict[str, Any] = {"difference": None, "ci": None, "p": None, "pairs": len(pairs)}
    if not diffs:
        out["verdict"] = "not tested"
        return out
    out["difference"] = float(np.mean(diffs))
    ci = t_interval(diffs)
    if ci is None:
        out["verdict"] = "not tested"
        return out
    out["ci"] = list(ci)
    if np.ptp(diffs) == 0.0:  # identical differences: the test is undefined, the sign is not
        out["p"] = 0.0 if diffs[0] != 0.0 else 1.0
    else:
        out["p"] = float(stats.ttest_rel([a for a, _ in pairs], [b for _, b in pairs]).pvalue)
    if ci[1] < 0.0:
        out["verdict"] = "better"
    elif ci[0] > 0.0:
        out["verdict"] = "worse"
    else:
        out["verdict"] = "within noise"
    return out


def _summary(candidate: Candidate, result: Evaluation) -> dict[str, Any]:
    objectives = [e.objective for e in result.episodes]
    ok = [e for e in result.episodes if e.failure is None and e.metrics is not None]
    finite = [e.objective for e in ok]
    metrics = (
        {name: float(np.mean([getattr(e.metrics, name) for e in ok])) for name in SCALARS}
        if ok
        else {}
    )
    ci = t_interval(finite)
    return {
        "role": candidate.role,
        "design": candidate.design.to_dict(),
        "search_objective": candidate.search_objective,
        "generation": candidate.generation,
        "objective": float(np.mean(finite)) if finite else None,
        "ci": list(ci) if ci is not None else None,
        "std": float(np.std(finite, ddof=1)) if len(finite) > 1 else None,
        "failures": len(objectives) - len(finite),
        "failure": result.failure if not result.episodes else None,
        "metrics": metrics,
        "episode_objectives": [v if math.isfinite(v) else None for v in objectives],
    }


def validate(
    spec: Spec,
    backend: Backend,
    candidates: Sequence[Candidate],
    episodes: int | None = None,
    first: int = 0,
    search_hypervolume: float | None = None,
) -> dict[str, Any]:
    """Evaluate the candidates and the standard leg on the held-out episodes (module docs);
    ``first`` skips that many episodes of the validation stream (a confirmation set that the
    selection never saw). For a pareto objective the result also has a ``front`` section
    (``roachevo.evolve.front_validation``)."""
    n = spec.validation.episodes if episodes is None else episodes
    seeds = validation_seeds(spec, n, first)
    standard = Candidate(design_from_tip(spec.robot.standard_tip), "standard")
    everyone = [*candidates, standard]
    results = backend.evaluate([c.design for c in everyone], [seeds] * len(everyone))
    designs = [_summary(c, r) for c, r in zip(everyone, results, strict=True)]
    reference = [e.objective for e in results[-1].episodes]
    for entry, result in zip(designs[:-1], results[:-1], strict=True):
        mine = [e.objective for e in result.episodes]
        entry["vs_standard"] = paired_difference(mine, reference) if mine and reference else None
    designs[-1]["vs_standard"] = None
    searched = [i for i, d in enumerate(designs[:-1]) if d["objective"] is not None]
    best = min(
        searched, key=lambda i: (designs[i]["failures"], designs[i]["objective"]), default=None
    )
    out: dict[str, Any] = {}
    if isinstance(spec.objective, ParetoObjective):
        from roachevo.evolve.front_validation import annotate_front

        out["front"] = annotate_front(spec.objective, designs, results, search_hypervolume)
    return {
        **out,
        "format_version": FORMAT_VERSION,
        "episodes": len(seeds),
        "requested_episodes": n,
        "varies": spec.episodes_vary,
        "seeds": seeds,
        "level": LEVEL,
        "designs": designs,
        "best": best,
        "evaluated_episodes": len(seeds) * len(everyone),
    }
