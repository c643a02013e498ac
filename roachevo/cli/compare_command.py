"""``roachevo compare``: runs or groups of seeds side by side, with statistics and curves."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from roachevo.cli.console import err, print_json
from roachevo.cli.spec_commands import JsonOption
from roachevo.report.compare_output import DATA, FIGURE, FRONTS

if TYPE_CHECKING:
    from rich.table import Table

    from roachevo.report.study_report import StudyReport


def compare(
    runs: Annotated[
        list[str],
        typer.Argument(
            metavar="RUN_A RUN_B [RUN ...]",
            help="Run directories, directories of runs (one group of seeds each), globs "
            "such as 'runs/reinforce-*' (quoted; expanded by roachevo), or one study "
            "directory (studies/NAME).",
            show_default=False,
        ),
    ],
    out: Annotated[
        Path,
        typer.Option(
            "--out",
            help=f"Directory for {FIGURE}, {DATA} and, for pareto runs, {FRONTS} (created if "
            "needed).",
        ),
    ] = Path("comparison"),
    json_: JsonOption = False,
) -> None:
    """Compare runs or groups of seeds: final results, Table 5.3 ranges, tests, curves, and
    for pareto runs hypervolumes and fronts. A study directory (studies/NAME) is compared
    per scenario into its own report/ directory."""
    from roachevo.report.study_report import is_study_dir, write_study_report

    if len(runs) == 1 and is_study_dir(Path(runs[0])):
        report = write_study_report(Path(runs[0]))
        print_study_report(report, show=not json_)
        if json_:
            print_json(report.summary)
        return
    from roachevo.report.compare import build_comparison
    from roachevo.report.compare_output import write_outputs

    comparison = build_comparison(runs)
    data = write_outputs(comparison, out)
    if comparison.mixed_versions:
        err.print(f"warning: {comparison.mixed_versions['message']}", markup=False)
    if json_:
        print_json(data)
    else:
        print_comparison(data)


def _cell(spread: dict[str, Any] | None, seeds: int, digits: int = 4) -> str:
    """One value for a single run, ``median [q1, q3]`` for a group."""
    if not spread or spread.get("n", 0) == 0:
        return "-"

    def num(v: float | None) -> str:
        return "failed" if v is None else f"{v:.{digits}g}"

    if seeds == 1 or spread["n"] == 1 or spread["min"] == spread["max"]:
        return num(spread["median"])
    return f"{num(spread['median'])} [{num(spread['q1'])}, {num(spread['q3'])}]"


def _status(summary: dict[str, Any]) -> str:
    counts: dict[str, int] = {}
    for run in summary["runs"]:
        counts[run["status"]] = counts.get(run["status"], 0) + 1
    if len(counts) == 1 and summary["seeds"] == 1:
        return next(iter(counts))
    return ", ".join(f"{n} {status}" for status, n in counts.items())


def _validated_cell(summary: dict[str, Any]) -> str:
    """The validated objective: ``mean +- 95 % CI half-width`` of a single run, else the
    median [IQR] over the group's validated runs."""
    spread = summary["validated_objective"]
    if spread is None:
        return "-"
    ci = (summary["runs"][0].get("validation") or {}).get("ci") if summary["seeds"] == 1 else None
    if ci:
        return f"{spread['median']:.4g} ± {(ci[1] - ci[0]) / 2:.2g}"
    return _cell(spread, summary["validated_runs"])


def _versions(summary: dict[str, Any]) -> str:
    versions = summary["versions"]
    return f"{'/'.join(map(str, versions['metrics_version']))}, " + "/".join(
        map(str, versions["seed_scheme"])
    )


