"""The report's claims, each answered from the reproduction's numbers by a fixed rule.

Every claim of ``docs/data/report-numbers.json`` gets a verdict: ``reproduced``, ``not
reproduced``, ``too few seeds to tell`` (the tests behind it could not reach 0.05 after
adjustment, or could not see a 1 % difference), ``not testable yet`` (too few finished starts,
or no final design of the kind the claim is about: a claim about choices, and each side of a
comparison, needs ``MIN_SEEDS``), ``measured`` (the report gives no number to hold the
measurement against) or ``not testable`` (a judgement, a picture, a hypothesis). The rule and
the measurement travel with the verdict into the document. Used by ``bench/reproduction.py``.

Statistics follow the design of the study (``roachevo.paired``, ``roachevo.report.pairwise``):

- The methods of one seed share their random start and their held-out episodes, so methods
  are compared **paired by seed** (mean per-seed difference, t-interval, exact signed-rank
  p, sign test beside it); the replicate is the seed, never an episode.
- The page's tests are three **families**, each Holm-adjusted (:func:`adjust_page`): the
  claims' tests (:data:`CLAIMS_FAMILY`: the held-out method comparisons, Eq. 3.3 against
  Eq. 3.1, the tip-size tests and the CoT-deviation correlations), the search-objective
  comparisons (:data:`SEARCH_FAMILY`, shown, no claim rests on them), and the final designs
  against the standard leg on held-out episodes (:data:`STANDARD_FAMILY`).
- Each claim is one function ``claim(scen, numbers)`` in :data:`RULES` (``scen`` is
  ``numbers["scenarios"]``). The claims that wait for designs no final design has (spheres,
  joints, springs, cylinder density) read only ``numbers`` today; an ``atlas`` section of
  ``numbers`` (``docs/data/atlas.json``) can be read by the same functions when it exists.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import reproduction_atlas  # bench/, beside this file

from roachevo import stats
from roachevo.paired import ALPHA, holm
from roachevo.report import pairwise
from roachevo.spec.geometry import tip_volume

ROOT = Path(__file__).resolve().parents[1]
METHODS = {
    "reinforce": "REINFORCE",
    "actor_critic": "Actor-Critic",
    "hill_climb": "Hill-Climbing (Baseline)",
}
RL = ("reinforce", "actor_critic")
FLAT, HILLY = ("flat-straight", "flat-curved"), ("hilly-straight", "hilly-curved")
MIN_SEEDS = 3  # a claim about choices over starts needs at least this many finished starts
SIMILAR = 0.01  # a 'similar results' claim: the CI of the difference within ± 1 % of the objective
HELD_OUT = "held-out objective (32 episodes of the scenario's robust variant)"
LINEAR_R = 0.5  # 'roughly linear': Pearson r at least this, beyond noise, in every scenario
CLAIMS_FAMILY = "the claims' tests on this page"
SEARCH_FAMILY = "the search-objective comparisons of methods on this page"
STANDARD_FAMILY = "the final designs against the standard leg on their held-out episodes"
TOO_FEW = "too few seeds to tell"
Claim = tuple[str, str, str]  # verdict, rule, measurement


def pair(
    a_label: str,
    a: list[float],
    b_label: str,
    b: list[float],
    quantity: str,
    seeds: tuple[list[int], list[int]] | None = None,
    **options: Any,
) -> dict[str, Any]:
    """``roachevo compare``'s statistics of a vs b (lower is better unless ``options`` say
    ``higher_is_better``): paired by seed when ``seeds`` match, else unpaired; a side without
    a value (every run failed) gives a pair without a result. Other ``options`` are set on
    the pair for its words (``replicates``, ``paired_label``, ``pairing``,
    ``resolution_reference``)."""
    if not a or not b:
        return {
            "a": a_label,
            "b": b_label,
            "objective": quantity,
            "n_a": len(a),
            "n_b": len(b),
            "difference": None,
            "ci": None,
            "p": None,
            "min_p": None,
            "verdict": "not tested",
            "within_noise": None,
            "cliffs_delta": None,
            "sentence": f"{a_label} vs {b_label}: no result (a side has no working "
            f"design) on the {quantity}",
        }
    sa, sb = seeds if seeds is not None else (list(range(len(a))), list(range(len(b))))
    higher = bool(options.pop("higher_is_better", False))
    out = pairwise.compare_samples(
        pairwise.Sample(a_label, tuple(a), tuple(sa)),
        pairwise.Sample(b_label, tuple(b), tuple(sb)),
        quantity,
        higher_is_better=higher,
    )
    out.update(options)
    return pairwise.adjust_family([out])[0]


def method_pairs(methods: dict[str, Any]) -> dict[str, list[dict[str, Any]]]:
    """Each RL method against hill climbing, and actor-critic against REINFORCE, on the
    search objective and on the held-out objective, paired by seed."""
    out: dict[str, list[dict[str, Any]]] = {"search": [], "held_out": []}
    for rl in RL:
        for other in ("hill_climb",) + (("reinforce",) if rl == "actor_critic" else ()):
            a, b = methods.get(rl), methods.get(other)
            if a is None or b is None:
                continue
            out["search"].append(
                pair(
                    METHODS[rl],
                    a["search_objective"],
                    METHODS[other],
                    b["search_objective"],
                    "search objective",
                    (a["seeds"], b["seeds"]),
                )
            )
            ha, hb = a["held_out"], b["held_out"]
            if ha and hb and ha["seeds"] and hb["seeds"]:
                out["held_out"].append(
                    pair(
                        METHODS[rl],
                        ha["objective"],
                        METHODS[other],
                        hb["objective"],
                        "held-out objective",
                        (ha["seeds"], hb["seeds"]),
                    )
                )
    return out


def eq31_objectives(entry: dict[str, Any]) -> tuple[list[float], list[int]]:
    """A transfer entry's held-out Eq. 3.1 objective per seed, 0.025 CoT + deviation from its
    held-out metric means, and the seeds."""
    rows = [r for r in entry["runs"] if r["metrics"]]
    values = [0.025 * r["metrics"]["cost_of_transport"] + r["metrics"]["deviation"] for r in rows]
    return values, [r["seed"] for r in rows]


def eq33_pair(mine: dict[str, Any], theirs: dict[str, Any]) -> dict[str, Any]:
    """Actor-critic with Eq. 3.3 against Eq. 3.1 on the held-out Eq. 3.1 objective, paired by
    seed (the transfer entries of both groups on robust-flat-straight)."""
    a, sa = eq31_objectives(mine)
    b, sb = eq31_objectives(theirs)
    return pair(
        "Actor-Critic, Eq. 3.3",
        a,
        "Actor-Critic, Eq. 3.1",
        b,
        "held-out Eq. 3.1 objective",
        (sa, sb),
    )


# -- the page's families of tests ----------------------------------------------------------------


def claim_tests(numbers: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The claims' tests that are not method comparisons, by name: the tip sizes on flat
    against hilly ground (paired by method, path and seed), the flat finals against the
    standard leg, the springs where enough finals have joints, the CoT-deviation
    correlation per scenario."""
    scen = numbers["scenarios"]
    standard = numbers.get("standard_design") or {}
    out: dict[str, dict[str, Any]] = {}
    for key in ("height", "mass"):
        out[f"flat_vs_hilly:{key}"] = _flat_vs_hilly(scen, key)
        if key in standard:
            out[f"flat_vs_standard:{key}"] = _flat_vs_standard(scen, key, float(standard[key]))
    springs = _springs(scen)
    if springs is not None:
        out["springs:hilly_vs_flat"] = springs
    for name, s in scen.items():
        test = _correlation(s)
        if test is not None:
            out[f"linear:{name}"] = test
    return out


