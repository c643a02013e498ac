"""roachevo's statistics: every test, interval and summary of a sample, in one module.

Lower is better for every objective roachevo compares. The functions take plain sequences of
floats (``math.inf`` allowed: a run whose every evaluation failed) and return plain numbers:

- :func:`median_iqr` and :func:`spread`: median and quartiles (numpy's default linear
  interpolation, Hyndman and Fan's type 7, the same as R's ``quantile`` default).
- :func:`mann_whitney`: the two-sided Mann-Whitney U test, exact for small samples without
  ties, normal approximation with tie and continuity correction otherwise.
- :func:`cliffs_delta` and :func:`magnitude`: Cliff's delta and its verbal label (Romano et al.
  2006 thresholds 0.147 / 0.33 / 0.474).
- :func:`bootstrap_median_difference`: percentile bootstrap confidence interval of
  ``median(a) - median(b)``, each sample resampled with replacement, from a fixed seed.
- :func:`t_interval`: the Student-t confidence interval of a mean,
  ``mean +- t_{0.975, n-1} s / sqrt(n)``.
- :func:`paired_difference`: the paired difference of two designs on the same episodes, its
  t-interval and the two-sided paired t-test's p-value (Student 1908; ``scipy.stats.ttest_rel``'s
  value, from ``scipy.special``'s t distribution, which imports in half the time).
- :func:`episode_spread`: mean, standard deviation and range of per-episode values.
- :func:`spearman_interval`: Spearman's rank correlation of two paired samples (``math.inf``,
  a failed evaluation, ranks last, ties averaged; ``scipy.stats.spearmanr``) and its
  percentile bootstrap confidence interval, the pairs resampled with replacement.

Comparing two groups of runs in words (:func:`roachevo.report.pairwise.compare_samples`) builds on
these. All but the t-based two and the Spearman one, which import scipy when called, are numpy
only. The formulas
are spelled out in ``docs/compare.md`` and ``docs/variation.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

BOOTSTRAP_SEED = 20200101
"""The bootstrap's default RNG seed: the same input always gives the same interval."""
BOOTSTRAP_RESAMPLES = 10_000
EXACT_MAX_N = 20
"""The exact Mann-Whitney distribution is used when both samples have at most this many values
and no value is tied."""
MAGNITUDES = ((0.147, "negligible"), (0.33, "small"), (0.474, "medium"))
Values = Sequence[float] | np.ndarray

T_LEVEL = 0.95
"""The level of :func:`t_interval` and :func:`paired_difference`."""


def _array(values: Values, name: str = "values") -> np.ndarray:
    arr = np.asarray(values, dtype=float).ravel()
    if arr.size == 0:
        raise ValueError(f"{name}: at least one value is needed")
    if np.isnan(arr).any():
        raise ValueError(f"{name}: NaN is not a comparable value")
    return arr


@dataclass(frozen=True)
class Spread:
    """Median, quartiles and range of a sample."""

    median: float
    q1: float
    q3: float
    min: float
    max: float
    n: int


def median_iqr(values: Values) -> Spread:
    """Median, first and third quartiles (linear interpolation), min, max and size."""
    arr = _array(values)
    if not np.isfinite(arr).all():
        ordered = np.sort(arr)  # np.percentile turns inf - inf into NaN; ranks do not care
        med, q1, q3 = (_order_quantile(ordered, q) for q in (0.5, 0.25, 0.75))
        return Spread(med, q1, q3, *_ends(arr))
    q1, med, q3 = np.percentile(arr, [25.0, 50.0, 75.0])
    return Spread(float(med), float(q1), float(q3), *_ends(arr))


def _ends(arr: np.ndarray) -> tuple[float, float, int]:
    return float(arr.min()), float(arr.max()), int(arr.size)


def _order_quantile(ordered: np.ndarray, q: float) -> float:
    """Type-7 quantile that stays infinite (instead of NaN) when both neighbours are inf."""
    pos = q * (ordered.size - 1)
    lo, hi = math.floor(pos), math.ceil(pos)
    a, b = float(ordered[lo]), float(ordered[hi])
    if lo == hi or a == b:
        return a
    return a + (pos - lo) * (b - a)