def results_table(summaries: list[dict[str, Any]]) -> Table:
    """Groups as columns: final objective (labelled validated or search), both objectives,
    metrics of the best design, budget (median [IQR])."""
    from rich.table import Table

    from roachevo.report.tables import METRIC_ROWS

    title = "Final results (groups: median [Q1, Q3] over seeds; a run: validated ± 95 % CI)"
    table = Table(title=title, header_style="bold")
    table.add_column("")
    table.add_column("unit")
    for s in summaries:
        table.add_column(s["label"], justify="right")

    def row(name: str, unit: str, cell: Any) -> None:
        table.add_row(name, unit, *(cell(s) for s in summaries))

    row("Runs (seeds)", "", lambda s: str(s["seeds"]))
    row("Optimiser", "", lambda s: ", ".join(s["optimisers"]))
    row("Status", "", _status)
    row("Versions (metrics, seeds)", "", _versions)
    row("Generations", "", lambda s: _cell(s["generations"], s["seeds"]))
    row("Final objective is", "", lambda s: s["objective"])
    row("Final objective", "-", lambda s: _cell(s["final_objective"], s["seeds"]))
    row("Search objective (best)", "-", lambda s: _cell(s["search_objective"], s["seeds"]))
    row("Validated objective", "-", _validated_cell)
    for key, name, unit in METRIC_ROWS[1:]:
        row(name, unit, lambda s, k=key: _cell(s["metrics"].get(k), s["seeds"]))
    row("Standard leg (as final)", "-", lambda s: _cell(s["standard_objective"], s["seeds"]))
    row("Evaluations (search)", "", lambda s: _cell(s["evaluations"], s["seeds"], 6))
    row("Wall time", "s", lambda s: _cell(s["wall_time"], s["seeds"], 3))
    return table


def _range(entry: dict[str, Any]) -> str:
    low, high = entry["min"], entry["max"]
    if low is None:
        return "-"
    if low == high:
        return f"{low:.4g}"
    return f"{low:.4g} - {high:.4g}"


def ranges_table(summaries: list[dict[str, Any]]) -> Table:
    """Report Table 5.3: min-max of the final parameters over seeds, primitive counts."""
    from rich.table import Table

    from roachevo.design.gene_table import gene_row

    table = Table(
        title="Final parameters over seeds (cf. report Table 5.3; primitives: runs that chose it)",
        header_style="bold",
    )
    table.add_column("parameter")
    table.add_column("unit")
    for s in summaries:
        table.add_column(f"{s['label']} ({s['parameters']['designs']})", justify="right")
    genes: list[str] = []
    for s in summaries:
        genes += [g for g in s["parameters"]["genes"] if g not in genes]
    for name in genes:
        row = gene_row(name)
        cells = [s["parameters"].get(name) for s in summaries]
        if row.info.categorical and not name.endswith(".joints"):
            choices = sorted({c for cell in cells if cell for c in cell["counts"]})
            for choice in choices:
                counts = [str(cell["counts"].get(choice, 0)) if cell else "-" for cell in cells]
                table.add_row(f"{row.label} - {choice}", "", *counts)
        else:
            table.add_row(row.label, row.unit, *(_range(c) if c else "-" for c in cells))
    return table


def _best_label(summary: dict[str, Any]) -> str:
    if summary["seeds"] == 1:
        return str(summary["label"])
    return f"{summary['label']} ({summary['best_run']})"


def print_comparison(data: dict[str, Any]) -> None:
    """The tables, the pairwise statistics and the notes, on stderr."""
    from roachevo.report.tables import design_table

    summaries = data["groups"]
    err.print(results_table(summaries))
    designs = {_best_label(s): (s["best"] or {}).get("design") for s in summaries}
    title = "Best design (of the best seed in a group, by its final objective)"
    genes: list[str] = []
    for s in summaries:
        genes += [g for g in s["parameters"]["genes"] if g not in genes]
    err.print(design_table(designs, title, genes))
    several = [s for s in summaries if s["seeds"] > 1]
    if several:
        err.print(ranges_table(several))
    front_pairs = data["fronts"]["pairs"] if data.get("fronts") else []
    if data["pairs"] or front_pairs:
        err.print(pairs_table(data["pairs"] + front_pairs, data.get("family")))
    for pair in data["pairs"]:
        err.print(pair["sentence"], markup=False)
    if data.get("fronts"):
        err.print(fronts_table(data["fronts"]))
        for pair in front_pairs:
            err.print(pair["sentence"], markup=False)
    for note in data["notes"]:
        err.print(f"note: {note}", markup=False)
    files = data["files"]
    written = [files["figure"], *([files["fronts"]] if "fronts" in files else [])]
    err.print(f"wrote {', '.join(written)} and {files['json']}", markup=False)


