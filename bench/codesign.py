"""Study: what co-design gains over tips alone, at equal budget, validated on held-out ground.

Two arms search ``examples/codesign-rough.yaml`` (rough ground, varied conditions) with the same
optimiser, budget and seeds; only the genes differ:

* ``tips``: the example's front-tip genes alone (primitive, height, width, mass, spring
  constant, joints, with the example's bounds): the straight standard spoke and the robot's
  gait, as in the report;
* ``tips+gait``: the same tips plus the gait's frequency and duty factor, on the standard
  spoke (what the gait alone adds);
* ``codesign``: all the example's genes: the same tips, plus spoke or C-leg with its spoke
  length / arc radius and angle, plus gait frequency and duty factor.

Each arm's run ends with roachevo's own validation; the study then re-scores every run's
validated best and the standard leg on the *same* ``--heldout`` episodes (seeds from a stream no
run draws from, ``derive_seed(HELDOUT_ROOT, VALIDATION, e)``), so every difference is paired by
episode. It reports the paired differences codesign - tips, tips+gait - tips and
codesign - tips+gait of the held-out objective per seed (over the episodes, 95 % t-interval,
"within noise" when it holds 0), and over the seeds, the replicates of the study: the
per-seed differences' mean, t-interval, exact signed-rank and sign tests and the smallest
difference detectable at 80 % power (``roachevo.paired.paired_seeds``), the three comparisons
one Holm family, each verdict from its adjusted p (``roachevo.paired.verdict``; a 1 %
difference is 1 % of the standard leg's held-out objective). Episodes are never pooled across
seeds: the seeds' designs meet the same episodes, so pooled episode pairs are not independent.
Each design's mean distance [m] and Eq. 3.2 / Eq. 3.3 on the held-out episodes are reported
too. ``--summary`` derives the over-seeds rows from the stored per-seed differences, so a
result written before them (with a ``pooled`` entry, no longer shown) prints them too.

Sensitivity: around the best co-designed design (lowest held-out mean), each continuous gene is
set to 5 evenly spaced points of its normalised range (others fixed) and each categorical gene
to each of its choices, and scored on ``--sensitivity-episodes`` of the held-out episodes (the
same for every point, so points are paired); the table gives the held-out objective at each
point and its range (max - min) [-], genes sorted by range. Designs a constraint rejects are
marked infeasible.

The compact result goes to ``--out`` (JSON), docs/codesign.md quotes it. Run from the repository
root (one core per run, serial backend)::

    OMP_NUM_THREADS=1 nohup python bench/codesign.py --out docs/data/codesign.json &
    python bench/codesign.py --summary docs/data/codesign.json    # only the tables
    python bench/codesign.py --quick                               # smoke test
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from roachevo.design.genome import DesignSpace, design_from_tip  # noqa: E402
from roachevo.design.record import Design  # noqa: E402
from roachevo.paired import decide, holm, paired_seeds  # noqa: E402
from roachevo.runs.runner import QuietDisplay, resume_run, start_run  # noqa: E402
from roachevo.seeding import VALIDATION, derive_seed  # noqa: E402
from roachevo.sim.evaluate import evaluate_design  # noqa: E402
from roachevo.sim.scenario import Scenario  # noqa: E402
from roachevo.spec.loader import load_spec  # noqa: E402
from roachevo.stats import t_interval  # noqa: E402
from roachevo.store import RunDir, is_run_dir  # noqa: E402

EXAMPLE = ROOT / "examples" / "codesign-rough.yaml"
TIPS_ONLY = [
    f"design_space.{gene}=null"
    for gene in (
        "gait",
        "groups.front.leg_shape",
        "groups.front.spoke_length",
        "groups.front.arc_radius",
        "groups.front.arc_angle",
    )
]
ARMS = {"tips": TIPS_ONLY, "tips+gait": TIPS_ONLY[1:], "codesign": []}
HELDOUT_ROOT = 20261216  # root of the study's held-out episode seeds, disjoint from the runs'
POINTS = 5  # points per continuous gene in the sensitivity table
DEFAULTS: dict[str, Any] = {
    "seeds": 3,
    "generations": 8,
    "population": 8,
    "iterations": 4,
    "episodes": 4,
    "top_k": 3,
    "validation_episodes": 16,
    "heldout": 48,
    "sensitivity_episodes": 16,
}
QUICK = {
    "seeds": 1,
    "generations": 1,
    "population": 4,
    "iterations": 1,
    "episodes": 1,
    "top_k": 1,
    "validation_episodes": 2,
    "heldout": 2,
    "sensitivity_episodes": 2,
    "steps": 150,
}


def overrides(arm: str, seed: int, args: argparse.Namespace) -> list[str]:
    """The ``--set`` overrides of one run of an arm."""
    out = [
        f"name=codesign-{arm.replace('+', '-')}-s{seed}",
        f"seed={seed}",
        f"evolution.generations={args.generations}",
        f"optimiser.population={args.population}",
        f"optimiser.iterations={args.iterations}",
        f"evaluation.episodes={args.episodes}",
        "evaluation.backend=serial",
        f"validation.episodes={args.validation_episodes}",
        f"validation.top_k={args.top_k}",
        *ARMS[arm],
    ]
    if args.steps:
        out.append(f"episode.steps={args.steps}")
    return out


def run_arm(arm: str, seed: int, args: argparse.Namespace, runs: Path) -> tuple[RunDir, float]:
    """One search + validation (reused when that run already finished), and the seconds its
    search evaluations took (from its store, so a reused run reports the same)."""
    loaded = load_spec(EXAMPLE, overrides=overrides(arm, seed, args))
    path = runs / loaded.spec.name
    if is_run_dir(path) and RunDir.open(path).manifest().get("status") == "finished":
        run = RunDir.open(path)
    else:  # a new run, or one a kill interrupted: resumed to the same rows
        if is_run_dir(path):
            outcome = resume_run(path, None, 1, QuietDisplay())
        else:
            outcome = start_run(loaded, runs, 1, QuietDisplay(), ["bench/codesign.py"])
        if outcome.status != "finished":
            raise SystemExit(f"{loaded.spec.name}: {outcome.message}")
        run = outcome.run
    if not run.load_validation():
        raise SystemExit(f"{path} has no validation.json; run `roachevo verify` on it or remove it")
    with run.database(readonly=True) as db:
        return run, sum(g.wall_time for g in db.generations())


def validated_best(run: RunDir) -> Design:
    """The run's validated best design (its search best without validation)."""
    validation = run.load_validation() or {}
    if validation.get("best") is None:
        raise SystemExit(f"{run.path}: no validated best")
    return Design.from_dict(validation["designs"][validation["best"]]["design"])


