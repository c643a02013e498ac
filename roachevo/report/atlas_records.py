"""A run's design atlas as plain records and a table: what ``show`` lists and ``cell:`` picks.

The atlas of a finished run is its ``atlas.json`` (``roachevo.evolve.atlas_validation``):
every filled cell's elite, validated on the held-out episodes. A run that has not finished
yet (or was stopped) shows the atlas of its search evaluations so far, marked unvalidated
(``"validated": false``), computed the same way (``roachevo.design.atlas.elites``).

``--pick cell:KEY`` / ``--design cell:KEY`` name the elite of the cell whose key is ``KEY``:
its labels joined by commas, as ``show`` lists them (``cell:sphere,1``).
"""

from __future__ import annotations

import math
from typing import Any

from rich.table import Table

from roachevo.design.atlas import axes_of, elites, search_record
from roachevo.design.genome import DesignSpace
from roachevo.report.errors import ReportError
from roachevo.sim.metrics import METRIC_UNITS
from roachevo.store import Database, EvaluationRow, RunDir, unpruned

CELL_PREFIX = "cell:"
_SHOWN = ("objective", "ci", "failures", "metrics", "vs_standard", "vs_best")


def is_cell_pick(which: str) -> bool:
    """Whether ``which`` asks for an atlas cell's elite (``cell:KEY``)."""
    return which.startswith(CELL_PREFIX)


def _search_atlas(run: RunDir, db: Database) -> dict[str, Any] | None:
    """The unvalidated atlas of the search evaluations stored so far (None: no atlas)."""
    spec = run.loaded_spec().spec
    if spec.atlas is None:
        return None
    space = DesignSpace.of(spec)
    axes = axes_of(spec.atlas, space, METRIC_UNITS)
    rows = unpruned(db.evaluations(role="search"), spec.evaluation.episodes)
    return search_record(axes, elites(axes, space, rows))


def atlas_summary(run: RunDir, db: Database) -> dict[str, Any] | None:
    """The run's atlas for ``show --json`` (episode lists left out), or None without one."""
    atlas = run.load_atlas() or _search_atlas(run, db)
    if atlas is None:
        return None
    cells = []
    for c in atlas["cells"]:
        entry = {k: v for k, v in c.items() if k not in ("validation", "search_metrics")}
        validation = c.get("validation")
        if validation is not None:
            entry["validation"] = {k: validation.get(k) for k in _SHOWN}
        cells.append(entry)
    keep = ("axes", "cells_total", "validated", "best", "episodes", "test", "standard")
    out = {k: atlas[k] for k in keep if k in atlas}
    if "standard" in out:
        out["standard"] = {k: v for k, v in out["standard"].items() if k != "episode_objectives"}
    return out | {"cells": cells}


SHORT = {"within noise": "noise", "not tested": "-"}


def _short(words: str) -> str:
    """A verdict in a table cell: ``too few`` for ``too few episodes to tell``."""
    return "too few" if words.startswith("too few") else SHORT.get(words, words)


def _ci(ci: list[float] | None) -> str:
    return "" if not ci else f" [{ci[0]:.3g}, {ci[1]:.3g}]"


def _difference(test: dict[str, Any] | None) -> tuple[str, str, str]:
    if not test:
        return "-", "-", "-"
    mean = test.get("mean")
    p, adjusted = test.get("p"), test.get("p_adjusted")
    head = ("-" if mean is None else f"{mean:+.3g}") + _ci(test.get("ci"))
    raw = "-" if p is None else f"{p:.2g}"
    ps = raw + "/" + ("-" if adjusted is None else f"{adjusted:.2g}")
    return head, ps, _short(str(test.get("verdict", "-")))


