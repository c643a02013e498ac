"""The report's chapter-5 figures for one run: records from the store first, rendering second.

Each ``*_records`` function turns store rows into plain arrays (what the tests check); each
``plot_*`` function draws records into a file (matplotlib Agg, never ``plt.show()``).

Every objective axis says what it shows: the **search objective** (what the search saw on its
own episodes) or the **validated objective** (a design's mean over the held-out validation
episodes, ``validation.json``; :func:`validation_records` and :func:`plot_validation`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from roachevo.design.gene_table import REPORT_GENES, gene_row, gene_value
from roachevo.design.record import LEG_SHAPES, PRIMITIVES
from roachevo.report.validation_table import design_label
from roachevo.store import EvaluationRow, GenerationRow


def _finite(values: list[float]) -> np.ndarray:
    return np.array([v if math.isfinite(v) else np.nan for v in values], dtype=float)


@dataclass(frozen=True)
class CurveRecords:
    """Objective per generation: the generation's best, the best so far, the standard leg."""

    generation: np.ndarray
    best: np.ndarray
    best_so_far: np.ndarray
    standard: np.ndarray
    # validated objective (mean, CI low, CI high; NaN: none) of the validated best and of the
    # standard leg, drawn at the last generation; None when the run has no validation
    validated: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None


def _mean_ci(entry: dict[str, Any]) -> tuple[float, float, float]:
    mean = entry.get("objective")
    ci = entry.get("ci") or (math.nan, math.nan)
    return (math.nan if mean is None else float(mean), float(ci[0]), float(ci[1]))


def curve_records(
    generations: list[GenerationRow], validation: dict[str, Any] | None = None
) -> CurveRecords:
    """Learning-curve arrays (NaN where a generation had no successful evaluation), with the
    validated best's and the standard leg's validated objective when ``validation`` is given."""
    validated = None
    if validation and validation.get("best") is not None:
        best = validation["designs"][validation["best"]]
        validated = (_mean_ci(best), _mean_ci(validation["designs"][-1]))
    return CurveRecords(
        np.array([g.generation for g in generations]),
        _finite([g.best_objective for g in generations]),
        _finite([g.best_so_far for g in generations]),
        _finite([g.standard_objective for g in generations]),
        validated,
    )


@dataclass(frozen=True)
class CandidateRecords:
    """Per-candidate metrics of one generation (report Fig. 5.4)."""

    generation: int
    labels: list[str]  # "i0c3": iteration 0, candidate 3
    deviation: np.ndarray  # [m], NaN = failed
    cost_of_transport: np.ndarray  # [-], NaN = failed


def candidate_records(rows: list[EvaluationRow], generation: int) -> CandidateRecords:
    """Deviation (Eq. 3.1) and cost of transport (Eq. 3.2) of each candidate of a generation."""
    chosen = [r for r in rows if r.generation == generation and r.role == "search"]
    nan = float("nan")
    return CandidateRecords(
        generation,
        [f"i{r.iteration}c{r.candidate}" for r in chosen],
        np.array([r.metrics.get("deviation", nan) for r in chosen], dtype=float),
        np.array([r.metrics.get("cost_of_transport", nan) for r in chosen], dtype=float),
    )


@dataclass(frozen=True)
class TradeoffRecords:
    """Deviation vs cost of transport over every successful evaluation, with a linear fit."""

    deviation: np.ndarray
    cost_of_transport: np.ndarray
    slope: float  # [m] of deviation per unit of CoT
    intercept: float  # [m]
    pearson_r: float


def tradeoff_records(rows: list[EvaluationRow]) -> TradeoffRecords:
    """The report's near-linear relation between Eq. 3.1 and Eq. 3.2, with least squares."""
    ok = [r for r in rows if r.role == "search" and math.isfinite(r.objective)]
    dev = np.array([r.metrics["deviation"] for r in ok], dtype=float)
    cot = np.array([r.metrics["cost_of_transport"] for r in ok], dtype=float)
    if len(ok) < 2 or np.ptp(cot) == 0 or np.ptp(dev) == 0:
        return TradeoffRecords(dev, cot, math.nan, math.nan, math.nan)
    slope, intercept = np.polyfit(cot, dev, 1)
    r = float(np.corrcoef(cot, dev)[0, 1])
    return TradeoffRecords(dev, cot, float(slope), float(intercept), r)


