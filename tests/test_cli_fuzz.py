"""Whole CLI invocations with bad input: one clear line per problem, exit 1 or 2, never a
traceback; names and paths cannot escape the runs directory."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from typer.testing import CliRunner

from roachevo.cli.app import app

from .conftest import ROOT

runner = CliRunner()
COMMANDS = sorted(c.name or c.callback.__name__ for c in app.registered_commands)
QUICK = str(ROOT / "examples" / "quickstart.yaml")


def _places(base: Path) -> dict[str, str]:
    """Paths of every kind a user might pass by mistake."""
    (base / "empty_dir").mkdir()
    (base / "not_a_run").mkdir()
    (base / "not_a_run" / "notes.txt").write_text("hello")
    (base / "binary.yaml").write_bytes(bytes(range(256)) * 4)
    (base / "text.yaml").write_text("just some words, not a mapping")
    (base / "list.yaml").write_text("- 1\n- 2\n")
    (base / "bomb.yaml").write_text(
        "a: &a [x, x, x, x, x, x, x, x, x, x]\n"
        + "".join(
            f"{chr(98 + i)}: &{chr(98 + i)} [" + ", ".join([f"*{chr(97 + i)}"] * 10) + "]\n"
            for i in range(7)
        )
    )
    (base / "tag.yaml").write_text("name: !!python/object/apply:os.system ['echo pwned']\n")
    return {
        "missing": str(base / "missing.yaml"),
        "empty_dir": str(base / "empty_dir"),
        "not_a_run": str(base / "not_a_run"),
        "binary": str(base / "binary.yaml"),
        "text": str(base / "text.yaml"),
        "list": str(base / "list.yaml"),
        "bomb": str(base / "bomb.yaml"),
        "tag": str(base / "tag.yaml"),
        "dev_null": os.devnull,
        "root": "/",
    }


OPTIONS = [
    "--json",
    "--set",
    "seed=-1",
    "--set",
    "nokey",
    "--seeds",
    "x-y",
    "--workers",
    "0",
    "--design",
    "nonsense",
    "--generations",
    "0",
    "--out",
    "/dev/null/x",
    "--episodes",
    "-3",
    "--name",
    "../escape",
    "--format",
    "bmp",
    "--",
    "-x",
]


def check(args: list[str]) -> None:
    result = runner.invoke(app, args)
    assert result.exit_code in (0, 1, 2), (args, result.exit_code, result.output)
    assert result.exception is None or isinstance(result.exception, SystemExit), (
        args,
        repr(result.exception),
    )
    assert "Traceback" not in result.output, (args, result.output)
    if result.exit_code:
        assert result.stderr.strip(), (args, "failed without saying why")
    assert not Path("pwned").exists()


@pytest.mark.slow
@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    command=st.sampled_from(COMMANDS),
    where=st.lists(
        st.sampled_from(
            [
                "missing",
                "empty_dir",
                "not_a_run",
                "binary",
                "text",
                "list",
                "bomb",
                "tag",
                "dev_null",
                "root",
            ]
        ),
        min_size=0,
        max_size=2,
    ),
    extra=st.lists(st.sampled_from(OPTIONS), max_size=3),
)
def test_bad_invocations_fail_cleanly(command: str, where: list[str], extra: list[str]) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        places = _places(Path(tmp))
        cwd = os.getcwd()
        os.chdir(tmp)  # anything written by mistake lands here, and is removed
        try:
            check([command, *(places[w] for w in where), *extra])
        finally:
            os.chdir(cwd)


@pytest.mark.parametrize("name", ["../escape", "/abs/path", "a/b", "..", ".hidden", "a b"])
def test_run_names_cannot_escape_the_runs_directory(tmp_path: Path, name: str) -> None:
    result = runner.invoke(
        app, ["run", QUICK, "--runs-dir", str(tmp_path / "runs"), "--name", name]
    )
    assert result.exit_code == 2
    assert "name" in result.stderr
    assert not (tmp_path / "escape").exists() and not Path("/abs").exists()


def test_a_symlinked_run_directory_is_refused(tmp_path: Path) -> None:
    runs = tmp_path / "runs"
    runs.mkdir()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (runs / "quickstart").symlink_to(elsewhere)
    result = runner.invoke(app, ["run", QUICK, "--runs-dir", str(runs)])
    assert result.exit_code == 2 and "symlink" in result.stderr
    assert list(elsewhere.iterdir()) == []


def test_an_unreadable_spec_is_a_clear_error(tmp_path: Path, monkeypatch) -> None:
    spec = tmp_path / "secret.yaml"
    spec.write_text("name: x\n")

    def denied(self: Path) -> bytes:
        raise PermissionError(13, "Permission denied", str(self))

    monkeypatch.setattr(Path, "read_bytes", denied)  # root can read anything: simulate
    result = runner.invoke(app, ["validate", str(spec)])
    assert result.exit_code == 2 and "permission denied" in result.stderr


def test_yaml_tags_never_construct_objects(tmp_path: Path) -> None:
    marker = tmp_path / "pwned"
    spec = tmp_path / "evil.yaml"
    spec.write_text(f"name: !!python/object/apply:os.system ['touch {marker}']\n")
    for command in (["validate", str(spec)], ["run", str(spec)], ["evaluate", str(spec)]):
        result = runner.invoke(app, command)
        assert result.exit_code == 2 and "could not determine a constructor" in result.stderr
    assert not marker.exists()
