"""``roachevo verify RUN --set KEY=VALUE``: does a run's verdict survive a change of model?

A run's validation says, for each of its picks, whether it is better than the standard leg,
worse, or within noise, on held-out episodes of the run's own model. A conclusion is worth
acting on only if it survives reasonable changes of that model (physics step, friction,
contact, drivetrain: docs/physics.md). :func:`check_model` validates the same picks and the
standard leg again under the run's spec with the given overrides, on the same held-out episode
seeds (so both sides of every comparison stay paired, and the two models meet the same ground,
starts and payloads), and compares the verdicts design by design:

* ``holds``: the verdict against the standard leg is the same under both models;
* ``changes``: it differs (``better`` under one model, ``within noise`` or ``worse`` under the
  other).

Only model settings may change (:data:`MODEL_KEYS`): the objective, the search and the
conditions define the question, and a different question has no verdict to hold. The run's
own files are only read; the result is written to ``model-check-HASH.json`` in the run
directory, ``HASH`` being the variant spec's hash.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from roachevo.backends.registry import make_backend
from roachevo.design.record import Design
from roachevo.evolve.candidates import Candidate, distinct_best
from roachevo.evolve.validation import validate
from roachevo.spec.errors import SpecError, SpecProblem
from roachevo.spec.loader import LoadedSpec, load_text
from roachevo.store import RunDir, unpruned
from roachevo.store.manifest import atomic_write

MODEL_KEYS = (
    "robot.",
    "episode.",
    "contact.",
    "terrain.friction",
    "conditions.terrain.friction",
)
"""Override prefixes that change the model, not the question (``--set`` keys)."""


def check_overrides(overrides: list[str], source: str) -> None:
    """Refuse overrides outside :data:`MODEL_KEYS`, one located line each."""
    bad = [o for o in overrides if not o.split("=", 1)[0].strip().startswith(MODEL_KEYS)]
    if bad:
        allowed = ", ".join(k.rstrip(".") for k in MODEL_KEYS)
        raise SpecError(
            source,
            [
                SpecProblem(o.split("=", 1)[0], f"not a model setting; --set takes {allowed}")
                for o in bad
            ],
        )


def variant_spec(run: RunDir, overrides: list[str]) -> tuple[LoadedSpec, LoadedSpec]:
    """(the run's spec, the same with ``overrides``), both validated."""
    base = run.loaded_spec()
    source = f"{run.spec_path} with --set"
    check_overrides(overrides, source)
    variant = load_text(base.canonical_yaml(), source, overrides=overrides)
    problems = []
    if variant.hash == base.hash:
        problems.append(SpecProblem("--set", "changes nothing: the run's model already has it"))
    drawn = base.spec.conditions.terrain.friction is not None
    if drawn and any(o.split("=", 1)[0].strip() == "terrain.friction" for o in overrides):
        message = "is drawn per episode by conditions.terrain.friction: change that instead"
        problems.append(SpecProblem("terrain.friction", message))
    if problems:
        raise SpecError(source, problems)
    return base, variant


def picks(run: RunDir, base: LoadedSpec, top_k: int | None) -> list[Candidate]:
    """The run's validated picks (its validation.json), or its distinct best search designs."""
    done = run.load_validation()
    if done is not None:
        return [
            Candidate(
                Design.from_dict(d["design"]),
                "search",
                d.get("search_objective"),
                d.get("generation"),
            )
            for d in done["designs"]
            if d.get("role") == "search"
        ][: top_k or None]
    with run.database(readonly=True) as db:
        searched = unpruned(db.evaluations(role="search"), base.spec.evaluation.episodes)
    rows = [(r.design, r.objective, r.generation) for r in searched]
    return distinct_best(rows, top_k or base.spec.validation.top_k)


def check_model(
    run_dir: Path,
    overrides: list[str],
    episodes: int | None,
    top_k: int | None,
    workers: int | None,
) -> dict[str, Any]:
    """Validate the run's picks and the standard leg under the run's model and under the
    variant, on the same held-out seeds; compare the verdicts; write and return the result."""
    run = RunDir.open(run_dir)
    base, variant = variant_spec(run, overrides)
    n = episodes if episodes is not None else (base.spec.validation.episodes or 32)
    candidates = picks(run, base, top_k)
    results: dict[str, dict[str, Any]] = {}
    with run.lock():
        for label, loaded in (("run", base), ("variant", variant)):
            with make_backend(loaded.spec, workers) as backend:
                results[label] = validate(loaded.spec, backend, candidates, n)
    designs = _compare(results["run"], results["variant"])
    out: dict[str, Any] = {
        "overrides": list(overrides),
        "episodes": n,
        "variant_hash": variant.hash,
        "designs": designs,
        "run": results["run"],
        "variant": results["variant"],
    }
    out["holds"] = all(d["holds"] for d in designs)
    path = run.path / f"model-check-{variant.hash[:12]}.json"
    text = json.dumps(out, indent=1, sort_keys=True, allow_nan=False) + "\n"
    atomic_write(path, text.encode("utf-8"), what="writing the model check")
    out["path"] = str(path)
    return out


def _compare(run: dict[str, Any], variant: dict[str, Any]) -> list[dict[str, Any]]:
    """Per pick: objective and verdict under each model, and whether the verdict holds."""
    rows = []
    for a, b in zip(run["designs"][:-1], variant["designs"][:-1], strict=True):
        verdicts = [(d.get("vs_standard") or {}).get("verdict", "not tested") for d in (a, b)]
        rows.append(
            {
                "design": a["design"],
                "objective": [a["objective"], b["objective"]],
                "difference": [(d.get("vs_standard") or {}).get("difference") for d in (a, b)],
                "verdict": verdicts,
                "holds": verdicts[0] == verdicts[1],
            }
        )
    return rows
