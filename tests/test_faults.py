"""Faults: random kills, dead workers, a full disk, damaged files: never lost work, never a
silently wrong result."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import textwrap
import threading
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from roachevo.cli.app import app
from roachevo.store import RunDir

from .conftest import ROOT, run_rows
from .crashtest import SMALL
from .killpoint import POINTS, Launcher

pytestmark = pytest.mark.slow
runner = CliRunner()
QUICK = str(ROOT / "examples" / "quickstart.yaml")
SMALL3 = [a.replace("generations=6", "generations=3") for a in SMALL]  # 3 generations of 2 x 4


@pytest.fixture
def reference(quick_reference: Path) -> Path:
    return quick_reference


def _resumed(run_dir: Path) -> Path:
    result = runner.invoke(app, ["resume", str(run_dir)])
    assert result.exit_code == 0, result.output
    return run_dir


def _run(spec: Path, runs: Path, settings: list[str]) -> Path:
    result = runner.invoke(app, ["run", str(spec), "--runs-dir", str(runs), *settings])
    assert result.exit_code == 0, result.output
    return runs / spec.stem


# Every kill point of tests/killpoint.py, each once, in one chain of processes: the run is
# killed at the first, resumed and killed at the second, and so on. (point, its passage in
# that process, the generations `show` counts after the kill): the third pins where each kill
# landed, as the comment says.
EVERY_POINT = [
    ("staging", 1, None),  # run: spec written into the staging directory; no run yet
    ("transaction", 3, 0),  # run: two rows of generation 0's first batch, not committed
    ("checkpoint-torn", 1, 1),  # resume, no checkpoint yet: the first one half written
    ("checkpointed", 1, 1),  # resume: checkpoint after generation 0 in place, manifest behind
    ("generation", 1, 1),  # resume from 1: generation 1 but its summary row
    ("summary", 1, 2),  # resume from 1: generation 1's summary row, no checkpoint
    ("previous-kept", 1, 2),  # resume from 1: checkpoint.prev.pt replaced, the new one not
    ("checkpoint-torn", 2, 3),  # resume from 1: generation 2's checkpoint half written
    ("episodes", 2, 2),  # resume from 2: two batches of generation 2 committed
    ("batch", 3, 2),  # resume from 2: generation 2's third batch evaluated, not stored
    ("deleted", 1, 2),  # resume from 2: the resume deleted generation 2's rows, wrote nothing
    ("rows", 5, 3),  # resume from 2: generation 3's first evaluation rows, not their episodes
    ("manifest-torn", 3, 5),  # resume from 3: the manifest after generation 4 half written
    ("validated", 1, 6),  # resume from 5: every generation done, validation not saved
    ("finishing", 1, 6),  # resume, all done: validation saved again, status not finished
]


def test_killed_at_every_point_and_resumed_equals_the_uninterrupted_run(
    reference: Path, tmp_path: Path, launcher: Launcher
) -> None:
    """SIGKILL at each point of the write sequence (a half-written checkpoint and manifest, an
    open transaction, a resume killed right after its clean-up among them): after the last
    resume the database and the validation equal the uninterrupted run's."""
    assert sorted({point for point, _, _ in EVERY_POINT}) == sorted(POINTS)
    chain = [(p, n) for p, n, _ in EVERY_POINT]
    run_dir, done = launcher.kill_chain(chain, tmp_path, Path(QUICK), SMALL)
    assert done == [d for _, _, d in EVERY_POINT]
    _resumed(run_dir)
    assert run_rows(run_dir) == run_rows(reference)
    assert (run_dir / "validation.json").read_text() == (reference / "validation.json").read_text()


# 3 generations of 2 iterations x 4 designs (the fewest the kill points below need), each on 2
# episodes of 150 steps (a few designs of each run still fail: flipped, too slow, not moving)
PARETO_SMALL = [
    *("--set", "evolution.generations=3", "--set", "optimiser.population=4"),
    *("--set", "optimiser.iterations=2", "--set", "episode.steps=150"),
    *("--set", "evaluation.backend=serial", "--set", "evaluation.episodes=2"),
    *("--set", "validation.episodes=0"),
]
# a kill between generation 1's summary and front rows, one mid-generation 1 (resumed from
# the checkpoint after generation 0), and generation 2's checkpoint half written (resumed from
# generation 1's): the optimiser's state is restored from two checkpoints, with and without
# rows of a half-done generation to drop
OPTIMISER_POINTS = [("summary", 2), ("rows", 3), ("checkpoint-torn", 2)]


def _killed_thrice_equals_uninterrupted(
    launcher: Launcher, spec: Path, settings: list[str], tmp_path: Path
) -> None:
    run_dir, done = launcher.kill_chain(OPTIMISER_POINTS, tmp_path / "crash", spec, settings)
    assert done == [2, 1, 3]  # generation rows after each kill: where it landed
    assert run_rows(_resumed(run_dir)) == run_rows(_run(spec, tmp_path / "ref", settings))


