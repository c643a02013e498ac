"""Paired statistics over seeds (roachevo.paired), each checked against an independent
computation: scipy's tests, an enumeration of signs, a simulation, adjustments by hand."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import stats

from roachevo.paired import (
    benjamini_hochberg,
    decide,
    detectable_difference,
    detectable_for,
    detectable_two_sample,
    holm,
    min_rank_sum_p,
    min_signed_rank_p,
    paired_seeds,
    sign_test_p,
    verdict,
)


def test_five_of_five_seeds_cannot_reach_0_05() -> None:
    """The report's Eq. 3.3 comparison: lower in 5 of 5 seeds is p = 0.0625, not 0.31."""
    a = [0.30, 0.31, 0.29, 0.33, 0.30]
    b = [0.32, 0.34, 0.30, 0.36, 0.31]
    result = paired_seeds(a, b)
    assert (result.n, result.negative, result.positive) == (5, 5, 0)
    assert result.p == pytest.approx(0.0625) and result.sign_p == pytest.approx(0.0625)
    assert result.min_p == 0.0625
    assert verdict(result, holm([result.p])[0]) == "too few seeds to tell"


def test_signed_rank_equals_a_brute_force_enumeration_of_signs() -> None:
    rng = np.random.default_rng(3)
    for n in range(1, 9):
        d = rng.normal(0.2, 1.0, n)
        observed = sum(r for r, x in zip(stats.rankdata(np.abs(d)), d, strict=True) if x > 0)
        ranks = stats.rankdata(np.abs(d))
        total = ranks.sum()
        sums = [
            sum(r for r, s in zip(ranks, signs, strict=True) if s)
            for signs in itertools.product([0, 1], repeat=n)
        ]
        low = min(observed, total - observed)
        expected = min(1.0, 2 * sum(s <= low + 1e-12 for s in sums) / 2**n)
        assert paired_seeds(list(d), [0.0] * n).p == pytest.approx(expected)


def test_sign_test_is_the_binomial_test() -> None:
    for pos, neg in [(5, 0), (4, 1), (3, 2), (9, 1), (0, 7), (10, 10)]:
        expected = stats.binomtest(pos, pos + neg, 0.5).pvalue
        assert sign_test_p(pos, neg) == pytest.approx(expected)
    assert min_signed_rank_p(5) == 0.0625 and min_signed_rank_p(10) == pytest.approx(2 / 1024)


def test_the_interval_is_the_t_interval_of_the_differences_and_non_finite_pairs_drop() -> None:
    a = [1.0, 2.0, math.inf, 4.0, 3.5]
    b = [0.5, 2.5, 1.0, 3.0, 3.0]
    result = paired_seeds(a, b)
    d = np.array([0.5, -0.5, 1.0, 0.5])
    half = stats.t.ppf(0.975, 3) * d.std(ddof=1) / 2
    assert result.n == 4 and result.mean == pytest.approx(d.mean())
    assert result.ci == pytest.approx((d.mean() - half, d.mean() + half))


def test_detectable_difference_has_80_percent_power_by_simulation() -> None:
    """At the returned difference, a paired t-test at 0.05 rejects about 80 % of the time
    (the t approximation is slightly optimistic at small n)."""
    rng = np.random.default_rng(0)
    observed = np.linspace(-1.0, 1.0, 10)
    delta = detectable_difference(observed)
    assert delta is not None
    s = float(observed.std(ddof=1))
    trials = 4000
    hits = sum(
        stats.ttest_1samp(rng.normal(delta, s, observed.size), 0.0).pvalue < 0.05
        for _ in range(trials)
    )
    assert 0.74 < hits / trials < 0.84


def test_holm_and_bh_match_published_adjustments() -> None:
    """Holm: sorted p times 4, 3, 2, 1, kept monotone; BH: p times m / rank, kept monotone
    from the top (worked by hand)."""
    p = [0.01, 0.04, 0.03, 0.005, None]
    assert holm(p) == pytest.approx([0.03, 0.06, 0.06, 0.02, None])
    assert benjamini_hochberg(p) == pytest.approx([0.02, 0.04, 0.04, 0.02, None])
    assert holm([0.5, 0.9]) == [1.0, 1.0]


