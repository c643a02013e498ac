"""Benchmark: noise-aware search against plain search, and racing against fixed validation,
at equal CPU time (issue 26).

Every arm runs on the robust examples (varied conditions, common random numbers,
``evaluation.episodes`` per design) from the same seeds, in this process on the serial
backend, one run at a time, so a run's CPU time is this process's ``time.process_time``:

* ``hill_climb`` and ``cmaes`` with ``optimiser.noise_handling`` off and on (``tpe`` and
  ``gp`` too when their ``noise_handling`` exists), and ``reinforce`` with its ``baseline``
  off (Eq. 3.6 literally) and on (:data:`OPTION`). The arms of a pair spend the same
  evaluations (``population`` counts re-evaluations), so they meet at about equal CPU; each
  run's CPU seconds are printed and the pair's ratio with them.
* Racing: each plain run's ``top_k`` finalists are validated again with
  ``validation.racing`` (``roachevo.evolve.validation.validate(..., racing=True)``) on the
  same held-out episodes as its fixed validation; the episodes and CPU seconds each spends,
  and whether they reach the same verdicts against the standard leg.

Statistics follow the design (``roachevo.paired``): an arm against its pair is compared on the
validated best's held-out objective, paired by seed (the arms of a seed share their start and
their held-out episodes), exact signed-rank test and t-interval; the pairs of a scenario are
one Holm family. Run from the repository root::

    OMP_NUM_THREADS=1 nohup python bench/noise_aware.py --out docs/data/noise_aware.json &
    python bench/noise_aware.py --summary docs/data/noise_aware.json
    python bench/noise_aware.py --quick            # smoke test, seconds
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

SCENARIOS = {"flat": "robust-flat-straight.yaml", "hills": "robust-hilly-straight.yaml"}
PAIRS = ("hill_climb", "cmaes", "tpe", "gp", "reinforce")  # each: the option off, on
# the option that makes each method noise-aware; REINFORCE's is its baseline: under common
# random numbers every design of an iteration meets the same episodes, so the population's mean
# return is a per-episode baseline (Williams 1992) that removes the episodes' shared luck
OPTION = {k: "noise_handling" for k in PAIRS} | {"reinforce": "baseline"}
# episodes per design where a method needs more (pruning needs 4 paired episodes before it can
# stop a design, and at least one left to save: roachevo.optim.pruning); both arms of the pair
EPISODES = {"tpe": 6, "gp": 6}
# 8 seeds: a scenario's 4 pairs are one Holm family, and with n seeds the exact signed-rank
# test reaches at best 2 / 2^n, so 4 x 2 / 2^n < 0.05 needs n >= 8 (6 seeds: at best 0.125)
DEFAULTS: dict[str, Any] = {
    "seeds": 8,
    "generations": 4,
    "population": 8,
    "iterations": 4,
    "episodes": 4,
    "top_k": 5,
    "validation_episodes": 32,
    "scenarios": sorted(SCENARIOS),
    "optimisers": ["hill_climb", "cmaes", "tpe", "reinforce"],
}
QUICK = {
    **DEFAULTS,
    "seeds": 2,
    "generations": 1,
    "population": 5,
    "iterations": 1,
    "episodes": 2,
    "top_k": 2,
    "validation_episodes": 8,
    "scenarios": ["flat"],
    "optimisers": ["hill_climb", "cmaes"],
}


def supports_noise_handling(kind: str) -> bool:
    """Whether this roachevo's ``optimiser.noise_handling`` exists for ``kind``."""
    from roachevo.spec import run as options

    model = {
        "hill_climb": options.HillClimbOptions,
        "cmaes": options.CmaesOptions,
        "tpe": options.TpeOptions,
        "gp": options.GpOptions,
        "reinforce": options.ReinforceOptions,
    }[kind]
    return OPTION[kind] in model.model_fields


def overrides(kind: str, noise: bool, seed: int, a: argparse.Namespace) -> list[str]:
    return [
        f"seed={seed}",
        f"evolution.generations={a.generations}",
        f"optimiser={{kind: {kind}, population: {a.population}, iterations: {a.iterations}"
        + (f", {OPTION[kind]}: true}}" if noise else "}"),
        f"evaluation.episodes={max(a.episodes, EPISODES.get(kind, 0))}",
        "evaluation.backend=serial",
        f"validation.episodes={a.validation_episodes}",
        f"validation.top_k={a.top_k}",
    ]