@pytest.mark.parametrize("optimiser", ["nsga2", "motpe", "reinforce"])
def test_pareto_runs_killed_and_resumed_equal_the_uninterrupted_run(
    optimiser: str, tmp_path: Path, launcher: Launcher
) -> None:
    """Fronts, Optuna's rebuilt histories and ParEGO weights survive SIGKILL + resume."""
    spec = ROOT / "examples" / "pareto-flat-straight.yaml"
    settings = [*PARETO_SMALL, "--set", f"optimiser.kind={optimiser}"]
    _killed_thrice_equals_uninterrupted(launcher, spec, settings, tmp_path)


def test_the_codesign_example_killed_and_resumed_equals_the_uninterrupted_run(
    tmp_path: Path, launcher: Launcher
) -> None:
    """Declared genes (tips, C-leg, gait) on rough ground: CMA-ES state, the gene layout and
    the rough maps drawn per episode survive SIGKILL + resume."""
    spec = ROOT / "examples" / "codesign-rough.yaml"
    _killed_thrice_equals_uninterrupted(launcher, spec, PARETO_SMALL, tmp_path)


def test_a_tpe_run_killed_and_resumed_equals_the_uninterrupted_run(
    tmp_path: Path, launcher: Launcher
) -> None:
    """Optuna's TPE history (10 random trials, then the model's) rebuilt from both checkpoints."""
    spec = ROOT / "examples" / "quickstart.yaml"
    settings = [*SMALL3, "--set", "optimiser.kind=tpe"]
    _killed_thrice_equals_uninterrupted(launcher, spec, settings, tmp_path)


def test_a_worker_killed_mid_evaluation_is_retried_with_the_same_result() -> None:
    from roachevo.backends.process import ProcessBackend
    from roachevo.backends.serial import SerialBackend
    from roachevo.design.io import design_from_source
    from roachevo.spec.loader import load_spec

    spec = load_spec(QUICK, overrides=["episode.steps=600"]).spec
    designs = [design_from_source(spec, "standard")] * 6
    seeds = [[i] for i in range(6)]
    expected = [e.metrics for e in SerialBackend(spec).evaluate(designs, seeds)]
    with ProcessBackend(spec, 2) as backend:
        backend.evaluate(designs[:2], seeds[:2])  # start the pool
        victim = next(iter(backend._pool._processes))  # type: ignore[union-attr]
        killer = threading.Timer(0.05, os.kill, (victim, signal.SIGKILL))
        killer.start()
        got = [e.metrics for e in backend.evaluate(designs, seeds)]
        killer.join()
        assert victim not in backend._pool._processes  # type: ignore[union-attr]
    assert got == expected


# run in the process the launcher forks, before `roachevo run`: the disk fills up at the
# count-th checkpoint written, or at the count-th batch of rows stored
INJECT = textwrap.dedent(
    """
    import errno
    import roachevo.store.checkpoint as ck
    import roachevo.store.database as db
    where, count = {where!r}, {count}
    calls = {{"n": 0}}

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    if where == "checkpoint":
        real = ck.write_fsync
        def write(path, data):
            calls["n"] += 1
            if calls["n"] >= count:
                full()
            return real(path, data)
        ck.write_fsync = write
    else:
        real_add = db.Database.add_evaluations
        def add(self, rows):
            calls["n"] += 1
            if calls["n"] >= count:
                self._conn.execute("PRAGMA max_page_count = 1")  # the disk is full now
            return real_add(self, rows)
        db.Database.add_evaluations = add
    """
)


@pytest.mark.parametrize(("where", "count"), [("checkpoint", 3), ("database", 6)])
def test_disk_full_is_a_clear_error_and_resume_works_after(
    reference: Path, tmp_path: Path, launcher: Launcher, where: str, count: int
) -> None:
    args = ["run", QUICK, "--runs-dir", str(tmp_path), *SMALL]
    proc = launcher.run(args, prelude=INJECT.format(where=where, count=count), timeout=300)
    assert proc.returncode in (1, 2), proc.stderr
    assert "disk full" in proc.stderr.lower() and "Traceback" not in proc.stderr
    run_dir = tmp_path / "quickstart"
    if where == "checkpoint":
        loaded = RunDir.open(run_dir).load_checkpoint()
        assert loaded is not None and loaded[0] >= 1  # the previous checkpoint still loads
    result = runner.invoke(app, ["resume", str(run_dir)])
    assert result.exit_code == 0, result.output
    assert run_rows(run_dir) == run_rows(reference)


def _copy(reference: Path, tmp_path: Path) -> Path:
    target = tmp_path / "copy"
    subprocess.run(["cp", "-r", str(reference), str(target)], check=True)
    return target


