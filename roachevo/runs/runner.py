"""Start and resume runs: wire the loop, the backend, the store and the display together.

Crash consistency: the rows of generation g are committed when the loop reports them; the
checkpoint "after generation g" is written only once the generation's summary row is
committed. Resuming loads the newest valid checkpoint, deletes every row of later
generations (work done after it, possibly half a generation) and continues, so the final
database equals an uninterrupted run's, row for row.
"""

from __future__ import annotations

import shlex
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from roachevo import __version__
from roachevo.backends.base import Backend
from roachevo.backends.registry import make_backend
from roachevo.evolve.events import (
    EvaluationsDone,
    Event,
    GenerationFinished,
)
from roachevo.evolve.loop import Evolution
from roachevo.runs import signals
from roachevo.runs.held_out import run_atlas, run_validation
from roachevo.runs.reference import resolve_reference, resolve_references
from roachevo.sim.evaluate import Evaluation
from roachevo.spec.loader import LoadedSpec
from roachevo.spec.search import ParetoObjective
from roachevo.store import (
    Database,
    EpisodeRow,
    EvaluationRow,
    FrontRow,
    GenerationRow,
    RunDir,
    StoreError,
    is_run_dir,
)
from roachevo.store.manifest import physics_change


def _row(g: int, i: int, c: int, role: str, genome: Any, result: Evaluation) -> EvaluationRow:
    return EvaluationRow(
        generation=g,
        iteration=i,
        candidate=c,
        role=role,
        design=result.design.to_dict(),
        genome=None if genome is None else tuple(genome.to_list()),
        objective=result.objective,
        feasible=result.feasibility.feasible,
        failure=result.failure,
        metrics=result.metrics,
        seeds=result.seeds,
        wall_time=result.wall_time,
    )


def _episode_rows(g: int, i: int, c: int, role: str, result: Evaluation) -> list[EpisodeRow]:
    return [
        EpisodeRow(
            generation=g,
            iteration=i,
            candidate=c,
            role=role,
            episode=e,
            seed=episode.seed,
            objective=episode.objective,
            failure=episode.failure,
            metrics=episode.metrics.as_dict() if episode.metrics is not None else {},
            conditions=dict(episode.conditions),
        )
        for e, episode in enumerate(result.episodes)
    ]


class StoreWriter:
    """Subscriber: evaluation rows, generation rows, manifest progress and checkpoints."""

    def __init__(
        self,
        run: RunDir,
        db: Database,
        checkpoint_every: int,
        total: int,
        pareto: ParetoObjective | None = None,
    ):
        self.run = run
        self.pareto = pareto
        self.db = db
        self.every = checkpoint_every
        self.total = total
        self.saved_generation = -1
        self._pending: tuple[int, dict[str, Any]] | None = None

    def __call__(self, event: Event) -> None:
        """Persist what the loop reports."""
        if isinstance(event, EvaluationsDone):
            rows = [
                _row(event.generation, event.iteration, c, event.role, genome, result)
                for c, (genome, result) in enumerate(
                    zip(event.genomes, event.evaluations, strict=True)
                )
            ]
            self.db.add_evaluations(rows)
            episodes = [
                row
                for c, result in enumerate(event.evaluations)
                for row in _episode_rows(event.generation, event.iteration, c, event.role, result)
            ]
            self.db.add_episodes(episodes)
        elif isinstance(event, GenerationFinished):
            self._finish(event)

    def _finish(self, event: GenerationFinished) -> None:
        best_so_far = event.best_so_far or {}
        self.db.add_generation(
            GenerationRow(
                generation=event.generation,
                candidate_design=event.candidate.to_dict(),
                best_design=event.best.design.to_dict(),
                best_objective=event.best.objective,
                best_so_far=float(best_so_far.get("objective", float("inf"))),
                standard_objective=event.standard.objective,
                evaluations=event.evaluations,
                failures=event.failures,
                wall_time=event.wall_time,
                metrics=event.best.metrics,
            )
        )
        pareto = self.pareto
        if pareto is not None and event.front is not None and event.hypervolume is not None:
            self.db.add_front(
                FrontRow(
                    generation=event.generation,
                    metrics=tuple(pareto.metrics),
                    reference=pareto.reference_point(),
                    hypervolume=event.hypervolume,
                    members=event.front,
                )
            )
        done = event.generation + 1
        self._pending = (done, event.snapshot)
        if done % self.every == 0 or done >= self.total:
            self.flush()
        self.run.update_manifest(generations_done=done)

    def flush(self) -> None:
        """Write the newest finished generation's snapshot, if not yet on disk."""
        if self._pending is not None and self._pending[0] > self.saved_generation:
            generation, snapshot = self._pending
            self.run.save_checkpoint(generation, snapshot)
            self.saved_generation = generation


class QuietDisplay:
    """A display that shows nothing: for scripts and benchmarks that print their own progress
    (a display is a context manager called with every loop event)."""

    def __enter__(self) -> QuietDisplay:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def __call__(self, event: object) -> None:
        return None


@dataclass(frozen=True)
class Outcome:
    """How a run ended; ``exit_code`` is the process's exit status for it (0, or 128 + the
    number of the signal that interrupted it: 130 Ctrl-C, 143 SIGTERM, 129 SIGHUP)."""

    run: RunDir
    status: str  # finished | interrupted | failed
    message: str
    exit_code: int = 0


def start_run(
    loaded: LoadedSpec, runs_dir: Path, workers: int | None, display: Any, command: list[str]
) -> Outcome:
    """Create the run directory and run the spec from generation 0."""
    loaded = resolve_reference(loaded)
    with make_backend(loaded.spec, workers) as backend:
        return _start(loaded, runs_dir, backend, display, command)


