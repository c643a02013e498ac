"""``roachevo compare``: statistics on hand-made data, hand-made runs, and two real tiny runs."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from roachevo import stats
from roachevo.report import pairwise
from roachevo.report.compare import build_comparison
from roachevo.report.curves import curve_records, learning_figure, render_learning_curves
from roachevo.spec.loader import load_text
from roachevo.store import GenerationRow, RunDir

from .conftest import ROOT

runner = CliRunner()
SPEC = "name: x\nseed: {seed}\noptimiser: {{kind: {optimiser}}}\nterrain: {{kind: {terrain}}}\n"
CUBE = {
    "primitive": "cube",
    "height": 0.03,
    "width": 0.03,
    "mass": 0.02,
    "spring_constant": 0.5,
    "joints": 3,
}
REINFORCE = [0.10, 0.12, 0.11, 0.09, 0.13]  # final objectives of seeds 0..4
HILL = [0.15, 0.14, 0.16, 0.18, 0.17]


def _app() -> typer.Typer:
    """The whole CLI: its command group tells the project's errors (``roachevo.cli.app``)."""
    from roachevo.cli.app import app

    return app


def _design(seed: int) -> dict[str, Any]:
    size = 0.010 + 0.001 * seed
    return {
        "primitive": "cylinder" if seed == 4 else "sphere",
        "height": size,
        "width": size,
        "mass": 0.005 + 0.001 * seed,
        "spring_constant": 0.02 + 0.01 * seed,
        "joints": 0 if seed == 0 else 1,
    }


def make_run(
    runs_dir: Path,
    name: str,
    final: float,
    *,
    seed: int = 0,
    optimiser: str = "reinforce",
    terrain: str = "flat",
    generations: int = 3,
) -> Path:
    """A finished run whose best objective falls by 0.1 per generation to ``final``; its best
    design (``_design(seed)``) is found in the last generation, the others are ``CUBE``."""
    loaded = load_text(SPEC.format(seed=seed, optimiser=optimiser, terrain=terrain))
    run = RunDir.create(runs_dir, name, loaded, generations, ["test"])
    with run.database() as db:
        for g in range(generations):
            best = final + 0.1 * (generations - 1 - g)
            design = _design(seed) if g == generations - 1 else CUBE
            metrics = {"deviation": 2 * best, "cost_of_transport": 10 * best, "distance": 0.1}
            db.add_generation(GenerationRow(g, CUBE, design, best, best, 0.5, 4, 0, 1.0, metrics))
    run.update_manifest(status="finished", generations_done=generations)
    return run.path


def validate(path: Path, objective: float, standard: float = 0.5) -> dict[str, Any]:
    """Write a ``validation.json`` (the format of ``roachevo.evolve.validation.validate``) whose
    validated best is the run's best design with held-out mean ``objective``."""
    run = RunDir.open(path)
    with run.database(readonly=True) as db:
        last = db.generations()[-1]
    episodes = [objective - 0.01, objective, objective + 0.01, objective]  # mean: objective
    reference = [standard - 0.01, standard, standard + 0.01, standard]
    metrics = {"deviation": 3 * objective, "cost_of_transport": 9.0, "distance": 0.2}
    difference = objective - standard

    def entry(role: str, design: dict[str, Any], values: list[float]) -> dict[str, Any]:
        mean = sum(values) / 4
        return {
            "role": role,
            "design": design,
            "search_objective": last.best_so_far if role == "search" else None,
            "generation": last.generation if role == "search" else None,
            "objective": mean,
            "ci": [mean - 0.013, mean + 0.013],
            "std": 0.008,
            "failures": 0,
            "failure": None,
            "metrics": metrics,
            "episode_objectives": values,
        }

    best = entry("search", last.best_design, episodes)
    best["vs_standard"] = {
        "difference": difference,
        "ci": [difference, difference],
        "p": 0.0,
        "pairs": 4,
        "verdict": "better" if difference < 0 else "worse",
    }
    result = {
        "format_version": 1,
        "episodes": 4,
        "requested_episodes": 4,
        "varies": True,
        "seeds": [11, 12, 13, 14],
        "level": 0.95,
        "designs": [best, {**entry("standard", CUBE, reference), "vs_standard": None}],
        "best": 0,
        "evaluated_episodes": 8,
    }
    run.save_validation(result)
    return result


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """runs/reinforce-s0..4, runs/hill-s0..4 (hill_climb) and runs/hilly (one run on hills)."""
    root = tmp_path_factory.mktemp("compare")
    for seed, (a, b) in enumerate(zip(REINFORCE, HILL, strict=True)):
        make_run(root / "runs", f"reinforce-s{seed}", a, seed=seed)
        make_run(root / "runs", f"hill-s{seed}", b, seed=seed, optimiser="hill_climb")
    make_run(root / "runs", "hilly", 0.3, terrain="hills")
    for method in ("reinforce", "hill"):
        for seed in range(5):
            name = f"{method}-s{seed}"
            shutil.copytree(root / "runs" / name, root / "groups" / method / name)
    return root


