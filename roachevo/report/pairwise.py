"""Two groups of runs compared for a report, following the design of the experiment.

Runs of the same seed share their random start and their held-out episodes, so two groups
whose runs can be matched seed for seed are **paired**: :func:`compare_samples` compares them
on the per-seed differences with :func:`roachevo.paired.paired_seeds` (the t-interval of the
mean difference, the exact signed-rank test, the exact sign test beside it). Only groups that
cannot be matched (a run of unknown seed, a seed twice, different seed sets) are compared
**unpaired**: the bootstrap interval of the median difference and the Mann-Whitney U test of
:mod:`roachevo.stats`; the pair says which, and why, under ``pairing``.

A table of pairs is one family: :func:`adjust_family` adds Holm-adjusted p-values beside the
raw ones and words each pair's verdict from its adjusted p (:func:`roachevo.paired.decide`):
``better`` / ``worse`` only below 0.05 after adjustment, ``too few seeds to tell`` where the
test could not reach 0.05 with these seeds or could not detect a 1 % difference at 80 %
power, else ``within noise``. :func:`sentence` words a pair. The formulas are spelled out in
``docs/compare.md``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from roachevo.paired import (
    ALPHA,
    POWER,
    RESOLUTION,
    SIGN,
    SIGNED_RANK,
    T_CI,
    decide,
    detectable_two_sample,
    holm,
    min_rank_sum_p,
    paired_seeds,
)
from roachevo.stats import (
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    EXACT_MAX_N,
    bootstrap_median_difference,
    cliffs_delta,
    json_ready,
    magnitude,
    mann_whitney,
    median_iqr,
)

PAIRED = "paired by seed"
UNPAIRED = "unpaired"
MANN_WHITNEY = "two-sided Mann-Whitney U test of a's values against b's"
BOOTSTRAP = "percentile bootstrap 95 % interval of median(a) - median(b)"
HOLM = "Holm"

METHODS = {
    # what each number of comparison.json is; printed into it under "statistics"
    "final_objective": "validated objective (the validated best design's held-out mean, "
    "validation.json) of a validated run, else the search objective (best so far after the "
    "run's last finished generation); 'objective' of each group and pair says which",
    "design": f"'{PAIRED}' when both groups have the same seeds, each once (runs of one seed "
    f"share their start and held-out episodes), else '{UNPAIRED}'; 'pairing' says why",
    "spread": "median and quartiles over seeds (linear interpolation, numpy's default)",
    "difference": "paired: the mean of the per-seed differences a - b; unpaired: "
    "median(a) - median(b); negative: a is lower ('difference_of' says which)",
    "ci": f"paired: {T_CI}; unpaired: percentile bootstrap, {BOOTSTRAP_RESAMPLES} resamples "
    f"of each group's seeds with replacement, numpy default_rng({BOOTSTRAP_SEED})",
    "ci_level": 0.95,
    "test": f"paired: {SIGNED_RANK} (the verdict's), with the {SIGN} beside it; unpaired: "
    f"{MANN_WHITNEY}, exact without ties and n <= {EXACT_MAX_N}, else normal approximation "
    "with tie and continuity correction",
    "p_adjusted": "Holm's step-down adjustment (Holm 1979) over the family: every pair one "
    "compare prints (final objectives and hypervolumes); 'family' names it",
    "verdict": f"better / worse: adjusted p below {ALPHA}; too few seeds to tell: the test "
    f"cannot give an adjusted p below {ALPHA} with these seeds in this family (min_p_adjusted), "
    "or cannot detect a difference of "
    f"{RESOLUTION * 100:g} % of b's median at {POWER * 100:g} % power (detectable); else "
    "within noise; not tested below 2 seeds a side",
    "within_noise": "true when the verdict is neither better nor worse (within noise, or too "
    "few seeds to tell), null when nothing was tested",
    "min_p": "the smallest p the test can give with these seeds: 2 / 2^n paired (0.0625 at "
    "5 seeds), 2 / C(n_a + n_b, n_a) unpaired (0.0079 at 5 against 5)",
    "min_p_adjusted": "the smallest adjusted p the pair can get in its family: Holm's "
    "adjustment of the family's min_p values ('too few seeds to tell' when not below the level)",
    "detectable": f"the smallest difference detectable at {POWER * 100:g} % power, level "
    f"{ALPHA}: paired (t_0.975 + t_0.80) s_d / sqrt(n) from the per-seed differences' standard "
    "deviation s_d; unpaired, Welch's (t_0.975 + t_0.80) sqrt(s_a^2/n_a + s_b^2/n_b)",
    "effect_size": "Cliff's delta = P(a > b) - P(a < b) over all pairings (descriptive); "
    "|d| < 0.147 negligible, < 0.33 small, < 0.474 medium, else large (Romano et al. 2006)",
}


@dataclass(frozen=True)
class Sample:
    """Final objectives of one group, with the run seed of each (None when unknown)."""

    label: str
    values: tuple[float, ...]
    seeds: tuple[int | None, ...]


def _seed_list(seeds: Sequence[int]) -> str:
    ordered = sorted(seeds)
    if len(ordered) > 2 and ordered == list(range(ordered[0], ordered[-1] + 1)):
        return f"{ordered[0]}-{ordered[-1]}"
    return ", ".join(map(str, ordered))


def pairing(a: Sample, b: Sample) -> tuple[bool, str]:
    """Whether ``a`` and ``b`` pair by seed (the same seeds, each once), and why or why not."""
    known: list[list[int]] = []
    for s in (a, b):
        seeds = [x for x in s.seeds if x is not None]
        if len(seeds) < len(s.seeds):
            return False, f"a run of {s.label} has no seed"
        twice = sorted({x for x in seeds if seeds.count(x) > 1})
        if twice:
            return False, f"{s.label} has seed {_seed_list(twice)} more than once"
        known.append(seeds)
    seeds_a, seeds_b = set(known[0]), set(known[1])
    if seeds_a != seeds_b:
        parts = [
            f"seed(s) {_seed_list(list(only))} of {s.label} have no match"
            for only, s in ((seeds_a - seeds_b, a), (seeds_b - seeds_a, b))
            if only
        ]
        return False, "the seed sets differ: " + "; ".join(parts)
    return True, f"the same {len(seeds_a)} seeds ({_seed_list(list(seeds_a))}) in both"


def wins(a: Sample, b: Sample, higher_is_better: bool = False) -> dict[str, Any]:
    """How often ``a`` is better (lower, or higher with ``higher_is_better``): seed by seed
    when both have the same seeds (each once), else over all pairings of a value of ``a`` with
    a value of ``b``."""

    def better(x: float, y: float) -> bool:
        return x > y if higher_is_better else x < y

    if pairing(a, b)[0]:
        by_a = dict(zip(a.seeds, a.values, strict=True))
        by_b = dict(zip(b.seeds, b.values, strict=True))
        count = sum(better(by_a[s], by_b[s]) for s in by_a)
        return {"wins": count, "of": len(by_a), "by_seed": True}
    count = sum(better(x, y) for x in a.values for y in b.values)
    return {"wins": count, "of": len(a.values) * len(b.values), "by_seed": False}


def _no_test(a: Sample, b: Sample) -> str:
    single = [s.label for s in (a, b) if len(s.values) < 2]
    who = " and ".join(single)
    verb = "has" if len(single) == 1 else "each have"
    return f"no test is possible with one seed ({who} {verb} a single run)"


def _paired(pair: dict[str, Any], a: Sample, b: Sample) -> None:
    """The paired analysis of the per-seed differences into ``pair``."""
    by_b = dict(zip(b.seeds, b.values, strict=True))
    result = paired_seeds(list(a.values), [by_b[s] for s in a.seeds])
    pair.update(
        paired=result.as_dict(),
        difference=result.mean,
        difference_of="mean of the per-seed differences a - b",
        p=result.p,
        min_p=result.min_p,
        detectable=result.detectable,
        n=result.n,
        test_used=f"{PAIRED}: {SIGNED_RANK}",
    )
    if result.ci is not None:
        pair["ci"] = {"low": result.ci[0], "high": result.ci[1], "level": 0.95, "method": T_CI}
    left_out = len(a.values) - result.n
    if left_out:
        pair["left_out"] = left_out
    if result.n < 2:
        pair["test"] = (
            f"no test is possible: {result.n} seed(s) with a finite value on both sides "
            "(a failed run is left out of a paired test)"
        )


def _unpaired(pair: dict[str, Any], a: Sample, b: Sample) -> None:
    """The unpaired analysis (bootstrap CI of the median difference, Mann-Whitney U)."""
    interval = bootstrap_median_difference(a.values, b.values)
    if interval is not None:
        pair["ci"] = {
            "low": interval.low,
            "high": interval.high,
            "level": interval.level,
            "method": BOOTSTRAP,
        }
    test = mann_whitney(a.values, b.values)
    pair.update(
        mann_whitney={"u": test.u, "p": test.p, "method": test.method},
        p=test.p,
        min_p=min_rank_sum_p(len(a.values), len(b.values)),
        detectable=detectable_two_sample(a.values, b.values),
        n=min(len(a.values), len(b.values)),
        test_used=f"{UNPAIRED} ({pair['pairing']}): {MANN_WHITNEY}",
    )


def compare_samples(
    a: Sample, b: Sample, quantity: str = "objective", *, higher_is_better: bool = False
) -> dict[str, Any]:
    """Everything compare reports for a pair: medians, difference, CI, test, power, words.

    Paired by seed when :func:`pairing` allows, else unpaired (module docstring). ``quantity``
    names what the values are (``"validated objective"``, ...) in the sentence and under
    ``"objective"``. A test needs at least two values on each side; otherwise ``test`` says
    why there is none. Alone, the pair is a family of one (``p_adjusted`` equals ``p``);
    :func:`adjust_family` adjusts a table of pairs. Non-finite numbers become None (plain
    JSON). Lower is better unless ``higher_is_better`` (a hypervolume): then the pair says so
    under ``"higher_is_better"`` and its wins and words count higher values as better.
    """
    med_a, med_b = median_iqr(a.values).median, median_iqr(b.values).median
    difference = med_a - med_b
    paired, why = pairing(a, b)
    pair: dict[str, Any] = {
        "a": a.label,
        "b": b.label,
        "objective": quantity,
        "n_a": len(a.values),
        "n_b": len(b.values),
        "median_a": med_a,
        "median_b": med_b,
        "difference": difference if math.isfinite(difference) else None,
        "difference_of": "median(a) - median(b)",
        "wins": wins(a, b, higher_is_better),
        "design": PAIRED if paired else UNPAIRED,
        "pairing": why,
        "paired": None,
        "ci": None,
        "mann_whitney": None,
        "cliffs_delta": None,
        "magnitude": None,
        "test": None,
        "test_used": None,
        "n": min(len(a.values), len(b.values)),
        "p": None,
        "min_p": None,
        "detectable": None,
        "within_noise": None,
    }
    if higher_is_better:
        pair["higher_is_better"] = True
    if min(len(a.values), len(b.values)) < 2:
        pair["test"] = _no_test(a, b)
    else:
        (_paired if paired else _unpaired)(pair, a, b)
        pair["cliffs_delta"] = cliffs_delta(a.values, b.values)
        pair["magnitude"] = magnitude(pair["cliffs_delta"])
    [pair] = adjust_family([json_ready(pair)])
    return pair


def family_text(count: int, what: str = "") -> str:
    """``Holm-adjusted over N comparisons`` (and what the family is)."""
    noun = "comparison" if count == 1 else "comparisons"
    return f"Holm-adjusted over {count} {noun}" + (f" ({what})" if what else "")


def adjust_family(pairs: list[dict[str, Any]], what: str = "") -> list[dict[str, Any]]:
    """Holm-adjust the p-values of ``pairs`` (one family: ``what`` says which) in place:
    ``p_adjusted``, ``family``, then each pair's ``verdict``, ``within_noise`` and
    ``sentence`` from its adjusted p. Pairs without a test keep ``p_adjusted`` None. A member
    that is no pair of :func:`compare_samples` (a dict with ``p`` and ``min_p``, a correlation
    say) gets its ``p_adjusted`` and ``family`` only."""
    adjusted = holm([p.get("p") for p in pairs])
    # the smallest adjusted p each pair could get: Holm over the family's smallest p-values
    attainable = holm([p.get("min_p") if p.get("p") is not None else None for p in pairs])
    count = sum(v is not None for v in adjusted)
    for pair, p_adjusted, min_p in zip(pairs, adjusted, attainable, strict=True):
        pair["p_adjusted"] = p_adjusted
        pair["min_p_adjusted"] = min_p
        pair["family"] = family_text(count, what)
        pair["family_size"] = count
        if "wins" not in pair:  # another test of the family (a correlation, say): p only
            continue
        # the value 1 % of which the pair must be able to see: b's median unless the pair
        # names another ("resolution_reference"; None: a test of the sign only)
        reference = pair.get("resolution_reference", pair.get("median_b"))
        pair["verdict"] = decide(
            pair.get("difference") if pair.get("test") is None else None,
            p_adjusted,
            n=int(pair.get("n") or 0),
            min_p=min_p,
            detectable=pair.get("detectable"),
            reference=reference if isinstance(reference, int | float) else None,
            lower_is_better=not pair.get("higher_is_better", False),
        )
        tested = pair["verdict"] != "not tested"
        pair["within_noise"] = pair["verdict"] not in ("better", "worse") if tested else None
        pair["sentence"] = sentence(pair)
    return pairs


def shared_decimals(*values: float | None) -> list[str]:
    """Format values with one number of decimals: 3 significant digits of the largest."""
    finite = [abs(v) for v in values if v is not None and math.isfinite(v) and v != 0]
    decimals = max(0, 2 - math.floor(math.log10(max(finite)))) if finite else 3
    return ["n/a" if v is None or not math.isfinite(v) else f"{v:.{decimals}f}" for v in values]


def _better(pair: dict[str, Any]) -> str:
    return "higher" if pair.get("higher_is_better") else "lower"


def _replicates(pair: dict[str, Any]) -> str:
    """What a paired pair's replicates are called: seeds, unless the pair says otherwise."""
    return str(pair.get("replicates", "seeds"))


