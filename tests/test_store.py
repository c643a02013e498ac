"""The run store: run directories, the database, checkpoints, the lock, crash safety."""

from __future__ import annotations

import errno
import io
import json
import math
import os
import random
import signal
import sqlite3
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from roachevo.spec.loader import LoadedSpec, load_spec
from roachevo.store import (
    Database,
    EvaluationRow,
    GenerationRow,
    RunDir,
    RunLock,
    StoreError,
    is_run_dir,
    open_readonly,
)
from roachevo.store import checkpoint as ckpt

from .conftest import ROOT

ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


@pytest.fixture(scope="module")
def loaded() -> LoadedSpec:
    return load_spec(ROOT / "examples" / "quickstart.yaml")


@pytest.fixture
def run(tmp_path: Path, loaded: LoadedSpec) -> RunDir:
    return RunDir.create(tmp_path / "runs", "r1", loaded, 7, ["roachevo", "run", "q.yaml"])


def evaluation(gen: int, cand: int, role: str = "search", **kw: Any) -> EvaluationRow:
    fields: dict[str, Any] = {
        "generation": gen,
        "iteration": kw.pop("iteration", 0),
        "candidate": cand,
        "role": role,
        "design": {"primitive": "cube", "tip_mass": 0.01 * (cand + 1), "joints": 2},
        "genome": [0.1, -0.2, cand],
        "objective": 1.0 + cand,
        "feasible": True,
        "failure": None,
        "metrics": {"deviation": 0.5, "cot": 3.25},
        "seeds": [gen, cand],
        "wall_time": random.random(),
    }
    fields.update(kw)
    return EvaluationRow(**fields)


def generation(gen: int, **kw: Any) -> GenerationRow:
    fields: dict[str, Any] = {
        "generation": gen,
        "candidate_design": {"a": 1.0},
        "best_design": {"a": 2.0 + gen},
        "best_objective": 1.5,
        "best_so_far": 1.25,
        "standard_objective": math.inf,
        "evaluations": 4,
        "failures": 1,
        "wall_time": random.random(),
        "metrics": {"deviation": 0.5},
    }
    fields.update(kw)
    return GenerationRow(**fields)


# --- run directory and manifest -------------------------------------------------------------


def test_create_open_round_trip(run: RunDir, loaded: LoadedSpec) -> None:
    assert is_run_dir(run.path) and RunDir.is_run_dir(run.path)
    again = RunDir.open(run.path)
    assert again.spec_text() == loaded.canonical_yaml()
    assert again.spec_hash == loaded.hash == again.loaded_spec().hash
    assert again.name == "r1"
    leftovers = [p.name for p in run.path.parent.iterdir() if p.name.startswith(".")]
    assert leftovers == []


def test_manifest_fields(run: RunDir, loaded: LoadedSpec) -> None:
    m = run.manifest()
    assert m["format_version"] == 1 and m["name"] == "r1" and m["spec_hash"] == loaded.hash
    assert m["status"] == "running" and m["message"] == ""
    assert m["command"] == ["roachevo", "run", "q.yaml"]
    assert (m["generations_planned"], m["generations_done"]) == (7, 0)
    assert set(m["versions"]) == {"roachevo", "python", "numpy", "torch", "mujoco", "dm_control"}
    assert m["versions"]["torch"] == torch.__version__
    assert datetime.fromisoformat(m["created"]).utcoffset() is not None


def test_update_manifest_is_atomic(run: RunDir, monkeypatch: pytest.MonkeyPatch) -> None:
    out = run.update_manifest(status="finished", generations_done=7, message="done")
    assert run.manifest() == out and out["status"] == "finished"
    assert [p.name for p in run.path.iterdir() if p.name.endswith(".tmp")] == []

    def fail(*args: Any) -> None:
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(os, "replace", fail)
    with pytest.raises(StoreError, match=r"manifest\.json"):
        run.update_manifest(status="failed")
    monkeypatch.undo()
    assert run.manifest()["status"] == "finished"  # the old file, whole
    with pytest.raises(StoreError, match="status 'paused'"):
        run.update_manifest(status="paused")
    with pytest.raises(ValueError, match="spec_hash"):
        run.update_manifest(spec_hash="x")


