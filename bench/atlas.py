"""The atlas study (``examples/study-atlas.yaml``): every cell's validated elite, over seeds.

    python bench/atlas.py [STUDY] [--out docs]      # the finished runs (the study may be running)
    python bench/atlas.py --from-json docs/data/atlas.json --out docs   # tables again, no runs

Reads each finished run's ``atlas.json`` (``roachevo.evolve.atlas_validation``: every cell's
elite and the standard leg on the run's 32 held-out episodes) and writes
``docs/data/atlas.json`` and the generated part of ``docs/atlas.md`` (between the
``atlas-study`` markers). The statistics follow the study's design (``roachevo.paired``):

- **A cell against the standard leg**, per scenario and leg model: the per-seed differences of
  validated objectives (each seed's elite and standard share the seed's held-out episodes;
  the replicate is the seed, 6 of them), their mean and t-interval, the exact signed-rank p;
  the scenario and leg model's cells are one Holm family.
- **The report's claims** (:func:`claim_tests`), one number per run (a run is one seed of one
  scenario), so no design is picked by its validated value:

  - ``sphere_vs_cube``, ``sphere_vs_cylinder``: the rigid (0-joint) elites' objectives,
    sphere minus the other shape;
  - ``cylinder_density``: tip density (mass / volume) of the rigid cylinder elite minus the
    rigid sphere elite's [kg/m^3];
  - ``one_joint``: the mean over the three shapes of (1-joint elite minus 0-joint elite);
  - ``springs_hills``: log10 of the spring constant of the 1-joint elites (mean over shapes),
    hilly minus flat, paired by path and seed.

  Each is one signed-rank test over its runs per robot model (``extend`` and ``split``: 24
  runs, 12 pairs for the springs; ``openroach``, the straight paths only: 12 runs, 6 pairs),
  the 15 tests one Holm family ("the atlas claims' tests"); each scenario's mean and
  t-interval (6 seeds) is shown beside it. A model with no finished run is left out.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import study_page  # bench/, beside this file

from roachevo.paired import ALPHA, holm, paired_seeds, verdict
from roachevo.spec.geometry import tip_volume

ROOT = Path(__file__).resolve().parents[1]
FORMAT = "roachevo-atlas-study/1"
SCENARIOS = ("flat-straight", "flat-curved", "hilly-straight", "hilly-curved")
LEGS = ("extend", "split", "openroach")  # the study's robot models (its `legs` axis)
SHAPES = ("cube", "cylinder", "sphere")
FAMILY = "the atlas claims' tests (5 claims x 3 robot models)"
CELL_FAMILY = "Holm over the cells of one scenario and leg model, against the standard leg"
BEGIN, END = "<!-- atlas-study:begin -->", "<!-- atlas-study:end -->"


# -- reading the runs --------------------------------------------------------------------------


def _entry(validation: dict[str, Any], design: dict[str, Any]) -> dict[str, Any]:
    metrics = validation.get("metrics") or {}
    return {
        "objective": validation.get("objective"),
        "failures": validation.get("failures", 0),
        "run_verdict": (validation.get("vs_standard") or {}).get("verdict"),
        "deviation": metrics.get("deviation"),
        "cost_of_transport": metrics.get("cost_of_transport"),
        "distance": metrics.get("distance"),
        "design": {k: design[k] for k in ("height", "width", "mass", "spring_constant")},
    }


def collect(study_root: Path) -> dict[str, Any]:
    """The finished runs' elites and standard legs, by scenario, leg model, cell and seed."""
    status = json.loads((study_root / "study.json").read_text())
    groups: dict[str, dict[str, Any]] = {}
    for run in status["runs"]:
        path = study_root / run["path"] / "atlas.json"
        if not path.is_file():
            continue
        atlas = json.loads(path.read_text())
        key = f"{run['scenario']}/{run['levels']['legs']}"
        group = groups.setdefault(
            key, {"scenario": run["scenario"], "legs": run["levels"]["legs"], "runs": {}}
        )
        cells = {
            c["key"]: _entry(c["validation"], c["design"])
            for c in atlas["cells"]
            if c.get("validation")
        }
        standard = atlas["standard"]
        group["runs"][str(run["seed"])] = {
            "standard": _entry(standard, standard["design"]),
            "cells": cells,
            "episodes": atlas["episodes"],
            "cells_total": atlas["cells_total"],
        }
    return {
        "format": FORMAT,
        "study": {
            "file": "examples/study-atlas.yaml",
            "runs": len(status["runs"]),
            "finished": sum(len(g["runs"]) for g in groups.values()),
            "wall_time_h": float(status.get("wall_time_s", 0.0)) / 3600,
        },
        "groups": dict(sorted(groups.items())),
    }


