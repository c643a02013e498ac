"""A pareto run's front as plain records: what ``show`` lists and ``front:K`` picks.

The listed front is the validated one when the run has been validated (``validation.json``'s
``front`` section, see :mod:`roachevo.evolve.front_validation`: each member's held-out means,
95 % CIs and per-metric verdicts against the standard leg), else the search's last stored
front (``fronts`` table of ``run.sqlite``; search metrics, not validated). Members are sorted by
the objective's first metric, ascending (ties keep their stored order), and numbered from 1:
``--design front:K`` / ``--pick front:K`` name the K-th row of ``roachevo show``'s table.

Every member carries where the search evaluated it (generation, iteration, candidate), so a
pick maps to its stored search evaluation row; a validated member is located through the
search front's member with the same design.
"""

from __future__ import annotations

import json
import math
from typing import Any

from roachevo.optim.pareto import dominated_by
from roachevo.report.errors import ReportError
from roachevo.sim.metrics import METRIC_UNITS
from roachevo.store import Database, EvaluationRow, FrontRow, RunDir

FRONT_PREFIX = "front:"
LOCATION = ("generation", "iteration", "candidate")


def is_front_pick(which: str) -> bool:
    """Whether ``which`` asks for a front member (``front:K``; K is checked by the pick)."""
    return which.startswith(FRONT_PREFIX)


def _design_key(design: dict[str, Any]) -> str:
    return json.dumps(design, sort_keys=True)


def _search_front(last: FrontRow) -> list[dict[str, Any]]:
    return [
        {"source": "search", "design": m["design"], "metrics": m["metrics"]}
        | {k: m.get(k) for k in LOCATION}
        for m in last.members
    ]


def _validated_front(validation: dict[str, Any], last: FrontRow | None) -> list[dict[str, Any]]:
    """The validated front's members, each located in the search front by its design."""
    found: dict[str, dict[str, Any]] = {}
    for m in last.members if last is not None else []:
        found.setdefault(_design_key(m["design"]), m)
    out = []
    for i in validation["front"]["members"]:
        entry = validation["designs"][i]
        member = found.get(_design_key(entry["design"]), {"generation": entry.get("generation")})
        out.append(
            {"source": "validated", "design": entry["design"], "metrics": entry["metrics"]}
            | {k: member.get(k) for k in LOCATION}
            | {
                "ci": entry.get("metric_ci"),
                "vs_standard": entry.get("metric_vs_standard"),
                "failures": entry.get("failures", 0),
                "validation_index": i,
            }
        )
    return out


def _ranked(members: list[dict[str, Any]], first_metric: str) -> list[dict[str, Any]]:
    def key(m: dict[str, Any]) -> float:
        value = float(m["metrics"].get(first_metric, math.inf))
        return value if math.isfinite(value) else math.inf

    return [{"rank": k, **m} for k, m in enumerate(sorted(members, key=key), start=1)]


def _standard_validated(validation: dict[str, Any]) -> dict[str, Any]:
    entry, section = validation["designs"][-1], validation["front"]
    return {
        "source": "validated",
        "design": entry["design"],
        "metrics": entry["metrics"],
        "ci": entry.get("metric_ci"),
        "on_front": bool(section["standard_on_front"]),
        "dominated_by": int(section["standard_dominated_by"]),
        "dominating_beyond_noise": len(section.get("dominates_standard") or []),
    }


def _standard_search(
    db: Database, metrics: list[str], front: list[dict[str, Any]]
) -> dict[str, Any] | None:
    """The standard leg's last search-stage evaluation against the search front."""
    rows = db.evaluations(role="standard")
    if not rows or not all(m in rows[-1].metrics for m in metrics):
        return None
    point = [float(rows[-1].metrics[m]) for m in metrics]
    k = dominated_by(point, [[float(f["metrics"][m]) for m in metrics] for f in front])
    return {
        "source": "search",
        "design": rows[-1].design,
        "metrics": rows[-1].metrics,
        "ci": None,
        "on_front": k == 0,
        "dominated_by": k,
        "dominating_beyond_noise": None,
    }


