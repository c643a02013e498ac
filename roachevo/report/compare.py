"""``roachevo compare``: runs and groups of runs (seeds of one method) side by side.

Records only; tables are drawn by the command, figures by :mod:`roachevo.report.curves`,
warnings by :mod:`roachevo.report.compare_notes`, pareto runs' hypervolumes and fronts by
:mod:`roachevo.report.compare_fronts`. Each argument is a run directory, a
directory of run directories or a glob; each becomes a :class:`Group`. Databases are opened
read-only, so a run being written can be compared (its finished generations count).

A run's **final objective** is its *validated objective* when it has a ``validation.json``
(the validated best design's mean over the held-out episodes, see
:mod:`roachevo.evolve.validation`), else its *search objective* (the best so far after its
last finished generation); ``objective_source`` says which, and every group and pair carries
the label of what it compares (:func:`~roachevo.report.compare_records.source_label`). For every
pair of groups (in argument order, ``a`` before ``b``) :func:`pair_comparison` compares the
final objectives **paired by seed** when both groups have the same seeds (the mean per-seed
difference, its t-interval, the exact signed-rank test, the sign test beside it), else
**unpaired** (median difference, bootstrap interval, Mann-Whitney U), and says which and why
(:mod:`roachevo.report.pairwise`). Every pair the comparison prints (final objectives and,
for pareto runs, hypervolumes) is one family: its p-values are Holm-adjusted together, and
each verdict comes from the adjusted p (see ``docs/compare.md``).

``comparison.json`` formats (``FORMAT``):

- ``roachevo-compare/1``: roachevo 0.1, search objectives only.
- ``roachevo-compare/2``: final objectives are validated where a run has validation;
  ``objective`` labels on groups and pairs, ``objective_source``, ``search_objective``,
  ``validation`` and the versions on runs, ``search_objective`` / ``validated_objective``
  spreads on groups, ``within_noise`` on pairs, ``mixed_versions`` at the top, ``validated``
  on curves; the scenario gains the ``conditions`` and ``metrics`` sections.
- ``roachevo-compare/3``: ``fronts`` at the top (null without a pareto run): hypervolumes
  per group, run and pair (:mod:`roachevo.report.compare_fronts`).
- ``roachevo-compare/4``: a group's ``parameters`` (Table 5.3) are keyed by gene name
  (``front.tip_height``, ``gait.frequency``, see :mod:`roachevo.design.gene_table`) with a
  ``genes`` list in table order; ``primitives`` counts the front tips; ``genes`` on runs.
- ``roachevo-compare/5``: pairs of the same seeds are paired: ``design``, ``pairing``,
  ``paired`` (the per-seed test), ``difference_of``, ``test_used``, ``n``, ``p``,
  ``p_adjusted``, ``family``, ``family_size``, ``min_p``, ``min_p_adjusted``, ``detectable``
  and ``verdict`` on every pair (and
  hypervolume pair); a paired pair's ``difference`` and ``ci`` are the mean per-seed
  difference and its t-interval, its ``mann_whitney`` null; ``within_noise`` follows the
  verdict; ``family`` at the top.
"""

from __future__ import annotations

import glob
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path
from typing import Any

import yaml

from roachevo import stats
from roachevo.design.gene_table import REPORT_GENES, gene_ranges, union_genes
from roachevo.errors import RoachevoError
from roachevo.report import pairwise
from roachevo.report.compare_fronts import FrontComparison, front_comparison, load_front
from roachevo.report.compare_notes import (
    SCENARIO_SECTIONS,
    VERSION_KEYS,
    comparison_notes,
    mixed_versions,
    scenario_differences,
)
from roachevo.report.compare_records import Group, RunRecord, source_label
from roachevo.report.curves import CurveRecord, RunCurve, curve_records
from roachevo.report.summary import validated_best
from roachevo.store import GenerationRow, RunDir, is_run_dir

FORMAT = "roachevo-compare/5"  # schema version of comparison.json; the history is above
_RUN_FILES = ("manifest.json", "spec.yaml", "run.sqlite")


class CompareError(RoachevoError):
    """A bad argument or an unusable run; the message is one line (the CLI exits 2)."""


