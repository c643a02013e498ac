"""The backend contract: evaluate designs with given seeds, results in the same order.

A backend owns its workers and must give results that depend only on (design, seeds), never on
the backend, the worker count or scheduling: every episode starts from a fully specified state.

:meth:`Backend.evaluate` is the template: constraints are checked and the episodes combined
here, in the calling process (:func:`roachevo.sim.evaluate.evaluate_batch`); a backend only
implements :meth:`Backend.run_episodes`, which runs a flat list of (design, seed) episodes,
so the episodes of one design spread over every worker. Episodes come back slimmed
(:func:`roachevo.sim.evaluate.slim`: no recording, no trajectory).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence
from types import TracebackType

from roachevo.design.record import Design
from roachevo.sim.episode import EpisodeResult
from roachevo.sim.evaluate import EpisodeJob, Evaluation, evaluate_batch
from roachevo.spec.model import Spec


class Backend(ABC):
    """Evaluates batches of designs for one spec's scenario."""

    name: str = ""

    def __init__(self, spec: Spec, workers: int):
        self.spec = spec
        self.workers = workers

    def evaluate(
        self, designs: Sequence[Design], seeds: Sequence[Sequence[int]]
    ) -> list[Evaluation]:
        """One :class:`Evaluation` per design, in order, each over its own episode seeds."""
        return evaluate_batch(self.spec, designs, seeds, self.run_episodes)

    @abstractmethod
    def run_episodes(self, jobs: Sequence[EpisodeJob]) -> list[EpisodeResult]:
        """Run each (design, seed) episode, slimmed; results in job order."""

    def use(self, spec: Spec) -> bool:
        """Evaluate ``spec``'s scenario from now on, keeping the workers (a study's runs
        share one pool); ``False`` when this backend cannot, and the caller makes a new one."""
        return False

    def close(self) -> None:  # noqa: B027 - an optional hook: backends without workers keep it
        """Release workers (idempotent)."""

    def __enter__(self) -> Backend:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
