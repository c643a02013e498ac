"""One writer per run directory: an exclusive ``flock`` on ``RUN_DIR/.lock``.

``.lock`` holds one line of JSON, ``{"pid": int, "host": str, "since": str}``, naming the holder
for the error message of the next would-be holder. The lock belongs to the open file: it dies
with the process (a SIGKILLed run leaves no stale lock) and the file itself is never removed
(removing a flock file races with the next locker). Locks are per open file, so a second
:class:`RunLock` on the same directory fails even inside the same process. A child started
with ``fork`` shares the descriptor and keeps the lock held while it lives; worker processes
are started with ``spawn``. ``flock`` is advisory and unreliable on some network file systems.
"""

from __future__ import annotations

import fcntl
import json
import os
import socket
from pathlib import Path

from roachevo.store.manifest import StoreError, os_problem, utc_now

LOCK_NAME = ".lock"


def _holder(fd: int) -> str:
    """``process PID on HOST`` from the lock file, or a vaguer phrase when unreadable."""
    try:
        raw = os.pread(fd, 4096, 0)
        data = json.loads(raw.decode("utf-8"))
        return f"process {int(data['pid'])} on {data['host']}"
    except (OSError, ValueError, KeyError, TypeError):
        return "another process"


class RunLock:
    """Context manager holding the exclusive lock of a run directory.

    ``acquire`` raises :class:`StoreError` at once (no waiting) when another holder exists.
    """

    def __init__(self, run_dir: str | Path) -> None:
        self.run_dir = Path(run_dir)
        self.path = self.run_dir / LOCK_NAME
        self._fd: int | None = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock."""
        return self._fd is not None

    def acquire(self) -> RunLock:
        """Take the lock and write our PID and host into the lock file."""
        if self._fd is not None:
            return self
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise os_problem(self.path, exc, "opening the run lock") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            who = _holder(fd)
            os.close(fd)
            raise StoreError(
                f"{self.run_dir} is in use by {who}; wait for it to finish or stop it "
                "(the lock is released when that process exits)"
            ) from None
        except OSError as exc:
            os.close(fd)
            raise os_problem(self.path, exc, "locking the run directory") from None
        self._fd = fd
        self._write_holder(fd)
        return self

    def held_elsewhere(self) -> bool:
        """Whether some other open lock (another process, usually) holds this run now."""
        if self._fd is not None:
            return False
        try:
            fd = os.open(self.path, os.O_RDONLY)
        except OSError:
            return False
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        except OSError:
            return False
        else:
            fcntl.flock(fd, fcntl.LOCK_UN)
            return False
        finally:
            os.close(fd)

    def _write_holder(self, fd: int) -> None:
        line = json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "since": utc_now()})
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, (line + "\n").encode("utf-8"), 0)
        except OSError:
            pass  # the lock is held all the same; only the next error message gets vaguer

    def release(self) -> None:
        """Release the lock (idempotent); the lock file stays."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            os.ftruncate(fd, 0)
        except OSError:
            pass
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc_info: object) -> None:
        self.release()