def _keyed(scen: dict, names: tuple[str, ...], key: str) -> dict[int, float]:
    """RL finals' ``key`` by run: method, path (straight 0, curved 1) and seed in one int."""
    out = {}
    for path, name in enumerate(names):
        for i, method in enumerate(RL):
            m = scen[name]["methods"].get(method) or {}
            if len(m.get("designs", [])) != len(m.get("seeds", [])):
                continue  # a run without a final design: its seeds do not line up
            for seed, design in zip(m["seeds"], m["designs"], strict=True):
                out[(i * 2 + path) * 1000 + seed] = float(design[key])
    return out


def _flat_vs_hilly(scen: dict, key: str) -> dict[str, Any]:
    """Reading 1 of the tip claims: hilly finals' ``key`` against flat ones', paired by run
    (the same method, path and seed: the same random start)."""
    hilly, flat = _keyed(scen, HILLY, key), _keyed(scen, FLAT, key)
    codes = sorted(hilly.keys() & flat.keys()) if hilly.keys() != flat.keys() else sorted(hilly)
    return pair(
        "hilly",
        [hilly[c] for c in codes],
        "flat",
        [flat[c] for c in codes],
        f"tip {key} [{'kg' if key == 'mass' else 'm'}]",
        (codes, codes),
        higher_is_better=True,
        replicates="runs (method, path, seed)",
        paired_label="paired by method, path and seed",
        pairing=f"{len(codes)} runs of the RL methods, each flat one against the hilly one of "
        "its method, path and seed",
        resolution_reference=None,
    )


def _flat_vs_standard(scen: dict, key: str, standard: float) -> dict[str, Any]:
    """Reading 2: the RL methods' flat finals' ``key`` against the standard leg's."""
    values = list(_keyed(scen, FLAT, key).values())
    index = list(range(len(values)))
    return pair(
        "flat finals",
        values,
        "standard leg",
        [standard] * len(values),
        f"tip {key} [{'kg' if key == 'mass' else 'm'}]",
        (index, index),
        replicates="flat final designs",
        paired_label="each against the standard leg",
        pairing=f"{len(values)} flat final designs of the RL methods, each against the "
        f"standard leg's {standard:g}",
        resolution_reference=None,
    )


def _springs(scen: dict) -> dict[str, Any] | None:
    """The spring constants of jointed RL finals, hilly against flat (unpaired: the jointed
    finals of the two grounds need not share runs); None until each side has 2 MIN_SEEDS."""

    def values(names: tuple[str, ...]) -> list[float]:
        return [float(d["spring_constant"]) for d in _designs(scen, names, RL) if d["joints"] > 0]

    hilly, flat = values(HILLY), values(FLAT)
    if min(len(hilly), len(flat)) < 2 * MIN_SEEDS:
        return None
    return pair(
        "hilly",
        hilly,
        "flat",
        flat,
        "spring constant [N m/rad]",
        None,
        higher_is_better=True,
        resolution_reference=None,
    )


