"""The run's progress where stderr is no terminal: plain, throttled lines instead of a bar."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import pytest
from rich.console import Console

from roachevo.cli.progress import PLAIN_INTERVAL, ProgressDisplay
from roachevo.design.constraints import check
from roachevo.design.record import Design
from roachevo.evolve.events import (
    EvaluationsDone,
    GenerationFinished,
    RunStarted,
    ValidationStarted,
)
from roachevo.sim.evaluate import Evaluation
from roachevo.spec.model import Spec

from .conftest import ROOT

DESIGN = Design()
FEASIBILITY = check(DESIGN, Spec(name="t"))


class Clock:
    """A wall clock the test moves by hand [s]."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def evaluation(objective: float) -> Evaluation:
    return Evaluation(DESIGN, FEASIBILITY, objective, {}, None, (0,), 0.0)


def evaluations_done(n: int) -> EvaluationsDone:
    return EvaluationsDone(0, 0, "search", (None,) * n, (evaluation(0.5),) * n)


def finished(
    generation: int,
    best: float = 0.1234,
    standard: float = 0.1301,
    front: list | None = None,
    hypervolume: float | None = None,
) -> GenerationFinished:
    return GenerationFinished(
        generation=generation,
        candidate=DESIGN,
        best=evaluation(best),
        best_so_far={"generation": generation, "objective": best},
        standard=evaluation(standard),
        next_candidate=DESIGN,
        evaluations=4,
        failures=0,
        wall_time=1.0,
        snapshot={},
        front=front,
        hypervolume=hypervolume,
    )


def display(clock: Clock, *, terminal: bool = False, enabled: bool = True, width: int = 40, **kw):
    """A display on an in-memory console, narrow by default (a bar would be cut there)."""
    buffer = io.StringIO()
    console = Console(file=buffer, width=width, force_terminal=terminal, highlight=False)
    return ProgressDisplay("exp", enabled, console=console, clock=clock, **kw), buffer


def test_plain_lines_are_throttled_and_the_last_generation_always_shows() -> None:
    clock = Clock()
    shown, buffer = display(clock)
    with shown:
        shown(RunStarted(0, 8, 4, DESIGN))
        shown(evaluations_done(10))
        clock.now = 2.0
        shown(finished(0))  # the first generation shows at once
        clock.now = 4.0
        shown(finished(1))  # 2 s after the last line: held back
        clock.now = 12.5
        shown(finished(2))  # 10.5 s after it: shows
        for g, t in zip(range(3, 7), (13.0, 14.0, 15.0, 16.0), strict=True):
            clock.now = t
            shown(finished(g))
        clock.now = 20.0
        shown(finished(7, best=0.1, standard=0.2))  # the last, 7.5 s later: shows anyway
        shown(ValidationStarted(3, 20))
    assert buffer.getvalue().splitlines() == [
        "exp: starting, 8 generations, 4 evaluations each",
        "exp: gen 1/8, best 0.1234 | std 0.1301 | 5.0 eval/s, elapsed 0:00:02, eta 0:00:14",
        "exp: gen 3/8, best 0.1234 | std 0.1301 | 0.8 eval/s, elapsed 0:00:12, eta 0:00:20",
        "exp: gen 8/8, best 0.1 | std 0.2 | 0.5 eval/s, elapsed 0:00:20, eta 0:00:00",
        "exp: gen 8/8, validating 3 designs on 20 held-out episodes (not search budget), "
        "elapsed 0:00:20",
    ]


def test_a_raced_validation_says_up_to_its_episodes() -> None:
    clock = Clock()
    shown, buffer = display(clock)
    with shown:
        shown(RunStarted(0, 1, 4, DESIGN))
        shown(finished(0))
        shown(ValidationStarted(6, 32, racing=True))
    assert (
        buffer.getvalue()
        .splitlines()[-1]
        .startswith(
            "exp: gen 1/1, racing 6 designs on up to 32 held-out episodes (not search budget)"
        )
    )


