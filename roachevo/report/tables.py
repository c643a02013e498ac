"""Summary tables (rich) from plain records: designs side by side, metrics side by side."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from rich.table import Table

from roachevo.design.gene_table import REPORT_GENES, gene_row, gene_value

METRIC_ROWS = (
    ("objective", "Objective (weighted sum)", "-"),
    ("deviation", "Deviation, Eq. 3.1", "m"),
    ("normalized_deviation", "Normalised deviation, Eq. 3.3", "-"),
    ("cost_of_transport", "Cost of transport, Eq. 3.2", "-"),
    ("cross_track_error", "Cross-track error (mean |y|)", "m"),
    ("distance", "Distance along the path", "m"),
    ("speed", "Speed (distance / episode time)", "m/s"),
    ("electrical_energy", "Electrical energy, Eq. E3", "J"),
    ("electrical_cot", "Electrical cost of transport", "-"),
    ("electrical_per_metre", "Electrical energy per metre", "J/m"),
)


def fmt(value: Any) -> str:
    """A table cell: 4 significant digits, ``failed`` for inf/NaN, ``-`` for nothing."""
    if value is None:
        return "-"
    if isinstance(value, float):
        return "failed" if not math.isfinite(value) else f"{value:.4g}"
    return str(value)


def design_table(
    designs: Mapping[str, Mapping[str, Any] | None],
    title: str,
    genes: Sequence[str] = REPORT_GENES,
    defaults: Mapping[str, Any] | None = None,
) -> Table:
    """Designs as columns, genes as rows with units (like the report's Table 5.1); "-" where
    a gene has no effect in a design; the robot's value (``defaults``) where a design leaves
    a gene to the robot."""
    table = Table(title=title, header_style="bold")
    table.add_column("parameter")
    table.add_column("unit")
    for label in designs:
        table.add_column(label, justify="right")
    for name in genes:
        row = gene_row(name)
        cells = [fmt(gene_value(name, d, defaults)) for d in designs.values()]
        table.add_row(row.label, row.unit, *cells)
    return table


def metrics_table(results: Mapping[str, Mapping[str, Any] | None], title: str) -> Table:
    """Results (each ``{"objective": float, "metrics": {...}}``) as columns, metrics as rows."""
    table = Table(title=title, header_style="bold")
    table.add_column("metric")
    table.add_column("unit")
    for label in results:
        table.add_column(label, justify="right")
    for key, name, unit in METRIC_ROWS:
        row = []
        for result in results.values():
            if not result:
                row.append("-")
            elif key == "objective":
                row.append(fmt(result.get("objective")))
            else:
                row.append(fmt(result.get("metrics", {}).get(key)))
        table.add_row(name, unit, *row)
    return table