def _correlation(s: dict) -> dict[str, Any] | None:
    """Pearson's r of the held-out CoT and deviation of a scenario's final designs, its 95 %
    interval (Fisher's z) and two-sided p (``scipy.stats.pearsonr``)."""
    points = [
        (m["cost_of_transport"], m["deviation"])
        for v in s["methods"].values()
        for m in (v.get("held_out") or {}).get("metrics", [])
    ]
    if len(points) < 4:
        return None
    from scipy.stats import pearsonr

    x, y = np.array(points).T
    result = pearsonr(x, y)
    ci = result.confidence_interval(0.95)
    return {
        "test": "Pearson r, two-sided t-test; 95 % interval by Fisher's z",
        "n": len(points),
        "r": float(result.statistic),
        "ci": [float(ci.low), float(ci.high)],
        "p": float(result.pvalue),
        "min_p": 0.0,  # a continuous test: no floor
    }


def adjust_page(numbers: dict[str, Any]) -> dict[str, Any]:
    """Holm-adjust the page's three families in place (module docstring) and say what each
    is: ``numbers["families"]``."""
    scen = numbers["scenarios"]
    eq = numbers.get("eq3_3") or {}
    tests = numbers.get("claim_tests", {})
    claims_members = [p for s in scen.values() for p in s["pairs"]["held_out"]]
    claims_members += [eq["pair"]] if eq.get("pair") else []
    claims_members += list(tests.values())
    pairwise.adjust_family(claims_members, CLAIMS_FAMILY)
    search = [p for s in scen.values() for p in s["pairs"]["search"]]
    pairwise.adjust_family(search, SEARCH_FAMILY)
    standard = [
        t
        for s in scen.values()
        for m in s["methods"].values()
        for t in (m.get("held_out") or {}).get("paired", [])
        if t
    ]
    adjusted = holm([t.get("p") for t in standard])
    size = sum(a is not None for a in adjusted)
    for t, p_adjusted in zip(standard, adjusted, strict=True):
        raw = t.get("p")
        if raw is not None:  # the paired t-test's own verdict: its 95 % interval excludes 0
            sign = "better" if t["difference"] < 0 else "worse"
            t["verdict_unadjusted"] = (
                sign if raw < ALPHA and t["difference"] != 0 else ("within noise")
            )
        t["p_adjusted"] = p_adjusted
        t["family"] = pairwise.family_text(size, STANDARD_FAMILY)
        if p_adjusted is not None:
            below = p_adjusted < ALPHA and t["difference"] != 0.0
            sign = "better" if t["difference"] < 0 else "worse"
            t["verdict"] = sign if below else "within noise"
    for s in scen.values():
        for m in s["methods"].values():
            h = m.get("held_out")
            if h:
                h["beats_standard"] = sum(1 for t in h["paired"] if t and t["verdict"] == "better")
                h["loses_to_standard"] = sum(
                    1 for t in h["paired"] if t and t["verdict"] == "worse"
                )
    families = {
        "claims": (CLAIMS_FAMILY, claims_members),
        "search": (SEARCH_FAMILY, search),
        "standard": (STANDARD_FAMILY, standard),
    }
    numbers["families"] = {
        key: {
            "of": what,
            "method": "Holm",
            "comparisons": sum(m.get("p") is not None for m in members),
            "text": pairwise.family_text(sum(m.get("p") is not None for m in members), what),
        }
        for key, (what, members) in families.items()
    }
    return numbers


def verdict_of(holds: bool, enough: bool) -> str:
    if not enough:
        return f"not testable yet (fewer than {MIN_SEEDS} finished starts somewhere)"
    return "reproduced" if holds else "not reproduced"


def pairs_verdict(pairs: list[dict[str, Any]]) -> tuple[str, str]:
    """From the pairs' verdicts after Holm over the claims' family: 'reproduced' when every
    pair is better; 'not reproduced' when one goes the other way beyond noise, or all could
    have seen 1 % and did not; 'too few seeds to tell' when a pair's test could not; 'not
    testable yet' below ``MIN_SEEDS`` seeds a side."""
    tested = [p for p in pairs if p.get("p") is not None and min(p["n_a"], p["n_b"]) >= MIN_SEEDS]
    if not pairs or len(tested) < len(pairs):
        return "not testable yet", f"fewer than {MIN_SEEDS} finished seeds per method somewhere"
    count = {v: sum(p["verdict"] == v for p in tested) for v in ("better", "worse", TOO_FEW)}
    lower = sum((p["difference"] or 0.0) < 0 for p in tested)
    said = (
        f"after Holm, {count['better']} of {len(tested)} comparisons favour it beyond noise, "
        f"{count['worse']} go the other way, {count[TOO_FEW]} cannot tell with these seeds "
        f"(the mean per-seed difference favours it in {lower} of {len(tested)})"
    )
    if count["better"] == len(tested):
        return "reproduced", said
    if count["worse"]:
        return "not reproduced", said
    if count[TOO_FEW]:
        least = min(p["min_p_adjusted"] for p in tested if p.get("min_p_adjusted") is not None)
        return TOO_FEW, f"{said}; the smallest adjusted p any of them can reach is {least:.3g}"
    return "not reproduced", said + "; each could have seen 1 %"


def ci_text(p: dict[str, Any]) -> str:
    return "n/a" if not p.get("ci") else f"{p['ci']['low']:+.3g} to {p['ci']['high']:+.3g}"


def short(p: dict[str, Any]) -> str:
    """One comparison in brief: the difference and its interval, the design and test, the
    raw and adjusted p, the power, the verdict."""
    if p.get("difference") is None or p.get("p") is None:
        return f"{p['a']} vs {p['b']}: no result"
    design = "paired" if p["design"] == pairwise.PAIRED else "unpaired"
    test = "signed-rank" if design == "paired" else "Mann-Whitney"
    detectable = "" if p.get("detectable") is None else f", detectable {p['detectable']:.2g}"
    return (
        f"{p['a']} - {p['b']} = {p['difference']:+.3g} [{ci_text(p)}] ({design}, "
        f"n {p['n']}; {test} p {p['p']:.3g}, Holm {p['p_adjusted']:.3g}{detectable}: "
        f"{p['verdict']})"
    )


