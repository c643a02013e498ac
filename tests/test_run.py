"""``roachevo run``, ``resume`` and ``show``: reproducibility, kills, resume = uninterrupted."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from roachevo.cli.app import app
from roachevo.store import RunDir

from .conftest import ROOT, run_rows

pytestmark = pytest.mark.slow
runner = CliRunner()
QUICK = str(ROOT / "examples" / "quickstart.yaml")
# A small but complete run: 4 generations x 2 iterations x 4 designs, 300-step episodes.
SMALL = [
    "--set",
    "evolution.generations=4",
    "--set",
    "optimiser.population=4",
    "--set",
    "optimiser.iterations=2",
    "--set",
    "episode.steps=300",
]


def run_cli(*args: str) -> object:
    result = runner.invoke(app, list(args))
    assert "Traceback" not in result.output, result.output
    return result


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    """One uninterrupted small run that the other tests compare against."""
    runs = tmp_path_factory.mktemp("ref")
    result = run_cli("run", QUICK, "--runs-dir", str(runs), *SMALL, "--json")
    assert result.exit_code == 0, result.stderr
    return runs / "quickstart"


def test_run_end_to_end_and_show(reference: Path) -> None:
    summary = json.loads(run_cli("show", str(reference), "--json").stdout)
    assert summary["status"] == "finished"
    assert summary["generations_done"] == 4
    assert summary["evaluations"] == 4 * 2 * 4
    best = summary["best"]
    assert set(best) >= {"design", "objective", "metrics"}
    assert best["objective"] <= summary["initial"]["objective"]
    manifest = json.loads((reference / "manifest.json").read_text())
    assert {"roachevo", "mujoco", "dm_control", "torch", "numpy", "python"} <= set(
        manifest["versions"]
    )
    spec_text = (reference / "spec.yaml").read_text()
    assert "generations: 4" in spec_text and "population: 4" in spec_text
    # every generation has its standard-leg reference and one summary row
    with RunDir.open(reference).database(readonly=True) as db:
        assert len(db.evaluations(role="standard")) == 4
        assert len(db.evaluations(role="initial")) == 1
        assert [g.generation for g in db.generations()] == [0, 1, 2, 3]
    human = run_cli("show", str(reference))
    assert "validated best" in human.stderr and "search best" in human.stderr
    assert "N m/rad" in human.stderr and "Held-out validation" in human.stderr
    assert "not tested (nothing varies between episodes)" in human.stderr


def test_same_spec_and_seed_give_identical_databases(reference: Path, tmp_path: Path) -> None:
    result = run_cli("run", QUICK, "--runs-dir", str(tmp_path), *SMALL)
    assert result.exit_code == 0, result.stderr
    assert run_rows(tmp_path / "quickstart") == run_rows(reference)


def test_process_backend_with_two_workers_matches_serial(reference: Path, tmp_path: Path) -> None:
    result = run_cli(
        "run",
        QUICK,
        "--runs-dir",
        str(tmp_path),
        *SMALL,
        "--set",
        "evaluation.backend=process",
        "--workers",
        "2",
    )
    assert result.exit_code == 0, result.stderr
    serial, process = run_rows(reference), run_rows(tmp_path / "quickstart")
    # the spec differs only in its backend, not in any stored evaluation
    assert process == serial


def test_a_different_seed_gives_a_different_run(reference: Path, tmp_path: Path) -> None:
    result = run_cli("run", QUICK, "--runs-dir", str(tmp_path), *SMALL, "--seed", "1")
    assert result.exit_code == 0
    assert run_rows(tmp_path / "quickstart") != run_rows(reference)


def test_existing_run_dir_is_refused(reference: Path) -> None:
    result = run_cli("run", QUICK, "--runs-dir", str(reference.parent), *SMALL)
    assert result.exit_code == 2
    assert "roachevo resume" in result.stderr


def test_resume_extends_a_finished_run(reference: Path, tmp_path: Path) -> None:
    short = [a if a != "evolution.generations=4" else "evolution.generations=2" for a in SMALL]
    assert run_cli("run", QUICK, "--runs-dir", str(tmp_path), *short).exit_code == 0
    result = run_cli("resume", str(tmp_path / "quickstart"), "--generations", "4")
    assert result.exit_code == 0, result.stderr
    assert run_rows(tmp_path / "quickstart") == run_rows(reference)
    refused = run_cli("resume", str(tmp_path / "quickstart"), "--generations", "3")
    assert refused.exit_code == 2 and "at least 4" in refused.stderr


def test_a_checkpoint_another_version_wrote_is_one_line_not_a_traceback(
    reference: Path, tmp_path: Path
) -> None:
    """A verified checkpoint whose loop snapshot has an unknown version (as a later roachevo
    might write): resume names the file in one line and exits 2."""
    from roachevo.store.checkpoint import read_checkpoint, save_checkpoint

    copy = tmp_path / "other-version"
    subprocess.run(["cp", "-r", str(reference), str(copy)], check=True)
    spec_hash = json.loads((copy / "manifest.json").read_text())["spec_hash"]
    path = copy / "checkpoint.pt"
    generation, state = read_checkpoint(path, spec_hash)
    state["version"] = 99
    prev = copy / "checkpoint.prev.pt"
    save_checkpoint(path, prev, spec_hash=spec_hash, generation=generation, state=state)
    result = run_cli("resume", str(copy), "--generations", "5")
    assert result.exit_code == 2, result.stderr
    assert "checkpoint.pt: does not restore (unknown loop snapshot version 99)" in result.stderr
    assert "Traceback" not in result.stderr


def test_a_bug_keeps_its_traceback(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Only the project's own errors (store, spec, backend, reference point) become one-line
    messages; a ValueError from a bug is not dressed up as a user's mistake."""
    from roachevo.evolve.loop import Evolution

    def broken(self: object, total: int) -> None:
        raise ValueError("a bug")

    monkeypatch.setattr(Evolution, "run", broken)
    result = run_cli("run", QUICK, "--runs-dir", str(tmp_path), *SMALL)
    assert isinstance(result.exception, ValueError) and str(result.exception) == "a bug"
    manifest = json.loads((tmp_path / "quickstart" / "manifest.json").read_text())
    assert manifest["status"] == "failed" and manifest["message"] == "ValueError: a bug"


