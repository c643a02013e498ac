"""Hypothesis: random, mutated and garbage specs always give a clean error and exit 2."""

from __future__ import annotations

import copy
import re
import tempfile
from pathlib import Path
from typing import Any

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from roachevo.cli.app import app
from roachevo.spec.loader import load_spec

from .conftest import EXAMPLES

runner = CliRunner()
PROBLEM_LINE = re.compile(r"^  \S+ (\(line \d+, column \d+\)|\(--set\))?:? ?.+$")
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=20),
    st.sampled_from(["1e-3", "nan", ".inf", "-1", "0", "", "reinforce", "hills", "cube"]),
)
junk = st.recursive(
    scalars,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)


def check_cli(payload: bytes) -> None:
    """Validate ``payload`` as a spec file from the CLI: exit 0 or 2, never a crash."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "spec.yaml"
        path.write_bytes(payload)
        result = runner.invoke(app, ["validate", str(path)])
    assert result.exit_code in (0, 2), (result.exit_code, result.output)
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert "Traceback" not in result.output
    if result.exit_code == 2:
        lines = result.stderr.splitlines()
        assert lines[0].startswith("x "), lines
        bad = [ln for ln in lines[1:] if not PROBLEM_LINE.match(ln)]
        assert not bad, bad


def _valid_data() -> dict[str, Any]:
    return load_spec(EXAMPLES[0]).resolved


def _paths(data: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix] if prefix else []
    if isinstance(data, dict):
        for key, value in data.items():
            out += _paths(value, prefix + (key,))
    elif isinstance(data, list):
        for i, value in enumerate(data):
            out += _paths(value, prefix + (i,))
    return out


VALID = _valid_data()
PATHS = _paths(VALID)


@FUZZ
@given(junk)
def test_random_documents(doc: Any) -> None:
    check_cli(yaml.safe_dump(doc).encode())


@FUZZ
@given(st.sampled_from(PATHS), st.sampled_from(["replace", "delete", "extra"]), junk)
def test_mutated_valid_spec(path: tuple, action: str, value: Any) -> None:
    data = copy.deepcopy(VALID)
    parent = data
    for part in path[:-1]:
        parent = parent[part]
    last = path[-1]
    if action == "replace":
        parent[last] = value
    elif action == "delete":
        del parent[last]
    elif isinstance(parent, dict):
        parent[f"{last}x"] = value
    check_cli(yaml.safe_dump(data).encode())


@FUZZ
@given(st.binary(max_size=300))
def test_binary_garbage(blob: bytes) -> None:
    check_cli(blob)


@FUZZ
@given(st.text(max_size=200))
def test_random_text(text: str) -> None:
    check_cli(text.encode("utf-8", "surrogatepass"))


def test_huge_numbers_and_nan_are_errors() -> None:
    for text in ("seed: 1e400\n", "robot: {max_torque: .nan}\n", "episode: {steps: 1e30}\n"):
        result = runner.invoke(app, ["validate", "-"]) if False else None
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "s.yaml"
            path.write_text(text)
            result = runner.invoke(app, ["validate", str(path)])
        assert result.exit_code == 2, text


def test_yaml_bomb_from_cli() -> None:
    rows = ["a: &a [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):
        prev, cur = chr(ord("a") + i - 1), chr(ord("a") + i)
        rows.append(f"{cur}: &{cur} [" + ", ".join([f"*{prev}"] * 10) + "]")
    check_cli(("\n".join(rows) + "\n").encode())
