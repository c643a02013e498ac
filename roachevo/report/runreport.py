"""``roachevo report``: a run's figures (report chapter 5) and a ``report.md`` embedding them."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from roachevo.design.record import Design
from roachevo.report import figures
from roachevo.report.summary import best_row, run_summary
from roachevo.report.tables import DESIGN_ROWS, METRIC_ROWS, fmt
from roachevo.report.trajectory import plot_trajectories, trajectory_records
from roachevo.sim.episode import Recording, Scenario, run_episode
from roachevo.store import EvaluationRow, RunDir, StoreError

FORMATS = ("png", "svg", "pdf")


def _replay(scenario: Scenario, row: EvaluationRow) -> Recording | None:
    """The stored evaluation's first episode, replayed from its seed."""
    result = run_episode(scenario, Design.from_dict(row.design), row.seeds[0], True)
    return result.recording


def _markdown_table(columns: dict[str, dict[str, Any] | None], rows: Sequence[tuple]) -> str:
    head = "| | unit | " + " | ".join(columns) + " |"
    lines = [head, "|" + "---|" * (len(columns) + 2)]
    for key, name, unit in rows:
        cells = []
        for col in columns.values():
            if not col:
                cells.append("-")
            elif key == "objective":
                cells.append(fmt(col.get("objective")))
            elif "metrics" in col and key in col["metrics"]:
                cells.append(fmt(col["metrics"][key]))
            else:
                cells.append(fmt((col.get("design") or {}).get(key)))
        label = name.replace("|", "\\|")
        lines.append(f"| {label} | {unit} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _figures(
    run: RunDir, out: Path, formats: Sequence[str]
) -> tuple[dict[str, list[Path]], figures.TradeoffRecords]:
    spec = run.loaded_spec().spec
    scenario = Scenario.from_spec(spec)
    with run.database(readonly=True) as db:
        generations = db.generations()
        rows = db.evaluations()
        best = best_row(db)
    if not generations:
        raise StoreError(f"{run.path}: no finished generation yet; nothing to report")
    made: dict[str, list[Path]] = {}

    def draw(name: str, fn: Any, records: Any, title: str) -> None:
        made[name] = [fn(records, out / f"{name}.{ext}", title) for ext in formats]

    draw("learning_curve", figures.plot_curve, figures.curve_records(generations), spec.name)
    initial = next((r for r in rows if r.role == "initial"), None)
    tracks = {
        label: rec
        for label, row in (("initial design", initial), ("final design (best)", best))
        if row is not None and (rec := _replay(scenario, row)) is not None
    }
    if tracks:
        records = trajectory_records(scenario, tracks, f"{spec.name}: paths")
        made["paths"] = [plot_trajectories(records, out / f"paths.{ext}") for ext in formats]
    last = generations[-1].generation
    draw(
        "last_generation", figures.plot_candidates, figures.candidate_records(rows, last), spec.name
    )
    tradeoff = figures.tradeoff_records(rows)
    draw("deviation_vs_cot", figures.plot_tradeoff, tradeoff, spec.name)
    draw("genes", figures.plot_genes, figures.gene_records(generations), f"{spec.name}: genes")
    return made, tradeoff


def build_report(
    run_dir: str | Path, out: Path | None = None, formats: Sequence[str] = ("png",)
) -> Path:
    """Write the figures and ``report.md`` into ``out`` (default RUN_DIR/report)."""
    run = RunDir.open(run_dir)
    bad = [f for f in formats if f not in FORMATS]
    if bad:
        raise ValueError(f"unknown figure format(s) {', '.join(bad)}; use {', '.join(FORMATS)}")
    target = Path(out) if out is not None else run.path / "report"
    if target.exists() and not target.is_dir():
        raise StoreError(f"{target}: exists and is not a directory")
    target.mkdir(parents=True, exist_ok=True)
    made, tradeoff = _figures(run, target, formats)
    summary = run_summary(run)
    text = _markdown(summary, made, tradeoff)
    path = target / "report.md"
    path.write_text(text, encoding="utf-8")
    return path


def _markdown(
    summary: dict[str, Any], made: dict[str, list[Path]], tradeoff: figures.TradeoffRecords
) -> str:
    columns = {
        "initial": summary["initial"],
        "final (best)": summary["best"],
        "standard": summary["standard"],
    }
    lines = [
        f"# Run {summary['name']}",
        "",
        f"- status: {summary['status']}, {summary['generations_done']} of "
        f"{summary['generations_planned']} generations, {summary['evaluations']} evaluations "
        f"({summary['failures']} failed), {summary['wall_time']:.1f} s of evaluation",
        f"- spec hash: `{summary['spec_hash']}`",
        "",
        "## Designs",
        "",
        _markdown_table(columns, DESIGN_ROWS),
        "",
        "## Metrics",
        "",
        _markdown_table(columns, METRIC_ROWS),
        "",
        "## Figures",
        "",
    ]
    captions = {
        "learning_curve": "Objective per generation: best of each generation, best so far, "
        "and the standard leg (cf. report Fig. 5.1).",
        "paths": "The ideal path, the initial design's and the final design's paths, replayed "
        "from their stored seeds (cf. Figs. 5.3, 4.4).",
        "last_generation": "Eq. 3.1 and Eq. 3.2 of each candidate of the last generation "
        "(cf. Fig. 5.4).",
        "deviation_vs_cot": "Deviation vs cost of transport over all evaluations "
        f"(least-squares slope {tradeoff.slope:.3g} m per unit CoT, Pearson r = "
        f"{tradeoff.pearson_r:.2f}).",
        "genes": "The genes of each generation's best design.",
    }
    for name, caption in captions.items():
        if made.get(name):
            lines += [f"![{name}]({made[name][0].name})", "", caption, ""]
    return "\n".join(lines)
