"""Evaluate on a Ray cluster: a pool of actors, each holding the spec's scenario.

``evaluation.address`` picks the cluster: ``auto`` (the running cluster started with
``ray start --head`` on this machine, or ``RAY_ADDRESS``), ``ray://host:port`` (Ray Client) or
``host:port``; ``null`` starts a private local Ray instance with ``workers`` CPUs for the run and
shuts it down on :meth:`RayBackend.close`. None of that instance's processes outlives the run,
however it ends (SIGKILL included): a :class:`~roachevo.backends.reaper.Reaper` ends them. A
cluster this backend only connected to is never stopped, only disconnected from.

Each actor (one CPU) builds the scenario once from the spec's JSON (about 1.7 kB, passed by value:
Ray inlines it in the actor's creation task, so a restarted actor always has it; an object-store
argument would make Ray log an error about restartable actors, ray-project/ray#53727).
Designs are dispatched dynamically, two in flight per actor, and gathered by index, so results
are in order and equal the serial backend's: an evaluation depends only on (design, seeds).

An actor whose process dies (killed, out of memory, node lost) is restarted and its unfinished
evaluations retried (``max_restarts``, ``max_task_retries``); a design that kills its worker
``TASK_RETRIES + 1`` times fails the batch with a ``RuntimeError``. An address where nothing
listens is refused within ``CONNECT_TIMEOUT_S`` seconds with a one-line ``RuntimeError``.
"""

from __future__ import annotations

import contextlib
import logging
import os
import re
import signal
import socket
import threading
import warnings
from collections.abc import Iterator, Sequence
from typing import Any

import ray

import roachevo
from roachevo.backends.base import Backend, BackendError, ScenarioCache
from roachevo.backends.reaper import Reaper
from roachevo.design.record import Design
from roachevo.sim.episode import EpisodeResult, run_episode
from roachevo.sim.evaluate import EpisodeJob, slim
from roachevo.spec.model import Spec

CONNECT_TIMEOUT_S = 5.0  # TCP reachability check of the cluster's address [s]
STARTUP_TIMEOUT_S = 120.0  # all actors must be up by then (CPUs free on the cluster) [s]
TASK_RETRIES = 2  # re-runs of an evaluation whose worker process died
# Ray Client (ray://) tries: its server sometimes fails a fresh client's first init with an
# empty "Initialization failure from server" (seen with Ray 2.61 on a just-started cluster)
CONNECT_ATTEMPTS = 3
IN_FLIGHT = 2  # evaluations queued per actor: hides the round trip behind the running one
WORKER_ENV = {"OMP_NUM_THREADS": "1", "MUJOCO_GL": "egl"}  # workers simulate, never render
RAY_LOGGING = logging.ERROR  # Ray's INFO/WARNING start-up chatter stays off the terminal
RAY_MARKER = "/ray/"  # in the command line of every process ray.init starts (its package path)
_ANSI = re.compile(r"\x1b\[[0-9;]*m")
_EXCEPTION_LINE = re.compile(r"^[A-Za-z_][\w.]*(Error|Exception): ")


class _Worker:
    """One actor: the scenario built once, then one evaluation per call (a job of another
    spec, a study's next run, carries that spec's JSON: ``Backend.use``)."""

    def __init__(self, spec_json: str):
        self.scenarios = ScenarioCache(spec_json)

    def episode(self, design: Design, seed: int, spec_json: str | None = None) -> EpisodeResult:
        """Run one episode, slimmed (recordings and trajectories are not stored)."""
        return slim(run_episode(self.scenarios.get(spec_json), design, seed))

    def info(self) -> tuple[int, str]:
        """(process id, roachevo version) of this worker."""
        return os.getpid(), roachevo.__version__


_RemoteWorker: Any = ray.remote(num_cpus=1, max_restarts=-1, max_task_retries=TASK_RETRIES)(_Worker)


