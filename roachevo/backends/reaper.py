"""A reaper: ends every process a run started once the run's process is gone, however it ended.

A private Ray instance (``evaluation.address: null``) is a tree of processes under the run's
own: the GCS server, the raylet, its agents and the actors. Ray ties most of them to the
driver, but after a SIGKILL of the driver its dashboard and runtime-env agents linger for a
minute or more (each waits on the dead GCS before exiting; measured with Ray 2.61). The
reaper covers that gap, on Linux (it reads ``/proc``):

- :class:`Reaper` starts ``python -m roachevo.backends.reaper PID FD``, a small process that
  imports nothing heavy. It holds the read end of a pipe whose write end only the run's process
  has (file descriptors are not inherited, PEP 446), so the pipe reads end-of-file the moment
  that process exits, by any signal, SIGKILL included, or when :meth:`Reaper.close` closes it.
- Until then, every :data:`POLL_S` seconds it records the run's descendants (process id and
  start time, so a reused process id is never mistaken for one of them) that it is meant for:
  those under a child of the run started after the reaper whose command line contains
  ``marker`` (``/ray/`` for Ray's processes), so a pool or a tool of the caller's own is never
  touched. A process keeps its record after it is reparented, which is how the lingering agents
  are still found.
- At end-of-file it sends SIGTERM to every recorded process still alive, SIGKILL after
  :data:`GRACE_S` seconds to what is left, and exits. The reaper ignores SIGINT, SIGTERM and
  SIGHUP, which reach a whole process group, so it outlives the run to clean up after it.
"""

from __future__ import annotations

import contextlib
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

POLL_S = 0.25  # how often the reaper records the run's descendants [s]
GRACE_S = 0.5  # between SIGTERM and SIGKILL of what is left [s]
PROC = Path("/proc")


class Reaper:
    """Starts the reaper process for this process's descendants (a no-op without ``/proc``)."""

    def __init__(self, marker: str) -> None:
        self._write: int | None = None
        self._process: subprocess.Popen[bytes] | None = None
        if not (PROC / "self" / "stat").exists():
            return
        read, self._write = os.pipe()
        try:
            self._process = subprocess.Popen(
                [sys.executable, "-m", "roachevo.backends.reaper", str(os.getpid()), str(read)]
                + [marker],
                pass_fds=(read,),
                stdin=subprocess.DEVNULL,
                stdout=subprocess.DEVNULL,
            )
        finally:
            os.close(read)

    @property
    def pid(self) -> int | None:
        """The reaper's process id (None when there is none)."""
        return None if self._process is None else self._process.pid

    def close(self, timeout: float = 5.0) -> None:
        """End the reaper: it cleans up what is left of this process's descendants and exits."""
        if self._write is not None:
            os.close(self._write)
            self._write = None
        if self._process is not None:
            try:
                self._process.wait(timeout)
            except subprocess.TimeoutExpired:
                self._process.kill()
                self._process.wait()
            self._process = None


def _stat(pid: int) -> tuple[int, int] | None:
    """(parent id, start time in clock ticks) of a live process, None if gone or a zombie."""
    try:
        fields = (PROC / str(pid) / "stat").read_text().rpartition(")")[2].split()
    except (OSError, ValueError):
        return None
    if fields[0] in ("Z", "X"):
        return None
    return int(fields[1]), int(fields[19])


def _process_tree() -> dict[int, list[tuple[int, int]]]:
    """Parent id -> [(process id, start time)] of every live process."""
    children: dict[int, list[tuple[int, int]]] = {}
    for entry in PROC.iterdir():
        if entry.name.isdigit():
            stat = _stat(int(entry.name))
            if stat is not None:
                children.setdefault(stat[0], []).append((int(entry.name), stat[1]))
    return children


def _cmdline(pid: int) -> str:
    try:
        return (
            (PROC / str(pid) / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        )
    except OSError:
        return ""


def descendants(
    root: int, marker: str = "", exclude: frozenset[int] = frozenset()
) -> dict[int, int]:
    """Live descendants of ``root`` (process id -> start time) under its children whose command
    line contains ``marker``, leaving out the children in ``exclude`` and all under them."""
    children = _process_tree()
    found: dict[int, int] = {}
    todo = []
    for pid, started in children.get(root, []):
        if pid not in exclude and marker in _cmdline(pid):
            found[pid] = started
            todo.append(pid)
    while todo:
        for pid, started in children.get(todo.pop(), []):
            if pid not in found:
                found[pid] = started
                todo.append(pid)
    return found


def _alive(recorded: dict[int, int]) -> list[int]:
    """The recorded processes still alive (same start time: not a reused id)."""
    me = os.getpid()
    return [p for p, t in recorded.items() if p != me and (s := _stat(p)) and s[1] == t]


def _signal_all(pids: list[int], signum: int) -> None:
    for pid in pids:
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.kill(pid, signum)


def reap(root: int, fd: int, marker: str) -> None:
    """Record ``root``'s descendants under ``marker`` children started from now on until ``fd``
    reads end-of-file, then end them."""
    before = frozenset(p for p, _ in _process_tree().get(root, []))
    recorded: dict[int, int] = {}
    while True:
        recorded.update(descendants(root, marker, before))
        ready, _, _ = select.select([fd], [], [], POLL_S)
        if ready and not os.read(fd, 4096):
            break
    left = _alive(recorded)
    _signal_all(left, signal.SIGTERM)
    deadline = time.monotonic() + GRACE_S
    while left and time.monotonic() < deadline:
        time.sleep(0.05)
        left = _alive({p: recorded[p] for p in left})
    _signal_all(left, signal.SIGKILL)


def main(argv: list[str]) -> None:
    """``python -m roachevo.backends.reaper ROOT_PID FD MARKER``."""
    for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(signum, signal.SIG_IGN)
    reap(int(argv[0]), int(argv[1]), argv[2])


if __name__ == "__main__":
    main(sys.argv[1:])
