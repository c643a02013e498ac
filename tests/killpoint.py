"""``roachevo`` SIGKILLed at named points of its write sequence, the same points every time.

    python tests/killpoint.py RUNS_DIR SPEC POINT:N [POINT:N ...] [-- SETTINGS...]

starts ``roachevo run SPEC --runs-dir RUNS_DIR SETTINGS...`` in a process that SIGKILLs itself
at its N-th passage through the first POINT (counted from that process's start), then
``roachevo resume`` of the run in a process killed at the second point, and so on (``run``
again while no run directory exists). A crash test thus lands where it means to instead of
wherever a random sleep ends. The points, in the order a generation meets them, with what a
kill there leaves on disk, are :data:`POINTS`. After each kill, ``roachevo show --json``
reads the run. One JSON line per kill goes to stdout: the command, the process's exit status
(-9 when the kill landed; a process that never reaches its point runs to its end), and the
status and generations done that ``show`` read (``null`` while there is no run directory).

Each of those processes is forked from this one after it imported roachevo, torch, MuJoCo
and the optimisers (seconds of every fresh ``roachevo`` process, in which a kill lands on
nothing), so a kill costs only the run's own work; each is still a process of its own, with
its own files, database connections and lock, that dies by SIGKILL.

Nothing in roachevo knows about this: each point wraps one function of roachevo.store.

    python tests/killpoint.py --serve

is the same, warmed once, as a server the test suite keeps for its session (:class:`Launcher`,
the ``launcher`` fixture of tests/conftest.py): it reads one JSON request a line from stdin and
answers one JSON line on stdout. A request runs a kill chain as above (``chain``), or forks one
``roachevo ARGS`` process (``start``: a fault injected first if given, its stdout and stderr into
files, optionally in a session of its own) and reports its exit status later (``wait``). Such a
process is a process of its own like any other, started without the seconds of imports.
"""

from __future__ import annotations

import atexit
import contextlib
import importlib
import json
import os
import select
import signal
import subprocess
import sys
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

# name: (module, attribute, how, what a kill there leaves behind); how is "before" (the call
# does not happen), "after" (it returned) or "torn" (a write of half its bytes, then the kill)
POINTS: dict[str, tuple[str, str, str, str]] = {
    "staging": (
        "roachevo.store.rundir",
        "write_fsync",
        "after",
        "a half-made run directory under its staging name (no run yet)",
    ),
    "batch": (
        "roachevo.store.database",
        "Database.add_evaluations",
        "before",
        "a batch evaluated, none of its rows stored",
    ),
    "transaction": (
        "roachevo.store.database",
        "_params",
        "before",
        "an open SQLite transaction with some rows of a batch inserted, not committed",
    ),
    "rows": (
        "roachevo.store.database",
        "Database.add_evaluations",
        "after",
        "a batch's evaluation rows committed, its episode rows not",
    ),
    "episodes": (
        "roachevo.store.database",
        "Database.add_episodes",
        "after",
        "a batch's rows all committed",
    ),
    "generation": (
        "roachevo.store.database",
        "Database.add_generation",
        "before",
        "every row of a generation but its summary row",
    ),
    "summary": (
        "roachevo.store.database",
        "Database.add_generation",
        "after",
        "a generation's summary row committed, its checkpoint not written",
    ),
    "checkpoint-torn": (
        "roachevo.store.checkpoint",
        "write_fsync",
        "torn",
        "a half-written checkpoint file",
    ),
    "previous-kept": (
        "roachevo.store.checkpoint",
        "_keep_previous",
        "after",
        "checkpoint.prev.pt replaced by the current one, the new one not yet in place",
    ),
    "checkpointed": (
        "roachevo.store.rundir",
        "RunDir.save_checkpoint",
        "after",
        "a new checkpoint in place, the manifest still counting one generation less",
    ),
    "manifest-torn": (
        "roachevo.store.manifest",
        "write_fsync",
        "torn",
        "a half-written manifest (or validation) file",
    ),
    "deleted": (
        "roachevo.store.database",
        "Database.delete_after",
        "after",
        "a resume that deleted the rows after its checkpoint and wrote nothing yet",
    ),
    "validated": (
        "roachevo.store.rundir",
        "RunDir.save_validation",
        "before",
        "every generation done, the held-out validation run but not saved",
    ),
    "finishing": (
        "roachevo.store.rundir",
        "RunDir.update_manifest",
        "before",
        "everything written but the manifest's status 'finished'",
    ),
}