def gene_records(
    generations: list[GenerationRow], genes: Sequence[str] = REPORT_GENES
) -> dict[str, np.ndarray]:
    """Each gene (by name, :mod:`roachevo.design.gene_table`) of the generation's best design,
    per generation: a non-numeric gene as the index of its value among ``choice_codes``, NaN
    where the gene has no effect in that design."""
    out: dict[str, np.ndarray] = {"generation": np.array([g.generation for g in generations])}
    for name in genes:
        values = [gene_value(name, g.best_design) for g in generations]
        codes = choice_codes(name)
        if codes:
            out[name] = np.array([codes.get(str(v), np.nan) for v in values], dtype=float)
        else:
            out[name] = np.array([np.nan if v is None else v for v in values], dtype=float)
    return out


def choice_codes(name: str) -> dict[str, int]:
    """Plot codes of a non-numeric gene's values (empty for a numeric gene)."""
    if name.endswith(".primitive"):
        return {p: i for i, p in enumerate(PRIMITIVES)}
    if name.endswith(".leg_shape"):
        return {s: i for i, s in enumerate(LEG_SHAPES)}
    return {}


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, out: Path) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out)
    _pyplot().close(fig)
    return out


def plot_curve(records: CurveRecords, out: Path, title: str) -> Path:
    """Objective vs generation: best of each generation, best so far, standard leg."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4), dpi=120)
    ax.plot(records.generation, records.best, "o", ms=3, alpha=0.6, label="best of generation")
    ax.plot(records.generation, records.best_so_far, "-", lw=2, label="best so far")
    ax.plot(records.generation, records.standard, "k--", lw=1.5, label="standard leg")
    ylabel = "search objective [-] (lower is better)"
    if records.validated is not None and len(records.generation):
        _validated_points(ax, records.validated, float(records.generation[-1]))
        ylabel = "objective [-]: search (lines), validated (diamonds)"
    from matplotlib.ticker import MaxNLocator

    ax.xaxis.set_major_locator(MaxNLocator(integer=True, min_n_ticks=1))
    ax.set_xlabel("generation")
    ax.set_ylabel(ylabel)
    ax.set_title(f"{title}: search objective per generation")
    ax.legend(fontsize="small")
    return _save(fig, out)


def _validated_points(ax: Any, validated: Any, last: float) -> None:
    """The validated best's and the standard leg's validated objective (95 % CI) at ``last``."""
    labels = ("validated best: validated objective, 95 % CI", "standard leg: validated objective")
    for (mean, low, high), label, colour in zip(
        validated, labels, ("tab:red", "black"), strict=True
    ):
        err = None if math.isnan(low) else [[mean - low], [high - mean]]
        style = {"fmt": "D", "ms": 6, "capsize": 3, "color": colour, "label": label}
        ax.errorbar([last + 0.15], [mean], yerr=err, mfc="white", **style)


def plot_candidates(records: CandidateRecords, out: Path, title: str) -> Path:
    """Two bar panels (Fig. 5.4): Eq. 3.1 and Eq. 3.2 of each candidate; failures marked x."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.6), dpi=120)
    x = np.arange(len(records.labels))
    panels = [
        (records.deviation, "deviation, Eq. 3.1 [m]"),
        (records.cost_of_transport, "cost of transport, Eq. 3.2 [-]"),
    ]
    for ax, (values, label) in zip(axes, panels, strict=True):
        ax.bar(x, np.nan_to_num(values, nan=0.0), color="tab:blue")
        failed = np.isnan(values)
        ax.plot(x[failed], np.zeros(failed.sum()), "rx", label="failed")
        ax.set_xlabel("candidate")
        ax.set_ylabel(label)
    axes[0].set_title(f"{title}: generation {records.generation} (search episodes)")
    return _save(fig, out)


