"""Shared fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest

from roachevo.store import RunDir

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.yaml"))


@pytest.fixture
def write(tmp_path: Path):
    """Write text to a file in a temporary directory and return its path."""

    def _write(text: str | bytes, name: str = "spec.yaml") -> Path:
        path = tmp_path / name
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text, encoding="utf-8")
        return path

    return _write


def run_rows(run_dir: Path) -> list[tuple]:
    """Every row of a run's database (checksums included), for row-for-row comparisons."""
    with RunDir.open(run_dir).database(readonly=True) as db:
        return db.dump_rows()