def run_arm(scenario: str, kind: str, noise: bool, seed: int, a: argparse.Namespace, runs: Path):
    """One search + fixed validation, and its CPU seconds (reused when already finished)."""
    name = f"{scenario}-{kind}{'-noise' if noise else ''}-s{seed}"
    cpu_file = runs / f"{name}.cpu"
    if is_run_dir(runs / name) and cpu_file.is_file():
        return RunDir.open(runs / name), float(cpu_file.read_text())
    if is_run_dir(runs / name):
        raise SystemExit(f"{runs / name} did not finish; remove it or pick --runs-dir")
    spec_file = ROOT / "examples" / SCENARIOS[scenario]
    loaded = load_spec(spec_file, overrides=[f"name={name}", *overrides(kind, noise, seed, a)])
    start = time.process_time()
    outcome = start_run(loaded, runs, 1, QuietDisplay(), ["bench/noise_aware.py"])
    cpu = time.process_time() - start
    if outcome.status != "finished":
        raise SystemExit(f"{name}: {outcome.message}")
    cpu_file.write_text(f"{cpu:.3f}\n")
    return outcome.run, cpu


def _validated(validation: dict[str, Any]) -> dict[str, Any]:
    designs, best = validation.get("designs", []), validation.get("best")
    picked = designs[best] if best is not None else {}
    return {
        "objective": picked.get("objective"),
        "failures": picked.get("failures"),
        "verdicts": [(d.get("vs_standard") or {}).get("verdict") for d in designs[:-1]],
        "evaluated_episodes": validation.get("evaluated_episodes"),
        "fixed_episodes": validation.get("fixed_episodes", validation.get("evaluated_episodes")),
    }


def validations(run: RunDir) -> dict[str, Any]:
    """The run's finalists validated again, fixed and raced, on its held-out episodes, each
    with the CPU seconds it took (the same designs, episodes and process)."""
    from roachevo.backends.registry import make_backend
    from roachevo.evolve.candidates import distinct_best
    from roachevo.evolve.validation import validate
    from roachevo.store import unpruned

    spec = run.loaded_spec().spec
    with run.database(readonly=True) as db:
        searched = unpruned(db.evaluations(role="search"), spec.evaluation.episodes)
    rows = [(r.design, r.objective, r.generation) for r in searched]
    candidates = distinct_best(rows, spec.validation.top_k)
    out = {}
    with make_backend(spec, 1) as backend:
        for label, racing in (("fixed", False), ("racing", True)):
            start = time.process_time()
            result = validate(spec, backend, candidates, racing=racing)
            out[label] = {**_validated(result), "cpu_s": round(time.process_time() - start, 2)}
    return out


def record(run: RunDir, cpu: float) -> dict[str, Any]:
    with run.database(readonly=True) as db:
        rows = db.evaluations(role="search")
    return {
        "seed": run.loaded_spec().spec.seed,
        "cpu_s": round(cpu, 2),
        "evaluations": len(rows),
        "episodes": sum(len(r.seeds) for r in rows),
        "search_objective": min((r.objective for r in rows), default=math.inf),
        "validated": _validated(run.load_validation() or {}),
    }


# -- statistics and tables ---------------------------------------------------------------------


def pair_tests(results: dict[str, Any]) -> dict[str, Any]:
    """Per scenario: each optimiser's noise-aware arm against its plain arm, paired by seed on
    the validated best's held-out objective, Holm over the scenario's pairs; the CPU ratio."""
    import numpy as np

    from roachevo.paired import ALPHA, holm, paired_seeds, verdict

    out: dict[str, Any] = {}
    for scenario, arms in results["runs"].items():
        tests = {}
        for kind in PAIRS:
            plain, noisy = arms.get(kind), arms.get(f"{kind}+noise")
            if not plain or not noisy:
                continue
            seeds = sorted(set(plain) & set(noisy), key=int)
            a = [_objective(noisy[s]) for s in seeds]
            b = [_objective(plain[s]) for s in seeds]
            result = paired_seeds(a, b)
            cpu = sum(noisy[s]["cpu_s"] for s in seeds) / sum(plain[s]["cpu_s"] for s in seeds)
            reference = float(np.mean([v for v in b if math.isfinite(v)]))
            tests[kind] = {**result.as_dict(), "cpu_ratio": cpu, "_r": result}
            tests[kind]["reference"] = reference
        family = f"Holm over the {len(tests)} pairs of {scenario}"
        for t, adjusted in zip(tests.values(), holm([t["p"] for t in tests.values()]), strict=True):
            t["p_adjusted"], t["family"] = adjusted, family
            result = t.pop("_r")
            # Holm's first step is m x p: a family the seeds cannot pass decides nothing
            reachable = result.min_p is not None and result.min_p * len(tests) < ALPHA
            t["verdict"] = (
                verdict(result, adjusted, reference=t["reference"])
                if reachable
                else "too few seeds to tell"
            )
        out[scenario] = tests
    return out


def _objective(entry: dict[str, Any]) -> float:
    value = entry["validated"]["objective"]
    return math.inf if value is None else float(value)


