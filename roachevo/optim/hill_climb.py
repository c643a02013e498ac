"""Hill climbing, the report's baseline: keep the best of a neighbourhood of the current point.

Per generation the current point is the candidate. The first ask is the candidate itself plus
``population - 1`` neighbours (so the climber knows the candidate's objective and never ends a
generation worse than it); every later ask is ``population`` neighbours of the current point.
After each tell it moves to the best neighbour if that is strictly better than the current.

A neighbour is a Gaussian step of std ``step_size`` on every continuous gene (reflected into
[0, 1]) and, for each categorical gene with probability 1 / (number of genes), a redraw among
its *other* choices: on average one gene of the design changes category per neighbour at most.
Failed evaluations (``inf``) compare worse than any finite objective.

``noise_handling: true`` (issue 26): the current point's value is one episode set's luck
carried forward, and a neighbour must beat that luck to be accepted. With noise handling every
ask (not only the first) puts the current point in slot 0 beside ``population - 1``
neighbours, and each tell first replaces the current value by its fresh score on this
iteration's episodes; the move rule then compares the neighbours with that fresh score, a
paired comparison under common random numbers (every slot of an iteration meets the same
episodes, ``roachevo.evolve.loop``). The incumbent's value thus tracks its score on the latest
episodes instead of the best it ever drew; a generation costs one evaluation per iteration of
the incumbent, out of the same ``population``. Off, the climber is the report's, unchanged.

``best()`` keeps the base bookkeeping either way: the lowest value told since ``start`` (with
noise handling possibly a lucky re-score of the incumbent, or a neighbour's lucky first
score). The loop ranks a generation's designs by their told values alike, and held-out
validation re-scores the finalists on fresh episodes, so no second notion of "best" is made
here.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from roachevo.design.genome import Genome, mutate_genome, reflect
from roachevo.optim.base import Optimiser, SearchSpace, register


@register
class HillClimb(Optimiser):
    """Best-neighbour hill climbing with a Gaussian / categorical-flip neighbourhood."""

    kind = "hill_climb"

    def __init__(self, space: SearchSpace, options: Any, seed: int):
        super().__init__(space, options, seed)
        self.flip = 1.0 / max(1, space.n_cont + len(space.cat_sizes))
        self.current: Genome | None = None
        self.value = math.inf  # objective of ``current``; unknown (inf) until evaluated
        self.first = True

    def _start(self, candidate: Genome) -> None:
        self.current = Genome(reflect(np.asarray(candidate.cont, dtype=float)), candidate.cat)
        self.value = math.inf
        self.first = True

    def _neighbour(self, genome: Genome) -> Genome:
        return mutate_genome(genome, self.space, self.rng, self.options.step_size, self.flip)

    def _ask(self) -> list[Genome]:
        if self.current is None:
            raise RuntimeError("ask() before start()")
        head = [self.current] if self.first or self.options.noise_handling else []
        return head + [self._neighbour(self.current) for _ in range(self.population - len(head))]

    def _tell(self, genomes: list[Genome], objectives: list[float]) -> None:
        if self.options.noise_handling:  # slot 0 is the current point, re-scored
            self.value = float(objectives[0])
        self.first = False
        i = int(np.argmin(objectives))  # inf (failed) ranks last
        if objectives[i] < self.value:
            self.current, self.value = genomes[i], float(objectives[i])

    def _state(self) -> dict[str, Any]:
        return {
            "current": None if self.current is None else self.current.to_list(),
            "value": None if math.isinf(self.value) else float(self.value),  # JSON has no inf
            "first": self.first,
        }

    def _load(self, state: dict[str, Any]) -> None:
        current = state["current"]
        n = self.space.n_cont
        self.current = None if current is None else Genome.from_list(current, n)
        self.value = math.inf if state["value"] is None else float(state["value"])
        self.first = bool(state["first"])