# -- statistics --------------------------------------------------------------------------------


def _value(run: dict[str, Any] | None, cell: str, field: str = "objective") -> float:
    entry = (run or {}).get("cells", {}).get(cell)
    value = None if entry is None else entry.get(field)
    return math.nan if value is None else float(value)


def cell_tests(group: dict[str, Any]) -> dict[str, Any]:
    """Each cell's elites against the standard leg, paired by seed, Holm over the cells."""
    seeds = sorted(group["runs"], key=int)
    runs = [group["runs"][s] for s in seeds]
    standard = [float(r["standard"]["objective"]) for r in runs]
    keys = sorted({k for r in runs for k in r["cells"]})
    out: dict[str, Any] = {}
    for key in keys:
        mine = [_value(r, key) for r in runs]
        result = paired_seeds(mine, standard)
        finite = [v for v in mine if math.isfinite(v)]
        out[key] = {
            **result.as_dict(),
            "filled": len(finite),
            "median": float(np.median(finite)) if finite else None,
            "failures": sum(int(r["cells"].get(key, {}).get("failures", 0)) for r in runs),
            "_result": result,
        }
    m = len(out)
    for entry, adjusted in zip(out.values(), holm([e["p"] for e in out.values()]), strict=True):
        entry["p_adjusted"] = adjusted
        entry["family"] = CELL_FAMILY
        result = entry.pop("_result")
        reachable = result.min_p is not None and result.min_p * m < ALPHA
        entry["verdict"] = (
            verdict(result, adjusted, reference=float(np.mean(standard)))
            if reachable
            else "too few seeds to tell"
        )
    for key, entry in out.items():
        said = [r["cells"][key].get("run_verdict") for r in runs if key in r["cells"]]
        entry["runs"] = {v: said.count(v) for v in ("better", "worse", "within noise")}
    return {"seeds": [int(s) for s in seeds], "standard_median": float(np.median(standard)),
            "cells": out}  # fmt: skip


def _density(run: dict[str, Any], cell: str) -> float:
    entry = run["cells"].get(cell)
    if entry is None:
        return math.nan
    d = entry["design"]
    shape = cell.split(",")[0]
    return float(d["mass"]) / tip_volume(shape, float(d["height"]), float(d["width"]))


def _mean(values: list[float]) -> float:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.mean(finite)) if len(finite) == len(values) else math.nan


def run_difference(claim: str, run: dict[str, Any]) -> float:
    """The claim's number for one run (NaN where a cell it needs is empty)."""
    if claim == "sphere_vs_cube":
        return _value(run, "sphere,0") - _value(run, "cube,0")
    if claim == "sphere_vs_cylinder":
        return _value(run, "sphere,0") - _value(run, "cylinder,0")
    if claim == "cylinder_density":
        return _density(run, "cylinder,0") - _density(run, "sphere,0")
    if claim == "one_joint":
        return _mean([_value(run, f"{s},1") - _value(run, f"{s},0") for s in SHAPES])
    raise KeyError(claim)


def _log_spring(run: dict[str, Any]) -> float:
    springs = [
        float(run["cells"][f"{s},1"]["design"]["spring_constant"])
        for s in SHAPES
        if f"{s},1" in run["cells"]
    ]
    return float(np.mean(np.log10(springs))) if len(springs) == len(SHAPES) else math.nan


CLAIMS: dict[str, tuple[str, str, bool]] = {
    # name: (what the number is, its unit, whether the claim says it is below 0)
    "sphere_vs_cube": ("sphere minus cube, rigid elites, held-out objective", "-", True),
    "sphere_vs_cylinder": ("sphere minus cylinder, rigid elites, held-out objective", "-", True),
    "cylinder_density": ("cylinder minus sphere tip density, rigid elites", "kg/m^3", False),
    "one_joint": ("1-joint minus 0-joint elite, mean over shapes, held-out objective", "-", True),
    "springs_hills": ("log10 spring constant of the 1-joint elites, hilly minus flat", "-", False),
}


