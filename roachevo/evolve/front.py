"""The non-dominated set of a pareto run's search designs, and how a generation scores them.

A member is one evaluated search design: where it was evaluated (generation, iteration,
candidate), its genome, design, summary objective and metrics. After each generation the
archive holds the designs of all generations so far that no other one dominates in the
objective's metrics (lower is better; see ``roachevo.optim.pareto``), in the order they were
evaluated. Its hypervolume is reported normalised: the metrics divided by the reference point,
measured against (1, ..., 1), so 1.0 would be a design with every metric 0 and 0.0 a front
that nowhere beats the reference; it is a fraction of the box [0, reference] [-].

For an optimiser that learns from one number, a generation's scores are ParEGO's augmented
Chebyshev values (``roachevo.optim.pareto.chebyshev``, computed in the loop) under the weight
vector :func:`generation_weights` draws from ``(SCALARISATION, generation)`` (Knowles 2006):
each generation of Algorithm 2 then pulls towards another part of the front. Under
``constraints.infeasible: penalty`` the penalty is added to every normalised metric, and a
penalised (infeasible) design never enters the archive.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from roachevo.optim.pareto import hypervolume, non_dominated, simplex_weights
from roachevo.seeding import SCALARISATION, rng_for
from roachevo.sim.evaluate import Evaluation
from roachevo.spec.search import ParetoObjective


def normalised(objective: ParetoObjective, metrics: dict[str, float]) -> tuple[float, ...]:
    """The design's metrics in objective order, divided by the reference; inf when failed."""
    point = objective.reference_point()
    if not metrics:
        return tuple(float("inf") for _ in point)
    return tuple(float(metrics[m]) / r for m, r in zip(objective.metrics, point, strict=True))


def normalised_hypervolume(
    objective: ParetoObjective, metrics: Sequence[dict[str, float]]
) -> float:
    """Hypervolume [-] of designs given by their metrics (see the module docstring)."""
    points = [normalised(objective, m) for m in metrics]
    return hypervolume(points, [1.0] * len(objective.metrics))


def generation_weights(seed: int, generation: int, k: int) -> np.ndarray:
    """The ParEGO weight vector of ``generation``."""
    return simplex_weights(rng_for(seed, SCALARISATION, generation), k)


class FrontArchive:
    """The running non-dominated set; :meth:`state` / :meth:`load` resume it exactly."""

    def __init__(self, objective: ParetoObjective):
        self.objective = objective
        self.members: list[dict[str, Any]] = []

    def update(self, entries: Sequence[tuple[int, int, int, Any, Evaluation]]) -> None:
        """Add ``(generation, iteration, candidate, genome, evaluation)`` entries and keep
        only the non-dominated ones (failed and infeasible evaluations never enter)."""
        new = [
            {
                "generation": g,
                "iteration": i,
                "candidate": c,
                "genome": None if genome is None else genome.to_list(),
                "design": result.design.to_dict(),
                "objective": result.objective,
                "metrics": dict(result.metrics),
            }
            for g, i, c, genome, result in entries
            if result.ok and result.feasibility.feasible  # a penalised design never enters
        ]
        pool = self.members + new
        keep = non_dominated([self._point(m) for m in pool])
        self.members = [m for m, k in zip(pool, keep, strict=True) if k]

    def _point(self, member: dict[str, Any]) -> tuple[float, ...]:
        return tuple(float(member["metrics"][m]) for m in self.objective.metrics)

    @property
    def hypervolume(self) -> float:
        """Normalised hypervolume of the current members [-]."""
        return normalised_hypervolume(self.objective, [m["metrics"] for m in self.members])

    def state(self) -> list[dict[str, Any]]:
        """The members as JSON."""
        return [dict(m) for m in self.members]

    def load(self, members: list[dict[str, Any]]) -> None:
        """Restore :meth:`state`."""
        self.members = [dict(m) for m in members]
