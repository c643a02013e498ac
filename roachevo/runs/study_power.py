"""What a study's tests can detect, said before it runs (``roachevo study --dry-run``).

The study's report compares, per scenario, every pair of its groups **paired by seed** (runs
of one seed share their start and held-out episodes), and the pairs of a scenario are one Holm
family (:mod:`roachevo.report.study_report`). Before anything runs, two things can be said:

1. **Whether any comparison can come out at all.** An exact paired test of ``n`` seeds gives at
   best ``p = 2 / 2^n`` (every seed one way), and Holm over the scenario's ``m`` pairs makes
   the smallest adjusted p ``m 2 / 2^n``. When that is not below 0.05, every pair of the
   scenario will say "too few seeds to tell", whatever the runs find; ``seeds_needed`` is the
   smallest ``n`` with ``m 2 / 2^n < 0.05``. Groups whose seeds differ are compared unpaired
   (Mann-Whitney, best ``p = 2 / C(n_a + n_b, n_a)``).
2. **The smallest difference detectable at 80 % power**, ``(t_{0.975, n-1} + t_{0.80, n-1})
   s_d / sqrt(n)`` (:func:`roachevo.paired.detectable_for`). It needs ``s_d``, the standard
   deviation of the per-seed differences, which nothing knows before runs have finished: it
   is estimated from the study's finished runs where two groups of a scenario have at least
   two seeds finished in both (the pooled standard deviation of those per-seed differences of
   their final objectives, ``sd_from`` says which); otherwise ``detectable`` is None and the
   formula is given with ``s_d`` unknown. Neither the spec nor the study file gives a noise
   estimate.

A study's **transfers** re-evaluate each group's final designs on a test scenario beside the
standard leg (32 held-out episodes where the test scenario varies); the report tests each row
(a group on a transfer) paired by seed, design minus standard, the rows one Holm family: the
same two statements, with ``m`` the number of rows, ``s_d`` the standard deviation over seeds
of a row's ``minus_standard``, estimated from ``transfer.json`` or ``partial-transfers.json``,
and, for the per-design episode tests (Holm over a group's k designs), ``s_e`` from their
intervals.

For held-out validation (each run's ``top_k`` designs against the standard leg on ``N``
episodes, paired t-tests, Holm over the k designs) the first Holm step tests at
``0.05 / k``: the smallest difference detectable at 80 % power is ``(t_{1 - 0.025/k, N-1} +
t_{0.80, N-1}) s_e / sqrt(N)``, with ``s_e`` the standard deviation of the episode differences,
estimated from the finished runs' ``validation.json`` (each tested design's t-interval
half-width ``h`` gives ``s_e = h sqrt(N) / t_{0.975, N-1}``; the median over designs).
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from itertools import combinations
from typing import Any

from roachevo.paired import ALPHA, POWER, detectable_for, min_rank_sum_p, min_signed_rank_p
from roachevo.runs.study_plan import PlannedRun
from roachevo.spec.study import LoadedStudy
from roachevo.store import RunDir, StoreError

RULE = (
    "per scenario, every pair of groups is compared paired by seed, the scenario's pairs one "
    "Holm family: n seeds give at best p = 2 / 2^n, m pairs an adjusted p of m 2 / 2^n; "
    "detectable difference at 80 % power = (t_0.975 + t_0.80, n - 1 df) s_d / sqrt(n), s_d "
    "the standard deviation of the per-seed differences, estimated from the study's finished "
    "runs (unknown before any have finished); held-out validation: Holm over top_k, first "
    "step at 0.05 / k, (t_{1 - 0.025/k} + t_0.80, N - 1 df) s_e / sqrt(N), s_e from the "
    "finished runs' validation.json"
)


def study_power(loaded: LoadedStudy, planned: Sequence[PlannedRun]) -> dict[str, Any]:
    """The power statement of every scenario of the plan and of its transfers (module
    docstring)."""
    scenarios: dict[str, dict[str, list[PlannedRun]]] = {}
    for p in planned:
        scenarios.setdefault(p.run.scenario, {}).setdefault(p.run.group, []).append(p)
    return {
        "rule": RULE,
        "alpha": ALPHA,
        "power": POWER,
        "scenarios": [_scenario(name, groups) for name, groups in scenarios.items()],
        "transfers": _transfers(loaded, scenarios),
    }


def _episode_sd(tests: Sequence[dict[str, Any] | None]) -> float | None:
    """The median standard deviation of the episode differences behind paired t-tests
    (``vs_standard`` entries), from each interval's half-width."""
    from scipy.special import stdtrit

    spreads = []
    for vs in tests:
        if vs and vs.get("ci") and vs.get("pairs", 0) >= 2:
            half = (vs["ci"][1] - vs["ci"][0]) / 2
            spreads.append(half * math.sqrt(vs["pairs"]) / float(stdtrit(vs["pairs"] - 1, 0.975)))
    return float(statistics.median(spreads)) if spreads else None


