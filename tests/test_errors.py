"""One way to fail: the project's errors share a base class carrying the exit code, the CLI
catches it once, and anything else (a bug) keeps its traceback; nothing unreadable is read as
empty and overwritten, and only real damage of a checkpoint falls back to the previous one."""

from __future__ import annotations

import ast
import builtins
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
from typer.testing import CliRunner

from roachevo import __version__
from roachevo.backends.base import BackendError
from roachevo.cli import app as cli_app
from roachevo.cli.app import app
from roachevo.errors import FailedError, RoachevoError
from roachevo.report.compare import CompareError, NoGenerations
from roachevo.report.errors import ReportError
from roachevo.report.render import HeadlessGLError
from roachevo.runs.reference import ReferencePointError
from roachevo.spec.errors import SpecError, SpecProblem
from roachevo.spec.yamlio import YamlProblem
from roachevo.store import StoreError
from roachevo.store.checkpoint import CheckpointDamaged

from .conftest import ROOT

runner = CliRunner()
FLAT = str(ROOT / "examples" / "flat-straight.yaml")
ERRORS = {
    SpecError: 2,
    YamlProblem: 2,
    StoreError: 2,
    CheckpointDamaged: 2,
    ReportError: 2,
    HeadlessGLError: 2,
    CompareError: 2,
    NoGenerations: 2,
    BackendError: 1,
    ReferencePointError: 1,
}
# Classes in roachevo/ that derive from a Python exception other than through RoachevoError,
# and why they may.
NOT_FOR_THE_USER = {
    "RoachevoError": "the base itself",
    "NonFiniteMetricError": "a ValueError inside the simulator; an episode records it",
    "_NeedsTorch": "internal control flow of the checkpoint writer",
    "Terminated": "a KeyboardInterrupt: a signal, not an error",
}


@pytest.mark.parametrize("cls", list(ERRORS), ids=lambda c: c.__name__)
def test_every_project_error_is_a_roachevo_error_with_its_exit_code(cls: type) -> None:
    assert issubclass(cls, RoachevoError)
    assert cls.exit_code == ERRORS[cls]
    assert not issubclass(cls, (ValueError, KeyError, TypeError, RuntimeError))


def test_no_exception_class_of_the_package_bypasses_the_base() -> None:
    """A new error class for the user must derive from RoachevoError, or the CLI would let
    it through with a traceback."""
    builtin = {n for n, v in vars(builtins).items() if isinstance(v, type) and
               issubclass(v, BaseException)}  # fmt: skip
    bypass = []
    for path in sorted((ROOT / "roachevo").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.ClassDef):
                continue
            bases = {b.id for b in node.bases if isinstance(b, ast.Name)}
            if bases & builtin and node.name not in NOT_FOR_THE_USER:
                bypass.append(f"{path.relative_to(ROOT)}: {node.name}({', '.join(bases)})")
    assert not bypass, "derive these from roachevo.errors.RoachevoError:\n" + "\n".join(bypass)


def test_the_errors_module_imports_nothing_of_roachevo() -> None:
    tree = ast.parse((ROOT / "roachevo" / "errors.py").read_text(encoding="utf-8"))
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert imported <= {"__future__"}


def test_lines_one_per_problem() -> None:
    problems = [SpecProblem("seed", "must be >= 0", 3, 7), SpecProblem("name", "missing")]
    assert SpecError("a.yaml", problems).lines() == [
        "a.yaml: seed (line 3, column 7): must be >= 0",
        "a.yaml: name: missing",
    ]
    assert StoreError("run: gone").lines() == ["run: gone"]
    assert BackendError("workers died").lines() == ["error: workers died"]
    assert issubclass(ReferencePointError, FailedError)


# -- the CLI's one handler -----------------------------------------------------------------------


