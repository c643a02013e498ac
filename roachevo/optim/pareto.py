"""Fronts of minimised objective vectors: dominance, hypervolume, Chebyshev scalarisation.

Vectors and numbers only (no designs, no files), so the loop, the store's readers and the
report all compute fronts the same way. Every objective is minimised.

- ``a`` dominates ``b`` when ``a_i <= b_i`` for every i and ``a_j < b_j`` for some j.
- The hypervolume of a set P against a reference point r is the Lebesgue measure of
  ``{x : some p in P dominates x and x < r}`` (Zitzler & Thiele 1998): exact here for 1-3
  objectives, by a sweep in 2-D and by slicing along the last objective in 3-D.
- ParEGO's augmented Chebyshev scalarisation (Knowles 2006, Eq. 2) of a normalised vector f
  with weights w on the simplex: ``max_i(w_i f_i) + rho * sum_i(w_i f_i)``, rho = 0.05. Each
  weight vector's minimiser is a point of the front, and every front point (convex part or
  not) is some weight vector's minimiser.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

RHO = 0.05


def _array(points: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    arr = np.asarray(points, dtype=float)
    if arr.ndim != 2:
        arr = arr.reshape(len(arr), -1) if arr.size else np.empty((0, 1))
    return arr


def dominates(a: Sequence[float], b: Sequence[float]) -> bool:
    """Whether ``a`` dominates ``b`` (minimisation)."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return bool(np.all(x <= y) and np.any(x < y))


def non_dominated(points: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    """Boolean mask of the points no other point dominates; of identical points only the
    first is kept, and a point with a non-finite value is never on the front."""
    arr = _array(points)
    n = len(arr)
    keep = np.all(np.isfinite(arr), axis=1) if n else np.zeros(0, dtype=bool)
    for i in range(n):
        if not keep[i]:
            continue
        others = arr[keep]
        dominated = np.all(others <= arr[i], axis=1) & np.any(others < arr[i], axis=1)
        if dominated.any():
            keep[i] = False
            continue
        same = np.flatnonzero(np.all(arr == arr[i], axis=1) & keep)
        keep[same[same > i]] = False
    return keep


def dominated_by(point: Sequence[float], points: Sequence[Sequence[float]] | np.ndarray) -> int:
    """How many of ``points`` dominate ``point``."""
    arr = _array(points)
    x = np.asarray(point, dtype=float)
    if not len(arr):
        return 0
    return int(np.sum(np.all(arr <= x, axis=1) & np.any(arr < x, axis=1)))


def hypervolume(
    points: Sequence[Sequence[float]] | np.ndarray, reference: Sequence[float]
) -> float:
    """Exact hypervolume of ``points`` against ``reference`` (1-3 objectives); points not
    strictly better than the reference in every objective add nothing."""
    ref = np.asarray(reference, dtype=float)
    arr = _array(points)
    if arr.size == 0:
        return 0.0
    if arr.shape[1] != len(ref):
        raise ValueError(f"points have {arr.shape[1]} objectives, reference {len(ref)}")
    arr = arr[np.all(np.isfinite(arr), axis=1) & np.all(arr < ref, axis=1)]
    if not len(arr):
        return 0.0
    arr = arr[non_dominated(arr)]
    if len(ref) == 1:
        return float(ref[0] - arr[:, 0].min())
    if len(ref) == 2:
        return _hv2(arr, ref)
    if len(ref) == 3:
        return _hv3(arr, ref)
    raise ValueError(f"hypervolume handles 1-3 objectives, not {len(ref)}")


def _hv2(arr: np.ndarray, ref: np.ndarray) -> float:
    """Sweep in the first objective: a non-dominated set sorted by f0 has falling f1."""
    order = arr[np.argsort(arr[:, 0], kind="stable")]
    total, ceiling = 0.0, float(ref[1])
    for f0, f1 in order:
        if f1 < ceiling:
            total += (float(ref[0]) - float(f0)) * (ceiling - float(f1))
            ceiling = float(f1)
    return total


def _hv3(arr: np.ndarray, ref: np.ndarray) -> float:
    """Slices along f2: between consecutive f2 levels the set is a 2-D front."""
    levels = np.unique(arr[:, 2])
    bounds = np.append(levels, ref[2])
    total = 0.0
    for z, z_next in itertools.pairwise(bounds):
        below = arr[arr[:, 2] <= z][:, :2]
        slab = below[non_dominated(below)]
        total += _hv2(slab, ref[:2]) * float(z_next - z)
    return total


def simplex_weights(rng: np.random.Generator, k: int) -> np.ndarray:
    """A weight vector drawn uniformly from the (k-1)-simplex (a flat Dirichlet)."""
    return rng.dirichlet(np.ones(k))


def chebyshev(normalised: Sequence[float], weights: Sequence[float], rho: float = RHO) -> float:
    """ParEGO's augmented Chebyshev value (see the module docstring); inf stays inf."""
    f = np.asarray(normalised, dtype=float)
    if not np.all(np.isfinite(f)):
        return float("inf")
    wf = np.asarray(weights, dtype=float) * f
    return float(wf.max() + rho * wf.sum())
