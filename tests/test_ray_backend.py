"""The Ray backend on a real local Ray cluster (2 CPUs): the same rows as serial, a killed worker
retried, one-line errors for a missing or unreachable cluster, and a missing ray extra."""

from __future__ import annotations

import dataclasses
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

# Drivers must agree with the test cluster (started with authentication disabled): Ray 2.61
# reads RAY_AUTH_MODE once per process, at its first connection, and a driver without it tries
# token authentication as soon as ~/.ray/auth_token exists (the first local ray.init makes it).
os.environ.setdefault("RAY_AUTH_MODE", "disabled")
import ray
from typer.testing import CliRunner

from roachevo.backends.base import BackendError
from roachevo.backends.ray_backend import RayBackend
from roachevo.backends.registry import make_backend
from roachevo.backends.serial import SerialBackend
from roachevo.cli.app import app
from roachevo.design.io import design_from_tip
from roachevo.sim.evaluate import Evaluation
from roachevo.spec.loader import load_spec
from roachevo.spec.model import Spec

from .conftest import ROOT, run_rows

pytestmark = pytest.mark.slow
runner = CliRunner()
QUICK = str(ROOT / "examples" / "quickstart.yaml")
TINY = [
    *("--set", "evolution.generations=2", "--set", "optimiser.population=4"),
    *("--set", "optimiser.iterations=1", "--set", "episode.steps=200"),
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _ray_running_here() -> bool:
    """Whether any Ray cluster runs on this machine ('auto' would find it)."""
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if b"gcs_server" in cmdline.read_bytes():
                return True
        except OSError:
            continue
    return Path(tempfile.gettempdir(), "ray", "ray_current_cluster").exists()


@pytest.fixture(scope="module")
def cluster() -> Iterator[dict[str, str]]:
    """``ray start --head --num-cpus 2`` in its own process group and temp dir; torn down by
    signalling that group (``ray stop`` would stop every Ray cluster on the machine)."""
    port, client_port = _free_port(), _free_port()
    temp_dir = tempfile.mkdtemp(prefix="rayt-", dir="/tmp")  # Ray's socket paths must be short
    command = [sys.executable, "-m", "ray.scripts.scripts", "start", "--head", "--num-cpus=2"]
    command += [f"--port={port}", f"--ray-client-server-port={client_port}"]
    command += ["--include-dashboard=false", "--disable-usage-stats", f"--temp-dir={temp_dir}"]
    # Ray enables token authentication when ~/.ray/auth_token exists (any local ray.init makes
    # one); drivers then need RAY_AUTH_MODE=token for an explicit address. Keep the test
    # cluster independent of that file.
    env = {**os.environ, "RAY_AUTH_MODE": os.environ.get("RAY_AUTH_MODE", "disabled")}
    head = subprocess.Popen(
        command,
        env=env,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    try:
        out, _ = head.communicate(timeout=120)
        assert head.returncode == 0, out.decode(errors="replace")
        _wait_for_port(client_port)  # `ray start` returns before its client server listens
        yield {"gcs": f"127.0.0.1:{port}", "client": f"ray://127.0.0.1:{client_port}"}
    finally:
        _kill_group(head.pid)
        shutil.rmtree(temp_dir, ignore_errors=True)


def _wait_for_port(port: int, timeout: float = 60.0) -> None:
    """Block until something accepts TCP connections on 127.0.0.1:``port``."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1.0):
                return
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def _kill_group(pgid: int) -> None:
    """SIGTERM the cluster's processes, SIGKILL what is left after 3 s."""
    for sig, wait in [(signal.SIGTERM, 3.0), (signal.SIGKILL, 5.0)]:
        try:
            os.killpg(pgid, sig)
        except ProcessLookupError:
            return
        deadline = time.monotonic() + wait
        while _alive_in_group(pgid) and time.monotonic() < deadline:
            time.sleep(0.2)


def _alive_in_group(pgid: int) -> bool:
    """Whether a process of the group still runs (zombies, reaped by init later, do not)."""
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rpartition(")")[2].split()
        except OSError:
            continue
        if fields[0] != "Z" and int(fields[2]) == pgid:
            return True
    return False


def run_cli(*args: str) -> object:
    result = runner.invoke(app, list(args))
    assert "Traceback" not in result.output, result.output
    return result


def run_ray(runs_dir: Path, *args: str) -> object:
    """``roachevo run`` of the tiny quickstart with backend ray and extra ``--set``/options."""
    return run_cli(
        "run", QUICK, "--runs-dir", str(runs_dir), *TINY, "--set", "evaluation.backend=ray", *args
    )


@pytest.fixture(scope="module")
def serial_rows(tmp_path_factory: pytest.TempPathFactory) -> list[tuple]:
    runs = tmp_path_factory.mktemp("serial")
    result = run_cli("run", QUICK, "--runs-dir", str(runs), *TINY)
    assert result.exit_code == 0, result.stderr
    return run_rows(runs / "quickstart")


def _spec(*overrides: str) -> Spec:
    return load_spec(QUICK, overrides=list(overrides)).spec


def _timeless(results: list[Evaluation]) -> list[Evaluation]:
    return [dataclasses.replace(r, wall_time=0.0) for r in results]


# -- errors (first: no cluster started yet) -----------------------------------------------------


def test_missing_ray_extra_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now fails
    monkeypatch.delitem(sys.modules, "roachevo.backends.ray_backend")
    with pytest.raises(BackendError, match=r"needs the ray extra: pip install 'roachevo\[ray\]'"):
        make_backend(_spec("evaluation.backend=ray"))


@pytest.mark.parametrize("address", ["ray://127.0.0.1:{port}", "127.0.0.1:{port}"])
def test_unreachable_cluster_is_one_line_error(address: str, tmp_path: Path) -> None:
    address = address.format(port=_free_port())  # nothing listens there
    start = time.monotonic()
    result = run_ray(tmp_path, "--set", f"evaluation.address={address}")
    assert time.monotonic() - start < 20
    assert result.exit_code == 1
    [line] = result.stderr.strip().splitlines()
    assert line.startswith("error: evaluation.address") and "cannot reach" in line, line
    assert not (tmp_path / "quickstart").exists()  # refused before the run directory is made
    assert not ray.is_initialized()


def test_auto_without_a_cluster_is_one_line_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    if _ray_running_here():
        pytest.skip("a Ray cluster runs on this machine: 'auto' would find it")
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    result = run_ray(tmp_path, "--set", "evaluation.address=auto")
    assert result.exit_code == 1
    assert "no running Ray cluster" in result.stderr and "ray start --head" in result.stderr


# -- whole runs: the same database as serial ----------------------------------------------------


def test_run_on_a_cluster_equals_serial_row_for_row(
    cluster: dict[str, str],
    serial_rows: list[tuple],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setenv("RAY_ADDRESS", cluster["gcs"])  # what 'auto' connects to
    result = run_ray(tmp_path, "--set", "evaluation.address=auto")
    assert result.exit_code == 0, result.stderr
    assert "backend: ray" in (tmp_path / "quickstart" / "spec.yaml").read_text()
    assert run_rows(tmp_path / "quickstart") == serial_rows
    assert not ray.is_initialized()  # disconnected ...
    with RayBackend(_spec("evaluation.backend=ray", "evaluation.address=auto")) as backend:
        assert backend.workers == 2  # ... but the cluster still runs: one actor per CPU


# -- batches: Ray Client, a killed worker ------------------------------------------------------


def test_ray_client_batch_equals_serial_in_order(cluster: dict[str, str]) -> None:
    spec = _spec("evaluation.backend=ray", f"evaluation.address={cluster['client']}")
    standard = design_from_tip(spec.robot.standard_tip)
    designs = [standard, dataclasses.replace(standard, mass=0.004), standard]
    seeds = [[1], [2, 3], [4]]
    with RayBackend(spec, workers=2) as backend:
        got = backend.evaluate(designs, seeds)
        assert backend.evaluate([], []) == []
    assert _timeless(got) == _timeless(SerialBackend(spec).evaluate(designs, seeds))
    assert got[0] != got[2]  # different seeds: order matters


def test_killed_worker_is_retried_with_identical_results(
    cluster: dict[str, str], monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("RAY_ADDRESS", cluster["gcs"])
    spec = _spec("evaluation.backend=ray", "evaluation.address=auto", "episode.steps=800")
    standard = design_from_tip(spec.robot.standard_tip)
    designs = [standard] * 6
    seeds = [list(range(12 * i, 12 * i + 12)) for i in range(6)]  # ~1 s per design
    expected = SerialBackend(spec).evaluate(designs, seeds)
    with RayBackend(spec) as backend:
        victim = backend.worker_pids()[0]
        finished = threading.Event()
        killed_mid_batch: list[bool] = []

        def kill() -> None:
            time.sleep(0.4)  # both workers are busy with their first design (>= 0.4 s each)
            killed_mid_batch.append(not finished.is_set())
            os.kill(victim, signal.SIGKILL)

        killer = threading.Thread(target=kill)
        killer.start()
        got = backend.evaluate(designs, seeds)
        finished.set()
        killer.join()
        assert killed_mid_batch == [True]
        assert _timeless(got) == _timeless(expected)
        assert victim not in backend.worker_pids()  # the actor was restarted in a new process
    # Ray's notice of the death goes to stderr: stdout stays clean for `run --json`
    seen = ""
    deadline = time.monotonic() + 10
    while "died" not in seen and time.monotonic() < deadline:
        out, err = capsys.readouterr()
        assert "(raylet)" not in out, out
        seen += err
        time.sleep(0.2)
    assert "(raylet)" in seen and "died" in seen


def test_workers_on_another_roachevo_version_are_refused(
    cluster: dict[str, str], monkeypatch: pytest.MonkeyPatch
) -> None:
    import roachevo

    monkeypatch.setenv("RAY_ADDRESS", cluster["gcs"])
    monkeypatch.setattr(roachevo, "__version__", "0.0.0-driver")  # workers import the real one
    with pytest.raises(BackendError, match="install the same version on every node"):
        RayBackend(_spec("evaluation.backend=ray", "evaluation.address=auto"))
    assert not ray.is_initialized()  # the failed start disconnected again


def test_a_study_shares_one_ray_instance_across_scenarios(
    cluster: dict[str, str], tmp_path: Path
) -> None:
    """One private Ray instance serves a study's runs on two scenarios (flat, hills): each
    run's rows equal a serial run of its stored spec. The instance is private although
    RAY_ADDRESS names the test cluster (``evaluation.address`` null); a user's ``roachevo
    run`` with backend ray takes the same RayBackend start, which test_process_lifecycle.py
    kills mid-batch."""
    study = tmp_path / "study.yaml"
    study.write_text(
        f"""version: 1
name: ray
output: {tmp_path / "studies"}
set: {{evolution.generations: 2, optimiser.population: 4, optimiser.iterations: 1,
       episode.steps: 200, evaluation.backend: ray, evaluation.workers: 2}}
scenarios:
  flat: {{spec: {ROOT / "examples" / "flat-straight.yaml"}}}
  hilly: {{spec: {ROOT / "examples" / "hilly-straight.yaml"}}}
grids:
  - scenarios: [flat, hilly]
    axes: {{optimiser: {{hc: {{optimiser.kind: hill_climb}}}}}}
    seeds: 0
"""
    )
    env = {**os.environ, "RAY_ADDRESS": cluster["gcs"]}  # address null: never that cluster
    done = subprocess.run(
        [sys.executable, "-m", "roachevo", "study", str(study)],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr
    for name in ("flat-hc-s0", "hilly-hc-s0"):
        run = tmp_path / "studies" / "ray" / "runs" / name.rsplit("-s", 1)[0] / name
        assert "backend: ray" in (run / "spec.yaml").read_text()
        result = runner.invoke(
            app,
            [
                "run",
                str(run / "spec.yaml"),
                "--runs-dir",
                str(tmp_path / "serial"),
                "--set",
                "evaluation.backend=serial",
            ],
        )
        assert result.exit_code == 0, result.stderr
        assert run_rows(tmp_path / "serial" / name) == run_rows(run)
