"""``roachevo compare``'s atlas overlay: the atlases of the compared runs, side by side.

Every compared run with an atlas (``atlas.json``, or its search atlas so far) contributes one
panel of ``atlases.png`` (``roachevo.report.atlas_figures.plot_atlases``, one colour scale) and
one entry of ``comparison.json``'s ``atlases``: per cell, its validated objective and verdict
against that run's standard leg. Runs whose atlases have other axes are not drawn together:
the first run's axes decide, and the others are listed as skipped.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from roachevo.report.atlas_figures import atlas_grid, plot_atlases
from roachevo.report.atlas_records import atlas_summary
from roachevo.report.compare_records import Group
from roachevo.store import RunDir

FIGURE = "atlases.png"


def _entry(label: str, atlas: dict[str, Any]) -> dict[str, Any]:
    cells = {}
    for c in atlas["cells"]:
        v = c.get("validation") or {}
        test = v.get("vs_standard") or {}
        cells[c["key"]] = {
            "objective": v.get("objective", c["search_objective"]),
            "verdict": test.get("verdict"),
            "p_adjusted": test.get("p_adjusted"),
        }
    return {"label": label, "validated": atlas.get("validated"), "best": atlas.get("best")} | {
        "cells": cells
    }


def atlas_overlay(groups: Sequence[Group]) -> tuple[list[tuple[str, dict[str, Any]]], list[str]]:
    """``(label, atlas)`` of every compared run with an atlas on the first one's axes, and
    the labels of those skipped for other axes."""
    found: list[tuple[str, dict[str, Any]]] = []
    skipped: list[str] = []
    for group in groups:
        for record in group.runs:
            run = RunDir.open(record.path)
            with run.database(readonly=True) as db:
                atlas = atlas_summary(run, db)
            if atlas is None:
                continue
            label = group.label if len(group.runs) == 1 else f"{group.label}: {run.name}"
            if not found or atlas["axes"] == found[0][1]["axes"]:
                found.append((label, atlas))
            else:
                skipped.append(label)
    return found, skipped


def write_atlases(groups: Sequence[Group], out: Path) -> dict[str, Any] | None:
    """Draw ``atlases.png`` into ``out`` and return the JSON section (None: no atlas)."""
    found, skipped = atlas_overlay(groups)
    if not found:
        return None
    grids = [(label, atlas_grid(atlas)) for label, atlas in found]
    plot_atlases(grids, out / FIGURE, "compare")
    return {
        "figure": str(out / FIGURE),
        "runs": [_entry(label, atlas) for label, atlas in found],
        "skipped_other_axes": skipped,
    }
