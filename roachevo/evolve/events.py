"""Events the generation loop emits; the store, checkpoints and progress display subscribe."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from roachevo.design.genome import Genome
from roachevo.design.record import Design
from roachevo.sim.evaluate import Evaluation


@dataclass(frozen=True)
class RunStarted:
    """The loop starts (or resumes) at ``generation`` of ``generations``."""

    generation: int
    generations: int
    evaluations_per_generation: int
    initial: Design


@dataclass(frozen=True)
class GenerationStarted:
    """Generation ``generation`` starts from ``candidate``."""

    generation: int
    candidate: Design


@dataclass(frozen=True)
class EvaluationsDone:
    """A batch of evaluations finished (``role``: search, standard or initial)."""

    generation: int
    iteration: int
    role: str
    genomes: tuple[Genome | None, ...]
    evaluations: tuple[Evaluation, ...]


@dataclass(frozen=True)
class GenerationFinished:
    """Generation ``generation`` is done; ``snapshot`` is the loop state to resume after it."""

    generation: int
    candidate: Design
    best: Evaluation
    best_so_far: dict[str, Any] | None  # generation, genome, design, objective, metrics
    standard: Evaluation
    next_candidate: Design
    evaluations: int
    failures: int
    wall_time: float
    snapshot: dict[str, Any] = field(repr=False)
    front: list[dict[str, Any]] | None = field(default=None, repr=False)  # pareto runs
    hypervolume: float | None = None  # of ``front``, normalised [-]


@dataclass(frozen=True)
class ValidationStarted:
    """Held-out validation of ``designs`` designs on ``episodes`` episodes each begins (a race:
    on up to ``episodes`` each)."""

    designs: int
    episodes: int
    racing: bool = False


Event = RunStarted | GenerationStarted | EvaluationsDone | GenerationFinished | ValidationStarted
Subscriber = Callable[[Event], None]


class EventBus:
    """Calls every subscriber, in subscription order, for every event."""

    def __init__(self) -> None:
        self._subscribers: list[Subscriber] = []

    def subscribe(self, subscriber: Subscriber) -> None:
        """Add a subscriber."""
        self._subscribers.append(subscriber)

    def emit(self, event: Event) -> None:
        """Deliver ``event`` to every subscriber."""
        for subscriber in self._subscribers:
            subscriber(event)
