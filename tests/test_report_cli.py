"""``roachevo report``, multi-seed ``run --seeds`` and transfer ``evaluate --design RUN_DIR``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from roachevo.cli.app import app
from roachevo.design.gene_table import REPORT_GENES
from roachevo.report import figures
from roachevo.spec.study import parse_seeds
from roachevo.store import RunDir

from .conftest import ROOT

runner = CliRunner()
QUICK = str(ROOT / "examples" / "quickstart.yaml")
TINY = [
    "--set",
    "evolution.generations=3",
    "--set",
    "optimiser.population=4",
    "--set",
    "optimiser.iterations=1",
    "--set",
    "episode.steps=200",
]


VARYING = [
    "--set",
    "evolution.generations=1",
    "--set",
    "optimiser.population=2",
    "--set",
    "optimiser.iterations=1",
    "--set",
    "episode.steps=200",
    "--set",
    "validation.episodes=4",
    "--set",
    "validation.top_k=2",
    "--set",
    "conditions={start: {position_noise: {min: 0.004, max: 0.006}}}",
]


@pytest.fixture(scope="module")
def validated(tmp_path_factory) -> Path:
    """A tiny run whose start position varies, validated on 4 held-out episodes."""
    runs = tmp_path_factory.mktemp("validated")
    args = ["run", QUICK, "--runs-dir", str(runs), "--name", "v", *VARYING]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    return runs / "v"


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    runs = tmp_path_factory.mktemp("study")
    result = runner.invoke(app, ["run", QUICK, "--runs-dir", str(runs), "--seeds", "0-2", *TINY])
    assert result.exit_code == 0, result.output
    return runs


def test_parse_seeds() -> None:
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("0,3,7") == [0, 3, 7]
    assert parse_seeds("1-2,9") == [1, 2, 9]
    for bad in ("", "a", "3-1", "1,1", "-2", "0-5000"):
        with pytest.raises(ValueError):
            parse_seeds(bad)


@pytest.mark.slow
def test_seeds_make_sibling_runs_with_their_own_seed(study: Path) -> None:
    names = sorted(p.name for p in study.iterdir())
    assert names == ["quickstart-s0", "quickstart-s1", "quickstart-s2"]
    seeds = [RunDir.open(study / n).loaded_spec().spec.seed for n in names]
    assert seeds == [0, 1, 2]
    bests = set()
    for name in names:
        summary = json.loads(runner.invoke(app, ["show", str(study / name), "--json"]).stdout)
        assert summary["status"] == "finished" and summary["generations_done"] == 3
        bests.add(json.dumps(summary["best"]["design"], sort_keys=True))
    assert len(bests) == 3  # different random starts end in different designs


@pytest.mark.slow
def test_rerunning_a_study_skips_finished_seeds(study: Path) -> None:
    result = runner.invoke(app, ["run", QUICK, "--runs-dir", str(study), "--seeds", "0-2", *TINY])
    assert result.exit_code == 0
    assert result.stderr.count("already finished") == 3


@pytest.mark.slow
def test_seed_and_seeds_conflict() -> None:
    result = runner.invoke(app, ["run", QUICK, "--seed", "1", "--seeds", "0-1"])
    assert result.exit_code == 2 and "give one of them" in result.stderr


@pytest.mark.slow
def test_report_writes_every_figure_and_markdown(study: Path, tmp_path: Path) -> None:
    run_dir = study / "quickstart-s0"
    out = tmp_path / "rep"
    result = runner.invoke(
        app, ["report", str(run_dir), "--out", str(out), "--format", "png", "--format", "svg"]
    )
    assert result.exit_code == 0, result.output
    names = {"learning_curve", "paths", "last_generation", "deviation_vs_cot", "genes"}
    for name in names:
        png = out / f"{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 5000
        assert (out / f"{name}.svg").read_text().lstrip().startswith("<?xml")
    text = (out / "report.md").read_text()
    for name in names:
        assert f"]({name}.png)" in text
    assert "| Spring constant | N m/rad |" in text and "Pearson r" in text
    assert "| initial (search objective) | search best (search objective) |" in text
    assert "Search objective per generation" in text
    bad = runner.invoke(app, ["report", str(run_dir), "--format", "bmp"])
    assert bad.exit_code == 2 and "unknown figure format" in bad.stderr
    assert runner.invoke(app, ["report", str(tmp_path)]).exit_code == 2


@pytest.mark.slow
def test_figure_records_match_the_database(study: Path) -> None:
    with RunDir.open(study / "quickstart-s1").database(readonly=True) as db:
        generations, rows = db.generations(), db.evaluations()
    curve = figures.curve_records(generations)
    assert list(curve.generation) == [0, 1, 2]
    assert np.all(np.diff(curve.best_so_far) <= 0)  # best so far never gets worse
    assert np.all(curve.best_so_far <= curve.best + 1e-12)
    last = figures.candidate_records(rows, 2)
    assert len(last.labels) == 4 and last.deviation.shape == (4,)
    trade = figures.tradeoff_records(rows)
    ok = [r for r in rows if r.role == "search" and np.isfinite(r.objective)]
    assert trade.deviation.size == len(ok) and -1.0 <= trade.pearson_r <= 1.0
    genes = figures.gene_records(generations)
    assert set(genes) == {"generation", *REPORT_GENES}
    assert genes["front.tip_height"][0] == generations[0].best_design["height"]


@pytest.mark.slow
def test_transfer_evaluation_beside_the_standard_leg(study: Path) -> None:
    run_dir = study / "quickstart-s0"
    curved = str(ROOT / "examples" / "flat-curved.yaml")
    result = runner.invoke(
        app, ["evaluate", curved, "--design", str(run_dir), "--compare-standard", "--json"]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    best = json.loads(runner.invoke(app, ["show", str(run_dir), "--json"]).stdout)["best"]["design"]
    assert data["design"] == best
    assert data["standard"]["design"]["primitive"] == "cylinder"
    assert data["seeds"] == data["standard"]["seeds"]
    human = runner.invoke(app, ["evaluate", curved, "--design", str(run_dir), "--compare-standard"])
    assert "standard" in human.stderr and "objective" in human.stderr


@pytest.mark.slow
def test_report_of_a_validated_run_has_its_validation(validated: Path, tmp_path: Path) -> None:
    out = tmp_path / "rep"
    result = runner.invoke(app, ["report", str(validated), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "(validated objective from validation.json)" in result.stderr
    png = out / "validation.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    text = (out / "report.md").read_text()
    validation = RunDir.open(validated).load_validation()
    assert validation is not None and validation["episodes"] == 4
    assert "## Validation" in text and "](validation.png)" in text
    header = (
        "| design | search objective | validated objective [95 % CI] | failed episodes | "
        "difference to the standard [95 % CI] | p (paired t-test, raw / Holm) | verdict |"
    )
    assert header in text
    *searched, standard = validation["designs"]
    for i, entry in enumerate(searched):  # one row per design, as `roachevo verify` prints it
        label = f"#{i + 1} g{entry['generation']}" + (" *" if i == validation["best"] else "")
        vs = entry["vs_standard"]
        row = (
            f"| {label} | {entry['search_objective']:.4g} | {entry['objective']:.4g} "
            f"[{entry['ci'][0]:.4g}, {entry['ci'][1]:.4g}] | {entry['failures']}/4 | "
            f"{vs['difference']:+.4g} [{vs['ci'][0]:.4g}, {vs['ci'][1]:.4g}] | "
            f"{vs['p']:.2g}/{vs['p_adjusted']:.2g} | "
            f"{vs['verdict']} |"
        )
        assert row in text
    assert f"| standard | - | {standard['objective']:.4g} [" in text and "| reference |" in text
    assert (
        "validated best (validated objective)" in text and "standard (validated objective)" in text
    )
    assert "- versions: metrics 2, seed scheme 2; final objective: validated objective" in text


@pytest.mark.slow
def test_validation_figure_records_match_validation_json(validated: Path) -> None:
    validation = RunDir.open(validated).load_validation()
    assert validation is not None
    records = figures.validation_records(validation)
    star = validation["best"]
    labels = [f"#{i + 1} g0" + (" *" if i == star else "") for i in range(2)]
    assert records.labels == [*labels, "standard"] and records.n == 4
    designs = validation["designs"]
    assert list(records.mean) == [d["objective"] for d in designs]
    assert list(records.low) == [d["ci"][0] for d in designs]
    assert list(records.high) == [d["ci"][1] for d in designs]
    for values, design in zip(records.episodes, designs, strict=True):
        assert list(values) == design["episode_objectives"]
        assert np.mean(values) == pytest.approx(design["objective"], rel=1e-12)
    with RunDir.open(validated).database(readonly=True) as db:
        curve = figures.curve_records(db.generations(), validation)
    assert curve.validated is not None
    (mean, low, high), standard = curve.validated
    assert (mean, low, high) == (designs[0]["objective"], *designs[0]["ci"])
    assert standard[0] == designs[-1]["objective"]
