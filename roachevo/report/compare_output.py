"""Where ``roachevo compare`` writes a comparison: its figures and ``comparison.json``."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from roachevo.report.errors import ReportError

if TYPE_CHECKING:  # the CLI reads the file names from here before it needs the rest
    from roachevo.report.compare import Comparison

FIGURE = "learning_curves.png"
DATA = "comparison.json"
FRONTS = "fronts.png"  # pareto runs only


def write_outputs(comparison: Comparison, out: Path) -> dict[str, Any]:
    """Write the figures and ``comparison.json`` to ``out``; return the JSON written."""
    from roachevo.report.atlas_compare import write_atlases
    from roachevo.report.curves import render_learning_curves
    from roachevo.report.front_figures import plot_overlay

    data = comparison.as_dict()
    data["files"] = {"figure": str(out / FIGURE), "json": str(out / DATA)}
    overlay = comparison.fronts.overlay if comparison.fronts is not None else None
    if overlay is not None:
        data["files"]["fronts"] = str(out / FRONTS)
    try:
        out.mkdir(parents=True, exist_ok=True)
        render_learning_curves(comparison.curves, out / FIGURE)
        if overlay is not None:
            plot_overlay(overlay, out / FRONTS)
        atlases = write_atlases(comparison.groups, out)
        if atlases is not None:
            data["atlases"] = atlases
            data["files"]["atlases"] = atlases["figure"]
        text = json.dumps(data, indent=2, allow_nan=False) + "\n"
        (out / DATA).write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ReportError(f"{out}: cannot write the comparison ({exc.strerror or exc})") from None
    return data