class NoGenerations(CompareError):
    """A run without a finished generation."""


@dataclass(frozen=True)
class Comparison:
    """Everything ``roachevo compare`` shows; :meth:`as_dict` is ``comparison.json``."""

    groups: list[Group]
    summaries: list[dict[str, Any]]
    pairs: list[dict[str, Any]]
    scenario: dict[str, Any]
    notes: list[str]
    curves: list[CurveRecord]
    mixed_versions: dict[str, Any] | None = None
    fronts: FrontComparison | None = None  # pareto runs' hypervolumes and overlay
    family: dict[str, Any] | None = None  # the pairs' multiplicity family (family_of)

    def as_dict(self) -> dict[str, Any]:
        data = {
            "format": FORMAT,
            "statistics": pairwise.METHODS,
            "family": self.family,
            "groups": self.summaries,
            "pairs": self.pairs,
            "scenario": self.scenario,
            "mixed_versions": self.mixed_versions,
            "notes": self.notes,
            "curves": [c.as_dict() for c in self.curves],
            "fronts": self.fronts.section if self.fronts is not None else None,
        }
        return stats.json_ready(data)


def expand(argument: str) -> tuple[str, list[Path]]:
    """The label and run directories of one argument (a run, a directory of runs, a glob)."""
    if any(c in argument for c in "*?["):
        matches = sorted(Path(p) for p in glob.glob(os.path.expanduser(argument)))
        runs = [p for p in matches if is_run_dir(p)]
        if not runs:
            found = f"; {len(matches)} path(s) match, none is a run" if matches else ""
            raise CompareError(f"{argument}: no run directory matches this pattern{found}")
        return argument, runs
    path = Path(argument).expanduser()
    if is_run_dir(path):
        return path.resolve().name, [path]
    if path.is_symlink() or any((path / f).exists() for f in _RUN_FILES):
        RunDir.open(path)  # raises the store's own one-line reason
    if path.is_dir():
        runs = sorted(p for p in path.iterdir() if not p.name.startswith(".") and is_run_dir(p))
        if runs:
            return path.resolve().name, runs
        raise CompareError(f"{argument}: neither a run directory nor a directory of runs")
    if path.exists():
        raise CompareError(f"{argument}: a file, not a run directory or a directory of runs")
    raise CompareError(f"{argument}: no such run directory or group of runs")


def _scenario(run: RunDir) -> dict[str, Any]:
    try:
        spec = yaml.safe_load(run.spec_text())
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else "invalid YAML"
        raise CompareError(f"{run.spec_path}: not readable as YAML ({first})") from None
    if not isinstance(spec, dict):
        raise CompareError(f"{run.spec_path}: not a YAML mapping")
    return spec


def _genes(run: RunDir) -> tuple[str, ...]:
    """The run's gene names; the report's six when its spec no longer loads."""
    from roachevo.report.summary import run_genes
    from roachevo.store.manifest import StoreError

    try:
        return run_genes(run)
    except StoreError:
        return REPORT_GENES


def _status(run: RunDir, manifest: dict[str, Any]) -> str:
    status = str(manifest.get("status"))
    if status == "running" and not run.lock().held_elsewhere():
        return "interrupted"
    return status


def _best(rows: Sequence[GenerationRow]) -> dict[str, Any] | None:
    """The design and metrics at the final best-so-far (the earliest generation reaching it)."""
    final = rows[-1].best_so_far
    top = next((r for r in rows if r.best_objective == final), None)
    if top is None or not math.isfinite(final):
        return None
    return {
        "design": top.best_design,
        "metrics": top.metrics,
        "generation": top.generation,
        "objective": final,
        "source": "search",
    }


def _curve(rows: Sequence[GenerationRow], validated: float | None) -> RunCurve:
    cumulative = [sum(r.evaluations for r in rows[: k + 1]) for k in range(len(rows))]
    return RunCurve(
        generation=tuple(r.generation for r in rows),
        evaluations=tuple(cumulative),
        best_so_far=tuple(r.best_so_far for r in rows),
        standard=tuple(r.standard_objective for r in rows),
        validated=validated,
    )


