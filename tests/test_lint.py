"""ruff and mypy are part of the suite, so CI fails when either is unhappy."""

from __future__ import annotations

import shutil
import subprocess
import sys

import pytest

from .conftest import ROOT

TREES = [name for name in ("roachevo", "tests", "bench") if (ROOT / name).is_dir()]


def _run(*cmd: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)


@pytest.mark.slow
def test_ruff_check_and_format() -> None:
    ruff = shutil.which("ruff")
    assert ruff, "ruff is part of the [test] extra"
    check = _run(ruff, "check", *TREES)
    assert check.returncode == 0, check.stdout + check.stderr
    fmt = _run(ruff, "format", "--check", *TREES)
    assert fmt.returncode == 0, fmt.stdout + fmt.stderr


@pytest.mark.slow
def test_mypy_is_clean() -> None:
    result = _run(sys.executable, "-m", "mypy")
    assert result.returncode == 0, result.stdout + result.stderr
