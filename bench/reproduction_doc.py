"""The text of docs/reproduction.md from the numbers ``bench/reproduction.py`` gathers."""

from __future__ import annotations

import json
import math
import statistics
from pathlib import Path
from typing import Any

from reproduction_claims import METHODS, MIN_SEEDS, counts_of

from roachevo import stats

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("flat-straight", "hilly-straight", "flat-curved", "hilly-curved")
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


def design_cells(design: dict[str, Any] | None) -> dict[str, Any]:
    """A design as the report's table rows (a sphere's width is its height, as printed)."""
    if design is None:
        return {}
    cells = {label: design.get(key) for label, key in PARAMETERS.items()}
    if design.get("primitive") == "sphere":
        cells["Width (m)"] = design.get("height")
    cells["Primitive Shapes"] = str(design.get("primitive", "")).capitalize()
    return cells


def standard_held_out(s: dict[str, Any]) -> float | None:
    h = next((m["held_out"] for m in s["methods"].values() if m["held_out"]), None)
    return None if h is None else h["standard"]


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
    """One scenario: curves, results, the report's tables beside ours, the comparisons."""
    final_t, range_t, fig = TABLES[name]
    lines = [
        f"## {name} (report section {report['scenarios'][name]['section']})",
        "",
        f"![learning curves, {name}](img/reproduction-{name}.png)",
        "",
        f"Best-so-far search objective per generation, median and IQR band over the "
        f"finished seeds, the standard leg's search objective dashed (cf. the report's "
        f"Fig. {fig}); the diamonds are the final designs' median held-out objective "
        f"(the standard leg's: {_num(standard_held_out(s))}).",
        "",
    ]
    lines += results_table(s) + ["", f"Held-out: {VALIDATION_TEXT}", ""]
    lines += first_trial_table(s, final_t, report["tables"][final_t])
    lines += ranges_table(s, range_t, report["tables"][range_t])
    lines += explored_table(s)
    lines += paths_section(name, s)
    lines += [
        "",
        "**RL against hill climbing, actor-critic against REINFORCE** (paired by seed: the "
        "methods of a seed share their random start and held-out episodes, so each comparison "
        "is of the per-seed differences, a - b, negative: the first is better; mean and 95 % "
        "t-interval, exact signed-rank p, sign test beside it, the smallest difference "
        "detectable at 80 % power; the held-out comparisons are Holm-adjusted over the "
        "claims' tests of this page, the search-objective ones over their own family):",
        "",
    ]
    lines += [_pair_line(p) for kind in ("search", "held_out") for p in s["pairs"][kind]]
    return lines + [""]


PATH_FIGURES = {
    "flat-straight": "5.3",
    "hilly-straight": "5.9",
    "flat-curved": "5.14",
    "hilly-curved": "5.19",
}


def paths_section(name: str, s: dict[str, Any]) -> list[str]:
    """The ideal path and the paths of the initial and the final design (report Fig. 5.3
    and its siblings), with both designs' cross-track error and deviation on that episode."""
    p = s.get("paths")
    if not p:
        return []
    shown = "; ".join(
        f"{label}: cross-track error {_num(m['cross_track_error'])} m, deviation "
        f"{_num(m['deviation'])} m"
        for label, m in p["designs"].items()
    )
    return [
        "",
        f"![paths, {name}]({p['image']})",
        "",
        f"**Paths beside Fig. {PATH_FIGURES[name]}**: the ideal path and the torso's path "
        f"with seed {p['seed']}'s initial design and with actor-critic's final design, its "
        f"search episode replayed; on it, {shown}.",
    ]


def explored_table(s: dict[str, Any]) -> list[str]:
    """Per tip primitive and joint count: how often each method's searches tried it (all
    search evaluations of its finished runs), and the best search objective among them."""
    explored = s.get("explored") or {}
    methods = [m for m in METHODS if m in explored]
    if not methods:
        return []
    head = " | ".join(METHODS[m] for m in methods)
    lines = [
        "",
        "**What the searches tried** (all search evaluations of the finished runs: how many "
        "had this choice, and the best search objective [-] among them; a choice no final "
        "design made may have been tried often and lost):",
        "",
        f"| choice | {head} |",
        "|---|" + "---|" * len(methods),
    ]
    for key, label in (("primitive", "tip"), ("joints", "joints")):
        choices = sorted({c for m in methods for c in explored[m][key]})
        for choice in choices:
            cells = []
            for m in methods:
                c = explored[m][key].get(choice)
                if c is None:
                    cells.append("0")
                    continue
                best = "-" if c["best"] is None else f"{c['best']:.4f}"
                failed = f", {c['failed']} failed" if c["failed"] else ""
                cells.append(f"{c['evaluations']} (best {best}{failed})")
            lines.append(f"| {label} {choice} | " + " | ".join(cells) + " |")
    return lines


def _pair_line(p: dict[str, Any]) -> str:
    """A comparison's sentence once each side has ``MIN_SEEDS`` finished starts; before
    that no verdict, not even "better" (a difference of one or two seeds has no error bar
    worth the name)."""
    if min(p["n_a"], p["n_b"]) < MIN_SEEDS:
        return (
            f"- {p['a']} vs {p['b']} on the {p['objective']}: not compared yet "
            f"({p['n_a']} and {p['n_b']} finished starts; {MIN_SEEDS} each are needed)"
        )
    return f"- {p['sentence']}"