def _number(value: Any) -> float:
    return float(value) if isinstance(value, int | float) else math.inf


def _validation(data: dict[str, Any] | None) -> dict[str, Any] | None:
    """What compare keeps of a run's validation.json: its best's held-out numbers and the
    standard leg's, on the same episodes."""
    if not data or not data.get("designs"):
        return None
    best = validated_best(data)
    standard = data["designs"][-1]
    failures = data["designs"][data["best"]]["failures"] if best is not None else None
    return {
        "episodes": data.get("episodes"),
        "objective": best["objective"] if best is not None else None,
        "ci": best["ci"] if best is not None else None,
        "failures": failures,
        "vs_standard": best["vs_standard"] if best is not None else None,
        "standard_objective": standard.get("objective"),
        "standard_ci": standard.get("ci"),
        "best": best,
    }


def _finals(
    rows: Sequence[GenerationRow], validation: dict[str, Any] | None
) -> tuple[float, float, dict[str, Any] | None]:
    """(final objective, standard leg's objective, best): validated ones where validated."""
    if validation is None:
        return rows[-1].best_so_far, rows[-1].standard_objective, _best(rows)
    best = validation.pop("best")
    return _number(validation["objective"]), _number(validation["standard_objective"]), best


def load_run(path: Path) -> RunRecord:
    """Read one run (read-only); :class:`NoGenerations` when none is finished."""
    run = RunDir.open(path)
    manifest = run.manifest()
    spec = _scenario(run)
    status = _status(run, manifest)
    with run.database(readonly=True) as db:
        rows, fronts = db.generations(), db.fronts()
    if not rows:
        raise NoGenerations(f"{path}: no finished generation yet (status {status})")
    held_out = run.load_validation()
    validation = _validation(held_out)
    final, standard, best = _finals(rows, validation)
    optimiser, seed = spec.get("optimiser"), spec.get("seed")
    versions = run.versions()
    return RunRecord(
        name=str(manifest.get("name") or path.name),
        path=str(path),
        status=status,
        seed=seed if isinstance(seed, int) else None,
        optimiser=str(optimiser.get("kind")) if isinstance(optimiser, dict) else None,
        scenario={s: spec.get(s) for s in SCENARIO_SECTIONS},
        generations=len(rows),
        evaluations=sum(r.evaluations for r in rows),
        failures=sum(r.failures for r in rows),
        wall_time=sum(r.wall_time for r in rows),
        final_objective=final,
        objective_source="search" if validation is None else "validated",
        search_objective=rows[-1].best_so_far,
        standard_objective=standard,
        best=best,
        validation=validation,
        metrics_version=versions["metrics_version"],
        seed_scheme=versions["seed_scheme"],
        curve=_curve(rows, final if validation is not None and math.isfinite(final) else None),
        front=load_front(fronts, held_out),
        genes=_genes(run),
    )


def load_group(argument: str) -> Group:
    """Expand and read one argument; runs without a finished generation are skipped."""
    label, paths = expand(argument)
    runs: list[RunRecord] = []
    skipped: list[dict[str, str]] = []
    for path in paths:
        try:
            runs.append(load_run(path))
        except NoGenerations as exc:
            if len(paths) == 1:
                raise
            skipped.append({"path": str(path), "reason": str(exc)})
    if not runs:
        raise CompareError(f"{argument}: none of its {len(paths)} runs has a finished generation")
    return Group(label, argument, tuple(runs), tuple(skipped))


def _unique_labels(groups: list[Group]) -> list[Group]:
    labels = [g.label for g in groups]
    out: list[Group] = []
    for g in groups:
        label = g.label if labels.count(g.label) == 1 else g.source
        while label in (o.label for o in out):
            label += "'"
        out.append(Group(label, g.source, g.runs, g.skipped))
    return out


def parameter_ranges(runs: Sequence[RunRecord]) -> dict[str, Any]:
    """Report Table 5.3 of the runs' final designs over the genes of every run
    (:func:`~roachevo.design.gene_table.gene_ranges`)."""
    designs = [r.best["design"] for r in runs if r.best is not None]
    return gene_ranges(designs, union_genes(r.genes for r in runs))


