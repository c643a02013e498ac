"""A pareto run's front and hypervolume figures, and compare's overlay of groups' fronts.

Records first, rendering second (like :mod:`roachevo.report.figures`): each ``*_records``
function turns stored rows (``fronts`` and ``evaluations`` of ``run.sqlite``, the ``front``
section of ``validation.json``) into plain numpy arrays, which the tests check; each ``plot_*``
function draws records into a file with matplotlib's Agg canvas (no pyplot state).

Every metric is minimised. A front line is the 2-D non-dominated set of a pair of metrics,
sorted by the first (x ascending, so y strictly descending), drawn as the staircase bounding
the region it dominates, closed at the hypervolume reference point. With three metrics each
figure has three pairwise panels, and a panel's line is the non-dominated set of the front's
members projected onto that pair. Hypervolumes are normalised (metrics divided by the
reference, measured against (1, ..., 1); :mod:`roachevo.evolve.front`), unit [-], higher is
better.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from roachevo.optim.pareto import non_dominated
from roachevo.report.tables import METRIC_ROWS
from roachevo.sim.metrics import METRIC_UNITS
from roachevo.store import EvaluationRow, FrontRow

PANELS = {2: ((0, 1),), 3: ((0, 1), (0, 2), (1, 2))}
"""The (x, y) metric indices of each panel, for 2 and 3 metrics."""
_NAMES = {key: name for key, name, _ in METRIC_ROWS}


def metric_label(metric: str) -> str:
    """``Deviation, Eq. 3.1 [m]``: the metric's name and unit (``METRIC_UNITS``)."""
    name = _NAMES.get(metric, metric.replace("_", " "))
    return f"{name} [{METRIC_UNITS.get(metric, '-')}]"


def point(metrics: dict[str, Any] | None, names: Sequence[str]) -> np.ndarray | None:
    """The values of ``names`` in order; None when one is missing or not finite."""
    if not metrics or not all(isinstance(metrics.get(m), int | float) for m in names):
        return None
    values = np.array([float(metrics[m]) for m in names], dtype=float)
    return values if np.isfinite(values).all() else None


def _stack(points: Sequence[np.ndarray] | np.ndarray, k: int) -> np.ndarray:
    return np.array(points, dtype=float).reshape(-1, k)


def front_line(points: np.ndarray) -> np.ndarray:
    """The non-dominated rows of an (n, 2) array, sorted by x ascending (y then descends)."""
    arr = np.asarray(points, dtype=float).reshape(-1, 2)
    kept = arr[non_dominated(arr)] if len(arr) else arr
    return kept[np.lexsort((kept[:, 1], kept[:, 0]))]