# --- statistics on hand-made data ---------------------------------------------------------


def test_u_distribution_counts_every_ordering() -> None:
    assert stats.u_distribution(3, 3) == [1, 1, 2, 3, 3, 3, 3, 2, 1, 1]
    assert stats.u_distribution(1, 2) == [1, 1, 1]
    for n1, n2 in [(1, 1), (2, 5), (5, 5), (7, 4)]:
        counts = stats.u_distribution(n1, n2)
        assert sum(counts) == math.comb(n1 + n2, n1) and len(counts) == n1 * n2 + 1
        assert counts == counts[::-1]  # symmetric about n1 n2 / 2


@pytest.mark.parametrize(
    ("a", "b", "u", "p"),
    [
        ([1, 2, 3, 4, 5], [6, 7, 8, 9, 10], 0.0, 2 / 252),  # the smallest p of 5 vs 5
        ([1, 2, 3], [4, 5, 6], 0.0, 2 / 20),
        ([1, 3, 5], [2, 4, 6], 3.0, 2 * 7 / 20),  # P(U <= 3) = (1 + 1 + 2 + 3) / 20
        ([6, 7, 8, 9, 10], [1, 2, 3, 4, 5], 25.0, 2 / 252),
    ],
)
def test_mann_whitney_exact(a: list[float], b: list[float], u: float, p: float) -> None:
    result = stats.mann_whitney(a, b)
    assert (result.u, result.method) == (u, "exact")
    assert result.p == pytest.approx(p, rel=1e-12)


def test_mann_whitney_normal_approximation_with_ties() -> None:
    # ranks of 1 2 2 2 3 3 3 4: 1, 3, 3, 3, 6, 6, 6, 8; R_a = 1 + 3 + 3 + 6 = 13, U = 13 - 10
    # var = 16/12 * (9 - (24 + 24) / 56) = 76/7; z = (|3 - 8| - 0.5) / sqrt(76/7)
    result = stats.mann_whitney([1, 2, 2, 3], [2, 3, 3, 4])
    assert (result.u, result.method) == (3.0, "normal")
    assert result.p == pytest.approx(math.erfc(4.5 / math.sqrt(76 / 7) / math.sqrt(2)))
    assert result.p == pytest.approx(0.172033708921823)
    assert stats.mann_whitney([5, 5, 5], [5, 5, 5]).p == 1.0
    big = stats.mann_whitney(np.arange(21.0), np.arange(21.0) + 100)  # no ties, n > 20
    assert big.method == "normal" and big.u == 0.0 and big.p < 1e-6


def test_mann_whitney_matches_scipy_when_available() -> None:
    import scipy.stats as scipy_stats

    rng = np.random.default_rng(7)
    for n1, n2, rounding in [(5, 5, 6), (4, 7, 1), (8, 8, 0), (12, 9, 3), (25, 30, 6)]:
        a = np.round(rng.normal(0.0, 1.0, n1), rounding)
        b = np.round(rng.normal(0.7, 1.0, n2), rounding)
        ours = stats.mann_whitney(a, b)
        method = "exact" if ours.method == "exact" else "asymptotic"
        theirs = scipy_stats.mannwhitneyu(a, b, alternative="two-sided", method=method)
        assert ours.u == pytest.approx(theirs.statistic)
        assert ours.p == pytest.approx(theirs.pvalue, rel=1e-9)


def test_cliffs_delta_and_magnitude() -> None:
    # a > b in 1 pair (3 > 2), a < b in 4 + 3 + 3 + 1 = 11 pairs, 4 ties: (1 - 11) / 16
    assert stats.cliffs_delta([1, 2, 2, 3], [2, 3, 3, 4]) == -0.625
    assert stats.cliffs_delta(REINFORCE, HILL) == -1.0
    assert stats.cliffs_delta([1, 2], [1, 2]) == 0.0
    assert [stats.magnitude(d) for d in (0.1, -0.147, 0.3, 0.4, -0.474, 1.0)] == [
        "negligible",
        "small",
        "small",
        "medium",
        "large",
        "large",
    ]


def test_median_iqr() -> None:
    s = stats.median_iqr([4, 1, 3, 2])
    assert (s.median, s.q1, s.q3, s.min, s.max, s.n) == (2.5, 1.75, 3.25, 1.0, 4.0, 4)
    assert stats.median_iqr([3, 1, 2]).__dict__ == stats.Spread(2, 1.5, 2.5, 1, 3, 3).__dict__
    failed = stats.median_iqr([1.0, 2.0, math.inf])  # a run without any success
    assert (failed.median, failed.q1, failed.q3) == (2.0, 1.5, math.inf)
    with pytest.raises(ValueError, match="NaN"):
        stats.median_iqr([1.0, math.nan])


