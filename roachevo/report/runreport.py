"""``roachevo report``: a run's figures (report chapter 5) and a ``report.md`` embedding them.

Every table and figure says which objective it shows: the **search objective** (on the episodes
the search drew) or the **validated objective** (the mean over the held-out validation episodes
of ``validation.json``). A validated run's report adds a "Validation" section: the validation
table (the one ``roachevo verify`` prints, as Markdown), its sentence, and ``validation.png``.

A pareto run's report adds a "Front" section (:mod:`roachevo.report.front_figures`):
``front.png`` (every search evaluation, the final search front, the validated front, the
standard leg and the initial design; three pairwise panels for three metrics) and
``hypervolume.png`` (against generation and evaluations), the reference point, the search and
validated hypervolumes [-], and where the standard leg stands (the ``front`` section of
``validation.json``). A weighted run's report has neither.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from roachevo.design.gene_table import REPORT_GENES, display_genes, gene_row, gene_value
from roachevo.design.record import Design
from roachevo.optim.pareto import dominated_by
from roachevo.report import atlas_figures, figures, front_figures
from roachevo.report.atlas_records import atlas_sentence, atlas_table
from roachevo.report.errors import ReportError
from roachevo.report.summary import run_best_row, run_summary
from roachevo.report.tables import METRIC_ROWS, fmt
from roachevo.report.trajectory import plot_trajectories, trajectory_records
from roachevo.report.validation_table import (
    design_label,
    validation_sentence,
    validation_table,
)
from roachevo.sim.episode import Recording, run_episode
from roachevo.sim.metrics import METRIC_UNITS
from roachevo.sim.scenario import Scenario
from roachevo.store import EvaluationRow, FrontRow, RunDir, StoreError

FORMATS = ("png", "svg", "pdf")


def _replay(scenario: Scenario, row: EvaluationRow) -> Recording | None:
    """The stored evaluation's first episode, replayed from its seed."""
    result = run_episode(scenario, Design.from_dict(row.design), row.seeds[0], True)
    return result.recording


