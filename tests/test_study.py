"""``roachevo study``: the study file, its plan, one shared pool, crash safety, the report."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import jsonschema
import pytest
import yaml
from typer.testing import CliRunner

from roachevo.cli.app import app
from roachevo.spec.errors import SpecError
from roachevo.spec.loader import load_spec
from roachevo.spec.study import STUDY_SCHEMA_FILE, load_study, parse_seeds, study_schema_text

from .conftest import ROOT, STUDY_EXAMPLES, run_rows
from .killpoint import Launcher

TINY = """\
version: 1
name: tiny
output: {out}
set: {{evolution.generations: 2, optimiser.population: 4, optimiser.iterations: 1,
       episode.steps: 120, evaluation.workers: 2}}
scenarios:
  flat-straight: {{spec: {examples}/flat-straight.yaml}}
  hilly-straight: {{spec: {examples}/hilly-straight.yaml}}
  flat-curved: {{spec: {examples}/flat-curved.yaml}}
grids:
  - scenarios: [flat-straight, hilly-straight]
    axes:
      optimiser:
        hill_climb: {{optimiser.kind: hill_climb}}
        reinforce: {{optimiser.kind: reinforce}}
    seeds: 0-1
transfer:
  - {{train: flat-straight, test: flat-curved}}
"""
RUNS = [
    f"{scenario}-{method}-s{seed}"
    for seed in (0, 1)
    for scenario in ("flat-straight", "hilly-straight")
    for method in ("hill_climb", "reinforce")
]


def _tiny(tmp: Path, name: str = "tiny.yaml", **changes: str) -> Path:
    text = TINY.format(out=tmp / "studies", examples=ROOT / "examples")
    for old, new in changes.items():
        text = text.replace(old, new)
    path = tmp / name
    path.write_text(text, encoding="utf-8")
    return path


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    """``roachevo ARGS``, its exit status, stdout and stderr, run in this process (a fresh
    process would spend seconds importing torch first; where a test needs another process,
    the ``launcher`` fixture forks one). A bug's exception is raised, traceback and all."""
    result = CliRunner().invoke(app, list(args))
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    return subprocess.CompletedProcess(
        ["roachevo", *args], result.exit_code, result.stdout, result.stderr
    )


def _run_dirs(root: Path) -> dict[str, Path]:
    return {p.name: p for p in sorted((root / "runs").glob("*/*")) if p.is_dir()}


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An uninterrupted tiny study (2 scenarios x 2 optimisers x 2 seeds, 2 generations)."""
    tmp = tmp_path_factory.mktemp("study")
    result = _cli("study", str(_tiny(tmp)))
    assert result.returncode == 0, result.stderr
    return tmp / "studies" / "tiny"


# -- the study file --------------------------------------------------------------------------


def test_committed_study_schema_has_not_drifted() -> None:
    committed = (ROOT / STUDY_SCHEMA_FILE).read_text(encoding="utf-8")
    assert committed == study_schema_text(), (
        "schemas/ is stale: run `roachevo schema --study > schemas/roachevo-study.schema.json`"
    )


@pytest.mark.parametrize("path", STUDY_EXAMPLES, ids=lambda p: p.stem)
def test_study_example_is_valid_for_models_and_json_schema(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    assert text.startswith("# yaml-language-server: $schema=../schemas/roachevo-study.schema.json")
    loaded = load_study(path)
    schema = json.loads((ROOT / STUDY_SCHEMA_FILE).read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator(schema).validate(yaml.safe_load(text))
    assert len({r.name for r in loaded.runs}) == len(loaded.runs)


def test_report_study_is_the_reports_grid() -> None:
    loaded = load_study(ROOT / "examples" / "study-report.yaml")
    main = [r for r in loaded.runs if r.grid == 0]
    assert len(main) == 4 * 3 * 5
    assert {r.loaded.spec.optimiser.kind for r in main} == {
        "reinforce",
        "actor_critic",
        "hill_climb",
    }
    assert {r.seed for r in main} == set(range(5))
    for run in main:  # the thesis examples, only the optimiser kind, seed and name changed
        kind = dict(run.levels)["optimiser"]
        base = load_spec(
            ROOT / "examples" / f"{run.scenario}.yaml",
            overrides=[f"optimiser.kind={kind}", f"seed={run.seed}", f"name={run.name}"],
        )
        assert run.loaded.hash == base.hash
        assert run.loaded.spec.evolution.generations == 50
    eq33 = [r for r in loaded.runs if r.grid == 1]
    assert len(eq33) == 5 and {r.scenario for r in eq33} == {"flat-straight"}
    metrics = {t.metric for t in eq33[0].loaded.spec.objective.terms}
    assert metrics == {"cost_of_transport", "normalized_deviation"}
    assert eq33[0].loaded.spec.optimiser.kind == "actor_critic"
    assert [r.seed for r in loaded.runs[:13]] == [0] * 13  # seed-major: a partial study is fair


def test_bad_study_lists_every_problem_with_its_line(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(
        f"""version: 1
