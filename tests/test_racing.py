"""Racing validation: the group-sequential boundaries, the race's error rates on a synthetic
problem with known truth, and a raced validation of real designs through the serial backend."""

from __future__ import annotations

import ast
import json
import math
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from typer.testing import CliRunner

from roachevo.backends.serial import SerialBackend
from roachevo.cli.app import app
from roachevo.design.genome import design_from_tip
from roachevo.evolve import racing
from roachevo.evolve.candidates import Candidate
from roachevo.evolve.racing import BETTER, NOISE, WORSE, Race
from roachevo.evolve.validation import validate, validation_seeds
from roachevo.paired import holm
from roachevo.report.summary import validation_summary
from roachevo.report.validation_table import validation_sentence, validation_table
from roachevo.spec.loader import load_spec
from roachevo.stats import paired_t_p
from roachevo.store import RunDir

from .conftest import ROOT

QUICK = ROOT / "examples" / "quickstart.yaml"
VARIED = [
    "conditions={terrain: {friction: {min: 0.6, max: 1.0}}, start: {position_noise: 0.004, "
    "gait_phase: {min: 0, max: 3}}, robot: {payload: {min: 0, max: 0.05}}}",
    "episode.steps=100",
    "validation.episodes=12",
]
RACES, K, N = 1000, 5, 32


# -- the boundaries -----------------------------------------------------------------------------
def test_looks_are_rounds_after_the_second_and_never_past_n() -> None:
    assert racing.looks(32) == [8, 12, 16, 20, 24, 28, 32]
    assert racing.looks(64) == [16, 24, 32, 40, 48, 56, 64]
    assert racing.looks(12) == [8, 12] and racing.looks(8) == [8] and racing.looks(3) == [3]
    assert racing.looks(34)[-2:] == [32, 34]


def test_pocock_boundaries_match_the_published_values() -> None:
    """Lan-DeMets Pocock-type spending, 5 equal looks, two-sided 0.05: the values tabulated by
    gsDesign (sfLDPocock) and Jennison & Turnbull (2000), to 3 decimals."""
    c = racing.boundaries((0.2, 0.4, 0.6, 0.8, 1.0), 0.05, racing.BEST)
    assert c == pytest.approx((2.438, 2.427, 2.410, 2.397, 2.386), abs=6e-4)


@pytest.mark.parametrize("name", [racing.STANDARD, racing.BEST])
def test_each_look_spends_its_increment_by_the_multivariate_normal(name: str) -> None:
    """Independent check of the recursion: P(no crossing before j, crossing at j) computed
    from the joint normal of (Z_1, Z_2, Z_3), corr(Z_i, Z_j) = sqrt(t_i / t_j) (Genz's
    integration in scipy), equals the spending increment."""
    t = (0.25, 0.5, 1.0)
    c = racing.boundaries(t, 0.05, name)
    cov = np.sqrt(np.minimum.outer(t, t) / np.maximum.outer(t, t))
    for j in (1, 2):
        before = _inside(cov[:j, :j], c[:j])  # no crossing at looks 1 .. j - 1
        spent = racing.spending(name, t[j], 0.05) - racing.spending(name, t[j - 1], 0.05)
        assert before - _inside(cov[: j + 1, : j + 1], c[: j + 1]) == pytest.approx(spent, abs=2e-4)


def _inside(cov: np.ndarray, c: tuple[float, ...]) -> float:
    """P(|Z_i| < c_i for every i) for the joint normal with covariance ``cov``."""
    upper = np.asarray(c, dtype=float)
    dist = stats.multivariate_normal(np.zeros(upper.size), cov, seed=0)
    return float(dist.cdf(upper, lower_limit=-upper))


def test_the_repeated_p_inverts_the_boundaries() -> None:
    fractions = tuple(m / N for m in racing.looks(N))
    for alpha, rel in ((1e-5, 1e-3), (0.001, 1e-3), (0.01, 1e-3), (0.05, 1e-3), (0.3, 5e-3)):
        c = np.array(racing.boundaries(fractions, alpha, racing.STANDARD))
        for j, cj in enumerate(c):
            assert racing.look_p(np.array([cj]), j, fractions)[0] == pytest.approx(alpha, rel=rel)
    assert racing.look_p(np.array([0.0]), 0, fractions)[0] == 1.0


def test_the_decision_module_reads_numbers_only() -> None:
    tree = ast.parse(Path(racing.__file__).read_text())
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert imported <= {
        "__future__",
        "math",
        "functools",
        "numpy",
        "scipy.special",
        "roachevo.paired",
    }


# -- the synthetic race: known truth --------------------------------------------------------------
def _draws(mu: np.ndarray, seed: int) -> np.ndarray:
    """``(RACES, K + 1, N)`` episode objectives: design i (the last is the standard) scores
    ``10 + mu_i + u_e + eps_ie``: an episode effect shared by all designs (sd 3) and noise of
    sd sqrt(1/2), so each paired difference with the standard has sd 1."""
    rng = np.random.default_rng(seed)
    u = 3.0 * rng.standard_normal((RACES, 1, N))
    eps = math.sqrt(0.5) * rng.standard_normal((RACES, K + 1, N))
    return 10.0 + np.append(mu, 0.0)[None, :, None] + u + eps