def group_summary(group: Group) -> dict[str, Any]:
    """One group's row of the tables, and its runs."""
    runs = group.runs
    found = [dict(r.best["metrics"]) if r.best is not None else {} for r in runs]
    names = sorted({m for metrics in found for m in metrics})
    metrics = {m: stats.spread([float(f[m]) for f in found if m in f]) for m in names}
    best_run = min(runs, key=lambda r: r.final_objective)
    validated = [r.final_objective for r in runs if r.objective_source == "validated"]
    return {
        "label": group.label,
        "source": group.source,
        "seeds": len(runs),
        "optimisers": sorted({r.optimiser or "?" for r in runs}),
        "objective": group.objective,
        "validated_runs": len(validated),
        "final_objective": stats.spread(group.finals()),
        "search_objective": stats.spread([r.search_objective for r in runs]),
        "validated_objective": stats.spread(validated) if validated else None,
        "versions": {k: sorted({getattr(r, k) for r in runs}) for k in VERSION_KEYS},
        "metrics": metrics,
        "evaluations": stats.spread([r.evaluations for r in runs]),
        "wall_time": stats.spread([r.wall_time for r in runs]),
        "generations": stats.spread([r.generations for r in runs]),
        "standard_objective": stats.spread([r.standard_objective for r in runs]),
        "best_run": best_run.name,
        "best": best_run.best,
        "parameters": parameter_ranges(runs),
        "runs": [r.as_dict() for r in runs],
        "skipped": list(group.skipped),
    }


def pair_comparison(a: Group, b: Group) -> dict[str, Any]:
    """a's vs b's finals, paired by seed where their seeds match, else unpaired
    (:func:`roachevo.report.pairwise.compare_samples`), labelled with what they are (validated
    objective, search objective, or the mix of both); a family of one until
    :func:`family_of` adjusts it with the comparison's other pairs."""
    return pairwise.compare_samples(
        pairwise.Sample(a.label, tuple(a.finals()), tuple(r.seed for r in a.runs)),
        pairwise.Sample(b.label, tuple(b.finals()), tuple(r.seed for r in b.runs)),
        source_label([r.objective_source for g in (a, b) for r in g.runs]),
    )


def build_comparison(arguments: Sequence[str], family: str | None = None) -> Comparison:
    """Read every argument's runs and compute every table, statistic and curve record (and,
    for pareto runs, the hypervolumes and the fronts' overlay); ``family`` names the pairs'
    multiplicity family (default :data:`FAMILY`, a study's report names its scenario)."""
    if not arguments:
        raise CompareError("give at least one run directory or group of runs")
    groups = _unique_labels([load_group(a) for a in arguments])
    scenario = scenario_differences(groups)
    fronts = front_comparison(groups)
    pairs = [pair_comparison(a, b) for a, b in combinations(groups, 2)]
    return Comparison(
        groups=groups,
        summaries=[group_summary(g) for g in groups],
        pairs=pairs,
        scenario=scenario,
        notes=comparison_notes(groups, scenario) + (fronts.notes if fronts else []),
        curves=curve_records({g.label: [r.curve for r in g.runs] for g in groups}),
        mixed_versions=mixed_versions(groups),
        fronts=fronts,
        family=family_of(pairs, fronts, family or FAMILY),
    )


FAMILY = "every pair this compare prints"


def family_of(
    pairs: list[dict[str, Any]], fronts: FrontComparison | None, what: str = FAMILY
) -> dict[str, Any]:
    """Holm-adjust the final objectives' pairs and the hypervolumes' pairs as one family (in
    place: ``p_adjusted``, ``verdict``, ``sentence`` of each); what the family is."""
    members = pairs + (list(fronts.section["pairs"]) if fronts is not None else [])
    pairwise.adjust_family(members, what)
    tested = sum(p["p_adjusted"] is not None for p in members)
    return {
        "method": pairwise.HOLM,
        "comparisons": tested,
        "of": what,
        "text": pairwise.family_text(tested, what),
        "paired": sum(p["design"] == pairwise.PAIRED and p["p"] is not None for p in members),
        "unpaired": sum(p["design"] == pairwise.UNPAIRED and p["p"] is not None for p in members),
    }
