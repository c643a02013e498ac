"""The fast evaluator: designs x seeds -> scored evaluations, constraints checked first.

``evaluate(designs, scenario, seeds)`` is the batch entry point every backend calls. Each design
is checked against the geometric constraints before any simulation; what happens to an
infeasible one follows ``constraints.infeasible``:

- ``reject``: not simulated; the evaluation is failed with the reason (the generation loop
  resamples such designs before they get here);
- ``repair``: the design is projected onto the feasible set and the repaired design evaluated;
- ``penalty``: simulated as it is, ``penalty x violation`` added to its objective.

A design's objective is the mean over its episodes; if any episode fails (unstable physics,
non-finite metrics, no progress), the evaluation fails with that reason and scores ``inf``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from roachevo.design.constraints import Feasibility, check, repair
from roachevo.design.record import Design
from roachevo.sim.episode import EpisodeResult, Scenario, run_episode
from roachevo.sim.metrics import METRIC_NAMES

SCALARS = (*METRIC_NAMES, "distance", "energy")


@dataclass(frozen=True)
class Evaluation:
    """One design scored over its episodes."""

    design: Design  # the design simulated (after repair, if any)
    feasibility: Feasibility
    objective: float  # mean over episodes (+ penalty); inf when failed
    metrics: dict[str, float]  # mean over episodes; empty when failed
    failure: str | None
    seeds: tuple[int, ...]
    wall_time: float  # [s]
    episodes: tuple[EpisodeResult, ...] = field(default=(), repr=False, compare=False)

    @property
    def ok(self) -> bool:
        """Whether the design has a trustworthy score."""
        return self.failure is None

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly summary (what ``roachevo evaluate --json`` prints)."""
        return {
            "design": self.design.to_dict(),
            "feasible": self.feasibility.feasible,
            "constraints": self.feasibility.as_dict(),
            "objective": self.objective if math.isfinite(self.objective) else None,
            "metrics": self.metrics,
            "failure": self.failure,
            "seeds": list(self.seeds),
            "wall_time": self.wall_time,
        }


def evaluate_design(
    scenario: Scenario, design: Design, seeds: Sequence[int], keep_recordings: bool = False
) -> Evaluation:
    """Check, simulate (one episode per seed) and score one design."""
    start = time.perf_counter()
    spec = scenario.spec
    feasibility = check(design, spec)
    mode = spec.constraints.infeasible
    if not feasibility.feasible and mode == "reject":
        reason = f"infeasible: {feasibility.reason()}"
        return Evaluation(design, feasibility, math.inf, {}, reason, tuple(seeds), 0.0)
    if not feasibility.feasible and mode == "repair":
        design = repair(design, spec)
        feasibility = check(design, spec)
    episodes = tuple(run_episode(scenario, design, seed, keep_recordings) for seed in seeds)
    failure = next((e.failure for e in episodes if e.failure), None)
    metrics: dict[str, float] = {}
    value = math.inf
    if failure is None:
        for name in SCALARS:
            metrics[name] = sum(getattr(e.metrics, name) for e in episodes) / len(episodes)
        value = sum(e.objective for e in episodes) / len(episodes)
        if mode == "penalty":
            value += spec.constraints.penalty * feasibility.violation
    wall = time.perf_counter() - start
    return Evaluation(design, feasibility, value, metrics, failure, tuple(seeds), wall, episodes)


def evaluate(
    designs: Sequence[Design], scenario: Scenario, seeds: Sequence[Sequence[int]]
) -> list[Evaluation]:
    """Evaluate each design with its own episode seeds, in order."""
    if len(designs) != len(seeds):
        raise ValueError(f"{len(designs)} designs but {len(seeds)} seed lists")
    return [evaluate_design(scenario, d, s) for d, s in zip(designs, seeds, strict=True)]
