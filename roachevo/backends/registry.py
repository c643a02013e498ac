"""Pick the backend a spec asks for."""

from __future__ import annotations

import os

from roachevo.backends.base import Backend
from roachevo.spec.model import Spec


def default_workers() -> int:
    """Worker count when the spec says ``null``: the CPUs this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def make_backend(spec: Spec, workers: int | None = None) -> Backend:
    """The spec's backend with ``workers`` (or the spec's, or the CPU count) workers."""
    n = workers or spec.evaluation.workers or default_workers()
    kind = spec.evaluation.backend
    if kind == "serial":
        from roachevo.backends.serial import SerialBackend

        return SerialBackend(spec)
    if kind == "process":
        from roachevo.backends.process import ProcessBackend

        return ProcessBackend(spec, n)
    raise ValueError(
        "evaluation.backend: 'ray' is not available in this version; use serial or process"
    )