def test_verdicts_follow_the_adjusted_p_and_the_power() -> None:
    rng = np.random.default_rng(1)
    b = list(rng.normal(1.0, 0.001, 12))
    better = paired_seeds([x - 0.05 for x in b], b)
    assert verdict(better, better.p, reference=1.0) == "better"
    assert verdict(better, 0.2, reference=1.0) == "within noise"  # adjusted away: not better
    worse = paired_seeds([x + 0.05 for x in b], b)
    assert verdict(worse, worse.p, reference=1.0) == "worse"
    noisy = paired_seeds(list(rng.normal(1.0, 0.2, 12)), b)
    assert verdict(noisy, noisy.p, reference=1.0) == "too few seeds to tell"  # cannot see 1 %
    assert verdict(paired_seeds([1.0], [2.0]), None) == "not tested"


def test_the_unpaired_fallback_limits_match_scipy_and_a_simulation() -> None:
    # complete separation of 5 against 5 is the exact Mann-Whitney test's smallest p
    a, b = [0.10, 0.12, 0.11, 0.09, 0.13], [0.15, 0.14, 0.16, 0.18, 0.17]
    smallest = stats.mannwhitneyu(a, b, method="exact").pvalue
    assert min_rank_sum_p(5, 5) == pytest.approx(smallest) == pytest.approx(2 / 252)
    assert min_rank_sum_p(2, 2) == pytest.approx(1 / 3)
    # Welch's t-test at the detectable difference rejects in about 80 % of samples drawn with
    # the observed standard deviations
    rng = np.random.default_rng(11)
    x, y = rng.normal(0.0, 1.0, 12), rng.normal(0.0, 2.0, 9)
    delta = detectable_two_sample(list(x), list(y))
    assert delta is not None
    sx, sy = float(x.std(ddof=1)), float(y.std(ddof=1))
    hits = sum(
        stats.ttest_ind(rng.normal(delta, sx, 12), rng.normal(0.0, sy, 9), equal_var=False).pvalue
        < 0.05
        for _ in range(3000)
    )
    assert 0.76 <= hits / 3000 <= 0.84
    assert detectable_two_sample([1.0], [1.0, 2.0]) is None
    assert detectable_two_sample([1.0, 1.0], [2.0, 2.0]) is None


def test_detectable_for_is_the_paired_formula_on_a_planned_n() -> None:
    d = np.array([0.01, -0.02, 0.015, 0.0, 0.03])
    assert detectable_for(float(d.std(ddof=1)), 5) == pytest.approx(detectable_difference(d))
    with pytest.raises(ValueError):
        detectable_for(1.0, 1)


def test_decide_is_verdict_on_plain_numbers() -> None:
    result = paired_seeds([0.30, 0.31, 0.29, 0.33, 0.30], [0.32, 0.34, 0.30, 0.36, 0.31])
    numbers = {"n": result.n, "min_p": result.min_p, "detectable": result.detectable}
    for adjusted in (0.01, 0.0625, 0.5):
        assert decide(result.mean, adjusted, **numbers, reference=0.3) == verdict(
            result, adjusted, reference=0.3
        )
    # an unpaired 5 against 5 can reach 0.05: a small spread is 'within noise', a large one not
    assert decide(0.001, 0.4, n=5, min_p=2 / 252, detectable=0.001, reference=0.3) == (
        "within noise"
    )
    assert decide(0.001, 0.4, n=5, min_p=2 / 252, detectable=0.05, reference=0.3) == (
        "too few seeds to tell"
    )
    assert decide(-0.02, 0.004, n=5, min_p=2 / 252, detectable=0.01, lower_is_better=False) == (
        "worse"
    )