def _markdown_table(
    columns: dict[str, dict[str, Any] | None],
    rows: Sequence[tuple],
    defaults: dict[str, Any] | None = None,
) -> str:
    head = "| | unit | " + " | ".join(columns) + " |"
    lines = [head, "|" + "---|" * (len(columns) + 2)]
    for key, name, unit in rows:
        cells = []
        for col in columns.values():
            if not col:
                cells.append("-")
            elif key == "objective":
                cells.append(fmt(col.get("objective")))
            elif key.startswith("gene:"):
                cells.append(fmt(gene_value(key[5:], col.get("design"), defaults)))
            elif "metrics" in col and key in col["metrics"]:
                cells.append(fmt(col["metrics"][key]))
            else:
                cells.append(fmt((col.get("design") or {}).get(key)))
        label = name.replace("|", "\\|")
        lines.append(f"| {label} | {unit} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


_VALIDATION_HEADERS = {
    "search obj.": "search objective",
    "validated obj. [95 % CI]": "validated objective [95 % CI]",
    "failed": "failed episodes",
    "vs standard [95 % CI]": "difference to the standard [95 % CI]",
    "p/Holm": "p (paired t-test, raw / Holm)",
}
_RACED_HEADERS = _VALIDATION_HEADERS | {
    "vs standard [95 % CI]": "difference to the standard [95 % repeated CI]",
    "p/Holm": "p (repeated, raw / Holm)",
}


def markdown_from_table(table: Any, headers: dict[str, str] | None = None) -> str:
    """A rich ``Table`` as a Markdown table (headers renamed by ``headers``, then one line per
    row; ``|`` escaped)."""
    rename = headers or {}

    def cell(value: Any) -> str:
        text = value.plain if hasattr(value, "plain") else str(value)
        return text.replace("|", "\\|").replace("\n", " ")

    columns = [[cell(c) for c in column.cells] for column in table.columns]
    names = [rename.get(cell(c.header), cell(c.header)) for c in table.columns]
    lines = ["| " + " | ".join(names) + " |"]
    lines.append("|" + "---|" * len(table.columns))
    lines += ["| " + " | ".join(row) + " |" for row in zip(*columns, strict=True)]
    return "\n".join(lines)


FrontRecords = tuple[front_figures.FrontRecords, front_figures.HypervolumeRecords]


def _front_figures(
    fronts: list[FrontRow],
    rows: list[EvaluationRow],
    validation: dict[str, Any] | None,
    out: Path,
    formats: Sequence[str],
    title: str,
) -> tuple[dict[str, list[Path]], FrontRecords]:
    """``front`` and ``hypervolume`` figures of a pareto run, and their records."""
    front = front_figures.front_records(fronts[-1], rows, validation)
    volume = front_figures.hypervolume_records(fronts, rows, validation)
    made = {
        "front": [front_figures.plot_front(front, out / f"front.{e}", title) for e in formats],
        "hypervolume": [
            front_figures.plot_hypervolume(volume, out / f"hypervolume.{e}", title) for e in formats
        ],
    }
    return made, (front, volume)


def _figures(
    run: RunDir,
    out: Path,
    formats: Sequence[str],
    validation: dict[str, Any] | None,
    atlas: dict[str, Any] | None,
) -> tuple[dict[str, list[Path]], figures.TradeoffRecords, FrontRecords | None]:
    spec = run.loaded_spec().spec
    scenario = Scenario.from_spec(spec)
    with run.database(readonly=True) as db:
        generations = db.generations()
        rows = db.evaluations()
        fronts = db.fronts()
        best = run_best_row(run, db)
    if not generations:
        raise StoreError(f"{run.path}: no finished generation yet; nothing to report")
    made: dict[str, list[Path]] = {}

    def draw(name: str, fn: Any, records: Any, title: str) -> None:
        made[name] = [fn(records, out / f"{name}.{ext}", title) for ext in formats]

    curve = figures.curve_records(generations, validation)
    draw("learning_curve", figures.plot_curve, curve, spec.name)
    initial = next((r for r in rows if r.role == "initial"), None)
    validated = bool(validation and validation.get("best") is not None)
    final = "final design (validated best)" if validated else "final design (search best)"
    tracks = {
        label: rec
        for label, row in (("initial design", initial), (final, best))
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
    genes = figures.gene_records(generations, display_genes(spec.design_space))
    draw("genes", figures.plot_genes, genes, f"{spec.name}: genes")
    if validation and validation.get("designs"):
        held_out = figures.validation_records(validation)
        draw("validation", figures.plot_validation, held_out, f"{spec.name}: validated objective")
    if atlas is not None and atlas["cells"]:
        draw("atlas", atlas_figures.plot_atlas, atlas_figures.atlas_grid(atlas), spec.name)
    if not fronts:
        return made, tradeoff, None
    drawn, front = _front_figures(fronts, rows, validation, out, formats, spec.name)
    return {**made, **drawn}, tradeoff, front


def build_report(
    run_dir: str | Path, out: Path | None = None, formats: Sequence[str] = ("png",)
) -> Path:
    """Write the figures and ``report.md`` into ``out`` (default RUN_DIR/report)."""
    run = RunDir.open(run_dir)
    bad = [f for f in formats if f not in FORMATS]
    if bad:
        raise ReportError(f"unknown figure format(s) {', '.join(bad)}; use {', '.join(FORMATS)}")
    target = Path(out) if out is not None else run.path / "report"
    if target.exists() and not target.is_dir():
        raise StoreError(f"{target}: exists and is not a directory")
    target.mkdir(parents=True, exist_ok=True)
    validation = run.load_validation()
    summary = run_summary(run)
    made, tradeoff, front = _figures(run, target, formats, validation, summary.get("atlas"))
    text = _markdown(summary, made, tradeoff, validation, front)
    path = target / "report.md"
    path.write_text(text, encoding="utf-8")
    return path


def _columns(
    summary: dict[str, Any], validation: dict[str, Any] | None
) -> dict[str, dict[str, Any] | None]:
    """The design columns of the tables, each headed by the objective it shows."""
    columns = {
        "initial (search objective)": summary["initial"],
        "search best (search objective)": summary["search_best"],
        "standard (search objective)": summary["standard"],
    }
    if validation and validation.get("designs"):
        validated = validation.get("best") is not None  # else no design survived
        columns["validated best (validated objective)"] = summary["best"] if validated else None
        columns["standard (validated objective)"] = validation["designs"][-1]
    return columns


def _validation_section(validation: dict[str, Any], made: dict[str, list[Path]]) -> list[str]:
    table = validation_table(validation)
    lines = ["## Validation", "", validation_sentence(validation), ""]
    headers = _RACED_HEADERS if validation.get("racing") else _VALIDATION_HEADERS
    lines += [f"{table.title}:", "", markdown_from_table(table, headers)]
    lines += ["", str(table.caption), ""] if table.caption else [""]  # a race's episodes
    if made.get("validation"):
        lines += [
            f"![validation]({made['validation'][0].name})",
            "",
            "Validated objective of each validated design on the same "
            f"{validation['episodes']} held-out episode(s): the episodes (faint dots), their "
            "mean with its 95 % Student-t confidence interval, and the standard leg's mean and "
            "interval (dashed line, grey band).",
            "",
        ]
    return lines


_CAPTIONS = {
    "learning_curve": "Search objective per generation: best of each generation, best so far, "
    "and the standard leg (cf. report Fig. 5.1); a validated run adds, at the last generation, "
    "the validated objective of its validated best and of the standard leg (95 % CI).",
    "paths": "The ideal path, the initial design's and the final design's paths, replayed "
    "from their stored seeds (cf. Figs. 5.3, 4.4).",
    "last_generation": "Eq. 3.1 and Eq. 3.2 of each candidate of the last generation, on its "
    "search episodes (cf. Fig. 5.4).",
    "deviation_vs_cot": "Deviation vs cost of transport over all search evaluations "
    "(least-squares slope {slope:.3g} m per unit CoT, Pearson r = {r:.2f}).",
    "genes": "The genes of each generation's best design (by search objective).",
}


def _atlas_section(atlas: dict[str, Any], made: dict[str, list[Path]]) -> list[str]:
    """The atlas table (``roachevo show``'s), its sentence and ``atlas.png``."""
    table = atlas_table(atlas)
    lines = ["## Atlas", "", atlas_sentence(atlas), "", f"{table.title}:", ""]
    lines += [markdown_from_table(table), ""]
    if made.get("atlas"):
        lines += [
            f"![atlas]({made['atlas'][0].name})",
            "",
            "Each cell's elite: its validated objective (mean over the held-out episodes) and "
            "its verdict against the standard leg after Holm's adjustment over the cells "
            "(v better, ^ worse, = within noise, ? too few episodes to tell); * = the "
            "atlas's best; blank = a cell the search never filled.",
            "",
        ]
    return lines


def _design_rows(genes: Sequence[str]) -> list[tuple[str, str, str]]:
    """Markdown rows of the genes: keys ``gene:<name>`` (see :func:`_markdown_table`)."""
    return [(f"gene:{n}", gene_row(n).label, gene_row(n).unit) for n in genes]


def _markdown(
    summary: dict[str, Any],
    made: dict[str, list[Path]],
    tradeoff: figures.TradeoffRecords,
    validation: dict[str, Any] | None,
    front: FrontRecords | None = None,
) -> str:
    columns = _columns(summary, validation)
    best = summary["best"] or {}
    lines = [
        f"# Run {summary['name']}",
        "",
        f"- status: {summary['status']}, {summary['generations_done']} of "
        f"{summary['generations_planned']} generations, {summary['evaluations']} evaluations "
        f"({summary['failures']} failed), {summary['wall_time']:.1f} s of evaluation",
        f"- spec hash: `{summary['spec_hash']}`",
        f"- versions: metrics {summary['metrics_version']}, seed scheme "
        f"{summary['seed_scheme']}; final objective: {best.get('source', 'search')} objective",
        "",
        "## Designs",
        "",
        _markdown_table(
            columns,
            _design_rows(summary.get("genes") or REPORT_GENES),
            summary.get("gene_defaults"),
        ),
        "",
        "## Metrics",
        "",
        "Search objective: on the episodes the search drew; validated objective: the mean over "
        "the held-out validation episodes.",
        "",
        _markdown_table(columns, METRIC_ROWS),
        "",
    ]
    if validation and validation.get("designs"):
        lines += _validation_section(validation, made)
    if front is not None:
        lines += _front_section(*front, validation, made)
    if summary.get("atlas"):
        lines += _atlas_section(summary["atlas"], made)
    lines += ["## Figures", ""]
    for name, caption in _CAPTIONS.items():
        if made.get(name):
            text = caption.format(slope=tradeoff.slope, r=tradeoff.pearson_r)
            lines += [f"![{name}]({made[name][0].name})", "", text, ""]
    return "\n".join(lines)


def _front_table(
    front: front_figures.FrontRecords,
    volume: front_figures.HypervolumeRecords,
    validation: dict[str, Any] | None,
) -> list[str]:
    rows = ["| | unit | value |", "|---|---|---|"]
    for metric, value in zip(front.metrics, front.reference, strict=True):
        name = front_figures.metric_label(metric).rsplit(" [", 1)[0]
        rows.append(f"| reference point: {name} | {METRIC_UNITS.get(metric, '-')} | {fmt(value)} |")
    rows.append(
        f"| search front after generation {front.front_after} | designs | {len(front.front)} |"
    )
    hv = fmt(float(volume.hypervolume[-1])) if len(volume.hypervolume) else "-"
    rows.append(f"| search hypervolume (search episodes) | - | {hv} |")
    if validation and validation.get("front"):
        section, validated = validation["front"], len(validation["designs"]) - 1
        rows.append(
            f"| validated front ({validation['episodes']} held-out episodes) | designs | "
            f"{len(section['members'])} of {validated} validated |"
        )
        rows.append(f"| validated hypervolume (held-out episodes) | - | {fmt(volume.validated)} |")
    return rows


def _standard_position(front: front_figures.FrontRecords, validation: dict[str, Any] | None) -> str:
    """Where the standard leg stands: among the validated designs when validated, else
    against the search front on its last search evaluation."""
    if validation and validation.get("front"):
        section, designs = validation["front"], validation["designs"]
        n = len(designs) - 1
        k = int(section["standard_dominated_by"])
        where = (
            f"on the validated front (none of the {n} validated designs dominates its "
            "held-out means)"
            if section["standard_on_front"]
            else f"dominated by {k} of the {n} validated designs (held-out means)"
        )
        beating = [design_label(designs[i], i + 1) for i in section["dominates_standard"]]
        claim = (
            f"better than it on every metric beyond noise (each paired difference's 95 % "
            f"interval clear of 0): {', '.join(beating)}"
            if beating
            else "no validated design is better than it on every metric beyond noise (each "
            "paired difference's 95 % interval clear of 0)"
        )
        return f"Standard leg: {where}; {claim}."
    standard = front.markers.get("standard leg (search)")
    if standard is None:
        return "Standard leg: no successful search evaluation of it is stored."
    k = dominated_by(standard.tolist(), front.front)
    where = (
        "no member of the final search front dominates it"
        if k == 0
        else f"dominated by {k} of the final search front's {len(front.front)} members"
    )
    return f"Standard leg (search episodes, not validated): {where}."


_FRONT_CAPTIONS = {
    "front": "Every search evaluation (faint, coloured by generation), the final search front "
    "(black staircase, members ringed), {validated}the standard leg (black star: its last search "
    "evaluation{held_out}) and the initial design (grey square); the staircase closes at the "
    "hypervolume reference (grey +).{pairs}",
    "hypervolume": "Normalised hypervolume [-] of the search front after each generation, "
    "against the generation and against the cumulative number of search evaluations (failed "
    "ones included){validated_hv}.",
}


def _front_section(
    front: front_figures.FrontRecords,
    volume: front_figures.HypervolumeRecords,
    validation: dict[str, Any] | None,
    made: dict[str, list[Path]],
) -> list[str]:
    names = " and ".join(front_figures.metric_label(m) for m in front.metrics)
    validated = bool(validation and validation.get("front"))
    lines = [
        "## Front",
        "",
        f"Pareto objective: {names}, minimised together. Hypervolumes are normalised: each "
        "metric divided by its reference value, measured against (1, ..., 1); unit [-], "
        "higher is better.",
        "",
        *_front_table(front, volume, validation),
        "",
        _standard_position(front, validation),
        "",
    ]
    words = {
        "validated": "the validated front (red diamonds, dashed: held-out means), "
        if validated
        else "",
        "held_out": "; white star: its held-out means" if validated else "",
        "pairs": " With three metrics, each panel is one pair; its staircase is the front's "
        "members projected onto it and kept where no other projected member dominates them."
        if len(front.metrics) == 3
        else "",
        "validated_hv": "; the red diamond is the validated front's, on the held-out episodes"
        if validated
        else "",
    }
    for name, caption in _FRONT_CAPTIONS.items():
        if made.get(name):
            lines += [f"![{name}]({made[name][0].name})", "", caption.format(**words), ""]
    return lines