def _race(objectives: np.ndarray) -> Race:
    state = Race(K, N, races=objectives.shape[0])
    for n in state.looks:
        state.look(objectives[:, :, :n])
    return state


def _fixed_better(objectives: np.ndarray) -> np.ndarray:
    """Fixed validation's verdicts on all N episodes: paired t-test, Holm over the K."""
    out = np.zeros((objectives.shape[0], K), dtype=bool)
    for r, race in enumerate(objectives):
        d = race[:K] - race[K]
        adjusted = holm([paired_t_p(row) for row in d])
        pairs = zip(adjusted, d.mean(axis=1), strict=True)
        out[r] = [a is not None and a < 0.05 and m < 0 for a, m in pairs]
    return out


def test_a_race_keeps_the_false_better_rate_and_reports_its_power(capsys) -> None:
    """1,000 races of K = 5 candidates on N = 32 paired episodes: all equal to the standard
    (every 'better' is false), then one better by 0.5 sd of its episode differences."""
    null = _race(_draws(np.zeros(K), 1))
    _, codes = null.verdicts()
    false_better = float((codes == BETTER).any(axis=1).mean())
    false_any = float(np.isin(codes, (BETTER, WORSE)).any(axis=1).mean())
    assert false_better <= 0.05 and false_any <= 0.05 + 2 * math.sqrt(0.05 * 0.95 / RACES)
    assert (null.episodes <= N).all() and (null.standard_episodes <= N).all()
    mu = np.array([-0.5, 0.0, 0.0, 0.0, 0.0])
    objectives = _draws(mu, 2)
    better = _race(objectives)
    _, codes = better.verdicts()
    power = float((codes[:, 0] == BETTER).mean())
    fixed_power = float(_fixed_better(objectives)[:, 0].mean())
    others = float((codes[:, 1:] == BETTER).any(axis=1).mean())
    clear = _draws(np.array([-1.0, 0.0, 0.0, 0.0, 0.0]), 3)
    clear_power = float((_race(clear).verdicts()[1][:, 0] == BETTER).mean())
    clear_fixed = float(_fixed_better(clear)[:, 0].mean())
    fixed_n = N * (K + 1)
    with capsys.disabled():
        print(
            f"\nracing, {RACES} races of {K} candidates, N = {N}: false 'better' "
            f"{false_better:.3f} (any false verdict {false_any:.3f}), mean episodes "
            f"{null.spent.mean():.1f} of {fixed_n}; one better by 0.5 sd: power {power:.3f} "
            f"(fixed validation {fixed_power:.3f}), false 'better' among the others "
            f"{others:.3f}, mean episodes {better.spent.mean():.1f}, the better one "
            f"chosen best {float((better.best == 0).mean()):.3f}; by 1 sd: power "
            f"{clear_power:.3f} (fixed validation {clear_fixed:.3f})"
        )
    assert power >= 0.35 and power <= fixed_power and others <= 0.05
    assert null.spent.mean() < 0.6 * fixed_n and better.spent.mean() < 0.7 * fixed_n
    assert float((better.best == 0).mean()) > 0.7 and clear_power >= 0.9


def test_a_race_decides_only_from_the_prefix_it_saw() -> None:
    objectives = _draws(np.array([-0.8, 0.0, 0.0, 0.3, 0.0]), 3)[:50]
    state = Race(K, N, races=50)
    for n in state.looks:
        seen = objectives[:, :, :n].copy()
        running = np.append(state.active, state.active.any(axis=1, keepdims=True), axis=1)
        seen[~running] = np.nan  # a stopped design's episodes were never run
        state.look(seen)
    again = _race(objectives[:50])
    for name in ("episodes", "vs_standard", "vs_best", "stopped_at", "p", "best"):
        assert np.array_equal(getattr(state, name), getattr(again, name)), name
    assert (state.stopped_at >= 0).all()
    assert (state.episodes == np.array(state.looks)[state.stopped_at]).all()
    adjusted, codes = state.verdicts()
    raced = np.isin(state.vs_standard, (BETTER, WORSE))
    assert (codes[raced] == state.vs_standard[raced]).all()  # a race's crossing stays a rejection
    assert ((adjusted < 0.05) == np.isin(codes, (BETTER, WORSE))).all()
    assert (codes != NOISE).sum() >= 20


# -- a raced validation through the serial backend ----------------------------------------------
@pytest.fixture(scope="module")
def raced() -> tuple[dict, dict, list[int]]:
    spec = load_spec(QUICK, overrides=VARIED).spec
    standard = design_from_tip(spec.robot.standard_tip)
    candidates = [
        Candidate(replace(standard, height=0.012), "search", 0.30, 1),
        Candidate(replace(standard, mass=0.004), "search", 0.31, 1),
    ]
    backend = SerialBackend(spec)
    race = validate(spec, backend, candidates, racing=True)
    again = validate(spec, backend, candidates, racing=True)
    assert race == again  # deterministic
    fixed = validate(spec, backend, candidates)
    return race, fixed, validation_seeds(spec, 12)