name: bad
scenarios:
  flat: {{sett: {{}}, spec: {ROOT}/examples/flat-straight.yaml}}
grids:
  - scenarios: [flat]
    axes: {{optimiser: {{hc: {{optimiser.kind: hill_climb}}}}}}
    seed: 1
""",
        encoding="utf-8",
    )
    with pytest.raises(SpecError) as info:
        load_study(path)
    lines = [str(p) for p in info.value.problems]
    assert lines == [
        "scenarios.flat.sett (line 4, column 10): unknown key 'sett' (did you mean 'set'?)",
        "grids.0.seeds (line 6, column 5): required field is missing",
        "grids.0.seed (line 8, column 5): unknown key 'seed' (did you mean 'seeds'?)",
    ]


def test_bad_override_is_reported_at_the_study_line_that_set_it(tmp_path: Path) -> None:
    path = _tiny(
        tmp_path,
        **{
            "kind: hill_climb}": "kind: hill_climbing}",
            "seeds: 0-1": "seeds: 0-1\n  - scenarios: [flat-straight]\n"
            "    axes: {optimiser: {hill_climb: {}}}\n    seeds: 1",
        },
    )
    result = _cli("study", str(path), "--dry-run")
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert any(
        "grids.0.axes.optimiser.hill_climb.optimiser.kind (line 14, column 22)" in line
        and "unknown kind 'hill_climbing' (did you mean 'hill_climb'?)" in line
        for line in lines
    ), lines
    assert any("grids.1 (line" in line and "is also made by grids.0" in line for line in lines)
    assert "Traceback" not in result.stderr


def test_a_study_path_that_is_no_study_file_is_one_line(tmp_path: Path) -> None:
    binary = tmp_path / "binary.yaml"
    binary.write_bytes(b"\xff\xfe")
    for path, problem in (
        (tmp_path, "(file): is a directory, not a study file"),
        (binary, "(file): not UTF-8 text (byte 0 is 0xff); is it a study?"),
        (tmp_path / "missing.yaml", "(file): no such file"),
    ):
        result = _cli("study", str(path))
        assert (result.returncode, result.stderr.strip()) == (2, f"{path}: {problem}")


def test_unknown_scenarios_are_all_reported(tmp_path: Path) -> None:
    path = _tiny(
        tmp_path,
        **{"test: flat-curved": "test: flat-curvd", "[flat-straight, hilly": "[flat, hilly"},
    )
    with pytest.raises(SpecError) as info:
        load_study(path)
    text = info.value.report()
    assert "grids.0.scenarios.0 (line 11, column 17): unknown scenario 'flat'" in text
    assert (
        "transfer.0.test (line 18, column 34): unknown scenario 'flat-curvd' "
        "(did you mean 'flat-curved'?)" in text
    )


def test_parse_seeds() -> None:
    assert parse_seeds("0-4") == [0, 1, 2, 3, 4]
    assert parse_seeds("1-3,9") == [1, 2, 3, 9]
    for bad in ("0-x", "3-1", "1,1"):
        with pytest.raises(ValueError):
            parse_seeds(bad)


# -- dry run ----------------------------------------------------------------------------------


def test_dry_run_lists_every_run_and_runs_nothing(tmp_path: Path) -> None:
    result = _cli("study", str(_tiny(tmp_path)), "--dry-run", "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert [r["name"] for r in data["runs"]] == RUNS
    assert {r["optimiser"] for r in data["runs"]} == {"hill_climb", "reinforce"}
    # per run: 2 generations x (4 designs + the standard) + the initial, then validation of
    # at most top_k = 5 designs and the standard on 1 episode (nothing varies)
    assert all(r["episodes"] == 2 * 5 + 1 + 6 for r in data["runs"])
    assert data["episodes_to_run"] == 8 * 17
    assert data["estimate_s"] > 0 and data["estimate_is_rough"]
    assert set(data["bare_episode_s"]) == {"flat-straight", "hilly-straight"}
    assert not (tmp_path / "studies").exists()


def test_dry_run_states_what_the_seeds_can_show(tmp_path: Path) -> None:
    from roachevo.paired import detectable_for

    path = _tiny(tmp_path)
    power = json.loads(_cli("study", str(path), "--dry-run", "--json").stdout)["power"]
    assert "m 2 / 2^n" in power["rule"] and "s_d / sqrt(n)" in power["rule"]
    flat, hilly = power["scenarios"]
    assert (flat["scenario"], hilly["scenario"]) == ("flat-straight", "hilly-straight")
    # two groups of seeds 0-1: one paired comparison, whose best p is 2 / 2^2 = 0.5
    assert flat["groups"] == ["flat-straight-hill_climb", "flat-straight-reinforce"]
    assert (flat["design"], flat["seeds"], flat["comparisons"]) == ("paired by seed", 2, 1)
    assert flat["min_p_adjusted"] == 0.5 and flat["can_reach_alpha"] is False
    assert flat["seeds_needed"] == 6  # 2 / 2^5 = 0.0625, 2 / 2^6 = 0.031
    # no run has finished: no noise estimate, only the factor of the unknown s_d
    assert flat["sd"] is None and flat["detectable"] is None
    assert flat["detectable_per_sd"] == pytest.approx(detectable_for(1.0, 2))
    assert flat["validation"]["note"].startswith("nothing varies between episodes")
    t = power["transfers"]
    assert (t["rows"], t["seeds"], t["episodes"], t["min_p_adjusted"]) == (2, 2, 1, 1.0)
    text = _cli("study", str(path), "--dry-run").stderr
    assert (
        "flat-straight: 2 groups, 1 comparison(s), paired by seed, 2 seeds: the smallest "
        "Holm-adjusted p is 0.5, not below 0.05, so every pair will say 'too few seeds to tell', "
        "whatever the runs find (6 seeds would be needed)" in " ".join(text.split())
    )
    assert "= 9.96 s_d (s_d, the standard deviation of the per-seed differences, is unknown" in (
        " ".join(text.split())
    )


def test_seeds_needed_for_a_holm_family() -> None:
    from roachevo.runs.study_power import seeds_needed

    # 2 / 2^n below 0.05 from 6 seeds; 3 pairs need 3 * 2 / 2^n < 0.05: 7; 6 pairs: 8
    assert [seeds_needed(m) for m in (1, 3, 6, 20)] == [6, 7, 8, 10]


# -- running ----------------------------------------------------------------------------------


@pytest.mark.slow
def test_study_runs_every_grid_point_into_its_group(finished: Path) -> None:
    runs = _run_dirs(finished)
    assert sorted(runs) == sorted(RUNS)
    for name, path in runs.items():
        manifest = json.loads((path / "manifest.json").read_text())
        assert manifest["status"] == "finished"
        assert path.parent.name == name.rsplit("-s", 1)[0]
        spec = load_spec(path / "spec.yaml").spec
        assert spec.optimiser.kind == name.split("-")[2]
        assert spec.seed == int(name.rsplit("-s", 1)[1])
        from roachevo.runs.study import episode_count
        from roachevo.store import RunDir

        with RunDir.open(path).database(readonly=True) as db:
            planned = len(db.evaluations()) * spec.evaluation.episodes
        validation = json.loads((path / "validation.json").read_text())
        assert planned + validation["evaluated_episodes"] <= episode_count(spec)
        assert planned == episode_count(spec) - 6  # 5 + 1 validated at most; dedup may cut
    status = json.loads((finished / "study.json").read_text())
    assert status["format"] == "roachevo-study/1" and len(status["runs"]) == 8
    assert status["wall_time_s"] > 0
    assert (finished / "study.yaml").read_text().startswith("version: 1")


@pytest.mark.slow
def test_a_study_run_equals_the_same_spec_run_alone(finished: Path, tmp_path: Path) -> None:
    """The shared pool switches scenario between runs without changing a single number."""
    for name in ("hilly-straight-reinforce-s1", "flat-straight-hill_climb-s0"):
        path = _run_dirs(finished)[name]
        result = _cli("run", str(path / "spec.yaml"), "--runs-dir", str(tmp_path), "--workers", "1")
        assert result.returncode == 0, result.stderr
        assert run_rows(tmp_path / name) == run_rows(path)


@pytest.mark.slow
def test_transfer_re_evaluates_every_final_design_beside_the_standard(finished: Path) -> None:
    data = json.loads((finished / "transfer.json").read_text())
    assert data["format"] == "roachevo-transfer/1"
    groups = {t["group"]: t for t in data["transfers"]}
    assert set(groups) == {"flat-straight-hill_climb", "flat-straight-reinforce"}
    for entry in groups.values():
        assert entry["train"] == "flat-straight" and entry["test"] == "flat-curved"
        assert [r["seed"] for r in entry["runs"]] == [0, 1]
        assert entry["standard"]["objective"] > 0
        for row in entry["runs"]:
            assert row["minus_standard"] == pytest.approx(
                row["objective"] - entry["standard"]["objective"]
            )
    # the standard leg on the curved path, as `roachevo evaluate` measures it alone
    spec = load_spec(ROOT / "examples" / "flat-curved.yaml", overrides=["episode.steps=120"]).spec
    from roachevo.design.genome import design_from_tip
    from roachevo.sim.evaluate import evaluate
    from roachevo.sim.scenario import Scenario

    (alone,) = evaluate([design_from_tip(spec.robot.standard_tip)], Scenario.from_spec(spec), [[0]])
    assert groups["flat-straight-reinforce"]["standard"]["objective"] == pytest.approx(
        alone.objective, rel=1e-12
    )


@pytest.mark.slow
def test_compare_a_study_directory_writes_the_report_per_scenario(finished: Path) -> None:
    result = _cli("compare", str(finished), "--json")
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    assert set(data["scenarios"]) == {"flat-straight", "hilly-straight"}
    for scenario, entry in data["scenarios"].items():
        assert [g["label"] for g in entry["groups"]] == [
            f"{scenario}-hill_climb",
            f"{scenario}-reinforce",
        ]
        assert all(g["seeds"] == 2 for g in entry["groups"])
        assert (finished / "report" / scenario / "learning_curves.png").stat().st_size > 10_000
        assert (finished / "report" / scenario / "comparison.json").is_file()
    assert len(data["transfer"]) == 2
    for scenario, entry in data["scenarios"].items():
        # the groups share seeds 0-1: paired by seed, one Holm family per scenario
        [pair] = entry["pairs"]
        assert pair["design"] == "paired by seed" and pair["p"] is not None
        assert pair["p_adjusted"] == pair["p"] and pair["min_p_adjusted"] == 0.5
        assert pair["family"] == (
            f"Holm-adjusted over 1 comparison (every pair of scenario {scenario})"
        )
        assert entry["family"]["of"] == f"every pair of scenario {scenario}"
        assert pair["verdict"] == "too few seeds to tell"
    for row in data["transfer"]:
        test = row["by_seed"]
        assert test["n"] == 2 and test["family"] == (
            "Holm-adjusted over 2 comparisons (the rows of the transfer table)"
        )
        assert test["verdict"] == "too few seeds to tell"
    assert data["format"] == "roachevo-study-report/2"
    shown = _cli("compare", str(finished))
    assert "Transfer" in shown.stderr and "flat-straight-reinforce" in shown.stderr
    assert "signed-rank p Holm-adjusted over 2 comparisons (the rows of the transfer table)" in (
        " ".join(shown.stderr.split())
    )
    assert "every pair of scenario flat-straight" in " ".join(shown.stderr.split())
    # with finished runs the dry run estimates the noise of the per-seed differences
    power = json.loads(
        _cli("study", str(finished.parent.parent / "tiny.yaml"), "--dry-run", "--json").stdout
    )["power"]
    flat = power["scenarios"][0]
    assert flat["sd"] is not None and flat["detectable"] == pytest.approx(
        flat["sd"] * flat["detectable_per_sd"]
    )
    assert flat["sd_from"] == (
        "finished runs: flat-straight-hill_climb - flat-straight-reinforce (2 seeds)"
    )
    assert power["transfers"]["sd"] is not None


@pytest.mark.slow
def test_transfers_of_an_unfinished_study_are_those_of_its_finished_runs(
    finished: Path, tmp_path: Path
) -> None:
    """`roachevo study STUDY --transfers`: each group's finished seeds on the test scenario,
    row for row the finished study's; evaluated once; `roachevo compare` shows them."""
    import shutil

    path = _tiny(tmp_path)
    root = tmp_path / "studies" / "tiny"
    shutil.copytree(finished, root)
    (root / "transfer.json").unlink()
    shutil.rmtree(root / "runs" / "flat-straight-reinforce" / "flat-straight-reinforce-s1")
    result = _cli("study", str(path), "--transfers", "--json")
    assert result.returncode == 0, result.stderr
    got = {t["group"]: t for t in json.loads(result.stdout)["transfers"]}
    own = json.loads((finished / "transfer.json").read_text())["transfers"]
    full = {t["group"]: t for t in own}
    assert got["flat-straight-hill_climb"] == full["flat-straight-hill_climb"]
    partial, whole = got["flat-straight-reinforce"], full["flat-straight-reinforce"]
    assert [r["run"] for r in partial["runs"]] == ["flat-straight-reinforce-s0"]
    assert partial["runs"][0] == whole["runs"][0] and partial["standard"] == whole["standard"]
    again = _cli("study", str(path), "--transfers")
    assert again.returncode == 0, again.stderr
    assert "evaluating" not in again.stderr and "the runs finished so far" in again.stderr
    shown = json.loads(_cli("compare", str(root), "--json").stdout)
    assert shown["transfer_partial"] is True
    # the report adds each row's test over seeds (by_seed) to the transfers as evaluated
    assert {
        t["group"]: {k: v for k, v in t.items() if k != "by_seed"} for t in shown["transfer"]
    } == got
    partial_test = next(t for t in shown["transfer"] if t["group"] == "flat-straight-reinforce")
    assert partial_test["by_seed"]["n"] == 1 and partial_test["by_seed"]["verdict"] == "not tested"
    assert not (root / "runs" / "flat-straight-reinforce" / "flat-straight-reinforce-s1").exists()


