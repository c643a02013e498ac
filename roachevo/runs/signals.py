"""Termination signals stop a run like Ctrl-C does.

Batch schedulers and service managers end a job with SIGTERM (SLURM preemption and time limits,
Kubernetes, systemd, ``timeout``), and a closed terminal sends SIGHUP. :func:`install` makes
either raise :class:`Terminated` in the main thread, a :class:`KeyboardInterrupt`, so every
place that already handles Ctrl-C (the run loop keeps its last checkpoint, marks the run
``interrupted`` and prints the resume command; the backends shut their workers down) handles
them too. The process then exits with the shell's convention, 128 + the signal's number:
130 for Ctrl-C (SIGINT), 143 for SIGTERM, 129 for SIGHUP (:func:`exit_code`).

A second termination signal while the first is being handled is ignored: the run is already
stopping, and cleaning up must not be cut short. SIGKILL cannot be caught; what it leaves is
the last checkpoint, which ``roachevo resume`` continues exactly.
"""

from __future__ import annotations

import signal
import threading
from types import FrameType

HANDLED = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))


class Terminated(KeyboardInterrupt):
    """Raised by the handler of a termination signal (``signum``)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_state = {"stopping": False}


def _handler(signum: int, frame: FrameType | None) -> None:
    if _state["stopping"]:
        return
    _state["stopping"] = True
    raise Terminated(signum)


def install() -> None:
    """Turn SIGTERM and SIGHUP into :class:`Terminated` (main thread only; else a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        return
    _state["stopping"] = False
    for signum in HANDLED:
        signal.signal(signum, _handler)


def exit_code(exc: BaseException) -> int:
    """The exit status for an interrupt: 128 + the signal's number (130 for Ctrl-C)."""
    return 128 + (exc.signum if isinstance(exc, Terminated) else signal.SIGINT)


def cause(exc: BaseException) -> str:
    """What stopped the run, for messages: ``SIGTERM``, ``SIGHUP`` or ``Ctrl-C``."""
    return signal.Signals(exc.signum).name if isinstance(exc, Terminated) else "Ctrl-C"