def _designs(scen: dict, names: tuple[str, ...], methods: tuple[str, ...]) -> list[dict]:
    return [
        d
        for n in names
        for m in methods
        for d in (scen[n]["methods"].get(m) or {}).get("designs", [])
    ]


def counts_of(designs: list[dict], key: str) -> dict[Any, int]:
    out: dict[Any, int] = {}
    for d in designs:
        out[d[key]] = out.get(d[key], 0) + 1
    return out


def majority(counts: dict[Any, int]) -> Any:
    best = max(counts.values(), default=0)
    winners = [k for k, v in counts.items() if v == best]
    return winners[0] if len(winners) == 1 and best > 0 else None


def _counts_text(counts: dict[Any, int], key: str) -> str:
    """``cube: 2, sphere: 1`` or ``0 joints: 1, 1 joint: 2``."""
    items = sorted(counts.items(), key=lambda kv: str(kv[0]))
    if key == "joints":
        return ", ".join(f"{k} joint{'' if k == 1 else 's'}: {v}" for k, v in items) or "none"
    return ", ".join(f"{k}: {v}" for k, v in items) or "none"


def _tried(name: str, explored: dict, key: str, want: Any, methods: tuple[str, ...]) -> str:
    """``want``'s search evaluations in scenario ``name`` (the methods pooled) and its best
    search objective beside the best of any other choice."""
    cells: dict[str, dict[str, Any]] = {}
    for m in methods:
        for choice, c in (explored.get(m) or {}).get(key, {}).items():
            cell = cells.setdefault(choice, {"evaluations": 0, "best": None})
            cell["evaluations"] += c["evaluations"]
            if c["best"] is not None and (cell["best"] is None or c["best"] < cell["best"]):
                cell["best"] = c["best"]
    if not cells:
        return ""
    mine = cells.get(str(want), {"evaluations": 0, "best": None})
    others = [c["best"] for k, c in cells.items() if k != str(want) and c["best"] is not None]
    best = "none" if mine["best"] is None else f"{mine['best']:.4f}"
    rest = f"{min(others):.4f}" if others else "none"
    total = sum(c["evaluations"] for c in cells.values())
    return (
        f"{name}: {key} = {want} in {mine['evaluations']} of {total} search evaluations, "
        f"best search objective {best} (other choices' best {rest})"
    )


# -- one function per claim (or pair of claims read from one measurement) -----------------------


def _held_out_pairs(scen: dict, side: str, method: str) -> list[tuple[str, dict[str, Any]]]:
    """(scenario, pair) for every held-out pair whose ``side`` ('a' or 'b') is ``method``."""
    return [
        (name, p)
        for name, s in scen.items()
        for p in s["pairs"]["held_out"]
        if p[side] == METHODS[method]
    ]


def _named(pairs: list[tuple[str, dict[str, Any]]]) -> str:
    return "; ".join(f"{name}: {short(p)}" for name, p in pairs)


PAIRED_RULE = (
    f"{HELD_OUT}, paired by seed (mean per-seed difference, t-interval, exact signed-rank p), "
    "Holm-adjusted over the claims' tests of this page: reproduced when every comparison "
    "favours it after adjustment, too few seeds to tell when a comparison could not reach "
    "0.05 or see 1 %"
)


def rl_beats_hill_climbing(scen: dict, numbers: dict) -> Claim:
    pairs = _held_out_pairs(scen, "b", "hill_climb")
    verdict, why = pairs_verdict([p for _, p in pairs])
    rule = f"each RL method vs hill climbing in each scenario, {PAIRED_RULE}"
    return verdict, rule, f"{why}: {_named(pairs)}"


def actor_critic_best(scen: dict, numbers: dict) -> Claim:
    pairs = _held_out_pairs(scen, "a", "actor_critic")
    verdict, why = pairs_verdict([p for _, p in pairs])
    return (
        verdict,
        f"actor-critic vs REINFORCE and vs hill climbing in each scenario, {PAIRED_RULE}",
        f"{why}: {_named(pairs)}",
    )


def reinforce_beats_standard(scen: dict, numbers: dict) -> Claim:
    held, search, holds, enough = [], [], True, True
    for name, s in scen.items():
        m = s["methods"].get("reinforce")
        enough &= m is not None and len(m["seeds"]) >= MIN_SEEDS
        if not m:
            continue
        below = sum(v < m["standard_objective"] for v in m["search_objective"])
        search.append(f"{name}: {below} of {len(m['seeds'])}")
        h = m["held_out"]
        if h:
            held.append(
                f"{name}: {h['beats_standard']} of {len(h['seeds'])} better, "
                f"{h['loses_to_standard']} worse"
            )
            holds &= 2 * h["beats_standard"] > len(h["seeds"])
    rule = (
        "REINFORCE's final design better than the standard leg on the held-out episodes "
        "(paired t-test over the 32 episodes, Holm-adjusted over the page's final designs "
        "against the standard leg) in more than half of the seeds, in every scenario"
    )
    measured = (
        f"held-out, after Holm: {'; '.join(held)}. On the search objective (the one episode "
        f"the search saw) it ends below the standard leg in {'; '.join(search)}"
    )
    return verdict_of(holds and bool(held), enough), rule, measured