def spread(values: Values) -> dict[str, Any]:
    """Median, quartiles, min, max and n of ``values`` (None where not finite)."""
    s = median_iqr(values)
    return json_ready(dict(s.__dict__))


def json_ready(value: Any) -> Any:
    """Plain JSON: tuples become lists, non-finite floats become None."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def average_ranks(values: Values) -> tuple[np.ndarray, np.ndarray]:
    """1-based ranks with ties given their average rank, and the size of each tie group."""
    arr = _array(values)
    _, inverse, counts = np.unique(arr, return_inverse=True, return_counts=True)
    top = np.cumsum(counts)
    average = top - (counts - 1) / 2.0
    return average[inverse.ravel()], counts


@dataclass(frozen=True)
class MannWhitney:
    """Result of a two-sided Mann-Whitney U test of samples ``a`` and ``b``.

    ``u`` is the statistic of ``a``: the number of pairs (a_i, b_j) with a_i > b_j, ties
    counting one half; ``u = 0`` means every value of ``a`` is below every value of ``b``.
    ``method`` is ``"exact"`` or ``"normal"``.
    """

    u: float
    p: float
    method: str
    n_a: int
    n_b: int


def mann_whitney(a: Values, b: Values) -> MannWhitney:
    """Two-sided Mann-Whitney U test (exact without ties and n <= 20, else normal)."""
    x, y = _array(a, "a"), _array(b, "b")
    n1, n2 = x.size, y.size
    ranks, ties = average_ranks(np.concatenate([x, y]))
    u = float(ranks[:n1].sum() - n1 * (n1 + 1) / 2.0)
    if (ties == 1).all() and max(n1, n2) <= EXACT_MAX_N:
        return MannWhitney(u, _exact_p(round(u), n1, n2), "exact", n1, n2)
    return MannWhitney(u, _normal_p(u, n1, n2, ties), "normal", n1, n2)


def u_distribution(n1: int, n2: int) -> list[int]:
    """``counts[u]``: how many of the C(n1 + n2, n1) orderings give statistic ``u``.

    Recurrence on the largest value: it belongs to sample 1 (and beats all ``j`` values of
    sample 2) or to sample 2 (beats nothing): f(i, j, u) = f(i-1, j, u-j) + f(i, j-1, u).
    Python integers, so the counts are exact.
    """
    rows: list[list[int]] = [[1] for _ in range(n2 + 1)]  # i = 0: U is 0
    for i in range(1, n1 + 1):
        new: list[list[int]] = [[1]]  # j = 0: U is 0
        for j in range(1, n2 + 1):
            out = [0] * (i * j + 1)
            for u, count in enumerate(rows[j]):
                out[u + j] += count
            for u, count in enumerate(new[j - 1]):
                out[u] += count
            new.append(out)
        rows = new
    return rows[n2]


def _exact_p(u: int, n1: int, n2: int) -> float:
    counts = u_distribution(n1, n2)
    total = sum(counts)
    lower = sum(counts[: u + 1])
    upper = sum(counts[u:])
    return min(1.0, 2.0 * min(lower, upper) / total)


def _normal_p(u: float, n1: int, n2: int, ties: np.ndarray) -> float:
    n = n1 + n2
    mean = n1 * n2 / 2.0
    tie_term = float((ties.astype(float) ** 3 - ties).sum()) / (n * (n - 1)) if n > 1 else 0.0
    variance = n1 * n2 / 12.0 * ((n + 1) - tie_term)
    if variance <= 0.0:
        return 1.0  # every value tied: no evidence of any difference
    z = (abs(u - mean) - 0.5) / math.sqrt(variance)
    return min(1.0, math.erfc(z / math.sqrt(2.0)))


def cliffs_delta(a: Values, b: Values) -> float:
    """Cliff's delta: P(a > b) - P(a < b) over all pairs; -1 means ``a`` is always lower."""
    x, y = _array(a, "a"), _array(b, "b")
    greater = int((x[:, None] > y[None, :]).sum())
    less = int((x[:, None] < y[None, :]).sum())
    return (greater - less) / (x.size * y.size)


