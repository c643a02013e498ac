"""Benchmark: whole ``roachevo run`` invocations, serial vs 2 worker processes, and start-up.

For each spec it runs ``roachevo run`` in a fresh process (all imports, worker start-up,
database and checkpoint writes included), once with the serial backend and once with the
process backend on 2 workers, and prints wall time, evaluations (episodes) per second, the
parallel speed-up (goal >= 1.7x on 2 cores), the time to the first finished evaluations, the
peak resident memory of the main process, and that of one evaluation worker.

"first [s]" is the time from just before the process is started to the moment the run's first
batch of evaluations is handed to its database (the loop's first ``EvaluationsDone`` event:
iteration 0's designs, the standard leg and the initial design, all simulated). The start-up
section measures it for one method without torch (hill climbing) and one with it (REINFORCE)
on flat-straight, 2 workers, best of ``--repeats`` (goals: 1.0 s and 2.5 s). Run from the
repository root::

    python bench/run.py                      # start-up, quickstart, flat-straight at G = 50
    python bench/run.py --quick              # start-up and quickstart only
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
import json, resource, sys, time
from roachevo.cli.app import app
from roachevo.evolve.events import EvaluationsDone
from roachevo.runs import runner
first = []
store = runner.StoreWriter.__call__
def timed(self, event):
    if isinstance(event, EvaluationsDone) and not first:
        first.append(time.time())
    return store(self, event)
runner.StoreWriter.__call__ = timed
code = 0
try:
    app(sys.argv[2:])
except SystemExit as exc:
    code = exc.code
self_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
t0 = float(sys.argv[1])
out = {"code": code, "self_kb": self_kb, "first": first[0] - t0 if first else None}
print(json.dumps(out), file=sys.stderr)
"""


def one_run(
    spec: Path,
    backend: str,
    workers: int,
    overrides: list[str] | None = None,
    keep: Path | None = None,
) -> dict:
    """Run a spec in a fresh process; return wall time, episodes, time to the first finished
    evaluations, peak memory and the run's name (in ``keep``, if given, else deleted)."""
    extra = [arg for o in overrides or [] for arg in ("--set", o)]
    with tempfile.TemporaryDirectory() as scratch:
        runs = str(keep or scratch)
        start_time = time.time()
        cmd = [
            sys.executable,
            "-c",
            DRIVER,
            str(start_time),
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
        "first": usage["first"],
        "name": summary["run_dir"].rsplit("/", 1)[-1],
    }


def import_floor(module: str, repeats: int) -> float:
    """Best wall time [s] of ``python -c "import MODULE"`` in a fresh process: what a worker
    (``roachevo.backends.process``) or the CLI (``roachevo.cli.app``) pays before any work."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", f"import {module}"], check=True)
        best = min(best, time.perf_counter() - start)
    return best


def startup(repeats: int) -> None:
    """Time to the first finished evaluations, without torch and with it (best of N), and,
    measured in the same run, the import floors that bound it on this machine."""
    spec = ROOT / "examples" / "flat-straight.yaml"
    print(f"{'start-up (flat-straight, 2 workers)':38} {'first [s]':>9} {'goal [s]':>8}")
    for kind, goal in (("hill_climb", 1.0), ("reinforce", 2.5)):
        sets = ["evolution.generations=1", f"optimiser.kind={kind}", "validation.episodes=0"]
        best = min(one_run(spec, "process", 2, sets)["first"] for _ in range(repeats))
        print(f"{kind:38} {best:>9.2f} {goal:>8.1f}")
    for module in ("roachevo.cli.app", "roachevo.backends.process", "torch"):
        print(f"{'  floor: python -c import ' + module:38} {import_floor(module, repeats):>9.2f}")


def _peak_kib() -> int:
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def worker_peak_mib(spec: Path) -> float:
    """Peak memory of one evaluation worker after a few evaluations, reported by the worker
    itself (RUSAGE_CHILDREN would count the parent's pages in every fork+exec helper)."""
    from roachevo.backends.process import ProcessBackend
    from roachevo.design.io import design_from_source
    from roachevo.spec.loader import load_spec

    loaded = load_spec(spec).spec
    design = design_from_source(loaded, "standard")
    with ProcessBackend(loaded, 1) as backend:
        backend.run_episodes([(design, seed) for seed in range(5)])
        return backend._executor().submit(_peak_kib).result() / 1024


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="start-up and quickstart only")
    parser.add_argument("--repeats", type=int, default=3, help="best of N start-up timings")
    args = parser.parse_args()
    startup(args.repeats)
    specs = [ROOT / "examples" / "quickstart.yaml"]
    if not args.quick:
        specs.append(ROOT / "examples" / "flat-straight.yaml")
    print(
        f"{'spec':16} {'backend':9} {'wall [s]':>9} {'episodes':>8} {'ep/s':>7} "
        f"{'speed-up':>8} {'first [s]':>9} {'peak MiB':>9}"
    )
    for spec in specs:
        serial = one_run(spec, "serial", 1)
        parallel = one_run(spec, "process", 2)
        for label, r in (("serial", serial), ("process:2", parallel)):
            speedup = serial["wall"] / r["wall"]
            print(
                f"{spec.stem:16} {label:9} {r['wall']:>9.1f} {r['episodes']:>8.0f} "
                f"{r['rate']:>7.1f} {speedup:>7.2f}x {r['first']:>9.2f} {r['main_mib']:>9.0f}"
            )
    print(f"peak memory of one evaluation worker: {worker_peak_mib(specs[-1]):.0f} MiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