def _choice(scen: dict, key: str, want: Any, methods: tuple[str, ...]) -> Claim:
    rows, holds, enough = [], True, True
    for name in scen:
        for m in methods:
            designs = _designs(scen, (name,), (m,))
            counts = counts_of(designs, key)
            rows.append(f"{name} {METHODS[m]}: {_counts_text(counts, key)}")
            holds &= majority(counts) == want
            enough &= len(designs) >= MIN_SEEDS
    who = "both RL methods'" if methods == RL else "hill climbing's"
    rule = (
        f"{key} = {want} is the single most common choice of {who} final designs in every scenario"
    )
    tried = [_tried(name, s.get("explored", {}), key, want, methods) for name, s in scen.items()]
    measured = "; ".join(rows) + ". Tried by the searches: " + "; ".join(t for t in tried if t)
    return verdict_of(holds, enough), rule, measured


def spheres_preferred(scen: dict, numbers: dict) -> Claim:
    """Of the final designs; an atlas (``numbers["atlas"]``) will say what a sphere costs."""
    return _choice(scen, "primitive", "sphere", RL)


def one_joint_per_leg(scen: dict, numbers: dict) -> Claim:
    """Of the final designs; an atlas will say what one joint costs."""
    return _choice(scen, "joints", 1, RL)


def hill_climbing_also_one_joint(scen: dict, numbers: dict) -> Claim:
    return _choice(scen, "joints", 1, ("hill_climb",))


def _tip_tests(numbers: dict, reading: str) -> tuple[list[str], list[dict[str, Any]]]:
    tests = numbers.get("claim_tests", {})
    found = [tests.get(f"{reading}:{key}") for key in ("height", "mass")]
    return ["height", "mass"], [t for t in found if t is not None]


def _tip_size_text(key: str, p: dict[str, Any], unit_scale: float, unit: str) -> str:
    said = {"better": "larger on hills", "worse": "smaller on hills"}.get(
        p["verdict"], p["verdict"]
    )
    return (
        f"{key}: median {p['a']} {p['median_a'] * unit_scale:.3g} vs {p['b']} "
        f"{p['median_b'] * unit_scale:.3g} {unit}, mean difference "
        f"{p['difference'] * unit_scale:+.3g} {unit} (larger on hills in {p['wins']['wins']} of "
        f"{p['wins']['of']} {p.get('replicates', 'seeds')}; signed-rank p {p['p']:.3g}, Holm "
        f"{p['p_adjusted']:.3g}): {said}"
    )


def tips_larger_on_hills(scen: dict, numbers: dict) -> Claim:
    """Reading 1 of "flat favours small, light tips" and "hills need bigger, heavier legs":
    the RL finals on hilly ground against those on flat ground, run for run."""
    keys, tests = _tip_tests(numbers, "flat_vs_hilly")
    rule = (
        "reading 1, flat against hilly: height and mass of the RL methods' final tips larger "
        "on hilly than on flat ground, each hilly run against the flat run of its method, path "
        "and seed (the same random start), paired signed-rank test Holm-adjusted over the "
        "claims' tests; the sign is tested, no 1 % resolution"
    )
    if len(tests) < 2 or any(t.get("p") is None or t["n"] < 2 * MIN_SEEDS for t in tests):
        return "not testable yet", rule, f"fewer than {2 * MIN_SEEDS} runs paired a side"
    scale = {"height": (1000.0, "mm"), "mass": (1000.0, "g")}
    parts = [_tip_size_text(k, t, *scale[k]) for k, t in zip(keys, tests, strict=True)]
    verdicts = {t["verdict"] for t in tests}
    if verdicts == {"better"}:
        verdict = "reproduced"
    elif verdicts <= {"better", TOO_FEW}:
        verdict = TOO_FEW
    else:
        verdict = "not reproduced"
    return verdict, rule, "; ".join(parts)


def tips_smaller_than_standard(scen: dict, numbers: dict) -> Claim:
    """Reading 2 of "flat favours small, light tips": the RL methods' flat finals against the
    standard leg's tip (the reading docs/codesign.md takes)."""
    keys, tests = _tip_tests(numbers, "flat_vs_standard")
    standard = numbers.get("standard_design") or {}
    rule = (
        "reading 2, against the standard leg: height and mass of the RL methods' flat final "
        f"tips below the standard leg's ({_num_si(standard.get('height'), 1000, 'mm')}, "
        f"{_num_si(standard.get('mass'), 1000, 'g')}), each final design against it, exact "
        "signed-rank test Holm-adjusted over the claims' tests"
    )
    if len(tests) < 2 or any(t.get("p") is None or t["n"] < 2 * MIN_SEEDS for t in tests):
        return "not testable yet", rule, f"fewer than {2 * MIN_SEEDS} flat final designs"
    scale = {"height": (1000.0, "mm"), "mass": (1000.0, "g")}
    parts = []
    for key, t in zip(keys, tests, strict=True):
        k, f = scale[key]
        values = list(_keyed(scen, FLAT, key).values())
        parts.append(
            f"{key}: flat finals {min(values) * k:.3g}-{max(values) * k:.3g} {f}, "
            f"{t['wins']['wins']} of {t['wins']['of']} below the standard's "
            f"{t['median_b'] * k:.3g} {f} (signed-rank p {t['p']:.3g}, sign test p "
            f"{_num_si(t['paired']['sign_p'], 1, '').strip()}, Holm {t['p_adjusted']:.3g}): "
            f"{t['verdict']}"
        )
    verdicts = {t["verdict"] for t in tests}
    verdict = (
        "reproduced"
        if verdicts == {"better"}
        else TOO_FEW
        if verdicts <= {"better", TOO_FEW}
        else "not reproduced"
    )
    return verdict, rule, "; ".join(parts)


