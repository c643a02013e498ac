"""Termination signals stop a run like Ctrl-C does.

Batch schedulers and service managers end a job with SIGTERM (SLURM preemption and time limits,
Kubernetes, systemd, ``timeout``), and a closed terminal sends SIGHUP. :func:`install` makes
either raise :class:`Terminated` in the main thread, a :class:`KeyboardInterrupt`, so every
place that already handles Ctrl-C (the run loop keeps its last checkpoint, marks the run
``interrupted`` and prints the resume command; the backends shut their workers down) handles
them too. The process then exits with the shell's convention, 128 + the signal's number:
130 for Ctrl-C (SIGINT), 143 for SIGTERM, 129 for SIGHUP (:func:`exit_code`).

A second termination signal while the first is being handled is ignored: the run is already
stopping, and cleaning up must not be cut short (a second Ctrl-C too). SIGKILL cannot be
caught; what it leaves is the last checkpoint, which ``roachevo resume`` continues exactly.

The exception is never raised inside torch, MuJoCo or dm_control (:data:`NATIVE`). Python runs a
signal handler in whatever Python code the main thread executes next, and that may be a callback
that C++ (pybind11) made into Python: the exception then cannot pass back through the C++ frame,
and the process aborts (``terminate called after throwing an instance of
'pybind11::error_already_set'``, exit -6, seen once in CI). So while any frame of those packages
is on the main thread's stack, the handler only has the signal re-sent to the main thread every
:data:`RETRY_S`, until the stack is clear, for at most :data:`PATIENCE_S`; then it raises
anyway. One thread re-sends until the handler raises, not one signal per deferral: a signal
that lands while the main thread is between releasing the GIL and entering a blocking call
(``time.sleep``, a pipe read) only sets Python's flag, and the call would block with the
stop pending (a 5 s sleep, seen in CI under load); the next re-sent signal interrupts it.
Ctrl-C takes the same path when Python's own handler is installed (not when the shell started
the process with SIGINT ignored, as for a background job).
"""

from __future__ import annotations

import _thread
import signal
import threading
import time
from types import FrameType

HANDLED = tuple(getattr(signal, name) for name in ("SIGTERM", "SIGHUP") if hasattr(signal, name))
NATIVE = frozenset({"torch", "mujoco", "dm_control"})  # their C++ calls back into Python
RETRY_S = 0.02  # between re-sent signals while the main thread is inside NATIVE [s]
PATIENCE_S = 2.0  # the longest a signal waits for the main thread to leave NATIVE [s]


class Terminated(KeyboardInterrupt):
    """Raised by the handler of a termination signal (``signum``)."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_state: dict[str, float | bool | None] = {"stopping": False, "since": None}
_resender: dict[str, threading.Thread | float | None] = {"thread": None, "since": None}


def _handler(signum: int, frame: FrameType | None) -> None:
    if _state["stopping"]:
        return
    now = time.monotonic()
    since = _state["since"] if isinstance(_state["since"], float) else now
    if _inside_native(frame) and now - since < PATIENCE_S:
        _state["since"] = since
        _resend_until_handled(signum)
        return
    _state["stopping"] = True
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(signum)


def _inside_native(frame: FrameType | None) -> bool:
    """Whether a frame of a :data:`NATIVE` package is on the stack that ends in ``frame``."""
    while frame is not None:
        if str(frame.f_globals.get("__name__", "")).partition(".")[0] in NATIVE:
            return True
        frame = frame.f_back
    return False


def _resend_until_handled(signum: int) -> None:
    """Deliver ``signum`` to the main thread every :data:`RETRY_S` until the handler raises
    (a real signal, so a blocking wait there wakes up for it), from one daemon thread."""
    thread, since = _resender["thread"], _state["since"]
    if isinstance(thread, threading.Thread) and thread.is_alive() and _resender["since"] == since:
        return
    main = threading.main_thread().ident

    def resend() -> None:
        # ends once the handler raised, or when install() began another episode of signals
        while not _state["stopping"] and _state["since"] == since:
            time.sleep(RETRY_S)
            if _state["stopping"] or _state["since"] != since:
                return
            if hasattr(signal, "pthread_kill") and main is not None:
                signal.pthread_kill(main, signum)
            else:  # pragma: no cover - Windows
                _thread.interrupt_main(signal.Signals(signum))

    thread = threading.Thread(target=resend, name="roachevo-signal-resend", daemon=True)
    _resender.update(thread=thread, since=since)
    thread.start()


def install() -> None:
    """Turn SIGTERM and SIGHUP into :class:`Terminated`, and take over Ctrl-C where Python's
    own handler has it (main thread only; else a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        return
    _state.update(stopping=False, since=None)
    for signum in HANDLED:
        signal.signal(signum, _handler)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _handler)


def exit_code(exc: BaseException) -> int:
    """The exit status for an interrupt: 128 + the signal's number (130 for Ctrl-C)."""
    return 128 + (exc.signum if isinstance(exc, Terminated) else signal.SIGINT)


def cause(exc: BaseException) -> str:
    """What stopped the run, for messages: ``SIGTERM``, ``SIGHUP`` or ``Ctrl-C``."""
    return signal.Signals(exc.signum).name if isinstance(exc, Terminated) else "Ctrl-C"