@pytest.mark.slow
def test_rerunning_a_finished_study_runs_nothing(finished: Path, tmp_path: Path) -> None:
    before = {n: run_rows(p) for n, p in _run_dirs(finished).items()}
    source = finished / "study.yaml"
    copy = tmp_path / "again.yaml"
    copy.write_text(source.read_text())
    result = _cli("study", str(copy), "--dry-run", "--json")
    assert {r["state"] for r in json.loads(result.stdout)["runs"]} == {"finished"}
    result = _cli("study", str(copy))
    assert result.returncode == 0, result.stderr
    assert {n: run_rows(p) for n, p in _run_dirs(finished).items()} == before


def test_a_second_process_on_a_running_study_stops_before_writing(
    tmp_path: Path, launcher: Launcher
) -> None:
    """Two `roachevo study` of one study at once would race on study.json and study.yaml:
    the second stops with one line naming the holder, and writes nothing."""
    import os

    from roachevo.store import RunLock

    root = tmp_path / "studies" / "tiny"
    root.mkdir(parents=True)
    with RunLock(root):  # what a running study holds
        result = launcher.run(["study", str(_tiny(tmp_path))], timeout=300)
    assert result.returncode == 2, result.stderr
    assert f"{root} is in use by process {os.getpid()} on " in result.stderr
    assert "Traceback" not in result.stderr
    assert sorted(p.name for p in root.iterdir()) == [".lock"]


