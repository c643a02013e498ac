"""Benchmark: whole ``roachevo run`` invocations, serial vs 2 worker processes.

For each spec it runs ``roachevo run`` in a fresh process (all imports, worker start-up,
database and checkpoint writes included), once with the serial backend and once with the
process backend on 2 workers, and prints wall time, evaluations (episodes) per second, the
parallel speed-up (goal >= 1.7x on 2 cores), the peak resident memory of the main process,
and that of one evaluation worker. Run from the repository root::

    python bench/run.py                      # quickstart and flat-straight at G = 50
    python bench/run.py --quick              # quickstart only
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DRIVER = """
import json, resource, sys
from roachevo.cli.app import app
try:
    app(sys.argv[1:])
except SystemExit as exc:
    code = exc.code
self_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(json.dumps({"code": code, "self_kb": self_kb}), file=sys.stderr)
"""


def one_run(
    spec: Path, backend: str, workers: int, overrides: list[str] | None = None
) -> dict[str, float]:
    """Run a spec in a fresh process; return wall time, episodes, peak memory."""
    extra = [arg for o in overrides or [] for arg in ("--set", o)]
    with tempfile.TemporaryDirectory() as runs:
        cmd = [
            sys.executable,
            "-c",
            DRIVER,
            "run",
            str(spec),
            "--runs-dir",
            runs,
            "--json",
            "--set",
            f"evaluation.backend={backend}",
            "--workers",
            str(workers),
            *extra,
        ]
        start = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        wall = time.perf_counter() - start
        usage = json.loads(proc.stderr.strip().splitlines()[-1])
        if usage["code"] not in (0, None):
            raise SystemExit(f"run failed:\n{proc.stderr[-2000:]}")
        summary = json.loads(proc.stdout)
    generations = summary["generations_done"]
    # search evaluations + the standard leg every generation + the initial design once
    episodes = summary["evaluations"] + generations + 1
    return {
        "wall": wall,
        "episodes": episodes,
        "rate": episodes / wall,
        "main_mib": usage["self_kb"] / 1024,
    }


def _peak_kib() -> int:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def worker_peak_mib(spec: Path) -> float:
    """Peak memory of one evaluation worker after a few evaluations, reported by the worker
    itself (RUSAGE_CHILDREN would count the parent's pages in every fork+exec helper)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from roachevo.backends.process import _init_worker, _work
    from roachevo.design.io import design_from_source
    from roachevo.spec.loader import load_spec

    loaded = load_spec(spec).spec
    design = design_from_source(loaded, "standard")
    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(
        1, mp_context=ctx, initializer=_init_worker, initargs=(loaded.model_dump_json(),)
    ) as pool:
        for seed in range(5):
            pool.submit(_work, design, (seed,)).result()
        return pool.submit(_peak_kib).result() / 1024


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="quickstart only")
    args = parser.parse_args()
    specs = [ROOT / "examples" / "quickstart.yaml"]
    if not args.quick:
        specs.append(ROOT / "examples" / "flat-straight.yaml")
    print(
        f"{'spec':16} {'backend':9} {'wall [s]':>9} {'episodes':>8} {'ep/s':>7} "
        f"{'speed-up':>8} {'peak MiB':>9}"
    )
    for spec in specs:
        serial = one_run(spec, "serial", 1)
        parallel = one_run(spec, "process", 2)
        for label, r in (("serial", serial), ("process:2", parallel)):
            speedup = serial["wall"] / r["wall"]
            print(
                f"{spec.stem:16} {label:9} {r['wall']:>9.1f} {r['episodes']:>8.0f} "
                f"{r['rate']:>7.1f} {speedup:>7.2f}x {r['main_mib']:>9.0f}"
            )
    print(f"peak memory of one evaluation worker: {worker_peak_mib(specs[-1]):.0f} MiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
