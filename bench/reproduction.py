"""Publish the report-grid study: docs/reproduction.md, docs/reproduction.json, figures.

    python bench/reproduction.py                       # examples/study-report.yaml's study
    python bench/reproduction.py STUDY.yaml --out docs --workers 2

Reads the **finished** runs of the study only (a study still running is published as partial,
with the number of finished seeds in every table). Every number comes from the run
directories and from evaluations made here:

- search results, Table 5.1/5.3-style designs and ranges, learning curves: the runs' stores
  (``roachevo.report.compare``), the curves drawn by ``roachevo.report.curves``;
- transfers and held-out validation: ``roachevo.runs.study.transfer_group``, the function
  ``roachevo study`` uses, evaluated here for the finished runs of each group and cached in
  ``STUDY_DIR/partial-transfers.json`` (keyed by the runs evaluated);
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from roachevo.report import stats  # noqa: E402
from roachevo.report.compare import Group, group_summary, load_run  # noqa: E402
from roachevo.report.curves import curve_records, render_learning_curves  # noqa: E402
from roachevo.runs import study as studies  # noqa: E402
from roachevo.spec.study import LoadedStudy, load_study  # noqa: E402

SCENARIOS = ("flat-straight", "hilly-straight", "flat-curved", "hilly-curved")
METHODS = {
    "reinforce": "REINFORCE",
    "actor_critic": "Actor-Critic",
    "hill_climb": "Hill-Climbing (Baseline)",
}
TABLES = {  # scenario -> (final parameters, ranges over five starts, learning-curve figure)
    "flat-straight": ("5.1", "5.3", "5.1"),
    "hilly-straight": ("5.4", "5.6", "5.7"),
    "flat-curved": ("5.7", "5.9", "5.12"),
    "hilly-curved": ("5.10", "5.12", "5.17"),
}
PARAMETERS = {
    "Height (m)": "height",
    "Width (m)": "width",
    "Mass (kg)": "mass",
    "Spring Constant (N/m)": "spring_constant",
    "Number of Joints": "joints",
}
EQ33 = "flat-straight-eq3_3-actor_critic"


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


def transfers(loaded: LoadedStudy, groups: dict[str, list[Any]], workers: int) -> list[dict]:
    """Every transfer of the study for the finished runs of each group (cached)."""
    cache_path = studies.study_dir(loaded) / "partial-transfers.json"
    cache = json.loads(cache_path.read_text()) if cache_path.is_file() else {}
    shared = studies.SharedBackend(workers)
    out = []
    try:
        for transfer in loaded.study.transfer:
            for planned in groups.values():
                runs = [p.run for p in planned]
                if not runs or runs[0].scenario != transfer.train:
                    continue
                key = f"{transfer.train}>{transfer.test}:{','.join(r.name for r in runs)}"
                if key not in cache:
                    print(f"evaluating {key}", file=sys.stderr)
                    cache[key] = studies.transfer_group(loaded, transfer, runs, shared)
                    cache_path.write_text(json.dumps(cache, indent=1, allow_nan=False))
                out.append(cache[key])
    finally:
        shared.close()
    return out


# -- numbers -----------------------------------------------------------------------------------


def design_cells(design: dict[str, Any] | None) -> dict[str, Any]:
    """A design as the report's table rows (a sphere's width is its height, as printed)."""
    if design is None:
        return {}
    cells = {label: design.get(key) for label, key in PARAMETERS.items()}
    if design.get("primitive") == "sphere":
        cells["Width (m)"] = design.get("height")
    cells["Primitive Shapes"] = str(design.get("primitive", "")).capitalize()
    return cells


def ranges(designs: list[dict[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for label, key in PARAMETERS.items():
        values = [
            float(d["height"] if key == "width" and d["primitive"] == "sphere" else d[key])
            for d in designs
        ]
        out[label] = [min(values), max(values)] if values else None
    for shape in ("sphere", "cube", "cylinder"):
        out[f"Primitive Shapes - {shape.capitalize()}"] = sum(
            d["primitive"] == shape for d in designs
        )
    return out


def held_out(entries: list[dict], test: str) -> dict[str, dict[str, Any]]:
    """Group -> its held-out transfer entry on ``test``."""
    return {e["group"]: e for e in entries if e["test"] == test}


def pair(
    a_label: str,
    a: list[float],
    a_seeds: list[int],
    b_label: str,
    b: list[float],
    b_seeds: list[int],
    quantity: str,
) -> dict[str, Any]:
    """``roachevo compare``'s statistics of a vs b (lower is better); a side without a value
    (every run failed) gives a pair without a result."""
    if not a or not b:
        return {
            "a": a_label,
            "b": b_label,
            "objective": quantity,
            "n_a": len(a),
            "n_b": len(b),
            "difference": None,
            "ci": None,
            "within_noise": None,
            "cliffs_delta": None,
            "sentence": f"{a_label} vs {b_label}: no result (a side "
            f"has no working design) on the {quantity}",
        }
    return stats.compare_samples(
        stats.Sample(a_label, tuple(a), tuple(a_seeds)),
        stats.Sample(b_label, tuple(b), tuple(b_seeds)),
        quantity,
    )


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
        }
    for rl in ("reinforce", "actor_critic"):
        for other in ("hill_climb",) + (("reinforce",) if rl == "actor_critic" else ()):
            a, b = data["methods"].get(rl), data["methods"].get(other)
            if a is None or b is None:
                continue
            data["pairs"]["search"].append(
                pair(
                    METHODS[rl],
                    a["search_objective"],
                    a["seeds"],
                    METHODS[other],
                    b["search_objective"],
                    b["seeds"],
                    "search objective",
                )
            )
            if (
                a["held_out"]
                and b["held_out"]
                and a["held_out"]["seeds"]
                and b["held_out"]["seeds"]
            ):
                data["pairs"]["held_out"].append(
                    pair(
                        METHODS[rl],
                        a["held_out"]["objective"],
                        a["held_out"]["seeds"],
                        METHODS[other],
                        b["held_out"]["objective"],
                        b["held_out"]["seeds"],
                        "held-out objective",
                    )
                )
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


def _role_row(path: str, role: str, field: str) -> dict[str, Any] | None:
    """``field`` of a run's first evaluation of ``role`` (initial, standard)."""
    from roachevo.store import RunDir

    with RunDir.open(path).database(readonly=True) as db:
        rows = db.evaluations(role=role)
    return dict(getattr(rows[0], field)) if rows else None


