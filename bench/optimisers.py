"""Benchmark: optimiser quality at equal budget, searched and validated on held-out conditions.

Every optimiser runs the same number of evaluations on the robust examples (varied conditions,
common random numbers, ``evaluation.episodes`` per design) from the same seeds:

* weighted objective (the thesis's 0.025 CoT + 1.0 deviation): reinforce, actor_critic,
  hill_climb, genetic, cmaes, random, tpe, gp, each with its default ``evolution.restart``
  (``roachevo.spec.run.RESTART_DEFAULTS``), and both restarts measured where they differ most:
  ``cmaes/per_generation`` and ``reinforce/never``;
* front ``objective: {kind: pareto, metrics: [deviation, cost_of_transport]}``: nsga2, motpe
  and ``reinforce/parego`` (REINFORCE told ParEGO's Chebyshev scores, restart per_generation).

Each run ends with roachevo's own held-out validation (``validation.top_k`` designs, or front
members, and the standard leg on ``validation.episodes`` fresh episodes; the seeds depend on
the run seed only, so runs of one seed share them). Per scenario and optimiser it reports the
median and IQR over seeds of the final search objective (the lowest objective any search
evaluation had) and of the validated objective (the validated best's held-out mean, from
``validation.json``), the evaluations needed to come within 1 % of the lowest search objective
any optimiser found on the scenario, and for fronts the search and validated hypervolume [-].
The verdicts compare roachevo's best method with CMA-ES and TPE by IQR overlap (module
``verdict``). The compact result goes to ``--out`` (JSON); docs/method.md quotes it. Run from
the repository root, on one core (serial backend; 62 minutes at the defaults, measured)::

    OMP_NUM_THREADS=1 python bench/optimisers.py --out docs/data/optimisers.json
    python bench/optimisers.py --summary docs/data/optimisers.json   # only the tables
    python bench/optimisers.py --quick                               # smoke test, seconds
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core: before torch is imported

from roachevo.runs.runner import QuietDisplay, start_run  # noqa: E402
from roachevo.spec.loader import load_spec  # noqa: E402
from roachevo.store import RunDir, is_run_dir  # noqa: E402

SCENARIOS = {
    "flat": "robust-flat-straight.yaml",
    "hills": "robust-hilly-straight.yaml",
}
PARETO = "{kind: pareto, metrics: [deviation, cost_of_transport]}"
# label -> (optimiser kind, evolution.restart or None for the optimiser's default, front?)
ENTRIES: dict[str, tuple[str, str | None, bool]] = {
    "reinforce": ("reinforce", None, False),
    "actor_critic": ("actor_critic", None, False),
    "hill_climb": ("hill_climb", None, False),
    "genetic": ("genetic", None, False),
    "cmaes": ("cmaes", None, False),
    "random": ("random", None, False),
    "tpe": ("tpe", None, False),
    "gp": ("gp", None, False),
    "cmaes/per_generation": ("cmaes", "per_generation", False),
    "reinforce/never": ("reinforce", "never", False),
    "nsga2": ("nsga2", None, True),
    "motpe": ("motpe", None, True),
    "reinforce/parego": ("reinforce", "per_generation", True),
}
# roachevo's own methods (not a library's): the report's Algorithm 2 and its baselines, both
# restarts; "random" is the floor, not a method.
OWN = ("reinforce", "actor_critic", "hill_climb", "genetic", "reinforce/never")
REFERENCES = ("cmaes", "tpe")
RESTARTS = (("cmaes/per_generation", "cmaes"), ("reinforce/never", "reinforce"))  # restart effect
FRONT_OWN, FRONT_REFERENCES = "reinforce/parego", ("nsga2", "motpe")
MIN_SEEDS = 3  # fewer seeds give no IQR worth the name: no verdict
METRICS = ("deviation", "cost_of_transport")  # kept of each validated best [m], [-]
WITHIN = 0.01  # "reached" = within 1 % of the scenario's best search objective
# The default budget, chosen from measured cost (docs/method.md, "Optimiser quality at equal
# budget"): 8 x 4 x 4 = 128 evaluations of 1 episode per run; the 130 runs took 62 minutes on
# one core of a shared 2-core machine. 16 x 4 x 5 evaluations of 2 episodes took 84 s (flat)
# and 171 s (hills) per run, and 305 s for gp on flat ground: over 5 hours in all.
DEFAULTS: dict[str, Any] = {
    "seeds": 5,
    "generations": 4,
    "population": 8,
    "iterations": 4,
    "episodes": 1,
    "top_k": 3,
    "front_top_k": 4,
    "validation_episodes": 16,
    "scenarios": sorted(SCENARIOS),
    "optimisers": list(ENTRIES),
}
QUICK = {
    "seeds": 1,
    "generations": 1,
    "population": 4,
    "iterations": 1,
    "episodes": 1,
    "top_k": 2,
    "front_top_k": 2,
    "validation_episodes": 2,
    "scenarios": ["flat"],
    "optimisers": ["hill_climb", "cmaes", "nsga2"],
}


def overrides(label: str, seed: int, args: argparse.Namespace) -> list[str]:
    """The ``--set`` overrides of one run: the benchmark's budget on a robust example."""
    kind, restart, front = ENTRIES[label]
    out = [
        f"seed={seed}",
        f"evolution.generations={args.generations}",
        f"optimiser={{kind: {kind}, population: {args.population}, iterations: {args.iterations}}}",
        f"evaluation.episodes={args.episodes}",
        "evaluation.backend=serial",
        f"validation.episodes={args.validation_episodes}",
        f"validation.top_k={args.front_top_k if front else args.top_k}",
    ]
    if restart is not None:
        out.append(f"evolution.restart={restart}")
    if front:
        out.append(f"objective={PARETO}")
    return out


