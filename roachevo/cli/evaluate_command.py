"""``roachevo evaluate``: score one design on a spec's scenario and print the metrics."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from roachevo.cli.console import err, fail, print_json
from roachevo.cli.spec_commands import JsonOption, SetOption
from roachevo.spec.gene_catalog import GAIT_GENES, LEG_GENES
from roachevo.spec.loader import load_spec

PLOT_SUFFIXES = (".png", ".svg", ".pdf")
SOURCES = {
    "deviation": "Eq. 3.1",
    "normalized_deviation": "Eq. 3.3",
    "cost_of_transport": "Eq. 3.2",
    "cross_track_error": "mean |y|",
    "progress": "-(s_T - s_0)",
    "distance": "s_T - s_0",
    "energy": "Eq. 3.2 numerator",
    "speed": "d / (T dt)",
    "electrical_energy": "Eq. E3",
    "electrical_cot": "E_el / (m g d)",
    "electrical_per_metre": "E_el / d",
}


def evaluate(
    spec_path: Annotated[Path, typer.Argument(metavar="SPEC", help="The scenario's spec file.")],
    design: Annotated[
        str,
        typer.Option(
            "--design",
            help="standard | initial | random | a design YAML file | a run directory (its "
            "best, or see --pick).",
            metavar="D",
        ),
    ] = "standard",
    pick: Annotated[
        str | None,
        typer.Option(
            "--pick",
            metavar="best|front:K|cell:KEY",
            help="With --design RUN_DIR: the run's best design (default), a pareto run's "
            "K-th front member (the K column of `roachevo show`), or the elite of an atlas "
            "cell (cell:sphere,1: its labels as `roachevo show` lists them).",
        ),
    ] = None,
    episodes: Annotated[
        int | None, typer.Option("--episodes", min=1, help="Episodes (default: the spec's).")
    ] = None,
    compare_standard: Annotated[
        bool,
        typer.Option("--compare-standard", help="Also evaluate the standard leg, side by side."),
    ] = False,
    plot: Annotated[
        Path | None,
        typer.Option("--plot", help="Also draw the path vs the robot's track (PNG/SVG/PDF)."),
    ] = None,
    set_: SetOption = None,
    json_: JsonOption = False,
) -> None:
    """Simulate one design on a spec's scenario; print its metrics, objective and margins.

    With several episodes under varying conditions it also prints the objective as mean +- the
    half-width of its 95 % Student-t interval and each metric's spread; with
    --compare-standard the standard leg meets the same seeds, and the paired difference (95 %
    CI, paired t-test p, verdict better / worse / within noise) is printed.
    """
    if plot is not None:
        _check_plot(plot)
    spec = _with_reference(load_spec(spec_path, overrides=set_ or [])).spec
    chosen = _design(spec, design, pick)
    from roachevo.seeding import STANDALONE, derive_seed
    from roachevo.sim.evaluate import evaluate_design
    from roachevo.sim.scenario import Scenario

    n = episodes or spec.evaluation.episodes
    seeds = [derive_seed(spec.seed, STANDALONE, i) for i in range(n)]
    scenario = Scenario.from_spec(spec)
    result = evaluate_design(scenario, chosen, seeds, keep_recordings=plot is not None)
    reference = None
    if compare_standard:
        from roachevo.design.io import design_from_source

        reference = evaluate_design(scenario, design_from_source(spec, "standard"), seeds)
    if plot is not None:
        _plot(scenario, result, plot, f"{spec.name}: {design} design")
    label = design if len(design) < 24 and not (reference and design == "standard") else "design"
    _report(spec, label, result, reference, json_)
    if result.failure:
        err.print(f"evaluation failed: {result.failure}", markup=False)
        raise typer.Exit(1)


def _report(spec: Any, label: str, result: Any, reference: Any | None, json_: bool) -> None:
    """Print the evaluation (and the standard leg's): JSON on stdout, or the tables and the
    episode statistics on stderr."""
    report = episode_report(spec, result, reference)
    if report["identical"]:
        err.print(
            f"warning: nothing varies between episodes, so all {report['episodes']} episodes "
            "are identical (add a conditions: section to vary them, or use --episodes 1)",
            markup=False,
        )
    mine, *standard = report["designs"]
    if json_:
        data = {**result.as_dict(), **mine}
        if reference is not None:
            data["standard"] = {**reference.as_dict(), **standard[0]}
            data["vs_standard"] = report["vs_standard"]
        print_json(data)
        return
    columns = {label: result.as_dict()}
    if reference is not None:
        columns["standard"] = reference.as_dict()
    err.print(_table(columns, f"{spec.name}: {report['episodes']} episode(s) each, same seeds"))
    if report["varies"]:
        print_episode_report(spec, report, list(columns))


def _objectives(spec: Any, result: Any) -> list[float]:
    """Each episode's objective as the design is scored (penalty included); inf: failed."""
    from roachevo.design.constraints import penalty

    offset = penalty(spec, result.feasibility)
    return [e.objective + offset for e in result.episodes]


def _design_statistics(spec: Any, result: Any) -> dict[str, Any]:
    """95 % t-interval of the episodes' mean objective and the spread of every quantity."""
    from roachevo.sim.metrics import METRIC_UNITS
    from roachevo.stats import episode_spread, t_interval

    finite = [v for v in _objectives(spec, result) if math.isfinite(v)]
    ok = [e for e in result.episodes if e.failure is None and e.metrics is not None]
    ci = t_interval(finite)
    spread = {"objective": episode_spread(finite)}
    for name in METRIC_UNITS:
        spread[name] = episode_spread([getattr(e.metrics, name) for e in ok])
    failed = len(result.episodes) - len(finite)
    return {"ci": list(ci) if ci else None, "spread": spread, "failed_episodes": failed}


def episode_report(spec: Any, result: Any, reference: Any | None = None) -> dict[str, Any]:
    """Whether the episodes differ, the statistics of the design (and of the standard leg, the
    ``reference``) and the paired difference of the design to the standard leg."""
    from roachevo.stats import paired_difference

    n = len(result.seeds)
    mine = _objectives(spec, result)
    varies = bool(spec.episodes_vary or len(set(mine)) > 1)
    designs = [_design_statistics(spec, r) for r in (result, reference) if r is not None]
    vs_standard = None
    if reference is not None and mine and reference.episodes:
        vs_standard = paired_difference(mine, _objectives(spec, reference))
    return {
        "episodes": n,
        "varies": varies,
        "identical": n > 1 and bool(mine) and not varies,
        "designs": designs,
        "vs_standard": vs_standard,
    }


def _objective_line(label: str, stats: dict[str, Any], aggregate: str) -> str:
    spread, ci = stats["spread"]["objective"], stats["ci"]
    if spread["mean"] is None:
        return f"{label}: no successful episode, so no objective to summarise"
    mean = f"{spread['mean']:.4g}"
    if ci is not None:
        mean += f" ± {(ci[1] - ci[0]) / 2:.2g} (mean ± 95 % CI half-width, Student t, "
        mean += f"{spread['n']} episodes; CI {ci[0]:.4g} to {ci[1]:.4g})"
    head = f"{label}: objective {mean}"
    if aggregate != "mean":
        head = f"{label}: scored by the {aggregate} of its episodes; episode mean {mean}"
    failed = stats["failed_episodes"]
    return head + (f"; {failed} failed episode(s) left out" if failed else "")


def _paired_line(label: str, vs: dict[str, Any]) -> str:
    if vs["verdict"] == "not tested":
        return f"{label} - standard: not tested ({vs['pairs']} paired episode(s); 2 are needed)"
    from roachevo.report.validation_table import VERDICT_WORDS

    words = VERDICT_WORDS[vs["verdict"]]
    low, high = vs["ci"]
    return (
        f"{label} - standard: {vs['difference']:+.4g} (95 % CI {low:+.4g} to {high:+.4g}), "
        f"paired t-test p = {vs['p']:.2g} over {vs['pairs']} paired episodes: {words}"
    )


def _spread_table(label: str, stats: dict[str, Any], episodes: int) -> Table:
    """Mean, sample std, min and max over the episodes of the objective and every metric."""
    from roachevo.sim.metrics import METRIC_UNITS

    table = Table(title=f"{label}: spread over {episodes} episodes", header_style="bold")
    for name in ("quantity", "unit", "mean", "std", "min", "max"):
        table.add_column(name, justify="left" if name in ("quantity", "unit") else "right")
    for name, unit in {"objective": "-", **METRIC_UNITS}.items():
        s = stats["spread"][name]
        cells = [_num(s[k], 4) if s[k] is not None else "-" for k in ("mean", "std", "min", "max")]
        table.add_row(name, unit, *cells)
    return table


def print_episode_report(spec: Any, report: dict[str, Any], labels: list[str]) -> None:
    """The objective lines, the spread table and the paired difference, on stderr."""
    for label, stats in zip(labels, report["designs"], strict=True):
        err.print(_spread_table(label, stats, report["episodes"]))
    for label, stats in zip(labels, report["designs"], strict=True):
        err.print(_objective_line(label, stats, spec.evaluation.aggregate), markup=False)
    if report["vs_standard"] is not None:
        err.print(_paired_line(labels[0], report["vs_standard"]), markup=False)


def _with_reference(loaded: Any) -> Any:
    """A pareto spec's reference point resolved, as a run would (twice the standard leg)."""
    from roachevo.runs.reference import resolve_reference

    return resolve_reference(loaded)


def _design(spec: Any, source: str, pick: str | None = None) -> Any:
    """A named design, a design file, or a run directory's best (or ``pick``ed) design."""
    if Path(source).is_dir():
        from roachevo.report.atlas_records import is_cell_pick
        from roachevo.report.front_records import is_front_pick
        from roachevo.report.summary import design_from_run

        if pick not in (None, "best") and not is_front_pick(pick) and not is_cell_pick(pick):
            raise fail([f"--pick must be best, front:K or cell:KEY, got {pick!r}"])
        return design_from_run(source, pick or "best")
    if pick is not None:
        raise fail([f"--pick {pick} needs --design RUN_DIR (a run directory)"])
    from roachevo.design.io import design_from_source

    return design_from_source(spec, source)


def _num(value: Any, digits: int = 5) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "failed"
    return f"{value:.{digits}g}" if isinstance(value, float) else str(value)


def _flat(design: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """A design dict with its leg groups flattened: ``rear.height``."""
    out: dict[str, Any] = {}
    for name, value in design.items():
        if isinstance(value, dict):
            out |= _flat(value, f"{prefix}{name}.")
        else:
            out[f"{prefix}{name}"] = value
    return out


def _table(columns: dict[str, dict[str, Any]], title: str) -> Table:
    table = Table(title=title, show_header=True, header_style="bold")
    table.add_column("quantity")
    for label in columns:
        table.add_column(label, justify="right")
    table.add_column("unit")
    table.add_column("source")
    data = list(columns.values())
    flat = [_flat(d["design"]) for d in data]
    names: list[str] = []
    for design in flat:
        names += [n for n in design if n not in names]
    units = {i.field: i.unit for i in LEG_GENES + GAIT_GENES if not i.categorical}
    for name in names:
        values = [_num(design.get(name), 4) for design in flat]
        unit = units.get(name.rsplit(".", 1)[-1], "")
        table.add_row(f"design.{name}", *values, unit, "design")
    for key, label in (("volume", "leg volume ratio"), ("mass", "leg mass ratio")):
        values = [f"{d['constraints'][key + '_ratio']:.4f}" for d in data]
        margins = ", ".join(f"{d['constraints'][key + '_margin']:+.4f}" for d in data)
        table.add_row(label, *values, "-", f"margin {margins}")
    table.add_row("feasible", *[str(d["feasible"]) for d in data], "", "constraints")
    from roachevo.sim.metrics import METRIC_UNITS

    for name, unit in METRIC_UNITS.items():
        values = [_num(d["metrics"].get(name)) for d in data]
        table.add_row(name, *values, unit, SOURCES[name])
    values = [_num(d["objective"]) for d in data]
    table.add_row("objective", *values, "-", "weighted sum (spec objective)", style="bold")
    return table


def _plot(scenario: Any, result: Any, out: Path, title: str) -> None:
    from roachevo.report.trajectory import plot_trajectories, trajectory_records

    recordings = {
        f"episode {i} (seed {e_seed})": ep.recording
        for i, (ep, e_seed) in enumerate(zip(result.episodes, result.seeds, strict=True))
        if ep.recording is not None
    }
    if not recordings:
        err.print(f"nothing to plot: {result.failure}", markup=False)
        return
    try:
        plot_trajectories(trajectory_records(scenario, recordings, title), out)
    except OSError as exc:
        raise fail([f"{out}: cannot write the figure: {exc.strerror or exc}"]) from None
    err.print(f"wrote {out}", markup=False)


def _check_plot(out: Path) -> None:
    """Refuse a ``--plot`` file of a format the figure is not drawn in, before simulating."""
    if out.suffix.lower() not in PLOT_SUFFIXES:
        raise fail([f"--plot {out}: use a {', '.join(PLOT_SUFFIXES)} file name"])