def _standard_held_out(s: dict[str, Any]) -> float | None:
    h = next((m["held_out"] for m in s["methods"].values() if m["held_out"]), None)
    return None if h is None else h["standard"]


def _held_out_numbers(entry: dict[str, Any]) -> dict[str, Any]:
    rows = [r for r in entry["runs"] if r["objective"] is not None]
    return {
        "test": entry["test"],
        "episodes": entry["episodes"],
        "seeds": [r["seed"] for r in rows],
        "objective": [r["objective"] for r in rows],
        "minus_standard": [r["minus_standard"] for r in rows],
        "paired": [r["vs_standard"] for r in rows],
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


# -- claims ------------------------------------------------------------------------------------

RL = ("reinforce", "actor_critic")
MIN_SEEDS = 3  # a claim about choices over starts needs at least this many finished starts


def _verdict(holds: bool, enough: bool) -> str:
    if not enough:
        return f"not testable yet (fewer than {MIN_SEEDS} finished starts somewhere)"
    return "reproduced" if holds else "not reproduced"


def _majority(counts: dict[Any, int]) -> Any:
    best = max(counts.values(), default=0)
    winners = [k for k, v in counts.items() if v == best]
    return winners[0] if len(winners) == 1 and best > 0 else None


def _pairs_verdict(pairs: list[dict[str, Any]], want_a_better: bool = True) -> tuple[str, str]:
    """'reproduced' when every pair has a CI excluding 0 in a's favour; 'not reproduced' when
    any pair has a CI (so it could be tested) and is within noise or reversed; else untested."""
    tested = [p for p in pairs if p.get("ci")]
    if not pairs or len(tested) < len(pairs):
        return "not testable yet", "fewer than 2 finished seeds per method somewhere"
    better = [p for p in tested if p["ci"]["high"] < 0] if want_a_better else []
    if len(better) == len(tested):
        return "reproduced", f"all {len(tested)} comparisons favour it beyond noise"
    worse = [p for p in tested if p["ci"]["low"] > 0]
    return "not reproduced", (
        f"{len(better)} of {len(tested)} comparisons favour it beyond "
        f"noise, {len(worse)} go the other way, the rest are within noise"
    )


def claims(numbers: dict[str, Any]) -> list[dict[str, Any]]:
    """The report's claims, each with a verdict, its rule and the measurement."""
    report = json.loads((ROOT / "docs/data/report-numbers.json").read_text())
    quotes = {c["id"]: c for c in report["claims"]}
    scen = numbers["scenarios"]
    out = []

    def add(cid: str, verdict: str, rule: str, measured: str) -> None:
        c = quotes[cid]
        out.append(
            {
                "id": cid,
                "statement": c["statement"],
                "where": c["where"],
                "quote": c["quote"],
                "verdict": verdict,
                "rule": rule,
                "measured": measured,
            }
        )

    pairs = [
        p for s in scen.values() for p in s["pairs"]["held_out"] if p["b"] == METHODS["hill_climb"]
    ]
    verdict, why = _pairs_verdict(pairs)
    add(
        "rl_beats_hill_climbing",
        verdict,
        "each RL method vs hill climbing in each scenario, held-out objective (32 episodes of "
        "the scenario's robust variant), bootstrap 95 % CI of the median difference over seeds",
        f"{why}: " + "; ".join(_short(p) for p in pairs),
    )

    beats = []
    for name, s in scen.items():
        h = (s["methods"].get("reinforce") or {}).get("held_out")
        if h:
            beats.append(
                f"{name}: {h['beats_standard']} of {len(h['seeds'])} seeds beat it, "
                f"{h['loses_to_standard']} lose"
            )
    ok = bool(beats) and all(
        2 * s["methods"]["reinforce"]["held_out"]["beats_standard"]
        > len(s["methods"]["reinforce"]["held_out"]["seeds"])
        for s in scen.values()
        if (s["methods"].get("reinforce") or {}).get("held_out")
    )
    enough = all(
        len((s["methods"].get("reinforce") or {}).get("seeds", [])) >= MIN_SEEDS
        for s in scen.values()
    )
    search = []
    for name, s in scen.items():
        m = s["methods"].get("reinforce")
        if m:
            below = sum(v < m["standard_objective"] for v in m["search_objective"])
            search.append(f"{name}: {below} of {len(m['seeds'])}")
    add(
        "reinforce_beats_standard",
        _verdict(ok, enough),
        "REINFORCE's final design beats the standard leg on the held-out episodes (paired "
        "95 % CI of the difference below 0) in more than half of the seeds, in every scenario",
        "held-out: " + "; ".join(beats) + ". On the search objective (the one episode the "
        "search saw) it ends below the standard leg in " + "; ".join(search),
    )

    ac = [
        p
        for s in scen.values()
        for p in s["pairs"]["held_out"]
        if p["a"] == METHODS["actor_critic"]
    ]
    verdict, why = _pairs_verdict(ac)
    add(
        "actor_critic_best",
        verdict,
        "actor-critic vs REINFORCE and vs hill climbing, held-out objective, as above",
        f"{why}: " + "; ".join(_short(p) for p in ac),
    )

    for cid, key, want, label in (
        ("spheres_preferred", "primitive", "sphere", "sphere"),
        ("one_joint_per_leg", "joints", 1, "one joint"),
    ):
        rows, fine, enough = [], True, True
        for name, s in scen.items():
            for m in RL:
                designs = (s["methods"].get(m) or {}).get("designs", [])
                counts: dict[Any, int] = {}
                for d in designs:
                    counts[d[key]] = counts.get(d[key], 0) + 1
                rows.append(f"{name} {METHODS[m]}: {_counts(counts)}")
                fine &= _majority(counts) == want
                enough &= len(designs) >= MIN_SEEDS
        add(
            cid,
            _verdict(fine, enough),
            f"{label} is the single most common choice of both RL methods' final designs in "
            "every scenario",
            "; ".join(rows),
        )

    hc_rows, hc_fine, hc_enough = [], True, True
    for name, s in scen.items():
        designs = (s["methods"].get("hill_climb") or {}).get("designs", [])
        counts = {}
        for d in designs:
            counts[d["joints"]] = counts.get(d["joints"], 0) + 1
        hc_rows.append(f"{name}: {_counts(counts)}")
        hc_fine &= _majority(counts) == 1
        hc_enough &= len(designs) >= MIN_SEEDS
    add(
        "hill_climbing_also_one_joint",
        _verdict(hc_fine, hc_enough),
        "one joint is hill climbing's most common final choice in every scenario",
        "; ".join(hc_rows),
    )

    for cid, keys in (
        ("hilly_big_heavy_tips", ("height", "mass")),
        ("hilly_stiff_springs", ("spring_constant",)),
    ):
        parts, verdicts = [], []
        for key in keys:
            flat = [
                float(d[key])
                for n in ("flat-straight", "flat-curved")
                for m in RL
                for d in (scen[n]["methods"].get(m) or {}).get("designs", [])
                if key != "spring_constant" or d["joints"] > 0
            ]
            hilly = [
                float(d[key])
                for n in ("hilly-straight", "hilly-curved")
                for m in RL
                for d in (scen[n]["methods"].get(m) or {}).get("designs", [])
                if key != "spring_constant" or d["joints"] > 0
            ]
            if min(len(flat), len(hilly)) < 2:
                verdicts.append("not testable yet")
                continue
            p = pair(
                "hilly", hilly, list(range(len(hilly))), "flat", flat, list(range(len(flat))), key
            )
            parts.append(
                f"{key}: median hilly {p['median_a']:.4g} vs flat {p['median_b']:.4g} "
                f"(CI of the difference {_ci(p)}, Cliff's delta "
                f"{p['cliffs_delta']:+.2f})"
            )
            verdicts.append("reproduced" if p["ci"] and p["ci"]["low"] > 0 else "not reproduced")
        verdict = (
            "not testable yet"
            if "not testable yet" in verdicts
            else "reproduced"
            if set(verdicts) == {"reproduced"}
            else "not reproduced"
        )
        rule = (
            f"{' and '.join(keys)} of the RL methods' final designs larger on hilly than on "
            "flat ground (both paths pooled), bootstrap 95 % CI of the median difference "
            "above 0"
        )
        add(cid, verdict, rule, "; ".join(parts) or "too few finished runs")
        twin = "flat_small_light_tips" if cid == "hilly_big_heavy_tips" else "flat_soft_springs"
        add(
            twin,
            verdict,
            "the same measurement, read from the flat side",
            f"see '{quotes[cid]['statement']}'",
        )

    eq = numbers.get("eq3_3")
    if eq and eq.get("pair"):
        p = eq["pair"]
        same = eq["same_choices"]
        verdict = (
            "reproduced"
            if p.get("within_noise") and same
            else "not reproduced"
            if p.get("ci")
            else "not testable yet"
        )
        measured = (
            f"{_short(p)}; majority primitive and joints {'agree' if same else 'differ'}"
            f" ({eq['choices']})"
        )
    else:
        verdict, measured = "not testable yet", "the Eq. 3.3 runs have not finished"
    add(
        "eq33_similar",
        verdict,
        "actor-critic with Eq. 3.3 in the objective vs with Eq. 3.1, "
        "both scored on the held-out Eq. 3.1 objective (from the held-out metrics): within "
        "noise, and the same most common primitive and joint count",
        measured,
    )

    curved = [
        p
        for n in ("flat-curved", "hilly-curved")
        for p in scen[n]["pairs"]["held_out"]
        if p["b"] == METHODS["hill_climb"]
    ]
    verdict, why = _pairs_verdict(curved)
    std_rows = []
    for n in ("flat-curved", "hilly-curved"):
        for m in RL:
            h = (scen[n]["methods"].get(m) or {}).get("held_out")
            if h:
                std_rows.append(
                    f"{n} {METHODS[m]} beats the standard in {h['beats_standard']} of "
                    f"{len(h['seeds'])} seeds"
                )
    add(
        "curved_still_beats_baselines",
        verdict,
        "on the curved scenarios, each RL method vs "
        "hill climbing on the held-out objective (as above); the standard leg per seed",
        f"{why}; " + "; ".join(std_rows),
    )

    spread_rows = []
    for n, s in scen.items():
        for m, v in s["methods"].items():
            if len(v["search_objective"]) >= 2:
                q = stats.median_iqr(v["search_objective"])
                spread_rows.append(f"{n} {METHODS[m]} IQR {q.q3 - q.q1:.3g}")
    add(
        "flat_robust_to_starts",
        "not testable yet" if not spread_rows else "measured",
        "the spread (IQR over seeds) of the final search objective, per method and scenario; "
        "the report gives no number to hold it against",
        "; ".join(spread_rows),
    )

    ratio = []
    for n, s in scen.items():
        m = next(iter(s["methods"].values()), None)
        if m and m.get("standard_metrics"):
            sm = m["standard_metrics"]
            ratio.append(
                f"{n}: 0.025 x CoT = {0.025 * sm['cost_of_transport']:.3g}, deviation"
                f" = {sm['deviation']:.3g} m"
            )
    add(
        "weights_balanced",
        "measured",
        "the two weighted terms of the standard leg's objective, per scenario",
        "; ".join(ratio),
    )
    for cid, why in (
        ("learns_useful_bodies", "restates rl claims above; see reinforce_beats_standard"),
        ("correct_direction", "a judgement, not a measurement"),
        (
            "final_parameters_reasonable",
            "a judgement; the report's tip sizes (up to 0.56 m) "
            "exceed its own 15 cm robot, ours are bounded by the 25 % volume constraint",
        ),
        ("hill_climbing_causes", "a hypothesis about causes; not measured here"),
        ("eq31_unbounded_unverified", "the report's own open question"),
        ("curved_finer_path", "a picture (Fig. 5.14)"),
    ):
        add(cid, "not testable", why, "")
    return out


def _counts(counts: dict[Any, int]) -> str:
    return (
        ", ".join(f"{k} {v}" for k, v in sorted(counts.items(), key=lambda kv: str(kv[0])))
        or "none"
    )


def _ci(p: dict[str, Any]) -> str:
    return "n/a" if not p.get("ci") else f"{p['ci']['low']:+.3g} to {p['ci']['high']:+.3g}"


def _short(p: dict[str, Any]) -> str:
    if p.get("difference") is None:
        return f"{p['a']} vs {p['b']}: no result"
    delta = "" if p.get("cliffs_delta") is None else f", delta {p['cliffs_delta']:+.2f}"
    return (
        f"{p['a']} - {p['b']} = {p['difference']:+.3g} [{_ci(p)}]{delta} (n {p['n_a']}/{p['n_b']})"
    )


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

        def eq31(entry: dict) -> tuple[list[float], list[int]]:
            rows = [r for r in entry["runs"] if r["metrics"]]
            return (
                [
                    0.025 * r["metrics"]["cost_of_transport"] + r["metrics"]["deviation"]
                    for r in rows
                ],
                [r["seed"] for r in rows],
            )

        a, sa = eq31(mine)
        b, sb = eq31(theirs)
        out["pair"] = pair(
            "Actor-Critic, Eq. 3.3",
            a,
            sa,
            "Actor-Critic, Eq. 3.1",
            b,
            sb,
            "held-out Eq. 3.1 objective",
        )
        other = [r["design"] for r in theirs["runs"] if r["design"]]
        choices = {}
        for name, designs in (("Eq. 3.3", out["designs"]), ("Eq. 3.1", other)):
            prims: dict[Any, int] = {}
            joints: dict[Any, int] = {}
            for d in designs:
                prims[d["primitive"]] = prims.get(d["primitive"], 0) + 1
                joints[d["joints"]] = joints.get(d["joints"], 0) + 1
            choices[name] = (_majority(prims), _majority(joints))
        out["choices"] = {k: f"{v[0]}, {v[1]} joint(s)" for k, v in choices.items()}
        out["same_choices"] = (
            choices["Eq. 3.3"] == choices["Eq. 3.1"] and None not in choices["Eq. 3.3"]
        )
    return out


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


# -- the document ------------------------------------------------------------------------------


def _num(v: Any, digits: int = 4) -> str:
    if v is None:
        return "-"
    if isinstance(v, str):
        return v
    if isinstance(v, list):
        return "-" if not v else (f"{_num(v[0])} - {_num(v[1])}" if v[0] != v[1] else _num(v[0]))
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, int):
        return str(v)
    return f"{v:.{digits}g}" if math.isfinite(v) else "failed"