def staircase(line: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Vertices of the boundary of what ``line`` (a :func:`front_line`) dominates, from
    (x_0, reference y) down to the first point, right and down point by point, and on to
    (reference x, y_last); empty for an empty line."""
    if not len(line):
        return np.empty((0, 2))
    vertices = [(line[0, 0], max(reference[1], line[0, 1]))]
    for i, (x, y) in enumerate(line):
        if i:
            vertices.append((x, line[i - 1, 1]))
        vertices.append((x, y))
    vertices.append((max(reference[0], line[-1, 0]), line[-1, 1]))
    return np.array(vertices, dtype=float)


@dataclass(frozen=True)
class FrontPanel:
    """One pair of metrics: the search front's and the validated front's lines on it."""

    x: int  # metric index on the x axis
    y: int
    line: np.ndarray  # (m, 2) search front projected, non-dominated, x ascending
    stairs: np.ndarray  # staircase of ``line`` closed at the reference
    validated_line: np.ndarray  # (v, 2), empty without a validated front
    validated_stairs: np.ndarray
    outside: int  # search evaluations beyond this panel's view


@dataclass(frozen=True)
class FrontRecords:
    """A run's search evaluations and fronts in the objective's metrics (their units)."""

    metrics: tuple[str, ...]
    reference: np.ndarray  # (k,) hypervolume reference point
    points: np.ndarray  # (n, k) every successful search evaluation
    generation: np.ndarray  # (n,) the generation of each
    front: np.ndarray  # (m, k) the final search front, sorted by the first metric
    front_generation: np.ndarray  # (m,) where each member was found
    front_after: int  # the generation after which ``front`` was stored
    validated: np.ndarray  # (v, k) held-out means of the validated front; (0, k) if none
    markers: dict[str, np.ndarray]  # "standard leg (search)", "... (held-out)", "initial design"
    low: np.ndarray  # (k,) the view
    high: np.ndarray
    panels: tuple[FrontPanel, ...]


def _view(points: np.ndarray, shown: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axis limits covering everything in ``shown`` and 95 % of ``points``, with a margin
    (a few failed-looking outliers must not squash the front)."""
    cover = shown if not len(points) else np.vstack([shown, np.percentile(points, 95, axis=0)])
    everything = np.vstack([shown, points]) if len(points) else shown
    low, high = everything.min(axis=0), cover.max(axis=0)
    margin = 0.05 * np.where(high > low, high - low, np.abs(high) + 1e-12)
    return low - margin, high + margin


def _validated_points(validation: dict[str, Any] | None, metrics: Sequence[str]) -> np.ndarray:
    if not validation or not validation.get("front"):
        return np.empty((0, len(metrics)))
    designs = validation["designs"]
    found = [point(designs[i].get("metrics"), metrics) for i in validation["front"]["members"]]
    return _stack([p for p in found if p is not None], len(metrics))


def _markers(
    rows: Sequence[EvaluationRow], validation: dict[str, Any] | None, metrics: Sequence[str]
) -> dict[str, np.ndarray]:
    """The standard leg on its last search evaluation and on the held-out episodes, and the
    initial design, each where its metrics are known."""
    standard = [r for r in rows if r.role == "standard"]
    initial = [r for r in rows if r.role == "initial"]
    held_out = (validation or {}).get("designs") if (validation or {}).get("front") else None
    candidates = {
        "standard leg (search)": standard[-1].metrics if standard else None,
        "standard leg (held-out)": held_out[-1].get("metrics") if held_out else None,
        "initial design": initial[0].metrics if initial else None,
    }
    found = {label: point(m, metrics) for label, m in candidates.items()}
    return {label: p for label, p in found.items() if p is not None}


def front_records(
    last: FrontRow, rows: Sequence[EvaluationRow], validation: dict[str, Any] | None = None
) -> FrontRecords:
    """The front figure's arrays: ``last`` is the final stored front, ``rows`` the run's
    evaluations (every role), ``validation`` its ``validation.json`` (None: not validated)."""
    metrics, k = last.metrics, len(last.metrics)
    searched = [(r.generation, point(r.metrics, metrics)) for r in rows if r.role == "search"]
    ok = [(g, p) for g, p in searched if p is not None]
    points = _stack([p for _, p in ok], k)
    found = [(m["generation"], point(m["metrics"], metrics)) for m in last.members]
    members = sorted(((g, p) for g, p in found if p is not None), key=lambda gp: gp[1][0])
    front = _stack([p for _, p in members], k)
    validated = _validated_points(validation, metrics)
    markers = _markers(rows, validation, metrics)
    reference = np.asarray(last.reference, dtype=float)
    shown = np.vstack([front, validated, reference[None, :], *markers.values()])
    low, high = _view(points, shown)
    panels = []
    for x, y in PANELS[k]:
        line, held = front_line(front[:, [x, y]]), front_line(validated[:, [x, y]])
        beyond = (points[:, x] > high[x]) | (points[:, y] > high[y])
        ref = reference[[x, y]]
        panels.append(
            FrontPanel(
                x, y, line, staircase(line, ref), held, staircase(held, ref), int(beyond.sum())
            )
        )
    return FrontRecords(
        metrics,
        reference,
        points,
        np.array([g for g, _ in ok], dtype=int),
        front,
        np.array([g for g, _ in members], dtype=int),
        last.generation,
        validated,
        markers,
        low,
        high,
        tuple(panels),
    )


@dataclass(frozen=True)
class HypervolumeRecords:
    """The search front's hypervolume [-] after each generation, and the validated one's."""

    generation: np.ndarray
    hypervolume: np.ndarray  # as stored in the fronts table
    evaluations: np.ndarray  # search evaluations up to and including the generation
    validated: float | None  # the validated front's (validation.json), None if none


def hypervolume_records(
    fronts: Sequence[FrontRow],
    rows: Sequence[EvaluationRow],
    validation: dict[str, Any] | None = None,
) -> HypervolumeRecords:
    """Hypervolume per stored front, against generation and cumulative search evaluations
    (failed ones count: they were spent); the standard and initial rows are not counted."""
    generation = np.array([f.generation for f in fronts], dtype=int)
    spent = np.array([r.generation for r in rows if r.role == "search"], dtype=int)
    evaluations = np.array([int((spent <= g).sum()) for g in generation], dtype=int)
    section = (validation or {}).get("front") or {}
    validated = section.get("hypervolume")
    return HypervolumeRecords(
        generation,
        np.array([f.hypervolume for f in fronts], dtype=float),
        evaluations,
        None if validated is None else float(validated),
    )


@dataclass(frozen=True)
class OverlayGroup:
    """One compare group's final fronts: per run, per panel, a staircase."""

    label: str
    runs: int
    search: list[list[np.ndarray]]  # [run][panel] -> staircase vertices
    validated: list[np.ndarray]  # per validated run, its validated front's points (v, k)


@dataclass(frozen=True)
class OverlayRecords:
    """Groups' final fronts in the same metrics, closed at one (common) reference."""

    metrics: tuple[str, ...]
    reference: np.ndarray
    groups: list[OverlayGroup]


def overlay_records(
    metrics: Sequence[str],
    reference: Sequence[float],
    groups: Sequence[tuple[str, Sequence[np.ndarray], Sequence[np.ndarray | None]]],
) -> OverlayRecords:
    """``groups``: (label, each run's final search front (m, k), each run's validated front
    or None), all in ``metrics`` order and units."""
    ref = np.asarray(reference, dtype=float)
    k = len(metrics)
    out = []
    for label, fronts, validated in groups:
        search = [
            [staircase(front_line(_stack(f, k)[:, [x, y]]), ref[[x, y]]) for x, y in PANELS[k]]
            for f in fronts
        ]
        held = [_stack(v, k) for v in validated if v is not None]
        out.append(OverlayGroup(label, len(fronts), search, held))
    return OverlayRecords(tuple(metrics), ref, out)


# --- rendering ----------------------------------------------------------------------------


def _figure(panels: int, height: float = 4.4) -> tuple[Any, list[Any]]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5.6 * panels + 0.8, height), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, panels, squeeze=False)[0]
    return fig, list(axes)


