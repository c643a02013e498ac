"""Held-out validation: the search's best designs and the standard leg on fresh conditions.

A search ranks designs by the episodes it drew; with conditions that vary, the best of them is
partly a fit to those draws. Validation re-scores the ``top_k`` distinct best designs of the
search (``roachevo.evolve.candidates``) and the standard leg on the same ``N`` held-out
episodes, whose seeds ``derive_seed(run_seed, VALIDATION, e)`` come from a stream disjoint from
every search seed (``roachevo.seeding``), so every comparison is paired. For each design:

* ``objective``: the mean of its episodes' objectives (failed episodes excluded, and counted in
  ``failures``), with a 95 % confidence interval ``mean +- t_{0.975, n-1} s / sqrt(n)``;
* ``metrics``: the mean of each metric over its successful episodes;
* ``vs_standard``: the paired difference ``d_e = J_design,e - J_standard,e`` over the episodes
  where both succeeded: its mean, 95 % t-interval and the two-sided paired t-test's p-value
  (Student 1908; ``scipy.stats.ttest_rel``; both computed in ``roachevo.stats``). The
  ``top_k`` designs' tests are one family (the same standard leg, the same episodes): each
  test's ``p_adjusted`` is Holm's adjustment over the k designs (Holm 1979,
  ``roachevo.paired.holm``), beside the raw ``p``, and ``family`` says so. ``verdict`` is
  ``better`` / ``worse`` when the adjusted p is below 0.05, else ``within noise``; with fewer
  than 2 pairs it is ``not tested`` (and left out of the family).

``validate(..., racing=True)`` (``validation.racing``, from ``roachevo.runs.held_out``) races
the designs instead (``roachevo.evolve.racing``, ``roachevo.evolve.race_loop``): rounds of the
same episodes, a design stopping once its comparisons are decided; each entry then has
``episodes`` (a prefix of ``seeds``) and ``stopped``, its ``vs_standard`` ``p`` is the race's
repeated p-value and ``ci`` the repeated confidence interval, and a ``racing`` section says how.
A pareto objective (the ``front`` section), the atlas, transfers and model checks are always
validated fixed; so is a run where nothing varies (one episode).

``FORMAT_VERSION`` 3 added ``fixed_episodes`` (the episodes a fixed validation spends, ``N x
(top_k + 1)``; equal to ``evaluated_episodes`` unless raced) and the raced layout; 2 added
``p_adjusted`` and ``family`` and moved the verdict onto the adjusted p; files of 1 and 2 are
still read (version 1: raw p only, verdict from the unadjusted interval).

The run's validated best is the design with the fewest failed episodes, then the lowest mean.
When no condition varies every episode is the same, so one episode is run and nothing is tested.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from roachevo.backends.base import Backend
from roachevo.design.genome import design_from_tip
from roachevo.evolve.candidates import Candidate
from roachevo.evolve.front_validation import annotate_front
from roachevo.evolve.race_loop import race, race_record
from roachevo.paired import ALPHA, holm
from roachevo.seeding import VALIDATION, derive_seed
from roachevo.sim.evaluate import SCALARS, Evaluation
from roachevo.spec.model import Spec
from roachevo.spec.search import ParetoObjective
from roachevo.stats import T_LEVEL, paired_difference, t_interval

FORMAT_VERSION = 3
LEVEL = T_LEVEL


def validation_seeds(spec: Spec, episodes: int, first: int = 0) -> list[int]:
    """The held-out episode seeds ``first .. first + episodes - 1`` of the validation stream
    (one when no condition varies)."""
    n = episodes if spec.episodes_vary else min(episodes, 1)
    return [derive_seed(spec.seed, VALIDATION, e) for e in range(first, first + n)]


def family_caption(k: int) -> str:
    """The family of the top_k designs' tests against the standard leg, in words."""
    return f"Holm over the {k} design{'' if k == 1 else 's'} compared with the standard leg"


def adjust_top_k(tests: Sequence[dict[str, Any] | None]) -> None:
    """Holm-adjust the designs' paired tests against the standard leg as one family (in
    place): ``p_adjusted`` and ``family`` beside ``p``, and the verdict from the adjusted p."""
    tested = [t for t in tests if t is not None and t.get("p") is not None]
    caption = family_caption(len(tested))
    for test, adjusted in zip(tested, holm([t["p"] for t in tested]), strict=True):
        test["p_adjusted"] = adjusted
        test["family"] = caption
        below = adjusted is not None and adjusted < ALPHA and test["difference"] != 0.0
        test["verdict"] = (
            ("better" if test["difference"] < 0.0 else "worse") if below else "within noise"
        )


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
    racing: bool = False,
) -> dict[str, Any]:
    """Evaluate the candidates and the standard leg on the held-out episodes (module docs);
    ``first`` skips that many episodes of the validation stream (a confirmation set that the
    selection never saw). For a pareto objective the result also has a ``front`` section
    (``roachevo.evolve.front_validation``). ``racing`` races them instead (``racing``
    section), unless the objective is pareto or no condition varies."""
    n = spec.validation.episodes if episodes is None else episodes
    seeds = validation_seeds(spec, n, first)
    standard = Candidate(design_from_tip(spec.robot.standard_tip), "standard")
    everyone = [*candidates, standard]
    out: dict[str, Any] = {}
    raced = racing and not isinstance(spec.objective, ParetoObjective) and len(seeds) > 1
    if raced:
        results, state = race(spec, backend, [c.design for c in everyone], seeds)
        designs = [_summary(c, r) for c, r in zip(everyone, results, strict=True)]
        out = race_record(state, designs, family_caption)
        best = out.pop("best")
    else:
        results = backend.evaluate([c.design for c in everyone], [seeds] * len(everyone))
        designs = [_summary(c, r) for c, r in zip(everyone, results, strict=True)]
        best = _fixed(designs, results)
    if isinstance(spec.objective, ParetoObjective):
        out["front"] = annotate_front(spec.objective, designs, results, search_hypervolume)
    fixed = len(seeds) * len(everyone)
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
        "evaluated_episodes": sum(len(r.episodes) for r in results) if raced else fixed,
        "fixed_episodes": fixed,
    }


def _fixed(designs: list[dict[str, Any]], results: Sequence[Evaluation]) -> int | None:
    """Pair every design with the standard leg on all episodes, Holm over the family; the
    validated best: the fewest failed episodes, then the lowest mean."""
    reference = [e.objective for e in results[-1].episodes]
    for entry, result in zip(designs[:-1], results[:-1], strict=True):
        mine = [e.objective for e in result.episodes]
        entry["vs_standard"] = paired_difference(mine, reference) if mine and reference else None
    adjust_top_k([d["vs_standard"] for d in designs[:-1]])
    designs[-1]["vs_standard"] = None
    searched = [i for i, d in enumerate(designs[:-1]) if d["objective"] is not None]
    return min(
        searched, key=lambda i: (designs[i]["failures"], designs[i]["objective"]), default=None
    )