def _spread(values: list[float]) -> str:
    finite = [v for v in values if v is not None and math.isfinite(v)]
    if not finite:
        return "-"
    if len(finite) == 1:
        return f"{finite[0]:.4g} (1 seed)"
    q = stats.median_iqr(finite)
    return f"{q.median:.4g} [{q.q1:.4g}, {q.q3:.4g}] ({len(finite)} seeds)"


def scenario_section(name: str, s: dict[str, Any], report: dict[str, Any]) -> list[str]:
    final_t, range_t, fig = TABLES[name]
    lines = [f"## {name} (report section {report['scenarios'][name]['section']})", ""]
    lines += [
        f"![learning curves, {name}](img/reproduction-{name}.png)",
        "",
        f"Best-so-far search objective per generation, median and IQR band over the "
        f"finished seeds, the standard leg's search objective dashed (cf. the report's "
        f"Fig. {fig}); the diamonds are the final designs' median held-out objective "
        f"(the standard leg's: {_num(_standard_held_out(s))}).",
        "",
    ]
    lines += [
        "| method | seeds | search objective [-] | standard, search [-] | held-out "
        "objective [-] | standard, held-out [-] | seeds better / worse than standard, "
        "held-out |",
        "|---|---|---|---|---|---|---|",
    ]
    for method, label in METHODS.items():
        m = s["methods"].get(method)
        if m is None:
            lines.append(f"| {label} | 0 | - | - | - | - | - |")
            continue
        h = m["held_out"]
        held, standard, counts = "-", "-", "-"
        if h:
            held, standard = _spread(h["objective"]), _num(h["standard"])
            if h["standard_ci"]:
                standard += f" ± {_num((h['standard_ci'][1] - h['standard_ci'][0]) / 2, 2)}"
            counts = f"{h['beats_standard']} / {h['loses_to_standard']}"
        lines.append(
            f"| {label} | {len(m['seeds'])} | {_spread(m['search_objective'])} | "
            f"{_num(m['standard_objective'])} | {held} | {standard} | {counts} |"
        )
    lines += ["", f"Held-out: {VALIDATION_TEXT}", ""]
    table = report["tables"][final_t]
    lines += [
        f"**First trial beside Table {final_t}** (report: one random start; ours: seed 0 "
        "of each method, one random start shared by the three methods).",
        "",
        "| parameter | report: initial | report: REINFORCE | report: actor-critic | "
        "report: hill climbing | ours: initial | ours: REINFORCE | ours: actor-critic | "
        "ours: hill climbing |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    ours = {m: design_cells((s["methods"].get(m) or {}).get("first_trial")) for m in METHODS}
    initial = design_cells(
        next((v["initial_design"] for v in s["methods"].values() if 0 in v["seeds"]), None)
    )
    for row in table["rows"]:
        p = row["parameter"]
        lines.append(
            f"| {p} | {_num(row['Initial Shape'])} | "
            + " | ".join(_num(row[c]) for c in METHODS.values())
            + f" | {_num(initial.get(p))} | "
            + " | ".join(_num(ours[m].get(p)) for m in METHODS)
            + " |"
        )
    table = report["tables"][range_t]
    lines += [
        "",
        f"**Ranges over the starts beside Table {range_t}** (min - max; primitive "
        "rows: how many final designs chose it; the report's counts sum to 10 for five "
        "starts, unexplained in its text).",
        "",
        "| parameter | report: REINFORCE | report: actor-critic | report: hill climbing "
        "| ours: REINFORCE | ours: actor-critic | ours: hill climbing |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in table["rows"]:
        p = row["parameter"]
        ours_r = [(s["methods"].get(m) or {}).get("ranges", {}).get(p) for m in METHODS]
        lines.append(
            f"| {p} | "
            + " | ".join(_num(row[c]) for c in METHODS.values())
            + " | "
            + " | ".join(_num(v) for v in ours_r)
            + " |"
        )
    lines += [
        "",
        "**RL against hill climbing** (bootstrap 95 % CI of the median difference "
        "over seeds, Mann-Whitney U, Cliff's delta; negative: the first is better):",
        "",
    ]
    for kind in ("search", "held_out"):
        for p in s["pairs"][kind]:
            lines.append(f"- {p['sentence']}")
    return lines + [""]


PARTIAL = (
    "partial: the study resumes where it stopped, seed 0 of every group first; every table "
    "says how many seeds it holds"
)
VALIDATION_TEXT = (
    "each final design and the standard leg on the same 32 episodes of the scenario's robust "
    "variant (`examples/robust-*.yaml`, curved ones with the report's arc: other ground "
    "friction and, on hills, another hill map per episode, start pose and gait phase, "
    "payload, torque limits, sensor noise), never seen by the search; 'better / worse' counts "
    "seeds whose paired 95 % CI of the difference lies below / above 0."
)


def transfer_section(entries: list[dict]) -> list[str]:
    lines = [
        "## Transfer: designs trained on straight paths, evaluated on curved ones",
        "",
        "The report's validation (its chapter 4) reruns the algorithm on curved paths and "
        "prints no transfer score. Here every final design of a straight-path run is "
        "re-evaluated on the curved scenario of the same ground, beside the standard leg "
        "(deterministic scenarios: one episode each).",
        "",
        "| trained on | evaluated on | group | seeds | standard [-] | designs, median [-] "
        "| median minus standard [-] | seeds better than standard |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for e in entries:
        if e["test"].startswith("robust-"):
            continue
        objectives = [r["objective"] for r in e["runs"] if r["objective"] is not None]
        med = statistics.median(objectives) if objectives else None
        lines.append(
            f"| {e['train']} | {e['test']} | {e['group']} | {len(e['runs'])} | "
            f"{_num(e['standard']['objective'])} | {_num(med)} | "
            f"{_num(e['median_minus_standard'])} | {e['beats_standard']} of "
            f"{len(e['runs'])} |"
        )
    return lines + [""]


def eq33_section(eq: dict[str, Any] | None) -> list[str]:
    lines = ["## Eq. 3.3 in place of Eq. 3.1 (report Fig. 5.6, actor-critic, flat-straight)", ""]
    if not eq:
        return lines + ["No Eq. 3.3 run has finished yet.", ""]
    lines += [
        "![learning curves, Eq. 3.3](img/reproduction-flat-straight-eq3_3.png)",
        "",
        f"Actor-critic with 0.025 x CoT + 1.0 x Eq. 3.3 normalised deviation, "
        f"{len(eq['seeds'])} seeds (the report states no weight for Eq. 3.3; 1.0 is "
        "kept). Its search objective is on another scale than Eq. 3.1's, so both "
        "variants are compared on the held-out Eq. 3.1 objective:",
        "",
    ]
    if eq.get("pair"):
        lines += [
            f"- {eq['pair']['sentence']}",
            f"- most common primitive and joints: {eq['choices']}",
        ]
    return lines + [""]


def claims_section(rows: list[dict[str, Any]]) -> list[str]:
    lines = [
        "## The report's claims",
        "",
        "| claim (report's words, where) | verdict | rule | measurement |",
        "|---|---|---|---|",
    ]
    for c in rows:
        quote = c["quote"].replace("|", "/")
        lines.append(
            f'| {c["statement"]} ("{quote}", {c["where"]}) | **{c["verdict"]}** | '
            f"{c['rule']} | {c['measured'] or '-'} |"
        )
    return lines + [""]


def write_document(numbers: dict[str, Any], out: Path) -> Path:
    report = json.loads((ROOT / "docs/data/report-numbers.json").read_text())
    st = numbers["study"]
    state = "complete" if st["finished"] == st["runs"] else PARTIAL
    lines = [
        "# Reproducing the report's experiments",
        "",
        "Generated by `python bench/reproduction.py` from the study "
        f"`roachevo study {st['file']}`; numbers in "
        "[reproduction.json](reproduction.json), the report's own numbers in "
        "[data/report-numbers.json](data/report-numbers.json) (quoted verbatim).",
        "",
        f"**Status: {st['finished']} of {st['runs']} runs finished** ({state}). "
        f"Study wall time so far: {st['wall_time_h']:.2f} h over {st['sessions']} "
        f"session(s) on a 2-core machine with 2 workers; sum of the finished runs' "
        f"generation times: {st['run_hours']:.2f} h.",
        "",
        "Settings: the report's four scenarios (`examples/{flat,hilly}-{straight,curved}"
        ".yaml`), 800 control steps of 3 ms, G = 50 generations of 16 x 4 designs, "
        "objective 0.025 x CoT (Eq. 3.2) + 1.0 x deviation (Eq. 3.1), a random start per "
        "seed, shared by the three methods of that seed. The report prints no objective, "
        "deviation or CoT values (only designs), so objectives here have no report "
        "counterpart; its designs do, and its claims.",
        "",
    ]
    lines += claims_section(numbers["claims"])
    for name in SCENARIOS:
        lines += scenario_section(name, numbers["scenarios"][name], report)
    lines += [
        "## Held-out validation, all scenarios",
        "",
        "![held-out minus standard](img/reproduction-held-out.png)",
        "",
        f"Held-out: {VALIDATION_TEXT}",
        "",
    ]
    lines += eq33_section(numbers.get("eq3_3"))
    lines += transfer_section(numbers["transfers"])
    lines += [
        "## What cannot be compared",
        "",
        "- The report's tip sizes (0.036-0.56 m) exceed its own 15 cm robot; ours are "
        "bounded by the 25 % leg-volume constraint, so sizes compare in direction (flat "
        "vs hilly, method vs method), not in value.",
        "- The report's population and iterations per generation are not stated; 16 x 4 "
        "is ours (docs/method.md).",
        "- Spring constants are printed in N/m in the report; the joints are hinges, "
        "ours are in N m/rad.",
        "",
    ]
    path = out / "reproduction.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("study", nargs="?", default=str(ROOT / "examples/study-report.yaml"))
    parser.add_argument("--out", default=str(ROOT / "docs"))
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    loaded = load_study(args.study)
    out = Path(args.out)
    (out / "img").mkdir(parents=True, exist_ok=True)
    groups = finished_groups(loaded)
    entries = transfers(loaded, groups, args.workers)
    numbers: dict[str, Any] = {"format": "roachevo-reproduction/1", "scenarios": {}}
    for name in SCENARIOS:
        s = scenario_numbers(name, groups, entries)
        if s["curves"]:
            render_learning_curves(s["curves"], out / "img" / f"reproduction-{name}.png")
        s["curves"] = [c.as_dict() for c in s["curves"]]
        numbers["scenarios"][name] = s
    eq = eq33_numbers(groups, entries)
    if eq:
        render_learning_curves(eq["curves"], out / "img" / "reproduction-flat-straight-eq3_3.png")
        eq["curves"] = [c.as_dict() for c in eq["curves"]]
    numbers["eq3_3"] = eq
    numbers["transfers"] = entries
    numbers["claims"] = claims(numbers)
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
    (out / "reproduction.json").write_text(
        json.dumps(stats.json_ready(numbers), indent=1, allow_nan=False) + "\n"
    )
    print(write_document(numbers, out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
