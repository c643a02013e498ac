"""A pareto run's front (``roachevo.report.front_records``) as a rich table and sentences."""

from __future__ import annotations

from typing import Any

from rich.markup import escape
from rich.table import Table

from roachevo.design.gene_table import REPORT_GENES, gene_row, gene_value
from roachevo.report.tables import fmt


def _ci(ci: list[float] | None) -> str:
    return "" if not ci else f" [{ci[0]:.4g}, {ci[1]:.4g}]"


def _title(details: dict[str, Any]) -> str:
    if details["source"] == "validated":
        return (
            f"Validated front ({details['episodes']} held-out episode(s) per design; mean "
            "[95 % CI] and paired verdict vs the standard leg per metric; lower is better; "
            "K = row for --design front:K)"
        )
    return (
        f"Search front after generation {details['search_generation']} (search metrics, "
        "not validated; lower is better; K = row for --design front:K)"
    )


def _metric_cells(entry: dict[str, Any], metrics: list[str], validated: bool) -> list[str]:
    cells = []
    for m in metrics:
        value = fmt(entry["metrics"].get(m))
        if not validated:
            cells.append(value)
            continue
        cells.append(value + _ci((entry.get("ci") or {}).get(m)))
        vs = (entry.get("vs_standard") or {}).get(m)
        cells.append("reference" if vs is None else vs.get("verdict", "not tested"))
    return cells


def _rows(summary: dict[str, Any]) -> list[tuple[str, str, dict[str, Any]]]:
    """(K, generation, entry) of each member, then the standard leg's (K = ``standard``)."""
    rows = [(str(e["rank"]), fmt(e.get("generation")), e) for e in summary["front"]]
    standard = summary["front_details"].get("standard")
    if standard is not None:
        rows.append(("standard", "-", {**standard, "vs_standard": None}))
    return rows


def front_table(summary: dict[str, Any]) -> Table:
    """One row per front member (numbered K), then the standard leg for reference: where the
    search found it and each objective metric with its unit (validated: mean [95 % CI] and
    the paired verdict vs the standard leg)."""
    details = summary["front_details"]
    metrics, units = details["metrics"], details["units"]
    validated = details["source"] == "validated"
    table = Table(title=_title(details), header_style="bold")
    table.add_column("K", justify="right")
    table.add_column("generation", justify="right")
    for m in metrics:
        table.add_column(escape(f"{m.replace('_', ' ')} [{units[m]}]"), justify="right")
        if validated:
            table.add_column("vs standard", justify="right")
    for k, generation, entry in _rows(summary):
        table.add_row(k, generation, *_metric_cells(entry, metrics, validated))
    return table


def front_design_table(summary: dict[str, Any]) -> Table:
    """The designs of :func:`front_table`'s rows (same K), genes in SI units."""
    genes = summary.get("genes") or REPORT_GENES
    table = Table(title="Front designs (K as above; genes in SI units)", header_style="bold")
    table.add_column("K", justify="right")
    for name in genes:
        row = gene_row(name)
        header = row.label + (f" [{row.unit}]" if row.unit else "")
        table.add_column(escape(header), justify="right" if not row.info.categorical else "left")
    for k, _, entry in _rows(summary):
        defaults = summary.get("gene_defaults")
        table.add_row(k, *[fmt(gene_value(n, entry["design"], defaults)) for n in genes])
    return table


def _dominated(k: int) -> str:
    return f"dominated by {k} design{'s' if k != 1 else ''}"


def standard_sentence(summary: dict[str, Any]) -> str:
    """Where the standard leg stands against the front, in one sentence."""
    details = summary["front_details"]
    standard = details.get("standard")
    if standard is None:
        return "standard leg: no successful evaluation to place against the front"
    k = standard["dominated_by"]
    if details["source"] == "validated":
        where = "on the front" if standard["on_front"] else _dominated(k)
        n = details["episodes"]
        beyond = standard.get("dominating_beyond_noise") or 0
        return (
            f"standard leg: {where} (validated, means over {n} held-out episodes); {beyond} "
            "design(s) beat it on every metric beyond noise (paired 95 % CI clear of 0)"
        )
    where = "on the front" if k == 0 else _dominated(k)
    return (
        f"standard leg: {where} of the search (its last search-stage evaluation; search "
        "metrics, not validated)"
    )


def hypervolume_sentence(summary: dict[str, Any]) -> str:
    """The hypervolume(s) with their unit and the reference point they are measured from."""
    details = summary["front_details"]
    units = details["units"]
    point = ", ".join(f"{m} {fmt(v)} {units[m]}" for m, v in details["reference"].items())
    ones = ", ".join("1" for _ in details["metrics"])
    if details["source"] == "validated":
        values = (
            f"{fmt(summary['hypervolume'])} validated, {fmt(summary['search_hypervolume'])} search"
        )
    else:
        values = f"{fmt(summary['hypervolume'])} search (not validated)"
    return (
        f"hypervolume [-]: {values}; metrics divided by the reference point ({point}) and "
        f"measured against ({ones})"
    )


def print_front(console: Any, summary: dict[str, Any]) -> None:
    """The front table and its two sentences on ``console`` (nothing for a weighted run)."""
    if "front" not in summary:
        return
    if summary["front_details"] is None:
        console.print("front: none stored yet (no generation has finished)", markup=False)
        return
    console.print(front_table(summary))
    console.print(front_design_table(summary))
    console.print(standard_sentence(summary), markup=False)
    console.print(hypervolume_sentence(summary), markup=False)
