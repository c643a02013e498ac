"""``roachevo study``: every run of a study file on one worker pool, then its report."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from roachevo.cli.console import err, fail, print_json
from roachevo.cli.run_commands import WorkersOption
from roachevo.cli.spec_commands import JsonOption


def study(
    study_path: Annotated[
        Path, typer.Argument(metavar="STUDY", help="The study file (see examples/study-*.yaml).")
    ],
    dry_run: Annotated[
        bool,
        typer.Option("--dry-run", help="List the runs and estimate their cost; run nothing."),
    ] = False,
    transfers: Annotated[
        bool,
        typer.Option(
            "--transfers",
            help="Evaluate the transfers for the runs finished so far (each group's finished "
            "seeds; those evaluated before are kept) and print them; run nothing else. The "
            "study may be running meanwhile.",
        ),
    ] = False,
    workers: WorkersOption = None,
    json_: JsonOption = False,
) -> None:
    """Run a study: a grid of runs over base specs, one worker pool, finished runs skipped and
    interrupted ones resumed; then its transfers and report (OUTPUT/NAME/report).
    --transfers gives the transfers of an unfinished study's finished runs."""
    from roachevo.spec.study import load_study

    loaded = load_study(study_path)
    from roachevo.runs import study as studies

    planned = studies.plan(loaded)
    problems = studies.conflicts(planned)
    if problems:
        raise fail([*problems, "rename the study, or move those runs away"])
    if dry_run and transfers:
        raise fail(["--dry-run and --transfers: choose one"])
    if dry_run:
        _dry_run(loaded, planned, workers, json_)
    elif transfers:
        _transfers(loaded, workers, json_)
    else:
        _run(loaded, planned, workers, json_)


def _transfers(loaded: Any, workers: int | None, json_: bool) -> None:
    """The transfers of the runs finished so far, evaluated where they are not yet."""
    from roachevo.cli.compare_command import transfer_table
    from roachevo.report.study_report import PARTIAL_TRANSFER_FILE
    from roachevo.runs import study as studies

    if not loaded.study.transfer:
        raise fail([f"{loaded.source}: the study has no transfer"])

    def told(what: str) -> None:
        err.print(f"evaluating {what}", markup=False)

    entries = studies.transfers_so_far(loaded, workers, None if json_ else told)
    path = studies.study_dir(loaded) / PARTIAL_TRANSFER_FILE
    if json_:
        print_json({"transfers": entries, "file": str(path)})
        return
    if entries:
        err.print(transfer_table(entries, partial=True))
    else:
        err.print("no run of a transfer's train scenario has finished yet", markup=False)
    if path.exists():
        shown = "roachevo compare shows them until transfer.json exists"
        err.print(f"kept in {path}; {shown}", markup=False)


def _workers(loaded: Any, workers: int | None) -> int:
    from roachevo.backends.pool import default_workers

    spec = loaded.runs[0].loaded.spec
    return workers or spec.evaluation.workers or default_workers()


