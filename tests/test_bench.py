"""The benchmarks run and print what docs/performance.md and docs/simulation.md quote.

Their numbers are not checked here (speed is a benchmark's business, not a test's); what is
checked is that each script runs on a small budget and prints its table with sane values.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest

from .conftest import ROOT

pytestmark = pytest.mark.slow


def _bench(*args: str) -> str:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MUJOCO_GL": "egl"}
    result = subprocess.run(
        [sys.executable, str(ROOT / "bench" / args[0]), *args[1:]],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout


def test_timestep_study_compares_each_step_with_the_finest() -> None:
    out = _bench("timestep.py", "--designs", "8", "--substeps", "1", "2", "--spec", "quickstart")
    assert "reference = 1.5 ms x 2" in out
    rows = [line.split() for line in out.splitlines() if re.match(r"\s+\d+\.\d+ ms ", line)]
    assert [row[0] for row in rows] == ["3.00", "1.50"]
    # columns: step, "ms", ms/episode, failed, fail agree, spearman, top-5, |d obj|, speed, ...
    assert rows[1][4:8] == ["1.00", "1.00", "5", "0.0%"]  # the reference against itself
    for row in rows:
        assert float(row[2]) > 0.0
        assert 0.0 <= float(row[3]) <= 1.0
        assert 0.1 < float(row[8]) < 0.4  # the standard leg walks [m/s]


def test_evaluate_bench_prints_ratios_and_the_ceiling() -> None:
    out = _bench("evaluate.py", "--designs", "1", "--repeats", "1", "--substeps", "1")
    assert "physics step 3 ms x 1 per 3 ms control step" in out
    rows = [line.split() for line in out.splitlines() if line.startswith(("flat", "hills"))]
    assert [" ".join(r[:2]) for r in rows] == ["flat 1", "flat 2", "hills 1", "hills 2"]
    for row in rows:
        floor, dm, roachevo = (float(v) for v in row[2:5])
        assert floor > 0 and dm > 0 and roachevo > 0
        vs_floor, vs_dm, ceiling = (float(v.rstrip("x")) for v in row[5:8])
        assert vs_floor == pytest.approx(roachevo / floor, rel=0.05, abs=0.006)
        assert vs_dm == pytest.approx(roachevo / dm, rel=0.05, abs=0.006)
        assert ceiling == pytest.approx(floor / dm, rel=0.05, abs=0.006)