def run_once(scenario: str, label: str, seed: int, args: argparse.Namespace, runs: Path) -> RunDir:
    """One search + validation (reused from ``runs`` when that run already finished)."""
    name = f"{scenario}-{label.replace('/', '-')}-s{seed}"
    if is_run_dir(runs / name):
        run = RunDir.open(runs / name)
        if run.manifest().get("status") == "finished" and run.load_validation():
            return run
        raise SystemExit(f"{runs / name} exists and did not finish; remove it or pick --runs-dir")
    spec_file = ROOT / "examples" / SCENARIOS[scenario]
    loaded = load_spec(spec_file, overrides=[f"name={name}", *overrides(label, seed, args)])
    outcome = start_run(loaded, runs, 1, QuietDisplay(), ["bench/optimisers.py"])
    if outcome.status != "finished":
        raise SystemExit(f"{name}: {outcome.message}")
    return outcome.run


def _trace(objectives: list[float]) -> list[list[float]]:
    """``[evaluations so far, value]`` each time the running minimum improved."""
    best, out = math.inf, []
    for n, value in enumerate(objectives, start=1):
        if value < best:
            best = value
            out.append([n, round(value, 6)])
    return out


def thesis_objective(metrics: dict[str, float]) -> float | None:
    """0.025 CoT + 1.0 deviation of a metrics dict (the weighted objective), None if empty."""
    if not metrics:
        return None
    return 0.025 * float(metrics["cost_of_transport"]) + float(metrics["deviation"])


def record(run: RunDir, label: str, wall: float) -> dict[str, Any]:
    """The compact result of one finished run."""
    spec = run.loaded_spec().spec
    with run.database(readonly=True) as db:
        rows = db.evaluations(role="search")
        fronts = db.fronts()
    validation = run.load_validation() or {}
    designs, best = validation.get("designs", []), validation.get("best")
    picked = designs[best] if best is not None else {}
    vs = picked.get("vs_standard") or {}
    out: dict[str, Any] = {
        "label": label,
        "optimiser": spec.optimiser.kind,
        "restart": spec.evolution.restart,
        "seed": spec.seed,
        "evaluations": len(rows),
        "failures": sum(not math.isfinite(r.objective) for r in rows),
        "wall_time_s": round(wall, 1),
        "validated": {
            "objective": picked.get("objective"),
            "ci": picked.get("ci"),
            "failures": picked.get("failures"),
            "search_rank": None if best is None else best + 1,
            "metrics": {m: picked.get("metrics", {}).get(m) for m in METRICS},
            "search_best_objective": designs[0]["objective"] if len(designs) > 1 else None,
            "vs_standard": {k: vs.get(k) for k in ("difference", "ci", "p", "verdict")},
        },
        "standard_validated": designs[-1]["objective"] if designs else None,
    }
    if fronts:
        front = validation.get("front") or {}
        out["search_hypervolume"] = fronts[-1].hypervolume
        out["hypervolume_trace"] = [f.hypervolume for f in fronts]
        out["front_size"] = len(fronts[-1].members)
        out["validated_hypervolume"] = front.get("hypervolume")
        out["validated_members"] = len(designs) - 1
        out["standard_on_front"] = front.get("standard_on_front")
        out["dominates_standard"] = len(front.get("dominates_standard") or [])
        thesis = [thesis_objective(d["metrics"]) for d in designs[:-1] if not d["failures"]]
        out["validated_thesis_objective"] = min((t for t in thesis if t is not None), default=None)
    else:
        out["search_objective"] = min((r.objective for r in rows), default=math.inf)
        out["trace"] = _trace([r.objective for r in rows])
    return out


