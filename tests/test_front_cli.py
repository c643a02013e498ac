"""A pareto run's front through the CLI: ``show`` (table, sentences, ``--json``), ``export`` /
``render --design front:K`` and ``evaluate --design RUN --pick front:K``."""

from __future__ import annotations

import io
import json
import math
import shutil
from pathlib import Path
from typing import Any

import pytest
from rich.console import Console
from typer.testing import CliRunner

from roachevo.cli.app import app
from roachevo.design.gene_table import REPORT_GENES, gene_value
from roachevo.design.io import load_design_file
from roachevo.evolve.front import normalised_hypervolume
from roachevo.optim.pareto import dominated_by, non_dominated
from roachevo.report.export import choose_evaluation
from roachevo.report.front_table import front_design_table
from roachevo.report.tables import fmt
from roachevo.store import RunDir

from .conftest import ROOT

pytestmark = pytest.mark.slow

runner = CliRunner()
PARETO = str(ROOT / "examples" / "pareto-flat-straight.yaml")
TINY = [
    "evolution.generations=2",
    "optimiser.population=6",
    "optimiser.iterations=2",
    "evaluation.episodes=2",
    "evaluation.backend=serial",
    "validation.episodes=4",
]
VERDICTS = {"better", "worse", "within noise", "not tested"}


def _cli(*args: Any) -> Any:
    return runner.invoke(app, [str(a) for a in args])


def _sets(values: list[str]) -> list[str]:
    return [a for v in values for a in ("--set", v)]


@pytest.fixture(scope="module")
def runs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A tiny validated pareto run, the same run without its validation (search front only)
    and a tiny weighted run."""
    runs_dir = tmp_path_factory.mktemp("front")
    result = _cli("run", PARETO, "--runs-dir", runs_dir, *_sets(TINY))
    assert result.exit_code == 0, result.output
    validated = runs_dir / "pareto-flat-straight"
    search = runs_dir / "search-only"
    shutil.copytree(validated, search)
    (search / "validation.json").unlink()
    weighted = ["evolution.generations=1", "optimiser.population=2", "optimiser.iterations=1"]
    weighted += ["episode.steps=150", "evaluation.backend=serial"]
    quick = str(ROOT / "examples" / "quickstart.yaml")
    result = _cli("run", quick, "--runs-dir", runs_dir, *_sets(weighted))
    assert result.exit_code == 0, result.output
    return {"validated": validated, "search": search, "weighted": runs_dir / "quickstart"}


def _show(run_dir: Path) -> dict[str, Any]:
    result = _cli("show", run_dir, "--json")
    assert result.exit_code == 0, result.output
    data: dict[str, Any] = json.loads(result.stdout)
    return data


def _points(entries: list[dict[str, Any]], metrics: list[str]) -> list[list[float]]:
    return [[float(e["metrics"][m]) for m in metrics] for e in entries]


@pytest.mark.parametrize("kind", ["validated", "search"])
def test_json_front_is_ranked_non_dominated_and_stored(runs: dict[str, Path], kind: str) -> None:
    data = _show(runs[kind])
    front, details = data["front"], data["front_details"]
    metrics = details["metrics"]
    assert metrics == ["deviation", "cost_of_transport"] and details["source"] == kind
    assert details["units"] == {"deviation": "m", "cost_of_transport": "-"}
    assert len(front) >= 2 and [e["rank"] for e in front] == list(range(1, len(front) + 1))
    assert all(e["source"] == kind for e in front)
    firsts = [e["metrics"]["deviation"] for e in front]
    assert firsts == sorted(firsts)
    assert non_dominated(_points(front, metrics)).all()
    run = RunDir.open(runs[kind])
    with run.database(readonly=True) as db:
        last = db.fronts()[-1]
        search = db.evaluations(role="search")
    assert details["search_generation"] == last.generation == 1
    assert details["reference"] == dict(zip(metrics, last.reference, strict=True))
    located = {(r.generation, r.iteration, r.candidate): r for r in search}
    for entry in front:
        row = located[(entry["generation"], entry["iteration"], entry["candidate"])]
        assert row.design == entry["design"] and row.role == "search"
        assert any(m["design"] == entry["design"] for m in last.members)
        if kind == "search":
            assert row.metrics == entry["metrics"]


def test_validated_front_entries_carry_cis_and_verdicts(runs: dict[str, Path]) -> None:
    validation = RunDir.open(runs["validated"]).load_validation()
    assert validation is not None
    front = _show(runs["validated"])["front"]
    assert sorted(e["validation_index"] for e in front) == validation["front"]["members"]
    for entry in front:
        stored = validation["designs"][entry["validation_index"]]
        assert entry["metrics"] == stored["metrics"] and entry["design"] == stored["design"]
        for metric in ("deviation", "cost_of_transport"):
            low, high = entry["ci"][metric]
            assert low <= entry["metrics"][metric] <= high
            assert entry["vs_standard"][metric]["verdict"] in VERDICTS


@pytest.mark.parametrize("kind", ["validated", "search"])
def test_hypervolume_is_the_fronts_normalised_hypervolume(runs: dict[str, Path], kind: str) -> None:
    data = _show(runs[kind])
    run = RunDir.open(runs[kind])
    objective = run.loaded_spec().spec.objective
    with run.database(readonly=True) as db:
        last = db.fronts()[-1]
    expected = normalised_hypervolume(objective, [e["metrics"] for e in data["front"]])
    assert data["hypervolume"] == pytest.approx(expected, rel=1e-12, abs=1e-15)
    search = normalised_hypervolume(objective, [m["metrics"] for m in last.members])
    assert data["search_hypervolume"] == pytest.approx(search, rel=1e-12, abs=1e-15)
    assert data["search_hypervolume"] == pytest.approx(last.hypervolume, rel=1e-12)
    if kind == "search":
        assert data["hypervolume"] == data["search_hypervolume"]


def _standard_point(run_dir: Path, kind: str, metrics: list[str]) -> tuple[list[float], list]:
    """The standard leg's point and the points it is compared with, recomputed here."""
    run = RunDir.open(run_dir)
    if kind == "validated":
        designs = run.load_validation()["designs"]
        others = [
            [float(d["metrics"][m]) for m in metrics]
            for d in designs[:-1]
            if d["failures"] == 0 and d["metrics"]
        ]
        return [float(designs[-1]["metrics"][m]) for m in metrics], others
    with run.database(readonly=True) as db:
        standard = db.evaluations(role="standard")[-1]
        others = _points(db.fronts()[-1].members, metrics)
    return [float(standard.metrics[m]) for m in metrics], others