def _p(value: float | None) -> str:
    return "-" if value is None else f"{value:.3g}"


def _design_cell(pair: dict[str, Any]) -> str:
    if pair.get("p") is None:
        return "not tested"
    if pair["design"] == "paired by seed":
        return f"paired, {pair['n']} seeds"
    return f"unpaired, {pair['n_a']} vs {pair['n_b']} seeds"


def _difference_cell(pair: dict[str, Any]) -> str:
    diff, ci = pair.get("difference"), pair.get("ci")
    if diff is None:
        return "-"
    text = f"{diff:+.3g}"
    return text + (f" [{ci['low']:+.3g}, {ci['high']:+.3g}]" if ci else "")


def pairs_table(pairs: list[dict[str, Any]], family: dict[str, Any] | None) -> Table:
    """Pairs as columns (a - b): what is compared, the design (paired by seed or unpaired),
    the difference and its 95 % interval, the raw and the Holm-adjusted p side by side, the
    sign test's p, the smallest adjusted p the seeds allow, the smallest difference detectable
    at 80 % power, and the verdict (from the adjusted p)."""
    from rich.markup import escape
    from rich.table import Table

    which = family["text"] if family else "not adjusted"
    title = f"Pairs (a - b; p {which}; verdicts from the adjusted p)"
    table = Table(title=escape(title), header_style="bold")
    table.add_column("")
    for pair in pairs:
        table.add_column(f"{pair['a']} - {pair['b']}", justify="right")

    def row(name: str, cell: Any) -> None:
        table.add_row(name, *(cell(p) for p in pairs))

    def test(pair: dict[str, Any]) -> str:
        if pair.get("p") is None:
            return "-"
        return "signed-rank" if pair["design"] == "paired by seed" else "Mann-Whitney U"

    row(
        "on",
        lambda p: (
            p.get("objective", "objective")
            + (" (higher is better)" if p.get("higher_is_better") else "")
        ),
    )
    row("design", _design_cell)
    row("difference [95 % CI]", _difference_cell)
    row("test", test)
    row("p", lambda p: _p(p.get("p")))
    row("p, Holm-adjusted", lambda p: _p(p.get("p_adjusted")))
    row("sign test p", lambda p: _p((p.get("paired") or {}).get("sign_p")))
    row("smallest adjusted p possible", lambda p: _p(p.get("min_p_adjusted")))
    row(
        "detectable at 80 % power",
        lambda p: "-" if p.get("detectable") is None else f"{p['detectable']:.2g}",
    )
    row("verdict", lambda p: p.get("verdict", "-"))
    return table


def print_study_report(report: StudyReport, show: bool = True) -> None:
    """Why a scenario was skipped; with ``show``, each scenario's tables and the transfers."""
    for scenario, data in report.comparisons.items():
        if isinstance(data, str):
            err.print(f"{scenario}: skipped ({data})", markup=False)
        elif show:
            err.print(f"\n[bold]{scenario}[/bold]")
            print_comparison(data)
    transfers = report.summary["transfer"]
    if show and transfers:
        partial = bool(report.summary.get("transfer_partial"))
        err.print(transfer_table(transfers, partial))


def _reference(fronts: dict[str, Any]) -> str:
    if fronts["reference"] is None:
        return "- (different metrics)"
    units = fronts["units"]
    pairs = zip(fronts["metrics"], fronts["reference"], strict=True)
    text = ", ".join(f"{m} {v:.4g} [{units[m]}]" for m, v in pairs)
    return text + (" (common, recomputed)" if fronts["recomputed"] else "")