def test_bootstrap_is_deterministic_and_sane() -> None:
    a, b = REINFORCE, HILL
    first = stats.bootstrap_median_difference(a, b)
    assert first == stats.bootstrap_median_difference(a, b)
    assert first is not None and first.seed == stats.BOOTSTRAP_SEED
    assert first.estimate == pytest.approx(-0.05)
    assert first.low <= first.estimate <= first.high < 0
    x, y = np.linspace(0.0, 1.0, 9) ** 2, np.linspace(0.2, 1.1, 8) ** 3
    one, two = (stats.bootstrap_median_difference(x, y, resamples=500, seed=s) for s in (1, 2))
    assert one is not None and two is not None and (one.low, one.high) != (two.low, two.high)
    flat = stats.bootstrap_median_difference([2.0, 2.0, 2.0], [1.0, 1.0])
    assert flat is not None and (flat.low, flat.high) == (1.0, 1.0)
    assert stats.bootstrap_median_difference([1.0, math.inf], [1.0, 2.0]) is None


def test_bootstrap_coverage_is_near_95_percent() -> None:
    rng = np.random.default_rng(3)
    hits = 0
    for i in range(200):
        a, b = rng.normal(1.0, 1.0, 25), rng.normal(0.0, 1.0, 25)
        ci = stats.bootstrap_median_difference(a, b, resamples=1000, seed=i)
        assert ci is not None
        hits += ci.low <= 1.0 <= ci.high
    assert 0.85 <= hits / 200 <= 0.995


def test_matching_seeds_are_paired_and_five_of_five_is_too_few_seeds_to_tell() -> None:
    a = pairwise.Sample("reinforce", tuple(REINFORCE), (0, 1, 2, 3, 4))
    b = pairwise.Sample("hill_climb", tuple(HILL), (0, 1, 2, 3, 4))
    pair = pairwise.compare_samples(a, b)
    d = np.array(REINFORCE) - np.array(HILL)  # -0.05 -0.02 -0.05 -0.09 -0.04
    low, high = stats.t_interval(list(d)) or (0.0, 0.0)
    assert pair["design"] == "paired by seed" and pair["mann_whitney"] is None
    assert pair["pairing"] == "the same 5 seeds (0-4) in both"
    assert pair["difference"] == pytest.approx(d.mean()) and pair["ci"]["low"] == pytest.approx(low)
    assert pair["paired"]["n"] == 5 and pair["paired"]["negative"] == 5
    # every seed lower, yet 5 seeds cannot give a signed-rank or sign-test p below 2 / 2^5
    assert pair["p"] == pytest.approx(0.0625) and pair["paired"]["sign_p"] == pytest.approx(0.0625)
    assert pair["p_adjusted"] == pair["p"] and pair["min_p"] == 0.0625
    assert pair["verdict"] == "too few seeds to tell" and pair["within_noise"] is True
    assert pair["wins"] == {"wins": 5, "of": 5, "by_seed": True}
    assert pair["test_used"] == (
        "paired by seed: two-sided exact Wilcoxon signed-rank test of the per-seed differences"
    )
    assert pair["sentence"] == (
        "too few seeds to tell: reinforce vs hill_climb on the objective; paired by seed (5 "
        f"seeds); mean difference -0.0500 (95 % t-interval {low:.4f} to {high:.4f}); reinforce "
        "is lower in 5 of 5 seeds; signed-rank p = 0.0625 (Holm-adjusted over 1 comparison: "
        "0.0625), sign test p = 0.0625; 5 seeds cannot give p below 0.0625; smallest "
        f"difference detectable at 80 % power {pair['detectable']:.2g} (26 % of hill_climb's "
        "median)"
    )
    reverse = pairwise.compare_samples(b, a)
    assert reverse["verdict"] == "too few seeds to tell" and reverse["difference"] == pytest.approx(
        -d.mean()
    )
    one = pairwise.compare_samples(
        pairwise.Sample("x", (0.2,), (0,)), pairwise.Sample("y", (0.1,), (1,))
    )
    assert one["mann_whitney"] is None and one["ci"] is None and one["verdict"] == "not tested"
    assert one["sentence"] == (
        "x is worse than y on the objective (lower is better); difference 0.100; "
        "no test is possible with one seed (x and y each have a single run)"
    )
    assert one["within_noise"] is None and one["p_adjusted"] is None


def test_identical_seeds_have_no_sign_test_and_are_too_few_to_tell() -> None:
    seeds = (0, 1, 2)
    same = pairwise.compare_samples(
        pairwise.Sample("a", (0.3, 0.2, 0.4), seeds), pairwise.Sample("b", (0.3, 0.2, 0.4), seeds)
    )
    assert same["p"] == 1.0 and same["paired"]["sign_p"] is None
    assert same["verdict"] == "too few seeds to tell"
    assert "sign test p = n/a (no difference is non-zero)" in same["sentence"]


