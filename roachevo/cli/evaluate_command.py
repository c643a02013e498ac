"""``roachevo evaluate``: score one design on a spec's scenario and print the metrics."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table

from roachevo.cli.console import err, fail, print_json
from roachevo.cli.spec_commands import JsonOption, SetOption
from roachevo.spec.errors import SpecError
from roachevo.spec.loader import load_spec

SOURCES = {
    "deviation": "Eq. 3.1",
    "normalized_deviation": "Eq. 3.3",
    "cost_of_transport": "Eq. 3.2",
    "cross_track_error": "mean |y|",
    "progress": "-(s_T - s_0)",
    "distance": "s_T - s_0",
    "energy": "Eq. 3.2 numerator",
}


def evaluate(
    spec_path: Annotated[Path, typer.Argument(metavar="SPEC", help="The scenario's spec file.")],
    design: Annotated[
        str,
        typer.Option(
            "--design",
            help="standard | initial | random | a design YAML file | a run directory (its best).",
            metavar="D",
        ),
    ] = "standard",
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
    """Simulate one design on a spec's scenario; print its metrics, objective and margins."""
    try:
        spec = load_spec(spec_path, overrides=set_ or []).spec
        chosen = _design(spec, design)
    except SpecError as exc:
        raise fail([f"{exc.source}: {p}" for p in exc.problems]) from None
    from roachevo.seeding import STANDALONE, derive_seed
    from roachevo.sim.episode import Scenario
    from roachevo.sim.evaluate import evaluate_design

    n = episodes or spec.evaluation.episodes
    seeds = [derive_seed(spec.seed, STANDALONE, i) for i in range(n)]
    scenario = Scenario.from_spec(spec)
    result = evaluate_design(scenario, chosen, seeds, keep_recordings=plot is not None)
    columns = {design if len(design) < 24 else "design": result.as_dict()}
    if compare_standard:
        from roachevo.design.io import design_from_source

        reference = evaluate_design(scenario, design_from_source(spec, "standard"), seeds)
        columns["standard"] = reference.as_dict()
    if plot is not None:
        _plot(scenario, result, plot, f"{spec.name}: {design} design")
    if json_:
        data = result.as_dict()
        if compare_standard:
            data["standard"] = columns["standard"]
        print_json(data)
    else:
        err.print(_table(columns, f"{spec.name}: {n} episode(s) each, same seeds"))
    if result.failure:
        err.print(f"evaluation failed: {result.failure}", markup=False)
        raise typer.Exit(1)


def _design(spec: Any, source: str) -> Any:
    """A named design, a design file, or a run directory's best design."""
    if Path(source).is_dir():
        from roachevo.report.summary import design_from_run
        from roachevo.store import StoreError

        try:
            return design_from_run(source)
        except StoreError as exc:
            raise fail([str(exc)]) from None
    from roachevo.design.io import design_from_source

    return design_from_source(spec, source)


def _num(value: Any, digits: int = 5) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "failed"
    return f"{value:.{digits}g}" if isinstance(value, float) else str(value)


def _table(columns: dict[str, dict[str, Any]], title: str) -> Table:
    table = Table(title=title, show_header=True, header_style="bold")
    table.add_column("quantity")
    for label in columns:
        table.add_column(label, justify="right")
    table.add_column("unit")
    table.add_column("source")
    units = {"height": "m", "width": "m", "mass": "kg", "spring_constant": "N m/rad"}
    data = list(columns.values())
    for name in data[0]["design"]:
        values = [_num(d["design"][name], 4) for d in data]
        table.add_row(f"design.{name}", *values, units.get(name, ""), "design")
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
    except (OSError, ValueError) as exc:
        raise fail([f"{out}: cannot write the figure: {exc}"]) from None
    err.print(f"wrote {out}", markup=False)