def _num_si(value: Any, scale: float, unit: str) -> str:
    return "-" if value is None else f"{float(value) * scale:.3g} {unit}"


def springs_stiffer_on_hills(scen: dict, numbers: dict) -> Claim:
    """The spring claims (stiffer on hills, softer on flat ground) from one measurement;
    not testable until final designs have joints (an atlas's one-joint cells will answer)."""
    test = numbers.get("claim_tests", {}).get("springs:hilly_vs_flat")
    rule = (
        "spring constant of the RL methods' jointed final designs larger on hilly than on "
        f"flat ground (both paths pooled), Holm-adjusted over the claims' tests; needs "
        f"{2 * MIN_SEEDS} jointed designs a side"
    )
    if test is None:
        jointed = {
            side: sum(1 for d in _designs(scen, names, RL) if d["joints"] > 0)
            for side, names in (("hilly", HILLY), ("flat", FLAT))
        }
        return (
            "not testable yet",
            rule,
            f"spring_constant: {jointed['hilly']} hilly and {jointed['flat']} flat final "
            f"designs with joints, fewer than {2 * MIN_SEEDS} a side",
        )
    verdict = (
        "reproduced"
        if test["verdict"] == "better"
        else (TOO_FEW if test["verdict"] == TOO_FEW else "not reproduced")
    )
    return verdict, rule, short(test)


def _primitive_beats(scen: dict, other: str) -> Claim:
    rows, verdicts = [], []
    for name, s in scen.items():
        spheres, others = [], []
        for m in s["methods"].values():
            for d, v in (m.get("held_out") or {}).get("by_design", []):
                if d["primitive"] == "sphere":
                    spheres.append(v)
                elif d["primitive"] == other:
                    others.append(v)
        if min(len(spheres), len(others)) < MIN_SEEDS:
            rows.append(f"{name}: {len(spheres)} sphere and {len(others)} {other} designs")
            continue
        p = pair("sphere", spheres, other, others, "held-out objective")
        rows.append(f"{name}: {short(p)}")
        verdicts.append(p["verdict"] == "better")
    verdict = (
        f"not testable yet (fewer than {MIN_SEEDS} designs of a shape in every scenario)"
        if not verdicts
        else "reproduced"
        if all(verdicts)
        else "not reproduced"
    )
    rule = (
        f"final designs (all methods) with sphere tips vs with {other} tips, "
        f"{HELD_OUT}, in each scenario with at least {MIN_SEEDS} of each"
    )
    return verdict, rule, "; ".join(rows)


def spheres_beat_cylinders(scen: dict, numbers: dict) -> Claim:
    """Of the final designs; an atlas's sphere and cylinder cells will answer it."""
    return _primitive_beats(scen, "cylinder")


def spheres_beat_cubes(scen: dict, numbers: dict) -> Claim:
    """Of the final designs; an atlas's sphere and cube cells will answer it."""
    return _primitive_beats(scen, "cube")


def cylinders_denser(scen: dict, numbers: dict) -> Claim:
    """Of the final designs; an atlas's cylinder and sphere cells will answer it."""

    def density(d: dict) -> float:
        return float(d["mass"]) / tip_volume(d["primitive"], d["height"], d["width"])

    all_designs = [d for n in scen for d in _designs(scen, (n,), tuple(METHODS))]
    cyl = [density(d) for d in all_designs if d["primitive"] == "cylinder"]
    sph = [density(d) for d in all_designs if d["primitive"] == "sphere"]
    if min(len(cyl), len(sph)) < MIN_SEEDS:
        return (
            f"not testable yet (fewer than {MIN_SEEDS} cylinder or sphere designs)",
            "tip density of cylinder vs sphere final designs",
            f"{len(cyl)} cylinder, {len(sph)} sphere designs",
        )
    p = pair("cylinder", cyl, "sphere", sph, "tip density [kg/m^3]", higher_is_better=True)
    verdict = "reproduced" if p["verdict"] == "better" else "not reproduced"
    return (
        verdict,
        "tip density (mass / volume) of cylinder vs sphere final designs, all "
        "scenarios and methods, unpaired (the shapes come from different runs)",
        short(p),
    )


def cot_deviation_linear(scen: dict, numbers: dict) -> Claim:
    """A stated rule for "roughly linearly related, and both improve together"."""
    tests = numbers.get("claim_tests", {})
    rows, verdicts = [], []
    for name in scen:
        t = tests.get(f"linear:{name}")
        if t is None:
            continue
        rows.append(
            f"{name}: Pearson r = {t['r']:+.2f} [{t['ci'][0]:+.2f}, {t['ci'][1]:+.2f}] over "
            f"{t['n']} final designs (p {t['p']:.2g}, Holm {t['p_adjusted']:.2g})"
        )
        if t["r"] >= LINEAR_R and t["p_adjusted"] < ALPHA:
            verdicts.append("linear")
        elif t["ci"][1] < LINEAR_R:
            verdicts.append("not")
        else:
            verdicts.append("unclear")
    rule = (
        "Pearson's r of the held-out CoT and deviation of the final designs, per scenario: "
        f"'linear' (reproduced) only if r >= {LINEAR_R:g} and its Holm-adjusted p (over the "
        "claims' tests) is below 0.05 in every scenario; not reproduced when in some scenario "
        f"the 95 % interval of r (Fisher's z) lies below {LINEAR_R:g}; otherwise too few "
        "designs to tell"
    )
    if not rows:
        return "not testable yet", rule, ""
    if all(v == "linear" for v in verdicts) and len(verdicts) == len(scen):
        verdict = "reproduced"
    elif "not" in verdicts:
        verdict = "not reproduced"
    else:
        verdict = "too few designs to tell"
    return verdict, rule, "; ".join(rows)


