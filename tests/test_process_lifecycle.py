"""Worker processes end with the run that started them, however it ends (Linux /proc)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from .conftest import ROOT

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs /proc"),
]


def _children(pid: int) -> set[int]:
    """PIDs whose parent is ``pid``."""
    out = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.add(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_workers_end_when_the_run_is_killed(tmp_path: Path, sig: signal.Signals) -> None:
    cmd = [sys.executable, "-m", "roachevo", "run", str(ROOT / "examples" / "quickstart.yaml")]
    cmd += ["--runs-dir", str(tmp_path), "--workers", "2", "--set", "evaluation.backend=process"]
    cmd += ["--set", "evolution.generations=1000"]
    run = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 120
        workers: set[int] = set()
        while len(workers) < 2 and time.monotonic() < deadline:  # pool up, tracker aside
            time.sleep(0.5)
            kids = _children(run.pid)
            workers = {p for p in kids if b"spawn_main" in Path(f"/proc/{p}/cmdline").read_bytes()}
        assert len(workers) == 2, "the pool never started"
        tracker = _children(run.pid) - workers
        os.kill(run.pid, sig)
        run.wait(timeout=30)
        deadline = time.monotonic() + 15
        while any(_alive(p) for p in workers | tracker) and time.monotonic() < deadline:
            time.sleep(0.2)
        left = sorted(p for p in workers | tracker if _alive(p))
        assert not left, f"processes outlived the run: {left}"
    finally:
        if run.poll() is None:
            run.kill()
