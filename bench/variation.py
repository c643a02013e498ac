"""Benchmark: the whole-run rate with varied conditions against a nominal run, same machine.

Goal (issue [6/10]): with ``conditions`` the whole-run rate in episodes per second stays within
10 % of a nominal run's. For each terrain it runs ``roachevo run`` twice in fresh processes with
the same budget and workers: the thesis example (nothing varies) and the robust example (a new
hill map, friction, payload, motor torque, start pose and sensor noise every episode, 4
episodes per design, paired), both with validation off, so only search episodes are timed.
Both search with ``random``, whose designs do not depend on the scores, so both runs simulate
the same designs.
Episodes are counted from each run's ``run.sqlite`` (episodes table). It prints episodes per
second and the ratio robust / nominal. Run from the repository root::

    python bench/variation.py                    # flat and hills, 3 generations, 2 workers
    python bench/variation.py --generations 1 --terrain flat
    python bench/variation.py --generations 1 --terrain flat --population 2 --iterations 1
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAIRS = {
    "flat": ("flat-straight.yaml", "robust-flat-straight.yaml"),
    "hills": ("hilly-straight.yaml", "robust-hilly-straight.yaml"),
}


def timed_run(
    spec: str,
    generations: int,
    workers: int,
    episodes: int,
    population: int = 8,
    iterations: int = 4,
) -> dict[str, float]:
    """Run ``examples/spec`` in a fresh process; wall time [s] and episodes simulated."""
    overrides = [
        f"evolution.generations={generations}",
        f"evaluation.episodes={episodes}",
        "validation.episodes=0",
        "evaluation.backend=process",
        f"optimiser={{kind: random, population: {population}, iterations: {iterations}}}",
    ]
    with tempfile.TemporaryDirectory() as runs:
        cmd = [sys.executable, "-m", "roachevo", "run", str(ROOT / "examples" / spec)]
        cmd += ["--runs-dir", runs, "--workers", str(workers), "--json", "--name", "bench"]
        cmd += [arg for o in overrides for arg in ("--set", o)]
        start = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        wall = time.perf_counter() - start
        if proc.returncode != 0:
            raise SystemExit(f"{spec}: run failed:\n{proc.stderr[-2000:]}")
        json.loads(proc.stdout)
        with sqlite3.connect(Path(runs) / "bench" / "run.sqlite") as conn:
            count = conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
    return {"wall": wall, "episodes": float(count), "rate": count / wall}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--generations", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--terrain", choices=sorted(PAIRS), nargs="+", default=sorted(PAIRS))
    parser.add_argument("--population", type=int, default=8, help="designs per iteration")
    parser.add_argument("--iterations", type=int, default=4, help="iterations per generation")
    args = parser.parse_args()
    print(f"{'terrain':8} {'run':8} {'episodes':>9} {'wall s':>8} {'episodes/s':>11}")
    for terrain in args.terrain:
        nominal_spec, robust_spec = PAIRS[terrain]
        budget = (args.generations, args.workers, 4, args.population, args.iterations)
        nominal = timed_run(nominal_spec, *budget)
        robust = timed_run(robust_spec, *budget)
        for label, r in (("nominal", nominal), ("robust", robust)):
            print(f"{terrain:8} {label:8} {r['episodes']:9.0f} {r['wall']:8.1f} {r['rate']:11.1f}")
        print(
            f"{terrain:8} ratio robust / nominal episodes per second: "
            f"{robust['rate'] / nominal['rate']:.2f}x (goal >= 0.90x)"
        )


if __name__ == "__main__":
    main()
