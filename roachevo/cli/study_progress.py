"""One progress display for a whole study: runs done, the current run's generation, an ETA.

The ETA weighs each run's remaining episodes by its scenario's measured cost per episode
(``roachevo.runs.study.measure_costs``: a hilly episode costs about three flat ones), so it
holds when the study moves from flat to hilly scenarios: ETA = elapsed x (cost still to run /
cost run so far). On a terminal it is a live pair of bars; elsewhere (logs, ``nohup``) one
line per run started and finished, and at most one progress line every ``interval`` seconds.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from types import TracebackType
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from roachevo.cli.console import err
from roachevo.cli.progress import clock_text
from roachevo.evolve.events import EvaluationsDone, Event, GenerationFinished, RunStarted

PLAIN_INTERVAL = 30.0  # least wall time between two plain progress lines [s]


class StudyDisplay:
    """The study's display; :meth:`run` gives the per-run display the runner subscribes."""

    def __init__(
        self,
        name: str,
        costs: dict[str, float],
        enabled: bool = True,
        *,
        console: Console | None = None,
        clock: Callable[[], float] = time.perf_counter,
        interval: float = PLAIN_INTERVAL,
    ):
        self.name = name
        self.costs = costs
        self.enabled = enabled
        self._console = console if console is not None else err
        self._plain = enabled and not self._console.is_terminal
        self._clock = clock
        self._interval = interval
        self._progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[unit]}"),
            TimeElapsedColumn(),
            TextColumn("{task.fields[status]}"),
            console=self._console,
            disable=not enabled or self._plain,
        )
        self._runs = self._progress.add_task(name, total=1, unit="runs", status="")
        self._gens = self._progress.add_task("", total=1, unit="gen", status="", visible=False)
        self._total_runs = 0
        self._runs_done = 0
        self._todo = 0.0  # cost units still to run
        self._done = 0.0  # cost units run in this session
        self._base = 0.0  # of them, those of the runs already over
        self._started = clock()
        self._last: float | None = None
        self._current = ""
        self._generation = (0, 0)

    # called by roachevo.runs.study.run_study
    def start(self, planned: list[Any]) -> None:
        self._total_runs = len(planned)
        self._runs_done = sum(p.state == "finished" for p in planned)
        self._todo = sum(p.remaining * self._cost(p) for p in planned)
        self._started = self._clock()
        self._progress.update(self._runs, total=max(self._total_runs, 1), completed=self._runs_done)
        self._progress.start()
        left = self._total_runs - self._runs_done
        self._line(
            f"study {self.name}: {self._total_runs} runs, {self._runs_done} finished, "
            f"{left} to run",
            force=True,
        )

    def run(self, planned: Any) -> _RunDisplay:
        self._current = planned.run.name
        self._progress.update(self._gens, description=self._current, visible=True)
        levels = ", ".join(f"{a} {lv}" for a, lv in planned.run.levels)
        verb = "starting" if planned.state == "new" else f"resuming at gen {planned.done}"
        self._line(
            f"[{self._runs_done + 1}/{self._total_runs}] {self._current} ({planned.run.scenario}"
            f"{', ' + levels if levels else ''}): {verb}",
            force=True,
        )
        per_design = planned.run.loaded.spec.evaluation.episodes
        return _RunDisplay(self, self._cost(planned) * per_design)

    def finished(self, planned: Any, outcome: Any) -> None:
        if outcome.status == "finished":
            self._runs_done += 1
            self._done = self._base = self._base + planned.remaining * self._cost(planned)
        else:
            self._base = self._done
        self._progress.update(self._runs, completed=self._runs_done)
        self._line(
            f"[{self._runs_done}/{self._total_runs}] {planned.run.name}: "
            f"{outcome.message}, {self._eta_text()}",
            force=True,
        )

    def close(self) -> None:
        self._progress.stop()

    # events of the current run
    def _event(self, event: Event, unit: float) -> None:
        if isinstance(event, RunStarted):
            self._generation = (event.generation, event.generations)
            self._progress.update(self._gens, total=event.generations, completed=event.generation)
        elif isinstance(event, EvaluationsDone):
            self._done += len(event.evaluations) * unit
        elif isinstance(event, GenerationFinished):
            self._generation = (event.generation + 1, self._generation[1])
            self._progress.update(self._gens, completed=event.generation + 1)
            status = self._eta_text()
            self._progress.update(self._runs, status=status)
            g, total = self._generation
            self._line(
                f"{self._current}: gen {g}/{total}, runs done {self._runs_done}/"
                f"{self._total_runs}, {status}"
            )

    def _cost(self, planned: Any) -> float:
        return self.costs.get(planned.run.scenario, 1.0)

    def _eta_text(self) -> str:
        elapsed = self._clock() - self._started
        if self._done <= 0:
            return f"elapsed {clock_text(elapsed)}"
        left = max(self._todo - self._done, 0.0)
        return f"elapsed {clock_text(elapsed)}, study eta {clock_text(elapsed * left / self._done)}"

    def _line(self, text: str, force: bool = False) -> None:
        if not self._plain:
            return
        now = self._clock()
        if force or self._last is None or now - self._last >= self._interval:
            self._last = now
            self._console.print(text, markup=False, highlight=False, soft_wrap=True)


class _RunDisplay:
    """What a run's loop talks to: forwards its events to the study display."""

    def __init__(self, study: StudyDisplay, unit: float):
        self._study = study
        self._unit = unit

    def __enter__(self) -> _RunDisplay:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        return None

    def __call__(self, event: Event) -> None:
        self._study._event(event, self._unit)
