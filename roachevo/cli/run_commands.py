"""``roachevo run``, ``roachevo resume`` and ``roachevo show``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from roachevo.cli.console import err, fail, print_json
from roachevo.cli.spec_commands import JsonOption, SetOption, print_warnings
from roachevo.spec.loader import load_spec
from roachevo.spec.study import parse_seeds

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
    seeds: Annotated[
        str | None,
        typer.Option(
            "--seeds",
            help="Several seeds, e.g. 0-4 or 0,3,7: sibling runs NAME-s0, NAME-s3, ...",
            metavar="LIST",
        ),
    ] = None,
    json_: JsonOption = False,
) -> None:
    """Run an experiment: generations of the optimiser, stored in RUNS_DIR/NAME."""
    overrides = list(set_ or [])
    if name is not None:
        overrides.append(f"name={name}")
    if seeds is not None:
        if seed is not None:
            raise fail(["--seed and --seeds: give one of them"])
        _run_study(spec_path, overrides, seeds, runs_dir, workers, json_)
        return
    if seed is not None:
        overrides.append(f"seed={seed}")
    loaded = load_spec(spec_path, overrides=overrides)
    from roachevo.backends.pool import prestart_for

    target = runs_dir or Path(loaded.spec.output.runs_dir)
    if not (target / loaded.spec.name).exists():  # else the run is refused: no workers needed
        prestart_for(loaded.spec, workers)  # the workers start while the run is prepared
    from roachevo.runs.runner import start_run

    print_warnings(loaded)
    outcome = _with_display(
        lambda display: start_run(loaded, target, workers, display, sys.argv),
        loaded.spec.name,
        json_,
    )
    _report(outcome, json_)


def _run_study(
    spec_path: Path,
    overrides: list[str],
    seeds_text: str,
    runs_dir: Path | None,
    workers: int | None,
    json_: bool,
) -> None:
    try:
        seeds = parse_seeds(seeds_text, "--seeds")
    except ValueError as exc:  # parse_seeds' one way to say the text is not a list of seeds
        raise fail([str(exc)]) from None
    base = load_spec(spec_path, overrides=overrides).spec.name
    studies = [
        load_spec(spec_path, overrides=[*overrides, f"seed={k}", f"name={base}-s{k}"])
        for k in seeds
    ]
    from roachevo.backends.pool import prestart_for

    prestart_for(studies[0].spec, workers)  # the workers start while the runs are prepared
    from roachevo.cli.progress import ProgressDisplay
    from roachevo.report.summary import run_summary
    from roachevo.runs.runner import start_study

    target = runs_dir or Path(studies[0].spec.output.runs_dir)
    outcomes = _with_display(
        lambda _: start_study(
            studies, target, workers, lambda n: ProgressDisplay(n, not json_), sys.argv
        ),
        base,
        json_,
    )
    summaries = [run_summary(o.run) for o in outcomes]
    if json_:
        print_json(summaries)
    for outcome, summary in zip(outcomes, summaries, strict=True):
        best = (summary["best"] or {}).get("objective")
        shown = "failed" if best is None else f"{best:.4g}"
        err.print(f"{outcome.run.path}: {outcome.message}, best objective {shown}", markup=False)
    if outcomes[-1].status == "interrupted":
        err.print(outcomes[-1].message, markup=False)
        err.print("rerun the same command to continue the remaining seeds", markup=False)
        raise typer.Exit(outcomes[-1].exit_code)
    err.print(f"compare them with: roachevo compare '{target}/{base}-s*'", markup=False)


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
    from roachevo.runs.runner import resume_run

    outcome = _with_display(
        lambda display: resume_run(run_dir, generations, workers, display), run_dir.name, json_
    )
    _report(outcome, json_)


def show(
    run_dir: Annotated[Path, typer.Argument(metavar="RUN_DIR", help="A run directory.")],
    json_: JsonOption = False,
) -> None:
    """Status, generations done, best design and metrics of a run (safe while it runs)."""
    from roachevo.report.summary import run_summary
    from roachevo.store import RunDir

    summary = run_summary(RunDir.open(run_dir))
    if json_:
        print_json(summary)
    else:
        _print_summary(summary)


def _with_display(action: Any, name: str, json_: bool) -> Any:
    """Run ``action(display)`` with a progress display (the project's errors are told by
    ``roachevo.cli.app``)."""
    from roachevo.cli.progress import ProgressDisplay

    return action(ProgressDisplay(name, enabled=not json_))


def _report(outcome: Any, json_: bool) -> None:
    from roachevo.report.summary import run_summary

    summary = run_summary(outcome.run)
    if json_:
        print_json(summary)
    else:
        _print_summary(summary)
    err.print(outcome.message, markup=False)
    if outcome.status == "interrupted":
        raise typer.Exit(outcome.exit_code)


def _print_summary(summary: dict[str, Any]) -> None:
    from roachevo.design.gene_table import REPORT_GENES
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
    validation = summary.get("validation")
    if validation is not None:
        rows = {
            "initial": summary["initial"],
            "search best": summary["search_best"],
            "validated best": summary["best"],
            "standard": summary["standard"],
        }
    designs = {label: (r or {}).get("design") for label, r in rows.items()}
    genes = summary.get("genes") or REPORT_GENES
    defaults = summary.get("gene_defaults")
    err.print(design_table(designs, "Designs (cf. report Table 5.1)", genes, defaults))
    position = summary.get("metrics_position", "com")
    title = (
        f"Metrics (search objective; metrics_version {summary.get('metrics_version')}, "
        f"position: {position})"
    )
    err.print(metrics_table(rows, title))
    if validation is not None:
        from roachevo.report.validation_table import validation_sentence, validation_table

        err.print(validation_table(validation))
        err.print(validation_sentence(validation), markup=False)
    from roachevo.report.front_table import print_front

    print_front(err, summary)
    atlas = summary.get("atlas")
    if atlas is not None:
        from roachevo.report.atlas_records import atlas_sentence, atlas_table

        err.print(atlas_table(atlas))
        err.print(atlas_sentence(atlas), markup=False)