@pytest.mark.parametrize(
    ("error", "code", "stderr"),
    [
        (StoreError("runs/a: no such run directory"), 2, "runs/a: no such run directory\n"),
        (
            SpecError("s.yaml", [SpecProblem("seed", "bad", 2, 1), SpecProblem("x", "unknown")]),
            2,
            "s.yaml: seed (line 2, column 1): bad\ns.yaml: x: unknown\n",
        ),
        (ReportError("no figure"), 2, "no figure\n"),
        (BackendError("the workers died"), 1, "error: the workers died\n"),
        (ReferencePointError("the standard leg fails"), 1, "error: the standard leg fails\n"),
    ],
    ids=lambda v: type(v).__name__ if isinstance(v, Exception) else None,
)
def test_verify_tells_a_project_error_in_its_lines_and_exits_with_its_code(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, error: Exception, code: int, stderr: str
) -> None:
    """``verify`` once printed a BackendError's traceback; now every project error it meets is
    its lines on stderr and its exit code."""
    import roachevo.runs.held_out as runner_module

    def fails(*args: Any) -> None:
        raise error

    monkeypatch.setattr(runner_module, "verify_run", fails)
    result = runner.invoke(app, ["verify", str(tmp_path)])
    assert result.exit_code == code
    assert result.stderr == stderr and result.stdout == ""


def test_a_bug_in_a_command_keeps_its_traceback(monkeypatch: pytest.MonkeyPatch) -> None:
    """A ValueError, KeyError or TypeError is a bug: it is not printed as a user's mistake."""
    from roachevo.store import RunDir

    for bug in (ValueError("a bug"), KeyError("a bug"), TypeError("a bug")):

        def broken(*args: Any, bug: Exception = bug) -> None:
            raise bug

        monkeypatch.setattr(RunDir, "open", broken)
        result = runner.invoke(app, ["show", "somewhere"])
        assert result.exception is bug, result.stderr
        assert result.exit_code not in (0, 2) and "a bug" not in result.stderr


def test_a_bug_while_loading_seeded_specs_is_not_exit_2(monkeypatch: pytest.MonkeyPatch) -> None:
    """``run --seeds`` used to read any ValueError around load_spec as bad input."""
    import roachevo.cli.run_commands as run_commands

    def broken(*args: Any, **kwargs: Any) -> None:
        raise ValueError("a bug")

    monkeypatch.setattr(run_commands, "load_spec", broken)
    result = runner.invoke(app, ["run", FLAT, "--seeds", "0-1"])
    assert isinstance(result.exception, ValueError) and result.exit_code != 2
    assert runner.invoke(app, ["run", FLAT, "--seeds", "3-1"]).exit_code == 2  # bad input