def results_table(s: dict[str, Any]) -> list[str]:
    """Per method: the search and held-out objectives over seeds, beside the standard's."""
    lines = [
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
    return lines


def first_trial_table(s: dict[str, Any], number: str, table: dict[str, Any]) -> list[str]:
    """The report's first trial (Table 5.1 style) beside seed 0 of each method."""
    lines = [
        f"**First trial beside Table {number}** (report: one random start; ours: seed 0 "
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
        theirs = [_num(row["Initial Shape"]), *(_num(row[c]) for c in METHODS.values())]
        mine = [_num(initial.get(p)), *(_num(ours[m].get(p)) for m in METHODS)]
        lines.append(f"| {p} | " + " | ".join(theirs + mine) + " |")
    return lines


def ranges_table(s: dict[str, Any], number: str, table: dict[str, Any]) -> list[str]:
    """The report's ranges over five starts (Table 5.3 style) beside ours."""
    lines = [
        "",
        f"**Ranges over the starts beside Table {number}** (min - max; a spring constant "
        "counts only in a design with joints, since on a rigid tip it does nothing: '-' where "
        "none has joints; primitive rows: how many final designs chose it; the report's "
        "counts sum to 10 for five starts, unexplained in its text).",
        "",
        "| parameter | report: REINFORCE | report: actor-critic | report: hill climbing "
        "| ours: REINFORCE | ours: actor-critic | ours: hill climbing |",
        "|---|---|---|---|---|---|---|",
    ]
    for row in table["rows"]:
        p = row["parameter"]
        mine = [(s["methods"].get(m) or {}).get("ranges", {}).get(p) for m in METHODS]
        cells = [_num(row[c]) for c in METHODS.values()] + [_num(v) for v in mine]
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    return lines


PARTIAL = (
    "partial: the study resumes where it stopped, seed 0 of every group first; every table "
    "says how many seeds it holds"
)
VALIDATION_TEXT = (
    "each final design and the standard leg on the same 32 episodes of the scenario's robust "
    "variant (`examples/robust-*.yaml`, curved ones with the report's arc: other ground "
    "friction and, on hills, another hill map per episode, start pose and gait phase, "
    "payload, torque limits, sensor noise), never seen by the search; 'better / worse' counts "
    "seeds whose final design's paired t-test against the standard leg over those episodes "
    "is below 0.05 after Holm's adjustment over the page's 60 such tests (the final designs "
    "of every method and scenario: one family), lower / higher."
)


def transfer_section(entries: list[dict]) -> list[str]:
    lines = [
        "## Transfer: designs trained on straight paths, evaluated on curved ones",
        "",
        "The report's validation (its chapter 4) reruns the algorithm on curved paths and "
        "prints no transfer score. Here every final design of a straight-path run is "
        "re-evaluated on the curved scenario of the same ground, beside the standard leg "
        "(deterministic scenarios: one episode each). One episode has no error bar, so a "
        "design below the standard here is not shown better: the held-out tables above are "
        "the validated comparison.",
        "",
        "| trained on | evaluated on | group | seeds | standard [-] | designs, median [-] "
        "| median minus standard [-] | seeds below the standard (one episode) |",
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
            _pair_line(eq["pair"]),
            f"- most common primitive and joints: {eq['choices']}",
        ]
    return lines + [""]


def families_text(numbers: dict[str, Any]) -> str:
    """The page's families of tests and what 5 seeds can show, from the numbers."""
    families = numbers.get("families") or {}
    if not families:
        return ""
    claims, search, standard = (families[k] for k in ("claims", "search", "standard"))
    pairs = [p for s in numbers["scenarios"].values() for p in s["pairs"]["held_out"]]
    pairs += [numbers["eq3_3"]["pair"]] if (numbers.get("eq3_3") or {}).get("pair") else []
    tested = [p for p in pairs if p.get("p") is not None]
    text = (
        f"**Statistics.** Methods are compared paired by seed (the methods of a seed share "
        "their random start and their held-out episodes; the replicate is the seed, never an "
        "episode), with the exact signed-rank test of the per-seed differences and the "
        "t-interval of their mean. Every verdict is Holm-adjusted in a stated family: the "
        f"claims' tests ({claims['comparisons']} tests: the held-out comparisons of methods, "
        "Eq. 3.3 against Eq. 3.1, the tip sizes and the CoT-deviation correlations), the "
        f"search-objective comparisons ({search['comparisons']}, shown beside the held-out "
        "ones, no claim rests on them) and the final designs against the standard leg "
        f"({standard['comparisons']} paired t-tests over 32 held-out episodes each)."
    )
    if numbers.get("atlas"):
        text += (
            " The shape, joint and spring claims are answered by the atlas study "
            "([atlas.md](atlas.md)): one number per run (a seed of a scenario), an exact "
            "signed-rank test per robot model, Holm over the atlas's own claim tests."
        )
    if tested:
        n = min(p["n"] for p in tested)
        least = min(p["min_p_adjusted"] for p in tested)
        detect = [p["detectable"] for p in tested if p.get("detectable") is not None]
        share = [
            p["detectable"] / abs(p["median_b"])
            for p in tested
            if p.get("detectable") is not None and p.get("median_b")
        ]
        text += (
            f" **Power:** with {n} seeds a paired test gives at best p = 2 / 2^{n} = "
            f"{2 / 2**n:.4g}, and after Holm over the claims' {claims['comparisons']} tests a "
            f"method comparison can reach at best {least:.3g}: no comparison of methods on "
            "this page can come out better or worse, whatever the runs did, so each says "
            "'too few seeds to tell' (not 'within noise')."
        )
        if detect:
            text += (
                f" The smallest differences their seeds could detect at 80 % power are "
                f"{min(detect):.2g} to {max(detect):.2g} of the held-out objective "
                f"({100 * min(share):.2g} to {100 * max(share):.2g} % of it)."
            )
    return text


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


def in_short(numbers: dict[str, Any]) -> str:
    """One paragraph over every scenario's final designs (the four scenarios, not Eq. 3.3):
    how many beat the standard leg on the search episode and on the held-out episodes, the
    shapes and joint counts they chose, and the claims' verdicts."""
    designs, search_below, verdicts = [], 0, {"better": 0, "worse": 0, "within noise": 0}
    raw = {"better": 0, "worse": 0, "within noise": 0}
    for s in numbers["scenarios"].values():
        for m in s["methods"].values():
            designs += m["designs"]
            search_below += sum(v < m["standard_objective"] for v in m["search_objective"])
            for p in (m.get("held_out") or {}).get("paired", []):
                verdicts[p["verdict"]] = verdicts.get(p["verdict"], 0) + 1
                first = p.get("verdict_unadjusted", p["verdict"])
                raw[first] = raw.get(first, 0) + 1
    shapes = ", ".join(f"{v} {k}s" for k, v in sorted(counts_of(designs, "primitive").items()))
    joints = ", ".join(f"{k}: {v}" for k, v in sorted(counts_of(designs, "joints").items()))
    kinds: dict[str, list[str]] = {}
    for c in numbers["claims"]:
        kinds.setdefault(c["verdict"].split(" (")[0], []).append(c["statement"].rstrip("."))
    tally = "; ".join(f"{len(v)} {k}" for k, v in sorted(kinds.items()))
    named = " ".join(
        f"{k.capitalize()}: {'; '.join(kinds[k])}."
        for k in (
            "reproduced",
            *sorted(k for k in kinds if k.startswith("reproduced with")),
            "not reproduced",
            "too few seeds to tell",
            "inconclusive",
        )
        if kinds.get(k)
    )
    family = (numbers.get("families") or {}).get("standard")
    adjusted = (
        f" (paired t-tests, Holm-adjusted over the {family['comparisons']} final designs; "
        f"unadjusted: {raw['better']} better, {raw['worse']} worse, {raw['within noise']} "
        "within noise)"
        if family
        else " (paired 95 % CI of the difference)"
    )
    return (
        f"{len(designs)} final designs (3 methods x 4 scenarios x the finished seeds): "
        f"{search_below} end below the standard leg on the one episode their search saw. On "
        f"the held-out episodes, against the standard leg: {verdicts['better']} better, "
        f"{verdicts['worse']} worse, {verdicts['within noise']} within noise{adjusted}. "
        f"Shapes: {shapes or 'none'}. Joints per leg: "
        f"{joints or 'none'}. Claims: {tally}. {named}"
    ).strip()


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
        "[data/report-numbers.json](data/report-numbers.json) (quoted verbatim). Every "
        "statistic and verdict can be derived again from reproduction.json alone, without the "
        "runs: `python bench/reproduction.py --from-json docs/reproduction.json --out docs`.",
        "",
        f"**Status: {st['finished']} of {st['runs']} runs finished** ({state}). "
        f"Study wall time{' so far' if state != 'complete' else ''}: "
        f"{st['wall_time_h']:.2f} h over {st['sessions']} "
        f"session(s) on a 2-core machine with 2 workers; sum of the finished runs' "
        f"generation times: {st['run_hours']:.2f} h. A killed session counts up to its "
        "last record in `study.json`; where the study shared the machine with other work "
        "(test runs, at a higher priority), neither is the cost of the study alone.",
        "",
        "Settings: the report's four scenarios (`examples/{flat,hilly}-{straight,curved}"
        ".yaml`), 800 control steps of 3 ms, G = 50 generations of 16 x 4 designs, "
        "objective 0.025 x CoT (Eq. 3.2) + 1.0 x deviation (Eq. 3.1), a random start per "
        "seed, shared by the three methods of that seed. The report prints no objective, "
        "deviation or CoT values (only designs), so objectives here have no report "
        "counterpart; its designs do, and its claims.",
        "",
        f"**In short.** {in_short(numbers)}",
        "",
    ]
    stated = families_text(numbers)
    lines += [stated, ""] if stated else []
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
