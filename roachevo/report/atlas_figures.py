"""The design atlas as figures: ``atlas.png`` of one run, and the atlases of runs side by side.

Records first (:func:`atlas_grid`), then drawing (:func:`plot_atlas`, :func:`plot_atlases`),
like ``roachevo.report.figures``. The grid's rows are the first axis's cells, its columns the
cells of the other axes (their labels joined by commas); an empty cell is blank. Each cell shows
its validated objective (the mean over the held-out episodes; the search objective when the
atlas is not validated) and its verdict against the standard leg after Holm's adjustment over
the atlas's cells (``roachevo.evolve.atlas_validation``): ``better`` (v), ``worse`` (^),
``within noise`` (=), ``too few episodes to tell`` (?).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from roachevo.report.figures import _pyplot, _save

MARKS = {"better": "v better", "worse": "^ worse", "within noise": "= noise"}
TOO_FEW = "? too few"


@dataclass(frozen=True)
class AtlasGrid:
    """One atlas as a grid: ``values[r, c]`` (nan = empty) and each cell's mark."""

    rows: tuple[str, ...]  # the first axis's labels
    columns: tuple[str, ...]  # the other axes' labels joined by commas ("" for one axis)
    row_axis: str
    column_axes: str
    values: np.ndarray
    marks: tuple[tuple[str, ...], ...]
    best: tuple[int, int] | None
    validated: bool
    standard: float | None  # the standard leg's validated objective [-]


def _mark(cell: dict[str, Any]) -> str:
    test = (cell.get("validation") or {}).get("vs_standard") or {}
    words = str(test.get("verdict", ""))
    return MARKS.get(words, TOO_FEW if words.startswith("too few") else "")


def atlas_grid(atlas: dict[str, Any]) -> AtlasGrid:
    """The grid records of an atlas record (``atlas.json`` or ``show --json``'s ``atlas``)."""
    axes = atlas["axes"]
    rows = tuple(axes[0]["labels"])
    columns = tuple(",".join(c) for c in itertools.product(*(a["labels"] for a in axes[1:])))
    values = np.full((len(rows), len(columns)), np.nan)
    marks = [["" for _ in columns] for _ in rows]
    best = None
    widths = [len(a["labels"]) for a in axes[1:]]
    for cell in atlas["cells"]:
        r, rest = cell["cell"][0], cell["cell"][1:]
        c = int(np.ravel_multi_index(rest, widths)) if rest else 0
        v = cell.get("validation")
        value = v.get("objective") if v is not None else cell["search_objective"]
        values[r, c] = np.nan if value is None else float(value)
        marks[r][c] = _mark(cell)
        if cell["key"] == atlas.get("best"):
            best = (r, c)
    standard = (atlas.get("standard") or {}).get("objective")
    return AtlasGrid(
        rows,
        columns,
        axes[0]["name"].removeprefix("front."),
        ", ".join(a["name"].removeprefix("front.") for a in axes[1:]),
        values,
        tuple(tuple(m) for m in marks),
        best,
        bool(atlas.get("validated")),
        None if standard is None else float(standard),
    )


def _panel(ax: Any, grid: AtlasGrid, norm: Any, title: str) -> Any:
    from matplotlib import colormaps

    cmap = colormaps["viridis_r"]
    image = ax.imshow(np.ma.masked_invalid(grid.values), cmap=cmap, norm=norm)
    for (r, c), value in np.ndenumerate(grid.values):
        if math.isnan(value):
            continue
        star = " *" if grid.best == (r, c) else ""
        text = f"{value:.4g}{star}\n{grid.marks[r][c]}".rstrip()
        red, green, blue, _ = cmap(norm(value))
        light = 0.299 * red + 0.587 * green + 0.114 * blue > 0.5
        colour = "black" if light else "white"
        ax.text(c, r, text, ha="center", va="center", fontsize=7, color=colour)
    ax.set_yticks(range(len(grid.rows)), grid.rows)
    ax.set_ylabel(grid.row_axis)
    ax.set_xticks(range(len(grid.columns)), grid.columns, rotation=45 if grid.columns[0] else 0)
    ax.set_xlabel(grid.column_axes)
    ax.set_title(title, fontsize=9)
    return image


def _norm(grids: Sequence[AtlasGrid]) -> Any:
    from matplotlib.colors import Normalize

    finite = np.concatenate([g.values[np.isfinite(g.values)] for g in grids] or [np.empty(0)])
    if finite.size == 0:
        return Normalize(0.0, 1.0)
    return Normalize(float(finite.min()), float(finite.max()))


def _label(grid: AtlasGrid) -> str:
    what = "validated objective" if grid.validated else "search objective (not validated)"
    return f"{what} [-], lower is better"


def plot_atlas(grid: AtlasGrid, out: Path, title: str) -> Path:
    """One atlas as a heatmap: each cell's objective and its verdict against the standard."""
    plt = _pyplot()
    width = max(4.5, 0.9 * len(grid.columns) + 2.5)
    fig, ax = plt.subplots(figsize=(width, max(3.0, 0.7 * len(grid.rows) + 1.8)), dpi=120)
    standard = "" if grid.standard is None else f"; standard leg {grid.standard:.4g}"
    image = _panel(ax, grid, _norm([grid]), f"{title}: atlas (* = best{standard})")
    fig.colorbar(image, ax=ax, label=_label(grid))
    return _save(fig, out)


def plot_atlases(grids: Sequence[tuple[str, AtlasGrid]], out: Path, title: str) -> Path:
    """The atlases of several runs, one above the other, on one colour scale."""
    plt = _pyplot()
    first = grids[0][1]
    width = max(5.0, 0.9 * len(first.columns) + 3.0)
    height = max(2.6, 0.6 * len(first.rows) + 1.6)
    fig, axes = plt.subplots(
        len(grids), 1, figsize=(width, height * len(grids) + 0.6), dpi=120, squeeze=False,
        layout="constrained",
    )  # fmt: skip
    norm = _norm([g for _, g in grids])
    image = None
    for ax, (label, grid) in zip(axes[:, 0], grids, strict=True):
        standard = "" if grid.standard is None else f" (standard leg {grid.standard:.4g})"
        image = _panel(ax, grid, norm, f"{label}{standard}")
    fig.suptitle(f"{title}: atlases (* = each run's best)")
    fig.colorbar(image, ax=list(axes[:, 0]), label=_label(first))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
