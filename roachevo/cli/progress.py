"""A rich progress display subscribed to the loop's events (on stderr)."""

from __future__ import annotations

import math
import time
from types import TracebackType

from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from roachevo.cli.console import err
from roachevo.evolve.events import (
    EvaluationsDone,
    Event,
    GenerationFinished,
    RunStarted,
    ValidationStarted,
)


class ProgressDisplay:
    """Generation bar with ETA, best objective so far and evaluations per second."""

    def __init__(self, name: str, enabled: bool = True):
        self.name = name
        self.enabled = enabled
        self._progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("gen"),
            TimeElapsedColumn(),
            TextColumn("eta"),
            TimeRemainingColumn(),
            TextColumn("{task.fields[status]}"),
            console=err,
            transient=False,
            disable=not enabled,
        )
        self._task = self._progress.add_task(name, total=1, status="starting")
        self._evaluations = 0
        self._started = time.perf_counter()
        self._best = math.inf

    def __enter__(self) -> ProgressDisplay:
        self._progress.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._progress.stop()

    def __call__(self, event: Event) -> None:
        """Update on loop events."""
        if isinstance(event, RunStarted):
            self._progress.update(self._task, total=event.generations, completed=event.generation)
        elif isinstance(event, EvaluationsDone):
            self._evaluations += len(event.evaluations)
        elif isinstance(event, GenerationFinished):
            if event.best_so_far is not None:
                self._best = float(event.best_so_far["objective"])
            rate = self._evaluations / max(time.perf_counter() - self._started, 1e-9)
            status = (
                f"best {self._best:.4g} | std {event.standard.objective:.4g} | {rate:.1f} eval/s"
            )
            if event.hypervolume is not None and event.front is not None:
                status = (
                    f"front {len(event.front)} | hypervolume {event.hypervolume:.4f} [-] | "
                    f"{rate:.1f} eval/s"
                )
            self._progress.update(self._task, completed=event.generation + 1, status=status)
        elif isinstance(event, ValidationStarted):
            status = (
                f"validating {event.designs} designs on {event.episodes} held-out episodes "
                "(not search budget)"
            )
            self._progress.update(self._task, status=status)