def test_unmatched_seeds_fall_back_to_the_unpaired_test_and_say_why() -> None:
    a = pairwise.Sample("reinforce", tuple(REINFORCE), (0, 1, 2, 3, 4))
    pair = pairwise.compare_samples(a, pairwise.Sample("b", tuple(HILL), (0, 1, 2, 5, 6)))
    assert pair["design"] == "unpaired" and pair["paired"] is None
    assert pair["pairing"] == (
        "the seed sets differ: seed(s) 3, 4 of reinforce have no match; seed(s) 5, 6 of b have "
        "no match"
    )
    assert pair["wins"] == {"wins": 25, "of": 25, "by_seed": False}
    # complete separation of 5 against 5: the exact Mann-Whitney p is 2 / C(10, 5)
    assert pair["mann_whitney"] == {"u": 0.0, "p": pytest.approx(2 / 252), "method": "exact"}
    assert pair["p"] == pytest.approx(2 / 252) and pair["min_p"] == pytest.approx(2 / 252)
    assert pair["verdict"] == "better" and pair["within_noise"] is False
    assert pair["difference_of"] == "median(a) - median(b)"
    assert pair["difference"] == pytest.approx(-0.05)
    assert pair["sentence"].startswith(
        "reinforce is better than b on the objective; unpaired: the seed sets differ: seed(s) "
        "3, 4 of reinforce have no match"
    )
    assert (
        "Mann-Whitney U = 0, p = 0.00794 (exact; Holm-adjusted over 1 comparison"
        in (pair["sentence"])
    )
    for seeds, why in (
        ((0, 1, 2, 3, None), "a run of b has no seed"),
        ((0, 1, 2, 3, 3), "b has seed 3 more than once"),
    ):
        other = pairwise.compare_samples(a, pairwise.Sample("b", tuple(HILL), seeds))
        assert (other["design"], other["pairing"]) == ("unpaired", why)


def test_pairing_finds_a_consistent_small_gain_that_the_spread_between_seeds_hides() -> None:
    # b = a + 0.002 in every seed (give or take 0.0002), with a spread of 0.1 between seeds:
    # unpaired, the groups overlap; paired by seed, all 8 differences are negative
    spread = np.linspace(0.30, 0.40, 8)
    a = tuple(float(v) for v in spread)
    wobble = np.array([0.1, -0.2, 0.2, 0.0, -0.1, 0.15, -0.05, 0.05]) * 1e-3
    b = tuple(float(v) for v in spread + 0.002 + wobble)
    seeds = tuple(range(8))
    paired = pairwise.compare_samples(
        pairwise.Sample("a", a, seeds), pairwise.Sample("b", b, seeds)
    )
    unpaired = pairwise.compare_samples(
        pairwise.Sample("a", a, seeds), pairwise.Sample("b", b, tuple(range(8, 16)))
    )
    assert paired["design"] == "paired by seed" and paired["p"] == pytest.approx(2 / 256)
    assert paired["verdict"] == "better" and paired["sentence"].startswith("a is better than b")
    assert unpaired["design"] == "unpaired" and unpaired["p"] > 0.5
    assert unpaired["verdict"] == "too few seeds to tell"  # could not see 1 % of 0.35
    assert unpaired["detectable"] > 0.01 * 0.35 > paired["detectable"]


def test_a_difference_that_could_have_been_seen_but_was_not_is_within_noise() -> None:
    # b is a shifted by 0.0007 on other seeds: Cliff's delta = (6 - 19) / 25 = -0.52, "large"
    # by Romano's thresholds, yet p = 0.22, and the test could have seen 0.53 % of b's median
    a = (0.2990, 0.2995, 0.3000, 0.3005, 0.3010)
    b = tuple(v + 0.0007 for v in a)
    pair = pairwise.compare_samples(
        pairwise.Sample("a", a, (0, 1, 2, 3, 4)),
        pairwise.Sample("b", b, (5, 6, 7, 8, 9)),
        "validated objective",
    )
    assert (pair["cliffs_delta"], pair["magnitude"]) == (pytest.approx(-0.52), "large")
    assert pair["ci"]["low"] < 0.0 < pair["ci"]["high"] and pair["within_noise"] is True
    assert pair["detectable"] < 0.01 * pair["median_b"]
    assert pair["verdict"] == "within noise" and pair["objective"] == "validated objective"
    assert pair["sentence"].startswith("within noise: a vs b on the validated objective; unpaired")
    assert "median difference -0.000" in pair["sentence"]
    assert "Cliff's delta = -0.52 (large)" in pair["sentence"]
    assert "better" not in pair["sentence"]


