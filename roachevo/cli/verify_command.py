"""``roachevo verify``: (re)do a finished run's held-out validation."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from roachevo.cli.console import err, print_json
from roachevo.cli.run_commands import WorkersOption
from roachevo.cli.spec_commands import JsonOption, SetOption


def verify(
    run_dir: Annotated[Path, typer.Argument(metavar="RUN_DIR", help="A run directory.")],
    episodes: Annotated[
        int | None,
        typer.Option("--episodes", min=1, help="Held-out episodes per design (default: spec's)."),
    ] = None,
    top_k: Annotated[
        int | None,
        typer.Option("--top-k", min=1, help="Distinct best search designs (default: spec's)."),
    ] = None,
    workers: WorkersOption = None,
    set_: SetOption = None,
    json_: JsonOption = False,
) -> None:
    """Validate a run's best designs and the standard leg on held-out episodes (paired).

    With --set (robot.*, episode.*, contact.*, terrain.friction) the picks and the standard leg are
    validated under the run's model and under the changed one, on the same episodes, and
    each verdict is said to hold or change; validation.json is left as it is."""
    if set_:
        _check_model(run_dir, set_, episodes, top_k, workers, json_)
        return
    from roachevo.report.summary import validation_summary
    from roachevo.report.validation_table import validation_sentence, validation_table
    from roachevo.runs.held_out import verify_run

    try:
        result = verify_run(run_dir, episodes, top_k, workers)
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM or SIGHUP
        from roachevo.runs import signals

        err.print(f"interrupted ({signals.cause(exc)}); validation.json is unchanged", markup=False)
        raise typer.Exit(signals.exit_code(exc)) from None
    if json_:
        print_json(validation_summary(result))
        return
    err.print(validation_table(result))
    err.print(validation_sentence(result), markup=False)


def _check_model(
    run_dir: Path,
    overrides: list[str],
    episodes: int | None,
    top_k: int | None,
    workers: int | None,
    json_: bool,
) -> None:
    from roachevo.report.validation_table import model_check_table
    from roachevo.runs.model_check import check_model

    result = check_model(run_dir, overrides, episodes, top_k, workers)
    if json_:
        print_json({k: v for k, v in result.items() if k not in ("run", "variant")})
        return
    err.print(model_check_table(result))
    held = sum(d["holds"] for d in result["designs"])
    err.print(
        f"{held} of {len(result['designs'])} verdict(s) hold under {' '.join(overrides)} "
        f"({result['episodes']} paired held-out episodes per model); written to "
        f"{result['path']}",
        markup=False,
    )