def test_a_corrupted_checkpoint_falls_back_or_is_named(reference: Path, tmp_path: Path) -> None:
    run_dir = _copy(reference, tmp_path)
    ckpt = run_dir / "checkpoint.pt"
    data = bytearray(ckpt.read_bytes())
    data[len(data) // 2] ^= 0xFF
    ckpt.write_bytes(bytes(data))
    result = runner.invoke(app, ["resume", str(run_dir), "--generations", "7"])
    assert result.exit_code == 0, result.output
    assert "checkpoint.pt" in result.output and "warning" in result.output
    for name in ("checkpoint.pt", "checkpoint.prev.pt"):
        (run_dir / name).write_bytes(b"garbage")
    result = runner.invoke(app, ["resume", str(run_dir), "--generations", "8"])
    assert result.exit_code == 2
    assert "checkpoint.pt" in result.stderr and "Traceback" not in result.output


def test_a_truncated_database_is_named(reference: Path, tmp_path: Path) -> None:
    run_dir = _copy(reference, tmp_path)
    for extra in ("run.sqlite-wal", "run.sqlite-shm"):
        (run_dir / extra).unlink(missing_ok=True)
    db = run_dir / "run.sqlite"
    db.write_bytes(db.read_bytes()[:3000])
    for command in (["show", str(run_dir)], ["resume", str(run_dir)], ["report", str(run_dir)]):
        result = runner.invoke(app, command)
        assert result.exit_code == 2, (command, result.output)
        assert "run.sqlite" in result.stderr and "Traceback" not in result.output


def test_a_hand_edited_database_row_is_detected(reference: Path, tmp_path: Path) -> None:
    import sqlite3

    run_dir = _copy(reference, tmp_path)
    with sqlite3.connect(run_dir / "run.sqlite") as conn:
        conn.execute("UPDATE evaluations SET objective = 0.0001 WHERE id = 5")
    result = runner.invoke(app, ["show", str(run_dir)])
    assert result.exit_code == 2
    assert "run.sqlite: evaluations row id 5 does not match its checksum" in result.stderr


def test_unstable_designs_fail_with_a_reason_and_the_run_goes_on(tmp_path: Path) -> None:
    # heavy, long tips on soft springs flip the robot: the run must record that and go on
    args = [
        "run",
        QUICK,
        "--runs-dir",
        str(tmp_path),
        *SMALL,
        "--set",
        "design_space.tip_height={min: 0.035, max: 0.05}",
        "--set",
        "design_space.tip_mass={min: 0.02, max: 0.04}",
        "--set",
        "constraints.infeasible=penalty",
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    with RunDir.open(tmp_path / "quickstart").database(readonly=True) as db:
        failed = [r for r in db.evaluations(role="search") if r.failure]
        assert len(db.generations()) == 6
    assert failed and all(r.objective == float("inf") for r in failed)
    assert {r.failure for r in failed} & {"body flipped", "body flung away"} or any(
        "did not move" in r.failure for r in failed
    )


def test_two_runs_into_one_runs_directory_at_once(tmp_path: Path, launcher: Launcher) -> None:
    procs = [
        launcher.start(
            ["run", QUICK, "--runs-dir", str(tmp_path), "--name", name, *SMALL3, "--json"]
        )
        for name in ("left", "right")
    ]
    # meanwhile show and compare-style readers poll the runs being written: at once until
    # each run has been read once, then every 0.5 s (each show reads the spec and database:
    # polling faster only competes)
    deadline = time.time() + 180
    seen = {"left": 0, "right": 0}
    while any(p.poll() is None for p in procs) and time.time() < deadline:
        for name in ("left", "right"):
            if (tmp_path / name / "manifest.json").exists():
                result = runner.invoke(app, ["show", str(tmp_path / name), "--json"])
                assert result.exit_code == 0, result.output
                seen[name] += 1
        time.sleep(0.5 if all(seen.values()) else 0.02)
    outs = [p.wait(timeout=180) for p in procs]
    assert [o.returncode for o in outs] == [0, 0], [o.stderr[-500:] for o in outs]
    assert sum(seen.values()) > 0
    left, right = (json.loads(o.stdout) for o in outs)
    assert left["status"] == right["status"] == "finished"
    assert run_rows(tmp_path / "left") == run_rows(tmp_path / "right")  # same spec, same seed


def test_disk_errors_other_than_full_are_named(tmp_path: Path, monkeypatch) -> None:
    import roachevo.store.manifest as manifest

    def broken(*args, **kwargs):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(manifest, "write_fsync", broken)
    result = runner.invoke(app, ["run", QUICK, "--runs-dir", str(tmp_path), *SMALL])
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert "Input/output error" in result.stderr or "I/O" in result.stderr


def test_an_atlas_run_killed_and_resumed_equals_the_uninterrupted_run(
    tmp_path: Path, launcher: Launcher
) -> None:
    """MAP-Elites' archive (replayed from its seeds and history) and the atlas's validation
    survive SIGKILL + resume: the rows and atlas.json equal the uninterrupted run's."""
    spec = ROOT / "examples" / "atlas-flat-straight.yaml"
    settings = [
        *PARETO_SMALL[:-2],  # all but validation.episodes=0
        *("--set", "validation.episodes=3", "--set", "validation.top_k=1"),
    ]
    run_dir, done = launcher.kill_chain(OPTIMISER_POINTS, tmp_path / "crash", spec, settings)
    assert done == [2, 1, 3]
    reference = _run(spec, tmp_path / "ref", settings)
    assert run_rows(_resumed(run_dir)) == run_rows(reference)
    atlas = (run_dir / "atlas.json").read_text()
    assert atlas == (reference / "atlas.json").read_text()
    assert json.loads(atlas)["validated"] and json.loads(atlas)["cells"]