# -- statistics and tables ------------------------------------------------------------------
def quartiles(values: list[float | None]) -> tuple[float, float, float] | None:
    """(Q1, median, Q3) of the finite values (numpy's linear interpolation), None if none."""
    import numpy as np

    finite = [v for v in values if v is not None and math.isfinite(v)]
    if not finite:
        return None
    q1, q2, q3 = np.percentile(finite, [25, 50, 75])
    return float(q1), float(q2), float(q3)


def reach(trace: list[list[float]], target: float) -> int | None:
    """Evaluations until the running minimum was at or below ``target`` (None: never)."""
    return next((int(n) for n, value in trace if value <= target), None)


def verdict(
    mine: tuple[float, float, float], theirs: tuple[float, float, float], lower: bool
) -> str:
    """``ahead`` / ``behind`` when the IQRs do not overlap, else ``within noise``: with 5 seeds
    the IQR is our error bar; ``lower`` says lower values are better."""
    if not lower:
        mine, theirs = (-mine[2], -mine[1], -mine[0]), (-theirs[2], -theirs[1], -theirs[0])
    if mine[2] < theirs[0]:
        return "ahead"
    if mine[0] > theirs[2]:
        return "behind"
    return "within noise"


def _fmt(q: tuple[float, float, float] | None, digits: int = 4) -> str:
    if q is None:
        return "-"
    return f"{q[1]:.{digits}f} [{q[0]:.{digits}f}, {q[2]:.{digits}f}]"


def _by_label(entries: list[dict[str, Any]]) -> dict[str, list[dict[str, Any]]]:
    out: dict[str, list[dict[str, Any]]] = {}
    for entry in entries:
        out.setdefault(entry["label"], []).append(entry)
    return out


def _within(best: float) -> float:
    return best + WITHIN * abs(best)


def _reach_cell(runs: list[dict[str, Any]], targets: dict[int, float]) -> str:
    """Median over seeds of the evaluations to reach the seed's target ("never" counts as
    infinite), and how many seeds reached it."""
    hits = [reach(r["trace"], targets[r["seed"]]) for r in runs]
    ordered = sorted(math.inf if h is None else h for h in hits)
    mid = len(ordered) // 2
    median = ordered[mid] if len(ordered) % 2 else (ordered[mid - 1] + ordered[mid]) / 2
    shown = "never" if math.isinf(median) else f"{median:.0f}"
    return f"{shown} ({sum(h is not None for h in hits)}/{len(hits)})"