@pytest.mark.slow
def test_a_changed_study_is_refused_before_anything_runs(finished: Path, tmp_path: Path) -> None:
    text = (finished / "study.yaml").read_text().replace("episode.steps: 120", "episode.steps: 90")
    changed = tmp_path / "changed.yaml"
    changed.write_text(text)
    result = _cli("study", str(changed))
    assert result.returncode == 2
    assert "its stored spec differs from the study's (the study file changed)" in result.stderr
    assert "rename the study, or move those runs away" in result.stderr
    assert "Traceback" not in result.stderr


def _kill_after(
    launcher: Launcher, args: list[str], ready, sig: int
) -> subprocess.CompletedProcess[str]:
    """``roachevo ARGS`` in a process (and process group) of its own, sent ``sig`` once
    ``ready()``."""
    proc = launcher.start(args, session=True)
    deadline = time.time() + 300
    while time.time() < deadline and proc.poll() is None and not ready():
        time.sleep(0.01)
    if proc.poll() is None:  # SIGKILL: the whole group, workers too, as a batch system does
        if sig == signal.SIGKILL:
            os.killpg(proc.pid, sig)
        else:
            os.kill(proc.pid, sig)
    return proc.wait(timeout=120)


def _has_checkpoint(root: Path, run: str) -> bool:
    group = run.rsplit("-s", 1)[0]
    return (root / "runs" / group / run / "checkpoint.pt").exists()


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM], ids=["SIGKILL", "SIGTERM"])
def test_study_stopped_mid_run_and_rerun_equals_an_uninterrupted_one(
    finished: Path, tmp_path: Path, launcher: Launcher, sig: int
) -> None:
    path = _tiny(tmp_path)
    root = tmp_path / "studies" / "tiny"
    args = ["study", str(path)]
    stopped = _kill_after(launcher, args, lambda: _has_checkpoint(root, RUNS[4]), sig)
    if stopped.returncode == 0:
        pytest.skip("the study finished before the signal arrived")
    if sig == signal.SIGTERM:
        assert stopped.returncode == 143, stderr_tail(stopped)
        assert "rerun to continue: roachevo study" in stopped.stderr
        assert "Traceback" not in stopped.stderr
    states = {
        n: json.loads((p / "manifest.json").read_text())["status"]
        for n, p in _run_dirs(root).items()
    }
    assert 0 < sum(s == "finished" for s in states.values()) < len(RUNS)
    assert not (root / "transfer.json").exists()
    plan = json.loads(_cli("study", str(path), "--dry-run", "--json").stdout)
    assert "finished" in {r["state"] for r in plan["runs"]}
    rerun = _cli("study", str(path))
    assert rerun.returncode == 0, rerun.stderr
    assert {n: run_rows(p) for n, p in _run_dirs(root).items()} == {
        n: run_rows(p) for n, p in _run_dirs(finished).items()
    }
    assert json.loads((root / "transfer.json").read_text()) == json.loads(
        (finished / "transfer.json").read_text()
    )
    sessions = json.loads((root / "study.json").read_text())["sessions"]
    assert len(sessions) >= 1 and sessions[-1]["status"] == "finished"