def _transfers(
    loaded: LoadedStudy, scenarios: dict[str, dict[str, list[PlannedRun]]]
) -> dict[str, Any] | None:
    """The transfer table's tests: rows, seeds, the smallest adjusted p, the detectable
    differences (over seeds and over episodes) where transfers already evaluated give the
    spreads."""
    from roachevo.report.study_report import study_transfers
    from roachevo.runs.study_plan import study_dir
    from roachevo.runs.transfer import DETERMINISTIC_EPISODES, VARIED_EPISODES

    if not loaded.study.transfer:
        return None
    rows = []
    for t in loaded.study.transfer:
        for group, runs in scenarios.get(t.train, {}).items():
            test = loaded.transferred(runs[0].run, t.test).spec
            default = VARIED_EPISODES if test.episodes_vary else DETERMINISTIC_EPISODES
            rows.append((group, t.test, len(runs), t.episodes or default))
    m, n = len(rows), min((r[2] for r in rows), default=0)
    least = min(1.0, m * min_signed_rank_p(n)) if m and n else None
    try:
        done, _ = study_transfers(study_dir(loaded))
    except StoreError:
        done = None
    squares, df = 0.0, 0
    for entry in done or []:
        d = [r["minus_standard"] for r in entry["runs"] if r["minus_standard"] is not None]
        if len(d) >= 2:
            squares += statistics.variance(d) * (len(d) - 1)
            df += len(d) - 1
    sd = math.sqrt(squares / df) if df else None
    episodes = max((r[3] for r in rows), default=0)
    k = max((r[2] for r in rows), default=1)
    sd_e = _episode_sd([r.get("vs_standard") for e in done or [] for r in e["runs"]])
    return {
        "rows": m,
        "seeds": n,
        "min_p_adjusted": least,
        "can_reach_alpha": least is not None and least < ALPHA,
        "seeds_needed": seeds_needed(m) if m else None,
        "sd": sd,
        "detectable_per_sd": detectable_for(1.0, n) if n >= 2 else None,
        "detectable": detectable_for(sd, n) if sd and n >= 2 else None,
        "episodes": episodes,
        "designs_per_family": k,
        "episode_sd": sd_e,
        "episode_detectable_per_sd": (
            detectable_for(1.0, episodes, ALPHA / k) if episodes >= 2 else None
        ),
        "episode_detectable": (
            detectable_for(sd_e, episodes, ALPHA / k) if sd_e and episodes >= 2 else None
        ),
    }


def seeds_needed(comparisons: int, alpha: float = ALPHA) -> int:
    """The fewest seeds with which ``comparisons`` Holm-adjusted exact paired tests can reach
    ``alpha``: the smallest n with ``comparisons * 2 / 2^n < alpha``."""
    n = 1
    while max(comparisons, 1) * min_signed_rank_p(n) >= alpha:
        n += 1
    return n


def _finals(runs: Sequence[PlannedRun]) -> dict[int, float]:
    """Seed -> final objective of the finished runs (validated where validated)."""
    from roachevo.report.compare import NoGenerations, load_run

    out: dict[int, float] = {}
    for p in runs:
        if p.state != "finished":
            continue
        try:
            record = load_run(p.path)
        except (NoGenerations, StoreError):
            continue
        if math.isfinite(record.final_objective):
            out[p.run.seed] = record.final_objective
    return out


