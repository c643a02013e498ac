"""Progress of a run on stderr, from the loop's events: a rich bar on a terminal, plain lines
elsewhere (CI logs, ``| tee``, ``2> file``), where a bar would be cut to its first columns."""

from __future__ import annotations

import datetime
import math
import time
from collections.abc import Callable
from types import TracebackType

from rich.console import Console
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

PLAIN_INTERVAL = 10.0
"""Least wall time between two plain generation lines [s] (the last generation always shows)."""


class ProgressDisplay:
    """Generation progress with ETA, best objective so far and evaluations per second.

    On a terminal (``console.is_terminal``, which honours rich's ``TTY_COMPATIBLE`` and
    ``FORCE_COLOR`` variables) this is a live bar. Elsewhere it prints one
    line when the run starts, then a line for the first finished generation and after that
    at most one every ``interval`` seconds, the last generation always included (also when the
    run stops early), plus one when held-out validation starts. ``enabled=False`` prints nothing.
    """

    def __init__(
        self,
        name: str,
        enabled: bool = True,
        *,
        console: Console | None = None,
        clock: Callable[[], float] = time.perf_counter,
        interval: float = PLAIN_INTERVAL,
    ):
        self.name = name
        self.enabled = enabled
        self._console = console if console is not None else err
        self._plain = enabled and not self._console.is_terminal
        self._clock = clock
        self._interval = interval
        self._progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("gen"),
            TimeElapsedColumn(),
            TextColumn("eta"),
            TimeRemainingColumn(),
            TextColumn("{task.fields[status]}"),
            console=self._console,
            transient=False,
            disable=not enabled or self._plain,
        )
        self._task = self._progress.add_task(name, total=1, status="starting")
        self._evaluations = 0
        self._started = clock()
        self._best = math.inf
        # plain lines: generations done / total, where and when the run (re)started, and the
        # last line printed and the generation line still owed (when the throttle held it)
        self._done = 0
        self._total = 0
        self._first_done = 0
        self._run_started = self._started
        self._last_line: float | None = None
        self._pending: str | None = None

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
        self._flush()  # the run stopped early on a generation the throttle held back

    def __call__(self, event: Event) -> None:
        """Update on loop events."""
        if isinstance(event, RunStarted):
            self._progress.update(self._task, total=event.generations, completed=event.generation)
            self._started_run(event)
        elif isinstance(event, EvaluationsDone):
            self._evaluations += len(event.evaluations)
        elif isinstance(event, GenerationFinished):
            if event.best_so_far is not None:
                self._best = float(event.best_so_far["objective"])
            rate = self._evaluations / max(self._clock() - self._started, 1e-9)
            status = (
                f"best {self._best:.4g} | std {event.standard.objective:.4g} | {rate:.1f} eval/s"
            )
            if event.hypervolume is not None and event.front is not None:
                status = (
                    f"front {len(event.front)} | hypervolume {event.hypervolume:.4f} [-] | "
                    f"{rate:.1f} eval/s"
                )
            self._progress.update(self._task, completed=event.generation + 1, status=status)
            self._finished_generation(event.generation + 1, status)
        elif isinstance(event, ValidationStarted):
            what = "racing" if event.racing else "validating"
            upto = "up to " if event.racing else ""
            status = (
                f"{what} {event.designs} designs on {upto}{event.episodes} held-out episodes "
                "(not search budget)"
            )
            self._progress.update(self._task, status=status)
            self._validation(status)

    # plain lines

    def _started_run(self, event: RunStarted) -> None:
        now = self._clock()
        self._done = self._first_done = event.generation
        self._total = event.generations
        self._run_started = now
        if not self._plain:
            return
        each = f"{event.evaluations_per_generation} evaluations each"
        if event.generation == 0:
            line = f"{self.name}: starting, {event.generations} generations, {each}"
        else:
            line = f"{self.name}: resuming at gen {event.generation}/{event.generations}, {each}"
        self._print(line, now, generation=False)

    def _finished_generation(self, done: int, status: str) -> None:
        self._done = done
        if not self._plain:
            return
        now = self._clock()
        line = f"{self._head()}, {status}, elapsed {clock_text(now - self._started)}"
        gens = done - self._first_done
        if gens > 0:
            eta = (now - self._run_started) / gens * max(self._total - done, 0)
            line += f", eta {clock_text(eta)}"
        due = self._last_line is None or now - self._last_line >= self._interval
        if due or done >= self._total:
            self._print(line, now)
        else:
            self._pending = line

    def _validation(self, status: str) -> None:
        if not self._plain:
            return
        self._flush()
        now = self._clock()
        line = f"{self._head()}, {status}, elapsed {clock_text(now - self._started)}"
        self._print(line, now, generation=False)

    def _head(self) -> str:
        return f"{self.name}: gen {self._done}/{self._total}" if self._total else self.name

    def _flush(self) -> None:
        if self._pending is not None:
            self._print(self._pending, self._clock())

    def _print(self, line: str, now: float, generation: bool = True) -> None:
        if generation:
            self._pending = None
            self._last_line = now
        self._console.print(line, markup=False, highlight=False, soft_wrap=True)


def clock_text(seconds: float) -> str:
    """``H:MM:SS``, as the bar's elapsed and remaining columns show time."""
    return str(datetime.timedelta(seconds=max(int(seconds), 0)))
