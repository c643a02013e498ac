"""A run's summary from its store: status, progress, best, initial and standard designs.

``best`` is the run's validated best (``validation.json``, see
:mod:`roachevo.evolve.validation`) when the run has been validated, with ``"source":
"validated"``; otherwise the search's best (``"source": "search"``). ``search_best`` is always
the lowest objective the search itself saw.

A pareto run's summary also has ``front`` (its members, ranked as ``roachevo show`` lists them;
``front:K`` picks the K-th), ``hypervolume`` (the validated front's when validated, else the
search's), ``search_hypervolume`` and ``front_details``; see
:mod:`roachevo.report.front_records`. A weighted run's summary has none of these keys.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from roachevo.design.gene_table import display_genes, gene_defaults
from roachevo.design.record import Design
from roachevo.report.atlas_records import atlas_summary, is_cell_pick, pick_cell
from roachevo.report.front_records import front_summary, is_front_pick, pick_member
from roachevo.store import Database, EvaluationRow, RunDir, StoreError, unpruned
from roachevo.store.manifest import result_versions


def _result(row: EvaluationRow | None) -> dict[str, Any] | None:
    if row is None:
        return None
    return {
        "design": row.design,
        "objective": row.objective if math.isfinite(row.objective) else None,
        "metrics": row.metrics,
        "generation": row.generation,
        "failure": row.failure,
    }


def best_row(db: Database, role: str = "search", episodes: int = 0) -> EvaluationRow | None:
    """The evaluation with the lowest finite objective (earliest on ties), or None; with
    ``episodes``, of the rows that ran them all (a staged search's pruned rows left out)."""
    rows = [r for r in unpruned(db.evaluations(role=role), episodes) if math.isfinite(r.objective)]
    return min(rows, key=lambda r: r.objective) if rows else None


def run_best_row(run: RunDir, db: Database) -> EvaluationRow | None:
    """The search row of the run's best design: the validated best when the run has been
    validated (its best search evaluation), else the search's best."""
    validation = run.load_validation()
    best = validated_best(validation)
    if best is not None:
        rows = [
            r
            for r in db.evaluations(role="search")
            if r.design == best["design"] and math.isfinite(r.objective)
        ]
        if rows:
            return min(rows, key=lambda r: r.objective)
    return best_row(db, episodes=run.loaded_spec().spec.evaluation.episodes)


def run_summary(run: RunDir) -> dict[str, Any]:
    """What ``roachevo show --json`` prints; safe while another process writes the run."""
    manifest = run.manifest()
    status = manifest.get("status")
    if status == "running" and not run.lock().held_elsewhere():
        status = "interrupted"  # the process that ran it is gone (killed, crashed)
    validation = run.load_validation()
    with run.database(readonly=True) as db:
        generations = db.generations()
        initial = db.evaluations(role="initial")
        standard = db.evaluations(role="standard")
        episodes = run.loaded_spec().spec.evaluation.episodes
        search_best = _result(best_row(db, episodes=episodes))
        if search_best is not None:
            search_best["source"] = "search"
        summary = {
            "run_dir": str(run.path),
            "name": manifest.get("name"),
            "status": status,
            "generations_done": len(generations),
            "generations_planned": manifest.get("generations_planned"),
            "evaluations": db.count_evaluations(role="search"),
            "failures": sum(g.failures for g in generations),
            "wall_time": sum(g.wall_time for g in generations),
            "spec_hash": manifest.get("spec_hash"),
            **result_versions(manifest),
            "metrics_position": metrics_position(run, manifest),
            "genes": list(genes := run_genes(run)),
            "gene_defaults": _defaults(run, genes),
            "best": validated_best(validation) or search_best,
            "search_best": search_best,
            "initial": _result(initial[0] if initial else None),
            "standard": _result(standard[-1] if standard else None),
            "validation": validation_summary(validation),
        }
        summary.update(front_summary(run, db, validation) or {})
        atlas = atlas_summary(run, db)
        if atlas is not None:
            summary["atlas"] = atlas
        return summary


def run_genes(run: RunDir) -> tuple[str, ...]:
    """The run's gene names in table order (:func:`roachevo.design.gene_table.display_genes`)."""
    return display_genes(run.loaded_spec().spec.design_space)


def _defaults(run: RunDir, genes: tuple[str, ...]) -> dict[str, Any]:
    """The robot's value of each of the run's genes, where a design leaves it unset."""
    defaults = gene_defaults(run.loaded_spec().spec)
    return {name: defaults[name] for name in genes}


def metrics_position(run: RunDir, manifest: dict[str, Any]) -> str:
    """The point Eq. 3.1 measured in the run: ``torso`` for metrics_version 1 runs."""
    if result_versions(manifest)["metrics_version"] == 1:
        return "torso"
    return run.loaded_spec().spec.metrics.position


def validated_best(validation: dict[str, Any] | None) -> dict[str, Any] | None:
    """The validated best design as a result entry (objective = held-out mean), or None."""
    if not validation or validation.get("best") is None:
        return None
    entry = validation["designs"][validation["best"]]
    return {
        "design": entry["design"],
        "objective": entry["objective"],
        "ci": entry["ci"],
        "metrics": entry["metrics"],
        "generation": entry["generation"],
        "failure": None,
        "source": "validated",
        "vs_standard": entry["vs_standard"],
    }


def validation_summary(validation: dict[str, Any] | None) -> dict[str, Any] | None:
    """What ``show --json`` prints under ``"validation"``: episodes (those run,
    ``evaluated_episodes``, and those a fixed validation spends, ``fixed_episodes``), the
    ``racing`` section (None unless raced), designs, best (index)."""
    if not validation:
        return None
    keep: tuple[str, ...] = ("role", "design", "objective", "ci", "metrics", "vs_standard")
    keep += ("failures", "search_objective", "generation")
    raced = ("episodes", "stopped")  # a raced validation's, per design
    return {
        "episodes": validation["episodes"],
        "evaluated_episodes": validation["evaluated_episodes"],
        # a file before format 3 was always validated fixed: it spent what it evaluated
        "fixed_episodes": validation.get("fixed_episodes", validation["evaluated_episodes"]),
        "racing": validation.get("racing"),
        "varies": validation["varies"],
        "metrics_version": validation.get("metrics_version"),
        "designs": [
            {k: d.get(k) for k in keep} | {k: d[k] for k in raced if k in d}
            for d in validation["designs"]
        ],
        "best": validation["best"],
    }


def design_from_run(path: str | Path, which: str = "best") -> Design:
    """A run's best design (lowest finite objective), its ``initial`` / ``standard`` one, or
    the ``front:K`` member of a pareto run, or the ``cell:KEY`` elite of its atlas
    (ReportError for a bad K or KEY)."""
    run = RunDir.open(path)
    with run.database(readonly=True) as db:
        if is_front_pick(which):
            return Design.from_dict(pick_member(run, db, which)["design"])
        if is_cell_pick(which):
            return Design.from_dict(pick_cell(run, db, which).design)
        if which == "best":
            row = run_best_row(run, db)
        else:
            rows = db.evaluations(role=which)
            row = rows[0] if rows else None
    if row is None:
        raise StoreError(f"{run.path}: no finished evaluation of the {which} design yet")
    return Design.from_dict(row.design)