def test_main_tells_a_project_error_and_raises_a_bug(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """The console entry point, in process: the same handler as CliRunner's path."""
    import roachevo.runs.signals as signals

    monkeypatch.setattr(signals, "install", lambda: None)  # leave pytest's handlers alone
    monkeypatch.setattr(sys, "argv", ["roachevo", "show", str(tmp_path / "missing")])
    with pytest.raises(SystemExit) as stopped:
        cli_app.main()
    assert stopped.value.code == 2
    assert capsys.readouterr().err == f"{tmp_path / 'missing'}: no such run directory\n"
    from roachevo.store import RunDir

    def broken(*args: Any) -> None:
        raise KeyError("a bug")

    monkeypatch.setattr(RunDir, "open", broken)
    with pytest.raises(KeyError, match="a bug"):
        cli_app.main()


def test_the_console_script_prints_a_spec_error_without_a_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text((ROOT / "examples" / "flat-straight.yaml").read_text() + "\nseeed: 3\n")
    result = subprocess.run(
        [sys.executable, "-m", "roachevo", "run", str(bad), "--runs-dir", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        f"{bad}: seeed (line {len(bad.read_text().splitlines())}, column 1): unknown key "
        "'seeed' (did you mean 'seed'?)"
    ]
    assert not (tmp_path / "flat-straight").exists()


def test_evaluate_refuses_a_plot_format_before_simulating(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    import roachevo.sim.evaluate as evaluate_module

    def never(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("simulated although the figure cannot be written")

    monkeypatch.setattr(evaluate_module, "evaluate_design", never)
    out = tmp_path / "path.txt"
    result = runner.invoke(app, ["evaluate", FLAT, "--plot", str(out)])
    assert result.exit_code == 2, result.output
    assert result.stderr == f"--plot {out}: use a .png, .svg, .pdf file name\n"


# -- study.json: refused, never overwritten ------------------------------------------------------

STUDY = """\
version: 1
name: tiny
output: {out}
set: {{evolution.generations: 1, optimiser.population: 2, optimiser.iterations: 1,
       episode.steps: 60, evaluation.workers: 1}}
scenarios:
  flat: {{spec: {flat}}}
grids:
  - scenarios: [flat]
    seeds: 0
"""


def _study(tmp_path: Path) -> tuple[Path, Path]:
    path = tmp_path / "tiny.yaml"
    path.write_text(STUDY.format(out=tmp_path / "studies", flat=FLAT), encoding="utf-8")
    root = tmp_path / "studies" / "tiny"
    root.mkdir(parents=True)
    return path, root


@pytest.mark.parametrize(
    ("content", "why"),
    [
        (b'{"format": "roachevo-study/1", "sessions": [{"wall', "Unterminated string"),
        (b"\xff\xfe not text", "codec can't decode"),
        (b"[1, 2]", "a JSON list, not an object"),
    ],
    ids=["cut-json", "not-utf8", "not-an-object"],
)
def test_an_unreadable_study_json_is_refused_and_left_as_it_is(
    tmp_path: Path, content: bytes, why: str
) -> None:
    study, root = _study(tmp_path)
    status = root / "study.json"
    status.write_bytes(content)
    result = subprocess.run(
        [sys.executable, "-m", "roachevo", "study", str(study)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 2, result.stderr
    [line] = result.stderr.splitlines()
    assert line.startswith(f"{status}: unreadable (") and why in line, line
    assert status.read_bytes() == content
    assert sorted(p.name for p in root.iterdir()) == ["study.json"]  # nothing else written


def test_run_study_refuses_it_too_and_a_missing_one_is_a_fresh_study(tmp_path: Path) -> None:
    from roachevo.runs import study as studies
    from roachevo.spec.study import load_study

    path, root = _study(tmp_path)
    loaded = load_study(path)
    studies.check_status(loaded)  # no study.json yet: a new study, nothing to refuse
    status = root / "study.json"
    status.write_bytes(b"{not json")
    with pytest.raises(StoreError, match=r"study\.json: unreadable"):
        studies.run_study(loaded, 1, None, ["roachevo"])
    assert status.read_bytes() == b"{not json"
    assert not (root / "study.yaml").exists()
    status.unlink()
    status.mkdir()  # an OSError other than "missing" is refused as well
    with pytest.raises(StoreError, match=r"study\.json: cannot finish reading"):
        studies.check_status(loaded)


@pytest.mark.parametrize(
    ("content", "message"),
    [(b"\x00garbage", "unreadable (Expecting value"), (b'{"runs": 3}', "a list of runs")],
)
def test_compare_of_a_study_with_an_unreadable_record_is_one_line(
    tmp_path: Path, content: bytes, message: str
) -> None:
    root = tmp_path / "study"
    (root / "runs").mkdir(parents=True)
    (root / "study.json").write_bytes(content)
    result = runner.invoke(app, ["compare", str(root)])
    assert result.exit_code == 2, result.output
    [line] = result.stderr.splitlines()
    assert line.startswith(f"{root / 'study.json'}: ") and message in line


# -- checkpoints: only damage falls back ---------------------------------------------------------


def _torch_checkpoints(tmp_path: Path) -> tuple[Path, Path]:
    """checkpoint.pt (generation 2) and checkpoint.prev.pt (generation 1), torch payloads."""
    import torch

    from roachevo.store.checkpoint import save_checkpoint

    path, prev = tmp_path / "checkpoint.pt", tmp_path / "checkpoint.prev.pt"
    for g in (1, 2):
        state = {"weights": torch.full((3,), float(g))}
        save_checkpoint(path, prev, spec_hash="h", generation=g, state=state)
    assert path.read_bytes()[48:49] != b"{"  # a torch payload, not the JSON form
    return path, prev


def test_a_damaged_torch_payload_falls_back_with_a_warning(tmp_path: Path) -> None:
    from roachevo.store.checkpoint import load_checkpoint, pack, unpack

    path, prev = _torch_checkpoints(tmp_path)
    payload = unpack(path, path.read_bytes())
    path.write_bytes(pack(payload[: len(payload) // 2]))  # checksum fine, archive cut short
    generation, state, warning = load_checkpoint(path, prev, "h")  # type: ignore[misc]
    assert generation == 1 and float(state["weights"][0]) == 1.0
    assert warning is not None and "unreadable payload (RuntimeError)" in warning


@pytest.mark.parametrize(
    "bug", [KeyError("a bug"), AttributeError("a bug"), RuntimeError("a bug elsewhere")]
)
def test_an_unexpected_torch_load_error_is_not_skipped(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, bug: Exception
) -> None:
    """Before, ``except Exception`` read any failure as damage and silently resumed from the
    previous checkpoint, a generation back."""
    import torch

    from roachevo.store.checkpoint import load_checkpoint

    path, prev = _torch_checkpoints(tmp_path)

    def broken(*args: Any, **kwargs: Any) -> None:
        raise bug

    monkeypatch.setattr(torch, "load", broken)
    with pytest.raises(type(bug), match="a bug"):
        load_checkpoint(path, prev, "h")


# -- restoring a snapshot: another version is told, a bug raises ---------------------------------


def _evolution() -> Any:
    from roachevo.evolve.loop import Evolution
    from roachevo.spec.loader import load_spec

    spec = load_spec(FLAT, overrides=["optimiser.kind=hill_climb"]).spec
    return Evolution(spec, backend=None)  # type: ignore[arg-type]


def _run(made_by: str) -> Any:
    manifest = {"versions": {"roachevo": made_by}}
    return SimpleNamespace(checkpoint_path=Path("run/checkpoint.pt"), manifest=lambda: manifest)


def test_a_snapshot_of_another_version_or_optimiser_is_one_store_error(tmp_path: Path) -> None:
    from roachevo.runs.runner import _restore
    from roachevo.store.checkpoint import read_checkpoint, save_checkpoint

    evolution = _evolution()
    path = tmp_path / "checkpoint.pt"  # the snapshot as a resume reads it back
    save_checkpoint(
        path, tmp_path / "prev", spec_hash="h", generation=0, state=evolution.snapshot()
    )
    snapshot = read_checkpoint(path, "h")[1]
    assert evolution.foreign(snapshot) is None
    other = {**snapshot, "version": 99}
    with pytest.raises(StoreError, match=r"does not restore \(unknown loop snapshot version 99\)"):
        _restore(evolution, other, _run(__version__))
    other = {**snapshot, "optimiser": {**snapshot["optimiser"], "kind": "genetic"}}
    with pytest.raises(StoreError, match="'genetic' optimiser, not of 'hill_climb'"):
        _restore(evolution, other, _run(__version__))
    _restore(evolution, snapshot, _run(__version__))  # its own snapshot restores


def test_a_restore_that_fails_is_a_bug_unless_another_version_made_the_run(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from roachevo.runs.runner import _restore

    evolution = _evolution()
    snapshot = evolution.snapshot()

    def broken(state: Any) -> None:
        raise KeyError("current")

    monkeypatch.setattr(evolution.optimiser, "load_state_dict", broken)
    with pytest.raises(KeyError, match="current"):
        _restore(evolution, snapshot, _run(__version__))
    with pytest.raises(StoreError, match=r"made by roachevo 0\.0\.1, this is"):
        _restore(evolution, snapshot, _run("0.0.1"))