class RayBackend(Backend):
    """``workers`` single-CPU actors on a Ray cluster (``None``: one per CPU of the cluster)."""

    name = "ray"
    switches = True

    def __init__(self, spec: Spec, workers: int | None = None):
        address = spec.evaluation.address
        self._owns_connection = False
        self._actors: list[Any] = []
        self._reaper: Reaper | None = None
        try:
            if not ray.is_initialized():  # else: reuse the caller's connection, leave it open
                if address is None:  # our own instance: none of its processes may outlive us
                    self._reaper = Reaper(RAY_MARKER)
                self._owns_connection = True
                _connect(address, workers)
            if workers is None:
                workers = max(1, int(ray.cluster_resources().get("CPU", 1)))
            super().__init__(spec, max(1, workers))
            self._start_actors()
        except BaseException:
            self.close()
            raise

    def _start_actors(self) -> None:
        options = {"runtime_env": {"env_vars": dict(WORKER_ENV)}}
        self._actors = [
            _RemoteWorker.options(**options).remote(self._own_json) for _ in range(self.workers)
        ]
        try:
            infos = ray.get([a.info.remote() for a in self._actors], timeout=STARTUP_TIMEOUT_S)
        except ray.exceptions.GetTimeoutError:
            cpus = int(ray.cluster_resources().get("CPU", 0))
            raise BackendError(
                f"not all {self.workers} Ray workers started within {STARTUP_TIMEOUT_S:.0f} s"
                f" (the cluster has {cpus} CPUs); lower evaluation.workers or add nodes"
            ) from None
        except ray.exceptions.RayActorError as exc:
            raise BackendError(
                f"Ray workers could not start the evaluator ({_cause(exc)}); "
                f"is roachevo {roachevo.__version__} installed on every node?"
            ) from None
        versions = {version for _, version in infos}
        if versions != {roachevo.__version__}:
            raise BackendError(
                f"Ray workers run roachevo {', '.join(sorted(versions))} but this process runs "
                f"{roachevo.__version__}; install the same version on every node"
            )

    def worker_pids(self) -> list[int]:
        """The process id of each actor, in pool order (for diagnostics and tests)."""
        return [pid for pid, _ in ray.get([a.info.remote() for a in self._actors])]

    def run_episodes(self, jobs: Sequence[EpisodeJob]) -> list[EpisodeResult]:
        """Run the episodes on the actors, results in job order."""
        if not self._actors:
            raise RuntimeError("the Ray backend is closed")
        work = iter(enumerate(jobs))
        pending: dict[Any, tuple[int, Any]] = {}
        results: list[EpisodeResult | None] = [None] * len(jobs)

        def submit(actor: Any) -> None:
            item = next(work, None)
            if item is not None:
                index, (design, seed) = item
                pending[actor.episode.remote(design, seed, self._job_spec)] = (index, actor)

        for _ in range(IN_FLIGHT):
            for actor in self._actors:
                submit(actor)
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                index, actor = pending.pop(ref)
                results[index] = self._result(ref, index)
                submit(actor)
        return [r for r in results if r is not None]

    @staticmethod
    def _result(ref: Any, index: int) -> EpisodeResult:
        try:
            result: EpisodeResult = ray.get(ref)
        except ray.exceptions.RayActorError as exc:
            raise BackendError(
                f"episode {index} of the batch: its Ray worker died {TASK_RETRIES + 1} times "
                f"({_first_line(exc)}); out of memory, a crash in the simulator, or lost nodes?"
            ) from None
        return result

    def close(self) -> None:
        """Stop the actors; shut down the local instance or disconnect, if this backend
        started the connection (idempotent)."""
        actors, self._actors = self._actors, []
        for actor in actors:
            with contextlib.suppress(Exception):  # already dead, or the cluster is gone
                ray.kill(actor)
        if self._owns_connection:
            self._owns_connection = False
            if ray.is_initialized():
                ray.shutdown()
        if self._reaper is not None:  # ends what ray.shutdown left (its agents can linger)
            self._reaper.close()
            self._reaper = None


def _connect(address: str | None, workers: int | None) -> None:
    """``ray.init`` for ``address``: a new local instance when ``None``, else a cluster; the
    process's signal handlers are kept (Ray's driver installs its own for SIGTERM, which would
    end the run without a checkpoint or a message: ``roachevo.runs.signals``)."""
    with _signal_handlers_kept():
        _init(address, workers)


