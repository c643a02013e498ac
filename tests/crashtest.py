"""Crash test: SIGKILL ``roachevo run`` at random moments, resume each time, compare.

Runs a small experiment once uninterrupted, then again while killing the process (SIGKILL)
at ``--kills`` random moments, resuming after each kill; the final database must equal the
uninterrupted run's row for row. The kill moments come from ``--seed``. Usable on its own::

    python tests/crashtest.py --kills 20

The test suite (tests/test_faults.py) kills at named points instead (``tests/killpoint.py``,
its ``Launcher.kill_chain``): the same places every time, each one once, without random sleeps.
"""

from __future__ import annotations

import argparse
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "examples" / "quickstart.yaml"
SMALL = [
    "--set",
    "evolution.generations=6",
    "--set",
    "optimiser.population=4",
    "--set",
    "optimiser.iterations=2",
    "--set",
    "episode.steps=200",
]


def _cli(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "roachevo", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )


def _rows(run_dir: Path) -> list[tuple]:
    from roachevo.store import RunDir

    with RunDir.open(run_dir).database(readonly=True) as db:
        return db.dump_rows()


def crash_test(
    kills: int,
    seed: int = 0,
    workdir: Path | None = None,
    spec: Path = SPEC,
    settings: list[str] | None = None,
) -> tuple[int, int]:
    """Kill and resume ``kills`` times; returns (kills that landed, resumes). Raises on a diff.
    ``settings`` (``--set`` arguments) default to :data:`SMALL`; the spec must not rename."""
    rng = random.Random(seed)
    base = Path(workdir or tempfile.mkdtemp(prefix="roachevo-crash-"))
    small = SMALL if settings is None else settings
    name = spec.stem
    reference = _cli("run", str(spec), "--runs-dir", str(base / "ref"), *small)
    start = time.perf_counter()
    _, err = reference.communicate()
    full = time.perf_counter() - start
    assert reference.returncode == 0, err
    run_dir = base / "crash" / name
    landed = resumes = 0
    proc = _cli("run", str(spec), "--runs-dir", str(base / "crash"), *small)
    for _ in range(kills):
        time.sleep(rng.uniform(0.0, full))
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
            landed += 1
        proc.wait()
        if not (run_dir / "manifest.json").exists():  # killed before the run dir existed
            proc = _cli("run", str(spec), "--runs-dir", str(base / "crash"), *small)
            continue
        proc = _cli("resume", str(run_dir))
        resumes += 1
    _, err = proc.communicate()
    assert proc.returncode == 0, err
    if _rows(run_dir) != _rows(base / "ref" / name):
        raise AssertionError(f"database differs from the uninterrupted run ({base})")
    return landed, resumes


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kills", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    landed, resumes = crash_test(args.kills, args.seed)
    print(f"{landed} kills landed, {resumes} resumes: database equal to the uninterrupted run")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
