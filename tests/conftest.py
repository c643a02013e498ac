"""Shared fixtures."""

from __future__ import annotations

import contextlib
import json
from pathlib import Path

import pytest

from roachevo.store import RunDir

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted(p for p in (ROOT / "examples").glob("*.yaml") if not p.stem.startswith("study-"))
STUDY_EXAMPLES = sorted((ROOT / "examples").glob("study-*.yaml"))


def pytest_configure(config: pytest.Config) -> None:
    """Pick the headless GL backend before any test imports MuJoCo or dm_control.

    dm_control binds PyOpenGL to a platform when first imported (GLX without a display), and
    a process cannot switch afterwards; the render tests run in this process, so the backend
    ``roachevo render`` would pick (egl, else osmesa) is chosen first, as a user's fresh
    ``roachevo render`` process does. Without any working backend nothing is pinned and the
    render tests report it.
    """
    from roachevo.report.render import HeadlessGLError, ensure_gl

    with contextlib.suppress(HeadlessGLError):
        ensure_gl()


def _cache_cli_commands() -> None:
    """typer's CliRunner rebuilds the click command tree of ``app`` at every ``invoke`` (about
    40 ms, more than most commands the suite invokes take): build it once per app object.
    What a command's body calls is looked up when it runs, so monkeypatching still applies."""
    import typer.testing

    build = getattr(typer.testing, "_get_command", None)
    if build is None or getattr(build, "cached", False):
        return
    built: dict[int, tuple[object, object]] = {}

    def cached(app: object) -> object:
        if id(app) not in built:
            built[id(app)] = (app, build(app))  # app kept alive, so its id is never reused
        return built[id(app)][1]

    cached.cached = True  # type: ignore[attr-defined]
    typer.testing._get_command = cached


_cache_cli_commands()


SHARED_SETUP = {
    "test_front_cli",
    "test_front_report",
    "test_model_check",
    "test_pareto",
    "test_ray_backend",
    "test_render_export",
    "test_report_cli",
    "test_study",
    "test_atlas",
}
"""Modules whose module-scoped fixtures make runs (3-14 s each; the Ray module starts a
cluster): under ``pytest -n`` (pytest-xdist, ``--dist loadgroup`` in pyproject.toml) each
runs on one worker, so its fixtures are made once, not once per worker."""


LONG_FIRST = (
    "test_ray_backend",
    "test_study",
    "test_optim_contract",
    "test_readme",
    "test_process_lifecycle",
    "test_faults",
    "test_bench",
)
"""Modules of the longest tests (10-50 s each), collected first: the workers hand out tests in
collection order, so the suite ends on short tests rather than on one worker's long one."""


def _module_name(item: pytest.Item) -> str:
    module = getattr(item, "module", None)
    return module.__name__.rsplit(".", 1)[-1] if module is not None else ""


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if _module_name(item) in SHARED_SETUP:
            item.add_marker(pytest.mark.xdist_group(_module_name(item)))
    rank = {name: i for i, name in enumerate(LONG_FIRST)}
    items.sort(key=lambda item: rank.get(_module_name(item), len(LONG_FIRST)))  # stable


@pytest.fixture
def write(tmp_path: Path):
    """Write text to a file in a temporary directory and return its path."""

    def _write(text: str | bytes, name: str = "spec.yaml") -> Path:
        path = tmp_path / name
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text, encoding="utf-8")
        return path

    return _write


@pytest.fixture(scope="session")
def quick_reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The uninterrupted small quickstart run (``tests/crashtest.py``'s ``SMALL``), made once
    per session: every kill, damage and disk-full test compares its resumed run with it."""
    from typer.testing import CliRunner

    from roachevo.cli.app import app

    from .crashtest import SMALL

    runs = tmp_path_factory.mktemp("quick-reference")
    quick = str(ROOT / "examples" / "quickstart.yaml")
    result = CliRunner().invoke(app, ["run", quick, "--runs-dir", str(runs), *SMALL])
    assert result.exit_code == 0, result.output
    return runs / "quickstart"


@pytest.fixture(scope="session")
def launcher(tmp_path_factory: pytest.TempPathFactory):
    """One warm ``python tests/killpoint.py --serve`` per session: it imports roachevo, torch
    and MuJoCo once (about 8 s of CPU a fresh ``roachevo`` process spends before doing
    anything), then forks each ``roachevo`` process a test starts or kills, and each kill
    chain (:meth:`tests.killpoint.Launcher.kill_chain`)."""
    from .killpoint import Launcher

    with Launcher(tmp_path_factory.mktemp("launcher")) as launcher:
        yield launcher


def run_rows(run_dir: Path) -> list[tuple]:
    """Every row of a run's database (checksums included), for row-for-row comparisons."""
    with RunDir.open(run_dir).database(readonly=True) as db:
        return db.dump_rows()


ADDED_METRICS = ("speed", "electrical_energy", "electrical_cot", "electrical_per_metre")
"""Metrics added in issue [2/4] without moving any other number: rows of older runs lack them."""


def comparable_rows(rows: list[list]) -> list[list]:
    """Stored rows without their per-copy run ids and checksums (32-hex strings), and with the
    metrics added since a fixture was made dropped from every JSON value (metrics dicts, front
    members), so a resumed old run compares value for value with what its own version wrote."""
    return [
        [_comparable(v) for v in row if not (isinstance(v, str) and len(v) == 32)] for row in rows
    ]


def _comparable(value: object) -> object:
    if isinstance(value, str) and value[:1] in ("{", "["):
        try:
            return _without_added(json.loads(value))
        except json.JSONDecodeError:
            return value
    return value


def _without_added(data: object) -> object:
    if isinstance(data, dict):
        return {k: _without_added(v) for k, v in data.items() if k not in ADDED_METRICS}
    if isinstance(data, list):
        return [_without_added(v) for v in data]
    return data
