"""``roachevo compare``: runs and groups of runs (seeds of one method) side by side.

Records only; tables are drawn by the command, figures by :mod:`roachevo.report.curves`.
Each argument is a run directory, a directory of run directories or a glob; each becomes a
:class:`Group`. Databases are opened read-only, so a run being written can be compared (its
finished generations count). For every pair of groups (in argument order, ``a`` before ``b``)
:func:`pair_comparison` reports ``median(a) - median(b)`` of the final objectives, a bootstrap
confidence interval, a Mann-Whitney U test and Cliff's delta (see ``docs/compare.md``).
"""

from __future__ import annotations

import glob
import json
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path
from typing import Any

import yaml

from roachevo.design.record import PRIMITIVES
from roachevo.report import stats
from roachevo.report.curves import CurveRecord, RunCurve, curve_records
from roachevo.store import GenerationRow, RunDir, is_run_dir

FORMAT = "roachevo-compare/1"
SCENARIO_SECTIONS = ("terrain", "path", "episode", "controller", "objective")
PARAMETERS = (
    ("height", "Height", "m"),
    ("width", "Width", "m"),
    ("mass", "Mass", "kg"),
    ("spring_constant", "Spring constant", "N m/rad"),
    ("joints", "Number of joints", ""),
)
_SEED_SUFFIX = re.compile(r"-s\d+$")
_RUN_FILES = ("manifest.json", "spec.yaml", "run.sqlite")


class CompareError(Exception):
    """A bad argument or an unusable run; the message is one line."""


class NoGenerations(CompareError):
    """A run without a finished generation."""


@dataclass(frozen=True)
class RunRecord:
    """What compare needs of one run, read from its store."""

    name: str
    path: str
    status: str
    seed: int | None
    optimiser: str | None
    scenario: dict[str, Any]  # the SCENARIO_SECTIONS of its spec.yaml
    generations: int
    evaluations: int  # search evaluations of its finished generations
    failures: int
    wall_time: float  # seconds, sum over generations
    final_objective: float  # best-so-far after the last generation; inf if none succeeded
    standard_objective: float  # the standard leg's, in the last generation
    best: dict[str, Any] | None  # design, metrics, generation, objective
    curve: RunCurve

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly form (the curve and scenario are reported elsewhere)."""
        skip = {"curve", "scenario"}
        return {k: v for k, v in self.__dict__.items() if k not in skip}


@dataclass(frozen=True)
class Group:
    """The runs of one argument: several seeds of one method, or a single run."""

    label: str
    source: str  # the argument as given
    runs: tuple[RunRecord, ...]
    skipped: tuple[dict[str, str], ...] = ()

    def finals(self) -> list[float]:
        return [r.final_objective for r in self.runs]


@dataclass(frozen=True)
class Comparison:
    """Everything ``roachevo compare`` shows; :meth:`as_dict` is ``comparison.json``."""

    groups: list[Group]
    summaries: list[dict[str, Any]]
    pairs: list[dict[str, Any]]
    scenario: dict[str, Any]
    notes: list[str]
    curves: list[CurveRecord]

    def as_dict(self) -> dict[str, Any]:
        data = {
            "format": FORMAT,
            "statistics": stats.METHODS,
            "groups": self.summaries,
            "pairs": self.pairs,
            "scenario": self.scenario,
            "notes": self.notes,
            "curves": [c.as_dict() for c in self.curves],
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
    }


def _curve(rows: Sequence[GenerationRow]) -> RunCurve:
    cumulative = [sum(r.evaluations for r in rows[: k + 1]) for k in range(len(rows))]
    return RunCurve(
        generation=tuple(r.generation for r in rows),
        evaluations=tuple(cumulative),
        best_so_far=tuple(r.best_so_far for r in rows),
        standard=tuple(r.standard_objective for r in rows),
    )


def load_run(path: Path) -> RunRecord:
    """Read one run (read-only); :class:`NoGenerations` when none is finished."""
    run = RunDir.open(path)
    manifest = run.manifest()
    spec = _scenario(run)
    status = _status(run, manifest)
    with run.database(readonly=True) as db:
        rows = db.generations()
    if not rows:
        raise NoGenerations(f"{path}: no finished generation yet (status {status})")
    optimiser, seed = spec.get("optimiser"), spec.get("seed")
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
        final_objective=rows[-1].best_so_far,
        standard_objective=rows[-1].standard_objective,
        best=_best(rows),
        curve=_curve(rows),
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
    """Report Table 5.3: min-max of each final parameter and how often each primitive won."""
    designs = [r.best["design"] for r in runs if r.best is not None]
    ranges: dict[str, Any] = {"designs": len(designs)}
    for key, _, unit in PARAMETERS:
        values = [d[key] for d in designs if isinstance(d.get(key), int | float)]
        ranges[key] = {"min": min(values, default=None), "max": max(values, default=None)}
        ranges[key]["unit"] = unit
    counts = dict.fromkeys(PRIMITIVES, 0)
    for design in designs:
        name = str(design.get("primitive"))
        counts[name] = counts.get(name, 0) + 1
    ranges["primitives"] = counts
    return ranges


def group_summary(group: Group) -> dict[str, Any]:
    """One group's row of the tables, and its runs."""
    runs = group.runs
    found = [dict(r.best["metrics"]) if r.best is not None else {} for r in runs]
    names = sorted({m for metrics in found for m in metrics})
    metrics = {m: stats.spread([float(f[m]) for f in found if m in f]) for m in names}
    best_run = min(runs, key=lambda r: r.final_objective)
    return {
        "label": group.label,
        "source": group.source,
        "seeds": len(runs),
        "optimisers": sorted({r.optimiser or "?" for r in runs}),
        "final_objective": stats.spread(group.finals()),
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
    """Difference, bootstrap CI, Mann-Whitney U and Cliff's delta of a's vs b's finals."""
    return stats.compare_samples(
        stats.Sample(a.label, tuple(a.finals()), tuple(r.seed for r in a.runs)),
        stats.Sample(b.label, tuple(b.finals()), tuple(r.seed for r in b.runs)),
    )


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, default=str)