def _save(fig: Any, out: Path) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    return out


_MARKER_STYLES = {
    "standard leg (search)": {"marker": "*", "ms": 14, "color": "black"},
    "standard leg (held-out)": {"marker": "*", "ms": 14, "color": "white", "mec": "black"},
    "initial design": {"marker": "s", "ms": 8, "color": "tab:gray", "mec": "black"},
}
_MEMBERS = {"s": 45, "edgecolors": "black", "linewidths": 0.8, "zorder": 3}
_VALIDATED = {"color": "tab:red", "ms": 7, "mfc": "none", "mew": 1.5, "zorder": 4}
_REFERENCE = {"color": "tab:gray", "ms": 12, "mew": 2}


def _draw_panel(ax: Any, records: FrontRecords, panel: FrontPanel, norm: Any) -> Any:
    x, y = panel.x, panel.y
    pts = records.points
    cloud = ax.scatter(pts[:, x], pts[:, y], c=records.generation, norm=norm, s=12, alpha=0.3)
    label = f"search front after generation {records.front_after}"
    ax.plot(panel.stairs[:, 0], panel.stairs[:, 1], "-", color="black", lw=1.5, label=label)
    front, held, ref = records.front, records.validated, records.reference
    colours = {"c": records.front_generation, "norm": norm}
    ax.scatter(front[:, x], front[:, y], label="search front members", **colours, **_MEMBERS)
    if len(panel.validated_line):
        stairs = panel.validated_stairs
        ax.plot(stairs[:, 0], stairs[:, 1], "--", color="tab:red", lw=1.3)
        label = "validated front (held-out means)"
        ax.plot(held[:, x], held[:, y], "D", label=label, **_VALIDATED)
    for name, where in records.markers.items():
        ax.plot([where[x]], [where[y]], ls="none", label=name, zorder=5, **_MARKER_STYLES[name])
    ax.plot([ref[x]], [ref[y]], "+", label="hypervolume reference", **_REFERENCE)
    ax.set_xlim(records.low[x], records.high[x])
    ax.set_ylim(records.low[y], records.high[y])
    ax.set_xlabel(metric_label(records.metrics[x]))
    ax.set_ylabel(metric_label(records.metrics[y]))
    if panel.outside:
        ax.set_title(f"{panel.outside} evaluation(s) beyond the axes", fontsize="small")
    ax.grid(True, alpha=0.3)
    return cloud