def plot_tradeoff(records: TradeoffRecords, out: Path, title: str) -> Path:
    """Scatter of deviation vs cost of transport with the least-squares line."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.5), dpi=120)
    ax.scatter(records.cost_of_transport, records.deviation, s=8, alpha=0.5)
    if math.isfinite(records.slope):
        xs = np.linspace(records.cost_of_transport.min(), records.cost_of_transport.max(), 2)
        fit = f"fit: {records.slope:.3g} m per unit CoT, r = {records.pearson_r:.2f}"
        ax.plot(xs, records.slope * xs + records.intercept, "r-", label=fit)
        ax.legend()
    ax.set_xlabel("cost of transport, Eq. 3.2 [-]")
    ax.set_ylabel("deviation, Eq. 3.1 [m]")
    ax.set_title(f"{title}: every search evaluation")
    return _save(fig, out)


def plot_genes(records: dict[str, np.ndarray], out: Path, title: str) -> Path:
    """One panel per gene (of :func:`gene_records`): the generation's best design's value."""
    plt = _pyplot()
    names = [k for k in records if k != "generation"]
    cols = 3 if len(names) > 4 else max(1, len(names))
    rows = max(1, math.ceil(len(names) / cols))
    fig, axes = plt.subplots(
        rows, cols, figsize=(3.4 * cols, 2.75 * rows), dpi=120, sharex=True, squeeze=False
    )
    for ax, name in zip(axes.ravel(), names, strict=False):
        row = gene_row(name)
        ax.plot(records["generation"], records[name], "o-", ms=3)
        ax.set_ylabel(row.label + (f" [{row.unit}]" if row.unit else ""))
        codes = choice_codes(name)
        if codes:
            ax.set_yticks(list(codes.values()), list(codes))
        if name.endswith(".joints"):
            ax.set_yticks(range(4))
    for ax in axes.ravel()[len(names) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("generation")
    fig.suptitle(f"{title} (best of each generation by search objective)")
    return _save(fig, out)


@dataclass(frozen=True)
class ValidationRecords:
    """Each validated design's held-out objectives (search designs first, the standard last)."""

    labels: list[str]  # "#1 g4 *" (* = validated best), ..., "standard"
    mean: np.ndarray  # validated objective [-], NaN when every episode failed
    low: np.ndarray  # 95 % CI of the mean, NaN without one (fewer than 2 episodes)
    high: np.ndarray
    episodes: list[np.ndarray]  # per-episode objectives, failed episodes left out
    failures: list[int]
    n: int  # held-out episodes per design


def validation_records(validation: dict[str, Any]) -> ValidationRecords:
    """The arrays of ``validation.json`` (see :mod:`roachevo.evolve.validation`) to draw."""
    designs = validation["designs"]
    best = validation.get("best")
    labels = [design_label(d, i + 1) + (" *" if i == best else "") for i, d in enumerate(designs)]
    stats = np.array([_mean_ci(d) for d in designs], dtype=float).reshape(-1, 3)
    episodes = [
        np.array([v for v in d.get("episode_objectives", []) if v is not None], dtype=float)
        for d in designs
    ]
    failures = [int(d.get("failures", 0)) for d in designs]
    return ValidationRecords(
        labels, stats[:, 0], stats[:, 1], stats[:, 2], episodes, failures, validation["episodes"]
    )


def plot_validation(records: ValidationRecords, out: Path, title: str) -> Path:
    """Validated objective per design: episodes as faint dots, the mean with its 95 % CI as an
    error bar, and the standard leg (the last design) as a reference line and CI band."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(max(5.0, 1.1 * len(records.labels) + 2.5), 4.2), dpi=120)
    x = np.arange(len(records.labels) - 1, dtype=float)
    jitter = np.random.default_rng(0)  # fixed: the same file for the same validation
    for i, values in enumerate(records.episodes[:-1]):
        offsets = jitter.uniform(-0.12, 0.12, values.size)
        ax.plot(i + offsets, values, "o", ms=3, alpha=0.25, color="tab:blue")
    err = np.vstack([records.mean - records.low, records.high - records.mean])[:, :-1]
    err = np.nan_to_num(err, nan=0.0)
    ax.errorbar(
        x,
        records.mean[:-1],
        yerr=err,
        fmt="o",
        ms=6,
        capsize=4,
        color="tab:blue",
        label="design: mean, 95 % CI",
    )
    mean, low, high = records.mean[-1], records.low[-1], records.high[-1]
    if math.isfinite(mean):
        ax.axhline(mean, color="black", ls="--", lw=1.2, label="standard leg: mean")
    if math.isfinite(low) and math.isfinite(high):
        ax.axhspan(low, high, color="gray", alpha=0.2, lw=0, label="standard leg: 95 % CI")
    ticks = [
        label + (f"\n({f} failed)" if f else "")
        for label, f in zip(records.labels[:-1], records.failures[:-1], strict=True)
    ]
    ax.set_xticks(x, ticks)
    ax.set_xlim(-0.6, max(len(x) - 0.4, 0.6))
    ax.set_xlabel("validated design (search rank, generation; * = validated best)")
    ax.set_ylabel("validated objective [-] (lower is better)")
    ax.set_title(f"{title}: {records.n} held-out episode(s) per design")
    ax.legend(fontsize="small")
    return _save(fig, out)
