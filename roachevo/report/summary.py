"""A run's summary from its store: status, progress, best, initial and standard designs."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from roachevo.design.record import Design
from roachevo.store import Database, EvaluationRow, RunDir, StoreError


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


def best_row(db: Database, role: str = "search") -> EvaluationRow | None:
    """The evaluation with the lowest finite objective (earliest on ties), or None."""
    rows = [r for r in db.evaluations(role=role) if math.isfinite(r.objective)]
    return min(rows, key=lambda r: r.objective) if rows else None


def run_summary(run: RunDir) -> dict[str, Any]:
    """What ``roachevo show --json`` prints; safe while another process writes the run."""
    manifest = run.manifest()
    status = manifest.get("status")
    if status == "running" and not run.lock().held_elsewhere():
        status = "interrupted"  # the process that ran it is gone (killed, crashed)
    with run.database(readonly=True) as db:
        generations = db.generations()
        initial = db.evaluations(role="initial")
        standard = db.evaluations(role="standard")
        return {
            "run_dir": str(run.path),
            "name": manifest.get("name"),
            "status": status,
            "generations_done": len(generations),
            "generations_planned": manifest.get("generations_planned"),
            "evaluations": db.count_evaluations(role="search"),
            "failures": sum(g.failures for g in generations),
            "wall_time": sum(g.wall_time for g in generations),
            "spec_hash": manifest.get("spec_hash"),
            "best": _result(best_row(db)),
            "initial": _result(initial[0] if initial else None),
            "standard": _result(standard[-1] if standard else None),
        }


def design_from_run(path: str | Path, which: str = "best") -> Design:
    """A run's best design (lowest finite objective), or its ``initial`` / ``standard`` one."""
    run = RunDir.open(path)
    with run.database(readonly=True) as db:
        if which == "best":
            row = best_row(db)
        else:
            rows = db.evaluations(role=which)
            row = rows[0] if rows else None
    if row is None:
        raise StoreError(f"{run.path}: no finished evaluation of the {which} design yet")
    return Design.from_dict(row.design)