def heldout_seeds(n: int) -> list[int]:
    """The study's held-out episode seeds, the same for every design."""
    return [derive_seed(HELDOUT_ROOT, VALIDATION, e) for e in range(n)]


METRICS = ("distance", "normalized_deviation", "cost_of_transport")  # [m], [-], [-]


def scores(
    scenario: Scenario, design: Design, seeds: list[int], metrics: dict[str, Any] | None = None
) -> list[float]:
    """The held-out objective of each episode [-] (inf for a failed or rejected one); the mean
    of each of :data:`METRICS` over the successful episodes goes into ``metrics``."""
    result = evaluate_design(scenario, design, seeds)
    if not result.episodes:
        return [math.inf] * len(seeds)
    ok = [e.metrics for e in result.episodes if e.ok and e.metrics is not None]
    if metrics is not None and ok:
        metrics.update({m: float(np.mean([getattr(x, m) for x in ok])) for m in METRICS})
    return [float(e.objective) if e.ok else math.inf for e in result.episodes]


def paired(a: list[float], b: list[float]) -> dict[str, Any]:
    """Mean of ``a - b`` over episodes where both succeeded, its 95 % t-interval, a verdict."""
    d = [x - y for x, y in zip(a, b, strict=True) if math.isfinite(x) and math.isfinite(y)]
    if len(d) < 2:
        return {"n": len(d), "difference": None, "ci": None, "verdict": "not tested"}
    mean = float(np.mean(d))
    low, high = t_interval(d) or (math.nan, math.nan)
    verdict = "within noise" if low <= 0.0 <= high else ("lower" if high < 0 else "higher")
    return {"n": len(d), "difference": mean, "ci": [low, high], "verdict": verdict}


def _mean(values: list[float]) -> dict[str, Any]:
    ok = [v for v in values if math.isfinite(v)]
    if len(ok) < 2:
        return {"mean": ok[0] if ok else None, "ci": None, "failures": len(values) - len(ok)}
    low, high = t_interval(ok) or (math.nan, math.nan)
    return {"mean": float(np.mean(ok)), "ci": [low, high], "failures": len(values) - len(ok)}


def sensitivity(scenario: Scenario, best: Design, seeds: list[int]) -> list[dict[str, Any]]:
    """The held-out objective of ``best`` with one gene moved at a time (module docstring)."""
    space = DesignSpace.of(scenario.spec)
    genome = space.encode(best)
    rows = []
    for i, gene in enumerate(space.cont_genes):
        points = []
        for u in np.linspace(0.0, 1.0, POINTS):
            cont = genome.cont.copy()
            cont[i] = u
            design = space.decode(replace(genome, cont=cont))
            value = float(space.to_si(cont)[i])
            points.append({"value": value, **_mean(scores(scenario, design, seeds))})
        rows.append(_row(gene.name, gene.unit, space.value(gene, best), points, gene.active(best)))
    for k, gene in enumerate(space.cat_genes):
        points = []
        for index, choice in enumerate(gene.choices):
            cat = list(genome.cat)
            cat[k] = index
            design = space.decode(replace(genome, cat=tuple(cat)))
            points.append({"value": choice, **_mean(scores(scenario, design, seeds))})
        rows.append(_row(gene.name, gene.unit, space.value(gene, best), points, True))
    return sorted(rows, key=lambda r: -(r["range"] or 0.0))


