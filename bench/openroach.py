"""The OpenRoACH study (``examples/study-openroach.yaml``): the report's questions on the real
robot's drivetrain, answered from the runs' validated fronts.

    python bench/openroach.py [STUDY_DIR] [--out docs]      # the finished runs
    python bench/openroach.py --from-json docs/data/openroach.json --out docs

Each run searched a front of two metrics (the spec's ``objective.metrics``) and validated up to
``top_k`` of its members and the standard leg on 32 held-out episodes
(``roachevo.evolve.validation``, ``front`` section). Per scenario this writes
``docs/data/openroach.json`` and the generated tables of ``docs/openroach.md`` (between the
``openroach-study`` markers):

- **Which tip shape, do joints help** (validated fronts): the primitives and joint counts of
  the members still on the front after validation, per arm, counted over seeds; and the
  tip sizes, masses and speeds they have.
- **Does the gait co-design gain** (``tipsgait`` against ``tips``): the validated front's
  hypervolume under the scenario's common reference (``roachevo.report.compare_fronts.
  hypervolume_under``; larger is better), paired by seed (the arms of a seed share its start
  and its held-out episodes), exact signed-rank test and t-interval (``roachevo.paired``); a
  scenario's one comparison is its own family, as in ``roachevo study``'s report.
- **How far the standard leg is from the front**: per run, the members that dominate it on the
  held-out means, those better in both metrics by the paired per-episode tests (Holm within
  the run), and the *margin*: the largest fraction by which one member beats the standard in
  every metric at once, ``max_f min_m (1 - f_m / s_m)`` (positive: dominated).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import study_page  # bench/, beside this file
import yaml

from roachevo.paired import paired_seeds, verdict
from roachevo.report.compare_fronts import hypervolume_under

ROOT = Path(__file__).resolve().parents[1]
FORMAT = "roachevo-openroach-study/1"
ARMS = ("tips", "tipsgait")
BEGIN, END = "<!-- openroach-study:begin -->", "<!-- openroach-study:end -->"


# -- reading the runs --------------------------------------------------------------------------


def _member(d: dict[str, Any], metrics: list[str]) -> dict[str, Any]:
    design = d["design"]
    return {
        "design": design,
        "means": [float(d["metrics"][m]) for m in metrics],
        "speed": d["metrics"].get("speed"),
        "failures": d["failures"],
        "on_front": bool(d.get("on_front")),
        "both_better": all(
            (d.get("metric_vs_standard") or {}).get(m, {}).get("verdict") == "better"
            for m in metrics
        ),
    }


def _run(root: Path, entry: dict[str, Any]) -> dict[str, Any] | None:
    run_dir = root / entry["path"]
    path = run_dir / "validation.json"
    if not path.is_file():
        return None
    validation = json.loads(path.read_text())
    spec = yaml.safe_load((run_dir / "spec.yaml").read_text())
    metrics = list(spec["objective"]["metrics"])
    designs = validation["designs"]
    standard = next(d for d in designs if d["role"] == "standard")
    return {
        "metrics": metrics,
        "reference": [float(spec["objective"]["reference"][m]) for m in metrics],
        "members": [_member(d, metrics) for d in designs if d["role"] != "standard"],
        "standard": _member(standard, metrics),
        "episodes": validation["episodes"],
    }


def collect(root: Path) -> dict[str, Any]:
    """The finished runs' validated designs, by scenario, arm and seed."""
    status = json.loads((root / "study.json").read_text())
    scenarios: dict[str, dict[str, Any]] = {}
    for entry in status["runs"]:
        run = _run(root, entry)
        if run is None:
            continue
        arm = entry["levels"]["genes"]
        scenario = scenarios.setdefault(entry["scenario"], {a: {} for a in ARMS})
        scenario[arm][str(entry["seed"])] = run
    return {
        "format": FORMAT,
        "study": {
            "file": "examples/study-openroach.yaml",
            "runs": len(status["runs"]),
            "finished": sum(len(a) for s in scenarios.values() for a in s.values()),
            "wall_time_h": float(status.get("wall_time_s", 0.0)) / 3600,
        },
        "scenarios": dict(sorted(scenarios.items())),
    }


