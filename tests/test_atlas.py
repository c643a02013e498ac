"""The design atlas: cells named in the spec, one elite per cell, each validated and paired."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from roachevo.cli.app import app
from roachevo.design.atlas import axes_of, cell_key, cell_of, elites
from roachevo.design.genes import genes_of
from roachevo.design.genome import DesignSpace
from roachevo.design.record import Design
from roachevo.paired import holm
from roachevo.sim.evaluate import SCALARS
from roachevo.spec.atlas import ATLAS_METRICS, declared_genes
from roachevo.spec.loader import load_text
from roachevo.store import RunDir

from .conftest import ROOT

runner = CliRunner()
QUICK = str(ROOT / "examples" / "quickstart.yaml")
ATLAS = "atlas={cells: [primitive, joints], bins: {speed: {count: 2, min: 0.0, max: 0.3}}}"
SETS = [
    "conditions={terrain: {friction: {min: 0.6, max: 1.0}}, start: {gait_phase: {min: 0, max: 6}}}",
    "evaluation.episodes=2",
    "evolution.generations=2",
    "optimiser={kind: random, population: 8, iterations: 2}",
    "episode.steps=250",
    "validation.episodes=6",
    "validation.top_k=2",
    ATLAS,
]


def cli(*args: str):
    result = runner.invoke(app, list(args))
    assert "Traceback" not in result.output, result.output
    return result


def sets(values: list[str]) -> list[str]:
    return [arg for value in values for arg in ("--set", value)]


@pytest.fixture(scope="module")
def atlas_run(tmp_path_factory) -> Path:
    runs = tmp_path_factory.mktemp("atlas")
    result = cli("run", QUICK, "--runs-dir", str(runs), *sets(SETS), "--json")
    assert result.exit_code == 0, result.stderr
    return runs / "quickstart"


# -- the spec -----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("atlas", "message"),
    [
        ("{cells: [tip_mass]}", "atlas.cells (--set): 'tip_mass' is continuous: bin it under"),
        ("{cells: [shape]}", "atlas.cells (--set): 'shape' is not a gene of this design space"),
        ("{cells: [], bins: {primitive: 2}}", "'primitive' is categorical: list it under"),
        ("{cells: [primitive], bins: {speed: 3}}", "(a metric needs {count, min, max})"),
        ("{cells: [primitive], bins: {speed: {count: 2, min: 1, max: 0}}}", "must be above min"),
        ("{cells: [primitive, primitive]}", "an axis is named twice"),
        ("{cells: []}", "an atlas needs at least one axis"),
        ("{cells: [primitive], bins: {tip_mass: 0}}", "atlas.bins.tip_mass"),
    ],
)
def test_a_bad_atlas_gets_one_located_line_and_exit_2(atlas: str, message: str) -> None:
    result = cli("validate", QUICK, "--set", f"atlas={atlas}")
    assert result.exit_code == 2
    assert message in result.stderr
    assert "1 problem(s)" in result.stderr and len(result.stderr.splitlines()) == 2


def test_declared_gene_names_match_the_runtime_gene_list() -> None:
    spaces = [
        "{}",
        "{groups: {front: {tip_mass: {min: 0.001, max: 0.01}, primitive: [cube, sphere], "
        "joints: {min: 0, max: 2}}, rear: {spoke_length: {min: 0.02, max: 0.04}}}, "
        "gait: {frequency: {min: 1, max: 3}}}",
        "{gait: {frequency: {min: 1, max: 3}, steering_gain: {min: 0.1, max: 0.5}}}",
    ]
    for space in spaces:
        spec = load_text(f"design_space: {space}\n", "x.yaml").spec
        genes = genes_of(spec.design_space)
        assert declared_genes(spec.design_space) == {g.name: g.categorical for g in genes}


def test_every_episode_scalar_can_be_binned() -> None:
    assert set(ATLAS_METRICS) == set(SCALARS)


def test_a_log_scaled_gene_gets_log_spaced_cells() -> None:
    spec = load_text("atlas: {cells: [primitive], bins: {tip_mass: 2}}\n", "x.yaml").spec
    [_, mass] = axes_of(spec.atlas, DesignSpace.of(spec))
    lo, mid, hi = mass.edges
    assert (lo, hi) == pytest.approx((0.001, 0.05))
    assert mid == pytest.approx(math.sqrt(lo * hi))  # the normalised midpoint of a log gene
    light = Design(primitive="sphere", mass=0.002, joints=0)
    space = DesignSpace.of(spec)
    assert cell_of((mass,), space, light, {}) == (0,)
    assert cell_of((mass,), space, Design(primitive="sphere", mass=0.04, joints=0), {}) == (1,)


def test_map_elites_needs_an_atlas() -> None:
    result = cli("validate", QUICK, "--set", "optimiser={kind: map_elites, population: 8}")
    assert result.exit_code == 2
    assert "map_elites fills an atlas: add an atlas section" in result.stderr


def test_a_spec_without_an_atlas_keeps_its_hash() -> None:
    """Runs made before the atlas existed still resume: their spec hash is unchanged (the
    value pinned here is the hash roachevo gave this example before the atlas section)."""
    from roachevo.spec.loader import load_spec

    loaded = load_spec(ROOT / "examples" / "flat-straight.yaml")
    assert loaded.spec.atlas is None
    assert loaded.hash == "043a9bd17d16411018e09bc9c07f4ec52c7bcd5e59452d6373677e04e8edb158"
    with_atlas = load_text("atlas: {cells: [primitive]}\n", "x.yaml")
    assert with_atlas.hash != load_text("{}\n", "x.yaml").hash


# -- a run's atlas ------------------------------------------------------------------------------
def test_each_cell_holds_its_best_search_evaluation(atlas_run: Path) -> None:
    run = RunDir.open(atlas_run)
    spec = run.loaded_spec().spec
    space = DesignSpace.of(spec)
    axes = axes_of(spec.atlas, space)
    atlas = run.load_atlas()
    with run.database(readonly=True) as db:
        rows = db.evaluations(role="search")
    by_cell: dict[str, list[float]] = {}
    for row in rows:  # an independent placement: speed bins by hand, genes from the design
        if not math.isfinite(row.objective):
            continue
        design = Design.from_dict(row.design)
        speed_bin = min(max(int(row.metrics["speed"] / 0.15), 0), 1)
        prim = spec.design_space.primitives.index(design.primitive)
        key = cell_key(axes, (prim, design.joints, speed_bin))
        by_cell.setdefault(key, []).append(row.objective)
    assert {c["key"] for c in atlas["cells"]} == set(by_cell)
    for cell in atlas["cells"]:
        assert cell["search_objective"] == min(by_cell[cell["key"]])
    assert len(elites(axes, space, rows)) == len(atlas["cells"])
    assert atlas["cells_total"] == 3 * 4 * 2


def test_every_elite_is_validated_on_the_runs_held_out_episodes(atlas_run: Path) -> None:
    run = RunDir.open(atlas_run)
    atlas, validation = run.load_atlas(), run.load_validation()
    assert atlas["validated"] and atlas["seeds"] == validation["seeds"]
    assert atlas["evaluated_episodes"] == 6 * (len(atlas["cells"]) + 1)
    standard = np.array(atlas["standard"]["episode_objectives"], dtype=float)
    # the same standard leg on the same episodes as the run's validation
    assert standard.tolist() == validation["designs"][-1]["episode_objectives"]
    best = next(c for c in atlas["cells"] if c["key"] == atlas["best"])
    raw = []
    for cell in atlas["cells"]:
        v = cell["validation"]
        mine = np.array(v["episode_objectives"], dtype=float)  # None (failed) -> nan
        assert v["objective"] == pytest.approx(float(np.nanmean(mine)))
        test = v["vs_standard"]
        both = ~np.isnan(mine) & ~np.isnan(standard)
        assert test["mean"] == pytest.approx(float(np.mean((mine - standard)[both])))
        assert test["n"] == both.sum() and test["family"].startswith("Holm over the atlas's")
        raw.append(test["p"])
        if cell is best:
            assert v["vs_best"] is None
        else:
            best_eps = np.array(best["validation"]["episode_objectives"], dtype=float)
            d = (mine - best_eps)[~np.isnan(mine - best_eps)]
            assert v["vs_best"]["mean"] == pytest.approx(float(np.mean(d)))
    assert [c["validation"]["vs_standard"]["p_adjusted"] for c in atlas["cells"]] == holm(raw)
    rank = {
        c["key"]: (c["validation"]["failures"], c["validation"]["objective"])
        for c in atlas["cells"]
    }
    assert rank[atlas["best"]] == min(rank.values())  # fewest failed episodes, then lowest


def test_show_prints_the_atlas_and_json_has_its_cells(atlas_run: Path) -> None:
    text = cli("show", str(atlas_run))
    assert text.exit_code == 0
    assert "Design atlas" in text.stderr and "Holm over" in text.stderr
    data = json.loads(cli("show", str(atlas_run), "--json").stdout)
    cells = data["atlas"]["cells"]
    assert cells and {"key", "design", "search_objective", "validation"} <= set(cells[0])
    vs = cells[0]["validation"]["vs_standard"]
    assert {"mean", "ci", "p", "p_adjusted", "verdict", "test"} <= set(vs)
    assert "episode_objectives" not in cells[0]["validation"]


def test_a_cell_is_picked_by_its_key(atlas_run: Path, tmp_path: Path) -> None:
    atlas = RunDir.open(atlas_run).load_atlas()
    cell = atlas["cells"][-1]
    out = tmp_path / "export"
    result = cli("export", str(atlas_run), "--pick", f"cell:{cell['key']}", "--out", str(out))
    assert result.exit_code == 0, result.stderr
    exported = (out / "design.yaml").read_text()
    assert str(cell["design"]["primitive"]) in exported
    bad = cli("export", str(atlas_run), "--pick", "cell:sphere,9", "--out", str(out))
    assert bad.exit_code == 2
    assert "no filled cell 'sphere,9'" in bad.stderr and len(bad.stderr.splitlines()) == 1
    result = cli(
        "evaluate", QUICK, "--design", str(atlas_run), "--pick", f"cell:{cell['key']}",
        "--episodes", "1", "--json",
    )  # fmt: skip
    assert result.exit_code == 0, result.stderr


def test_a_run_without_an_atlas_has_none(tmp_path: Path) -> None:
    fixture = tmp_path / "v01-quickstart"
    shutil.copytree(ROOT / "tests" / "fixtures" / "runs" / "v01-quickstart", fixture)
    assert "atlas" not in json.loads(cli("show", str(fixture), "--json").stdout)
    out = tmp_path / "export"
    result = cli("export", str(fixture), "--pick", "cell:cube,0", "--out", str(out))
    assert result.exit_code == 2
    assert "cell:cube,0 needs a run with an atlas section" in result.stderr


def test_report_draws_the_atlas_and_compare_overlays_atlases(
    atlas_run: Path, tmp_path: Path
) -> None:
    from PIL import Image

    from roachevo.report.atlas_figures import atlas_grid

    result = cli("report", str(atlas_run), "--out", str(tmp_path / "report"))
    assert result.exit_code == 0, result.stderr
    text = (tmp_path / "report" / "report.md").read_text()
    assert "## Atlas" in text and "![atlas](atlas.png)" in text
    with Image.open(tmp_path / "report" / "atlas.png") as image:
        assert image.size[0] > 400
    atlas = RunDir.open(atlas_run).load_atlas()
    grid = atlas_grid(atlas)
    assert np.isfinite(grid.values).sum() == len(atlas["cells"])  # one value per filled cell
    assert grid.values.shape == (3, 4 * 2)
    best = next(c for c in atlas["cells"] if c["key"] == atlas["best"])
    assert grid.values[grid.best] == best["validation"]["objective"]
    second = tmp_path / "second"
    shutil.copytree(atlas_run, second)
    out = tmp_path / "compare"
    result = cli("compare", str(atlas_run), str(second), "--out", str(out))
    assert result.exit_code == 0, result.stderr
    data = json.loads((out / "comparison.json").read_text())
    assert (out / "atlases.png").is_file() and data["files"]["atlases"].endswith("atlases.png")
    [one, two] = data["atlases"]["runs"]
    assert one["cells"] == two["cells"] and set(one["cells"]) == {c["key"] for c in atlas["cells"]}


def test_a_study_plans_the_atlas_validation_episodes() -> None:
    from roachevo.runs.study_plan import episode_count

    plain = load_text("conditions: {terrain: {friction: {min: 0.6, max: 1.0}}}\n", "x.yaml").spec
    atlas = load_text(
        "conditions: {terrain: {friction: {min: 0.6, max: 1.0}}}\n"
        "atlas: {cells: [primitive, joints], bins: {tip_mass: 2}}\n",
        "x.yaml",
    ).spec
    held_out = plain.validation.episodes
    assert episode_count(atlas) - episode_count(plain) == (3 * 4 * 2 + 1) * held_out
