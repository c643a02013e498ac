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

UNITS = {
    "deviation": "m",
    "normalized_deviation": "-",
    "cost_of_transport": "-",
    "cross_track_error": "m",
    "progress": "m",
    "distance": "m",
    "energy": "J",
}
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
            "--design", help="standard | initial | random | a design YAML file.", metavar="D"
        ),
    ] = "standard",
    episodes: Annotated[
        int | None, typer.Option("--episodes", min=1, help="Episodes (default: the spec's).")
    ] = None,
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
        from roachevo.design.io import design_from_source

        chosen = design_from_source(spec, design)
    except SpecError as exc:
        raise fail([f"{exc.source}: {p}" for p in exc.problems]) from None
    from roachevo.seeding import STANDALONE, derive_seed
    from roachevo.sim.episode import Scenario
    from roachevo.sim.evaluate import evaluate_design

    n = episodes or spec.evaluation.episodes
    seeds = [derive_seed(spec.seed, STANDALONE, i) for i in range(n)]
    scenario = Scenario.from_spec(spec)
    result = evaluate_design(scenario, chosen, seeds, keep_recordings=plot is not None)
    if plot is not None:
        _plot(scenario, result, plot, f"{spec.name}: {design} design")
    if json_:
        print_json(result.as_dict())
    else:
        err.print(_table(result.as_dict(), f"{spec.name}: {design} design, {n} episode(s)"))
    if result.failure:
        err.print(f"evaluation failed: {result.failure}", markup=False)
        raise typer.Exit(1)


def _table(data: dict[str, Any], title: str) -> Table:
    table = Table(title=title, show_header=True, header_style="bold")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    table.add_column("unit")
    table.add_column("source")
    units = {"height": "m", "width": "m", "mass": "kg", "spring_constant": "N m/rad"}
    for name, value in data["design"].items():
        shown = f"{value:.4g}" if isinstance(value, float) else str(value)
        table.add_row(f"design.{name}", shown, units.get(name, ""), "design")
    c = data["constraints"]
    table.add_row(
        "leg volume ratio", f"{c['volume_ratio']:.4f}", "-", f"margin {c['volume_margin']:+.4f}"
    )
    table.add_row(
        "leg mass ratio", f"{c['mass_ratio']:.4f}", "-", f"margin {c['mass_margin']:+.4f}"
    )
    table.add_row("feasible", str(data["feasible"]), "", "constraints")
    for name, value in data["metrics"].items():
        table.add_row(name, f"{value:.5g}", UNITS[name], SOURCES[name])
    objective = data["objective"]
    shown = "failed" if objective is None or not math.isfinite(objective) else f"{objective:.5g}"
    table.add_row("objective", shown, "-", "weighted sum (spec objective)", style="bold")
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
