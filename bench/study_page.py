"""What ``bench/atlas.py`` and ``bench/openroach.py`` share: a study's numbers written as
``docs/data/NAME.json`` and as the generated section of a docs page, between two markers, and
their command line (the study's finished runs, or ``--from-json`` to restate a JSON made
before)."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

Numbers = dict[str, Any]


def compact(value: Any) -> Any:
    """JSON-ready statistics, floats to 6 significant digits (the runs' own numbers are kept
    whole, so ``--from-json`` derives the same statistics again)."""
    from roachevo.stats import json_ready

    return _six(json_ready(value))


def _six(value: Any) -> Any:
    if isinstance(value, float):
        return float(f"{value:.6g}")
    if isinstance(value, dict):
        return {k: _six(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_six(v) for v in value]
    return value


def write(
    numbers: Numbers,
    out: Path,
    name: str,
    markers: tuple[str, str],
    section: str,
    heading: str,
    title: str,
) -> str:
    """``out/data/NAME.json`` and ``out/NAME.md``: ``section`` replaces the text between the
    page's ``markers``, or is appended under ``heading`` (a new page starts with ``title``)."""
    (out / "data").mkdir(parents=True, exist_ok=True)
    data = out / "data" / f"{name}.json"
    data.write_text(json.dumps(numbers, indent=1) + "\n")
    page = out / f"{name}.md"
    text = page.read_text() if page.is_file() else f"# {title}\n"
    begin, end = markers
    if begin in text and end in text:
        head, rest = text.split(begin, 1)
        text = head + section + rest.split(end, 1)[1]
    else:
        text = text.rstrip("\n") + f"\n\n## {heading}\n\n" + section + "\n"
    page.write_text(text)
    return f"wrote {data} and {page}"


def main(
    argv: list[str] | None,
    doc: str | None,
    study: Path,
    fmt: str,
    collect: Callable[[Path], Numbers],
    publish: Callable[[Numbers, Path], str],
) -> int:
    """The command line of a study's page: ``[STUDY_DIR] [--out DOCS] [--from-json JSON]``."""
    parser = argparse.ArgumentParser(description=(doc or "").split("\n")[0])
    parser.add_argument("study", nargs="?", default=str(study))
    parser.add_argument("--out", default=str(study.parents[1] / "docs"))
    parser.add_argument("--from-json", metavar="JSON", help="restate a JSON written before")
    args = parser.parse_args(argv)
    if args.from_json:
        numbers = json.loads(Path(args.from_json).read_text())
        if numbers.get("format") != fmt:
            print(f"{args.from_json}: not a {fmt} file", file=sys.stderr)
            return 2
    else:
        numbers = collect(Path(args.study))
    print(publish(numbers, Path(args.out)))
    return 0
