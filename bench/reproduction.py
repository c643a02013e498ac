"""Publish the report-grid study: docs/reproduction.md, docs/reproduction.json, figures.

    python bench/reproduction.py                       # examples/study-report.yaml's study
    python bench/reproduction.py STUDY.yaml --out docs --workers 2

Reads the **finished** runs of the study only (a study still running is published as partial,
with the number of finished seeds in every table). Every number comes from the run
directories and from evaluations made here:

- search results, Table 5.1/5.3-style designs and ranges, learning curves: the runs' stores
  (``roachevo.report.compare``), the curves drawn by ``roachevo.report.curves``;
- transfers and held-out validation: ``roachevo.runs.study.transfers_so_far``, what
  ``roachevo study STUDY --transfers`` gives: the transfers of the finished runs of each group,
  kept in ``STUDY_DIR/partial-transfers.json``; a group whose runs all finished takes its
  entry from the study's own ``transfer.json``;
- the report's numbers: ``docs/data/report-numbers.json`` (quoted verbatim from the report).

The claims' verdicts follow fixed rules, printed beside each verdict in the document.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import sys
from pathlib import Path
from typing import Any

from reproduction_claims import (
    METHODS,
    adjust_page,
    claim_tests,
    claims,
    counts_of,
    eq33_pair,
    majority,
    method_pairs,
)
from reproduction_doc import PARAMETERS, SCENARIOS, write_document

from roachevo import stats
from roachevo.design.gene_table import REPORT_GENES, gene_ranges
from roachevo.report.compare import group_summary, load_run
from roachevo.report.compare_records import Group
from roachevo.report.curves import curve_records, render_learning_curves
from roachevo.runs import study as studies
from roachevo.spec.study import LoadedStudy, load_study

ROOT = Path(__file__).resolve().parents[1]

EQ33 = "flat-straight-eq3_3-actor_critic"  # the group of the Eq. 3.3 variant (Fig. 5.6)


# -- reading ---------------------------------------------------------------------------------


def finished_groups(loaded: LoadedStudy) -> dict[str, list[Any]]:
    """Group name -> the finished planned runs of that group, in seed order."""
    out: dict[str, list[Any]] = {}
    for p in studies.plan(loaded):
        out.setdefault(p.run.group, [])
        if p.state == "finished":
            out[p.run.group].append(p)
    return out


def group_of(label: str, planned: list[Any]) -> Group | None:
    runs = tuple(load_run(p.path) for p in planned)
    return Group(label, label, runs) if runs else None


# -- numbers -----------------------------------------------------------------------------------


GENES = {  # the page's row keys (reproduction_doc.PARAMETERS) -> the package's gene names
    "height": "front.tip_height",
    "width": "front.tip_width",
    "mass": "front.tip_mass",
    "spring_constant": "front.spring_constant",
    "joints": "front.joints",
}


def ranges(designs: list[dict[str, Any]]) -> dict[str, Any]:
    """Table 5.3 of ``designs`` as ``roachevo compare`` makes it (``gene_ranges``: a gene
    without effect, such as a rigid tip's spring, is left out), under the page's labels."""
    table = gene_ranges(designs, REPORT_GENES)
    out: dict[str, Any] = {}
    for label, key in PARAMETERS.items():
        cell = table[GENES[key]]
        out[label] = None if cell["min"] is None else [float(cell["min"]), float(cell["max"])]
    for shape in ("sphere", "cube", "cylinder"):
        out[f"Primitive Shapes - {shape.capitalize()}"] = table["primitives"].get(shape, 0)
    return out


def held_out(entries: list[dict], test: str) -> dict[str, dict[str, Any]]:
    """Group -> its held-out transfer entry on ``test``."""
    return {e["group"]: e for e in entries if e["test"] == test}


def scenario_numbers(
    scenario: str, groups: dict[str, list[Any]], entries: list[dict]
) -> dict[str, Any]:
    """Everything the document shows of one scenario."""
    data: dict[str, Any] = {"methods": {}, "pairs": {"search": [], "held_out": []}}
    robust = held_out(entries, f"robust-{scenario}")
    records = {}
    for method in METHODS:
        label = f"{scenario}-{method}"
        group = group_of(label, groups.get(label, []))
        if group is None:
            continue
        summary = group_summary(group)
        records[method] = group
        designs = [r.best["design"] for r in group.runs if r.best is not None]
        entry = robust.get(label)
        data["methods"][method] = {
            "seeds": [r.seed for r in group.runs],
            "search_objective": [r.final_objective for r in group.runs],
            "standard_objective": group.runs[0].standard_objective,
            "initial_design": _role_row(group.runs[0].path, "initial", "design"),
            "first_trial": next(
                ((r.best or {}).get("design") for r in group.runs if r.seed == 0), None
            ),
            "ranges": ranges(designs),
            "designs": designs,
            "metrics": summary["metrics"],
            "wall_time_s": [r.wall_time for r in group.runs],
            "standard_metrics": _role_row(group.runs[0].path, "standard", "metrics"),
            "held_out": None if entry is None else _held_out_numbers(entry),
            "cross_track": _cross_track(group),
        }
    data["pairs"] = method_pairs(data["methods"])
    data["explored"] = {m: explored(g) for m, g in records.items()}
    curves = curve_records({METHODS[m]: [r.curve for r in g.runs] for m, g in records.items()})
    data["curves"] = [
        _held_out_marker(c, data["methods"][m]) for c, m in zip(curves, records, strict=True)
    ]
    return data


def _held_out_marker(record: Any, method: dict[str, Any]) -> Any:
    """The curve with its end marker at the median held-out objective (the runs' own
    validation repeats their one deterministic episode, which says nothing new)."""
    h = method["held_out"]
    values = h["objective"] if h else []
    return dataclasses.replace(
        record,
        validated=statistics.median(values) if values else None,
        validated_runs=len(values),
    )


def explored(group: Group) -> dict[str, dict[str, dict[str, Any]]]:
    """What the searches of ``group`` tried, pooled over its runs: per tip primitive and per
    joint count, the search evaluations, how many failed (flipped, stalled, ...: no finite
    objective), and the best search objective [-] among them. A choice no final design made
    may have been tried and lost."""
    from roachevo.store import RunDir

    out: dict[str, dict[str, dict[str, Any]]] = {"primitive": {}, "joints": {}}
    for run in group.runs:
        with RunDir.open(run.path).database(readonly=True) as db:
            rows = db.evaluations(role="search")
        for row in rows:
            for key in out:
                cell = out[key].setdefault(
                    str(row.design[key]), {"evaluations": 0, "failed": 0, "best": None}
                )
                cell["evaluations"] += 1
                if row.failure or row.objective is None or not math.isfinite(row.objective):
                    cell["failed"] += 1
                elif cell["best"] is None or row.objective < cell["best"]:
                    cell["best"] = row.objective
    return {k: dict(sorted(v.items())) for k, v in out.items()}


def _cross_track(group: Group) -> dict[str, list[Any]]:
    """Per run, the cross-track error [m] (mean |y| from the path) of its initial design and
    of its final design on the search episode, the episode the report's path figures draw;
    where the initial design has none (it flipped the body over, say), why not."""
    rows = [_role_evaluation(r.path, "initial") for r in group.runs]
    initial = [dict(row.metrics).get("cross_track_error") if row else None for row in rows]
    final = [((r.best or {}).get("metrics") or {}).get("cross_track_error") for r in group.runs]
    failure = [row.failure if row else "no initial evaluation" for row in rows]
    return {"initial": initial, "final": final, "initial_failure": failure}


def paths_figure(name: str, groups: dict[str, list[Any]], out: Path) -> dict[str, Any] | None:
    """The report's Figs. 5.3/5.9/5.14/5.19: the ideal path and the torso's path with the
    initial design and with actor-critic's final design, seed 0's search episode replayed."""
    from roachevo.design.record import Design
    from roachevo.report.summary import run_best_row
    from roachevo.report.trajectory import plot_trajectories, trajectory_records
    from roachevo.sim.episode import run_episode
    from roachevo.sim.scenario import Scenario
    from roachevo.store import RunDir

    planned = groups.get(f"{name}-actor_critic", [])
    if not planned:
        return None
    run = RunDir.open(planned[0].path)
    spec = run.loaded_spec().spec
    scenario = Scenario.from_spec(spec)
    initial = _role_evaluation(planned[0].path, "initial")
    with run.database(readonly=True) as db:
        best = run_best_row(run, db)
    tracks, shown = {}, {}
    for label, row in (("initial design", initial), ("final design (actor-critic)", best)):
        if row is None:
            continue
        result = run_episode(scenario, Design.from_dict(row.design), row.seeds[0], True)
        if result.recording is not None:
            tracks[label] = result.recording
            shown[label] = {k: row.metrics.get(k) for k in ("cross_track_error", "deviation")}
    if not tracks:
        return None
    plot_trajectories(trajectory_records(scenario, tracks, f"{name}: paths, seed {spec.seed}"), out)
    return {"seed": spec.seed, "image": f"img/{out.name}", "designs": shown}


def _role_row(path: str, role: str, field: str) -> dict[str, Any] | None:
    """``field`` of a run's first evaluation of ``role`` (initial, standard)."""
    row = _role_evaluation(path, role)
    return dict(getattr(row, field)) if row is not None else None


def _role_evaluation(path: str, role: str) -> Any:
    from roachevo.store import RunDir

    with RunDir.open(path).database(readonly=True) as db:
        rows = db.evaluations(role=role)
    return rows[0] if rows else None


def _held_out_numbers(entry: dict[str, Any]) -> dict[str, Any]:
    rows = [r for r in entry["runs"] if r["objective"] is not None]
    return {
        "test": entry["test"],
        "episodes": entry["episodes"],
        "seeds": [r["seed"] for r in rows],
        "objective": [r["objective"] for r in rows],
        "minus_standard": [r["minus_standard"] for r in rows],
        "paired": [r["vs_standard"] for r in rows],
        "by_design": [(r["design"], r["objective"]) for r in rows],
        "metrics": [r["metrics"] for r in rows if r["metrics"]],
        "standard": entry["standard"]["objective"],
        "standard_ci": entry["standard"]["ci"],
        "beats_standard": sum(
            1
            for r in rows
            if r["vs_standard"] and r["vs_standard"]["ci"] and r["vs_standard"]["ci"][1] < 0
        ),
        "loses_to_standard": sum(
            1
            for r in rows
            if r["vs_standard"] and r["vs_standard"]["ci"] and r["vs_standard"]["ci"][0] > 0
        ),
    }


def eq33_numbers(groups: dict[str, list[Any]], entries: list[dict]) -> dict[str, Any] | None:
    """Actor-critic with Eq. 3.3 vs with Eq. 3.1 on flat-straight, both scored on the held-out
    Eq. 3.1 objective (0.025 CoT + deviation, from the held-out metrics means)."""
    robust = held_out(entries, "robust-flat-straight")
    group = group_of(EQ33, groups.get(EQ33, []))
    if group is None:
        return None
    out: dict[str, Any] = {
        "seeds": [r.seed for r in group.runs],
        "curves": curve_records({"Actor-Critic, Eq. 3.3": [r.curve for r in group.runs]}),
        "designs": [r.best["design"] for r in group.runs if r.best],
    }
    mine, theirs = robust.get(EQ33), robust.get("flat-straight-actor_critic")
    if mine and theirs:
        out["pair"] = eq33_pair(mine, theirs)
        other = [r["design"] for r in theirs["runs"] if r["design"]]
        choices = {
            name: (
                majority(counts_of(designs, "primitive")),
                majority(counts_of(designs, "joints")),
            )
            for name, designs in (("Eq. 3.3", out["designs"]), ("Eq. 3.1", other))
        }
        out["choices"] = {k: f"{v[0]}, {v[1]} joint(s)" for k, v in choices.items()}
        out["same_choices"] = (
            choices["Eq. 3.3"] == choices["Eq. 3.1"] and None not in choices["Eq. 3.3"]
        )
    return out


def standard_design() -> dict[str, Any]:
    """The standard leg's design (the report's scenarios share it), for the tip claims."""
    from roachevo.design.genome import design_from_tip
    from roachevo.spec.loader import load_spec

    spec = load_spec(ROOT / "examples" / "flat-straight.yaml").spec
    return design_from_tip(spec.robot.standard_tip).to_dict()


def atlas_section(old: dict[str, Any] | None) -> dict[str, Any] | None:
    """The atlas study's claim tests (``bench/atlas.py``, from ``docs/data/atlas.json`` when it
    exists, else the page's previous section), which answer the shape, joint and spring
    claims (``bench/reproduction_atlas.py``)."""
    path = ROOT / "docs" / "data" / "atlas.json"
    if not path.is_file():
        return old
    atlas = json.loads(path.read_text())
    return {"study": atlas["study"], "claims": atlas["claims"]}


def restate(numbers: dict[str, Any]) -> dict[str, Any]:
    """Every statistic and verdict of the page from its measured numbers, by this version's
    rules (the one path of a study's page and of ``--from-json``): the methods' pairs, paired
    by seed; Eq. 3.3 against Eq. 3.1 from the transfers; the claims' other tests; the three
    Holm families (``reproduction_claims.adjust_page``); Table 5.3 ranges; the claims."""
    for scenario in numbers["scenarios"].values():
        scenario["pairs"] = method_pairs(scenario["methods"])
        for method in scenario["methods"].values():
            method["ranges"] = ranges(method["designs"])
    eq = numbers.get("eq3_3")
    robust = held_out(numbers.get("transfers") or [], "robust-flat-straight")
    if eq and robust.get(EQ33) and robust.get("flat-straight-actor_critic"):
        eq["pair"] = eq33_pair(robust[EQ33], robust["flat-straight-actor_critic"])
    numbers.setdefault("standard_design", standard_design())
    atlas = atlas_section(numbers.get("atlas"))
    if atlas is not None:
        numbers["atlas"] = atlas
    numbers["claim_tests"] = claim_tests(numbers)
    adjust_page(numbers)
    numbers["claims"] = claims(numbers)
    return compact(stats.json_ready(numbers))


# -- figures -----------------------------------------------------------------------------------


def held_out_figure(numbers: dict[str, Any], out: Path) -> Path:
    """Each method's final designs on the held-out episodes minus the standard leg, per
    scenario: a dot per seed with its paired 95 % CI, 0 = the standard leg."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11.0, 3.6), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(SCENARIOS), sharey=True)
    for ax, name in zip(axes, SCENARIOS, strict=True):
        for i, (method, label) in enumerate(METHODS.items()):
            h = (numbers["scenarios"][name]["methods"].get(method) or {}).get("held_out")
            if not h:
                continue
            for j, (d, paired) in enumerate(zip(h["minus_standard"], h["paired"], strict=True)):
                x = i + (j - (len(h["seeds"]) - 1) / 2) * 0.08
                lo, hi = (paired or {}).get("ci") or (d, d)
                ax.errorbar(
                    [x],
                    [d],
                    yerr=[[d - lo], [hi - d]],
                    fmt="o",
                    color=f"C{i}",
                    ms=4,
                    capsize=2,
                    label=label if j == 0 else None,
                )
        ax.axhline(0.0, color="black", ls="--", lw=1)
        ax.set_xticks(
            range(len(METHODS)), ["REINFORCE", "actor-critic", "hill climb"], fontsize="small"
        )
        ax.set_title(name)
        ax.grid(True, axis="y", alpha=0.3)
    axes[0].set_ylabel("held-out objective minus standard [-]\n(below 0: better than standard)")
    fig.savefig(out)
    return out


def compact(value: Any) -> Any:
    """The numbers for ``reproduction.json``: floats to 6 significant digits, and without the
    held-out episode seeds (``derive_seed(run seed, VALIDATION, e)``, e = 0..31)."""
    if isinstance(value, float):
        return float(f"{value:.6g}")
    if isinstance(value, dict):
        return {k: compact(v) for k, v in value.items() if k != "seeds" or not _long(v)}
    if isinstance(value, list | tuple):
        return [compact(v) for v in value]
    return value


def _long(value: Any) -> bool:
    return isinstance(value, list) and len(value) > 8 and all(isinstance(v, int) for v in value)


def same_as(old: dict[str, Any], new: dict[str, Any]) -> str:
    """How many runs in both pages have the same final design and search objective (6
    significant digits): runs are deterministic, so a study made again (another session,
    another machine) must give the same ones."""

    def finals(numbers: dict[str, Any]) -> dict[tuple[str, str, int], Any]:
        out = {}
        for name, s in numbers.get("scenarios", {}).items():
            for method, m in s["methods"].items():
                for seed, design, objective in zip(
                    m["seeds"], m["designs"], m["search_objective"], strict=False
                ):
                    out[(name, method, seed)] = (design, objective)
        return out

    a, b = finals(old), finals(new)
    both = sorted(a.keys() & b.keys())
    differ = [k for k in both if a[k] != b[k]]
    text = "final designs and search objectives equal to the previous page's: "
    text += f"{len(both) - len(differ)} of the {len(both)} runs in both"
    return text + "".join(f"\n  differs: {'-'.join(map(str, k))}" for k in differ)


def rewrite(source: Path, out: Path) -> int:
    """The page and JSON again from the measured numbers in ``source``: every statistic and
    verdict by the rules of this version (:func:`restate`); the figures are left as they are
    (they draw numbers, not verdicts)."""
    numbers = json.loads(source.read_text())
    if numbers.get("format") != "roachevo-reproduction/1":
        print(f"{source}: not a reproduction.json (format {numbers.get('format')!r})")
        return 2
    numbers = restate(numbers)
    (out / "reproduction.json").write_text(json.dumps(numbers, indent=1, allow_nan=False) + "\n")
    print(write_document(numbers, out))
    return 0


def _evaluating(what: str) -> None:
    print(f"evaluating {what}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("study", nargs="?", default=str(ROOT / "examples/study-report.yaml"))
    parser.add_argument("--out", default=str(ROOT / "docs"))
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--from-json",
        metavar="JSON",
        help="rewrite the page from a reproduction.json already made (no runs needed): the "
        "pairs' sentences and the claims' verdicts again by today's rules, the same numbers",
    )
    args = parser.parse_args(argv)
    if args.from_json:
        return rewrite(Path(args.from_json), Path(args.out))
    loaded = load_study(args.study)
    out = Path(args.out)
    (out / "img").mkdir(parents=True, exist_ok=True)
    groups = finished_groups(loaded)
    entries = studies.transfers_so_far(loaded, args.workers, _evaluating)
    numbers: dict[str, Any] = {"format": "roachevo-reproduction/1", "scenarios": {}}
    for name in SCENARIOS:
        s = scenario_numbers(name, groups, entries)
        if s["curves"]:
            render_learning_curves(s["curves"], out / "img" / f"reproduction-{name}.png")
        s["paths"] = paths_figure(name, groups, out / "img" / f"reproduction-{name}-paths.png")
        s["curves"] = [c.as_dict() for c in s["curves"]]
        numbers["scenarios"][name] = s
    eq = eq33_numbers(groups, entries)
    if eq:
        render_learning_curves(eq["curves"], out / "img" / "reproduction-flat-straight-eq3_3.png")
        eq["curves"] = [c.as_dict() for c in eq["curves"]]
    numbers["eq3_3"] = eq
    numbers["transfers"] = entries
    status = json.loads((studies.study_dir(loaded) / "study.json").read_text())
    finished = sum(len(v) for v in groups.values())
    numbers["study"] = {
        "file": str(Path(args.study).resolve().relative_to(ROOT))
        if Path(args.study).resolve().is_relative_to(ROOT)
        else args.study,
        "runs": len(loaded.runs),
        "finished": finished,
        "wall_time_h": float(status.get("wall_time_s", 0.0)) / 3600,
        "sessions": len(status.get("sessions", [])),
        "run_hours": sum(
            sum(m["wall_time_s"])
            for s in numbers["scenarios"].values()
            for m in s["methods"].values()
        )
        / 3600,
    }
    held_out_figure(numbers, out / "img" / "reproduction-held-out.png")
    # bench/reproduction_claims.py, on the numbers as published: the statistics and verdicts
    # any reader can derive again from reproduction.json (``--from-json``), to the last digit
    published = restate(compact(stats.json_ready(numbers)))
    previous = out / "reproduction.json"
    if previous.is_file():
        print(same_as(json.loads(previous.read_text()), published))
    previous.write_text(json.dumps(published, indent=1, allow_nan=False) + "\n")
    print(write_document(published, out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
