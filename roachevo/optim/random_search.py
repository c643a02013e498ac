"""Uniform random search: the sanity floor every method must beat at equal budget.

Each ask is ``population`` genomes drawn uniformly (continuous genes in [0, 1], categorical
indices uniform). The candidate is ignored entirely, so the floor is blind search: it measures
how much an optimiser gains from starting at the candidate and from what it learns.
"""

from __future__ import annotations

from typing import Any

from roachevo.design.genome import Genome, uniform_genome
from roachevo.optim.base import Optimiser, SearchSpace, register


@register
class RandomSearch(Optimiser):
    """Uniform random genomes, independent of the candidate."""

    kind = "random"

    def __init__(self, space: SearchSpace, options: Any, seed: int):
        super().__init__(space, options, seed)
        self.started = False

    def _start(self, candidate: Genome) -> None:
        self.started = True

    def _ask(self) -> list[Genome]:
        if not self.started:
            raise RuntimeError("ask() before start()")
        return [uniform_genome(self.space, self.rng) for _ in range(self.population)]

    def _tell(self, genomes: list[Genome], objectives: list[float]) -> None:
        return None

    def _state(self) -> dict[str, Any]:
        return {"started": self.started}

    def _load(self, state: dict[str, Any]) -> None:
        self.started = bool(state["started"])
