"""Algorithm 1 of the report (classic evolutionary robotics): keep the best parents, mutate.

Per generation: the first ask is the candidate plus ``population - 1`` mutants of it. After each
tell the best ``parents`` genomes of that population (sorted by objective, failures last, ties
in asked order) become the parents. Every later ask is those parents themselves (elitism: they
are kept and re-evaluated, which is honest when evaluations are noisy) followed by mutants of
parents drawn uniformly with replacement, ``population`` genomes in all.

A mutant is a Gaussian step of std ``mutation_scale`` on the continuous genes (reflected into
[0, 1]) and, with probability ``flip_probability`` for each categorical gene, a redraw among
its other choices. With ``parents == population`` there are no mutants and the search stalls.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from roachevo.design.genome import Genome, mutate_genome
from roachevo.optim.base import Optimiser, SearchSpace, register


@register
class Genetic(Optimiser):
    """Truncation selection with elitism and Gaussian / categorical-flip mutation."""

    kind = "genetic"

    def __init__(self, space: SearchSpace, options: Any, seed: int):
        super().__init__(space, options, seed)
        self.parents: list[Genome] = []

    def _start(self, candidate: Genome) -> None:
        self.parents = [candidate]

    def _mutant(self, parent: Genome) -> Genome:
        opts = self.options
        return mutate_genome(
            parent, self.space, self.rng, opts.mutation_scale, opts.flip_probability
        )

    def _ask(self) -> list[Genome]:
        if not self.parents:
            raise RuntimeError("ask() before start()")
        kept = self.parents[: self.population]
        picks = self.rng.integers(len(self.parents), size=self.population - len(kept))
        return kept + [self._mutant(self.parents[int(i)]) for i in picks]

    def _tell(self, genomes: list[Genome], objectives: list[float]) -> None:
        order = np.argsort(np.asarray(objectives), kind="stable")  # inf (failed) sorts last
        self.parents = [genomes[int(i)] for i in order[: self.options.parents]]

    def _state(self) -> dict[str, Any]:
        return {"parents": [g.to_list() for g in self.parents]}

    def _load(self, state: dict[str, Any]) -> None:
        self.parents = [Genome.from_list(g, self.space.n_cont) for g in state["parents"]]