def _die() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def _counted(point: str, original: Callable[..., Any], count: int) -> Callable[..., Any]:
    how = POINTS[point][2]
    calls = [0]

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        if point == "finishing" and kwargs.get("status") != "finished":
            return original(*args, **kwargs)
        calls[0] += 1
        if calls[0] != count:
            return original(*args, **kwargs)
        if how == "before":
            _die()
        if how == "torn":
            path, data = args
            original(path, data[: len(data) // 2])
            _die()
        out = original(*args, **kwargs)
        _die()
        return out

    return wrapper


def arm(point: str, count: int) -> None:
    """Make this process SIGKILL itself at its ``count``-th passage through ``point``."""
    module_name, attribute, _, _ = POINTS[point]
    owner: Any = importlib.import_module(module_name)
    *path, name = attribute.split(".")
    for part in path:
        owner = getattr(owner, part)
    setattr(owner, name, _counted(point, getattr(owner, name), count))


def _roachevo(args: list[str]) -> int:
    """Run ``roachevo args`` in this process: its exit status as Python's would be (0; a
    ``sys.exit`` code; 1 with the message printed for ``sys.exit("message")``; 1 with the
    traceback for an uncaught exception)."""
    try:
        from roachevo.cli.app import main as roachevo

        sys.argv = ["roachevo", *args]
        roachevo()
    except SystemExit as exc:
        if exc.code is None or isinstance(exc.code, int):
            return exc.code or 0
        print(exc.code, file=sys.stderr)
    except BaseException:
        traceback.print_exc()
    else:
        return 0
    return 1


def _forked(args: list[str], point: str | None = None, count: int = 0) -> tuple[int, str]:
    """``roachevo args`` in a forked child (killed at ``point`` if given): exit status, stdout."""
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: never returns
        code = 1
        try:
            os.close(read)
            os.dup2(write, 1)
            if point is not None:
                arm(point, count)
            code = _roachevo(args)
        finally:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
    os.close(write)
    with os.fdopen(read) as pipe:
        out = pipe.read()
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status), out


# what a run, a resume or a show imports only once it gets there (a second and more of every
# process otherwise): the server (``--serve``) imports these too, once for all its processes
LATER = (
    "roachevo.backends.serial",
    "roachevo.cli.progress",
    "roachevo.design.gene_table",
    "roachevo.report.front_records",
    "roachevo.report.front_table",
    "roachevo.report.summary",
    "roachevo.report.tables",
    "roachevo.report.validation_table",
    "roachevo.runs.study",
    "scipy.special",
    "optuna",
    "cma",
    "ribs.archives",  # map_elites (atlas runs): numba, scikit-learn, pandas, 7-10 s
    "ribs.emitters",
    "ribs.schedulers",
)


def _warm(later: bool = False) -> None:
    """Import what every ``roachevo run`` imports, before forking: once instead of per kill
    (and :data:`LATER` if ``later``)."""
    import torch._dynamo  # noqa: F401  (torch.optim.Adam imports it: seconds)

    import roachevo.cli.app  # noqa: F401
    from roachevo.optim import registered

    registered()  # every optimiser's module: torch, optuna, cma
    for name in ("roachevo.runs.runner", "roachevo.sim.evaluate", *(LATER if later else ())):
        with contextlib.suppress(ImportError):  # modules move; warming is only for speed
            importlib.import_module(name)


def chain(
    runs_dir: str, spec: str, points: list[str], settings: list[str]
) -> Iterator[dict[str, Any]]:
    """The kill chain (the module's docstring): one dict per kill, yielded after it."""
    run_dir = Path(runs_dir) / Path(spec).stem
    for entry in points:
        point, count = entry.rsplit(":", 1)
        if (run_dir / "manifest.json").exists():
            command = ["resume", str(run_dir)]
        else:
            command = ["run", spec, "--runs-dir", runs_dir, *settings]
        code, _ = _forked(command, point, int(count))
        status = done = None
        if (run_dir / "manifest.json").exists():
            shown, out = _forked(["show", str(run_dir), "--json"])
            summary = json.loads(out) if shown == 0 else {"status": f"show exited {shown}"}
            status, done = summary["status"], summary.get("generations_done")
        line = {"point": entry, "command": command[0], "exit": code, "status": status}
        line["generations_done"] = done
        yield line


# -- the server (``--serve``) and its client ----------------------------------------------------

_STARTED: dict[int, bool] = {}  # the server's children not yet waited for: pid -> own session


def _start(
    args: list[str],
    prelude: str | None = None,
    session: bool = False,
    stdout: str = os.devnull,
    stderr: str = os.devnull,
) -> int:
    """Fork ``roachevo args``: its process id. The child (in a session of its own if
    ``session``) runs ``prelude`` (Python source: a fault to inject) first, and ends as a
    ``roachevo`` process ends (its threads joined, its atexit handlers run, an exit status
    like Python's), without the second of tearing down the modules it imported."""
    sys.stdout.flush()
    sys.stderr.flush()
    pid = os.fork()
    if pid:
        _STARTED[pid] = session
        return pid
    _STARTED.clear()  # the server's other children are not this one's to end
    code = 1
    try:  # the child: never returns
        if session:
            os.setsid()
        written = os.O_WRONLY | os.O_CREAT | os.O_TRUNC
        files = ((0, os.devnull, os.O_RDONLY), (1, stdout, written), (2, stderr, written))
        for fd, path, flags in files:
            opened = os.open(path, flags, 0o644)
            os.dup2(opened, fd)
            os.close(opened)
        if prelude:
            exec(compile(prelude, "<prelude>", "exec"), {"__name__": "__prelude__"})
        code = _roachevo(args)
    finally:
        with contextlib.suppress(Exception):
            threading._shutdown()  # type: ignore[attr-defined]
        with contextlib.suppress(Exception):
            atexit._run_exitfuncs()
        with contextlib.suppress(Exception):
            sys.stdout.flush()
        with contextlib.suppress(Exception):
            sys.stderr.flush()
        os._exit(code)


def _wait(pid: int, timeout: float | None = None) -> int | None:
    """``pid``'s exit status once it ended, or None after ``timeout`` seconds (0: a poll)."""
    deadline = None if timeout is None else time.monotonic() + timeout
    while True:
        got, status = os.waitpid(pid, os.WNOHANG)
        if got:
            _STARTED.pop(pid, None)
            return os.waitstatus_to_exitcode(status)
        if deadline is not None and time.monotonic() >= deadline:
            return None
        time.sleep(0.01)


def serve() -> None:
    """Answer requests, one JSON line each, until stdin ends; then SIGKILL what is left."""
    _warm(later=True)
    try:
        for text in sys.stdin:
            request = json.loads(text)
            op = request.pop("op")
            try:
                if op == "chain":
                    reply: dict[str, Any] = {"steps": list(chain(**request))}
                elif op == "start":
                    reply = {"pid": _start(**request)}
                elif op == "wait":
                    reply = {"exit": _wait(**request)}
                else:
                    reply = {"error": f"unknown op {op!r}"}
            except Exception:
                reply = {"error": traceback.format_exc()}
            print(json.dumps(reply), flush=True)
    finally:
        for pid, session in list(_STARTED.items()):
            with contextlib.suppress(OSError):
                (os.killpg if session else os.kill)(pid, signal.SIGKILL)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(pid, 0)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)  # stdin ended: done, without the second of tearing down torch's modules


