"""A run's held-out work after its search: validation of its best designs, its atlas.

:func:`run_validation` writes ``validation.json`` (``roachevo.evolve.validation``),
:func:`run_atlas` writes ``atlas.json`` (``roachevo.evolve.atlas_validation``), and
:func:`verify_run` redoes a finished run's validation with this roachevo's metrics.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from roachevo.backends.base import Backend
from roachevo.backends.registry import make_backend
from roachevo.design.genome import DesignSpace
from roachevo.evolve.candidates import distinct_best, front_candidates
from roachevo.evolve.events import EventBus, ValidationStarted
from roachevo.evolve.validation import validate, validation_seeds
from roachevo.sim.metrics import METRIC_UNITS
from roachevo.spec.model import Spec
from roachevo.spec.search import ParetoObjective
from roachevo.store import Database, RunDir, unpruned


def run_validation(
    run: RunDir,
    db: Database,
    spec: Spec,
    backend: Backend,
    episodes: int | None = None,
    top_k: int | None = None,
    bus: EventBus | None = None,
) -> dict[str, Any]:
    """Validate the run's ``top_k`` distinct best search designs and the standard leg on
    held-out episodes (``roachevo.evolve.validation``); write and return ``validation.json``."""
    from roachevo.store.manifest import result_versions

    k = top_k or spec.validation.top_k
    n = spec.validation.episodes if episodes is None else episodes
    searched = unpruned(db.evaluations(role="search"), spec.evaluation.episodes)
    rows = [(r.design, r.objective, r.generation) for r in searched]
    fronts = db.fronts()
    search_hv = None
    if isinstance(spec.objective, ParetoObjective) and fronts:
        candidates = front_candidates(fronts[-1].members, spec.objective.metrics[0], k)
        search_hv = fronts[-1].hypervolume
    else:
        candidates = distinct_best(rows, k)
    if bus is not None:
        seeds = len(validation_seeds(spec, n))
        pareto = isinstance(spec.objective, ParetoObjective)
        races = spec.validation.racing and seeds > 1 and not pareto  # as validate() decides
        bus.emit(ValidationStarted(len(candidates) + 1, seeds, races))
    result = validate(
        spec, backend, candidates, n, search_hypervolume=search_hv, racing=spec.validation.racing
    )
    result.update(result_versions(None))
    result["search_evaluations"] = len(rows)
    run.save_validation(result)
    return result


def run_atlas(
    run: RunDir,
    db: Database,
    spec: Spec,
    backend: Backend | None,
    episodes: int | None = None,
    bus: EventBus | None = None,
) -> dict[str, Any]:
    """The run's atlas (``roachevo.evolve.atlas``) from its search evaluations, every elite
    validated on the held-out episodes (``roachevo.evolve.atlas_validation``) unless
    ``backend`` is ``None``; write and return ``atlas.json``."""
    from roachevo.design.atlas import axes_of, elites
    from roachevo.evolve.atlas_validation import atlas_record
    from roachevo.store.manifest import result_versions

    assert spec.atlas is not None
    space = DesignSpace.of(spec)
    axes = axes_of(spec.atlas, space, METRIC_UNITS)
    found = elites(axes, space, unpruned(db.evaluations(role="search"), spec.evaluation.episodes))
    n = spec.validation.episodes if episodes is None else episodes
    if bus is not None and backend is not None and found and n and spec.atlas.validate_elites:
        bus.emit(ValidationStarted(len(found) + 1, len(validation_seeds(spec, n))))
    result = atlas_record(spec, axes, found, backend, n)
    result.update(result_versions(None))
    run.save_atlas(result)
    return result


def verify_run(
    run_dir: Path, episodes: int | None, top_k: int | None, workers: int | None
) -> dict[str, Any]:
    """(Re)do a finished run's held-out validation, old runs included, with this roachevo's
    metrics; the run's own rows are only read."""
    run = RunDir.open(run_dir)
    spec = run.loaded_spec().spec
    n = episodes if episodes is not None else (spec.validation.episodes or 32)
    with run.lock(), make_backend(spec, workers) as backend, run.database(readonly=True) as db:
        return run_validation(run, db, spec, backend, n, top_k)