@contextlib.contextmanager
def _signal_handlers_kept() -> Iterator[None]:
    """Reinstall the Python signal handlers in place before the block (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    names = ("SIGINT", "SIGTERM", "SIGHUP")
    kept = {s: signal.getsignal(s) for n in names if (s := getattr(signal, n, None)) is not None}
    try:
        yield
    finally:
        for signum, handler in kept.items():
            if handler is not None:
                signal.signal(signum, handler)


def _init(address: str | None, workers: int | None) -> None:
    _notices_on_stderr()
    if address is None:
        ray.init(
            address="local",  # never a cluster named by RAY_ADDRESS
            num_cpus=workers,
            include_dashboard=False,
            logging_level=RAY_LOGGING,
            log_to_driver=False,
        )
        return
    _check_reachable(address)
    for attempt in range(CONNECT_ATTEMPTS):
        try:
            with warnings.catch_warnings():  # Ray Client warns, then raises what we report
                warnings.simplefilter("ignore", UserWarning)
                ray.init(address=address, logging_level=RAY_LOGGING, log_to_driver=False)
            return
        except ConnectionError as exc:
            ray.shutdown()  # a failed ray.init leaves this process half-connected
            transient = address.startswith("ray://") and "Initialization failure" in str(exc)
            if not transient or attempt == CONNECT_ATTEMPTS - 1:
                hint = _connection_hint(exc)
                raise BackendError(f"evaluation.address {address!r}: {hint}") from None


def _notices_on_stderr() -> None:
    """Send Ray's driver notices (a worker died, a task is retried) to stderr.

    Ray prints them on stdout, which would corrupt ``roachevo run --json``; with
    ``log_to_driver=False`` only its error listener uses this printer (a private function of
    Ray's: left alone where it does not exist). Installed once per process.
    """
    try:
        from ray._private import worker as ray_worker
    except ImportError:
        return
    original = getattr(ray_worker, "print_to_stdstream", None)
    if original is None or getattr(original, "__name__", "") == "_to_stderr":
        return

    def _to_stderr(data: dict[str, Any], ignore_prefix: bool) -> None:
        original({**data, "is_err": True}, ignore_prefix)

    ray_worker.print_to_stdstream = _to_stderr


def _connection_hint(exc: ConnectionError) -> str:
    """Ray's reason, and what to do about it, on one line."""
    reason = _first_line(exc)
    if reason.startswith("Could not find any running Ray instance"):
        return (
            "no running Ray cluster on this machine; start one with `ray start --head`, "
            "or give its address (RAY_ADDRESS, 'ray://head:10001')"
        )
    if os.environ.get("RAY_AUTH_MODE") is None:
        # Ray 2.60 starts clusters with token authentication when ~/.ray/auth_token exists,
        # but sends the token to an explicitly named address only when told to
        reason += (
            "; if the cluster uses token authentication, set RAY_AUTH_MODE=token "
            "(with its token in ~/.ray/auth_token or RAY_AUTH_TOKEN)"
        )
    return reason


def _check_reachable(address: str) -> None:
    """Fail fast if nothing listens at the address (``ray.init`` would wait for minutes)."""
    target = _dial_target(address)
    if target is None:
        return
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit():
        raise BackendError(
            f"evaluation.address {address!r}: expected 'auto', 'ray://host:port' or 'host:port'"
        )
    try:
        with socket.create_connection((host.strip("[]"), int(port)), CONNECT_TIMEOUT_S):
            pass
    except OSError as exc:
        reason = exc.strerror or str(exc) or type(exc).__name__
        raise BackendError(
            f"evaluation.address {address!r}: cannot reach a Ray cluster at {target} ({reason}); "
            "start one with `ray start --head` or fix the address"
        ) from None


def _dial_target(address: str) -> str | None:
    """The ``host:port`` that ``ray.init(address)`` will connect to, if known beforehand."""
    if address == "auto":
        env = os.environ.get("RAY_ADDRESS", "")
        if env and env != "auto":
            return _dial_target(env)
        try:  # the cluster `ray start --head` recorded; absent: ray.init reports it quickly
            from ray._private.services import find_bootstrap_address

            found: str | None = find_bootstrap_address(None)
        except (ImportError, AttributeError, TypeError):
            return None
        return found
    return address.removeprefix("ray://")


def _first_line(exc: BaseException) -> str:
    text = _ANSI.sub("", str(exc)).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _cause(exc: BaseException) -> str:
    """The innermost ``SomeError: message`` line of a Ray error, else its first line."""
    lines = _ANSI.sub("", str(exc)).splitlines()
    causes = [line.strip() for line in lines if _EXCEPTION_LINE.match(line.strip())]
    return causes[-1] if causes else _first_line(exc)