def test_a_raced_validation_runs_prefixes_of_the_validation_seeds(raced) -> None:
    race, fixed, seeds = raced
    assert race["seeds"] == seeds and race["episodes"] == 12
    assert race["fixed_episodes"] == fixed["fixed_episodes"] == fixed["evaluated_episodes"] == 36
    used = [d["episodes"] for d in race["designs"]]
    assert all(8 <= n <= 12 and n in race["racing"]["looks"] for n in used)
    assert race["evaluated_episodes"] == sum(used) <= race["fixed_episodes"]
    assert used[-1] == max(used)  # the standard ran while any candidate did
    for mine, full in zip(race["designs"], fixed["designs"], strict=True):
        # the same episodes as the fixed validation's first ones: a prefix of the stream
        assert mine["episode_objectives"] == full["episode_objectives"][: mine["episodes"]]
    assert "racing" not in fixed and "stopped" not in fixed["designs"][0]


def test_a_raced_validation_s_verdicts_follow_its_repeated_p_values(raced) -> None:
    race, _, _ = raced
    tests = [d["vs_standard"] for d in race["designs"][:-1]]
    assert race["designs"][-1]["vs_standard"] is None
    assert [t["p_adjusted"] for t in tests] == pytest.approx(holm([t["p"] for t in tests]))
    for t, d in zip(tests, race["designs"][:-1], strict=True):
        sign = "better" if t["difference"] < 0 else "worse"
        assert t["verdict"] == (sign if t["p_adjusted"] < 0.05 else "within noise")
        assert t["pairs"] == d["episodes"] - d["failures"]
        assert t["ci"][0] <= t["difference"] <= t["ci"][1]
        assert "repeated p-values" in t["family"] and d["stopped"]["reason"]
    assert race["best"] in (0, 1)
    assert race["racing"]["boundaries"]["vs_standard"][-1] > stats.norm.ppf(1 - 0.05 / 4)


def test_nothing_varies_or_a_front_is_never_raced() -> None:
    nominal = load_spec(ROOT / "examples" / "flat-straight.yaml", overrides=["episode.steps=50"])
    spec = nominal.spec
    standard = Candidate(design_from_tip(spec.robot.standard_tip), "search", 0.3, 0)
    result = validate(spec, SerialBackend(spec), [standard], 8, racing=True)
    assert "racing" not in result and result["episodes"] == 1
    assert result["evaluated_episodes"] == result["fixed_episodes"] == 2
    varied = [
        VARIED[0],
        "episode.steps=50",
        "objective.reference={deviation: 1, cost_of_transport: 50}",
    ]
    spec = load_spec(ROOT / "examples" / "pareto-flat-straight.yaml", overrides=varied).spec
    result = validate(spec, SerialBackend(spec), [standard], 4, racing=True)
    assert "front" in result and "racing" not in result
    assert result["evaluated_episodes"] == result["fixed_episodes"] == 8


# -- shown, and old files still read ------------------------------------------------------------
def _text(renderable: object, width: int = 80) -> list[str]:
    from rich.console import Console

    console = Console(width=width, record=True)
    console.print(renderable)
    return console.export_text().splitlines()


def test_a_raced_validation_is_shown_within_80_columns(raced, tmp_path: Path) -> None:
    race, _, _ = raced
    lines = _text(validation_table(race))
    assert max(len(line) for line in lines) <= 80
    text = " ".join(" ".join(lines).split())
    assert f"racing: {race['evaluated_episodes']} of 36 episodes" in text
    assert "raced" in text and f"0/{race['designs'][0]['episodes']}" in text
    sentence = validation_sentence(race)
    assert "repeated" in sentence and f"racing ran {race['evaluated_episodes']} of 36" in sentence
    run_dir = tmp_path / "v02-cmaes"
    shutil.copytree(ROOT / "tests" / "fixtures" / "runs" / "v02-cmaes", run_dir)
    old = _show(run_dir)["validation"]  # format 1: fixed, one episode
    assert old["evaluated_episodes"] == old["fixed_episodes"] == 6 and old["racing"] is None
    assert "stopped" not in old["designs"][0]
    RunDir.open(run_dir).save_validation(race)
    shown = _show(run_dir)["validation"]
    assert shown["evaluated_episodes"] == race["evaluated_episodes"]
    assert shown["fixed_episodes"] == 36 and shown["racing"]["looks"] == [8, 12]
    assert [d["episodes"] for d in shown["designs"]] == [d["episodes"] for d in race["designs"]]
    assert validation_summary(race)["designs"][0]["stopped"] == race["designs"][0]["stopped"]


def _show(run_dir: Path) -> dict:
    result = CliRunner().invoke(app, ["show", str(run_dir), "--json"])
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)