def _details(
    db: Database,
    metrics: list[str],
    reference: list[float],
    front: list[dict[str, Any]],
    validation: dict[str, Any] | None,
    last: FrontRow | None,
) -> dict[str, Any]:
    """``front_details``: where the front comes from, its metrics and reference point, and
    the standard leg's position (validated when ``validation`` is given)."""
    return {
        "source": "search" if validation is None else "validated",
        "search_generation": None if last is None else last.generation,
        "episodes": None if validation is None else validation["episodes"],
        "metrics": metrics,
        "units": {m: METRIC_UNITS.get(m, "-") for m in metrics},
        "reference": dict(zip(metrics, reference, strict=True)),
        "standard": (
            _standard_search(db, metrics, front)
            if validation is None
            else _standard_validated(validation)
        ),
    }


def front_summary(
    run: RunDir, db: Database, validation: dict[str, Any] | None
) -> dict[str, Any] | None:
    """The keys ``show --json`` adds for a pareto run (None for a weighted run): ``front``
    (ranked members), ``hypervolume`` (validated when validated, else search),
    ``search_hypervolume`` and ``front_details`` (see :func:`_details`; None while no
    generation has finished)."""
    fronts = db.fronts()
    last = fronts[-1] if fronts else None
    if validation and validation.get("front"):
        section = validation["front"]
        metrics, reference = list(section["metrics"]), list(section["reference"])
        members = _validated_front(validation, last)
        hypervolume, search_hv = section["hypervolume"], section.get("search_hypervolume")
    elif last is not None:
        metrics, reference = list(last.metrics), list(last.reference)
        members, validation = _search_front(last), None
        hypervolume = search_hv = last.hypervolume
    elif _is_pareto(run):
        return {"front": [], "hypervolume": None, "search_hypervolume": None, "front_details": None}
    else:
        return None
    front = _ranked(members, metrics[0])
    if search_hv is None and last is not None:
        search_hv = last.hypervolume
    return {
        "front": front,
        "hypervolume": hypervolume,
        "search_hypervolume": search_hv,
        "front_details": _details(db, metrics, reference, front, validation, last),
    }


def _is_pareto(run: RunDir) -> bool:
    """Whether the run's spec asks for a front (metrics_version 1 runs predate fronts)."""
    if run.versions()["metrics_version"] == 1:
        return False
    return run.loaded_spec().spec.objective.kind == "pareto"


def pick_member(run: RunDir, db: Database, which: str) -> dict[str, Any]:
    """The ``front:K`` member (K from 1, in the order ``show`` lists the front); ReportError
    for a K that is not a whole number in range, or a run without a front."""
    text = which[len(FRONT_PREFIX) :]
    if not text.isdigit() or int(text) < 1:
        raise ReportError(
            f"{which!r}: K in front:K must be a whole number from 1 (a K of `roachevo show`'s "
            "front table)"
        )
    summary = front_summary(run, db, run.load_validation())
    if summary is None:
        raise ReportError(
            f"{run.path}: {which} needs a pareto run; this run's objective is weighted"
        )
    front, k = summary["front"], int(text)
    if not front:
        raise ReportError(f"{run.path}: no front stored yet (no generation has finished)")
    if k > len(front):
        source = summary["front_details"]["source"]
        raise ReportError(
            f"{which}: the {source} front of {run.path} has {len(front)} design(s), "
            f"front:1 to front:{len(front)}"
        )
    member: dict[str, Any] = front[k - 1]
    return member


def member_row(db: Database, member: dict[str, Any]) -> EvaluationRow | None:
    """The stored search evaluation of a front member: the row at its generation, iteration
    and candidate (a member not located there: its design's best finite search row)."""
    if member.get("iteration") is not None:
        for row in db.evaluations(generation=member["generation"], role="search"):
            if (row.iteration, row.candidate) == (member["iteration"], member["candidate"]):
                return row
    rows = [
        r
        for r in db.evaluations(role="search")
        if r.design == member["design"] and math.isfinite(r.objective)
    ]
    return min(rows, key=lambda r: r.objective) if rows else None
