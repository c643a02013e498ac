"""Runs under variation: paired episode seeds, stored episodes, held-out validation, versions."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from typer.testing import CliRunner

from roachevo.cli.app import app
from roachevo.design.record import Design
from roachevo.evolve.candidates import distinct_best
from roachevo.evolve.validation import FORMAT_VERSION, adjust_top_k
from roachevo.paired import holm
from roachevo.seeding import EVALUATION, derive_seed
from roachevo.stats import paired_difference, t_interval
from roachevo.store import RunDir

from .conftest import ROOT, run_rows
from .killpoint import Launcher

runner = CliRunner()
QUICK = str(ROOT / "examples" / "quickstart.yaml")
FIXTURE = ROOT / "tests" / "fixtures" / "runs" / "v01-quickstart"
VARIED = [
    "conditions={terrain: {friction: {min: 0.6, max: 1.0}}, start: {position_noise: 0.004, "
    "gait_phase: {min: 0, max: 3}}, robot: {payload: {min: 0, max: 0.05}}}",
    "evaluation.episodes=3",
    "evolution.generations=2",
    "optimiser.population=3",
    "optimiser.iterations=2",
    "episode.steps=300",
    "validation.episodes=4",
    "validation.top_k=2",
]
SETS = [arg for value in VARIED for arg in ("--set", value)]


def cli(*args: str):
    result = runner.invoke(app, list(args))
    assert "Traceback" not in result.output, result.output
    return result


@pytest.fixture(scope="module")
def varied(tmp_path_factory) -> Path:
    runs = tmp_path_factory.mktemp("varied")
    result = cli("run", QUICK, "--runs-dir", str(runs), *SETS, "--json")
    assert result.exit_code == 0, result.stderr
    return runs / "quickstart"


# -- statistics ---------------------------------------------------------------------------------
def test_paired_difference_matches_the_t_distribution_by_hand() -> None:
    a = [1.0, 2.0, 3.5, 4.0, 5.5]
    b = [1.5, 2.1, 3.0, 4.6, 6.5]
    d = np.subtract(a, b)
    out = paired_difference(a, b)
    se = d.std(ddof=1) / math.sqrt(len(d))
    half = stats.t.ppf(0.975, len(d) - 1) * se
    assert out["difference"] == pytest.approx(d.mean())
    assert out["ci"] == pytest.approx([d.mean() - half, d.mean() + half])
    t = d.mean() / se
    assert out["p"] == pytest.approx(2 * stats.t.sf(abs(t), len(d) - 1))
    assert out["verdict"] == "within noise" and out["pairs"] == 5
    better = paired_difference([x - 1.0 for x in b], b)
    assert better["verdict"] == "better" and better["p"] == 0.0
    worse = paired_difference([x + 0.5 + 0.01 * i for i, x in enumerate(b)], b)
    assert worse["verdict"] == "worse" and worse["p"] < 0.01
    failed = paired_difference([math.inf, 1.0], [1.0, 1.0])
    assert failed["pairs"] == 1 and failed["verdict"] == "not tested"
    assert t_interval([1.0]) is None


def _tests(*pairs: tuple[float, float]) -> list[dict]:
    """vs_standard entries (difference, raw p) whose unadjusted interval excludes 0 when
    p < 0.05, as ``paired_difference`` words them."""
    return [
        {"difference": d, "ci": [d - 0.01, d + 0.01], "p": p, "pairs": 16,
         "verdict": ("better" if d < 0 else "worse") if p < 0.05 else "within noise"}
        for d, p in pairs
    ]  # fmt: skip


def test_the_top_k_tests_are_one_holm_family_and_the_verdict_follows_the_adjusted_p() -> None:
    tests = _tests((-0.02, 0.01), (-0.01, 0.03), (0.005, 0.5), (0.03, 0.004))
    untested = {"difference": None, "ci": None, "p": None, "pairs": 0, "verdict": "not tested"}
    adjust_top_k([*tests, None, untested])
    raw = [t["p"] for t in tests]
    assert [t["p_adjusted"] for t in tests] == pytest.approx(holm(raw))
    assert [t["p_adjusted"] for t in tests] == pytest.approx([0.03, 0.06, 0.5, 0.016])
    # raw p 0.03 (its own interval excludes 0) is not 'better' once adjusted over 4 designs
    assert [t["verdict"] for t in tests] == ["better", "within noise", "within noise", "worse"]
    assert tests[0]["family"] == "Holm over the 4 designs compared with the standard leg"
    assert "p_adjusted" not in untested and untested["verdict"] == "not tested"


def _validation(tests: list[dict], version: int) -> dict:
    def entry(role: str, vs: dict | None) -> dict:
        return {"role": role, "design": Design().to_dict(), "generation": 1,
                "search_objective": 0.3, "objective": 0.3, "ci": [0.29, 0.31], "failures": 0,
                "vs_standard": vs}  # fmt: skip

    designs = [entry("search", t) for t in tests] + [entry("standard", None)]
    return {"format_version": version, "episodes": 16, "varies": True, "designs": designs,
            "best": 0, "evaluated_episodes": 16 * len(designs)}  # fmt: skip


def _text(table: object) -> str:
    from rich.console import Console

    console = Console(width=200, record=True)
    console.print(table)
    return " ".join(console.export_text().split())  # the title wraps at the table's width


def test_the_validation_table_shows_raw_and_adjusted_p_and_still_reads_format_1() -> None:
    from roachevo.report.validation_table import validation_sentence, validation_table

    assert FORMAT_VERSION == 3
    tests = _tests((-0.02, 0.01), (-0.01, 0.03))
    adjust_top_k(tests)
    text = _text(validation_table(_validation(tests, 2)))
    assert "p and verdicts Holm over the 2 designs compared with the standard leg" in text
    assert "p/Holm" in text and "0.02" in text and "0.03" in text
    assert "Holm over the 2 designs compared with the standard leg: 0.02" in (
        validation_sentence(_validation(tests, 2))
    )
    old = _validation(_tests((-0.02, 0.01), (-0.01, 0.03)), 1)  # no p_adjusted, no family
    text = _text(validation_table(old))
    assert "not adjusted for the k designs (validation.json of format 1)" in text
    assert "better" in text and "within noise" not in text  # its own, unadjusted verdicts
    assert "paired t-test p = 0.01, 16 paired" in validation_sentence(old)


def test_distinct_best_skips_duplicates_and_failures() -> None:
    a, b, c = ({**Design().to_dict(), "mass": m} for m in (0.001, 0.002, 0.003))
    rows = [(a, 0.5, 0), (b, math.inf, 0), (a, 0.4, 1), (c, 0.6, 1)]
    best = distinct_best(rows, 5)
    assert [x.search_objective for x in best] == [0.4, 0.6]
    assert [x.generation for x in best] == [1, 1]
    assert [x.design.mass for x in best] == [0.001, 0.003]
    assert len(distinct_best(rows, 1)) == 1


# -- a run under variation ----------------------------------------------------------------------
@pytest.mark.slow
def test_every_design_of_an_iteration_meets_the_same_conditions(varied: Path) -> None:
    with RunDir.open(varied).database(readonly=True) as db:
        evaluations = db.evaluations()
        episodes = db.episodes()
    assert len(episodes) == 3 * len(evaluations)
    for g in range(2):
        iteration0 = [derive_seed(0, EVALUATION, g, 0, 0, e) for e in range(3)]
        for i in range(2):
            seeds = {r.seeds for r in evaluations if (r.generation, r.iteration) == (g, i)}
            assert len(seeds) == 1
        standard = [r for r in evaluations if r.role == "standard" and r.generation == g]
        assert list(standard[0].seeds) == iteration0
    by_seed: dict[int, set[str]] = {}
    for row in episodes:
        by_seed.setdefault(row.seed, set()).add(json.dumps(row.conditions, sort_keys=True))
        assert set(row.conditions) == {"friction", "position_noise", "gait_phase", "payload"}
    assert all(len(c) == 1 for c in by_seed.values())  # same seed, same conditions
    assert len(by_seed) == 2 * 2 * 3  # generations x iterations x episodes
    # the aggregate is the mean over the stored episodes
    row = next(r for r in evaluations if r.role == "search" and math.isfinite(r.objective))
    mine = [
        e
        for e in episodes
        if (e.generation, e.iteration, e.candidate, e.role)
        == (row.generation, row.iteration, row.candidate, row.role)
    ]
    assert row.objective == pytest.approx(np.mean([e.objective for e in mine]), rel=1e-12)


@pytest.mark.slow
def test_validation_is_held_out_paired_and_shown(varied: Path) -> None:
    summary = json.loads(cli("show", str(varied), "--json").stdout)
    validation = summary["validation"]
    assert validation["episodes"] == 4 and validation["varies"] is True
    designs = validation["designs"]
    assert [d["role"] for d in designs] == ["search", "search", "standard"]
    for d in designs:
        assert set(d) >= {"design", "objective", "ci", "metrics", "vs_standard"}
    for d in designs[:-1]:
        assert set(d["vs_standard"]) >= {"difference", "ci", "p"}
    stored_tests = [d["vs_standard"] for d in designs[:-1] if d["vs_standard"]["p"] is not None]
    assert [t["p_adjusted"] for t in stored_tests] == pytest.approx(
        holm([t["p"] for t in stored_tests])
    )
    assert all(t["family"].startswith("Holm over the ") for t in stored_tests)
    assert designs[0]["design"] != designs[1]["design"]
    assert summary["best"]["source"] == "validated"
    assert summary["search_best"]["source"] == "search"
    assert summary["metrics_version"] == 2 and summary["seed_scheme"] == 2
    stored = RunDir.open(varied).load_validation()
    assert stored is not None
    with RunDir.open(varied).database(readonly=True) as db:
        search_seeds = {s for r in db.evaluations() for s in r.seeds}
    assert not set(stored["seeds"]) & search_seeds
    best = designs[validation["best"]]
    failures = [d["failures"] for d in designs[:-1]]
    assert best["failures"] == min(failures)


@pytest.mark.slow
def test_verify_redoes_the_validation_identically(varied: Path, tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    shutil.copytree(varied, copy)
    before = (copy / "validation.json").read_text()
    result = cli("verify", str(copy), "--json")
    assert result.exit_code == 0, result.stderr
    assert (copy / "validation.json").read_text() == before
    more = cli("verify", str(copy), "--episodes", "6", "--top-k", "1")
    assert more.exit_code == 0, more.stderr
    assert "Held-out validation" in more.stderr
    assert "Holm over the 1 design compared with the standard leg" in more.stderr
    assert any(word in more.stderr for word in ("within noise", "better", "worse"))
    data = json.loads((copy / "validation.json").read_text())
    assert data["episodes"] == 6 and len(data["designs"]) == 2


@pytest.mark.slow
def test_process_backend_matches_serial_under_variation(varied: Path, tmp_path: Path) -> None:
    result = cli(
        "run",
        QUICK,
        "--runs-dir",
        str(tmp_path),
        *SETS,
        "--set",
        "evaluation.backend=process",
        "--workers",
        "2",
    )
    assert result.exit_code == 0, result.stderr
    assert run_rows(tmp_path / "quickstart") == run_rows(varied)
    a = json.loads((tmp_path / "quickstart" / "validation.json").read_text())
    b = json.loads((varied / "validation.json").read_text())
    assert a == b


@pytest.mark.slow
def test_sigkill_then_resume_under_variation_equals_the_uninterrupted_run(
    varied: Path, tmp_path: Path, launcher: Launcher
) -> None:
    """Killed right after a batch's evaluation rows (before their episode rows), then, resumed
    from scratch, while writing its first checkpoint (tests/killpoint.py)."""
    points = [("rows", 3), ("checkpoint-torn", 1)]
    run_dir, done = launcher.kill_chain(points, tmp_path, Path(QUICK), SETS)
    assert done == [0, 1]  # no checkpoint before either kill
    result = cli("resume", str(run_dir))
    assert result.exit_code == 0, result.stderr
    assert run_rows(run_dir) == run_rows(varied)
    assert (run_dir / "validation.json").read_text() == (varied / "validation.json").read_text()


# -- runs made by roachevo 0.1 --------------------------------------------------------------------
@pytest.fixture
def old_run(tmp_path: Path) -> Path:
    target = tmp_path / "v01-quickstart"
    shutil.copytree(FIXTURE, target)
    return target


def test_an_old_run_shows_with_its_versions(old_run: Path) -> None:
    result = cli("show", str(old_run), "--json")
    assert result.exit_code == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["metrics_version"] == 1 and summary["seed_scheme"] == 1
    assert summary["metrics_position"] == "torso" and summary["validation"] is None
    assert summary["best"]["source"] == "search" and summary["generations_done"] == 2


def test_an_old_run_is_never_continued_with_new_metrics(old_run: Path) -> None:
    before = run_rows(old_run)
    for args in (["resume", str(old_run)], ["resume", str(old_run), "--generations", "3"]):
        result = cli(*args)
        assert result.exit_code == 2
        line = result.stderr.strip().splitlines()[-1]
        assert "metrics_version 1 and seed_scheme 1" in line and "metrics_version 2" in line
    assert run_rows(old_run) == before


@pytest.mark.slow
def test_verify_scores_an_old_run_with_the_new_metrics(old_run: Path) -> None:
    before = run_rows(old_run)
    result = cli("verify", str(old_run), "--json", "--top-k", "2")
    assert result.exit_code == 0, result.stderr
    data = json.loads(result.stdout)
    assert data["metrics_version"] == 2 and data["episodes"] == 1  # nothing varies
    assert len(data["designs"]) == 3
    assert run_rows(old_run) == before  # the run's own rows are untouched
    summary = json.loads(cli("show", str(old_run), "--json").stdout)
    assert summary["best"]["source"] == "validated"


def test_confirmation_episodes_are_disjoint_from_the_validation_episodes() -> None:
    from roachevo.evolve.validation import validation_seeds
    from roachevo.spec.loader import load_spec

    spec = load_spec(ROOT / "examples" / "robust-flat-straight.yaml").spec
    first, later = validation_seeds(spec, 8), validation_seeds(spec, 8, first=8)
    assert len(set(first)) == len(set(later)) == 8 and not set(first) & set(later)
    assert validation_seeds(spec, 16)[8:] == later
    nominal = load_spec(ROOT / "examples" / "flat-straight.yaml").spec
    assert len(validation_seeds(nominal, 32)) == 1  # nothing varies: one episode says it all