def plot_front(records: FrontRecords, out: Path, title: str) -> Path:
    """Every search evaluation (faint, coloured by generation), the final search front (step
    line, members ringed), the validated front (red diamonds, dashed), the standard leg and
    the initial design; one panel per pair of metrics."""
    from matplotlib.colors import Normalize
    from matplotlib.ticker import MaxNLocator

    fig, axes = _figure(len(records.panels), height=5.0)
    gens = np.concatenate([records.generation, records.front_generation, [0]])
    norm = Normalize(vmin=float(gens.min()), vmax=max(float(gens.max()), float(gens.min()) + 1))
    for ax, panel in zip(axes, records.panels, strict=True):
        cloud = _draw_panel(ax, records, panel, norm)
    ticks = MaxNLocator(integer=True, min_n_ticks=1)
    fig.colorbar(cloud, ax=axes, label="generation (colour)", pad=0.01, ticks=ticks)
    handles, labels = axes[0].get_legend_handles_labels()
    ncols = 4 if len(axes) > 1 else 2
    fig.legend(handles, labels, loc="outside lower center", ncols=ncols, fontsize="small")
    fig.suptitle(f"{title}: search evaluations and fronts (lower is better)")
    return _save(fig, out)


def plot_hypervolume(records: HypervolumeRecords, out: Path, title: str) -> Path:
    """The search front's hypervolume against generation and against cumulative search
    evaluations; the validated front's as a diamond at the end."""
    from matplotlib.ticker import MaxNLocator

    fig, axes = _figure(2, height=3.9)
    xs = {"generation": records.generation, "evaluations": records.evaluations}
    for ax, (name, x) in zip(axes, xs.items(), strict=True):
        ax.plot(x, records.hypervolume, "o-", ms=4, label="search front (search episodes)")
        if records.validated is not None and len(x):
            label = "validated front (held-out episodes)"
            ax.plot([x[-1]], [records.validated], "D", label=label, **_VALIDATED)
        ax.set_xlabel(name if name == "generation" else "search evaluations (cumulative)")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("hypervolume [-] (normalised; higher is better)")
    axes[1].legend(fontsize="small", loc="best")
    fig.suptitle(f"{title}: hypervolume of the front")
    return _save(fig, out)


def plot_overlay(records: OverlayRecords, out: Path, title: str = "Final fronts") -> Path:
    """Each group's final search fronts (one staircase per run, in the group's colour) and
    its runs' validated fronts (diamonds), closed at the common reference (grey +)."""
    k = len(records.metrics)
    fig, axes = _figure(len(PANELS[k]))
    for p, (ax, (x, y)) in enumerate(zip(axes, PANELS[k], strict=True)):
        for g, group in enumerate(records.groups):
            colour = f"C{g % 10}"
            for r, run in enumerate(group.search):
                label = f"{group.label}: search fronts ({group.runs} run(s))" if not r else None
                ax.plot(run[p][:, 0], run[p][:, 1], "-", color=colour, alpha=0.75, label=label)
            for v, held in enumerate(group.validated):
                label = f"{group.label}: validated fronts" if not v else None
                ax.plot(held[:, x], held[:, y], "D", color=colour, mfc="none", label=label)
        ref = records.reference
        ax.plot([ref[x]], [ref[y]], "+", label="hypervolume reference", **_REFERENCE)
        ax.set_xlabel(metric_label(records.metrics[x]))
        ax.set_ylabel(metric_label(records.metrics[y]))
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize="small", loc="best")
    fig.suptitle(
        f"{title}: search fronts (lines, search episodes), validated fronts (diamonds, "
        "held-out means); lower is better"
    )
    return _save(fig, out)