def _convergence(scen: dict, names: tuple[str, ...]) -> list[str]:
    """Generation where each method's median best-so-far curve first comes within 1 % of its
    final value (of the improvement from generation 0)."""
    rows = []
    for name in names:
        for curve in scen[name]["curves"]:
            med = [v for v in curve["median"] if v is not None and math.isfinite(v)]
            if len(med) < 2 or med[0] == med[-1]:
                continue
            target = med[-1] + 0.01 * (med[0] - med[-1])
            first = next(i for i, v in enumerate(med) if v <= target)
            rows.append(f"{name} {curve['label']}: generation {first} of {len(med)}")
    return rows


def hill_climbing_unstable_slow(scen: dict, _: dict) -> Claim:
    rows = _convergence(scen, tuple(scen))
    return (
        "measured" if rows else "not testable yet",
        "generation at which the median best-so-far search objective first comes within "
        "1 % (of its total improvement) of its final value; the report gives no number",
        "; ".join(rows),
    )


def spread_over_starts(scen: dict, _: dict) -> Claim:
    rows = []
    for name, s in scen.items():
        for m, v in s["methods"].items():
            finite = [x for x in v["search_objective"] if math.isfinite(x)]
            if len(finite) >= 2:
                q = stats.median_iqr(finite)
                rows.append(f"{name} {METHODS[m]} IQR {q.q3 - q.q1:.3g}")
    return (
        "measured" if rows else "not testable yet",
        "the spread (IQR over seeds) of the final search objective, per method and "
        "scenario; the report gives no number to hold it against",
        "; ".join(rows),
    )


def weights_balanced(scen: dict, _: dict) -> Claim:
    rows = []
    for name, s in scen.items():
        m = next(iter(s["methods"].values()), None)
        if m and m.get("standard_metrics"):
            sm = m["standard_metrics"]
            rows.append(
                f"{name}: 0.025 x CoT = {0.025 * sm['cost_of_transport']:.3g}, "
                f"1.0 x deviation = {sm['deviation']:.3g}"
            )
    return (
        "measured",
        "the two weighted terms of the standard leg's search objective, per scenario",
        "; ".join(rows),
    )


def eq33_similar(_: dict, numbers: dict) -> Claim:
    """'Similar' is an equivalence claim: an interval that merely contains 0 (too few seeds to
    see a difference) does not show it; it must lie inside the margin :data:`SIMILAR`."""
    rule = (
        "actor-critic with Eq. 3.3 in the objective vs with Eq. 3.1, both scored on the "
        "held-out Eq. 3.1 objective (from the held-out metrics), paired by seed: the 95 % "
        f"t-interval of the mean per-seed difference inside ± {SIMILAR * 100:g} % of the "
        "Eq. 3.1 median (about the size of the differences between methods on this page), "
        "no difference beyond noise after Holm over the claims' tests, and the same most "
        "common primitive and joint count; an interval wider than the margin is too few seeds "
        "to tell"
    )
    eq = numbers.get("eq3_3")
    if not eq or not eq.get("pair"):
        return "not testable yet", rule, "the Eq. 3.3 runs have not finished"
    p, same = eq["pair"], eq["same_choices"]
    margin = SIMILAR * abs(p["median_b"]) if p.get("median_b") is not None else None
    measured = (
        f"{short(p)}; lower in {p['wins']['wins']} of {p['wins']['of']} seeds; margin "
        f"± {margin:.3g}; most common primitive and joints "
        f"{'agree' if same else 'differ'} ({eq['choices']})"
        if margin is not None and p.get("wins")
        else short(p)
    )
    if not p.get("ci") or margin is None or min(p["n_a"], p["n_b"]) < MIN_SEEDS:
        verdict = f"not testable yet (fewer than {MIN_SEEDS} finished starts a side)"
    elif not same or p["verdict"] in ("better", "worse"):
        verdict = "not reproduced"
    elif -margin <= p["ci"]["low"] and p["ci"]["high"] <= margin:
        verdict = "reproduced"
    else:
        verdict = f"{TOO_FEW} (the interval is wider than ± {SIMILAR * 100:g} %)"
    return verdict, rule, measured


def curved_still_beats_baselines(scen: dict, numbers: dict) -> Claim:
    curved = {n: scen[n] for n in ("flat-curved", "hilly-curved")}
    verdict, rule, measured = rl_beats_hill_climbing(curved, numbers)
    rows = [
        f"{n} {METHODS[m]}: {h['beats_standard']} of {len(h['seeds'])} seeds better than "
        "the standard (after Holm)"
        for n, s in curved.items()
        for m in RL
        if (h := (s["methods"].get(m) or {}).get("held_out"))
    ]
    return (
        verdict,
        "on the curved scenarios: " + rule + "; the standard leg per seed",
        measured + "; " + "; ".join(rows),
    )