def _start(
    loaded: LoadedSpec, runs_dir: Path, backend: Backend, display: Any, command: list[str]
) -> Outcome:
    spec = loaded.spec
    run = RunDir.create(runs_dir, spec.name, loaded, spec.evolution.generations, command)
    with run.lock():
        return _drive(run, loaded, None, spec.evolution.generations, backend, display)


def start_study(
    studies: list[LoadedSpec],
    runs_dir: Path,
    workers: int | None,
    displays: Callable[[str], Any],
    command: list[str],
) -> list[Outcome]:
    """Run the same spec from several seeds into sibling run directories, one worker pool.

    A seed whose run is already finished is skipped; an unfinished one is resumed. The specs
    differ only in ``seed`` and ``name``, so the workers' scenario is the same for all.
    """
    outcomes: list[Outcome] = []
    studies = resolve_references(studies)
    with make_backend(studies[0].spec, workers) as backend:
        for loaded in studies:
            path = runs_dir / loaded.spec.name
            outcome = run_or_resume(path, loaded, backend, displays(loaded.spec.name), command)
            outcomes.append(outcome)
            if outcome.status != "finished":
                break
    return outcomes


def run_or_resume(
    path: Path, loaded: LoadedSpec, backend: Backend, display: Any, command: list[str]
) -> Outcome:
    """The run of ``loaded`` at ``path``: started if there is none, skipped if finished,
    else resumed from its last checkpoint (which refuses a run of another spec)."""
    if not is_run_dir(path):
        return _start(loaded, path.parent, backend, display, command)
    run = RunDir.open(path)
    if run.manifest().get("status") == "finished":
        return Outcome(run, "finished", "already finished")
    return _resume(run, None, backend, display)


def resume_run(
    run_dir: Path, generations: int | None, workers: int | None, display: Any
) -> Outcome:
    """Continue a run from its last checkpoint (``generations`` extends a finished run)."""
    run = RunDir.open(run_dir)
    spec = run.loaded_spec().spec
    with make_backend(spec, workers) as backend:
        return _resume(run, generations, backend, display)


def _resume(run: RunDir, generations: int | None, backend: Backend, display: Any) -> Outcome:
    with run.lock():
        run.check_continuable()
        loaded = run.loaded_spec()
        checkpoint = run.load_checkpoint()
        total = generations or int(run.manifest().get("generations_planned") or 0)
        total = total or loaded.spec.evolution.generations
        done = checkpoint[0] if checkpoint else 0
        if total < done:
            raise StoreError(
                f"{run.path}: {done} generations are already done; "
                f"--generations must be at least {done}"
            )
        if checkpoint and checkpoint[2]:
            print(f"warning: {checkpoint[2]}", file=sys.stderr)
        physics = physics_change(run.manifest())
        if physics:
            print(f"warning: {run.path}: {physics}", file=sys.stderr)
        return _drive(run, loaded, checkpoint, total, backend, display)


def _restore(evolution: Evolution, snapshot: Any, run: RunDir) -> None:
    """Restore a verified checkpoint. One that another version of roachevo wrote is a store
    problem, told in one line: its snapshot version or optimiser says so
    (:meth:`Evolution.foreign`), or it does not load and the run's manifest names another
    roachevo version. Any other failure is a bug and keeps its traceback."""
    problem = evolution.foreign(snapshot)
    if problem is None:
        try:
            evolution.restore(snapshot)
            return
        except (ValueError, KeyError, TypeError) as exc:
            made = (run.manifest().get("versions") or {}).get("roachevo", "unknown")
            if made == __version__:
                raise
            problem = f"{type(exc).__name__}: {exc}; made by roachevo {made}, this is {__version__}"
    raise StoreError(
        f"{run.checkpoint_path}: does not restore ({problem}); "
        "was it written by another version of roachevo?"
    )


def _drive(
    run: RunDir,
    loaded: LoadedSpec,
    checkpoint: tuple[int, Any, str | None] | None,
    total: int,
    backend: Backend,
    display: Any,
) -> Outcome:
    spec = loaded.spec
    with run.database() as db:
        done = checkpoint[0] if checkpoint else 0
        db.delete_after(done - 1)
        pareto = spec.objective if isinstance(spec.objective, ParetoObjective) else None
        writer = StoreWriter(run, db, spec.output.checkpoint_every, total, pareto)
        writer.saved_generation = done
        run.update_manifest(status="running", generations_planned=total, message="")
        try:
            evolution = Evolution(spec, backend)  # imports the optimiser (torch: seconds)
            if checkpoint is not None:
                _restore(evolution, checkpoint[1], run)
            evolution.bus.subscribe(writer)
            evolution.bus.subscribe(display)
            with display:
                evolution.run(total)
                writer.flush()
                if spec.validation.episodes > 0:
                    run_validation(run, db, spec, backend, bus=evolution.bus)
                if spec.atlas is not None:
                    run_atlas(run, db, spec, backend, bus=evolution.bus)
        except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM/SIGHUP (runs/signals.py)
            writer.flush()
            g = writer.saved_generation
            message = (
                f"interrupted ({signals.cause(exc)}) after generation {g}; resume with: "
                f"roachevo resume {shlex.quote(str(run.path))}"
            )
            run.update_manifest(status="interrupted", message=message)
            return Outcome(run, "interrupted", message, signals.exit_code(exc))
        except Exception as exc:
            writer_message = f"{type(exc).__name__}: {exc}"
            try:
                writer.flush()
                run.update_manifest(status="failed", message=writer_message)
            except StoreError:
                pass
            raise
        writer.flush()
        run.update_manifest(status="finished", message="")
        return Outcome(run, "finished", f"finished {total} generations")