def _dry_run(loaded: Any, planned: list[Any], workers: int | None, json_: bool) -> None:
    from rich.table import Table

    from roachevo.runs import study as studies
    from roachevo.runs.study_power import study_power

    n = _workers(loaded, workers)
    bare = studies.measure_costs(loaded)
    observed = studies.observed_costs(planned)
    rows = [_plan_row(p, observed, bare, n) for p in planned]
    total = studies.estimate(planned, observed, bare, n)
    rough = any(p.remaining and p.run.scenario not in observed for p in planned)
    data = {
        "study": loaded.study.name,
        "directory": str(studies.study_dir(loaded)),
        "workers": n,
        "runs": rows,
        "episodes_to_run": sum(p.remaining for p in planned),
        "estimate_s": round(total, 1),
        "estimate_is_rough": rough,
        "bare_episode_s": {k: round(v, 5) for k, v in bare.items()},
        "observed_episode_s": {k: round(v, 5) for k, v in observed.items()},
        "transfers": [t.model_dump() for t in loaded.study.transfer],
        "power": study_power(loaded, planned),
    }
    if json_:
        print_json(data)
        return
    table = Table(title=f"study {loaded.study.name}: {len(planned)} runs -> {data['directory']}")
    columns = ("run", "scenario", "optimiser", "levels", "seed", "state", "episodes")
    for column in (*columns, "estimate [h]"):
        table.add_column(column, justify="right" if column in ("seed", "episodes") else "left")
    for row in rows:
        table.add_row(
            row["name"],
            row["scenario"],
            row["optimiser"],
            ", ".join(row["levels"].values()),
            str(row["seed"]),
            row["state"],
            f"{row['episodes_to_run']:,}",
            f"{row['estimate_s'] / 3600:.2f}",
        )
    err.print(table)
    source = (
        "rough: the standard leg's episodes measured now, divided by the workers; a run's "
        "designs flip, fail or cost more, and the optimiser and hand-offs add; the study's "
        "finished runs replace it"
        if rough
        else "from this study's finished runs"
    )
    err.print(
        f"{data['episodes_to_run']:,} episodes to run on {n} workers: about "
        f"{total / 3600:.1f} h ({source}); bare episode cost [s]: "
        + ", ".join(f"{k} {v * 1000:.1f} ms" for k, v in bare.items()),
        markup=False,
    )
    for t in loaded.study.transfer:
        err.print(f"then: final designs of {t.train} re-evaluated on {t.test}", markup=False)
    for line in power_lines(data["power"]):
        err.print(line, markup=False)


def power_lines(power: dict[str, Any]) -> list[str]:
    """``roachevo study --dry-run``'s power statement, one line per scenario (and its
    validation); the rule first."""
    lines = [f"power (what the report's tests can show; rule: {power['rule']}):"]
    for s in power["scenarios"]:
        lines.append(f"  {s['scenario']}: {_comparisons(s)}; {_detectable(s)}")
        lines.append(f"  {s['scenario']} held-out validation: {_validation(s['validation'])}")
    t = power["transfers"]
    if t:
        row = {
            "comparisons": t["rows"], "seeds": t["seeds"], "groups": [None, None],
            "design": "paired by seed", "min_p_adjusted": t["min_p_adjusted"],
            "can_reach_alpha": t["can_reach_alpha"], "seeds_needed": t["seeds_needed"],
            "detectable_per_sd": t["detectable_per_sd"], "detectable": t["detectable"],
            "detectable_share": None, "sd": t["sd"], "sd_from": "the transfers evaluated so far",
        }  # fmt: skip
        episodes = {
            "episodes": t["episodes"], "top_k": t["designs_per_family"],
            "detectable_per_sd": t["episode_detectable_per_sd"],
            "detectable": t["episode_detectable"], "sd": t["episode_sd"],
            "sd_from": "the transfers evaluated so far",
            "note": None if t["episodes"] >= 2 else "one deterministic episode: nothing tested",
        }  # fmt: skip
        text = _comparisons(row, "row").replace("2 groups, ", "", 1)
        lines.append(f"  transfers (rows: a group on a transfer, designs vs the standard): {text}")
        lines.append(f"  transfers: {_detectable(row, 'a transfer has two finished seeds')}")
        lines.append(
            f"  transfers' episodes (Holm over a group's designs): {_validation(episodes)}"
        )
    return lines


def _comparisons(s: dict[str, Any], unit: str = "pair") -> str:
    m, n = s["comparisons"], s["seeds"]
    if not m:
        return f"{len(s['groups'])} group, nothing to compare"
    head = f"{len(s['groups'])} groups, {m} comparison(s), {s['design']}, {n} seeds"
    least = s["min_p_adjusted"]
    if s["can_reach_alpha"]:
        return f"{head}: the smallest Holm-adjusted p is {least:.3g}, below 0.05"
    needed = f" ({s['seeds_needed']} seeds would be needed)" if s["seeds_needed"] else ""
    return (
        f"{head}: the smallest Holm-adjusted p is {least:.3g}, not below 0.05, so every {unit} "
        f"will say 'too few seeds to tell', whatever the runs find{needed}"
    )