def test_a_run_that_stops_early_still_shows_its_last_generation() -> None:
    clock = Clock()
    shown, buffer = display(clock)
    with pytest.raises(KeyboardInterrupt), shown:
        shown(RunStarted(0, 8, 4, DESIGN))
        clock.now = 1.0
        shown(finished(0))
        clock.now = 3.0
        shown(finished(1))  # held back by the throttle ...
        raise KeyboardInterrupt
    assert buffer.getvalue().splitlines()[1:] == [
        "exp: gen 1/8, best 0.1234 | std 0.1301 | 0.0 eval/s, elapsed 0:00:01, eta 0:00:07",
        # ... and printed as the display closes
        "exp: gen 2/8, best 0.1234 | std 0.1301 | 0.0 eval/s, elapsed 0:00:03, eta 0:00:09",
    ]


def test_pareto_status_resume_and_injected_interval() -> None:
    clock = Clock()
    shown, buffer = display(clock, interval=0.0)
    with shown:
        clock.now = 5.0
        shown(RunStarted(3, 5, 4, DESIGN))
        shown(evaluations_done(4))
        clock.now = 9.0
        shown(finished(3, front=[{}, {}, {}], hypervolume=0.5))
        clock.now = 10.0  # 1 s later: shows, the interval is 0
        shown(finished(4, front=[{}, {}], hypervolume=0.62346))
    assert buffer.getvalue().splitlines() == [
        "exp: resuming at gen 3/5, 4 evaluations each",
        "exp: gen 4/5, front 3 | hypervolume 0.5000 [-] | 0.4 eval/s, elapsed 0:00:09, eta 0:00:04",
        "exp: gen 5/5, front 2 | hypervolume 0.6235 [-] | 0.4 eval/s, elapsed 0:00:10, eta 0:00:00",
    ]


def test_default_interval_is_ten_seconds() -> None:
    assert PLAIN_INTERVAL == 10.0
    clock = Clock()
    shown, buffer = display(clock)
    with shown:
        shown(RunStarted(0, 4, 4, DESIGN))
        shown(finished(0))
        clock.now = PLAIN_INTERVAL - 0.01
        shown(finished(1))
        clock.now = PLAIN_INTERVAL
        shown(finished(2))
    heads = [line.split(",")[0] for line in buffer.getvalue().splitlines()[1:]]
    assert heads == ["exp: gen 1/4", "exp: gen 3/4"]


def test_disabled_display_prints_nothing() -> None:
    clock = Clock()
    shown, buffer = display(clock, enabled=False)
    with shown:
        shown(RunStarted(0, 2, 4, DESIGN))
        shown(finished(0))
        shown(finished(1))
        shown(ValidationStarted(3, 20))
    assert buffer.getvalue() == ""


def test_a_terminal_still_gets_the_bar_and_no_plain_lines() -> None:
    clock = Clock()
    shown, buffer = display(clock, terminal=True, width=200)
    with shown:
        shown(RunStarted(0, 2, 4, DESIGN))
        shown(finished(0))
        shown(finished(1))
    out = buffer.getvalue()
    assert "2/2" in out and "━" in out
    assert "exp: " not in out and "starting, 2 generations" not in out


@pytest.mark.slow
def test_run_with_stderr_in_a_pipe_prints_whole_plain_lines(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("FORCE_COLOR", "TTY_COMPATIBLE")}
    env.pop("COLUMNS", None)  # rich's 80-column default, where the bar used to be cut
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "roachevo",
            "run",
            str(ROOT / "examples" / "quickstart.yaml"),
            "--runs-dir",
            str(tmp_path),
            "--set",
            "evolution.generations=2",
            "--set",
            "episode.steps=200",  # a quarter of the example's 800 steps: the same lines
        ],
        capture_output=True,  # stderr is a pipe, as under CI, `| tee` or `2> file`
        text=True,
        env=env,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert "quickstart: starting, 2 generations, 16 evaluations each" in lines
    gens = [line for line in lines if line.startswith("quickstart: gen ")]
    assert [line.split(",")[0] for line in gens] == [
        "quickstart: gen 1/2",
        "quickstart: gen 2/2",
        "quickstart: gen 2/2",  # validating ...
    ]
    assert all(" eval/s, elapsed 0:" in line for line in gens[:2])
    assert gens[1].endswith(", eta 0:00:00")
    assert "validating 6 designs on 1 held-out episodes (not search budget)" in gens[2]
    assert "…" not in proc.stderr  # nothing cut to the console's width
    assert not [line for line in lines if line.startswith("quickstart ━")]  # and no bar