def test_a_family_is_holm_adjusted_and_its_verdicts_follow_the_adjusted_p() -> None:
    seeds = tuple(range(6))
    base = np.array([0.30, 0.34, 0.31, 0.36, 0.33, 0.35])
    a = pairwise.Sample("a", tuple(float(v) for v in base - 0.02), seeds)
    b = pairwise.Sample("b", tuple(float(v) for v in base + [0, 0.001, -0.001, 0, 0.002, 0]), seeds)
    c = pairwise.Sample("c", tuple(float(v) for v in base + 0.03), seeds)
    pairs = [pairwise.compare_samples(x, y) for x, y in ((a, b), (a, c), (b, c))]
    assert [p["verdict"] for p in pairs] == ["better"] * 3  # alone: 2 / 2^6 = 0.031 each
    pairwise.adjust_family(pairs, "three methods")
    raw = [p["p"] for p in pairs]
    assert raw == pytest.approx([2 / 64] * 3)
    assert [p["p_adjusted"] for p in pairs] == pytest.approx([3 * 2 / 64] * 3)
    assert all(p["verdict"] == "too few seeds to tell" for p in pairs)  # 0.094 after Holm
    assert pairs[0]["family"] == "Holm-adjusted over 3 comparisons (three methods)"
    assert (
        "signed-rank p = 0.0312 (Holm-adjusted over 3 comparisons (three methods): 0.0938)"
        in (pairs[0]["sentence"])
    )


# --- hand-made runs -----------------------------------------------------------------------


def _check_two_groups(data: dict[str, Any], labels: tuple[str, str]) -> None:
    a, b = data["groups"]
    assert (a["label"], b["label"]) == labels
    assert (a["seeds"], b["seeds"], a["optimisers"], b["optimisers"]) == (
        5,
        5,
        ["reinforce"],
        ["hill_climb"],
    )
    assert a["final_objective"]["median"] == pytest.approx(0.11)
    assert (a["final_objective"]["q1"], a["final_objective"]["q3"]) == pytest.approx((0.10, 0.12))
    assert a["metrics"]["deviation"]["median"] == pytest.approx(0.22)
    assert a["evaluations"]["median"] == 12 and a["wall_time"]["median"] == 3.0
    assert a["best_run"] == "reinforce-s3" and a["best"]["design"] == _design(3)
    [pair] = data["pairs"]
    # the runs of each seed pair up: per-seed differences -0.05 -0.02 -0.05 -0.09 -0.04
    assert pair["design"] == "paired by seed" and pair["difference"] == pytest.approx(-0.05)
    assert pair["mann_whitney"] is None and pair["p"] == pytest.approx(0.0625)
    assert (pair["cliffs_delta"], pair["magnitude"]) == (-1.0, "large")
    assert pair["verdict"] == "too few seeds to tell"
    assert pair["sentence"].startswith(
        f"too few seeds to tell: {labels[0]} vs {labels[1]} on the search objective; paired by "
        "seed (5 seeds)"
    )
    assert data["family"] == {
        "method": "Holm",
        "comparisons": 1,
        "of": "every pair this compare prints",
        "text": "Holm-adjusted over 1 comparison (every pair this compare prints)",
        "paired": 1,
        "unpaired": 0,
    }


def test_groups_given_as_directories(runs: Path) -> None:
    groups = runs / "groups"
    data = build_comparison([str(groups / "reinforce"), str(groups / "hill")]).as_dict()
    _check_two_groups(data, ("reinforce", "hill"))
    assert data["scenario"]["same"] and data["notes"] == []


def test_groups_given_as_globs(runs: Path) -> None:
    globs = (str(runs / "runs" / "reinforce-*"), str(runs / "runs" / "hill-s*"))
    _check_two_groups(build_comparison(globs).as_dict(), globs)


def test_table_5_3_ranges_and_primitive_counts(runs: Path) -> None:
    data = build_comparison([str(runs / "groups" / "reinforce")]).as_dict()
    p = data["groups"][0]["parameters"]
    assert p["designs"] == 5
    assert (
        p["front.tip_height"]["min"],
        p["front.tip_height"]["max"],
        p["front.tip_height"]["unit"],
    ) == pytest.approx((0.010, 0.014, "m"))
    assert (p["front.tip_mass"]["min"], p["front.tip_mass"]["max"]) == pytest.approx((0.005, 0.009))
    # seed 0's rigid tip (0 joints) has no spring: its 0.02 N m/rad is left out of the range
    spring = p["front.spring_constant"]
    assert (spring["min"], spring["max"]) == pytest.approx((0.03, 0.06))
    assert p["front.spring_constant"]["unit"] == "N m/rad"
    assert (p["front.joints"]["min"], p["front.joints"]["max"]) == (0, 1)
    assert isinstance(p["front.joints"]["max"], int)
    assert p["primitives"] == {"cube": 0, "cylinder": 1, "sphere": 4}
    assert data["pairs"] == []