def _detectable(s: dict[str, Any], until: str = "two groups share two finished seeds") -> str:
    per_sd = s["detectable_per_sd"]
    if per_sd is None:
        return "no detectable difference with fewer than 2 seeds"
    formula = f"{per_sd:.3g} s_d"
    if s["detectable"] is None:
        return (
            f"smallest difference detectable at 80 % power = {formula} (s_d, the standard "
            f"deviation of the per-seed differences, is unknown until {until})"
        )
    share = (
        f", {100 * s['detectable_share']:.2g} % of the objective" if s["detectable_share"] else ""
    )
    return (
        f"smallest difference detectable at 80 % power = {formula} = {s['detectable']:.3g}"
        f"{share} (s_d {s['sd']:.3g} from {s['sd_from']})"
    )


def _validation(v: dict[str, Any]) -> str:
    if v.get("note"):
        return v["note"]
    head = f"{v['episodes']} paired episodes per design, Holm over {v['top_k']} designs"
    formula = f"{v['detectable_per_sd']:.3g} s_e"
    if v["detectable"] is None:
        return (
            f"{head}: smallest difference detectable at 80 % power = {formula} (s_e, the "
            "standard deviation of the episode differences, is unknown until a run finishes)"
        )
    return (
        f"{head}: smallest difference detectable at 80 % power = {formula} = "
        f"{v['detectable']:.3g} (s_e {v['sd']:.3g} from {v['sd_from']})"
    )


def _plan_row(p: Any, observed: dict[str, float], bare: dict[str, float], n: int) -> dict[str, Any]:
    from roachevo.runs import study as studies

    return {
        "name": p.run.name,
        "group": p.run.group,
        "scenario": p.run.scenario,
        "levels": dict(p.run.levels),
        "optimiser": p.run.loaded.spec.optimiser.kind,
        "seed": p.run.seed,
        "state": p.state if p.state != "resume" else f"resume at gen {p.done}",
        "episodes": p.episodes,
        "episodes_to_run": p.remaining,
        "estimate_s": round(studies.estimate([p], observed, bare, n), 1),
        "path": str(p.path),
    }


def _run(loaded: Any, planned: list[Any], workers: int | None, json_: bool) -> None:
    from roachevo.backends.pool import prestart_for
    from roachevo.cli.study_progress import StudyDisplay
    from roachevo.runs import study as studies

    studies.check_status(loaded)
    first = next((p for p in planned if p.state != "finished"), None)
    if first is not None:
        prestart_for(first.run.loaded.spec, workers)  # workers start while costs are measured
    costs = studies.measure_costs(loaded) if first is not None else {}
    display = StudyDisplay(loaded.study.name, costs, enabled=not json_)
    try:
        outcome = studies.run_study(loaded, workers, display, sys.argv)
    finally:
        display.close()
    root = studies.study_dir(loaded)
    if outcome.status != "finished":
        last = outcome.outcomes[-1]
        err.print(last.message, markup=False)
        err.print(f"rerun to continue: roachevo study {study_path_text(loaded)}", markup=False)
        raise typer.Exit(outcome.exit_code)
    from roachevo.cli.compare_command import print_study_report
    from roachevo.report.study_report import write_study_report

    report = write_study_report(root)
    print_study_report(report, show=False)
    if json_:
        print_json(report.summary)
    err.print(
        f"study {loaded.study.name}: {len(outcome.outcomes)} runs finished; report in "
        f"{root / 'report'} (again: roachevo compare {root})",
        markup=False,
    )


def study_path_text(loaded: Any) -> str:
    import shlex

    return shlex.quote(loaded.source)
