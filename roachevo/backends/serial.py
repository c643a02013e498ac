"""Evaluate in this process, one design after another."""

from __future__ import annotations

from collections.abc import Sequence

from roachevo.backends.base import Backend
from roachevo.design.record import Design
from roachevo.sim.episode import Scenario
from roachevo.sim.evaluate import Evaluation, evaluate
from roachevo.spec.model import Spec


class SerialBackend(Backend):
    """No parallelism: the reference every other backend must match."""

    name = "serial"

    def __init__(self, spec: Spec, workers: int = 1):
        super().__init__(spec, 1)
        self.scenario = Scenario.from_spec(spec)

    def evaluate(
        self, designs: Sequence[Design], seeds: Sequence[Sequence[int]]
    ) -> list[Evaluation]:
        """Evaluate each design in turn."""
        return evaluate(designs, self.scenario, seeds)