def atlas_table(atlas: dict[str, Any]) -> Table:
    """One row per filled cell: its labels, search evaluations, search objective and, when
    validated, the held-out objective [95 % CI], failed episodes, the paired difference to the
    standard leg with raw / Holm-adjusted p and the verdict, and the verdict against the
    atlas's best (short words; ``show --json`` has them in full)."""
    axes = atlas["axes"]
    validated = atlas.get("validated")
    filled = f"{len(atlas['cells'])} of {atlas['cells_total']} cells filled"
    if validated:
        title = (
            f"Design atlas ({filled}; objective [-], lower is better; {atlas['episodes']} "
            f"paired held-out episodes per cell; p raw/Holm over the {len(atlas['cells'])} "
            "cells; too few = too few episodes to tell; * = validated best)"
        )
    else:
        title = f"Design atlas ({filled}; search objective [-], not validated yet; * = best)"
    table = Table(title=title, header_style="bold")
    for axis in axes:
        unit = f" [{axis['unit']}]" if axis["kind"] != "category" and axis["unit"] else ""
        table.add_column(axis["name"].removeprefix("front.") + unit)
    table.add_column("evals", justify="right")
    table.add_column("search", justify="right")
    if validated:
        for name in ("held-out [95 % CI]", "failed", "- standard [95 % CI]", "p"):
            table.add_column(name, justify="right")
        table.add_column("vs standard")
        table.add_column("vs best")
    for c in atlas["cells"]:
        labels = [_label(axis, i) for axis, i in zip(axes, c["cell"], strict=True)]
        labels[-1] += " *" if c["key"] == atlas.get("best") else ""
        row = [*labels, str(c["evaluations"]), f"{c['search_objective']:.4g}"]
        v = c.get("validation")
        if validated and v is not None:
            head, ps, words = _difference(v.get("vs_standard"))
            best_words = _difference(v.get("vs_best"))[2] if v.get("vs_best") else "reference"
            objective = v.get("objective")
            row += [
                ("-" if objective is None else f"{objective:.4g}") + _ci(v.get("ci")),
                f"{v.get('failures', 0)}/{atlas['episodes']}",
                head,
                ps,
                words,
                best_words,
            ]
        elif validated:
            row += ["-"] * 6
        table.add_row(*row)
    return table


def _label(axis: dict[str, Any], i: int) -> str:
    """A cell's label on an axis: the choice, or a bin's range in its unit."""
    if axis["kind"] == "category":
        return str(axis["labels"][i])
    lo, hi = axis["edges"][i], axis["edges"][i + 1]
    return f"{axis['labels'][i]}: {lo:.3g}-{hi:.3g}"


def atlas_sentence(atlas: dict[str, Any]) -> str:
    """How many validated cells are better, worse or within noise of the standard leg."""
    if not atlas.get("validated"):
        return "atlas not validated yet: it is validated when the run finishes"
    counts: dict[str, int] = {}
    for c in atlas["cells"]:
        test = (c.get("validation") or {}).get("vs_standard") or {}
        words = str(test.get("verdict", "not tested"))
        counts[words] = counts.get(words, 0) + 1
    parts = ", ".join(f"{n} {w}" for w, n in sorted(counts.items()))
    return (
        f"atlas against the standard leg ({atlas.get('test')}, Holm over "
        f"{len(atlas['cells'])} cells): {parts}"
    )


def pick_cell(run: RunDir, db: Database, which: str) -> EvaluationRow:
    """The stored search evaluation of the ``cell:KEY`` elite; ReportError for a run without
    an atlas or a key that names no filled cell."""
    key = which[len(CELL_PREFIX) :]
    atlas = run.load_atlas() or _search_atlas(run, db)
    if atlas is None:
        raise ReportError(f"{run.path}: {which} needs a run with an atlas section")
    cells = {c["key"]: c for c in atlas["cells"]}
    if key not in cells:
        known = ", ".join(cells) or "none yet"
        raise ReportError(f"{which}: no filled cell {key!r} in {run.path} (cells: {known})")
    cell = cells[key]
    for row in db.evaluations(generation=cell["generation"], role="search"):
        here = (row.iteration, row.candidate) == (cell["iteration"], cell["candidate"])
        if here and math.isfinite(row.objective):
            return row
    raise ReportError(f"{run.path}: the elite of cell {key!r} is not in the run's database")
