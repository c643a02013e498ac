"""Statistics for comparing optimisers over seeds, in numpy only (no scipy needed).

Lower is better for every objective roachevo compares. The functions take plain sequences of
floats (``math.inf`` allowed: a run whose every evaluation failed) and return plain numbers:

- :func:`median_iqr`: median and quartiles (numpy's default linear interpolation, Hyndman and
  Fan's type 7, the same as R's ``quantile`` default).
- :func:`mann_whitney`: the two-sided Mann-Whitney U test, exact for small samples without
  ties, normal approximation with tie and continuity correction otherwise.
- :func:`cliffs_delta` and :func:`magnitude`: Cliff's delta and its verbal label (Romano et al.
  2006 thresholds 0.147 / 0.33 / 0.474).
- :func:`bootstrap_median_difference`: percentile bootstrap confidence interval of
  ``median(a) - median(b)``, each sample resampled with replacement, from a fixed seed.
- :func:`sentence`: a pair in plain words; a difference whose confidence interval contains 0
  is called "within noise" first, whatever its effect size.
- :func:`episode_spread`: mean, standard deviation and range of per-episode values.

The formulas are spelled out in ``docs/compare.md``.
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


METHODS = {
    # what each number of comparison.json is; printed into it under "statistics"
    "final_objective": "validated objective (the validated best design's held-out mean, "
    "validation.json) of a validated run, else the search objective (best so far after the "
    "run's last finished generation); 'objective' of each group and pair says which",
    "within_noise": "the bootstrap CI of the difference contains 0: the sentence says 'within "
    "noise' first, whatever the effect size",
    "spread": "median and quartiles over seeds (linear interpolation, numpy's default)",
    "difference": "median(a) - median(b) of the final objectives; negative: a is better",
    "ci": f"percentile bootstrap, {BOOTSTRAP_RESAMPLES} resamples of each group's seeds "
    f"with replacement, numpy default_rng({BOOTSTRAP_SEED})",
    "ci_level": 0.95,
    "test": f"two-sided Mann-Whitney U of a's final objectives vs b's; exact without ties and "
    f"n <= {EXACT_MAX_N}, else normal approximation with tie and continuity correction",
    "effect_size": "Cliff's delta = P(a > b) - P(a < b); |d| < 0.147 negligible, < 0.33 small, "
    "< 0.474 medium, else large (Romano et al. 2006)",
}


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


@dataclass(frozen=True)
class Sample:
    """Final objectives of one group, with the run seed of each (None when unknown)."""

    label: str
    values: tuple[float, ...]
    seeds: tuple[int | None, ...]


def wins(a: Sample, b: Sample, higher_is_better: bool = False) -> dict[str, Any]:
    """How often ``a`` is better (lower, or higher with ``higher_is_better``): seed by seed
    when both have the same seeds (each once), else over all pairings of a value of ``a`` with
    a value of ``b``."""

    def better(x: float, y: float) -> bool:
        return x > y if higher_is_better else x < y

    by_a = dict(zip(a.seeds, a.values, strict=True))
    by_b = dict(zip(b.seeds, b.values, strict=True))
    paired = (
        None not in by_a
        and len(by_a) == len(a.values)
        and len(by_b) == len(b.values)
        and by_a.keys() == by_b.keys()
    )
    if paired:
        count = sum(better(by_a[s], by_b[s]) for s in by_a)
        return {"wins": count, "of": len(by_a), "by_seed": True}
    count = sum(better(x, y) for x in a.values for y in b.values)
    return {"wins": count, "of": len(a.values) * len(b.values), "by_seed": False}


def _no_test(a: Sample, b: Sample) -> str:
    single = [s.label for s in (a, b) if len(s.values) < 2]
    who = " and ".join(single)
    verb = "has" if len(single) == 1 else "each have"
    return f"no test is possible with one seed ({who} {verb} a single run)"


def compare_samples(
    a: Sample, b: Sample, quantity: str = "objective", *, higher_is_better: bool = False
) -> dict[str, Any]:
    """Everything compare reports for a pair: medians, difference, CI, test, effect, words.

    ``quantity`` names what the values are (``"validated objective"``, ...) in the sentence
    and under ``"objective"``. The CI, the test and the effect size need at least two values
    on each side; otherwise ``test`` says why there is none. ``within_noise`` is whether the
    CI contains 0 (None without a CI). Non-finite numbers become None (plain JSON). Lower is
    better unless ``higher_is_better`` (a hypervolume): then the pair says so under
    ``"higher_is_better"`` and its wins and words count higher values as better.
    """
    med_a, med_b = median_iqr(a.values).median, median_iqr(b.values).median
    difference = med_a - med_b
    pair: dict[str, Any] = {
        "a": a.label,
        "b": b.label,
        "objective": quantity,
        "n_a": len(a.values),
        "n_b": len(b.values),
        "median_a": med_a,
        "median_b": med_b,
        "difference": difference if math.isfinite(difference) else None,
        "wins": wins(a, b, higher_is_better),
        "ci": None,
        "mann_whitney": None,
        "cliffs_delta": None,
        "magnitude": None,
        "test": None,
        "within_noise": None,
    }
    if higher_is_better:
        pair["higher_is_better"] = True
    if min(len(a.values), len(b.values)) < 2:
        pair["test"] = _no_test(a, b)
    else:
        interval = bootstrap_median_difference(a.values, b.values)
        if interval is not None:
            pair["ci"] = {"low": interval.low, "high": interval.high, "level": interval.level}
            pair["within_noise"] = interval.low <= 0.0 <= interval.high
        test = mann_whitney(a.values, b.values)
        pair["mann_whitney"] = {"u": test.u, "p": test.p, "method": test.method}
        pair["cliffs_delta"] = cliffs_delta(a.values, b.values)
        pair["magnitude"] = magnitude(pair["cliffs_delta"])
    pair["sentence"] = sentence(pair)
    return json_ready(pair)


def shared_decimals(*values: float | None) -> list[str]:
    """Format values with one number of decimals: 3 significant digits of the largest."""
    finite = [abs(v) for v in values if v is not None and math.isfinite(v) and v != 0]
    decimals = max(0, 2 - math.floor(math.log10(max(finite)))) if finite else 3
    return ["n/a" if v is None or not math.isfinite(v) else f"{v:.{decimals}f}" for v in values]


def _head(pair: dict[str, Any]) -> str:
    a, b, won = pair["a"], pair["b"], pair["wins"]
    quantity = pair.get("objective", "objective")
    higher = pair.get("higher_is_better", False)
    if won["of"] == 1:
        diff = pair["difference"]
        if diff is None or diff == 0:
            return f"{a} and {b} reach the same {quantity}"
        relation = "better than" if (diff > 0) == higher else "worse than"
        return f"{a} is {relation} {b} on the {quantity} ({_better(pair)} is better)"
    unit = "seeds" if won["by_seed"] else "pairings of their runs"
    ci = pair["ci"]
    if ci is not None and (ci["low"] > 0.0) != higher:
        # a CI reaches here only when it excludes 0: b is better beyond noise, so name b first
        # (never "a is better than b in 1 of 4 seeds")
        return (
            f"{b} is better than {a} on the {quantity}; "
            f"{a} is {_better(pair)} in {won['wins']} of {won['of']} {unit}"
        )
    return f"{a} is better than {b} in {won['wins']} of {won['of']} {unit} on the {quantity}"


def _noise_head(pair: dict[str, Any]) -> list[str]:
    """The opening of a pair whose CI contains 0: "within noise" comes first."""
    a, b, won, ci = pair["a"], pair["b"], pair["wins"], pair["ci"]
    diff, low, high = shared_decimals(pair["difference"], ci["low"], ci["high"])
    unit = "seeds" if won["by_seed"] else "pairings of their runs"
    return [
        f"within noise: {a} vs {b} on the {pair.get('objective', 'objective')}, median "
        f"difference {diff} (95 % CI {low} to {high}, which contains 0)",
        f"{a} is {_better(pair)} in {won['wins']} of {won['of']} {unit}",
    ]


def _better(pair: dict[str, Any]) -> str:
    return "higher" if pair.get("higher_is_better") else "lower"


def sentence(pair: dict[str, Any]) -> str:
    """The pair's result in plain words, from a's side (lower is better unless the pair
    says ``higher_is_better``)."""
    ci = pair["ci"]
    if pair.get("within_noise"):
        parts = _noise_head(pair)
    elif ci:
        diff, low, high = shared_decimals(pair["difference"], ci["low"], ci["high"])
        parts = [_head(pair), f"median difference {diff} (95 % CI {low} to {high})"]
    elif pair["n_a"] == pair["n_b"] == 1:
        parts = [_head(pair), f"difference {shared_decimals(pair['difference'])[0]}"]
    else:
        parts = [_head(pair), f"median difference {shared_decimals(pair['difference'])[0]}"]
    test = pair["mann_whitney"]
    if test is None:
        parts.append(str(pair["test"]))
    else:
        parts.append(f"Mann-Whitney U = {test['u']:g}, p = {test['p']:.2g} ({test['method']})")
        parts.append(f"Cliff's delta = {pair['cliffs_delta']:.2f} ({pair['magnitude']})")
    return "; ".join(parts)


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
