"""The termination handler never raises inside a library whose C++ calls back into Python
(roachevo/runs/signals.py): the exception could not pass back through the C++ frame, and the
process would abort with exit -6 instead of stopping with its checkpoint and exit 143."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent(
    """
    import os, signal, sys, time
    from roachevo.runs import signals

    signals.install()
    where = []
    NATIVE_CODE = '''
    def busy(seconds, where):
        end = time.monotonic() + seconds
        os.kill(os.getpid(), signal.SIGNUM)
        while time.monotonic() < end:
            pass
        where.append("left native code")
    '''.replace("SIGNUM", sys.argv[1])
    scope = {"__name__": sys.argv[2], "time": time, "os": os, "signal": signal}
    exec(NATIVE_CODE, scope)
    if sys.argv[4:] == ["lose-one"]:  # the first re-sent signal after leaving native code is
        real, lost = signal.pthread_kill, []  # lost, as one that lands before a blocking call

        def lossy(thread, signum):
            if where and not lost:
                lost.append(signum)
                return
            real(thread, signum)

        signal.pthread_kill = lossy
    start = time.monotonic()
    try:
        scope["busy"](float(sys.argv[3]), where)
        time.sleep(5)
        print("never interrupted")
    except KeyboardInterrupt as exc:
        waited = time.monotonic() - start
        print(type(exc).__name__, signals.exit_code(exc), where, f"{waited:.2f}")
    """
)


def _default_sigint() -> None:
    """In the child: Ctrl-C's default disposition, which a background job (CI under nohup)
    inherits as "ignored"; Python then installs no handler, and neither does roachevo."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _run(signame: str, module: str, seconds: float, *extra: str) -> list[str]:
    cmd = [sys.executable, "-c", SCRIPT, f"SIG{signame}", module, str(seconds), *extra]
    proc = subprocess.run(
        cmd, capture_output=True, text=True, timeout=60, preexec_fn=_default_sigint
    )
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.split()


@pytest.mark.parametrize("signame", ["TERM", "HUP", "INT"])
def test_a_signal_inside_torch_code_is_raised_once_the_main_thread_leaves_it(
    signame: str,
) -> None:
    """Sent while a ``torch.*`` frame runs for 0.3 s: raised after it returned (it appended
    its line), within the retry interval, with the signal's exit status."""
    name, code, *where, waited = _run(signame, "torch._fake_callback", 0.3)
    assert name == ("KeyboardInterrupt" if signame == "INT" else "Terminated")
    assert int(code) == {"TERM": 143, "HUP": 129, "INT": 130}[signame]
    assert " ".join(where) == "['left native code']"
    assert 0.3 <= float(waited) < 1.5


def test_a_lost_re_sent_signal_does_not_lose_the_stop() -> None:
    """A re-sent signal that lands between the GIL's release and a blocking call only sets
    Python's flag, and the 5 s sleep after the native code would run to its end; the handler
    keeps re-sending until it raises, so the next one interrupts the sleep."""
    name, code, *where, waited = _run("TERM", "torch._fake_callback", 0.3, "lose-one")
    assert (name, int(code), " ".join(where)) == ("Terminated", 143, "['left native code']")
    assert 0.3 <= float(waited) < 1.5


def test_a_signal_in_our_own_code_is_raised_at_once() -> None:
    name, code, *where, waited = _run("TERM", "roachevo._fake", 0.3)
    assert (name, int(code), " ".join(where)) == ("Terminated", 143, "[]")
    assert float(waited) < 0.3


def test_a_main_thread_stuck_in_native_code_is_interrupted_after_the_patience() -> None:
    """Never leaving torch for 10 s: raised inside it after PATIENCE_S (2 s), not never."""
    name, code, *where, waited = _run("TERM", "torch._fake_callback", 10.0)
    assert (name, int(code), " ".join(where)) == ("Terminated", 143, "[]")
    assert 2.0 <= float(waited) < 4.0