def _row(name: str, unit: str, best: Any, points: list[dict[str, Any]], active: bool) -> dict:
    means = [p["mean"] for p in points if p["mean"] is not None and p["failures"] == 0]
    spread = max(means) - min(means) if len(means) > 1 else None
    return {"gene": name, "unit": unit, "best": best, "active": active, "points": points,
            "range": spread}  # fmt: skip


def study(args: argparse.Namespace, runs: Path) -> dict[str, Any]:
    """Every run, the paired held-out comparison and the sensitivity table."""
    scenario = Scenario.from_spec(load_spec(EXAMPLE, overrides=overrides("codesign", 0, args)).spec)
    seeds = heldout_seeds(args.heldout)
    standard = design_from_tip(scenario.spec.robot.standard_tip)
    out: dict[str, Any] = {"settings": {k: getattr(args, k) for k in DEFAULTS}, "runs": []}
    out["settings"]["steps"] = args.steps or scenario.spec.episode.steps
    standard_metrics: dict[str, Any] = {}
    standard_scores = scores(scenario, standard, seeds, standard_metrics)
    out["standard"] = {**_mean(standard_scores), "metrics": standard_metrics}
    by_arm: dict[str, dict[int, list[float]]] = {arm: {} for arm in ARMS}
    best_codesign: tuple[float, Design] | None = None
    for seed in range(args.seeds):
        for arm in ARMS:
            run, wall = run_arm(arm, seed, args, runs)
            design = validated_best(run)
            metrics: dict[str, Any] = {}
            values = scores(scenario, design, seeds, metrics)
            by_arm[arm][seed] = values
            entry = {"arm": arm, "seed": seed, "evaluation_time_s": round(wall, 1), "design":
                     design.to_dict(), "heldout": _mean(values), "metrics": metrics,
                     "vs_standard": paired(values, standard_scores)}  # fmt: skip
            out["runs"].append(entry)
            print(f"{arm} s{seed}: held-out {entry['heldout']['mean']} ({wall:.0f} s)", flush=True)
            mean = entry["heldout"]["mean"]
            clean = mean is not None and entry["heldout"]["failures"] == 0
            if arm == "codesign" and clean and (best_codesign is None or mean < best_codesign[0]):
                best_codesign = (mean, design)
    out["gains"] = {
        f"{a} - {b}": _gain(by_arm[a], by_arm[b], args.seeds)
        for a, b in (("codesign", "tips"), ("tips+gait", "tips"), ("codesign", "tips+gait"))
    }
    if best_codesign is not None:
        chosen = seeds[: args.sensitivity_episodes]
        out["sensitivity"] = {"design": best_codesign[1].to_dict(),
                              "rows": sensitivity(scenario, best_codesign[1], chosen)}  # fmt: skip
    return out


def _gain(a: dict[int, list[float]], b: dict[int, list[float]], seeds: int) -> dict[str, Any]:
    """Paired ``a - b`` per seed (over its episodes) and over the seeds (module docstring)."""
    per_seed = {s: paired(a[s], b[s]) for s in range(seeds)}
    return {"per_seed": per_seed, "over_seeds": over_seeds(per_seed)}


def over_seeds(per_seed: dict[Any, dict[str, Any]]) -> dict[str, Any]:
    """The seeds as replicates: ``paired_seeds`` of the per-seed mean differences (a seed
    without a difference, every episode failed on a side, is left out)."""
    ordered = sorted(per_seed.items(), key=lambda kv: int(kv[0]))
    d = [g["difference"] for _, g in ordered if g["difference"] is not None]
    return paired_seeds(d, [0.0] * len(d)).as_dict()


SEED_FAMILY = "the study's three comparisons over seeds"


