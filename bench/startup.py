"""Benchmark: start-up latency and memory of the CLI and of the heavy imports.

Each case is a fresh Python process, timed from outside (interpreter start-up included) and
repeated ``--repeats`` times; it prints the best wall time, the time over a bare interpreter
(``python -c pass``, measured in the same run: the baseline) and the process's own peak
resident memory (``os.wait4``'s ``ru_maxrss`` of that one child). The cases: the bare
interpreter, ``roachevo --version``, ``roachevo --help``, the run command's own imports
(``roachevo.runs.runner``; ``roachevo.cli.runner`` before it moved), the dm-control task,
torch (REINFORCE and actor-critic) and cma
(CMA-ES only). ``--importtime MODULE`` also prints the heaviest top-level packages that
importing MODULE pulls in, from ``python -X importtime``. ``--root DIR`` measures another
checkout of roachevo instead of this one (an older commit, for a before/after). Run from the
repository root::

    python bench/startup.py [--repeats 5] [--importtime roachevo.runs.runner] [--root DIR]
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = {
    "python -c pass (baseline)": ["-c", "pass"],
    "roachevo --version": ["-m", "roachevo", "--version"],
    "roachevo --help": ["-m", "roachevo", "--help"],
    "import roachevo.runs.runner": [
        "-c",
        "try:\n import roachevo.runs.runner\n"
        "except ModuleNotFoundError:\n import roachevo.cli.runner",
    ],
    "import roachevo.sim.task": ["-c", "import roachevo.sim.task"],
    "import torch": ["-c", "import torch"],
    "import cma": ["-c", "import cma"],
}
IMPORTTIME = re.compile(r"import time:\s+(\d+) \|\s+(\d+) \|( *)(\S+)")


def _env(root: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(root)}


def one(args: list[str], root: Path = ROOT) -> tuple[float, float]:
    """Wall time [s] and peak resident memory [MiB] of ``python ARGS`` in a fresh process
    that imports roachevo from ``root``."""
    start = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, *args],
        cwd=root,
        env=_env(root),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode() if proc.stderr else ""
    if proc.returncode != 0:
        raise SystemExit(f"python {' '.join(args)} failed:\n{err[-2000:]}")
    return wall, usage.ru_maxrss / 1024


def heaviest_imports(module: str, top: int = 8, root: Path = ROOT) -> list[tuple[str, float]]:
    """``module`` itself and the ``top`` top-level packages with the largest cumulative
    import time [s] (a package imported inside another counts in both)."""
    proc = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", f"import {module}"],
        cwd=root,
        env=_env(root),
        capture_output=True,
        text=True,
        check=True,
    )
    cumulative: dict[str, float] = {}
    for line in proc.stderr.splitlines():
        match = IMPORTTIME.match(line)
        name = match.group(4) if match else ""
        if name == module or ("." not in name and name not in ("site", "") and name[0] != "_"):
            cumulative[name] = max(cumulative.get(name, 0.0), int(match.group(2)) / 1e6)
    return sorted(cumulative.items(), key=lambda item: -item[1])[: top + 1]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="best of N fresh processes")
    parser.add_argument("--importtime", metavar="MODULE", help="also break MODULE's imports down")
    parser.add_argument("--root", type=Path, default=ROOT, help="the roachevo checkout to time")
    args = parser.parse_args()
    root = args.root.resolve()
    print(f"roachevo from {root}")
    print(f"{'case':28} {'wall [s]':>8} {'over baseline [s]':>17} {'peak MiB':>8}")
    baseline = None
    for label, case in CASES.items():
        runs = [one(case, root) for _ in range(args.repeats)]
        wall, mib = min(r[0] for r in runs), max(r[1] for r in runs)
        baseline = wall if baseline is None else baseline
        print(f"{label:28} {wall:>8.2f} {wall - baseline:>17.2f} {mib:>8.0f}")
    if args.importtime:
        print(f"\nheaviest top-level imports of {args.importtime} (cumulative, -X importtime):")
        for name, seconds in heaviest_imports(args.importtime, root=root):
            print(f"  {name:28} {seconds:>6.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
