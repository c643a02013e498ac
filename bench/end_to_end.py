"""Benchmark: a whole ``roachevo run`` against the C floor, measured in the same run.

1. The C-floor episode rate on 2 worker processes, exactly as ``bench/evaluate.py`` measures
   it (``mujoco.rollout`` replaying roachevo's own controls, compilation included).
2. The episode rate of whole ``roachevo run`` invocations on 2 workers (process backend), in a
   fresh process, everything included: imports, worker start-up, the optimiser, the database,
   checkpoints.

It prints both rates and their ratio for flat and hilly ground (goal: whole loop >= 0.6x the
C floor), plus the peak memory of the run's main process (goal for a 50-generation run:
under 1 GiB). Run from the repository root::

    python bench/end_to_end.py [--generations 10]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

import evaluate as floor  # noqa: E402
import run as whole  # noqa: E402

SPECS = {"flat": "flat-straight.yaml", "hills": "hilly-straight.yaml"}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--generations", type=int, default=10, help="generations per run")
    parser.add_argument("--designs", type=int, default=8, help="designs for the C floor")
    args = parser.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    ctx = multiprocessing.get_context("spawn")
    floor._prepare(args.designs)
    with floor.start_pool(ctx, args.designs) as pool:
        rates = {
            kind: max(floor.measure("c_floor", kind, args.designs, 2, pool) for _ in range(3))
            for kind in SPECS
        }
    print(
        f"{'scenario':8} {'C floor [ep/s]':>14} {'whole run [ep/s]':>16} {'ratio':>6} "
        f"{'wall [s]':>8} {'peak MiB':>8}"
    )
    for kind, name in SPECS.items():
        spec = ROOT / "examples" / name
        r = whole.one_run(spec, "process", 2, [f"evolution.generations={args.generations}"])
        print(
            f"{kind:8} {rates[kind]:>14.1f} {r['rate']:>16.1f} {r['rate'] / rates[kind]:>5.2f}x "
            f"{r['wall']:>8.1f} {r['main_mib']:>8.0f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