def scenario_differences(groups: Sequence[Group]) -> dict[str, Any]:
    """Which scenario sections of the stored specs differ, over all runs and within groups."""

    def differing(runs: Sequence[RunRecord]) -> list[str]:
        return [s for s in SCENARIO_SECTIONS if len({_canonical(r.scenario[s]) for r in runs}) > 1]

    everything = [r for g in groups for r in g.runs]
    within = {g.label: differing(g.runs) for g in groups}
    return {
        "same": not differing(everything),
        "differs": differing(everything),
        "within_groups": {label: s for label, s in within.items() if s},
        "by_group": {g.label: g.runs[0].scenario for g in groups},
    }


def _group_notes(group: Group) -> list[str]:
    notes: list[str] = []
    label = group.label
    kinds = sorted({r.optimiser or "?" for r in group.runs})
    if len(kinds) > 1:
        notes.append(f"{label}: mixes optimisers {', '.join(kinds)}; is it one method?")
    lengths = sorted({r.generations for r in group.runs})
    if len(lengths) > 1:
        notes.append(
            f"{label}: its runs have {lengths[0]} to {lengths[-1]} generations; "
            f"its learning curve stops at {lengths[0]}"
        )
    notes.extend(f"{label}: skipped {s['reason']}" for s in group.skipped)
    for r in group.runs:
        if r.status == "running":
            notes.append(
                f"{label}: {r.name} is still running ({r.generations} generation(s) so far)"
            )
        if not math.isfinite(r.final_objective):
            notes.append(
                f"{label}: {r.name} has no successful evaluation (final objective: failed)"
            )
    return notes


def _expanded_glob_notes(groups: Sequence[Group]) -> list[str]:
    """Single runs named STEM-s0, STEM-s1, ...: probably a glob the shell expanded."""
    stems: dict[str, int] = {}
    for g in groups:
        match = _SEED_SUFFIX.search(g.label)
        if len(g.runs) == 1 and match:
            stem = g.label[: match.start()]
            stems[stem] = stems.get(stem, 0) + 1
    return [
        f"{n} single runs named {stem}-s<N> look like seeds of one method: quote the glob "
        f"('{stem}-s*') or give their directory to compare them as one group"
        for stem, n in stems.items()
        if n > 1
    ]


def comparison_notes(groups: Sequence[Group], scenario: dict[str, Any]) -> list[str]:
    """Warnings worth reading before the numbers."""
    notes: list[str] = []
    if scenario["differs"]:
        notes.append(
            "the runs are on different scenarios: "
            f"{', '.join(scenario['differs'])} differ (see scenario in comparison.json)"
        )
        if "objective" in scenario["differs"]:
            notes.append("their objectives differ, so objective values do not measure the same")
    for label, sections in scenario["within_groups"].items():
        notes.append(f"{label}: its runs differ in {', '.join(sections)}")
    for group in groups:
        notes.extend(_group_notes(group))
    budgets = sorted({r.evaluations for g in groups for r in g.runs})
    if len(budgets) > 1:
        notes.append(
            f"the runs used {budgets[0]} to {budgets[-1]} evaluations; final objectives compare "
            "unequal budgets (see the right panel of the learning curves)"
        )
    notes.extend(_expanded_glob_notes(groups))
    paths = [os.path.realpath(r.path) for g in groups for r in g.runs]
    if len(set(paths)) < len(paths):
        notes.append("some runs belong to more than one group")
    return notes


def build_comparison(arguments: Sequence[str]) -> Comparison:
    """Read every argument's runs and compute every table, statistic and curve record."""
    if not arguments:
        raise CompareError("give at least one run directory or group of runs")
    groups = _unique_labels([load_group(a) for a in arguments])
    scenario = scenario_differences(groups)
    return Comparison(
        groups=groups,
        summaries=[group_summary(g) for g in groups],
        pairs=[pair_comparison(a, b) for a, b in combinations(groups, 2)],
        scenario=scenario,
        notes=comparison_notes(groups, scenario),
        curves=curve_records({g.label: [r.curve for r in g.runs] for g in groups}),
    )