def racing_summary(results: dict[str, Any]) -> dict[str, Any]:
    """Per scenario: racing's episodes and CPU against fixed validation's, and how many of the
    finalists' verdicts against the standard leg agree."""
    out: dict[str, Any] = {}
    for scenario, by_run in results.get("validations", {}).items():
        fixed = [v["fixed"] for v in by_run.values()]
        race = [v["racing"] for v in by_run.values()]
        pairs = [
            (f, r)
            for a, b in zip(fixed, race, strict=True)
            for f, r in zip(a["verdicts"], b["verdicts"], strict=True)
        ]
        out[scenario] = {
            "runs": len(fixed),
            "episodes": [
                sum(r["evaluated_episodes"] for r in race),
                sum(f["evaluated_episodes"] for f in fixed),
            ],
            "cpu_s": [sum(r["cpu_s"] for r in race), sum(f["cpu_s"] for f in fixed)],
            "verdicts_agree": [sum(f == r for f, r in pairs), len(pairs)],
            "disagreements": sorted({f"{f} -> {r}" for f, r in pairs if f != r}),
        }
    return out


def tables(results: dict[str, Any]) -> str:
    lines = ["noise-aware against plain search (validated best, paired by seed):"]
    for scenario, tests in results["tests"].items():
        for kind, t in tests.items():
            ci = t["ci"]
            interval = "-" if not ci else f"[{ci[0]:+.4f}, {ci[1]:+.4f}]"
            lines.append(
                f"  {scenario:5} {kind:10} on - off = {t['mean']:+.4f} {interval} over {t['n']} "
                f"seeds, signed-rank p {t['p']}, Holm {t['p_adjusted']}: {t['verdict']}; "
                f"CPU on / off {t['cpu_ratio']:.2f}x"
            )
    lines.append("racing against fixed validation (the plain runs' finalists):")
    for scenario, r in results["racing"].items():
        e, c, agree = r["episodes"], r["cpu_s"], r["verdicts_agree"]
        lines.append(
            f"  {scenario:5} {e[0]} of {e[1]} episodes ({e[0] / max(e[1], 1):.2f}x), CPU "
            f"{c[0]:.0f} of {c[1]:.0f} s ({c[0] / max(c[1], 1e-9):.2f}x), verdicts agree "
            f"{agree[0]} of {agree[1]}"
            + (f" ({', '.join(r['disagreements'])})" if r["disagreements"] else "")
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", help="write the compact result (JSON) here")
    parser.add_argument("--runs-dir", help="keep (and reuse) the runs here")
    parser.add_argument("--summary", metavar="JSON", help="only print the tables of a result")
    parser.add_argument("--quick", action="store_true", help="a smoke test, seconds")
    for key, value in DEFAULTS.items():
        if isinstance(value, int):
            parser.add_argument(f"--{key.replace('_', '-')}", type=int, default=None)
    parser.add_argument("--scenarios", nargs="+", choices=sorted(SCENARIOS), default=None)
    parser.add_argument("--optimisers", nargs="+", choices=PAIRS, default=None)
    a = parser.parse_args(argv)
    if a.summary:
        results = json.loads(Path(a.summary).read_text())
        results["tests"], results["racing"] = pair_tests(results), racing_summary(results)
        print(tables(results))
        return 0
    base = QUICK if a.quick else DEFAULTS
    for key, value in base.items():
        if getattr(a, key, None) is None:
            setattr(a, key, value)
    kinds = [k for k in a.optimisers if supports_noise_handling(k)]
    with tempfile.TemporaryDirectory() as tmp:
        runs = Path(a.runs_dir) if a.runs_dir else Path(tmp)
        runs.mkdir(parents=True, exist_ok=True)
        results: dict[str, Any] = {
            "budget": {k: getattr(a, k) for k in DEFAULTS},
            "runs": {},
            "validations": {},
        }
        results["budget"]["optimisers"] = kinds
        for scenario in a.scenarios:
            arms = results["runs"].setdefault(scenario, {})
            checks = results["validations"].setdefault(scenario, {})
            for seed in range(a.seeds):
                for kind in kinds:
                    for noise in (False, True):
                        run, cpu = run_arm(scenario, kind, noise, seed, a, runs)
                        label = f"{kind}+noise" if noise else kind
                        arms.setdefault(label, {})[str(seed)] = record(run, cpu)
                        if not noise:
                            checks[f"{kind}-s{seed}"] = validations(run)
    results["tests"], results["racing"] = pair_tests(results), racing_summary(results)
    print(tables(results))
    if a.out:
        from roachevo.stats import json_ready

        Path(a.out).write_text(json.dumps(json_ready(results), indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