class Launched:
    """A ``roachevo`` process the launcher forked: its process id, its end."""

    def __init__(self, launcher: Launcher, args: list[str], pid: int, out: Path, err: Path):
        self.args, self.pid = args, pid
        self._launcher, self._out, self._err = launcher, out, err
        self.returncode: int | None = None

    def poll(self) -> int | None:
        """Its exit status, or None while it runs."""
        if self.returncode is None:
            reply = self._launcher._ask({"op": "wait", "pid": self.pid, "timeout": 0})
            self.returncode = reply["exit"]
        return self.returncode

    def wait(self, timeout: float = 600) -> subprocess.CompletedProcess[str]:
        """Wait for its end: exit status, stdout and stderr, as ``subprocess.run`` gives them."""
        if self.returncode is None:
            reply = self._launcher._ask(
                {"op": "wait", "pid": self.pid, "timeout": timeout}, timeout + 60
            )
            if reply["exit"] is None:
                raise subprocess.TimeoutExpired(["roachevo", *self.args], timeout)
            self.returncode = reply["exit"]
        return subprocess.CompletedProcess(
            ["roachevo", *self.args],
            self.returncode,
            self._out.read_text(encoding="utf-8", errors="replace"),
            self._err.read_text(encoding="utf-8", errors="replace"),
        )