def _unit(pair: dict[str, Any]) -> str:
    return _replicates(pair) if pair["wins"]["by_seed"] else "pairings of their runs"


def _head(pair: dict[str, Any]) -> str:
    """The opening: the verdict first (the better one named first when there is one)."""
    a, b, verdict = pair["a"], pair["b"], pair["verdict"]
    quantity = pair.get("objective", "objective")
    if verdict == "better":
        return f"{a} is better than {b} on the {quantity}"
    if verdict == "worse":
        return f"{b} is better than {a} on the {quantity}"
    return f"{verdict}: {a} vs {b} on the {quantity}"


def _untested_head(pair: dict[str, Any]) -> str:
    """One run a side: which is better on this one number, no test."""
    a, b, won = pair["a"], pair["b"], pair["wins"]
    quantity = pair.get("objective", "objective")
    diff = pair["difference"]
    if won["of"] == 1:
        if diff is None or diff == 0:
            return f"{a} and {b} reach the same {quantity}"
        relation = (
            "better than" if (diff > 0) == pair.get("higher_is_better", False) else ("worse than")
        )
        return f"{a} is {relation} {b} on the {quantity} ({_better(pair)} is better)"
    counted = f"{won['wins']} of {won['of']} {_unit(pair)}"
    return f"{a} is {_better(pair)} than {b} in {counted} on the {quantity}"


