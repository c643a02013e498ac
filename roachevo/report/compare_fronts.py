"""Fronts in ``roachevo compare``: each pareto run's final hypervolume, per group and per pair.

A pareto run (``objective.kind: pareto``) stores its search front after every generation
(``fronts`` table, :mod:`roachevo.evolve.front`) and, once validated, the validated front
(``front`` section of ``validation.json``, :mod:`roachevo.evolve.front_validation`). Compare
reads the final search front (members and normalised hypervolume [-]) and the validated
front (its members' held-out means and hypervolume [-]) of each run (:func:`load_front`).

Hypervolumes compare only under one reference point. When every pareto run has the same
reference the stored hypervolumes are used as they are; otherwise every run's hypervolumes
are recomputed from its stored members under the **common reference**, the componentwise
maximum of the runs' references (:func:`hypervolume_under`), and a note says so. Runs that
trade off different metrics have no common hypervolume: each keeps its own, and no pair is
tested. Higher hypervolume is better; each group's is the median and quartiles over its
pareto runs (:func:`roachevo.stats.spread`), each pair is compared like the final
objectives (bootstrap CI of the median difference, Mann-Whitney U, Cliff's delta,
"within noise" when the CI contains 0) with ``higher_is_better``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations
from typing import Any

import numpy as np

from roachevo import stats
from roachevo.optim.pareto import hypervolume
from roachevo.report import pairwise
from roachevo.report.compare_notes import front_notes
from roachevo.report.compare_records import Group, RunFront, RunRecord
from roachevo.report.front_figures import OverlayRecords, overlay_records, point
from roachevo.sim.metrics import METRIC_UNITS
from roachevo.store import FrontRow

QUANTITIES = {
    "search_hypervolume": "search hypervolume",
    "validated_hypervolume": "validated hypervolume",
}
STATISTICS = {
    "hypervolume": "normalised hypervolume [-] of a run's final front: metrics divided by the "
    "reference point, measured against (1, ..., 1); higher is better",
    "search_hypervolume": "of the search's final front (fronts table), on the search episodes",
    "validated_hypervolume": "of the validated front (validation.json), on held-out episodes",
    "reference": "the stored hypervolumes when every run has the same reference point, else "
    "every hypervolume recomputed from the stored front members under the componentwise "
    "maximum of the references (recomputed: true)",
    "pairs": "as for the final objectives (paired by seed where the pareto runs' seeds match, "
    "else unpaired; Holm-adjusted in one family with them), with positive differences meaning "
    "a is better",
}


def load_front(fronts: Sequence[FrontRow], validation: dict[str, Any] | None) -> RunFront | None:
    """The final fronts of a run (None for a weighted run: no stored front)."""
    if not fronts:
        return None
    last = fronts[-1]
    k = len(last.metrics)
    found = [point(m.get("metrics"), last.metrics) for m in last.members]
    members = np.array([p for p in found if p is not None], dtype=float).reshape(-1, k)
    section = (validation or {}).get("front")
    validated, volume, on_front = None, None, None
    if section:
        designs = (validation or {})["designs"]
        held = [point(designs[i].get("metrics"), last.metrics) for i in section["members"]]
        validated = np.array([p for p in held if p is not None], dtype=float).reshape(-1, k)
        volume = section.get("hypervolume")
        on_front = bool(section.get("standard_on_front"))
    return RunFront(
        last.metrics,
        last.reference,
        last.generation,
        members,
        float(last.hypervolume),
        validated,
        None if volume is None else float(volume),
        on_front,
    )


def hypervolume_under(points: np.ndarray, reference: Sequence[float]) -> float:
    """Normalised hypervolume [-] of ``points`` (in metric units) under ``reference``: the
    same arithmetic as :func:`roachevo.evolve.front.normalised_hypervolume`."""
    ref = np.asarray(reference, dtype=float)
    normalised = np.asarray(points, dtype=float).reshape(-1, len(ref)) / ref
    return hypervolume(normalised, [1.0] * len(ref))


@dataclass(frozen=True)
class FrontComparison:
    """What compare adds for pareto runs: ``section`` is comparison.json's ``fronts``."""

    section: dict[str, Any]
    notes: list[str]
    overlay: OverlayRecords | None


def _pareto_runs(group: Group) -> list[RunRecord]:
    return [r for r in group.runs if r.front is not None]


