"""Statistics for paired experiments: runs of one seed compared seed by seed, and families of
verdicts adjusted for multiplicity.

Runs of the same seed share their random start and their held-out episodes, so two methods
(or two arms of a study) are compared on the per-seed differences ``d_s = a_s - b_s``; the
replicate is the seed, never an episode pooled across seeds.

- :func:`paired_seeds`: for the differences of the finite pairs,

  - the mean and its Student-t 95 % interval, ``mean +- t_{0.975, n-1} s / sqrt(n)``
    (:func:`roachevo.stats.t_interval`);
  - Wilcoxon's signed-rank test, two-sided and exact (Wilcoxon 1945; ``scipy.stats.wilcoxon``,
    ``method="exact"``; zero differences dropped, as Wilcoxon did), the verdict's test;
  - the exact two-sided sign test, ``p = min(1, 2 P(X <= min(k, n - k)))`` for ``k`` positive
    of ``n`` non-zero differences, ``X ~ Binomial(n, 1/2)``;
  - ``min_p``: the smallest two-sided p the signed-rank test can give with ``n`` pairs,
    ``2 / 2^n`` (all differences of one sign): 0.0625 at 5 seeds;
  - ``detectable``: the smallest mean difference the paired t-test detects with 80 % power at
    level 0.05 two-sided, from the observed standard deviation ``s`` of the differences,
    ``(t_{0.975, n-1} + t_{0.80, n-1}) s / sqrt(n)`` (the usual t approximation of the
    noncentral t; Cohen 1988, ch. 2).

- :func:`holm` (Holm 1979) and :func:`benjamini_hochberg` (Benjamini & Hochberg 1995) adjust a
  family's p-values: Holm controls the family-wise error rate (confirmatory tables), BH the
  false discovery rate (exploratory tables, which then say so).

- :func:`verdict` words one adjusted result: ``better`` / ``worse`` only when the adjusted p is
  below ``alpha``; otherwise ``too few seeds to tell`` when the test could not reach ``alpha``
  at all with ``n`` pairs, or could not detect a difference of ``resolution`` (1 % of the
  reference value, by default) at 80 % power; otherwise ``within noise``. :func:`decide` is
  the same rule on plain numbers (a result read back from JSON, or an unpaired one).

- The unpaired fallback, for groups whose runs cannot be matched by seed (different seed
  sets): :func:`min_rank_sum_p`, the smallest two-sided p of the exact Mann-Whitney test,
  ``2 / C(n_a + n_b, n_a)`` (complete separation; 0.0079 at 5 against 5), and
  :func:`detectable_two_sample`, the smallest difference of means Welch's t-test detects with
  80 % power, ``(t_{0.975, v} + t_{0.80, v}) sqrt(s_a^2 / n_a + s_b^2 / n_b)`` on the
  Welch-Satterthwaite degrees of freedom ``v``.

- :func:`detectable_for` is the paired formula on a planned ``n`` and an assumed standard
  deviation of the per-seed differences (``roachevo study --dry-run``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from roachevo.stats import t_interval

ALPHA = 0.05
POWER = 0.80
RESOLUTION = 0.01  # the difference a verdict must be able to see: 1 % of the reference value
SIGNED_RANK = "two-sided exact Wilcoxon signed-rank test of the per-seed differences"
SIGN = "two-sided exact sign test of the per-seed differences"
T_CI = "Student-t 95 % interval of the mean per-seed difference"


@dataclass(frozen=True)
class PairedSeeds:
    """The per-seed comparison of ``a`` against ``b`` (``a - b``; negative: a lower)."""

    n: int  # finite pairs: the seeds compared
    mean: float | None
    ci: tuple[float, float] | None
    p: float | None  # signed-rank p, the verdict's
    sign_p: float | None
    min_p: float | None
    detectable: float | None  # [units of a and b]; None below 2 pairs or for constant d
    positive: int  # differences > 0
    negative: int  # differences < 0

    def as_dict(self) -> dict[str, object]:
        return {
            "n": self.n,
            "mean": self.mean,
            "ci": list(self.ci) if self.ci else None,
            "p": self.p,
            "sign_p": self.sign_p,
            "min_p": self.min_p,
            "detectable": self.detectable,
            "positive": self.positive,
            "negative": self.negative,
            "test": SIGNED_RANK,
            "ci_method": T_CI,
        }


def paired_seeds(a: Sequence[float], b: Sequence[float]) -> PairedSeeds:
    """Compare ``a[i]`` with ``b[i]`` (the same seed); pairs with a non-finite side are left
    out."""
    if len(a) != len(b):
        raise ValueError(f"a has {len(a)} values and b {len(b)}: a paired test needs pairs")
    d = np.array(
        [x - y for x, y in zip(a, b, strict=True) if math.isfinite(x) and math.isfinite(y)],
        dtype=float,
    )
    n = int(d.size)
    positive, negative = int((d > 0).sum()), int((d < 0).sum())
    if n == 0:
        return PairedSeeds(0, None, None, None, None, None, None, 0, 0)
    mean = float(d.mean())
    ci = t_interval(list(d)) if n >= 2 else None
    return PairedSeeds(
        n,
        mean,
        ci,
        signed_rank_p(d),
        sign_test_p(positive, negative),
        min_signed_rank_p(n),
        detectable_difference(d),
        positive,
        negative,
    )


def signed_rank_p(d: np.ndarray) -> float | None:
    """Two-sided exact signed-rank p of ``d``; 1.0 when every difference is 0, None when
    there are none."""
    nonzero = d[d != 0]
    if d.size == 0:
        return None
    if nonzero.size == 0:
        return 1.0
    from scipy.stats import wilcoxon

    return float(wilcoxon(nonzero, method="exact").pvalue)


def sign_test_p(positive: int, negative: int) -> float | None:
    """Exact two-sided sign test of ``positive`` against ``negative`` non-zero differences."""
    n = positive + negative
    if n == 0:
        return None
    k = min(positive, negative)
    tail = sum(math.comb(n, i) for i in range(k + 1)) / 2**n
    return min(1.0, 2.0 * tail)


def min_signed_rank_p(n: int) -> float:
    """The smallest two-sided p of the exact signed-rank (and sign) test with ``n`` pairs."""
    return min(1.0, 2.0 / 2**n)


def detectable_difference(
    d: np.ndarray, alpha: float = ALPHA, power: float = POWER
) -> float | None:
    """Smallest mean difference a paired t-test on ``len(d)`` pairs detects with ``power``."""
    if d.size < 2:
        return None
    s = float(d.std(ddof=1))
    if s == 0.0:
        return None
    return detectable_for(s, int(d.size), alpha, power)


def detectable_for(sd: float, n: int, alpha: float = ALPHA, power: float = POWER) -> float:
    """``(t_{1-alpha/2, n-1} + t_{power, n-1}) sd / sqrt(n)``: the smallest mean difference a
    paired t-test on ``n >= 2`` pairs whose differences have standard deviation ``sd`` detects
    with ``power`` (units of ``sd``)."""
    if n < 2:
        raise ValueError(f"a t-test needs at least 2 pairs, not {n}")
    return _t_sum(n - 1, alpha, power) * sd / math.sqrt(n)


def _t_sum(df: float, alpha: float, power: float) -> float:
    from scipy.special import stdtrit

    return float(stdtrit(df, 1 - alpha / 2)) + float(stdtrit(df, power))


def min_rank_sum_p(n_a: int, n_b: int) -> float:
    """The smallest two-sided p of the exact Mann-Whitney test of ``n_a`` against ``n_b``
    values: every value of one side below every value of the other, ``2 / C(n_a + n_b, n_a)``."""
    return min(1.0, 2.0 / math.comb(n_a + n_b, n_a))


def detectable_two_sample(
    a: Sequence[float], b: Sequence[float], alpha: float = ALPHA, power: float = POWER
) -> float | None:
    """Smallest difference of means Welch's two-sample t-test detects with ``power`` (the
    unpaired fallback; finite values only); None below 2 values a side or with no spread."""
    x = np.array([v for v in a if math.isfinite(v)], dtype=float)
    y = np.array([v for v in b if math.isfinite(v)], dtype=float)
    if min(x.size, y.size) < 2:
        return None
    va, vb = float(x.var(ddof=1)) / x.size, float(y.var(ddof=1)) / y.size
    if va + vb == 0.0:
        return None
    df = (va + vb) ** 2 / (va**2 / (x.size - 1) + vb**2 / (y.size - 1))
    return _t_sum(df, alpha, power) * math.sqrt(va + vb)


def holm(p: Sequence[float | None]) -> list[float | None]:
    """Holm's step-down adjusted p-values (None stays None and is not counted)."""
    index = [i for i, v in enumerate(p) if v is not None]
    m = len(index)
    out: list[float | None] = [None] * len(p)
    running = 0.0
    for rank, i in enumerate(sorted(index, key=lambda j: p[j])):  # type: ignore[arg-type, return-value]
        value = p[i]
        assert value is not None
        running = max(running, min(1.0, (m - rank) * value))
        out[i] = running
    return out