def test_a_different_scenario_is_said(runs: Path) -> None:
    data = build_comparison([str(runs / "runs" / "reinforce-s0"), str(runs / "runs" / "hilly")])
    payload = data.as_dict()
    assert payload["scenario"]["differs"] == ["terrain"] and not payload["scenario"]["same"]
    assert payload["scenario"]["by_group"]["hilly"]["terrain"]["kind"] == "hills"
    assert any("different scenarios: terrain differ" in n for n in payload["notes"])
    [pair] = payload["pairs"]
    assert pair["difference"] == pytest.approx(0.10 - 0.3) and pair["mann_whitney"] is None
    assert "no test is possible with one seed" in pair["sentence"]


def test_a_glob_expanded_by_the_shell_is_pointed_out(runs: Path) -> None:
    single = [str(runs / "runs" / f"reinforce-s{i}") for i in range(3)]
    comparison = build_comparison(single)
    assert len(comparison.pairs) == 3
    assert any("quote the glob ('reinforce-s*')" in n for n in comparison.notes)


def test_validated_runs_compare_their_held_out_objective(tmp_path: Path) -> None:
    group = tmp_path / "group"
    for seed in range(5):
        path = make_run(group, f"r-s{seed}", REINFORCE[seed], seed=seed)
        if seed < 2:
            validate(path, 0.4 + 0.01 * seed, standard=0.45)
    single = make_run(tmp_path / "single", "v", 0.2, seed=7)
    validate(single, 0.35)
    comparison = build_comparison([str(group), str(single)])
    data = comparison.as_dict()
    mixed, alone = data["groups"]
    assert mixed["objective"] == "validated objective (2 of 5 runs, others: search objective)"
    assert alone["objective"] == "validated objective" and alone["validated_runs"] == 1
    # a validated run's final objective is its validated best's held-out mean, not the search's
    assert alone["final_objective"]["median"] == pytest.approx(0.35)
    assert alone["search_objective"]["median"] == pytest.approx(0.2)
    assert alone["standard_objective"]["median"] == pytest.approx(0.5)
    assert alone["best"]["source"] == "validated" and alone["best"]["ci"] == pytest.approx(
        [0.337, 0.363]
    )
    finals = sorted(r["final_objective"] for r in mixed["runs"])
    assert finals == pytest.approx(sorted([0.4, 0.41, *REINFORCE[2:]]))
    assert [r["objective_source"] for r in mixed["runs"]] == ["validated"] * 2 + ["search"] * 3
    assert mixed["validated_objective"]["median"] == pytest.approx(0.405)
    [pair] = data["pairs"]
    assert pair["objective"] == "validated objective (3 of 6 runs, others: search objective)"
    assert "on the validated objective (3 of 6 runs" in pair["sentence"]
    assert any("the groups compare different objectives" in n for n in data["notes"])
    assert data["mixed_versions"] is None
    assert comparison.curves[1].validated == pytest.approx(0.35)
    fig = learning_figure(comparison.curves)
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    assert "v: validated objective" in labels
    assert "group: validated objective (median of 2 of 5 runs)" in labels
    ends = [line.get_xdata()[0] for line in fig.axes[0].get_lines() if line.get_marker() == "D"]
    assert len(ends) == len(set(ends)) == 2  # side by side, neither diamond hides the other
    assert "validated" in fig.axes[0].get_ylabel() and "search" in fig.axes[0].get_ylabel()


def test_tables_label_the_objective(tmp_path: Path) -> None:
    searched = make_run(tmp_path, "searched", 0.3)
    validated = make_run(tmp_path, "validated", 0.2, seed=1)
    validate(validated, 0.25)
    out = tmp_path / "cmp"
    result = runner.invoke(_app(), ["compare", str(searched), str(validated), "--out", str(out)])
    assert result.exit_code == 0, result.output
    for text in (
        "search objective",
        "validated objective",
        "Final objective is",
        "Search objective (best)",
        "Validated objective",
        "0.25 ± 0.013",
        "searched is worse than validated on the validated objective (1 of 2 runs, others: "
        "search objective)",
    ):
        assert text in result.stderr, text
    assert "warning" not in result.stderr


