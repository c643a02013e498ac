"""A study's plan: where each run lives, how it stands on disk, and what is left to run.

``plan`` reads each grid point's run directory: ``new`` (none yet), ``resume`` (unfinished),
``finished``, or ``conflict`` (not a run, or its stored spec differs from what the study now
makes). ``episode_count`` is the episodes a run needs; ``measure_costs`` and
``observed_costs`` price them in seconds, and ``estimate`` adds them up for ``--dry-run``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

from roachevo.spec.loader import spec_hash
from roachevo.spec.model import Spec
from roachevo.spec.search import ObjectiveTerm, ParetoObjective, WeightedObjective
from roachevo.spec.study import LoadedStudy, StudyRun
from roachevo.store import RunDir, is_run_dir


@dataclass(frozen=True)
class PlannedRun:
    """A grid point and how it stands on disk."""

    run: StudyRun
    path: Path
    state: str  # new | resume | finished | conflict
    done: int  # generations done
    episodes: int  # episodes of the whole run (search, references, validation)
    remaining: int  # episodes still to run
    message: str = ""


def study_dir(loaded: LoadedStudy) -> Path:
    return Path(loaded.study.output) / loaded.study.name


def run_path(loaded: LoadedStudy, run: StudyRun) -> Path:
    return study_dir(loaded) / "runs" / run.group / run.name


def episode_count(spec: Spec, done: int = 0) -> int:
    """Episodes a run still needs after ``done`` generations: per generation its designs and
    the standard leg, the initial design once, then held-out validation (if any), and an
    atlas's validation: at most one elite per cell of its grid, and the standard leg again."""
    per_generation = spec.optimiser.population * spec.optimiser.iterations + 1
    generations = spec.evolution.generations
    search = ((generations - done) * per_generation + (done == 0)) * spec.evaluation.episodes
    held_out = spec.validation.episodes if spec.episodes_vary else min(spec.validation.episodes, 1)
    atlas = 0
    if spec.atlas is not None and spec.atlas.validate_elites:
        from roachevo.design.atlas import axes_of, n_cells
        from roachevo.design.genome import DesignSpace

        atlas = n_cells(axes_of(spec.atlas, DesignSpace.of(spec))) + 1
    return max(search, 0) + (spec.validation.top_k + 1 + atlas) * held_out


def plan(loaded: LoadedStudy) -> list[PlannedRun]:
    """Every run of the study with its state on disk."""
    return [_planned(loaded, run) for run in loaded.runs]


def _planned(loaded: LoadedStudy, run: StudyRun) -> PlannedRun:
    path = run_path(loaded, run)
    spec = run.loaded.spec
    total = episode_count(spec)
    if not path.exists():
        return PlannedRun(run, path, "new", 0, total, total)
    if not is_run_dir(path):
        return PlannedRun(run, path, "conflict", 0, total, total, "exists, not a run directory")
    stored = RunDir.open(path)
    if not _same_spec(stored.loaded_spec().spec, spec):
        message = "its stored spec differs from the study's (the study file changed)"
        return PlannedRun(run, path, "conflict", 0, total, total, message)
    manifest = stored.manifest()
    done = int(manifest.get("generations_done") or 0)
    if manifest.get("status") == "finished":
        return PlannedRun(run, path, "finished", done, total, 0)
    return PlannedRun(run, path, "resume", done, total, episode_count(spec, done))


def _same_spec(stored: Spec, planned: Spec) -> bool:
    """Equal specs, a pareto reference point the run resolved itself included."""
    theirs, mine = stored.objective, planned.objective
    pending = isinstance(mine, ParetoObjective) and mine.reference is None
    if pending and isinstance(theirs, ParetoObjective):
        objective = mine.model_copy(update={"reference": theirs.reference})
        planned = planned.model_copy(update={"objective": objective})
    return spec_hash(stored) == spec_hash(planned)


def conflicts(planned: list[PlannedRun]) -> list[str]:
    """One line per run that cannot be continued."""
    return [f"{p.path}: {p.message}" for p in planned if p.state == "conflict"]


def measure_costs(loaded: LoadedStudy) -> dict[str, float]:
    """Seconds per bare episode of each scenario (the standard leg, this process, after one
    warm-up episode): a rough cost per episode of a run, whose designs are cheaper (flipped,
    infeasible) or dearer than the standard leg, and which adds the optimiser and process
    hand-offs."""
    from roachevo.design.genome import design_from_tip
    from roachevo.sim.episode import run_episode
    from roachevo.sim.scenario import Scenario

    costs: dict[str, float] = {}
    for run in loaded.runs:
        if run.scenario in costs:
            continue
        spec = run.loaded.spec
        if isinstance(spec.objective, ParetoObjective):  # its reference is measured later
            terms = [ObjectiveTerm(metric=m, weight=1.0) for m in spec.objective.metrics]
            spec = spec.model_copy(update={"objective": WeightedObjective(terms=terms)})
        scenario = Scenario.from_spec(spec)
        standard = design_from_tip(spec.robot.standard_tip)
        run_episode(scenario, standard, 0)
        start = time.perf_counter()
        for seed in (1, 2):
            run_episode(scenario, standard, seed)
        costs[run.scenario] = (time.perf_counter() - start) / 2
    return costs


def observed_costs(planned: list[PlannedRun]) -> dict[str, float]:
    """Seconds per episode of each scenario's finished runs of this study, as they ran
    (wall time of their generations over their search episodes); empty when none finished."""
    found: dict[str, list[tuple[float, int]]] = {}
    for p in planned:
        if p.state != "finished":
            continue
        with RunDir.open(p.path).database(readonly=True) as db:
            rows = db.generations()
        wall = sum(r.wall_time for r in rows)
        spec = p.run.loaded.spec
        episodes = episode_count(spec) - episode_count(spec, spec.evolution.generations)
        found.setdefault(p.run.scenario, []).append((wall, episodes))
    return {s: sum(w for w, _ in v) / max(sum(n for _, n in v), 1) for s, v in found.items()}


def estimate(
    planned: list[PlannedRun], observed: dict[str, float], bare: dict[str, float], workers: int
) -> float:
    """Wall seconds to finish the plan: each run's remaining episodes times its scenario's
    observed wall seconds per episode in this study, or else its bare episode cost divided by
    ``workers`` (then rough)."""
    seconds = 0.0
    for p in planned:
        if p.run.scenario in observed:
            seconds += p.remaining * observed[p.run.scenario]
        else:
            seconds += p.remaining * bare.get(p.run.scenario, math.nan) / max(workers, 1)
    return seconds
