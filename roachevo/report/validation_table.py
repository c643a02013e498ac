"""The held-out validation of a run as a rich table and as plain sentences."""

from __future__ import annotations

from typing import Any

from rich.table import Table

from roachevo.report.tables import fmt

VERDICT_WORDS = {
    "better": "better than the standard leg",
    "worse": "worse than the standard leg",
    "within noise": "within noise of the standard leg",
}
"""A paired difference's verdict (``roachevo.stats.paired_difference``) in words."""


def design_label(entry: dict[str, Any], rank: int) -> str:
    """``#k g<generation>`` for a search design, or ``standard``."""
    if entry.get("role") == "standard":
        return "standard"
    generation = entry.get("generation")
    return f"#{rank}" + (f" g{generation}" if generation is not None else "")


def _ci(ci: list[float] | None) -> str:
    return "" if not ci else f" [{ci[0]:.4g}, {ci[1]:.4g}]"


def family_of(validation: dict[str, Any]) -> str:
    """The family the verdicts belong to: Holm over the k designs (format 2), or, for a file
    of format 1, that its verdicts are unadjusted."""
    tested = [d["vs_standard"] for d in validation["designs"] if d.get("vs_standard")]
    family = next((t["family"] for t in tested if t.get("family")), None)
    if family is not None:
        return f"p and verdicts {family}"
    if any(t.get("p") is not None for t in tested):
        return "p and verdicts not adjusted for the k designs (validation.json of format 1)"
    return "nothing tested"


def racing_caption(validation: dict[str, Any]) -> str | None:
    """For a raced validation, the episodes it ran against a fixed validation's, in words."""
    if not validation.get("racing"):
        return None
    return (
        f"racing: {validation['evaluated_episodes']} of {validation['fixed_episodes']} "
        f"episodes (fixed: {validation['episodes']} per design); failed = of the design's own "
        "episodes; p = repeated p-value, CI = 95 % repeated CI (docs/method.md)"
    )


def validation_table(validation: dict[str, Any]) -> Table:
    """One row per validated design: search objective, validated mean [95 % CI], failures,
    paired difference to the standard leg [95 % CI], the raw and the Holm-adjusted p (over
    the k designs, the caption says) and the verdict, from the adjusted p. A raced validation
    counts each design's failures of its own episodes and says under the table how many
    episodes it ran (:func:`racing_caption`)."""
    n = validation["episodes"]
    per = f"{n} paired episode(s) per design"
    if validation.get("racing"):
        per = f"up to {n} paired episodes per design, raced"
    title = (
        f"Held-out validation ({per}; objective [-], lower is better; * = validated best; "
        f"{family_of(validation)})"
    )
    table = Table(title=title, header_style="bold", caption=racing_caption(validation))
    table.add_column("design")
    for name in ("search obj.", "validated obj. [95 % CI]", "failed"):
        table.add_column(name, justify="right")
    for name in ("vs standard [95 % CI]", "p/Holm", "verdict"):
        table.add_column(name, justify="right")
    best = validation.get("best")
    for i, entry in enumerate(validation["designs"]):
        label = design_label(entry, i + 1) + (" *" if i == best else "")
        vs = entry.get("vs_standard") or {}
        p, adjusted = vs.get("p"), vs.get("p_adjusted")
        difference = vs.get("difference")
        table.add_row(
            label,
            fmt(entry.get("search_objective")),
            fmt(entry.get("objective")) + _ci(entry.get("ci")),
            f"{entry.get('failures', 0)}/{entry.get('episodes', n)}",
            ("-" if difference is None else f"{difference:+.4g}") + _ci(vs.get("ci")),
            ("-" if p is None else f"{p:.2g}")
            + "/"
            + ("-" if adjusted is None else f"{adjusted:.2g}"),
            vs.get("verdict", "-") if vs else "reference",
        )
    return table


def validation_sentence(validation: dict[str, Any]) -> str:
    """The validated best against the standard leg, in plain words."""
    best = validation.get("best")
    if best is None:
        return "validation: no search design survived the held-out episodes"
    entry = validation["designs"][best]
    vs = entry.get("vs_standard") or {}
    verdict = vs.get("verdict", "not tested")
    n = validation["episodes"]
    if verdict == "not tested":
        why = "nothing varies between episodes" if not validation.get("varies") else "too few"
        return (
            f"validated best: {fmt(entry['objective'])} vs the standard leg's "
            f"{fmt(validation['designs'][-1]['objective'])} on {n} held-out episode(s); "
            f"not tested ({why})"
        )
    words = VERDICT_WORDS[verdict]
    adjusted = vs.get("p_adjusted")
    holm = "" if adjusted is None else f", {vs['family']}: {adjusted:.2g}"
    raced = bool(validation.get("racing"))
    test = "repeated CI{}, the race's repeated p" if raced else "CI{}, paired t-test p"
    spent = f"{validation['evaluated_episodes']} validation episodes"
    if raced:
        spent = f"racing ran {validation['evaluated_episodes']} of {validation['fixed_episodes']}"
        spent += " validation episodes, which"
    return (
        f"validated best is {words}: difference {vs['difference']:+.4g} "
        f"(95 % {test.format(_ci(vs['ci']))} = {vs['p']:.2g}{holm}, {vs['pairs']} "
        f"paired held-out episodes); {spent} are not counted as search budget"
    )


def model_check_table(check: dict[str, Any]) -> Table:
    """One row per pick: objective and verdict against the standard leg under the run's model
    and under the changed one (``roachevo.runs.model_check``), and whether the verdict holds."""
    title = (
        f"Verdicts under {' '.join(check['overrides'])} ({check['episodes']} paired held-out "
        "episodes per model; objective [-], lower is better)"
    )
    table = Table(title=title, header_style="bold")
    table.add_column("design")
    for name in ("run's model", "verdict", "changed model", "verdict", "holds"):
        table.add_column(name, justify="right")
    for i, row in enumerate(check["designs"]):
        table.add_row(
            f"#{i + 1}",
            fmt(row["objective"][0]),
            row["verdict"][0],
            fmt(row["objective"][1]),
            row["verdict"][1],
            "yes" if row["holds"] else "no",
        )
    return table