def test_mixed_versions_are_warned(tmp_path: Path) -> None:
    old = tmp_path / "runs" / "v01-quickstart"
    shutil.copytree(ROOT / "tests" / "fixtures" / "runs" / "v01-quickstart", old)
    new = make_run(tmp_path / "runs", "new", 0.25)
    out = tmp_path / "cmp"
    result = runner.invoke(_app(), ["compare", str(old), str(new), "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    warnings = [line for line in result.stderr.splitlines() if line.startswith("warning:")]
    assert warnings == [
        "warning: the runs mix metrics_version 1 (v01-quickstart) and 2 (new); seed_scheme 1 "
        "(v01-quickstart) and 2 (new): their objectives were not computed the same way, so the "
        "differences below partly measure roachevo's versions"
    ]
    data = json.loads((out / "comparison.json").read_text(encoding="utf-8"))
    assert data["mixed_versions"]["metrics_version"] == {"1": ["v01-quickstart"], "2": ["new"]}
    assert data["mixed_versions"]["seed_scheme"] == {"1": ["v01-quickstart"], "2": ["new"]}
    old_group, new_group = data["groups"]
    assert old_group["versions"] == {"metrics_version": [1], "seed_scheme": [1]}
    assert new_group["versions"] == {"metrics_version": [2], "seed_scheme": [2]}
    assert old_group["objective"] == "search objective"
    assert old_group["final_objective"]["median"] == pytest.approx(0.3015229777551415, rel=1e-12)
    assert "metrics" in data["scenario"]["differs"]  # 0.1 measured the torso, not the CoM


def test_learning_curve_records_and_figure(runs: Path, tmp_path: Path) -> None:
    make_run(tmp_path / "short", "s0", 0.2, seed=0, generations=2)
    make_run(tmp_path / "short", "s1", 0.4, seed=1, generations=4)
    comparison = build_comparison([str(runs / "groups" / "reinforce"), str(tmp_path / "short")])
    first, short = comparison.curves
    assert (first.label, first.seeds, first.generation, first.evaluations) == (
        "reinforce",
        5,
        [0, 1, 2],
        [4.0, 8.0, 12.0],
    )
    assert first.median == pytest.approx([0.31, 0.21, 0.11]) and first.standard == [0.5] * 3
    assert short.generation == [0, 1]  # stops where the shortest seed stops
    assert short.median == pytest.approx([(0.3 + 0.7) / 2, (0.2 + 0.6) / 2])
    assert any("2 to 4 generations" in n for n in comparison.notes)
    fig = learning_figure(comparison.curves)
    for ax in fig.axes:  # per group a median line, plus one shared standard-leg line
        assert len(ax.get_lines()) == 2 + 1
        assert [len(line.get_xdata()) for line in ax.get_lines()[:2]] == [3, 2]
    out = render_learning_curves(comparison.curves, tmp_path / "curves.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000


def test_one_standard_line_per_group_when_they_differ() -> None:
    from roachevo.report.curves import RunCurve

    a = RunCurve((0, 1), (4, 8), (1.0, 0.5), (0.7, 0.7))
    b = RunCurve((0, 1), (4, 8), (math.inf, 2.0), (0.9, 0.8))  # no success in generation 0
    records = curve_records({"a": [a], "b": [b]})
    assert records[1].median == [None, 2.0] and records[0].standard == [0.7, 0.7]
    assert len(learning_figure(records).axes[0].get_lines()) == 4


def test_cli_writes_json_and_figure_and_prints_tables(runs: Path, tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    args = ["compare", str(runs / "groups" / "reinforce"), str(runs / "groups" / "hill")]
    result = runner.invoke(_app(), [*args, "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    printed = json.loads(result.stdout)
    assert printed == json.loads((out / "comparison.json").read_text(encoding="utf-8"))
    assert set(printed) == {
        "format",
        "statistics",
        "family",
        "groups",
        "pairs",
        "scenario",
        "mixed_versions",
        "notes",
        "curves",
        "fronts",
        "files",
    }
    assert printed["format"] == "roachevo-compare/5" and printed["mixed_versions"] is None
    assert printed["fronts"] is None and set(printed["files"]) == {"figure", "json"}
    assert [g["objective"] for g in printed["groups"]] == ["search objective"] * 2
    assert printed["pairs"][0]["objective"] == "search objective"
    assert (out / "learning_curves.png").stat().st_size > 10_000
    tables = runner.invoke(_app(), [*args, "--out", str(out)])
    assert tables.exit_code == 0 and tables.stdout == ""
    for text in (
        "Final results",
        "Table 5.3",
        "Tip primitive - sphere",
        "N m/rad",
        "lower in 5 of 5 seeds",
        "Holm-adjusted over 1 comparison (every pair this compare prints)",
        "p, Holm-adjusted",
        "paired, 5 seeds",
        "too few seeds to tell",
    ):
        assert text in tables.stderr, text


def _one_line_error(args: list[str], expected: str) -> None:
    result = runner.invoke(_app(), ["compare", *args])
    assert result.exit_code == 2, result.output
    assert isinstance(result.exception, SystemExit)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and expected in lines[0], result.stderr
    assert "Traceback" not in result.output


def test_bad_inputs_give_one_line_and_exit_2(runs: Path, tmp_path: Path) -> None:
    (tmp_path / "file.txt").write_text("x", encoding="utf-8")
    (tmp_path / "empty").mkdir()
    RunDir.create(tmp_path / "fresh", "r", load_text("name: r\n"), 3, ["test"])
    broken = tmp_path / "broken"
    shutil.copytree(runs / "runs" / "hilly", broken)
    (broken / "spec.yaml").unlink()
    good = str(runs / "runs" / "hilly")
    _one_line_error([good, str(tmp_path / "nope")], "no such run directory or group")
    _one_line_error([good, str(tmp_path / "zzz-*")], "no run directory matches this pattern")
    _one_line_error([good, str(tmp_path / "file.txt")], "a file, not a run directory")
    _one_line_error([good, str(tmp_path / "empty")], "neither a run directory nor a directory")
    _one_line_error([good, str(tmp_path / "fresh" / "r")], "no finished generation yet")
    _one_line_error([good, str(broken)], "no spec.yaml")
    (tmp_path / "corrupt").mkdir()
    shutil.copytree(runs / "runs" / "hilly", tmp_path / "corrupt" / "c")
    (tmp_path / "corrupt" / "c" / "run.sqlite").write_bytes(b"not a database at all" * 100)
    _one_line_error([good, str(tmp_path / "corrupt" / "c")], "run.sqlite")
    _one_line_error([good, "--out", str(tmp_path / "file.txt" / "sub")], "cannot write")


def test_run_without_generations_is_skipped_inside_a_group(runs: Path, tmp_path: Path) -> None:
    group = tmp_path / "group"
    shutil.copytree(runs / "groups" / "reinforce", group)
    RunDir.create(group, "reinforce-s5", load_text("name: r\nseed: 5\n"), 3, ["test"])
    data = build_comparison([str(group)]).as_dict()
    assert data["groups"][0]["seeds"] == 5 and len(data["groups"][0]["skipped"]) == 1
    assert any("skipped" in n and "no finished generation yet" in n for n in data["notes"])


def test_a_run_being_written_is_read(runs: Path, tmp_path: Path) -> None:
    path = make_run(tmp_path, "live", 0.2, generations=2)
    run = RunDir.open(path)
    run.update_manifest(status="running")
    with run.lock(), run.database() as db, db.transaction() as conn:
        conn.execute("INSERT INTO meta VALUES ('uncommitted', 'x')")  # a writer mid-transaction
        comparison = build_comparison([str(path), str(runs / "runs" / "hilly")])
        [live, _] = comparison.summaries
        assert live["runs"][0]["status"] == "running" and live["generations"]["median"] == 2
        assert any("live is still running" in n for n in comparison.notes)


def test_importing_the_command_stays_light() -> None:
    code = (
        "import sys, roachevo.cli.compare_command\n"
        "print(','.join(m for m in ('matplotlib', 'torch', 'mujoco') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


# --- two real tiny runs -------------------------------------------------------------------


@pytest.mark.slow
def test_compare_two_real_runs(tmp_path: Path) -> None:
    from roachevo.cli.app import app

    tiny = [
        "--set",
        "evolution.generations=2",
        "--set",
        "optimiser.population=4",
        "--set",
        "optimiser.iterations=1",
        "--set",
        "episode.steps=200",
    ]
    spec = str(ROOT / "examples" / "quickstart.yaml")
    for name, extra in (("a", []), ("b", ["--seed", "1", "--set", "optimiser.kind=hill_climb"])):
        args = ["run", spec, "--runs-dir", str(tmp_path), "--name", name, *tiny, *extra]
        result = runner.invoke(app, [*args, "--json"])
        assert result.exit_code == 0, result.output
    out = tmp_path / "cmp"
    result = runner.invoke(
        _app(), ["compare", str(tmp_path / "a"), str(tmp_path / "b"), "--out", str(out), "--json"]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    a, b = data["groups"]
    assert (a["optimisers"], b["optimisers"]) == (["reinforce"], ["hill_climb"])
    assert a["evaluations"]["median"] == b["evaluations"]["median"] == 8
    assert [len(c["generation"]) for c in data["curves"]] == [2, 2]
    # a run validates its best designs at its end: compare uses the held-out objectives
    assert a["objective"] == b["objective"] == "validated objective"
    validation = json.loads((tmp_path / "a" / "validation.json").read_text(encoding="utf-8"))
    best = validation["designs"][validation["best"]]
    assert a["final_objective"]["median"] == pytest.approx(best["objective"])
    assert a["best"]["design"] == best["design"]
    [pair] = data["pairs"]
    expected = a["final_objective"]["median"] - b["final_objective"]["median"]
    assert pair["difference"] == pytest.approx(expected) and pair["mann_whitney"] is None
    assert data["scenario"]["same"] and a["best"]["design"]["primitive"] in {
        "cube",
        "cylinder",
        "sphere",
    }
    assert (out / "learning_curves.png").stat().st_size > 10_000