def adjust_gains(results: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Each gain's over-seeds test (derived from ``per_seed`` when the result has none),
    Holm-adjusted over the three comparisons, with its verdict; ``results`` is unchanged."""
    reference = (results.get("standard") or {}).get("mean")
    tests = {
        name: dict(gain.get("over_seeds") or over_seeds(gain["per_seed"]))
        for name, gain in results["gains"].items()
    }
    adjusted = holm([t["p"] for t in tests.values()])
    count = sum(a is not None for a in adjusted)
    for t, p_adjusted in zip(tests.values(), adjusted, strict=True):
        t["p_adjusted"] = p_adjusted
        t["family"] = f"Holm over {count} ({SEED_FAMILY})"
        t["verdict"] = decide(
            t["mean"], p_adjusted, n=t["n"], min_p=t["min_p"], detectable=t["detectable"],
            reference=reference,
        )  # fmt: skip
    return tests


def _fmt(value: Any, digits: int = 4) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def _ci(entry: dict[str, Any]) -> str:
    if entry.get("mean", entry.get("difference")) is None:
        return "-"
    value = entry.get("mean", entry.get("difference"))
    ci = entry.get("ci")
    return f"{value:+.4f} [{ci[0]:+.4f}, {ci[1]:+.4f}]" if ci else f"{value:.4f}"


def summary_tables(results: dict[str, Any]) -> str:
    """The study's tables as Markdown (what docs/codesign.md shows)."""
    head = (
        "| arm | seed | held-out objective [-] (95 % CI) | failed | vs standard [-] | verdict "
        "| distance [m] | Eq. 3.3 [-] | Eq. 3.2 [-] |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]
    for r in results["runs"]:
        vs, m = r["vs_standard"], r.get("metrics", {})
        cells = " | ".join(_fmt(m.get(k)) for k in METRICS)
        failed = r["heldout"]["failures"]
        lines.append(
            f"| {r['arm']} | {r['seed']} | {_ci(r['heldout'])} | {failed} | {_ci(vs)} | "
            f"{vs['verdict']} | {cells} |"
        )
    standard = results["standard"]
    cells = ", ".join(f"{k} {_fmt(standard.get('metrics', {}).get(k))}" for k in METRICS)
    lines += ["", f"standard leg: {_ci(standard)} ({cells})", "",
              "| comparison | seed | difference [-] (95 % CI, paired by episode) | verdict |",
              "|---|---|---|---|"]  # fmt: skip
    seeds = adjust_gains(results)
    for name, gain in results["gains"].items():
        for seed, g in gain["per_seed"].items():
            lines.append(f"| {name} | {seed} | {_ci(g)} | {g['verdict']} |")
    lines += ["", "| comparison | over the seeds | mean of the per-seed differences [-] (95 % "
              "t-interval) | lower in | signed-rank p | sign test p | p, Holm | detectable at "
              "80 % | verdict |", "|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for name, t in seeds.items():
        mean = {"difference": t["mean"], "ci": t["ci"]}
        lines.append(
            f"| {name} | {t['n']} seeds | {_ci(mean)} | {t['negative']} of {t['n']} | "
            f"{_fmt(t['p'], 3)} | {_fmt(t['sign_p'], 3)} | {_fmt(t['p_adjusted'], 3)} | "
            f"{_fmt(t['detectable'], 3)} | {t['verdict']} |"
        )
    lines.append(f"(p adjusted: {next(iter(seeds.values()))['family']})" if seeds else "")
    sens = results.get("sensitivity")
    if sens:
        lines += ["", "| gene | unit | best | held-out objective at each point [-] | range [-] |",
                  "|---|---|---|---|---|"]  # fmt: skip
        for row in sens["rows"]:
            cells = ", ".join(
                f"{_fmt(p['value'], 3)}: {_fmt(p['mean'])}" + (" (fails)" if p["failures"] else "")
                for p in row["points"]
            )
            best = _fmt(row["best"], 4) + ("" if row["active"] else " (no effect)")
            lines.append(f"| {row['gene']} | {row['unit']} | {best} | {cells} | "
                         f"{_fmt(row['range'])} |")  # fmt: skip
    return "\n".join(lines)


def strict(value: Any) -> Any:
    """``value`` with every non-finite float as ``None`` (strict JSON)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [strict(v) for v in value]
    return value


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    for key, value in DEFAULTS.items():
        parser.add_argument(f"--{key.replace('_', '-')}", type=int, default=value)
    parser.add_argument("--steps", type=int, default=0, help="episode steps (0 = the spec's)")
    parser.add_argument("--quick", action="store_true", help="a tiny smoke run")
    parser.add_argument("--out", type=Path, help="write the JSON result here")
    parser.add_argument("--runs-dir", type=Path, help="keep the runs here (resumable)")
    parser.add_argument("--summary", type=Path, help="print the tables of a saved result")
    args = parser.parse_args()
    if args.quick:
        for key, value in QUICK.items():
            setattr(args, key, value)
    return args


def main() -> None:
    args = parse_args()
    if args.summary:
        print(summary_tables(json.loads(args.summary.read_text())))
        return
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        runs = args.runs_dir or Path(tmp)
        results = study(args, runs)
    results["wall_time_s"] = round(time.perf_counter() - start, 1)
    text = json.dumps(strict(results), indent=1, default=str, allow_nan=False)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
    print(summary_tables(json.loads(text)))
    print(f"wall time {results['wall_time_s']} s")


if __name__ == "__main__":
    main()