def _sd_estimate(groups: dict[str, list[PlannedRun]]) -> tuple[float | None, str | None, float]:
    """(pooled s_d of the per-seed differences, where it comes from, median final objective)
    over the pairs of groups with at least two seeds finished in both."""
    finals = {g: _finals(runs) for g, runs in groups.items()}
    squares, df, used = 0.0, 0, []
    for a, b in combinations(finals, 2):
        common = sorted(finals[a].keys() & finals[b].keys())
        if len(common) < 2:
            continue
        d = [finals[a][s] - finals[b][s] for s in common]
        squares += statistics.variance(d) * (len(d) - 1)
        df += len(d) - 1
        used.append(f"{a} - {b} ({len(common)} seeds)")
    values = [v for f in finals.values() for v in f.values()]
    level = statistics.median(values) if values else math.nan
    if df == 0:
        return None, None, level
    return math.sqrt(squares / df), "finished runs: " + "; ".join(used), level


def _scenario(name: str, groups: dict[str, list[PlannedRun]]) -> dict[str, Any]:
    seeds = {g: sorted(p.run.seed for p in runs) for g, runs in groups.items()}
    m = len(groups) * (len(groups) - 1) // 2
    paired = len({tuple(s) for s in seeds.values()}) == 1
    n = min(len(s) for s in seeds.values())
    if paired:
        best = min_signed_rank_p(n)
    else:
        best = min(min_rank_sum_p(len(a), len(b)) for a, b in combinations(seeds.values(), 2))
    adjusted = min(1.0, m * best) if m else None
    sd, source, level = _sd_estimate(groups) if m else (None, None, math.nan)
    detectable = detectable_for(sd, n) if sd is not None and n >= 2 and sd > 0 else None
    return {
        "scenario": name,
        "groups": list(groups),
        "design": "paired by seed" if paired else "unpaired (the groups' seeds differ)",
        "seeds": n,
        "comparisons": m,
        "min_p": best if m else None,
        "min_p_adjusted": adjusted,
        "can_reach_alpha": adjusted is not None and adjusted < ALPHA,
        "seeds_needed": seeds_needed(m) if paired and m else None,
        "sd": sd,
        "sd_from": source,
        "detectable_per_sd": detectable_for(1.0, n) if n >= 2 else None,
        "detectable": detectable,
        "detectable_share": detectable / abs(level) if detectable and level else None,
        "validation": _validation(groups),
    }


def _validation(groups: dict[str, list[PlannedRun]]) -> dict[str, Any]:
    """Held-out validation's paired t-tests: N episodes, Holm over top_k, and the smallest
    difference they detect where finished runs give the episodes' spread."""
    first = next(iter(groups.values()))[0].run.loaded.spec
    episodes = (
        first.validation.episodes if first.episodes_vary else min(first.validation.episodes, 1)
    )
    k = first.validation.top_k
    out: dict[str, Any] = {"episodes": episodes, "top_k": k, "sd": None, "detectable": None}
    out["detectable_per_sd"] = (
        detectable_for(1.0, episodes, ALPHA / max(k, 1)) if episodes >= 2 else None
    )
    if episodes < 2:
        out["note"] = "nothing varies between episodes (or validation is off): nothing tested"
        return out
    tests: list[dict[str, Any] | None] = []
    for runs in groups.values():
        for p in runs:
            if p.state != "finished":
                continue
            try:
                data = RunDir.open(p.path).load_validation()
            except StoreError:
                continue
            tests += [d.get("vs_standard") for d in (data or {}).get("designs", [])]
    sd = _episode_sd(tests)
    if sd is not None:
        out["sd"] = sd
        out["detectable"] = detectable_for(sd, episodes, ALPHA / max(k, 1))
        out["sd_from"] = "the finished runs' validated designs"
    return out