def test_manifest_disk_full(run: RunDir, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(os, "fsync", _enospc)
    with pytest.raises(StoreError, match=r"manifest.json: disk full"):
        run.update_manifest(generations_done=3)
    monkeypatch.undo()
    assert run.manifest()["generations_done"] == 0


def test_broken_manifest_names_the_file(run: RunDir) -> None:
    run.manifest_path.write_text("{not json", encoding="utf-8")
    with pytest.raises(StoreError, match=r"manifest.json: not valid JSON \(line 1"):
        RunDir.open(run.path)
    data = {"format_version": 9}
    run.manifest_path.write_text(json.dumps(data), encoding="utf-8")
    with pytest.raises(StoreError, match="newer roachevo"):
        RunDir.open(run.path)


def test_existing_run_is_refused_with_resume_hint(run: RunDir, loaded: LoadedSpec) -> None:
    with pytest.raises(StoreError, match=f"roachevo resume {run.path}"):
        RunDir.create(run.path.parent, "r1", loaded, 7, [])


def test_existing_empty_dir_is_used_but_other_dirs_refused(
    tmp_path: Path, loaded: LoadedSpec
) -> None:
    (tmp_path / "empty").mkdir()
    assert is_run_dir(RunDir.create(tmp_path, "empty", loaded, 1, []).path)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "notes.txt").write_text("mine")
    with pytest.raises(StoreError, match="not a run directory"):
        RunDir.create(tmp_path, "full", loaded, 1, [])
    assert (tmp_path / "full" / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize("name", ["../x", "/abs", "a/b", "..", ".", "", ".hidden", "a\0b", "a\n"])
def test_names_that_escape_are_refused(tmp_path: Path, loaded: LoadedSpec, name: str) -> None:
    runs = tmp_path / "deep" / "runs"
    with pytest.raises(StoreError, match="run name"):
        RunDir.create(runs, name, loaded, 1, [])
    assert not (tmp_path / "deep" / "x").exists() and not Path("/abs").exists()


def test_symlinked_run_dir_refused_but_symlinked_runs_dir_fine(
    tmp_path: Path, loaded: LoadedSpec
) -> None:
    real = RunDir.create(tmp_path / "runs", "real", loaded, 1, [])
    (tmp_path / "runs" / "link").symlink_to(real.path)
    with pytest.raises(StoreError, match="symbolic link"):
        RunDir.open(tmp_path / "runs" / "link")
    assert not is_run_dir(tmp_path / "runs" / "link")
    (tmp_path / "elsewhere").mkdir()
    (tmp_path / "runs" / "out").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(StoreError, match="symbolic link"):
        RunDir.create(tmp_path / "runs", "out", loaded, 1, [])
    assert list((tmp_path / "elsewhere").iterdir()) == []
    (tmp_path / "runs-link").symlink_to(tmp_path / "runs")
    assert is_run_dir(RunDir.create(tmp_path / "runs-link", "via", loaded, 1, []).path)


def test_not_a_run_dir(tmp_path: Path, run: RunDir) -> None:
    with pytest.raises(StoreError, match=r"is not a roachevo run directory \(no manifest.json\)"):
        RunDir.open(tmp_path)
    with pytest.raises(StoreError, match="no such run directory"):
        RunDir.open(tmp_path / "missing")
    run.database_path.unlink()
    with pytest.raises(StoreError, match=r"no run.sqlite"):
        RunDir.open(run.path)
    assert not is_run_dir(run.path)


def test_edited_spec_is_detected(run: RunDir) -> None:
    text = run.spec_text().replace("seed: ", "seed: 1", 1)
    run.spec_path.write_text(text, encoding="utf-8")
    with pytest.raises(StoreError, match=r"spec.yaml: its hash differs"):
        run.loaded_spec()


# --- database -------------------------------------------------------------------------------


def test_evaluation_rows_round_trip(run: RunDir) -> None:
    rows = [
        evaluation(1, 0),
        evaluation(0, 2, objective=math.inf, feasible=False, failure="tip too heavy"),
        evaluation(0, 1, genome=None, metrics={"x": math.inf}),
        evaluation(0, 0, "standard", design={"primitive": "sphere", "np": np.float32(0.5)}),
        evaluation(0, 0, iteration=1),
    ]
    with run.database() as db:
        db.add_evaluations(rows)
        got = db.evaluations()
        raw = sqlite3.connect(run.database_path).execute("SELECT objective FROM evaluations")
        assert sorted(r[0] is None for r in raw) == [False] * 4 + [True]
        assert db.count_evaluations() == 5
        assert db.count_evaluations(generation=0, role="search") == 3
        assert [(r.generation, r.iteration, r.role, r.candidate) for r in got] == [
            (0, 0, "search", 1),
            (0, 0, "search", 2),
            (0, 0, "standard", 0),
            (0, 1, "search", 0),
            (1, 0, "search", 0),
        ]
        assert [r.role for r in db.evaluations(role="standard")] == ["standard"]
    failed = got[1]
    assert failed.objective == math.inf and not failed.feasible
    assert failed.failure == "tip too heavy"
    assert got[0].genome is None and got[0].metrics == {"x": math.inf}
    assert got[2].design == {"primitive": "sphere", "np": 0.5}
    assert got[4] == rows[0].__class__(**{**rows[0].__dict__, "id": got[4].id})
    assert got[4].seeds == (1, 0) and got[4].genome == (0.1, -0.2, 0.0)


def test_generation_rows_round_trip(run: RunDir) -> None:
    with run.database() as db:
        assert db.last_generation() is None
        rows = [generation(1), generation(0, best_objective=math.inf, best_so_far=math.inf)]
        for row in rows:
            db.add_generation(row)
        assert db.generations() == sorted(rows, key=lambda r: r.generation)
        assert db.last_generation() == 1
        with pytest.raises(StoreError, match="generation 1 is already stored"):
            db.add_generation(generation(1))


def test_delete_after(run: RunDir) -> None:
    with run.database() as db:
        for g in range(4):
            db.add_evaluations([evaluation(g, 0), evaluation(g, 0, "standard")])
            db.add_generation(generation(g))
        assert db.delete_after(1) == 6
        assert [r.generation for r in db.generations()] == [0, 1]
        assert {r.generation for r in db.evaluations()} == {0, 1}
        db.add_evaluations([evaluation(2, 0)])  # redoing a dropped generation is allowed


def test_dump_rows_ignores_wall_time_and_insertion_order(tmp_path: Path) -> None:
    rows = [evaluation(g, c) for g in range(2) for c in range(3)]
    dumps = []
    for i, order in enumerate((rows, rows[::-1])):
        with Database.create(tmp_path / f"{i}.sqlite") as db:
            db.add_evaluations(order)
            db.add_generation(generation(0))
            dumps.append(db.dump_rows())
    assert dumps[0] == dumps[1] and len(dumps[0]) == 7
    with Database.open(tmp_path / "1.sqlite") as db:
        db.delete_after(0)
        db.add_evaluations([evaluation(1, c, objective=9.0) for c in range(3)])
        assert db.dump_rows() != dumps[0]
        assert len(db.dump_rows(exclude=())[0]) == len(dumps[0][0]) + 2


def test_unique_violation_is_a_store_error_and_writes_nothing(run: RunDir) -> None:
    with run.database() as db:
        db.add_evaluations([evaluation(0, 0)])
        with pytest.raises(StoreError, match=r"candidate 0, role 'search'\) is already stored"):
            db.add_evaluations([evaluation(0, 1), evaluation(0, 0)])
        assert db.count_evaluations() == 1


def test_database_disk_full(run: RunDir) -> None:
    with run.database() as db:
        db.add_evaluations([evaluation(0, 0)])
        pages = db._conn.execute("PRAGMA page_count").fetchone()[0]
        db._conn.execute(f"PRAGMA max_page_count = {pages + 1}")  # SQLite's own SQLITE_FULL
        big = {"blob": "x" * 20000}
        with pytest.raises(StoreError, match=r"run.sqlite: disk full"):
            db.add_evaluations([evaluation(1, c, design=big) for c in range(20)])
        assert db.count_evaluations() == 1


def test_foreign_or_broken_databases_are_refused(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.sqlite"
    garbage.write_bytes(b"hello world" * 500)
    foreign = tmp_path / "foreign.sqlite"
    sqlite3.connect(foreign).execute("CREATE TABLE t (x)").connection.commit()
    for path in (garbage, foreign, tmp_path / "missing.sqlite"):
        for opener in (Database.open, open_readonly):
            with pytest.raises(StoreError, match=path.name):
                opener(path)
    newer = tmp_path / "newer.sqlite"
    Database.create(newer).close()
    with sqlite3.connect(newer) as conn:
        conn.execute("UPDATE meta SET value = '99' WHERE key = 'schema_version'")
    with pytest.raises(StoreError, match=r"schema_version 99 .* newer roachevo"):
        Database.open(newer)
    with sqlite3.connect(newer) as conn:
        conn.execute("UPDATE meta SET value = '1' WHERE key = 'schema_version'")
    with pytest.raises(StoreError, match=r"schema_version 1 .* older"):
        open_readonly(newer)


def test_corrupted_database_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "run.sqlite"
    with Database.create(path) as db:
        db.add_evaluations([evaluation(0, c, design={"pad": "y" * 3000}) for c in range(60)])
    data = bytearray(path.read_bytes())
    assert len(data) > 8 * 4096
    data[3 * 4096 : 5 * 4096] = os.urandom(2 * 4096)
    path.write_bytes(bytes(data))
    with pytest.raises(StoreError, match=r"run.sqlite: .*corrupt"):
        Database.open(path)


def test_readonly_reader_while_writer_holds_a_transaction(run: RunDir) -> None:
    with run.database() as db:
        db.add_evaluations([evaluation(0, 0)])
        with db.transaction() as conn:
            conn.execute("DELETE FROM evaluations")
            reader = run.database(readonly=True)
            assert reader.count_evaluations() == 1  # the last commit, without waiting
            with pytest.raises(StoreError, match="read-only"):
                reader.add_generation(generation(0))
        assert reader.count_evaluations() == 0
        reader.close()


# --- lock -----------------------------------------------------------------------------------

HOLD = """
import sys, time
from roachevo.store import RunLock
RunLock(sys.argv[1]).acquire()
print("locked", flush=True)
time.sleep(60)
"""


def test_lock_refuses_another_process_and_dies_with_it(run: RunDir) -> None:
    child = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(run.path)], stdout=subprocess.PIPE, text=True, env=ENV
    )
    try:
        assert child.stdout is not None and child.stdout.readline().strip() == "locked"
        with pytest.raises(StoreError, match=rf"r1 is in use by process {child.pid} on "):
            run.lock().acquire()
    finally:
        child.send_signal(signal.SIGKILL)
        child.wait()
    with run.lock() as lock:  # no stale lock after SIGKILL
        assert lock.held
        with pytest.raises(StoreError, match=f"process {os.getpid()}"):
            RunLock(run.path).acquire()
    assert not lock.held
    RunLock(run.path).acquire().release()


