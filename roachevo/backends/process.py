"""Evaluate in a local pool of worker processes (``spawn``, one scenario per worker).

Workers start with ``OMP_NUM_THREADS=1``, ignore Ctrl-C (the main process handles it and shuts
the pool down) and build the scenario once from the spec's JSON. Designs are sent in order and
results gathered in order, so the outcome equals the serial backend's, bitwise.

A worker never outlives the process that started it: a daemon thread polls the worker's parent
every :data:`WATCH_INTERVAL_S` and ends the worker once it has been reparented (the main process
was SIGKILLed or SIGTERMed without shutting the pool down). The multiprocessing resource
tracker then exits by itself, its last client gone.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

from roachevo.backends.base import Backend
from roachevo.design.record import Design
from roachevo.sim.episode import EpisodeResult, Scenario, run_episode
from roachevo.sim.evaluate import EpisodeJob, slim
from roachevo.spec.model import Spec

_SCENARIO: Scenario | None = None
MAX_RETRIES = 2
WATCH_INTERVAL_S = 0.5  # how often a worker checks that its parent is still alive [s]


def _init_worker(spec_json: str, parent: int) -> None:
    global _SCENARIO
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    _SCENARIO = Scenario.from_spec(Spec.model_validate_json(spec_json))


def _watch_parent(parent: int) -> None:
    """End this worker as soon as ``parent`` is no longer its parent (it died)."""
    while os.getppid() == parent:
        time.sleep(WATCH_INTERVAL_S)
    os._exit(1)


def _work(design: Design, seed: int) -> EpisodeResult:
    assert _SCENARIO is not None, "worker not initialised"
    return slim(run_episode(_SCENARIO, design, seed))


class ProcessBackend(Backend):
    """A ``spawn`` process pool of ``workers`` processes; a crashed pool is rebuilt and the
    batch retried (evaluations are pure functions of design and seeds)."""

    name = "process"

    def __init__(self, spec: Spec, workers: int):
        super().__init__(spec, max(1, workers))
        self._spec_json = spec.model_dump_json()
        self._pool: ProcessPoolExecutor | None = None

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            os.environ.setdefault("OMP_NUM_THREADS", "1")
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_init_worker,
                initargs=(self._spec_json, os.getpid()),
            )
        return self._pool

    def run_episodes(self, jobs: Sequence[EpisodeJob]) -> list[EpisodeResult]:
        """Run the episodes on the pool; retry on a worker crash, up to MAX_RETRIES times."""
        for attempt in range(MAX_RETRIES + 1):
            try:
                pool = self._executor()
                futures = [pool.submit(_work, design, seed) for design, seed in jobs]
                return [f.result() for f in futures]
            except BrokenProcessPool:
                self.close()
                if attempt == MAX_RETRIES:
                    raise RuntimeError(
                        f"worker processes died {MAX_RETRIES + 1} times in a row; "
                        "out of memory, or a crash in the simulator?"
                    ) from None
        raise AssertionError("unreachable")

    def close(self) -> None:
        """Shut the pool down, cancelling queued work."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
