"""Fronts in ``roachevo report`` and ``roachevo compare``: records on hand-made rows, a real
report of a tiny pareto run, and compare of hand-made pareto groups (same and different
reference points)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from roachevo.cli.app import app
from roachevo.evolve.front import normalised_hypervolume
from roachevo.optim.pareto import hypervolume, non_dominated
from roachevo.report import front_figures as ff
from roachevo.report import pairwise
from roachevo.report.compare import build_comparison
from roachevo.report.compare_fronts import hypervolume_under
from roachevo.spec.loader import load_text
from roachevo.spec.search import ParetoObjective
from roachevo.store import EvaluationRow, FrontRow, GenerationRow, RunDir

from .conftest import ROOT

runner = CliRunner()
METRICS = ("deviation", "cost_of_transport")
DESIGN = {
    "primitive": "sphere",
    "height": 0.01,
    "width": 0.01,
    "mass": 0.005,
    "spring_constant": 0.05,
    "joints": 1,
}


def _row(generation: int, candidate: int, metrics: dict[str, float], role: str = "search"):
    objective = sum(metrics.values()) if metrics else math.inf
    iteration = -1 if role != "search" else 0
    return EvaluationRow(
        generation, iteration, candidate, role, DESIGN, None, objective, True,
        None if metrics else "body flipped", metrics, (candidate,), 0.1,
    )  # fmt: skip


def _member(generation: int, candidate: int, dev: float, cot: float) -> dict[str, Any]:
    return {
        "generation": generation,
        "iteration": 0,
        "candidate": candidate,
        "genome": None,
        "design": {**DESIGN, "mass": 0.001 * (candidate + 1)},
        "objective": dev + cot,
        "metrics": {"deviation": dev, "cost_of_transport": cot, "cross_track_error": 0.003},
    }


def _dc(dev: float, cot: float) -> dict[str, float]:
    return {"deviation": dev, "cost_of_transport": cot}


# --- records on hand-made rows ------------------------------------------------------------

ROWS = [
    _row(0, 0, _dc(3.5, 3.5), "initial"),
    _row(0, 0, _dc(1.0, 6.0), "standard"),
    _row(0, 0, _dc(3.5, 3.5)),
    _row(0, 1, _dc(1.5, 4.0)),
    _row(0, 2, {}),  # failed: spent, but no point
    _row(1, 0, _dc(0.9, 5.0), "standard"),
    _row(1, 0, _dc(2.0, 2.0)),
    _row(1, 1, _dc(4.0, 4.5)),
    _row(2, 0, _dc(0.9, 5.0), "standard"),
    _row(2, 0, _dc(3.0, 1.0)),
    _row(2, 1, _dc(2.5, 3.0)),
    _row(2, 2, _dc(6.0, 6.0)),
    _row(2, 3, _dc(1.0, 4.0)),
]
REFERENCE = (5.0, 5.0)
FINAL = [_member(2, 0, 3.0, 1.0), _member(0, 1, 1.5, 4.0), _member(1, 0, 2.0, 2.0)]
FINAL.append(_member(2, 3, 1.0, 4.0))  # dominates (1.5, 4.0): a stale member still drops out
FRONTS = [
    FrontRow(0, METRICS, REFERENCE, 0.12, [_member(0, 1, 1.5, 4.0)]),
    FrontRow(1, METRICS, REFERENCE, 0.31, [_member(0, 1, 1.5, 4.0), _member(1, 0, 2.0, 2.0)]),
    FrontRow(2, METRICS, REFERENCE, 0.39, FINAL),
]
VALIDATION = {
    "episodes": 4,
    "designs": [
        {"role": "search", "generation": 2, "metrics": _dc(1.2, 4.2), "failures": 0},
        {"role": "search", "generation": 1, "metrics": _dc(2.4, 2.5), "failures": 0},
        {"role": "search", "generation": 0, "metrics": _dc(2.6, 4.6), "failures": 0},
        {"role": "standard", "generation": None, "metrics": _dc(1.1, 5.5), "failures": 0},
    ],
    "front": {
        "metrics": list(METRICS),
        "reference": list(REFERENCE),
        "members": [0, 1],
        "hypervolume": 0.2484,
        "search_hypervolume": 0.39,
        "standard_on_front": True,
        "standard_dominated_by": 0,
        "dominates_standard": [],
    },
}


def test_hypervolume_curve_is_the_stored_one_against_cumulative_evaluations() -> None:
    records = ff.hypervolume_records(FRONTS, ROWS, VALIDATION)
    assert records.generation.tolist() == [0, 1, 2]
    assert records.hypervolume.tolist() == [0.12, 0.31, 0.39]
    # search rows only (failed ones count: they were spent), cumulative: 3, 3 + 2, 5 + 4
    assert records.evaluations.tolist() == [3, 5, 9]
    assert records.validated == 0.2484
    assert ff.hypervolume_records(FRONTS, ROWS).validated is None


def _area(stairs: np.ndarray, reference: tuple[float, float]) -> float:
    """Shoelace area of the staircase closed at the reference corner."""
    poly = np.vstack([stairs, [reference]])
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def test_front_line_is_non_dominated_sorted_and_closed_at_the_reference() -> None:
    records = ff.front_records(FRONTS[-1], ROWS, VALIDATION)
    assert records.metrics == METRICS
    # every successful search evaluation, with its generation; the failed one has no point
    assert records.points.tolist() == [
        [3.5, 3.5], [1.5, 4.0], [2.0, 2.0], [4.0, 4.5], [3.0, 1.0], [2.5, 3.0], [6.0, 6.0],
        [1.0, 4.0],
    ]  # fmt: skip
    assert records.generation.tolist() == [0, 0, 1, 1, 2, 2, 2, 2]
    assert records.front[:, 0].tolist() == [1.0, 1.5, 2.0, 3.0]  # sorted by the first metric
    assert records.front_generation.tolist() == [2, 0, 1, 2]
    [panel] = records.panels
    assert (panel.x, panel.y) == (0, 1)
    assert panel.line.tolist() == [[1.0, 4.0], [2.0, 2.0], [3.0, 1.0]]
    assert non_dominated(panel.line).all() and (np.diff(panel.line[:, 0]) > 0).all()
    assert (np.diff(panel.line[:, 1]) < 0).all()
    assert panel.stairs.tolist() == [
        [1.0, 5.0], [1.0, 4.0], [2.0, 4.0], [2.0, 2.0], [3.0, 2.0], [3.0, 1.0], [5.0, 1.0],
    ]  # fmt: skip
    # the staircase bounds exactly the dominated region: its area is the hypervolume
    assert _area(panel.stairs, REFERENCE) == pytest.approx(hypervolume(panel.line, REFERENCE))
    assert panel.validated_line.tolist() == [[1.2, 4.2], [2.4, 2.5]]
    assert records.validated.tolist() == [[1.2, 4.2], [2.4, 2.5]]
    assert {k: v.tolist() for k, v in records.markers.items()} == {
        "standard leg (search)": [0.9, 5.0],  # its last search evaluation
        "standard leg (held-out)": [1.1, 5.5],
        "initial design": [3.5, 3.5],
    }
    # the view holds the fronts, the markers, the reference and all but the far (6, 6)
    inside = (records.points <= records.high).all(axis=1) & (records.points >= records.low).all(1)
    assert panel.outside == 1 and records.points[~inside].tolist() == [[6.0, 6.0]]
    assert ff.front_records(FRONTS[-1], ROWS).validated.shape == (0, 2)


def test_three_metrics_give_three_pairwise_panels() -> None:
    names = ("deviation", "cost_of_transport", "cross_track_error")
    pts = [(1.0, 3.0, 2.0), (2.0, 1.0, 3.0), (3.0, 2.0, 1.0)]
    members = [
        {"generation": 0, "metrics": dict(zip(names, p, strict=True))} for p in pts
    ]  # fmt: skip
    rows = [_row(0, i, dict(zip(names, p, strict=True))) for i, p in enumerate(pts)]
    records = ff.front_records(FrontRow(0, names, (4.0, 4.0, 4.0), 0.3, members), rows)
    assert [(p.x, p.y) for p in records.panels] == [(0, 1), (0, 2), (1, 2)]
    lines = [p.line.tolist() for p in records.panels]
    assert lines == [
        [[1.0, 3.0], [2.0, 1.0]],  # (3, 2) is dominated by (2, 1) on this pair
        [[1.0, 2.0], [3.0, 1.0]],
        [[1.0, 3.0], [2.0, 1.0]],
    ]
    for panel in records.panels:
        assert non_dominated(panel.line).all()


def test_overlay_records_close_each_run_at_the_common_reference() -> None:
    runs = [np.array([[1.0, 4.0], [2.0, 2.0]]), np.array([[3.0, 1.0]])]
    records = ff.overlay_records(METRICS, (5.0, 6.0), [("a", runs, [None, np.array([[2, 2]])])])
    [group] = records.groups
    assert group.runs == 2 and [v.tolist() for v in group.validated] == [[[2.0, 2.0]]]
    assert group.search[1][0].tolist() == [[3.0, 6.0], [3.0, 1.0], [5.0, 1.0]]
    assert group.search[0][0].tolist() == [[1, 6], [1, 4], [2, 4], [2, 2], [5, 2]]


def test_figures_are_written(tmp_path: Path) -> None:
    front = ff.plot_front(ff.front_records(FRONTS[-1], ROWS, VALIDATION), tmp_path / "f.png", "t")
    volume = ff.plot_hypervolume(ff.hypervolume_records(FRONTS, ROWS), tmp_path / "h.svg", "t")
    assert front.stat().st_size > 10_000 and "<svg" in volume.read_text(encoding="utf-8")


def test_hypervolume_under_is_the_runs_own_arithmetic() -> None:
    objective = ParetoObjective(
        kind="pareto", metrics=list(METRICS), reference=dict(zip(METRICS, (2.0, 8.0), strict=True))
    )  # fmt: skip
    members = [_dc(0.5, 6.0), _dc(1.5, 2.0), _dc(1.0, 4.0)]
    points = np.array([[m["deviation"], m["cost_of_transport"]] for m in members])
    assert hypervolume_under(points, (2.0, 8.0)) == normalised_hypervolume(objective, members)


def test_higher_is_better_pairs_count_and_word_the_other_way() -> None:
    a = pairwise.Sample("a", (0.30, 0.32, 0.31), (0, 1, 2))
    b = pairwise.Sample("b", (0.20, 0.21, 0.22), (0, 1, 2))
    pair = pairwise.compare_samples(a, b, "search hypervolume", higher_is_better=True)
    assert pair["higher_is_better"] and pair["wins"] == {"wins": 3, "of": 3, "by_seed": True}
    # the same three seeds: paired, and 3 seeds cannot give p below 2 / 2^3 = 0.25
    assert pair["design"] == "paired by seed" and pair["verdict"] == "too few seeds to tell"
    assert pair["sentence"].startswith("too few seeds to tell: a vs b on the search hypervolume")
    assert "a is higher in 3 of 3 seeds" in pair["sentence"]
    assert pair["difference"] == pytest.approx(0.10)
    unpaired = pairwise.compare_samples(
        a, pairwise.Sample("b", b.values, (3, 4, 5)), "search hypervolume", higher_is_better=True
    )  # complete separation, 3 against 3: Mann-Whitney p = 0.1, still not below 0.05
    assert unpaired["design"] == "unpaired" and unpaired["p"] == pytest.approx(0.1)
    better = pairwise.compare_samples(
        pairwise.Sample("a", (0.30, 0.32, 0.31, 0.33), (0, 1, 2, 3)),
        pairwise.Sample("b", (0.20, 0.21, 0.22, 0.23), (4, 5, 6, 7)),
        "search hypervolume",
        higher_is_better=True,
    )  # 4 against 4: p = 2 / 70
    assert better["verdict"] == "better"
    assert better["sentence"].startswith("a is better than b on the search hypervolume")
    lower = pairwise.compare_samples(a, b, "objective")
    assert "higher_is_better" not in lower and lower["wins"]["wins"] == 0
    single = pairwise.compare_samples(
        pairwise.Sample("a", (0.3,), (0,)),
        pairwise.Sample("b", (0.2,), (0,)),
        "x",
        higher_is_better=True,
    )
    assert single["sentence"].startswith("a is better than b on the x (higher is better)")


# --- a real report of a tiny pareto run ---------------------------------------------------

TINY = [
    "--set", "seed=1", "--set", "evolution.generations=2", "--set", "optimiser.population=4",
    "--set", "optimiser.iterations=1", "--set", "evaluation.episodes=1",
    "--set", "evaluation.backend=serial", "--set", "episode.steps=200",
    "--set", "validation.episodes=2", "--set", "validation.top_k=3",
]  # fmt: skip


@pytest.fixture(scope="module")
def pareto_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    runs = tmp_path_factory.mktemp("pareto")
    spec = str(ROOT / "examples" / "pareto-flat-straight.yaml")
    result = runner.invoke(app, ["run", spec, "--runs-dir", str(runs), "--name", "p", *TINY])
    assert result.exit_code == 0, result.output
    return runs / "p"


@pytest.mark.slow
def test_report_of_a_pareto_run_has_its_front(pareto_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "report"
    result = runner.invoke(app, ["report", str(pareto_run), "--out", str(out)])
    assert result.exit_code == 0, result.output
    for name in ("front.png", "hypervolume.png", "learning_curve.png"):
        assert (out / name).stat().st_size > 10_000, name
    run = RunDir.open(pareto_run)
    with run.database(readonly=True) as db:
        fronts, rows, generations = db.fronts(), db.evaluations(), db.generations()
    validation = run.load_validation()
    assert validation is not None and validation.get("front")
    text = (out / "report.md").read_text(encoding="utf-8")
    front = text[text.index("## Front") : text.index("## Figures")]
    assert "![front](front.png)" in front and "![hypervolume](hypervolume.png)" in front
    reference = dict(zip(fronts[-1].metrics, fronts[-1].reference, strict=True))
    assert f"| reference point: Deviation, Eq. 3.1 | m | {reference['deviation']:.4g} |" in front
    assert f"| search hypervolume (search episodes) | - | {fronts[-1].hypervolume:.4g} |" in front
    validated = validation["front"]["hypervolume"]
    assert f"| validated hypervolume (held-out episodes) | - | {validated:.4g} |" in front
    assert "Standard leg: " in front
    on = validation["front"]["standard_on_front"]
    assert ("Standard leg: on the validated front" in front) == on
    records = ff.hypervolume_records(fronts, rows, validation)
    assert records.hypervolume.tolist() == [f.hypervolume for f in fronts]
    assert records.evaluations.tolist() == np.cumsum([g.evaluations for g in generations]).tolist()
    assert records.validated == validated


@pytest.mark.slow
def test_a_weighted_runs_report_has_no_front(tmp_path: Path) -> None:
    spec = str(ROOT / "examples" / "quickstart.yaml")
    tiny = [*TINY[:10], "--set", "validation.episodes=0"]
    result = runner.invoke(app, ["run", spec, "--runs-dir", str(tmp_path), "--name", "w", *tiny])
    assert result.exit_code == 0, result.output
    result = runner.invoke(app, ["report", str(tmp_path / "w"), "--out", str(tmp_path / "r")])
    assert result.exit_code == 0, result.output
    assert "## Front" not in (tmp_path / "r" / "report.md").read_text(encoding="utf-8")
    assert not (tmp_path / "r" / "front.png").exists()


# --- compare of hand-made pareto groups ---------------------------------------------------

SPEC = (
    "name: x\nseed: {seed}\noptimiser: {{kind: nsga2}}\nobjective: {{kind: pareto, metrics: "
    "[deviation, {m1}], reference: {{deviation: {r0}, {m1}: {r1}}}}}\n"
)


def make_pareto_run(
    root: Path,
    name: str,
    seed: int,
    members: list[tuple[float, float]],
    reference: tuple[float, float] = (1.0, 10.0),
    second: str = "cost_of_transport",
) -> Path:
    """A finished 2-generation pareto run whose final front is ``members`` (deviation and
    ``second``), its stored hypervolumes computed under ``reference`` as the loop does."""
    loaded = load_text(SPEC.format(seed=seed, r0=reference[0], r1=reference[1], m1=second))
    run = RunDir.create(root, name, loaded, 2, ["test"])
    front = [_member(1, i, d, c) for i, (d, c) in enumerate(members)]
    if second != "cost_of_transport":
        for m, (_, c) in zip(front, members, strict=True):
            m["metrics"][second] = c
    with run.database() as db:
        for g, kept in enumerate((front[:1], front)):
            points = np.array(members[: len(kept)], dtype=float)
            volume = hypervolume_under(points, reference)
            db.add_generation(GenerationRow(g, DESIGN, DESIGN, 0.5, 0.5, 0.6, 4, 0, 1.0, {}))
            db.add_front(FrontRow(g, ("deviation", second), reference, volume, kept))
    run.update_manifest(status="finished", generations_done=2)
    return run.path


def validate_front(path: Path, held_out: list[tuple[float, float]], volume: float) -> None:
    """A validation.json (format of roachevo.evolve.validation) whose front section's members
    are every validated design, with ``volume`` as its stored hypervolume."""

    def entry(role: str, dev: float, cot: float) -> dict[str, Any]:
        return {
            "role": role, "design": DESIGN, "generation": 1 if role == "search" else None,
            "search_objective": 0.5 if role == "search" else None, "objective": 0.4,
            "ci": [0.39, 0.41], "std": 0.01, "failures": 0, "failure": None,
            "metrics": _dc(dev, cot), "episode_objectives": [0.4] * 4,
            "vs_standard": None if role == "standard" else
            {"difference": -0.1, "ci": [-0.2, 0.0], "p": 0.05, "pairs": 4, "verdict": "better"},
        }  # fmt: skip

    designs = [entry("search", d, c) for d, c in held_out] + [entry("standard", 0.9, 9.0)]
    section = {
        "metrics": list(METRICS), "reference": [1.0, 10.0],
        "members": list(range(len(held_out))), "hypervolume": volume, "search_hypervolume": None,
        "standard_on_front": False, "standard_dominated_by": 1, "dominates_standard": [],
    }  # fmt: skip
    result = {
        "format_version": 1, "episodes": 4, "requested_episodes": 4, "varies": True,
        "seeds": [1, 2, 3, 4], "level": 0.95, "designs": designs, "best": 0,
        "evaluated_episodes": 4 * len(designs), "front": section,
    }  # fmt: skip
    RunDir.open(path).save_validation(result)


A_FRONTS = [[(0.5, 5.0)], [(0.2, 8.0), (0.6, 4.0)], [(0.4, 6.0)]]  # hypervolumes .25 .32 .24
B_FRONTS = [[(0.8, 9.0)], [(0.7, 7.0)], [(0.9, 5.0)]]  # .02 .09 .05
C_FRONTS = [[(0.4, 6.0)], [(0.5, 4.8)], [(0.5, 4.0)]]  # .24 .26 .30


@pytest.fixture(scope="module")
def groups(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """groups/a, groups/b and groups/c: three seeds each; a-s0, a-s1 and b-s0 validated."""
    root = tmp_path_factory.mktemp("fronts") / "groups"
    for label, fronts in (("a", A_FRONTS), ("b", B_FRONTS), ("c", C_FRONTS)):
        for seed, members in enumerate(fronts):
            make_pareto_run(root / label, f"{label}-s{seed}", seed, members)
    validate_front(root / "a" / "a-s0", [(0.6, 6.0)], 0.16)
    validate_front(root / "a" / "a-s1", [(0.3, 7.0), (0.7, 4.0)], 0.27)
    validate_front(root / "b" / "b-s0", [(0.8, 9.5)], 0.01)
    return root


def _stored(path: Path) -> float:
    with RunDir.open(path).database(readonly=True) as db:
        return db.fronts()[-1].hypervolume


def test_compare_gives_each_groups_stored_hypervolumes(groups: Path, tmp_path: Path) -> None:
    out = tmp_path / "cmp"
    args = ["compare", str(groups / "a"), str(groups / "b"), str(groups / "c")]
    result = runner.invoke(app, [*args, "--out", str(out), "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["format"] == "roachevo-compare/5"
    fronts = data["fronts"]
    assert fronts["reference"] == [1.0, 10.0] and fronts["recomputed"] is False
    assert fronts["metrics"] == list(METRICS) and fronts["units"] == {
        "deviation": "m",
        "cost_of_transport": "-",
    }
    a, b, c = fronts["groups"]
    stored_a = [_stored(groups / "a" / f"a-s{s}") for s in range(3)]
    assert stored_a == pytest.approx([0.25, 0.32, 0.24], abs=1e-12)
    assert a["search_hypervolume"]["median"] == stored_a[0]  # the stored value itself
    assert (a["search_hypervolume"]["q1"], a["search_hypervolume"]["q3"]) == pytest.approx(
        (0.245, 0.285)
    )
    assert b["search_hypervolume"]["median"] == _stored(groups / "b" / "b-s2")
    assert a["validated_hypervolume"]["median"] == pytest.approx(0.215)
    assert (a["validated_runs"], b["validated_runs"], c["validated_runs"]) == (2, 1, 0)
    assert c["validated_hypervolume"] is None
    assert a["standard_on_front"] == {"runs": 0, "of": 2}
    runs = {r["name"]: r for r in fronts["runs"]}
    assert runs["a-s1"]["search_hypervolume"] == runs["a-s1"]["stored_search_hypervolume"]
    pairs = {(p["a"], p["b"], p["objective"]): p for p in fronts["pairs"]}
    assert set(pairs) == {
        ("a", "b", "search hypervolume"),
        ("a", "b", "validated hypervolume"),
        ("a", "c", "search hypervolume"),
        ("b", "c", "search hypervolume"),
    }
    ab = pairs[("a", "b", "search hypervolume")]
    assert ab["median_a"] - ab["median_b"] == pytest.approx(0.20)
    assert ab["design"] == "paired by seed" and ab["within_noise"] is True
    assert ab["wins"] == {"wins": 3, "of": 3, "by_seed": True}
    assert ab["sentence"].startswith("too few seeds to tell: a vs b on the search hyper")
    ac = pairs[("a", "c", "search hypervolume")]
    assert ac["within_noise"] is True and ac["sentence"].startswith("too few seeds to tell: a vs c")
    # the hypervolume pairs and the objective pairs are one Holm family
    tested = [p for p in data["pairs"] + fronts["pairs"] if p["p"] is not None]
    assert data["family"]["comparisons"] == len(tested) and all(
        p["family"].startswith(f"Holm-adjusted over {len(tested)} comparisons") for p in tested
    )
    assert "no test is possible" in pairs[("a", "b", "validated hypervolume")]["sentence"]
    assert data["files"]["fronts"] == str(out / "fronts.png")
    assert (out / "fronts.png").stat().st_size > 10_000
    tables = runner.invoke(app, [*args[:3], "--out", str(out)])
    assert tables.exit_code == 0, tables.output
    for text in (
        "Fronts (hypervolume [-], normalised by the reference deviation 1 [m], cost_of_tra",
        "Search hypervolume",
        "Validated hypervolume",
        "0.25 [0.245, 0.285]",
        "too few seeds to tell: a vs b on the search hypervolume; paired by seed (3 seeds)",
        "p, Holm-adjusted",
        "fronts.png",
    ):
        assert text in tables.stderr, text


def test_different_references_are_recomputed_under_a_common_one(tmp_path: Path) -> None:
    x = make_pareto_run(tmp_path, "x", 0, [(0.5, 5.0)], reference=(1.0, 10.0))
    y = make_pareto_run(tmp_path, "y", 1, [(0.5, 2.5)], reference=(2.0, 5.0))
    validate_front(x, [(0.6, 6.0)], 0.16)
    assert (_stored(x), _stored(y)) == pytest.approx((0.25, 0.375))
    comparison = build_comparison([str(x), str(y)])
    fronts = comparison.as_dict()["fronts"]
    assert fronts["recomputed"] is True and fronts["reference"] == [2.0, 10.0]
    runs = {r["name"]: r for r in fronts["runs"]}
    # normalised by (2, 10): x's (0.5, 5) -> (0.25, 0.5), y's (0.5, 2.5) -> (0.25, 0.25)
    assert runs["x"]["search_hypervolume"] == pytest.approx(0.75 * 0.5)
    assert runs["y"]["search_hypervolume"] == pytest.approx(0.75 * 0.75)
    assert runs["x"]["validated_hypervolume"] == pytest.approx(0.7 * 0.4)  # (0.3, 0.6)
    assert (runs["x"]["stored_search_hypervolume"], runs["y"]["reference"]) == (
        pytest.approx(0.25),
        [2.0, 5.0],
    )
    gx, gy = fronts["groups"]
    assert gx["search_hypervolume"]["median"] == pytest.approx(0.375)
    assert gy["search_hypervolume"]["median"] == pytest.approx(0.5625)
    [note] = [n for n in comparison.notes if "reference points" in n]
    assert "recomputed" in note and "deviation 2 [m], cost_of_transport 10 [-]" in note
    assert comparison.fronts is not None and comparison.fronts.overlay is not None
    assert comparison.fronts.overlay.reference.tolist() == [2.0, 10.0]


def test_different_metrics_have_no_common_hypervolume(tmp_path: Path) -> None:
    x = make_pareto_run(tmp_path, "x", 0, [(0.5, 5.0)])
    z = make_pareto_run(tmp_path, "z", 0, [(0.5, 0.002)], (1.0, 0.01), "cross_track_error")
    comparison = build_comparison([str(x), str(z)])
    fronts = comparison.as_dict()["fronts"]
    assert fronts["comparable"] is False and fronts["pairs"] == [] and fronts["reference"] is None
    assert [g["search_hypervolume"]["median"] for g in fronts["groups"]] == pytest.approx(
        [0.25, 0.5 * 0.8]
    )
    assert any("trade off different metrics" in n for n in comparison.notes)
    assert comparison.fronts is not None and comparison.fronts.overlay is None