def _claim_values(numbers: dict[str, Any], claim: str, legs: str) -> dict[str, list[float]]:
    groups = numbers["groups"]
    if claim == "springs_hills":
        out = {}
        for path in ("straight", "curved"):
            flat = groups.get(f"flat-{path}/{legs}", {}).get("runs", {})
            hilly = groups.get(f"hilly-{path}/{legs}", {}).get("runs", {})
            seeds = sorted(set(flat) & set(hilly), key=int)
            out[path] = [_log_spring(hilly[s]) - _log_spring(flat[s]) for s in seeds]
        return out
    return {
        name: [
            run_difference(claim, run)
            for _, run in sorted(groups.get(f"{name}/{legs}", {}).get("runs", {}).items())
        ]
        for name in SCENARIOS
    }


def claim_tests(numbers: dict[str, Any]) -> dict[str, Any]:
    """The report's shape, joint and spring claims asked of the atlases (module docstring):
    per claim and leg model, a signed-rank test over the runs' numbers, Holm over all ten."""
    tests: dict[str, dict[str, Any]] = {}
    models = [m for m in LEGS if any(g["legs"] == m for g in numbers["groups"].values())]
    for claim, (what, unit, below) in CLAIMS.items():
        tests[claim] = {}
        for legs in models:
            by_part = _claim_values(numbers, claim, legs)
            pooled = [v for values in by_part.values() for v in values]
            result = paired_seeds(pooled, [0.0] * len(pooled))
            parts = {k: paired_seeds(v, [0.0] * len(v)).as_dict() for k, v in by_part.items() if v}
            tests[claim][legs] = {
                **result.as_dict(),
                "what": what,
                "unit": unit,
                "claim_sign": "negative" if below else "positive",
                "parts": parts,
            }
    flat = [t for c in tests.values() for t in c.values()]
    for test, adjusted in zip(flat, holm([t["p"] for t in flat]), strict=True):
        test["p_adjusted"] = adjusted
        test["family"] = FAMILY
        test["verdict"] = _claim_verdict(test, adjusted, len(flat))
    return tests


def _claim_verdict(test: dict[str, Any], adjusted: float | None, family: int) -> str:
    """``reproduced`` / ``opposite`` when the pooled test is below ALPHA after Holm (the sign
    the claim says, or the other), else ``too few runs to tell`` (the smallest p its runs can
    give, times the family's size, is not below ALPHA) or ``within noise``."""
    if test["n"] < 2 or test["mean"] is None:
        return "not testable yet"
    if adjusted is not None and adjusted < ALPHA and test["mean"] != 0.0:
        said = (test["mean"] < 0) == (test["claim_sign"] == "negative")
        return "reproduced" if said else "opposite"
    if test["min_p"] is not None and test["min_p"] * family >= ALPHA:
        return "too few runs to tell"
    return "within noise"


def restate(numbers: dict[str, Any]) -> dict[str, Any]:
    """Every statistic of the page from the collected numbers (also ``--from-json``)."""
    for group in numbers["groups"].values():
        group["tests"] = study_page.compact(cell_tests(group))
    numbers["claims"] = study_page.compact(claim_tests(numbers))
    return numbers


# -- the page ----------------------------------------------------------------------------------


def _pct(mean: float | None, reference: float) -> str:
    return "-" if mean is None else f"{100.0 * mean / reference:+.1f} %"


