"""Held-out validation of an atlas: every cell's elite, the standard leg, the atlas's best.

Every elite (``roachevo.evolve.atlas``) and the standard leg are scored on the same held-out
episodes as the run's validation (``roachevo.evolve.validation.validate``: seeds
``derive_seed(run_seed, VALIDATION, e)``, disjoint from every search seed), so each comparison
is paired by episode. The atlas's *best* cell is the validated best (fewest failed episodes,
then the lowest mean). Each cell is compared

- with the standard leg: ``d_e = J_cell,e - J_standard,e``;
- with the best cell: ``d_e = J_cell,e - J_best,e`` (the best cell itself is not tested);

by ``roachevo.paired.paired_seeds`` applied to the episodes (a run's held-out episodes are its
replicates for a comparison of its own designs): the mean difference with its Student-t 95 %
interval, and the two-sided exact Wilcoxon signed-rank test (the verdict's p), failed
episodes left out. Each comparison is one family over the cells, adjusted by Holm (1979):
``better`` / ``worse`` only when the Holm-adjusted p is below 0.05; otherwise ``too few
episodes to tell`` when the test could not have detected a 1 % difference (of the standard's
mean) at 80 % power, else ``within noise`` (``roachevo.paired.verdict``). The raw p is kept
beside the adjusted one.

The result is the run's ``atlas.json`` (:data:`FORMAT_VERSION`), written by
``roachevo.runs.runner.run_atlas``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from roachevo.backends.base import Backend
from roachevo.design.atlas import Axis, Elite, search_record
from roachevo.design.record import Design
from roachevo.evolve.candidates import Candidate
from roachevo.evolve.validation import validate
from roachevo.paired import PairedSeeds, holm, paired_seeds, verdict
from roachevo.spec.model import Spec

FORMAT_VERSION = 1
TEST = "two-sided exact Wilcoxon signed-rank test of the per-episode differences"
FAMILY = "Holm over the atlas's {k} cells"


def _values(entry: dict[str, Any]) -> list[float]:
    return [float("inf") if v is None else float(v) for v in entry["episode_objectives"]]


def _family(
    tests: Sequence[PairedSeeds | None], reference: float | None, family: str
) -> list[dict[str, Any] | None]:
    """Each test with its Holm-adjusted p and verdict (``None`` stays ``None``)."""
    adjusted = holm([t.p if t is not None and t.n >= 2 else None for t in tests])
    out: list[dict[str, Any] | None] = []
    for test, p_adj in zip(tests, adjusted, strict=True):
        if test is None:
            out.append(None)
            continue
        words = verdict(test, p_adj, reference, replicates="episodes")
        out.append(
            {
                **test.as_dict(),
                "test": TEST,
                "p_adjusted": p_adj,
                "family": family,
                "verdict": words,
            }
        )
    return out


def atlas_record(
    spec: Spec,
    axes: Sequence[Axis],
    found: Sequence[Elite],
    backend: Backend | None,
    episodes: int | None = None,
) -> dict[str, Any]:
    """The atlas of a run: its axes, every filled cell's elite and (with a ``backend`` and
    ``atlas.validate_elites``) each elite's held-out validation and comparisons."""
    out: dict[str, Any] = {"format_version": FORMAT_VERSION, **search_record(axes, found)}
    cells = out["cells"]
    n = spec.validation.episodes if episodes is None else episodes
    atlas = spec.atlas
    if backend is None or not cells or n == 0 or (atlas is not None and not atlas.validate_elites):
        return out
    candidates = [
        Candidate(Design.from_dict(e.row.design), "atlas", e.row.objective, e.row.generation)
        for e in found
    ]
    result = validate(spec, backend, candidates, n)
    designs = result["designs"]
    standard = designs[-1]
    best = result["best"]
    vs_standard = [paired_seeds(_values(d), _values(standard)) for d in designs[:-1]]
    vs_best = [
        None if best is None or i == best else paired_seeds(_values(d), _values(designs[best]))
        for i, d in enumerate(designs[:-1])
    ]
    ref = standard["objective"]
    k = len(cells)
    std_tests = _family(vs_standard, ref, FAMILY.format(k=k) + ", against the standard leg")
    best_tests = _family(vs_best, ref, FAMILY.format(k=k) + ", against the atlas's best")
    for cell, entry, s, b in zip(cells, designs[:-1], std_tests, best_tests, strict=True):
        cell["validation"] = {
            key: entry[key] for key in ("objective", "ci", "std", "failures", "metrics")
        } | {"episode_objectives": entry["episode_objectives"], "vs_standard": s, "vs_best": b}
    out.update(
        validated=True,
        best=cells[best]["key"] if best is not None else None,
        episodes=result["episodes"],
        seeds=result["seeds"],
        standard={key: standard[key] for key in ("objective", "ci", "failures", "metrics")}
        | {"design": standard["design"], "episode_objectives": standard["episode_objectives"]},
        test=TEST,
        evaluated_episodes=result["evaluated_episodes"],
    )
    return out