# -- statistics --------------------------------------------------------------------------------


def _front(run: dict[str, Any]) -> list[dict[str, Any]]:
    return [m for m in run["members"] if m["on_front"] and not m["failures"]]


def margin(run: dict[str, Any]) -> float:
    """``max_f min_m (1 - f_m / s_m)`` over the validated front (module docstring)."""
    s = run["standard"]["means"]
    values = [min(1.0 - f / b for f, b in zip(m["means"], s, strict=True)) for m in _front(run)]
    return max(values) if values else math.nan


def _common_reference(runs: list[dict[str, Any]]) -> list[float]:
    refs = np.array([r["reference"] for r in runs], dtype=float)
    return [float(v) for v in refs.max(axis=0)]


def hypervolume(run: dict[str, Any], reference: list[float]) -> float:
    points = np.array([m["means"] for m in _front(run)], dtype=float)
    return hypervolume_under(points, reference) if len(points) else 0.0


def _counts(runs: list[dict[str, Any]], key: str) -> dict[str, int]:
    out: dict[str, int] = {}
    for run in runs:
        for m in _front(run):
            value = str(m["design"].get(key))
            out[value] = out.get(value, 0) + 1
    return dict(sorted(out.items()))


def _range(runs: list[dict[str, Any]], key: str) -> list[float] | None:
    values = [float(m["design"][key]) for r in runs for m in _front(r) if key in m["design"]]
    return [min(values), max(values)] if values else None


def arm_summary(arm: dict[str, dict[str, Any]], reference: list[float]) -> dict[str, Any]:
    runs = [arm[s] for s in sorted(arm, key=int)]
    speeds = [m["speed"] for r in runs for m in _front(r) if m["speed"] is not None]
    return {
        "seeds": [int(s) for s in sorted(arm, key=int)],
        "front_members": sum(len(_front(r)) for r in runs),
        "primitives": _counts(runs, "primitive"),
        "joints": _counts(runs, "joints"),
        "ranges": {k: _range(runs, k) for k in ("height", "width", "mass", "gait_frequency")},
        "speed": [min(speeds), max(speeds)] if speeds else None,
        "hypervolume": [hypervolume(r, reference) for r in runs],
        "margin": [margin(r) for r in runs],
        "dominating": [
            sum(
                1
                for m in _front(r)
                if all(f < b for f, b in zip(m["means"], r["standard"]["means"], strict=True))
            )
            for r in runs
        ],
        "both_better": [sum(1 for m in _front(r) if m["both_better"]) for r in runs],
    }


def scenario_tests(scenario: dict[str, Any]) -> dict[str, Any]:
    """Per scenario: each arm's fronts, and tipsgait against tips paired by seed."""
    runs = [r for arm in scenario.values() for r in arm.values()]
    reference = _common_reference(runs)
    arms = {a: arm_summary(scenario[a], reference) for a in ARMS if scenario.get(a)}
    out: dict[str, Any] = {"reference": reference, "metrics": runs[0]["metrics"], "arms": arms}
    if len(arms) == len(ARMS):
        seeds = sorted(set(scenario["tips"]) & set(scenario["tipsgait"]), key=int)
        gait = [hypervolume(scenario["tipsgait"][s], reference) for s in seeds]
        tips = [hypervolume(scenario["tips"][s], reference) for s in seeds]
        result = paired_seeds(gait, tips)
        out["gait_gain"] = {
            **result.as_dict(),
            "seeds": [int(s) for s in seeds],
            "p_adjusted": result.p,
            "family": "the scenario's one comparison (tips+gait against tips)",
            "verdict": verdict(
                result, result.p, reference=float(np.mean(tips)), lower_is_better=False
            ),
        }
    return out


def restate(numbers: dict[str, Any]) -> dict[str, Any]:
    numbers["tests"] = {
        name: study_page.compact(scenario_tests(s)) for name, s in numbers["scenarios"].items()
    }
    return numbers


# -- the page ----------------------------------------------------------------------------------


def _mm(r: list[float] | None, scale: float, unit: str) -> str:
    return "-" if not r else f"{r[0] * scale:.3g}-{r[1] * scale:.3g} {unit}"