def cell_table(numbers: dict[str, Any], legs: str) -> list[str]:
    """One leg model: a row per cell, a column per scenario (mean per-seed difference from
    the standard leg, in % of the standard's median, and the Holm verdict)."""
    groups = {n: numbers["groups"].get(f"{n}/{legs}") for n in SCENARIOS}
    present = [n for n, g in groups.items() if g]
    if not present:
        return [f"No {legs} run has finished yet."]
    head = "| cell | " + " | ".join(
        f"{n} ({len(groups[n]['tests']['seeds'])} seeds)" for n in present
    )
    lines = [head + " |", "|---" * (len(present) + 1) + "|"]
    keys = sorted({k for n in present for k in groups[n]["tests"]["cells"]})
    for key in keys:
        row = [f"`{key}`"]
        for name in present:
            tests = groups[name]["tests"]
            t = tests["cells"].get(key)
            if t is None:
                row.append("empty")
                continue
            ref = tests["standard_median"]
            ci = t["ci"]
            text = _pct(t["mean"], ref)
            text += f" [{_pct(ci[0], ref)}, {_pct(ci[1], ref)}]" if ci else ""
            runs = t["runs"]
            text += f"; runs {runs['better']}/{runs['worse']}/{runs['within noise']}"
            text += f"; {t['failures']} failed" if t["failures"] else ""
            if t["verdict"] in ("better", "worse"):
                text += f"; **{t['verdict']}** over seeds"
            row.append(text)
        lines.append("| " + " | ".join(row) + " |")
    return lines


def _number(value: float | None, unit: str) -> str:
    if value is None:
        return "-"
    return f"{value:+.3g}" + ("" if unit == "-" else f" {unit}")


def claim_table(numbers: dict[str, Any]) -> list[str]:
    lines = [
        "| claim's number | legs | mean over runs [95 % CI] | runs | signed-rank p / Holm "
        "| verdict | per part (mean, 6 seeds) |",
        "|---|---|---|---|---|---|---|",
    ]
    for by_legs in numbers["claims"].values():
        for legs, t in by_legs.items():
            ci = t["ci"]
            interval = "-" if not ci else f"[{_number(ci[0], '-')}, {_number(ci[1], '-')}]"
            p = "-" if t["p"] is None else f"{t['p']:.2g} / {t['p_adjusted']:.2g}"
            parts = "; ".join(f"{k} {_number(v['mean'], '-')}" for k, v in t["parts"].items())
            lines.append(
                f"| {t['what']} ({t['unit']}; the claim: {t['claim_sign']}) | {legs} | "
                f"{_number(t['mean'], '-')} {interval} | {t['n']} | {p} | {t['verdict']} | "
                f"{parts} |"
            )
    return lines


def section(numbers: dict[str, Any]) -> str:
    study = numbers["study"]
    lines = [
        BEGIN,
        "",
        "_Generated by `python bench/atlas.py` from "
        f"[`docs/data/atlas.json`](data/atlas.json): {study['finished']} of {study['runs']} "
        f"runs of `{study['file']}` finished._",
        "",
    ]
    for legs in LEGS:
        lines += [
            f"### Every cell against the standard leg, `joint_placement: {legs}`",
            "",
            "Mean per-seed difference of the held-out objective, elite minus standard leg, in "
            "% of the standard's median (below 0: better), with its t-interval over seeds; "
            "then the runs' own verdicts, better/worse/within noise (each run: 32 paired "
            "held-out episodes, Holm over its cells); failed held-out episodes (a flip) summed "
            "over seeds. Across seeds the cells are one Holm family: with 6 seeds the "
            "signed-rank test reaches at best p = 2 / 2^6 = 0.031, times 12 cells, so no cell "
            "can be called better or worse over seeds (it would be marked in bold).",
            "",
            *cell_table(numbers, legs),
            "",
        ]
    lines += [
        "### The report's claims, asked of the atlases",
        "",
        f"One number per run (module docstring of `bench/atlas.py`); Holm over {FAMILY}. "
        "`openroach` is OpenRoACH's drivetrain (two DC gearmotors, split joints, 0.6 Hz), on the "
        "straight paths only.",
        "",
        *claim_table(numbers),
        "",
        END,
    ]
    return "\n".join(lines)


def write(numbers: dict[str, Any], out: Path) -> str:
    return study_page.write(
        numbers, out, "atlas", (BEGIN, END), section(numbers), "The atlas study", "The design atlas"
    )


def main(argv: list[str] | None = None) -> int:
    publish = lambda numbers, out: write(restate(numbers), out)  # noqa: E731
    return study_page.main(argv, __doc__, ROOT / "studies" / "atlas", FORMAT, collect, publish)


if __name__ == "__main__":
    raise SystemExit(main())