def _run_entry(
    label: str, run: RunRecord, reference: tuple[float, ...] | None, recomputed: bool
) -> dict[str, Any]:
    front = run.front
    assert front is not None
    search, validated = front.search_hypervolume, front.validated_hypervolume
    if recomputed and reference is not None:
        search = hypervolume_under(front.members, reference)
        if front.validated is not None:
            validated = hypervolume_under(front.validated, reference)
    return {
        "group": label,
        "name": run.name,
        "seed": run.seed,
        "metrics": list(front.metrics),
        "reference": list(front.reference),
        "generation": front.generation,
        "members": len(front.members),
        "validated_members": None if front.validated is None else len(front.validated),
        "search_hypervolume": search,
        "validated_hypervolume": validated,
        "stored_search_hypervolume": front.search_hypervolume,
        "stored_validated_hypervolume": front.validated_hypervolume,
        "standard_on_front": front.standard_on_front,
    }


def _sample(label: str, runs: list[dict[str, Any]], key: str) -> pairwise.Sample:
    chosen = [r for r in runs if r[key] is not None]
    return pairwise.Sample(label, tuple(r[key] for r in chosen), tuple(r["seed"] for r in chosen))


def _group_entry(label: str, total: int, runs: list[dict[str, Any]]) -> dict[str, Any]:
    validated = [r["validated_hypervolume"] for r in runs if r["validated_hypervolume"] is not None]
    on_front = [r["standard_on_front"] for r in runs if r["standard_on_front"] is not None]
    return {
        "label": label,
        "runs": total,
        "pareto_runs": len(runs),
        "search_hypervolume": stats.spread([r["search_hypervolume"] for r in runs]),
        "validated_hypervolume": stats.spread(validated) if validated else None,
        "validated_runs": len(validated),
        "standard_on_front": {"runs": sum(on_front), "of": len(on_front)},
    }


def _pairs(entries: dict[str, list[dict[str, Any]]]) -> list[dict[str, Any]]:
    pairs = []
    for (a, runs_a), (b, runs_b) in combinations(entries.items(), 2):
        for key, quantity in QUANTITIES.items():
            sample_a, sample_b = _sample(a, runs_a, key), _sample(b, runs_b, key)
            if sample_a.values and sample_b.values:
                pairs.append(
                    pairwise.compare_samples(sample_a, sample_b, quantity, higher_is_better=True)
                )
    return pairs


def _common(fronts: list[RunFront]) -> tuple[tuple[float, ...] | None, bool, bool]:
    """(reference every hypervolume is under, whether recomputed, whether comparable)."""
    if len({f.metrics for f in fronts}) > 1:
        return None, False, False
    references = np.array([f.reference for f in fronts], dtype=float)
    if (references == references[0]).all():
        return fronts[0].reference, False, True
    return tuple(float(v) for v in references.max(axis=0)), True, True


def front_comparison(groups: Sequence[Group]) -> FrontComparison | None:
    """Hypervolumes per group and pair, notes and the overlay; None without a pareto run."""
    pareto = {g.label: _pareto_runs(g) for g in groups}
    fronts = [r.front for runs in pareto.values() for r in runs if r.front is not None]
    if not fronts:
        return None
    reference, recomputed, comparable = _common(fronts)
    entries = {
        label: [_run_entry(label, r, reference, recomputed) for r in runs]
        for label, runs in pareto.items()
        if runs
    }
    totals = {g.label: len(g.runs) for g in groups}
    metrics = list(fronts[0].metrics) if comparable else None
    section = {
        "metrics": metrics,
        "units": {m: METRIC_UNITS.get(m, "-") for m in metrics or []},
        "reference": None if reference is None else list(reference),
        "recomputed": recomputed,
        "comparable": comparable,
        "statistics": STATISTICS,
        "groups": [_group_entry(label, totals[label], runs) for label, runs in entries.items()],
        "runs": [r for runs in entries.values() for r in runs],
        "pairs": _pairs(entries) if comparable else [],
    }
    notes = front_notes(section, [label for label, runs in pareto.items() if not runs])
    overlay = None
    if comparable and reference is not None and metrics is not None:
        overlay = overlay_records(metrics, reference, _overlay_groups(pareto))
    return FrontComparison(stats.json_ready(section), notes, overlay)


def _overlay_groups(
    pareto: dict[str, list[RunRecord]],
) -> list[tuple[str, list[np.ndarray], list[np.ndarray | None]]]:
    out = []
    for label, runs in pareto.items():
        fronts = [r.front for r in runs if r.front is not None]
        if fronts:
            out.append((label, [f.members for f in fronts], [f.validated for f in fronts]))
    return out