def stderr_tail(result: subprocess.CompletedProcess[str]) -> str:
    return result.stderr[-2000:]


# -- the study's progress display ---------------------------------------------------------------


def test_study_display_weighs_the_eta_by_each_scenarios_cost(tmp_path: Path) -> None:
    """Plain lines off a terminal: a line per run started and finished, the ETA from cost
    units: after the cheap half of the work (flat, 1 unit per episode) the dear half (hilly,
    3 units) is still to come, so the ETA is 3x the elapsed time, not 1x."""
    import io

    from rich.console import Console

    from roachevo.cli.study_progress import StudyDisplay
    from roachevo.runs.study import Outcome, plan

    from .test_progress_plain import Clock, evaluations_done
    from .test_progress_plain import finished as gen_finished

    loaded = load_study(_tiny(tmp_path, **{"seeds: 0-1": "seeds: 0"}))
    planned = [p for p in plan(loaded) if p.run.levels[0][1] == "hill_climb"]
    assert [p.run.scenario for p in planned] == ["flat-straight", "hilly-straight"]
    out = io.StringIO()
    clock = Clock()
    display = StudyDisplay(
        "tiny",
        {"flat-straight": 1.0, "hilly-straight": 3.0},
        console=Console(file=out, width=200),
        clock=clock,
        interval=0.0,
    )
    display.start(planned)
    run = display.run(planned[0])
    per_run = planned[0].remaining  # episodes of one run: 2 x (4 + 1) + 1 + 6 validated
    run(evaluations_done(per_run - 6))
    clock.now = 10.0
    run(gen_finished(1))
    display.finished(planned[0], Outcome(None, "finished", "finished 2 generations"))  # type: ignore[arg-type]
    lines = out.getvalue().splitlines()
    assert lines[0] == "study tiny: 2 runs, 0 finished, 2 to run"
    assert lines[1].startswith(
        "[1/2] flat-straight-hill_climb-s0 (flat-straight, optimiser hill_climb): starting"
    )
    assert lines[-1] == (
        "[1/2] flat-straight-hill_climb-s0: finished 2 generations, elapsed 0:00:10, "
        "study eta 0:00:30"
    )
    display.run(planned[1])
    assert out.getvalue().splitlines()[-1].startswith("[2/2] hilly-straight-hill_climb-s0")
    display.close()


def test_a_running_session_records_its_wall_time_as_generations_finish(tmp_path: Path) -> None:
    """study.json's session time is written after a finished generation at most every 30 s,
    so a SIGKILLed session keeps about all its time, not only up to its last finished run."""
    import json

    from roachevo.runs.study import RECORD_EVERY_S, Session, StudyOutcome, _Recorded

    from .test_progress_plain import finished as gen_finished

    now = [100.0]
    session = Session(tmp_path, lambda: now[0], todo=3)
    seen: list[object] = []

    class Display:
        def __enter__(self) -> Display:
            return self

        def __exit__(self, *exc: object) -> None:
            return None

        def __call__(self, event: object) -> None:
            seen.append(event)

    def wall() -> float:
        return json.loads((tmp_path / "study.json").read_text())["wall_time_s"]

    with _Recorded(Display(), session, StudyOutcome()) as run:
        for t, expected in ((10.0, 0.0), (RECORD_EVERY_S + 1, 31.0), (40.0, 31.0), (62.0, 62.0)):
            now[0] = 100.0 + t
            run(gen_finished(1))
            assert wall() == expected, t
    assert len(seen) == 4  # every event still reaches the display