@pytest.mark.parametrize("kind", ["validated", "search"])
def test_show_prints_the_front_and_where_the_standard_leg_stands(
    runs: dict[str, Path], kind: str
) -> None:
    result = _cli("show", runs[kind])
    assert result.exit_code == 0, result.output
    metrics = ["deviation", "cost_of_transport"]
    point, others = _standard_point(runs[kind], kind, metrics)
    k = dominated_by(point, others)
    expected = "on the front" if k == 0 else f"dominated by {k} design{'s' * (k != 1)}"
    [sentence] = [line for line in result.stderr.splitlines() if line.startswith("standard leg:")]
    assert expected in sentence
    assert ("not validated" in sentence) == (kind == "search")
    title = "Validated front" if kind == "validated" else "Search front after generation 1"
    assert title in result.stderr
    data = _show(runs[kind])
    assert data["front_details"]["standard"]["dominated_by"] == k
    [hv] = [line for line in result.stderr.splitlines() if line.startswith("hypervolume [-]:")]
    assert fmt(data["hypervolume"]) in hv and "deviation 0.3516 m" in hv
    assert ("search (not validated)" in hv) == (kind == "search")


def _table_rows(summary: dict[str, Any]) -> dict[str, list[str]]:
    """The design table's cells by K, as printed on a wide console."""
    console = Console(width=240, record=True, file=io.StringIO())
    console.print(front_design_table(summary))
    rows = {}
    for line in console.export_text().splitlines():
        cells = [c.strip() for c in line.strip("│").split("│")]
        if len(cells) == 1 + len(REPORT_GENES) and cells[0] and cells[0] != "K":
            rows[cells[0]] = cells[1:]
    return rows