def benjamini_hochberg(p: Sequence[float | None]) -> list[float | None]:
    """Benjamini-Hochberg adjusted p-values (q-values); None stays None."""
    index = [i for i, v in enumerate(p) if v is not None]
    m = len(index)
    out: list[float | None] = [None] * len(p)
    running = 1.0
    ordered = sorted(index, key=lambda j: p[j], reverse=True)  # type: ignore[arg-type, return-value]
    for position, i in enumerate(ordered):
        value = p[i]
        assert value is not None
        rank = m - position  # 1-based rank in ascending order
        running = min(running, value * m / rank)
        out[i] = min(1.0, running)
    return out


def verdict(
    result: PairedSeeds,
    adjusted_p: float | None,
    reference: float | None = None,
    *,
    alpha: float = ALPHA,
    resolution: float = RESOLUTION,
    lower_is_better: bool = True,
    replicates: str = "seeds",
) -> str:
    """``better`` / ``worse`` (a against b) after adjustment, else ``too few seeds to tell``
    (``replicates`` names what was paired: seeds, or a run's episodes) or ``within noise``
    (see the module docstring); ``not tested`` below 2 pairs."""
    return decide(
        result.mean,
        adjusted_p,
        n=result.n,
        min_p=result.min_p,
        detectable=result.detectable,
        reference=reference,
        alpha=alpha,
        resolution=resolution,
        lower_is_better=lower_is_better,
        replicates=replicates,
    )


def decide(
    difference: float | None,
    adjusted_p: float | None,
    *,
    n: int,
    min_p: float | None,
    detectable: float | None,
    reference: float | None = None,
    alpha: float = ALPHA,
    resolution: float = RESOLUTION,
    lower_is_better: bool = True,
    replicates: str = "seeds",
) -> str:
    """:func:`verdict`'s rule on plain numbers: ``difference`` is a minus b, ``n`` the
    replicates (the smaller side of an unpaired comparison), ``min_p`` the smallest p its test
    can give, ``detectable`` its smallest difference detectable at 80 % power."""
    if n < 2 or difference is None:
        return "not tested"
    if adjusted_p is not None and adjusted_p < alpha and difference != 0.0:
        a_lower = difference < 0.0
        return "better" if a_lower == lower_is_better else "worse"
    too_few = f"too few {replicates} to tell"
    if min_p is not None and min_p >= alpha:
        return too_few
    if reference is not None and detectable is not None:
        return too_few if detectable > resolution * abs(reference) else "within noise"
    return "within noise"
