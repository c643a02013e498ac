"""Study: do designs found on one fixed episode hold up on varied, held-out conditions?

For each terrain (flat, hills) and each seed it runs two searches at the same budget:

* ``nominal``: the thesis example (``examples/hilly-straight.yaml`` ...), where every episode is
  the same episode;
* ``robust``: the robust example (``examples/robust-hilly-straight.yaml`` ...), where every
  episode meets other hills, friction, payload, motor torque, start pose and sensor noise, 4
  episodes per design, paired between designs.

Then the ``top_k`` distinct best designs of *every* run and the standard leg are validated on the
same held-out episodes of the robust example (``roachevo.evolve.validation``: seeds disjoint from
every search, paired). It reports, per run: the validated best against the standard leg (paired
difference, 95 % CI, p, verdict), the search's own best (rank 1 by search objective) against the
standard, and the Spearman rank correlation between search objective and validated objective
over the top_k designs. The compact result goes to ``--out`` (JSON); docs/variation.md quotes
it. Run from the repository root (about 30 minutes on 2 cores at the defaults)::

    python bench/variation_study.py --out docs/data/variation.json
    python bench/variation_study.py --generations 2 --seeds 1 --top-k 3 --episodes 4  # smoke
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from roachevo.backends.registry import make_backend  # noqa: E402
from roachevo.cli.runner import start_run  # noqa: E402
from roachevo.evolve.validation import distinct_best, validate  # noqa: E402
from roachevo.spec.loader import load_spec  # noqa: E402
from roachevo.store import RunDir  # noqa: E402

PAIRS = {
    "flat": ("flat-straight.yaml", "robust-flat-straight.yaml"),
    "hills": ("hilly-straight.yaml", "robust-hilly-straight.yaml"),
}


class _Quiet:
    """A display that shows nothing (the study prints its own progress)."""

    def __enter__(self) -> _Quiet:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def __call__(self, event: object) -> None:
        return None


def search(spec_file: str, seed: int, args: argparse.Namespace, runs: Path) -> RunDir:
    """One search run of an example at the study's budget, validation off."""
    overrides = [
        f"seed={seed}",
        f"name={Path(spec_file).stem}-s{seed}",
        f"evolution.generations={args.generations}",
        f"optimiser.population={args.population}",
        f"optimiser.iterations={args.iterations}",
        "validation.episodes=0",
    ]
    loaded = load_spec(ROOT / "examples" / spec_file, overrides=overrides)
    outcome = start_run(loaded, runs, args.workers, _Quiet(), ["variation_study"])
    if outcome.status != "finished":
        raise SystemExit(f"{spec_file} seed {seed}: {outcome.message}")
    return outcome.run


def spearman(a: list[float], b: list[float]) -> float | None:
    """Spearman's rank correlation (scipy), None for fewer than 3 pairs."""
    from scipy import stats

    if len(a) < 3:
        return None
    return float(stats.spearmanr(a, b).statistic)


def held_out(run: RunDir, robust_file: str, args: argparse.Namespace) -> dict[str, Any]:
    """Validate the run's top_k designs and the standard on the robust held-out episodes."""
    spec = load_spec(ROOT / "examples" / robust_file).spec
    with run.database(readonly=True) as db:
        rows = [(r.design, r.objective, r.generation) for r in db.evaluations(role="search")]
        standard = [r.objective for r in db.evaluations(role="standard")]
    candidates = distinct_best(rows, args.top_k)
    with make_backend(spec, args.workers) as backend:
        result = validate(spec, backend, candidates, args.episodes)
    designs = result["designs"]
    ranked = [d for d in designs[:-1] if d["objective"] is not None]
    search_best = designs[0]
    best = designs[result["best"]] if result["best"] is not None else None
    return {
        "run": run.name,
        "search_best": {
            "search_objective": search_best["search_objective"],
            "validated": search_best["objective"],
            "ci": search_best["ci"],
            "failures": search_best["failures"],
            "vs_standard": search_best["vs_standard"],
        },
        "validated_best": None
        if best is None
        else {
            "search_rank": designs.index(best) + 1,
            "validated": best["objective"],
            "ci": best["ci"],
            "vs_standard": best["vs_standard"],
        },
        "standard": {
            "search_objective": standard[-1] if standard else None,
            "validated": designs[-1]["objective"],
            "ci": designs[-1]["ci"],
        },
        "spearman_search_vs_validated": spearman(
            [d["search_objective"] for d in ranked], [d["objective"] for d in ranked]
        ),
        "failures_top_k": [d["failures"] for d in designs[:-1]],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--terrain", nargs="+", choices=sorted(PAIRS), default=sorted(PAIRS))
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--generations", type=int, default=15)
    parser.add_argument("--population", type=int, default=8)
    parser.add_argument("--iterations", type=int, default=4)
    parser.add_argument("--top-k", type=int, default=10)
    parser.add_argument("--episodes", type=int, default=32)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    results: dict[str, Any] = {"settings": {k: v for k, v in vars(args).items() if k != "out"}}
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        runs = Path(tmp)
        for terrain in args.terrain:
            nominal_file, robust_file = PAIRS[terrain]
            for kind, spec_file in (("nominal", nominal_file), ("robust", robust_file)):
                for seed in range(args.seeds):
                    run = search(spec_file, seed, args, runs)
                    entry = held_out(run, robust_file, args)
                    results.setdefault(terrain, {}).setdefault(kind, []).append(entry)
                    elapsed = time.perf_counter() - start
                    print(
                        f"{elapsed:7.0f} s  {terrain} {kind} seed {seed}: "
                        f"{json.dumps(entry['validated_best'])}",
                        flush=True,
                    )
    results["wall_time_s"] = round(time.perf_counter() - start, 1)
    text = json.dumps(results, indent=1, sort_keys=True)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