def _spread(values: list[float], pct: bool = False) -> str:
    finite = [v for v in values if math.isfinite(v)]
    if not finite:
        return "-"
    k = 100.0 if pct else 1.0
    unit = " %" if pct else ""
    return (
        f"median {np.median(finite) * k:.3g}{unit} ({min(finite) * k:.3g} to {max(finite) * k:.3g})"
    )


def arm_rows(name: str, t: dict[str, Any]) -> list[str]:
    lines = [
        "| arm | seeds | front members | primitives | joints | tip height | tip width | tip "
        "mass | gait | speed [m/s] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for arm, a in t["arms"].items():
        prims = ", ".join(f"{k} {v}" for k, v in a["primitives"].items())
        joints = ", ".join(f"{k}: {v}" for k, v in a["joints"].items())
        r = a["ranges"]
        speed = "-" if not a["speed"] else f"{a['speed'][0]:.3f}-{a['speed'][1]:.3f}"
        lines.append(
            f"| {arm} | {len(a['seeds'])} | {a['front_members']} | {prims} | {joints} | "
            f"{_mm(r['height'], 1e3, 'mm')} | {_mm(r['width'], 1e3, 'mm')} | "
            f"{_mm(r['mass'], 1e3, 'g')} | {_mm(r['gait_frequency'], 1, 'Hz')} | {speed} |"
        )
    return lines


def standard_rows(t: dict[str, Any]) -> list[str]:
    lines = [
        "| arm | front members dominating it (per seed) | better in both metrics, paired "
        "per episode (per seed) | margin over it | validated hypervolume |",
        "|---|---|---|---|---|",
    ]
    for arm, a in t["arms"].items():
        lines.append(
            f"| {arm} | {a['dominating']} | {a['both_better']} | "
            f"{_spread(a['margin'], pct=True)} | {_spread(a['hypervolume'])} |"
        )
    return lines


def gait_line(t: dict[str, Any]) -> str:
    g = t.get("gait_gain")
    if not g:
        return "Tips+gait against tips: not both arms have finished seeds yet."
    ci = g["ci"]
    interval = f" [{ci[0]:+.3g}, {ci[1]:+.3g}]" if ci else ""
    p = "-" if g["p"] is None else f"{g['p']:.3g}"
    return (
        f"Tips+gait minus tips, validated hypervolume: {g['mean']:+.3g}{interval} over "
        f"{g['n']} seeds ({g['positive']} higher, {g['negative']} lower; exact signed-rank p "
        f"{p}, at best {g['min_p']:.3g} with these seeds): **{g['verdict']}**."
    )


def section(numbers: dict[str, Any]) -> str:
    st = numbers["study"]
    lines = [
        BEGIN,
        "",
        f"_Generated by `python bench/openroach.py` from "
        f"[`docs/data/openroach.json`](data/openroach.json): {st['finished']} of {st['runs']} "
        f"runs of `{st['file']}` finished._",
        "",
    ]
    for name, t in numbers["tests"].items():
        ref = ", ".join(f"{m} {r:.3g}" for m, r in zip(t["metrics"], t["reference"], strict=True))
        lines += [
            f"### {name}",
            "",
            f"Front metrics {', '.join(t['metrics'])} (lower is better); common reference "
            f"point {ref}. The validated fronts' members:",
            "",
            *arm_rows(name, t),
            "",
            "The standard leg against the validated fronts:",
            "",
            *standard_rows(t),
            "",
            gait_line(t),
            "",
        ]
    lines.append(END)
    return "\n".join(lines)


def write(numbers: dict[str, Any], out: Path) -> str:
    return study_page.write(
        numbers,
        out,
        "openroach",
        (BEGIN, END),
        section(numbers),
        "The study's numbers",
        "OpenRoACH: the report's questions on the real drivetrain",
    )


def main(argv: list[str] | None = None) -> int:
    publish = lambda numbers, out: write(restate(numbers), out)  # noqa: E731
    return study_page.main(argv, __doc__, ROOT / "studies" / "openroach", FORMAT, collect, publish)


if __name__ == "__main__":
    raise SystemExit(main())