def magnitude(delta: float) -> str:
    """``negligible``, ``small``, ``medium`` or ``large`` (Romano et al. 2006 thresholds)."""
    size = abs(delta)
    for limit, label in MAGNITUDES:
        if size < limit:
            return label
    return "large"


@dataclass(frozen=True)
class Interval:
    """A bootstrap confidence interval of ``median(a) - median(b)``."""

    estimate: float
    low: float
    high: float
    level: float
    resamples: int
    seed: int


def bootstrap_median_difference(
    a: Values,
    b: Values,
    *,
    level: float = 0.95,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> Interval | None:
    """Percentile bootstrap CI of ``median(a) - median(b)``; None if a value is not finite.

    Each resample draws ``len(a)`` values of ``a`` and ``len(b)`` values of ``b`` with
    replacement (``numpy.random.default_rng(seed)``, ``a`` first); the interval is the
    ``(1 - level) / 2`` and ``(1 + level) / 2`` quantiles of the resampled differences.
    """
    x, y = _array(a, "a"), _array(b, "b")
    if not (np.isfinite(x).all() and np.isfinite(y).all()):
        return None
    if not 0.0 < level < 1.0 or resamples < 1:
        raise ValueError("level must lie in (0, 1) and resamples be at least 1")
    rng = np.random.default_rng(seed)
    med_a = np.median(x[rng.integers(0, x.size, size=(resamples, x.size))], axis=1)
    med_b = np.median(y[rng.integers(0, y.size, size=(resamples, y.size))], axis=1)
    tail = (1.0 - level) / 2.0
    low, high = np.quantile(med_a - med_b, [tail, 1.0 - tail])
    estimate = float(np.median(x) - np.median(y))
    return Interval(estimate, float(low), float(high), level, resamples, seed)


def t_interval(values: Sequence[float], level: float = T_LEVEL) -> tuple[float, float] | None:
    """Student-t confidence interval of the mean (95 % by default); ``None`` for fewer than 2
    values."""
    from scipy.special import stdtrit  # Student's t quantile; scipy.stats costs 1 s more

    if len(values) < 2:
        return None
    arr = np.asarray(values, dtype=float)
    half = float(stdtrit(len(arr) - 1, 0.5 + level / 2)) * float(arr.std(ddof=1))
    half /= math.sqrt(len(arr))
    mean = float(arr.mean())
    return mean - half, mean + half


def paired_difference(design: Sequence[float], standard: Sequence[float]) -> dict[str, Any]:
    """Mean, 95 % CI, paired t-test p and verdict of ``design - standard`` (finite pairs).

    ``verdict`` is ``better`` / ``worse`` when the interval excludes 0, else ``within noise``;
    with fewer than 2 pairs it is ``not tested``."""
    pairs = [
        (a, b)
        for a, b in zip(design, standard, strict=True)
        if math.isfinite(a) and math.isfinite(b)
    ]
    diffs = [a - b for a, b in pairs]
    out: dict[str, Any] = {"difference": None, "ci": None, "p": None, "pairs": len(pairs)}
    if not diffs:
        out["verdict"] = "not tested"
        return out
    out["difference"] = float(np.mean(diffs))
    ci = t_interval(diffs)
    if ci is None:
        out["verdict"] = "not tested"
        return out
    out["ci"] = list(ci)
    if np.ptp(diffs) == 0.0:  # identical differences: the test is undefined, the sign is not
        out["p"] = 0.0 if diffs[0] != 0.0 else 1.0
    else:
        out["p"] = paired_t_p(diffs)
    if ci[1] < 0.0:
        out["verdict"] = "better"
    elif ci[0] > 0.0:
        out["verdict"] = "worse"
    else:
        out["verdict"] = "within noise"
    return out


def paired_t_p(diffs: Sequence[float]) -> float:
    """Two-sided p-value of the paired t-test (Student 1908) of the differences ``diffs``
    (at least 2, not all equal): ``t = mean / (s / sqrt(n))`` on ``n - 1`` degrees of
    freedom, ``p = 2 F(-|t|)``; ``scipy.stats.ttest_rel``'s value to rounding."""
    from scipy.special import stdtr  # Student's t distribution function

    arr = np.asarray(diffs, dtype=float)
    t = float(arr.mean()) / (float(arr.std(ddof=1)) / math.sqrt(arr.size))
    return float(min(1.0, 2.0 * stdtr(arr.size - 1, -abs(t))))


def episode_spread(values: Values) -> dict[str, float | int | None]:
    """Mean, sample standard deviation (ddof 1; None for one value), min and max of the finite
    ``values``, and ``n`` (how many are finite); all None but ``n`` when none is."""
    arr = np.asarray(values, dtype=float).ravel()
    arr = arr[np.isfinite(arr)]
    if arr.size == 0:
        return {"mean": None, "std": None, "min": None, "max": None, "n": 0}
    std = float(arr.std(ddof=1)) if arr.size > 1 else None
    return {
        "mean": float(arr.mean()),
        "std": std,
        "min": float(arr.min()),
        "max": float(arr.max()),
        "n": int(arr.size),
    }


@dataclass(frozen=True)
class Correlation:
    """Spearman's rho of ``n`` pairs and its percentile bootstrap confidence interval
    (``low``, ``high``; NaN where too few resamples had two distinct ranks on each side)."""

    rho: float
    low: float
    high: float
    n: int
    level: float
    resamples: int
    seed: int


def spearman_interval(
    a: Values,
    b: Values,
    *,
    level: float = 0.95,
    resamples: int = BOOTSTRAP_RESAMPLES,
    seed: int = BOOTSTRAP_SEED,
) -> Correlation:
    """Spearman's rank correlation of the pairs ``(a_i, b_i)`` with a bootstrap CI.

    ``math.inf`` (a design that failed) is a value like any other: it ranks after every finite
    one, and the failures of one sample tie with each other (average ranks). ``rho`` is
    ``scipy.stats.spearmanr``'s, NaN when a sample is constant. Each resample draws ``n``
    pairs with replacement (``numpy.random.default_rng(seed)``); the interval is the
    ``(1 - level) / 2`` and ``(1 + level) / 2`` quantiles of the resampled rhos, leaving out
    resamples with a constant sample.
    """
    from scipy.stats import rankdata, spearmanr

    x, y = _array(a, "a"), _array(b, "b")
    if x.size != y.size:
        raise ValueError(f"a has {x.size} values and b {y.size}: Spearman's rho needs pairs")
    if not 0.0 < level < 1.0 or resamples < 1:
        raise ValueError("level must lie in (0, 1) and resamples be at least 1")
    rx, ry = rankdata(x), rankdata(y)  # inf ranks last, ties averaged
    n = x.size
    rho = float(spearmanr(rx, ry).statistic) if n >= 2 and np.ptp(rx) and np.ptp(ry) else math.nan
    rng = np.random.default_rng(seed)
    pick = rng.integers(0, n, size=(resamples, n))
    bx, by = rankdata(x[pick], axis=1), rankdata(y[pick], axis=1)
    bx -= bx.mean(axis=1, keepdims=True)
    by -= by.mean(axis=1, keepdims=True)
    scale = np.sqrt((bx * bx).sum(axis=1) * (by * by).sum(axis=1))
    ok = scale > 0
    rhos = (bx * by).sum(axis=1)[ok] / scale[ok]
    tail = (1.0 - level) / 2.0
    low, high = np.quantile(rhos, [tail, 1.0 - tail]) if rhos.size else (math.nan, math.nan)
    return Correlation(rho, float(low), float(high), int(n), level, resamples, seed)