def weighted_table(scenario: str, entries: list[dict[str, Any]]) -> list[str]:
    """One scenario's single-objective rows. The second reach column's target is the lowest
    search objective of any optimiser run with the same seed: under common random numbers those
    runs met the same episode conditions, iteration by iteration."""
    groups = {k: v for k, v in _by_label(entries).items() if not ENTRIES[k][2]}
    if not groups:
        return []
    runs_all = [r for runs in groups.values() for r in runs]
    best = min(r["search_objective"] for r in runs_all)
    scenario_target = {r["seed"]: _within(best) for r in runs_all}
    seed_target: dict[int, float] = {}
    for r in runs_all:
        seed_target[r["seed"]] = min(seed_target.get(r["seed"], math.inf), r["search_objective"])
    seed_target = {k: _within(v) for k, v in seed_target.items()}
    lines = [
        f"**{scenario}** (lowest search objective of any run: {best:.4f}; "
        f"target within 1 %: {_within(best):.4f})",
        "",
        "| optimiser | restart | search objective | validated objective | "
        "validated best vs standard (better/worse of seeds) | evaluations to within 1 % "
        "of the scenario's best (seeds reaching) | the same, of the seed's best |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, runs in groups.items():
        verdicts = [r["validated"]["vs_standard"]["verdict"] for r in runs]
        lines.append(
            f"| {label} | {runs[0]['restart']} | "
            f"{_fmt(quartiles([r['search_objective'] for r in runs]))} | "
            f"{_fmt(quartiles([r['validated']['objective'] for r in runs]))} | "
            f"{verdicts.count('better')}/{verdicts.count('worse')} of {len(runs)} | "
            f"{_reach_cell(runs, scenario_target)} | {_reach_cell(runs, seed_target)} |"
        )
    return lines


def front_table(scenario: str, entries: list[dict[str, Any]]) -> list[str]:
    """One scenario's front rows."""
    groups = {k: v for k, v in _by_label(entries).items() if ENTRIES[k][2]}
    if not groups:
        return []
    lines = [
        f"**{scenario}**",
        "",
        "| optimiser | restart | search hypervolume [-] | validated hypervolume [-] | "
        "members dominating the standard (median) | best validated thesis objective |",
        "|---|---|---|---|---|---|",
    ]
    for label, runs in groups.items():
        dominating = quartiles([float(r["dominates_standard"]) for r in runs])
        lines.append(
            f"| {label} | {runs[0]['restart']} | "
            f"{_fmt(quartiles([r['search_hypervolume'] for r in runs]))} | "
            f"{_fmt(quartiles([r['validated_hypervolume'] for r in runs]))} | "
            f"{'-' if dominating is None else f'{dominating[1]:.0f}'} | "
            f"{_fmt(quartiles([r['validated_thesis_objective'] for r in runs]))} |"
        )
    return lines


def _values(groups: dict[str, list[dict[str, Any]]], label: str, key: Any) -> dict[int, Any]:
    return {r["seed"]: key(r) for r in groups[label]}


def _iqr_compare(a: dict[int, Any], b: dict[int, Any], lower: bool) -> str:
    """Difference of medians ``a - b`` and its IQR verdict (fewer than 3 seeds: untested)."""
    qa, qb = quartiles(list(a.values())), quartiles(list(b.values()))
    if qa is None or qb is None:
        return "-"
    seeds = min(len(a), len(b))
    word = verdict(qa, qb, lower) if seeds >= MIN_SEEDS else f"not tested ({seeds} seeds)"
    return f"{qa[1] - qb[1]:+.4f} {word}"


def _paired(a: dict[int, Any], b: dict[int, Any]) -> str:
    """Mean of the per-seed differences ``a - b`` with its 95 % t-interval: runs of one seed
    met the same held-out episodes, so this removes how hard each seed's episodes were."""
    from roachevo.stats import t_interval

    diffs = [a[k] - b[k] for k in sorted(set(a) & set(b)) if a[k] is not None and b[k] is not None]
    if not diffs:
        return "-"
    ci = t_interval(diffs)
    mean = sum(diffs) / len(diffs)
    if ci is None:
        return f"{mean:+.4f}"
    return f"{mean:+.4f} [{ci[0]:+.4f}, {ci[1]:+.4f}]"


def _validated(r: dict[str, Any]) -> float | None:
    return r["validated"]["objective"]


def _searched(r: dict[str, Any]) -> float | None:
    return r["search_objective"]


def _validated_hv(r: dict[str, Any]) -> float | None:
    return r["validated_hypervolume"]


def _searched_hv(r: dict[str, Any]) -> float | None:
    return r["search_hypervolume"]


def best_own(groups: dict[str, list[dict[str, Any]]]) -> str | None:
    """roachevo's own method with the lowest median validated objective."""
    own = [k for k in OWN if k in groups]

    def median(label: str) -> float:
        q = quartiles([_validated(r) for r in groups[label]])
        return math.inf if q is None else q[1]

    return min(own, key=median) if own else None


def comparisons(groups: dict[str, list[dict[str, Any]]]) -> list[tuple[str, str, bool]]:
    """(mine, theirs, front?) pairs that the verdicts compare, where both ran: roachevo's best
    against CMA-ES and TPE, each restart against the default one, ParEGO against NSGA-II and
    MOTPE."""
    best = best_own(groups)
    pairs = [(best, ref, False) for ref in REFERENCES if best is not None and ref in groups]
    pairs += [(a, b, False) for a, b in RESTARTS if a in groups and b in groups]
    if FRONT_OWN in groups:
        pairs += [(FRONT_OWN, ref, True) for ref in FRONT_REFERENCES if ref in groups]
    return pairs


def _seed_test(a: dict[int, Any], b: dict[int, Any]) -> Any:
    """``a - b`` paired by seed (runs of one seed share their start and held-out episodes)."""
    from roachevo.paired import paired_seeds

    seeds = sorted(k for k in set(a) & set(b) if a[k] is not None and b[k] is not None)
    return paired_seeds([a[k] for k in seeds], [b[k] for k in seeds])


def verdict_rows(results: dict[str, Any]) -> list[str]:
    """roachevo's best method (median validated objective) against CMA-ES and TPE, and
    REINFORCE with ParEGO against NSGA-II and MOTPE (hypervolume, higher is better): the IQR
    comparison, and the validated objectives paired by seed (mean per-seed difference,
    t-interval, exact signed-rank p), the table's comparisons one Holm family, each verdict
    from its adjusted p (``roachevo.paired.verdict``)."""
    from roachevo.paired import holm
    from roachevo.paired import verdict as seed_verdict

    rows, tests = [], []
    for scenario in results.get("scenarios", []):
        groups = _by_label(results["runs"].get(scenario, []))
        for mine, theirs, front in comparisons(groups):
            held, search = (_validated_hv, _searched_hv) if front else (_validated, _searched)
            a, b = _values(groups, mine, held), _values(groups, theirs, held)
            sa, sb = _values(groups, mine, search), _values(groups, theirs, search)
            own = not front and (mine, theirs) not in RESTARTS
            who = f"{mine} (roachevo's best)" if own else mine
            rows.append(
                (scenario, who, theirs, front, _iqr_compare(a, b, not front), _paired(a, b),
                 _iqr_compare(sa, sb, not front), quartiles(list(b.values())))
            )  # fmt: skip
            tests.append(_seed_test(a, b))
    adjusted = holm([t.p for t in tests])
    lines = [
        "| scenario | comparison | measure | validated: difference of medians, IQR verdict | "
        "validated: paired by seed, mean [95 % CI] | signed-rank p (Holm over the table) | "
        "paired verdict | search: difference of medians, IQR verdict |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for (scenario, who, theirs, front, iqr, paired, search, qb), t, p in zip(
        rows, tests, adjusted, strict=True
    ):
        reference = qb[1] if qb is not None else None
        word = seed_verdict(t, p, reference=reference, lower_is_better=not front)
        word = {"better": "ahead", "worse": "behind"}.get(word, word)
        test = "-" if t.p is None else f"{t.p:.3g} ({p:.3g})"
        lines.append(
            f"| {scenario} | {who} vs {theirs} | {'hypervolume [-]' if front else 'objective'} "
            f"| {iqr} | {paired} | {test} | {word} | {search} |"
        )
    return lines


def summary_tables(results: dict[str, Any]) -> str:
    """The markdown tables docs/method.md shows, from the benchmark's JSON."""
    s = results["settings"]
    budget = s["generations"] * s["population"] * s["iterations"]
    lines = [
        f"Budget: {s['generations']} generations x {s['iterations']} iterations x "
        f"{s['population']} designs = {budget} evaluations per run, {s['episodes']} "
        f"episode(s) each; validation: top {s['top_k']} (fronts: {s['front_top_k']}) on "
        f"{s['validation_episodes']} held-out episodes; {s['seeds']} seeds; serial, one core. "
        "Cells: median [Q1, Q3] over seeds.",
        "",
        "Single objective (0.025 CoT + 1.0 deviation, lower is better):",
        "",
    ]
    for scenario in results.get("scenarios", []):
        rows = weighted_table(scenario, results["runs"].get(scenario, []))
        lines += [*rows, ""] if rows else []
    fronts = [
        front_table(scenario, results["runs"].get(scenario, []))
        for scenario in results.get("scenarios", [])
    ]
    if any(fronts):
        lines += ["Fronts (deviation vs cost of transport; hypervolume higher is better):", ""]
        for rows in fronts:
            lines += [*rows, ""] if rows else []
    lines += [
        "Verdicts (IQR: 'ahead' / 'behind' when the IQRs do not overlap, else 'within noise'; "
        "paired: by seed, the exact signed-rank p Holm-adjusted over the table's comparisons, "
        "'too few seeds to tell' where it cannot reach 0.05 or see 1 %):",
        "",
        *verdict_rows(results),
    ]
    if results.get("partial"):
        lines += ["", f"PARTIAL: {results['done']} of {results['planned']} runs finished."]
    return "\n".join(lines)


# -- main -------------------------------------------------------------------------------------
def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenarios", nargs="+", choices=sorted(SCENARIOS), default=None)
    parser.add_argument("--optimisers", nargs="+", choices=list(ENTRIES), default=None)
    parser.add_argument("--seeds", type=int, default=None)
    parser.add_argument("--generations", type=int, default=None)
    parser.add_argument("--population", type=int, default=None)
    parser.add_argument("--iterations", type=int, default=None)
    parser.add_argument("--episodes", type=int, default=None, help="Episodes per design.")
    parser.add_argument("--top-k", type=int, default=None)
    parser.add_argument("--front-top-k", type=int, default=None)
    parser.add_argument("--validation-episodes", type=int, default=None)
    parser.add_argument("--quick", action="store_true", help="A tiny budget (smoke test).")
    parser.add_argument("--runs-dir", type=Path, default=None, help="Keep the runs here.")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument(
        "--summary", type=Path, default=None, help="Only print the tables of a saved JSON."
    )
    args = parser.parse_args()
    preset = {**DEFAULTS, **(QUICK if args.quick else {})}
    for key, value in preset.items():
        if getattr(args, key) is None:
            setattr(args, key, value)
    return args


def main() -> None:
    args = parse_args()
    if args.summary is not None:
        print(summary_tables(json.loads(args.summary.read_text())))
        return
    skip = ("out", "runs_dir", "summary", "quick", "scenarios", "optimisers")
    results: dict[str, Any] = {
        "settings": {k: v for k, v in vars(args).items() if k not in skip},
        "scenarios": args.scenarios,
        "optimisers": args.optimisers,
        "runs": {},
        "planned": len(args.scenarios) * len(args.optimisers) * args.seeds,
    }
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        runs = args.runs_dir or Path(tmp)
        for scenario in args.scenarios:
            for seed in range(args.seeds):
                for label in args.optimisers:
                    began = time.perf_counter()
                    run = run_once(scenario, label, seed, args, runs)
                    entry = record(run, label, time.perf_counter() - began)
                    results["runs"].setdefault(scenario, []).append(entry)
                    _progress(start, scenario, entry)
                    _save(results, args.out, start, partial=True)
    _save(results, args.out, start, partial=False)
    print(summary_tables(results))


def _progress(start: float, scenario: str, entry: dict[str, Any]) -> None:
    value = entry.get("search_objective", entry.get("search_hypervolume"))
    held = entry.get("validated_hypervolume", entry["validated"]["objective"])
    print(
        f"{time.perf_counter() - start:7.0f} s  {scenario} {entry['label']} seed {entry['seed']}: "
        f"search {value:.4f} validated {held if held is None else f'{held:.4f}'} "
        f"({entry['evaluations']} evaluations, {entry['wall_time_s']} s)",
        flush=True,
    )


def compact(value: Any) -> Any:
    """``value`` with every float rounded to 6 significant digits (the JSON stays small)."""
    if isinstance(value, float):
        return float(f"{value:.6g}") if math.isfinite(value) else value
    if isinstance(value, dict):
        return {k: compact(v) for k, v in value.items()}
    if isinstance(value, list):
        return [compact(v) for v in value]
    return value


def _save(results: dict[str, Any], out: Path | None, start: float, partial: bool) -> None:
    results["done"] = sum(len(v) for v in results["runs"].values())
    results["partial"] = partial
    results["wall_time_s"] = round(time.perf_counter() - start, 1)
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_suffix(".tmp")
        text = json.dumps(compact(results), separators=(",", ":"), sort_keys=True)
        tmp.write_text(text + "\n")
        tmp.replace(out)


if __name__ == "__main__":
    main()