# --- checkpoints ----------------------------------------------------------------------------


def loop_state(seed: int = 0) -> dict[str, Any]:
    gen = torch.Generator().manual_seed(seed)
    model = torch.nn.Linear(3, 2)
    optim = torch.optim.Adam(model.parameters(), lr=0.01)
    model(torch.ones(1, 3)).sum().backward()
    optim.step()
    return {
        "generation": 3,
        "torch_rng": gen.get_state(),
        "numpy_rng": np.random.default_rng(seed).bit_generator.state,
        "legacy_rng": np.random.RandomState(seed).get_state(),
        "optimiser": optim.state_dict(),
        "model": model.state_dict(),
        "mean": np.linspace(0, 1, 5),
        "scalars": [np.float32(0.25), np.int64(-3), 2**80, math.inf, None, True, "x"],
        "arrays": (np.zeros((0, 2), np.int16), np.array([[1, 2]], dtype=">u4")),
        "best": {"design": {"tip": "cube"}, "objective": 1.5},
    }


def test_checkpoint_round_trip(run: RunDir) -> None:
    assert run.load_checkpoint() is None
    state = loop_state()
    run.save_checkpoint(3, state)
    loaded = run.load_checkpoint()
    assert loaded is not None
    gen, got, warning = loaded
    assert (gen, warning) == (3, None)
    restored = torch.Generator()
    restored.set_state(got["torch_rng"])
    expected = torch.Generator().manual_seed(0)
    assert torch.equal(torch.rand(5, generator=restored), torch.rand(5, generator=expected))
    bitgen = np.random.PCG64()
    bitgen.state = got["numpy_rng"]
    assert np.random.Generator(bitgen).random() == np.random.default_rng(0).random()
    assert np.array_equal(got["legacy_rng"][1], state["legacy_rng"][1])
    assert torch.equal(got["model"]["weight"], state["model"]["weight"])
    assert got["optimiser"]["state"][0]["step"] == state["optimiser"]["state"][0]["step"]
    assert np.array_equal(got["mean"], state["mean"]) and got["mean"].dtype == np.float64
    assert got["scalars"][:3] == [0.25, -3, 2**80] and type(got["scalars"][0]) is np.float32
    assert got["scalars"][3:] == [math.inf, None, True, "x"]
    assert got["arrays"][0].shape == (0, 2) and got["arrays"][1].dtype == np.dtype(">u4")
    assert got["best"] == state["best"]


