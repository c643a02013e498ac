"""A study's report: what ``roachevo compare OUTPUT/NAME`` (and the end of ``roachevo study``)
writes into ``OUTPUT/NAME/report/``.

Per scenario, the groups of the study that ran on it are compared as ``roachevo compare``
compares groups of seeds (tables, Table 5.3 ranges, pairwise statistics, learning curves with
IQR bands and the standard line) into ``report/SCENARIO/``; ``report/summary.json`` gathers the
scenarios and the transfers: ``transfer.json``'s once the study has finished, before that the
transfers of the runs finished so far, if ``roachevo study STUDY --transfers`` evaluated them
(``partial-transfers.json``; ``transfer_partial`` is then true).

Statistics follow the study's design. A scenario's groups share the study's seeds, so their
pairs are compared paired by seed (``roachevo compare``'s rules,
:mod:`roachevo.report.pairwise`), and each scenario's pairs are one Holm family, named in
``summary.json`` (``scenarios.S.family``) and beside each pair. A transfer row compares a
group's final designs with the standard leg on the same episodes: :func:`transfer_tests`
tests the per-seed differences (design - standard) with the exact signed-rank test
(:func:`roachevo.paired.paired_seeds`), and the rows of the transfer table are one Holm family.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from roachevo.paired import holm, paired_seeds, verdict
from roachevo.report.compare import CompareError, build_comparison
from roachevo.report.compare_output import write_outputs
from roachevo.report.errors import ReportError
from roachevo.report.pairwise import family_text
from roachevo.store import StoreError
from roachevo.store.manifest import os_problem

SUMMARY_FORMAT = "roachevo-study-report/2"  # /2: pairs' design, p, p_adjusted, verdict, family
PAIR_KEYS = (
    "a",
    "b",
    "objective",
    "design",
    "pairing",
    "difference",
    "difference_of",
    "ci",
    "p",
    "p_adjusted",
    "family",
    "min_p_adjusted",
    "detectable",
    "verdict",
    "sentence",
)
TRANSFER_FAMILY = "the rows of the transfer table"
TRANSFER_FILE = "transfer.json"  # every transfer, written once the study's runs all finished
PARTIAL_TRANSFER_FILE = "partial-transfers.json"  # the transfers of the runs finished so far


@dataclass
class StudyReport:
    """What was written: ``summary`` is ``report/summary.json``; ``comparisons`` holds each
    scenario's ``comparison.json`` data, or the one-line reason it was skipped."""

    summary: dict[str, Any]
    comparisons: dict[str, dict[str, Any] | str] = field(default_factory=dict)


def is_study_dir(path: Path) -> bool:
    return (path / "study.json").is_file() and (path / "runs").is_dir()


def scenario_groups(root: Path) -> dict[str, list[str]]:
    """Scenario -> its group directories (in study order) that hold at least one run."""
    status = read_json(root / "study.json", "runs")
    out: dict[str, list[str]] = {}
    for run in status.get("runs", []):
        group = root / "runs" / run["group"]
        if not group.is_dir() or not any(p.is_dir() for p in group.iterdir()):
            continue
        groups = out.setdefault(run["scenario"], [])
        if str(group) not in groups:
            groups.append(str(group))
    return out


def write_study_report(root: Path) -> StudyReport:
    """Write ``report/`` of the study at ``root``: a scenario whose groups cannot be compared
    is skipped, with its reason."""
    report = StudyReport({})
    scenarios: dict[str, Any] = {}
    for scenario, groups in scenario_groups(root).items():
        try:
            comparison = build_comparison(groups, family=f"every pair of scenario {scenario}")
        except (CompareError, StoreError) as exc:
            report.comparisons[scenario] = str(exc)
            continue
        data = write_outputs(comparison, root / "report" / scenario)
        report.comparisons[scenario] = data
        scenarios[scenario] = {
            "groups": [_group_line(s) for s in data["groups"]],
            "family": data["family"],
            "pairs": [{k: p.get(k) for k in PAIR_KEYS} for p in data["pairs"]],
            "files": data["files"],
        }
    transfer, partial = study_transfers(root)
    if transfer is not None:
        transfer = transfer_tests(transfer)
    report.summary = {"format": SUMMARY_FORMAT, "scenarios": scenarios, "transfer": transfer}
    if partial:
        report.summary["transfer_partial"] = True
    path = root / "report" / "summary.json"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        text = json.dumps(report.summary, indent=2, allow_nan=False) + "\n"
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ReportError(f"{path}: cannot write ({exc.strerror or exc})") from None
    return report


def _group_line(summary: dict[str, Any]) -> dict[str, Any]:
    return {
        "label": summary["label"],
        "seeds": summary["seeds"],
        "final_objective": summary["final_objective"],
        "standard_objective": summary["standard_objective"],
        "primitives": summary["parameters"]["primitives"],
    }


def transfer_tests(transfers: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each transfer row with ``by_seed``: its final designs against the standard leg, paired
    by seed (the per-seed differences design - standard on the same episodes; a failed design
    is left out), the exact signed-rank p, its Holm adjustment over the table's rows, the
    verdict (:func:`roachevo.paired.verdict`) and the family."""
    results = []
    for t in transfers:
        standard = t["standard"]["objective"]
        values = [math.inf if r["objective"] is None else r["objective"] for r in t["runs"]]
        results.append(None if standard is None else paired_seeds(values, [standard] * len(values)))
    adjusted = holm([None if r is None else r.p for r in results])
    family = family_text(sum(a is not None for a in adjusted), TRANSFER_FAMILY)
    out = []
    for t, r, p_adjusted in zip(transfers, results, adjusted, strict=True):
        test = None
        if r is not None:
            test = r.as_dict() | {
                "p_adjusted": p_adjusted,
                "family": family,
                "verdict": verdict(r, p_adjusted, reference=t["standard"]["objective"]),
            }
        out.append({**t, "by_seed": test})
    return out


def study_transfers(root: Path) -> tuple[list[dict[str, Any]] | None, bool]:
    """The study's transfers and whether they are partial: ``transfer.json``'s, else those
    of the runs finished when ``roachevo study --transfers`` last ran, else None."""
    path = root / TRANSFER_FILE
    if path.is_file():
        return list(read_json(path, "transfers")["transfers"]), False
    path = root / PARTIAL_TRANSFER_FILE
    if path.is_file():
        data = read_json(path)
        if isinstance(data.get("transfers"), list):  # a cache bench/ wrote had no such list
            return list(data["transfers"]), True
    return None, False


def read_json(path: Path, key: str | None = None) -> dict[str, Any]:
    """The JSON object in ``path`` (holding a list under ``key``, if given); raises
    StoreError when it cannot be read."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise os_problem(path, exc, "reading it") from None
    except ValueError as exc:  # not UTF-8, or not JSON
        raise StoreError(f"{path}: unreadable ({exc})") from None
    if not isinstance(data, dict):
        raise StoreError(f"{path}: unreadable (not a JSON object)")
    if key is not None and not isinstance(data.get(key), list):
        raise StoreError(f"{path}: unreadable (not a JSON object with a list of {key})")
    return data