def _power(pair: dict[str, Any]) -> str:
    """What the seeds could have shown: the smallest p and the detectable difference."""
    parts = []
    min_p, detectable = pair.get("min_p"), pair.get("detectable")
    least, count = pair.get("min_p_adjusted"), pair.get("family_size", 1)
    seeds = (
        f"{pair['n']} {_replicates(pair)}"
        if pair["design"] == PAIRED
        else (f"{pair['n_a']} against {pair['n_b']} seeds")
    )
    if min_p is not None and min_p >= ALPHA:
        parts.append(f"{seeds} cannot give p below {min_p:.3g}")
    elif least is not None and least >= ALPHA:
        parts.append(f"{seeds} in {count} comparisons cannot give an adjusted p below {least:.3g}")
    if detectable is not None:
        reference = pair.get("resolution_reference", pair.get("median_b"))
        share = (
            f" ({100 * detectable / abs(reference):.2g} % of {pair['b']}'s median)"
            if isinstance(reference, int | float) and reference
            else ""
        )
        parts.append(f"smallest difference detectable at 80 % power {detectable:.2g}{share}")
    return "; ".join(parts)


def _tested_parts(pair: dict[str, Any]) -> list[str]:
    a, won = pair["a"], pair["wins"]
    ci = pair["ci"]
    adjusted = f"{pair['family']}: {pair['p_adjusted']:.3g}"
    if pair["design"] == PAIRED:
        r = pair["paired"]
        left = f", {pair['left_out']} left out (a failed run)" if pair.get("left_out") else ""
        parts = [f"{pair.get('paired_label', PAIRED)} ({r['n']} {_replicates(pair)}{left})"]
        if ci:
            diff, low, high = shared_decimals(pair["difference"], ci["low"], ci["high"])
            parts.append(f"mean difference {diff} (95 % t-interval {low} to {high})")
        parts.append(f"{a} is {_better(pair)} in {won['wins']} of {won['of']} {_unit(pair)}")
        sign = "n/a (no difference is non-zero)" if r["sign_p"] is None else f"{r['sign_p']:.3g}"
        parts.append(f"signed-rank p = {r['p']:.3g} ({adjusted}), sign test p = {sign}")
    else:
        parts = [f"{UNPAIRED}: {pair['pairing']}"]
        if ci:
            diff, low, high = shared_decimals(pair["difference"], ci["low"], ci["high"])
            parts.append(f"median difference {diff} (bootstrap 95 % CI {low} to {high})")
        else:
            parts.append(f"median difference {shared_decimals(pair['difference'])[0]}")
        parts.append(f"{a} is {_better(pair)} in {won['wins']} of {won['of']} {_unit(pair)}")
        test = pair["mann_whitney"]
        parts.append(
            f"Mann-Whitney U = {test['u']:g}, p = {test['p']:.3g} ({test['method']}; {adjusted})"
        )
        parts.append(f"Cliff's delta = {pair['cliffs_delta']:.2f} ({pair['magnitude']})")
    power = _power(pair)
    return parts + ([power] if power else [])


def sentence(pair: dict[str, Any]) -> str:
    """The pair's result in plain words, from a's side (lower is better unless the pair
    says ``higher_is_better``): the verdict first, then the design and test that gave it."""
    if pair.get("verdict", "not tested") == "not tested":
        diff = shared_decimals(pair["difference"])[0]
        word = "difference" if pair["n_a"] == pair["n_b"] == 1 else "median difference"
        return "; ".join([_untested_head(pair), f"{word} {diff}", str(pair["test"])])
    return "; ".join([_head(pair), *_tested_parts(pair)])