def fronts_table(fronts: dict[str, Any]) -> Table:
    """Pareto groups as columns: metrics, reference point, the search and validated
    hypervolumes [-] (median [Q1, Q3] over the group's pareto runs), the standard leg."""
    from rich.markup import escape
    from rich.table import Table

    title = (
        f"Fronts (hypervolume [-], normalised by the reference {_reference(fronts)}; higher "
        "is better; groups: median [Q1, Q3] over their pareto runs)"
    )
    table = Table(title=escape(title), header_style="bold")
    table.add_column("")
    table.add_column("unit")
    groups = fronts["groups"]
    for g in groups:
        table.add_column(g["label"], justify="right")
    runs = {g["label"]: [r for r in fronts["runs"] if r["group"] == g["label"]] for g in groups}

    def row(name: str, unit: str, cell: Any) -> None:
        table.add_row(name, unit, *(cell(g) for g in groups))

    row("Pareto runs", "", lambda g: f"{g['pareto_runs']} of {g['runs']}")
    if not fronts["comparable"]:
        row("Metrics", "", lambda g: ", ".join(runs[g["label"]][0]["metrics"]))
    row("Search hypervolume", "-", lambda g: _cell(g["search_hypervolume"], g["pareto_runs"]))
    row(
        "Validated hypervolume",
        "-",
        lambda g: _cell(g["validated_hypervolume"], g["validated_runs"]),
    )
    row(
        "Standard on validated front",
        "",
        lambda g: (
            f"{g['standard_on_front']['runs']} of {g['standard_on_front']['of']} runs"
            if g["standard_on_front"]["of"]
            else "-"
        ),
    )
    return table


def transfer_table(transfers: list[dict[str, Any]], partial: bool = False) -> Table:
    """Trained on one scenario, evaluated on another: objective [-] of each group's final
    designs (median over seeds) minus the standard leg's on the same episodes, and the
    designs against the standard paired by seed (signed-rank p, Holm-adjusted over the
    table's rows, verdict); ``partial``: of the runs finished so far (``roachevo study
    --transfers``)."""
    import statistics

    from rich.markup import escape
    from rich.table import Table

    from roachevo.report.study_report import transfer_tests

    if not all("by_seed" in t for t in transfers):
        transfers = transfer_tests(transfers)
    tested = [t["by_seed"] for t in transfers if t["by_seed"] and t["by_seed"]["p"] is not None]
    family = tested[0]["family"] if tested else "nothing tested"
    which = "the runs finished so far" if partial else "final designs re-evaluated"
    title = (
        f"Transfer ({which}; objective [-], lower is better; designs vs the standard paired by "
        f"seed, signed-rank p {family})"
    )
    table = Table(title=escape(title), header_style="bold")
    for column in (
        "group",
        "trained on",
        "evaluated on",
        "episodes",
        "standard",
        "designs (median)",
        "median minus standard",
        "beat the standard",
        "p",
        "p, Holm",
        "verdict",
    ):
        table.add_column(column)
    for t in transfers:
        values = [r["objective"] for r in t["runs"] if r["objective"] is not None]
        median = statistics.median(values) if values else None
        diff = t["median_minus_standard"]
        test = t["by_seed"] or {}
        table.add_row(
            t["group"],
            t["train"],
            t["test"],
            str(t["episodes"]),
            _num(t["standard"]["objective"]),
            _num(median),
            "-" if diff is None else f"{diff:+.4g}",
            f"{t['beats_standard']} of {len(t['runs'])}",
            _p(test.get("p")),
            _p(test.get("p_adjusted")),
            test.get("verdict", "not tested"),
        )
    return table


def _num(value: float | None) -> str:
    return "failed" if value is None else f"{value:.4g}"