def test_resume_refuses_an_edited_spec_and_non_runs(reference: Path, tmp_path: Path) -> None:
    copy = tmp_path / "edited"
    subprocess.run(["cp", "-r", str(reference), str(copy)], check=True)
    spec = copy / "spec.yaml"
    spec.write_text(spec.read_text().replace("seed: 0", "seed: 3"))
    result = run_cli("resume", str(copy))
    assert result.exit_code == 2 and "spec" in result.stderr and "hash" in result.stderr
    result = run_cli("resume", str(tmp_path))
    assert result.exit_code == 2 and "not a roachevo run directory" in result.stderr
    result = run_cli("resume", str(tmp_path / "missing"))
    assert result.exit_code == 2 and "no such run directory" in result.stderr


# SIGKILL then resume: tests/test_faults.py kills one run at every point of its write sequence
# (tests/killpoint.py: after a batch's rows, before a generation's summary, half-way through
# the first and a later checkpoint, ...), checks that `show` calls it interrupted each time and
# that the resumed run equals the uninterrupted one.


def _default_sigint() -> None:
    """In the child: Ctrl-C's default disposition, which a shell's background job (CI under
    nohup) inherits as "ignored"; Python then installs no KeyboardInterrupt handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


SIGNALS = [(signal.SIGINT, 130, "Ctrl-C"), (signal.SIGTERM, 143, "SIGTERM")]
SIGNALS.append((signal.SIGHUP, 129, "SIGHUP"))


@pytest.mark.parametrize(("sig", "code", "cause"), SIGNALS, ids=[s[2] for s in SIGNALS])
def test_ctrl_c_sigterm_and_sighup_stop_cleanly_and_say_how_to_resume(
    reference: Path, tmp_path: Path, sig: signal.Signals, code: int, cause: str
) -> None:
    """What a batch scheduler sends (SIGTERM) and a closed terminal (SIGHUP) stop a run as
    Ctrl-C does: last checkpoint kept, status interrupted, resume command, 128 + signal."""
    for attempt in range(3):  # a fast machine may finish the small run before the signal
        runs = tmp_path / f"attempt{attempt}"
        args = ["run", QUICK, "--runs-dir", str(runs), *SMALL]
        proc = subprocess.Popen(
            [sys.executable, "-m", "roachevo", *args],
            stderr=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            preexec_fn=_default_sigint,
        )
        run_dir = runs / "quickstart"
        deadline = time.time() + 120
        while time.time() < deadline:  # wait for the first finished generation
            if (run_dir / "checkpoint.pt").exists():
                break
            time.sleep(0.005)
        proc.send_signal(sig)
        _, stderr = proc.communicate(timeout=120)
        if proc.returncode != 0:
            break
    else:
        pytest.skip("the run finished before the interrupt arrived, three times")
    assert proc.returncode == code, stderr
    assert f"interrupted ({cause}) after generation" in stderr
    assert f"roachevo resume {run_dir}" in stderr
    assert "Traceback" not in stderr
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["status"] == "interrupted"
    assert manifest["message"].startswith(f"interrupted ({cause})")
    assert run_cli("resume", str(run_dir)).exit_code == 0
    assert run_rows(run_dir) == run_rows(reference)


def test_sigterm_of_run_seeds_resumes_the_interrupted_seed_and_skips_finished_ones(
    tmp_path: Path,
) -> None:
    """SIGTERM while seed 1 of ``--seeds 0-2`` runs: exit 143; rerunning the command skips
    seed 0, resumes seed 1 and runs seed 2, and every run equals an uninterrupted one."""
    args = ["run", QUICK, "--seeds", "0-2", *SMALL]
    ref = tmp_path / "ref"
    assert run_cli(*args, "--runs-dir", str(ref)).exit_code == 0
    runs = tmp_path / "runs"
    cmd = [sys.executable, "-m", "roachevo", *args, "--runs-dir", str(runs)]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    deadline = time.time() + 180
    while time.time() < deadline and not (runs / "quickstart-s1" / "checkpoint.pt").exists():
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=120)
    if proc.returncode == 0:
        pytest.skip("the study finished before the signal arrived")
    assert proc.returncode == 143, stderr
    assert "rerun the same command to continue the remaining seeds" in stderr
    assert "Traceback" not in stderr
    status = {
        k: json.loads((runs / f"quickstart-s{k}" / "manifest.json").read_text())["status"]
        for k in (0, 1)
    }
    assert status == {0: "finished", 1: "interrupted"}
    assert not (runs / "quickstart-s2").exists()
    again = run_cli(*args, "--runs-dir", str(runs))  # the same command, in this process
    assert again.exit_code == 0, again.stderr
    assert f"{runs / 'quickstart-s0'}: already finished" in again.stderr
    for k in (0, 1, 2):
        assert run_rows(runs / f"quickstart-s{k}") == run_rows(ref / f"quickstart-s{k}")


def test_a_second_process_on_the_same_run_is_refused(reference: Path, tmp_path: Path) -> None:
    copy = tmp_path / "copy"
    subprocess.run(["cp", "-r", str(reference), str(copy)], check=True)
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time\nfrom roachevo.store import RunLock\n"
            f"lock = RunLock({str(copy)!r}).acquire()\nprint('held', flush=True)\ntime.sleep(60)",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        result = run_cli("resume", str(copy), "--generations", "5")
        assert result.exit_code == 2
        assert f"process {holder.pid}" in result.stderr
        assert json.loads(run_cli("show", str(copy), "--json").stdout)["generations_done"] == 4
    finally:
        holder.kill()
        holder.wait()


@pytest.mark.parametrize(
    "example", ["flat-straight", "flat-curved", "hilly-straight", "hilly-curved"]
)
def test_every_thesis_example_runs_with_every_optimiser(example: str, tmp_path: Path) -> None:
    kinds = ("reinforce", "actor_critic", "hill_climb", "genetic", "cmaes", "random", "tpe", "gp")
    for kind in kinds:
        extra = ", parents: 2" if kind == "genetic" else ""
        result = run_cli(
            "run",
            str(ROOT / "examples" / f"{example}.yaml"),
            "--runs-dir",
            str(tmp_path),
            "--name",
            kind,
            "--set",
            f"optimiser={{kind: {kind}, population: 4, iterations: 1{extra}}}",
            "--set",
            "evolution.generations=2",
            "--set",
            "episode.steps=150",
            "--set",
            "evaluation.backend=serial",
            "--json",
        )
        assert result.exit_code == 0, (kind, result.stderr)
        summary = json.loads(result.stdout)
        assert summary["generations_done"] == 2 and summary["evaluations"] == 8, kind


NO_TORCH = """
import sys
from roachevo.cli.app import app
try:
    app(sys.argv[1:])
except SystemExit as exc:
    assert exc.code in (0, None), exc.code
print("torch" in sys.modules)
"""


def test_a_method_without_torch_runs_and_resumes_without_importing_it(tmp_path: Path) -> None:
    """Hill climbing's checkpoints are JSON: neither run nor resume imports torch (about a
    second and 150 MB), and the resumed run equals an uninterrupted one."""
    hill = ["--set", "optimiser.kind=hill_climb", *SMALL[:2], *SMALL[6:]]
    ref = tmp_path / "ref"
    assert run_cli("run", QUICK, "--runs-dir", str(ref), *hill).exit_code == 0
    runs = tmp_path / "runs"
    short = [a.replace("generations=4", "generations=2") for a in hill]
    for args in (
        ["run", QUICK, "--runs-dir", str(runs), *short],
        ["resume", str(runs / "quickstart"), "--generations", "4"],
    ):
        proc = subprocess.run(
            [sys.executable, "-c", NO_TORCH, *args], capture_output=True, text=True, timeout=600
        )
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.strip().splitlines()[-1] == "False", f"{args[0]} imported torch"
    assert run_rows(runs / "quickstart") == run_rows(ref / "quickstart")