def _same(a: Any, b: Any) -> bool:
    """Equal values of identical types, recursively; nan equals nan and -0.0 is not 0.0."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return (math.isnan(a) and math.isnan(b)) or (
            a == b and math.copysign(1, a) == math.copysign(1, b)
        )
    if isinstance(a, (np.ndarray, np.generic)):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, dict):
        return list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    return bool(a == b)


def test_a_state_without_torch_is_stored_as_exact_json(run: RunDir) -> None:
    """What the methods without torch checkpoint needs no torch to write or read, and comes
    back with every type, bit and key order intact."""
    state = {
        "numpy_rng": np.random.default_rng(7).bit_generator.state,
        "legacy_rng": np.random.RandomState(7).get_state(),
        "floats": [math.nan, -0.0, math.inf, -math.inf, 0.1 + 0.2, 5e-324, 1.7976931348623157e308],
        "ints": [2**80, -(2**70), 0, True, False, None],
        "nested": (1, (2.5, "s"), [(), []], {}),
        "keys": {3: "int key", (1, 2): "tuple key", "s": 1.0},
        "tagged": {"__roachevo_tuple__": "a user key that looks like a tag"},
        "arrays": [np.zeros((0, 2), np.int16), np.array([[1, 2]], dtype=">u4"), np.eye(3)],
        "scalars": [np.float32(0.25), np.int64(-3), np.bool_(True), np.float64(math.nan)],
    }
    run.save_checkpoint(2, state)
    payload = run.checkpoint_path.read_bytes()[ckpt.HEADER.size :]
    assert payload[:1] == b"{"  # JSON, not a torch.save archive
    loaded = run.load_checkpoint()
    assert loaded is not None and loaded[0] == 2 and loaded[2] is None
    assert _same(loaded[1], state)
    bitgen = np.random.PCG64()
    bitgen.state = loaded[1]["numpy_rng"]
    assert np.random.Generator(bitgen).random() == np.random.default_rng(7).random()
    run.save_checkpoint(3, {"t": torch.ones(2)})  # a tensor: torch.save, as before
    assert run.checkpoint_path.read_bytes()[ckpt.HEADER.size : ckpt.HEADER.size + 2] == b"PK"
    assert torch.equal(run.load_checkpoint()[1]["t"], torch.ones(2))


def test_unsupported_state_is_refused_at_save(run: RunDir) -> None:
    with pytest.raises(TypeError, match="refuses"):
        run.save_checkpoint(0, {"gen": torch.Generator()})
    with pytest.raises(TypeError, match="Python objects"):
        run.save_checkpoint(0, {"a": np.array([object()])})
    assert run.load_checkpoint() is None


def _only_checkpoint(run: RunDir, blob: bytes) -> None:
    run.save_checkpoint(0, {"x": 1})
    run.checkpoint_path.write_bytes(blob)


def _payload(**wrapper: Any) -> bytes:
    buffer = io.BytesIO()
    torch.save(wrapper, buffer)
    return buffer.getvalue()


def _flip(blob: bytes, at: int) -> bytes:
    return blob[:at] + bytes([blob[at] ^ 0x01]) + blob[at + 1 :]


def test_damaged_checkpoint_names_the_file(run: RunDir, loaded: LoadedSpec) -> None:
    run.save_checkpoint(0, loop_state())
    good = run.checkpoint_path.read_bytes()
    cases = {
        "checksum mismatch": _flip(good, len(good) // 2),
        "truncated": good[: len(good) - 100],
        "trailing bytes": good + b"\0",
        "not a roachevo checkpoint": os.urandom(5000),
        "format_version 2": ckpt.pack(
            _payload(format_version=2, spec_hash=loaded.hash, generation=0, state={})
        ),
        "another spec": ckpt.pack(
            _payload(format_version=1, spec_hash="0" * 64, generation=0, state={})
        ),
    }
    for message, blob in cases.items():
        run.checkpoint_path.write_bytes(blob)
        run.prev_checkpoint_path.unlink(missing_ok=True)
        with pytest.raises(StoreError, match=rf"r1/checkpoint.pt: .*{message}"):
            run.load_checkpoint()


def test_damaged_checkpoint_falls_back_to_previous(run: RunDir) -> None:
    run.save_checkpoint(4, {"g": 4})
    run.save_checkpoint(5, {"g": 5})
    blob = run.checkpoint_path.read_bytes()
    run.checkpoint_path.write_bytes(_flip(blob, len(blob) - 10))
    loaded = run.load_checkpoint()
    assert loaded is not None
    gen, state, warning = loaded
    assert (gen, state) == (4, {"g": 4})
    assert warning is not None
    assert "checkpoint.pt: checksum mismatch" in warning and "checkpoint.prev.pt" in warning
    run.save_checkpoint(5, {"g": 5})  # a damaged current file is not rotated onto prev
    assert ckpt.read_checkpoint(run.prev_checkpoint_path, run.spec_hash) == (4, {"g": 4})
    assert run.load_checkpoint() == (5, {"g": 5}, None)
    run.prev_checkpoint_path.write_bytes(b"junk")
    run.checkpoint_path.write_bytes(b"junk")
    with pytest.raises(StoreError, match=r"checkpoint.pt: .*; and .*checkpoint.prev.pt"):
        run.load_checkpoint()


def test_interrupted_replace_keeps_previous(run: RunDir, monkeypatch: pytest.MonkeyPatch) -> None:
    run.save_checkpoint(1, {"g": 1})
    real = os.replace

    def killed(src: Any, dst: Any) -> None:
        if Path(dst).name == "checkpoint.pt":
            raise OSError(errno.EIO, "simulated crash")
        real(src, dst)

    monkeypatch.setattr(os, "replace", killed)
    with pytest.raises(StoreError, match=r"checkpoint\.pt"):
        run.save_checkpoint(2, {"g": 2})
    monkeypatch.undo()
    assert run.load_checkpoint() == (1, {"g": 1}, None)


def _enospc(*args: Any) -> None:
    raise OSError(errno.ENOSPC, "No space left on device")


def test_checkpoint_disk_full_keeps_previous(run: RunDir, monkeypatch: pytest.MonkeyPatch) -> None:
    run.save_checkpoint(1, {"g": 1})
    monkeypatch.setattr(os, "fsync", _enospc)
    with pytest.raises(StoreError, match=r"checkpoint.pt: disk full while saving"):
        run.save_checkpoint(2, {"g": np.ones(1000)})
    monkeypatch.undo()
    assert run.load_checkpoint() == (1, {"g": 1}, None)
    assert [p.name for p in run.path.iterdir() if p.name.endswith(".tmp")] == []


WRITER = """
import sys, torch
from roachevo.store import RunDir
run = RunDir.open(sys.argv[1])
big = torch.randn(3_000_000)
for i in range(10_000):
    run.save_checkpoint(i, {"i": i, "big": big})
    print(i, flush=True)