def test_export_front_1_writes_the_first_table_row(runs: dict[str, Path], tmp_path: Path) -> None:
    summary = _show(runs["validated"])
    first = summary["front"][0]
    rows = _table_rows(summary)
    assert set(rows) == {str(e["rank"]) for e in summary["front"]} | {"standard"}
    assert rows["1"] == [fmt(gene_value(name, first["design"])) for name in REPORT_GENES]
    result = _cli("export", runs["validated"], "--out", tmp_path, "--design", "front:1")
    assert result.exit_code == 0, result.output
    design = load_design_file(tmp_path / "design.yaml").to_dict()
    assert design == first["design"]
    assert [fmt(gene_value(name, design)) for name in REPORT_GENES] == rows["1"]
    record = _yaml(tmp_path / "design.yaml")["evaluation"]
    assert record["design"] == "front:1" and record["role"] == "search"
    location = [record[k] for k in ("generation", "iteration", "candidate")]
    assert location == [first[k] for k in ("generation", "iteration", "candidate")]


def _yaml(path: Path) -> dict[str, Any]:
    import yaml

    data: dict[str, Any] = yaml.safe_load(path.read_text(encoding="utf-8"))
    return data


@pytest.mark.parametrize("kind", ["validated", "search"])
def test_choose_evaluation_maps_each_member_to_its_search_row(
    runs: dict[str, Path], kind: str
) -> None:
    front = _show(runs[kind])["front"]
    for entry in front:
        chosen = choose_evaluation(runs[kind], f"front:{entry['rank']}")
        row = chosen.row
        assert row.role == "search" and row.design == entry["design"]
        assert (row.generation, row.iteration, row.candidate) == (
            entry["generation"],
            entry["iteration"],
            entry["candidate"],
        )
        assert math.isfinite(row.objective) and chosen.which == f"front:{entry['rank']}"


def test_evaluate_pick_front_2_evaluates_that_member(runs: dict[str, Path]) -> None:
    run_dir = runs["validated"]
    second = _show(run_dir)["front"][1]
    spec = run_dir / "spec.yaml"
    args = ["evaluate", spec, "--design", run_dir, "--episodes", "1", "--json"]
    result = _cli(*args, "--pick", "front:2")
    assert result.exit_code == 0, result.output
    assert json.loads(result.stdout)["design"] == second["design"]
    best = _cli(*args)
    assert best.exit_code == 0, best.output
    assert json.loads(best.stdout)["design"] == _show(run_dir)["best"]["design"]


@pytest.mark.parametrize(
    ("kind", "pick", "needle"),
    [
        ("validated", "front:0", "whole number from 1"),
        ("validated", "front:99", "front:1 to front:"),
        ("search", "front:99", "the search front of"),
        ("validated", "front:x", "whole number from 1"),
        ("validated", "front:", "whole number from 1"),
        ("validated", "front:-1", "whole number from 1"),
        ("weighted", "front:1", "needs a pareto run"),
    ],
)
def test_bad_picks_are_one_line_and_exit_2(
    runs: dict[str, Path], tmp_path: Path, kind: str, pick: str, needle: str
) -> None:
    run_dir = runs[kind]
    commands = [
        ["export", run_dir, "--out", tmp_path / "e", "--design", pick],
        ["render", run_dir, "--out", tmp_path / "x.png", "--design", pick],
        ["evaluate", run_dir / "spec.yaml", "--design", run_dir, "--pick", pick],
    ]
    for args in commands:
        result = _cli(*args)
        assert result.exit_code == 2, result.output
        assert "Traceback" not in result.output
        assert result.exception is None or isinstance(result.exception, SystemExit)
        lines = result.stderr.strip().splitlines()
        assert len(lines) == 1 and needle in lines[0], result.stderr
    assert not (tmp_path / "e").exists() and not (tmp_path / "x.png").exists()


def test_pick_needs_a_run_directory(runs: dict[str, Path]) -> None:
    spec = runs["validated"] / "spec.yaml"
    result = _cli("evaluate", spec, "--design", "standard", "--pick", "front:1")
    assert result.exit_code == 2 and "needs --design RUN_DIR" in result.stderr
    result = _cli("evaluate", spec, "--design", runs["validated"], "--pick", "worst")
    assert result.exit_code == 2 and "--pick must be best, front:K or cell:KEY" in result.stderr


def test_weighted_runs_show_no_front(runs: dict[str, Path]) -> None:
    data = _show(runs["weighted"])
    assert not {"front", "hypervolume", "search_hypervolume", "front_details"} & set(data)
    result = _cli("show", runs["weighted"])
    assert result.exit_code == 0
    for needle in ("front (", "Front designs", "standard leg:", "hypervolume"):
        assert needle not in result.stderr