class Launcher:
    """The client of ``python tests/killpoint.py --serve``, started at the first request (it
    imports for seconds) and again after a request that timed out."""

    def __init__(self, workdir: Path) -> None:
        self._dir = workdir
        self._log = workdir / "launcher.log"
        self._proc: subprocess.Popen[bytes] | None = None
        self._buffer = b""
        self._count = 0

    def __enter__(self) -> Launcher:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self, kill: bool = False) -> None:
        """End the server: at the end of its stdin it SIGKILLs what it started and still runs
        (``kill``: the server itself is SIGKILLed, stuck on a request)."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        assert proc.stdin is not None
        if kill:
            proc.kill()
        with contextlib.suppress(OSError):
            proc.stdin.close()
        try:
            proc.wait(timeout=60)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()

    def log_tail(self, since: int = 0) -> str:
        """The server's stderr (and that of the kill chains' processes) from byte ``since``."""
        with contextlib.suppress(OSError), self._log.open("rb") as log:
            log.seek(since)
            return log.read()[-3000:].decode(errors="replace")
        return ""

    def _ask(self, request: dict[str, Any], timeout: float = 600) -> dict[str, Any]:
        if self._proc is None or self._proc.poll() is not None:
            with self._log.open("ab") as log:
                self._proc = subprocess.Popen(
                    [sys.executable, __file__, "--serve"],
                    stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE,
                    stderr=log,
                )
            self._buffer = b""
        assert self._proc.stdin is not None and self._proc.stdout is not None
        self._proc.stdin.write(json.dumps(request).encode() + b"\n")
        self._proc.stdin.flush()
        fd = self._proc.stdout.fileno()
        deadline = time.monotonic() + timeout
        while True:
            while b"\n" not in self._buffer:
                left = deadline - time.monotonic()
                if left <= 0 or not select.select([fd], [], [], left)[0]:
                    self.close(kill=True)  # stuck on a request: the next request starts anew
                    raise TimeoutError(f"no answer to {request} in {timeout} s: {self.log_tail()}")
                chunk = os.read(fd, 1 << 16)
                if not chunk:
                    self._proc = None
                    raise RuntimeError(f"the launcher died on {request}: {self.log_tail()}")
                self._buffer += chunk
            line, self._buffer = self._buffer.split(b"\n", 1)
            with contextlib.suppress(ValueError):  # a line some library printed: not an answer
                reply = json.loads(line)
                if isinstance(reply, dict):
                    break
        if "error" in reply:
            raise RuntimeError(reply["error"])
        return reply

    def start(
        self, args: list[str], *, prelude: str | None = None, session: bool = False
    ) -> Launched:
        """Fork ``roachevo args`` (see :func:`_start`): ``prelude`` runs in it first,
        ``session`` gives it a session and process group of its own."""
        self._count += 1
        out, err = (self._dir / f"{self._count}.{name}" for name in ("out", "err"))
        request = {"op": "start", "args": [str(a) for a in args], "prelude": prelude}
        request.update(session=session, stdout=str(out), stderr=str(err))
        return Launched(self, request["args"], self._ask(request)["pid"], out, err)

    def run(
        self, args: list[str], timeout: float = 600, **kw: Any
    ) -> subprocess.CompletedProcess[str]:
        """``roachevo args`` to its end, as :meth:`start` starts it."""
        return self.start(args, **kw).wait(timeout)

    def kill_chain(
        self, points: list[tuple[str, int]], runs_dir: Path, spec: Path, settings: list[str]
    ) -> tuple[Path, list[int | None]]:
        """Start a run in ``runs_dir`` SIGKILLed at ``points[0]`` (a point of :data:`POINTS`
        and the passage through it, counted in that process), resume it killed at
        ``points[1]``, and so on, in this server's forked processes; returns the run directory,
        as the last kill left it, and the generations ``show`` counted after each kill (None
        while there was no run directory). Every kill must land, and ``show`` must call the
        run interrupted after each."""
        chain = [f"{point}:{count}" for point, count in points]
        since = self._log.stat().st_size if self._log.exists() else 0
        request = {"op": "chain", "runs_dir": str(runs_dir), "spec": str(spec), "points": chain}
        steps = self._ask({**request, "settings": list(settings)}, 1200)["steps"]
        assert [s["point"] for s in steps] == chain, self.log_tail(since)
        for step in steps:
            assert step["exit"] == -signal.SIGKILL, (
                f"{step['command']} never reached {step['point']} (exit {step['exit']}): "
                f"{self.log_tail(since)}"
            )
            assert step["status"] in (None, "interrupted"), step
        assert steps[-1]["status"] == "interrupted", steps
        return runs_dir / spec.stem, [step["generations_done"] for step in steps]


def main() -> None:
    if sys.argv[1:] == ["--serve"]:
        serve()
        return
    args = sys.argv[1:]
    settings = args[args.index("--") + 1 :] if "--" in args else []
    runs_dir, spec, *points = args[: args.index("--")] if "--" in args else args
    _warm()
    for line in chain(runs_dir, spec, points, settings):
        print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()