"""


@pytest.mark.slow
@pytest.mark.parametrize("delay", [0.0, 0.03, 0.11])
def test_sigkill_during_checkpoint_writes_leaves_a_loadable_one(run: RunDir, delay: float) -> None:
    child = subprocess.Popen(
        [sys.executable, "-c", WRITER, str(run.path)], stdout=subprocess.PIPE, text=True, env=ENV
    )
    assert child.stdout is not None
    done = int(child.stdout.readline())
    time.sleep(delay)
    child.send_signal(signal.SIGKILL)
    child.wait()
    done = max([done, *(int(line) for line in child.stdout.read().split())])
    loaded = run.load_checkpoint()
    assert loaded is not None
    gen, state, warning = loaded
    assert warning is None and gen in (done, done + 1) and state["i"] == gen
    assert state["big"].shape == (3_000_000,)


class Evil:
    def __init__(self, target: Path) -> None:
        self.target = target

    def __reduce__(self) -> tuple[Any, ...]:
        return (os.mkdir, (str(self.target),))


def test_malicious_pickle_with_valid_checksum_is_refused(run: RunDir, tmp_path: Path) -> None:
    target = tmp_path / "pwned"
    payload = _payload(format_version=1, spec_hash=run.spec_hash, generation=0, state=Evil(target))
    run.checkpoint_path.write_bytes(ckpt.pack(payload))
    with pytest.raises(StoreError, match=r"checkpoint.pt: refused to load: .*mkdir"):
        run.load_checkpoint()
    assert not target.exists()


def test_importing_the_store_does_not_import_torch() -> None:
    code = "import sys, roachevo.store; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=ENV)
    assert out.stdout.strip() == "False", out.stderr