def curved_finer_path(scen: dict, _: dict) -> Claim:
    """Fig. 5.14 is one picture of one episode; what it shows is measured on every seed's."""
    rule = (
        "on the curved scenarios, the final design's cross-track error (mean |y| from the "
        "path [m]) below its seed's initial design's, on the search episode (the one the "
        "report's Fig. 5.14 draws, and one deterministic episode: measured, not validated)"
    )
    rows = []
    for name in ("flat-curved", "hilly-curved"):
        for method, label in METHODS.items():
            m = scen[name]["methods"].get(method) or {}
            ct = m.get("cross_track")
            if not ct:
                continue
            both = [
                (i, f)
                for i, f in zip(ct["initial"], ct["final"], strict=True)
                if None not in (i, f)
            ]
            if not both:
                continue
            start = float(np.median([i for i, _ in both]))
            end = float(np.median([f for _, f in both]))
            rows.append(
                f"{name} {label}: lower in {sum(f < i for i, f in both)} of {len(both)} seeds "
                f"(median {start:.4f} -> {end:.4f} m)" + _unmeasured(ct, m["seeds"])
            )
    if not rows:
        return "not testable yet", rule, "no curved run with both designs' metrics"
    return "measured", rule, "; ".join(rows)


def _unmeasured(ct: dict, seeds: list[int]) -> str:
    """The seeds left out of a cross-track count, and why: an initial design that flipped the
    body over has no path to measure, which no count of 'lower' should hide."""
    why = ct.get("initial_failure") or [None] * len(ct["initial"])
    out = [
        f"seed {seed}: initial design failed ({why[k] or 'not measured'}), final {f:.4f} m"
        if f is not None
        else f"seed {seed}: not measured"
        for k, (seed, i, f) in enumerate(zip(seeds, ct["initial"], ct["final"], strict=True))
        if i is None or f is None
    ]
    return f"; {', '.join(out)}" if out else ""


NOT_TESTABLE = {
    "learns_useful_bodies": "restates the claims about the standard leg; see "
    "'REINFORCE improves significantly on the original (standard) leg design'",
    "correct_direction": "a judgement, not a measurement",
    "final_parameters_reasonable": "a judgement; the report's tip sizes (up to 0.56 m) exceed "
    "its own 15 cm robot, ours are bounded by the 25 % volume constraint",
    "hill_climbing_causes": "a hypothesis about causes, not measured here",
    "eq31_unbounded_unverified": "the report's own open question",
    "spheres_beat_cubes_expected": "an expectation; the measurement is the sphere-vs-cube one "
    "below",
}

RULES: dict[str, Callable[[dict, dict], Claim]] = {
    "rl_beats_hill_climbing": rl_beats_hill_climbing,
    "rl_faster_and_more_accurate": rl_beats_hill_climbing,
    "reinforce_beats_standard": reinforce_beats_standard,
    "actor_critic_best": actor_critic_best,
    "spheres_preferred": spheres_preferred,
    "one_joint_per_leg": one_joint_per_leg,
    "hill_climbing_also_one_joint": hill_climbing_also_one_joint,
    "hilly_big_heavy_tips": tips_larger_on_hills,
    "flat_small_light_tips": tips_larger_on_hills,
    "flat_small_light_tips_vs_standard": tips_smaller_than_standard,
    "hilly_stiff_springs": springs_stiffer_on_hills,
    "flat_soft_springs": springs_stiffer_on_hills,
    "spheres_beat_cylinders": spheres_beat_cylinders,
    "spheres_beat_cubes": spheres_beat_cubes,
    "cylinders_denser": cylinders_denser,
    "cot_deviation_linear": cot_deviation_linear,
    "curved_finer_path": curved_finer_path,
    "hill_climbing_unstable_slow": hill_climbing_unstable_slow,
    "curved_less_stable_slower": hill_climbing_unstable_slow,
    "flat_robust_to_starts": spread_over_starts,
    "hilly_less_stable_starts": spread_over_starts,
    "weights_balanced": weights_balanced,
    "ratio_varies_by_terrain": weights_balanced,
    "eq33_similar": eq33_similar,
    "curved_still_beats_baselines": curved_still_beats_baselines,
}
ADDED = {  # claims of this page, each after the report's claim it reads (id: after, statement)
    "flat_small_light_tips_vs_standard": (
        "flat_small_light_tips",
        "On flat ground the final tips are smaller and lighter than the standard leg's (the "
        "claim above, read against the standard leg instead of against hilly ground).",
    ),
    "spheres_beat_cubes": (
        "spheres_beat_cubes_expected",
        "Spheres beat cubes (the measurement behind the report's expectation).",
    ),
}


def claims(numbers: dict[str, Any]) -> list[dict[str, Any]]:
    """Every claim of the report, in its order, with verdict, rule and measurement; this
    page's own readings (:data:`ADDED`) follow the claim they read."""
    report = json.loads((ROOT / "docs/data/report-numbers.json").read_text())
    out = []
    for c in report["claims"]:
        rows = [(c["id"], c["statement"], c["where"], c["quote"])]
        rows += [
            (added, statement, c["where"] if added != "spheres_beat_cubes" else "this page", "")
            for added, (after, statement) in ADDED.items()
            if after == c["id"]
        ]
        for claim_id, statement, where, quote in rows:
            if claim_id in NOT_TESTABLE:
                verdict, rule, measured = "not testable", NOT_TESTABLE[claim_id], ""
            else:
                own = RULES[claim_id](numbers["scenarios"], numbers)
                verdict, rule, measured = reproduction_atlas.answer(claim_id, numbers, own)
            out.append(
                {
                    "id": claim_id,
                    "statement": statement,
                    "where": where,
                    "quote": quote,
                    "verdict": verdict,
                    "rule": rule,
                    "measured": measured,
                }
            )
    return out
