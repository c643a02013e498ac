"""``roachevo run``, ``roachevo resume`` and ``roachevo show``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from roachevo.cli.console import err, fail, print_json
from roachevo.cli.spec_commands import JsonOption, SetOption
from roachevo.spec.errors import SpecError
from roachevo.spec.loader import load_spec

WorkersOption = Annotated[
    int | None,
    typer.Option("--workers", min=1, help="Worker processes (results do not depend on it)."),
]


def run(
    spec_path: Annotated[Path, typer.Argument(metavar="SPEC", help="The experiment's spec file.")],
    name: Annotated[
        str | None, typer.Option("--name", help="Run name (default: the spec's).")
    ] = None,
    runs_dir: Annotated[
        Path | None, typer.Option("--runs-dir", help="Directory of runs (default: the spec's).")
    ] = None,
    set_: SetOption = None,
    workers: WorkersOption = None,
    seed: Annotated[
        int | None, typer.Option("--seed", help="Run seed (default: the spec's).")
    ] = None,
    json_: JsonOption = False,
) -> None:
    """Run an experiment: generations of the optimiser, stored in RUNS_DIR/NAME."""
    overrides = list(set_ or [])
    if name is not None:
        overrides.append(f"name={name}")
    if seed is not None:
        overrides.append(f"seed={seed}")
    try:
        loaded = load_spec(spec_path, overrides=overrides)
    except SpecError as exc:
        raise fail([f"{exc.source}: {p}" for p in exc.problems]) from None
    from roachevo.cli.runner import start_run

    target = runs_dir or Path(loaded.spec.output.runs_dir)
    outcome = _guarded(
        lambda display: start_run(loaded, target, workers, display, sys.argv),
        loaded.spec.name,
        json_,
    )
    _report(outcome, json_)


def resume(
    run_dir: Annotated[Path, typer.Argument(metavar="RUN_DIR", help="A run directory.")],
    generations: Annotated[
        int | None,
        typer.Option("--generations", min=1, help="Total generations (extends a finished run)."),
    ] = None,
    workers: WorkersOption = None,
    json_: JsonOption = False,
) -> None:
    """Continue an interrupted run from its last checkpoint, or extend a finished one."""
    from roachevo.cli.runner import resume_run

    outcome = _guarded(
        lambda display: resume_run(run_dir, generations, workers, display), run_dir.name, json_
    )
    _report(outcome, json_)


def show(
    run_dir: Annotated[Path, typer.Argument(metavar="RUN_DIR", help="A run directory.")],
    json_: JsonOption = False,
) -> None:
    """Status, generations done, best design and metrics of a run (safe while it runs)."""
    from roachevo.report.summary import run_summary
    from roachevo.store import RunDir, StoreError

    try:
        summary = run_summary(RunDir.open(run_dir))
    except StoreError as exc:
        raise fail([str(exc)]) from None
    if json_:
        print_json(summary)
    else:
        _print_summary(summary)


def _guarded(action: Any, name: str, json_: bool) -> Any:
    """Run ``action(display)``; store and input problems become one-line errors."""
    from roachevo.cli.progress import ProgressDisplay
    from roachevo.store import StoreError

    try:
        return action(ProgressDisplay(name, enabled=not json_))
    except StoreError as exc:
        raise fail([str(exc)]) from None
    except SpecError as exc:
        raise fail([f"{exc.source}: {p}" for p in exc.problems]) from None
    except (ValueError, RuntimeError) as exc:
        raise fail([f"error: {exc}"], code=1) from None


def _report(outcome: Any, json_: bool) -> None:
    from roachevo.report.summary import run_summary

    summary = run_summary(outcome.run)
    if json_:
        print_json(summary)
    else:
        _print_summary(summary)
    err.print(outcome.message, markup=False)
    if outcome.status == "interrupted":
        raise typer.Exit(130)


def _print_summary(summary: dict[str, Any]) -> None:
    from roachevo.report.tables import design_table, metrics_table

    err.print(
        f"{summary['run_dir']}: {summary['status']}, {summary['generations_done']}/"
        f"{summary['generations_planned']} generations, {summary['evaluations']} evaluations "
        f"({summary['failures']} failed), {summary['wall_time']:.1f} s",
        markup=False,
    )
    rows = {
        "initial": summary["initial"],
        "final (best)": summary["best"],
        "standard": summary["standard"],
    }
    designs = {label: (r or {}).get("design") for label, r in rows.items()}
    err.print(design_table(designs, "Designs (cf. report Table 5.1)"))
    err.print(metrics_table(rows, "Metrics"))
