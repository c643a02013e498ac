"""The report's shape, joint and spring claims answered by the atlas study (``bench/atlas.py``).

The report's grid never chose a sphere or a joint, so five claims were "not testable yet" from
its final designs. The atlas study keeps every shape x joint count's validated elite, so it can
answer them. ``numbers["atlas"]`` (copied by ``bench/reproduction.py`` from
``docs/data/atlas.json``) holds its claim tests: per claim and leg model (``extend``: each
joint lengthens the leg, the report's examples; ``split``: joints divide the spoke), one
signed-rank test over the runs, Holm over the atlas's ten tests (its own family, stated).

- :data:`ANSWERS`: claims the atlas answers in place of the final designs. The verdict is
  ``reproduced`` when the claim holds under every model, ``reproduced with MODELS only``
  under some, ``not reproduced`` when it holds under none (``(the opposite holds ...)`` or
  ``(within noise)`` says how), ``too few seeds to tell`` when a test could not reach 0.05.
- :data:`NOTES`: choice claims ("both RL methods end with one joint"), still judged on the final
  designs; the atlas's measurement of what the choice costs is added to theirs.
"""

from __future__ import annotations

from typing import Any

Claim = tuple[str, str, str]
ANSWERS = {
    "hilly_stiff_springs": "springs_hills",
    "flat_soft_springs": "springs_hills",
    "spheres_beat_cylinders": "sphere_vs_cylinder",
    "spheres_beat_cubes": "sphere_vs_cube",
    "cylinders_denser": "cylinder_density",
}
NOTES = {
    "spheres_preferred": ("sphere_vs_cube", "sphere_vs_cylinder"),
    "one_joint_per_leg": ("one_joint",),
    "hill_climbing_also_one_joint": ("one_joint",),
}


def _text(name: str, legs: str, t: dict[str, Any]) -> str:
    unit = "" if t["unit"] == "-" else f" {t['unit']}"
    ci = t.get("ci")
    interval = f" [{ci[0]:+.3g}, {ci[1]:+.3g}]" if ci else ""
    p = "" if t.get("p") is None else f"; signed-rank p {t['p']:.3g}, Holm {t['p_adjusted']:.3g}"
    parts = ", ".join(
        f"{k} {v['mean']:+.3g}" for k, v in t["parts"].items() if v["mean"] is not None
    )
    return (
        f"{legs}: {t['what']} = {t['mean']:+.3g}{unit}{interval} over {t['n']} runs{p}: "
        f"{t['verdict']} (per scenario: {parts})"
        if t.get("mean") is not None
        else f"{legs}: no finished runs"
    )


def _verdict(tests: dict[str, dict[str, Any]]) -> str:
    said = {legs: t["verdict"] for legs, t in tests.items()}
    held = [legs for legs, v in said.items() if v == "reproduced"]
    if held and len(held) == len(said):
        return "reproduced"
    if held:
        return f"reproduced with {' and '.join(held)} only"
    if any(v in ("not testable yet", "too few runs to tell") for v in said.values()):
        return (
            "too few seeds to tell"
            if "too few runs to tell" in said.values()
            else ("not testable yet")
        )
    opposite = [legs for legs, v in said.items() if v == "opposite"]
    if opposite:
        return f"not reproduced (the opposite holds with {' and '.join(opposite)})"
    return "not reproduced (within noise)"


def answer(claim_id: str, numbers: dict[str, Any], own: Claim) -> Claim:
    """The claim's verdict, rule and measurement, from the atlas where it answers the claim
    (``own`` is the final designs' answer, kept when there is no atlas section)."""
    atlas = numbers.get("atlas") or {}
    claims = atlas.get("claims") or {}
    if claim_id in ANSWERS and ANSWERS[claim_id] in claims:
        name = ANSWERS[claim_id]
        tests = claims[name]
        rule = (
            f"the atlas study ({atlas['study']['finished']} of {atlas['study']['runs']} runs of "
            f"{atlas['study']['file']}; docs/atlas.md): {next(iter(tests.values()))['what']}, "
            "one number per run, signed-rank test per robot model (extend and split legs, "
            "OpenRoACH's drivetrain), Holm over the atlas claims' tests; reproduced when the "
            "claim's sign holds after adjustment with every model (the final designs had none "
            "of these cells: "
            f"{own[2] or own[0]})"
        )
        return _verdict(tests), rule, "; ".join(_text(name, legs, t) for legs, t in tests.items())
    if claim_id in NOTES and all(n in claims for n in NOTES[claim_id]):
        extra = "; ".join(
            _text(n, legs, t) for n in NOTES[claim_id] for legs, t in claims[n].items()
        )
        return own[0], own[1], f"{own[2]}. What the atlas study measures: {extra}"
    return own
