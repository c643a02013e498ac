"""Pick the backend a spec asks for."""

from __future__ import annotations

from roachevo.backends.base import Backend, BackendError
from roachevo.backends.pool import default_workers
from roachevo.spec.model import Spec

__all__ = ["default_workers", "make_backend"]


def make_backend(spec: Spec, workers: int | None = None) -> Backend:
    """The spec's backend with ``workers`` (or the spec's, or the CPU count) workers.

    For ``ray`` with an address, the default is the CPU count of the cluster it connects to.
    """
    n = workers or spec.evaluation.workers or default_workers()
    kind = spec.evaluation.backend
    if kind == "serial":
        from roachevo.backends.serial import SerialBackend

        return SerialBackend(spec)
    if kind == "process":
        from roachevo.backends.process import ProcessBackend

        return ProcessBackend(spec, n)
    if kind == "ray":
        return _ray_backend(spec, workers or spec.evaluation.workers)
    raise ValueError(f"evaluation.backend: unknown backend {kind!r}")


def _ray_backend(spec: Spec, workers: int | None) -> Backend:
    """The Ray backend, importing ray only now; ``None`` workers: one per CPU of the cluster
    it connects to, or of this machine for the local instance (``address: null``)."""
    try:
        from roachevo.backends.ray_backend import RayBackend
    except ModuleNotFoundError as exc:
        if exc.name is None or exc.name.split(".")[0] != "ray":
            raise
        raise BackendError(
            "evaluation.backend 'ray' needs the ray extra: pip install 'roachevo[ray]'"
        ) from None
    if workers is None and spec.evaluation.address is None:
        workers = default_workers()
    return RayBackend(spec, workers)
