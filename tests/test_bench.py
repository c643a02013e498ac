"""The benchmarks run and print what docs/performance.md and docs/simulation.md quote.

Their numbers are not checked here (speed is a benchmark's business, not a test's); what is
checked is that each script runs on a small budget and prints its table with sane values.
Those runs are marked slow; the unit tests of the reproduction page's rules are not. A script
that simulates in its own process, or rereads a saved result, runs in this one
(``bench_here``: MuJoCo, torch and the rest imported once, not once per script); those timing
fresh processes and their own worker pools run as ``python bench/X.py`` (``_bench``).
"""

from __future__ import annotations

import json
import os
import re
import runpy
import subprocess
import sys
from collections.abc import Callable

import pytest

from .conftest import ROOT


def _bench(*args: str) -> str:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MUJOCO_GL": "egl"}
    result = subprocess.run(
        [sys.executable, str(ROOT / "bench" / args[0]), *args[1:]],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-2000:]
    return result.stdout


@pytest.fixture
def bench_here(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> Callable[..., str]:
    """``python bench/ARGS`` run in this process: the script's own ``__main__`` code, with the
    argv, working directory, path (bench/ first) and ``OMP_NUM_THREADS=1`` that ``_bench``
    gives it, and its stdout returned. For the scripts that simulate in their own process or
    reread a saved result (the worker pools they start are fresh processes either way): the
    imports a fresh interpreter pays (MuJoCo, torch, scipy, matplotlib) are paid once."""
    monkeypatch.setenv("OMP_NUM_THREADS", "1")
    monkeypatch.chdir(ROOT)
    monkeypatch.syspath_prepend(str(ROOT / "bench"))

    def run(*args: str) -> str:
        script = str(ROOT / "bench" / args[0])
        monkeypatch.setattr(sys, "argv", [script, *args[1:]])
        capsys.readouterr()
        try:
            runpy.run_path(script, run_name="__main__")
        except SystemExit as exc:
            assert exc.code in (0, None), exc.code
        return capsys.readouterr().out

    return run


@pytest.mark.slow
def test_timestep_study_compares_each_step_with_the_finest(bench_here) -> None:
    out = bench_here(
        "timestep.py", "--designs", "8", "--substeps", "1", "2", "--spec", "quickstart"
    )
    assert "reference = 1.5 ms x 2" in out
    rows = [line.split() for line in out.splitlines() if re.match(r"\s+\d+\.\d+ ms ", line)]
    assert [row[0] for row in rows] == ["3.00", "1.50"]
    # columns: step, "ms", ms/episode, failed, fail agree, spearman, top-5, |d obj|, speed, ...
    assert rows[1][4:8] == ["1.00", "1.00", "5", "0.0%"]  # the reference against itself
    for row in rows:
        assert float(row[2]) > 0.0
        assert 0.0 <= float(row[3]) <= 1.0
        assert 0.1 < float(row[8]) < 0.4  # the standard leg walks [m/s]


@pytest.mark.slow
def test_evaluate_bench_prints_ratios_and_the_ceiling() -> None:
    out = _bench("evaluate.py", "--designs", "1", "--repeats", "1", "--substeps", "1")
    assert "physics step 3 ms x 1 per 3 ms control step" in out
    kinds = ("flat", "hills", "rough")
    rows = [line.split() for line in out.splitlines() if line.startswith(kinds)]
    assert [" ".join(r[:2]) for r in rows] == [f"{k} {w}" for k in kinds for w in (1, 2)]
    for row in rows:
        floor, dm, roachevo = (float(v) for v in row[2:5])
        assert floor > 0 and dm > 0 and roachevo > 0
        vs_floor, vs_dm, ceiling = (float(v.rstrip("x")) for v in row[5:8])
        assert vs_floor == pytest.approx(roachevo / floor, rel=0.05, abs=0.006)
        assert vs_dm == pytest.approx(roachevo / dm, rel=0.05, abs=0.006)
        assert ceiling == pytest.approx(floor / dm, rel=0.05, abs=0.006)


@pytest.mark.slow
def test_startup_bench_times_each_case_against_the_bare_interpreter() -> None:
    out = _bench("startup.py", "--repeats", "1", "--importtime", "roachevo.runs.runner")
    rows = {
        label: line[len(label) :].split()
        for line in out.splitlines()
        for label in ("python -c pass (baseline)", "roachevo --help", "import torch", "import cma")
        if line.startswith(label)
    }
    assert len(rows) == 4
    assert float(rows["python -c pass (baseline)"][1]) == 0.0
    for wall, over, mib in rows.values():
        assert float(wall) > 0 and float(over) >= 0 and float(mib) > 0
    breakdown = out.split("-X importtime):", 1)[1].split()
    assert breakdown[0] == "roachevo.runs.runner" and float(breakdown[1]) > 0


@pytest.mark.slow
def test_breakdown_bench_splits_an_episode_into_parts(bench_here) -> None:
    out = bench_here("breakdown.py", "--spec", "flat-straight", "--repeats", "1")
    assert "flat-straight, physics step 1 ms x 3, 800 control steps" in out
    ms = {}
    for line in out.splitlines()[2:]:
        match = re.match(r"\s+(\S.*?)\s+(-?\d+\.\d+) ms\s+(-?\d+\.\d+)%", line)
        if match:
            ms[match.group(1)] = float(match.group(2))
    assert list(ms) == [
        "compile", "closed loop", "physics", "initial state", "Python", "metrics", "other"
    ]  # fmt: skip
    assert ms["physics"] + ms["initial state"] + ms["Python"] == pytest.approx(
        ms["closed loop"], abs=0.02
    )
    assert min(ms["compile"], ms["physics"], ms["metrics"]) > 0
    assert re.search(r"physics .* \d+\.\d us per physics step", out)


@pytest.mark.slow
def test_walker_bench_prints_every_section_for_flat_and_hills(bench_here) -> None:
    out = bench_here("walker.py", "--repeats", "1")
    for header in ("build", "episode", "solver", "calls"):
        assert re.search(rf"^{header} +flat +hills$", out, re.MULTILINE)
    values = {
        key.strip(): (cells[0], cells[1])
        for key, *cells in (
            line.rsplit(maxsplit=2) for line in out.splitlines()[3:] if line and "flat" not in line
        )
    }
    assert values["heightfield as XML text instead"][0] == "-"  # no heightfield on flat
    for key in ("build_model", "1 ms x 3: mj_step loop + Gait", "Gait.step [us]"):
        assert float(values[key][0]) > 0 and float(values[key][1]) > 0
    for cell in values["Newton iterations per physics step, mean [-]"]:
        assert 1.0 <= float(cell) <= 30.0


@pytest.mark.slow
def test_gait_bench_describes_the_standard_robot(bench_here) -> None:
    out = bench_here("gait.py", "--section", "terrain", "servos", "cones", "path")
    speed, tilt = (float(v) for v in re.search(r"^flat +(\S+) +(\S+)", out, re.M).groups())
    assert 0.1 < speed < 0.4 and tilt < 45.0  # [m/s], [deg]
    assert re.search(r"at the limit \d+\.\d% of the time", out)
    for line in re.findall(r"^  (?:0\.02|0\.1|0\.3|0\.8) .*$", out, re.M):
        assert float(line.split()[1]) == pytest.approx(1.0, abs=0.01)  # elliptic: isotropic
    offsets = re.findall(r"^\S+, \S+ +(\d+\.\d+)cm", out, re.M)
    assert len(offsets) == 8 and max(float(v) for v in offsets) < 4.0


@pytest.mark.slow
def test_variation_bench_prints_rates_and_the_ratio() -> None:
    budget = ["--generations", "1", "--population", "2", "--iterations", "1", "--workers", "1"]
    out = _bench("variation.py", *budget, "--terrain", "flat")
    rows = [line.split() for line in out.splitlines() if line.startswith("flat ")]
    nominal, robust, ratio = rows
    assert nominal[1] == "nominal" and robust[1] == "robust"
    assert nominal[2] == robust[2]  # the same episodes: random search, same seed
    rates = [float(nominal[4]), float(robust[4])]
    shown = float(ratio[-4].rstrip("x"))
    # the rates are printed rounded: the ratio of the unrounded ones lies within these bounds
    half = [0.5 * 10.0 ** -len(v.partition(".")[2]) for v in (nominal[4], robust[4])]
    low = (rates[1] - half[1]) / (rates[0] + half[0])
    high = (rates[1] + half[1]) / (rates[0] - half[0])
    assert low - 0.006 <= shown <= high + 0.006


@pytest.mark.slow
def test_variation_study_validates_every_run_on_the_same_held_out_episodes(
    tmp_path, bench_here
) -> None:
    out_file = tmp_path / "study.json"
    args = ["--terrain", "flat", "--seeds", "1", "--generations", "1", "--population", "2"]
    args += ["--iterations", "1", "--top-k", "2", "--episodes", "2", "--confirm", "2"]
    args += ["--workers", "1", "--out", str(out_file)]
    bench_here("variation_study.py", *args)
    import json

    data = json.loads(out_file.read_text())
    nominal, robust = data["flat"]["nominal"][0], data["flat"]["robust"][0]
    assert nominal["standard"]["validated"] == robust["standard"]["validated"]  # same episodes
    assert nominal["standard"]["confirmed"] == robust["standard"]["confirmed"]
    for entry in (nominal, robust):
        assert len(entry["failures_top_k"]) == 2
        assert set(entry["search_best"]["vs_standard"]) >= {"difference", "ci", "p", "verdict"}
        confirmed, searched = entry["confirm_search_best"], entry["search_best"]
        assert confirmed["search_objective"] == searched["search_objective"]


@pytest.mark.slow
def test_optimisers_bench_compares_at_equal_budget_and_reprints_its_json(
    tmp_path, bench_here
) -> None:
    out_file = tmp_path / "optimisers.json"
    out = bench_here("optimisers.py", "--quick", "--out", str(out_file))
    import json

    data = json.loads(out_file.read_text())
    runs = data["runs"]["flat"]
    assert [r["label"] for r in runs] == ["hill_climb", "cmaes", "nsga2"]
    assert {r["evaluations"] for r in runs} == {4}  # equal budget: 1 x 1 x 4
    assert [r["restart"] for r in runs] == ["per_generation", "never", "never"]
    assert not data["partial"] and data["done"] == data["planned"] == 3
    for run in runs[:2]:
        best = run["trace"][-1][1]  # the trace ends at the best, rounded to 6 digits
        assert run["search_objective"] == pytest.approx(best, abs=1e-6)
        assert run["validated"]["objective"] > 0 and run["validated"]["search_rank"] >= 1
        assert run["standard_validated"] == runs[0]["standard_validated"]  # same episodes
    front = runs[2]
    assert 0.0 <= front["search_hypervolume"] <= 1.0
    assert 0.0 <= front["validated_hypervolume"] <= 1.0
    assert front["hypervolume_trace"][-1] == front["search_hypervolume"]
    assert "| hill_climb | per_generation |" in out and "| nsga2 | never |" in out
    assert "not tested (1 seeds)" in out  # one seed gives no verdict
    reprinted = bench_here("optimisers.py", "--summary", str(out_file))
    assert reprinted.strip() == out.strip().split("\n", 3)[3].strip()


@pytest.mark.slow
def test_codesign_bench_pairs_every_arm_on_the_same_held_out_episodes(tmp_path, bench_here) -> None:
    import json

    out_file = tmp_path / "codesign.json"
    out = bench_here("codesign.py", "--quick", "--out", str(out_file))

    def no_nan(name: str) -> None:
        raise AssertionError(f"{name} in the JSON")

    data = json.loads(out_file.read_text(), parse_constant=no_nan)  # strict JSON
    arms = [r["arm"] for r in data["runs"]]
    assert arms == ["tips", "tips+gait", "codesign"]
    tips, gait, codesign = data["runs"]
    assert set(tips["design"]) <= {"primitive", "height", "width", "mass", "spring_constant",
                                   "joints"}  # fmt: skip
    assert "gait_frequency" in gait["design"] and "shape" not in gait["design"]
    assert "gait_frequency" in codesign["design"]
    for run in data["runs"]:
        assert run["evaluation_time_s"] > 0 and run["metrics"]["distance"] > 0
    # the replicate is the seed: the over-seeds test has one pair per seed, never an episode
    g = data["gains"]["codesign - tips"]
    assert "pooled" not in g and g["over_seeds"]["n"] == 1 and g["per_seed"]["0"]["n"] == 2
    assert g["over_seeds"]["mean"] == pytest.approx(g["per_seed"]["0"]["difference"])
    assert set(data["gains"]) == {
        "codesign - tips", "tips+gait - tips", "codesign - tips+gait"
    }  # fmt: skip
    rows = data["sensitivity"]["rows"]
    assert {r["gene"] for r in rows} >= {"gait.frequency", "front.leg_shape", "front.tip_mass"}
    dead = [r for r in rows if not r["active"]]
    assert dead and all(r["range"] == 0 for r in dead)  # genes without effect change nothing
    assert "| codesign - tips | 1 seeds |" in out and "not tested |" in out
    reprinted = bench_here("codesign.py", "--summary", str(out_file))
    assert reprinted.strip() in out


@pytest.mark.slow
def test_end_to_end_bench_replays_the_runs_own_episodes() -> None:
    args = ["--only", "flat", "--generations", "1", "--repeats", "1", "--steps", "100"]
    out = _bench("end_to_end.py", *args)
    (row,) = [line.split() for line in out.splitlines() if line.startswith("flat")]
    # scenario, episodes, run [s], C floor [s], ratio, first batch [s], peak MiB
    assert int(row[1]) == 16 * 4 + 2  # one generation's search designs, the standard, the initial
    run, floor, ratio, first = (
        float(row[2]),
        float(row[3]),
        float(row[4].rstrip("x")),
        float(row[5]),
    )
    assert 0 < floor < run and 0 < first < run
    assert abs(ratio - floor / run) < 0.01
    (parts,) = [line.split() for line in out.splitlines() if line.startswith("  flat")]
    seconds = dict(zip(parts[1::5], map(float, parts[2::5]), strict=True))  # name v s pct %
    assert list(seconds) == ["start-up", "episodes", "physics", "Python", "rest"]
    assert seconds["physics"] == pytest.approx(floor, abs=0.01)
    total = seconds["start-up"] + seconds["episodes"] + seconds["rest"]
    assert total == pytest.approx(run, abs=0.02) and seconds["episodes"] > 0


@pytest.mark.slow
def test_physics_bench_prints_the_calibration_tables(tmp_path, bench_here) -> None:
    """bench/physics.py --quick (flat ground, 300 steps): every table printed; the stand on the
    datasheet line; the motors slower and drawing more current under 0.8 kg, the servo not."""
    out = bench_here("physics.py", "--quick", "--json", str(tmp_path / "physics.json"))
    for title in (
        "Test stand against the datasheet line",
        "Speed against commanded leg frequency: flat-straight",
        "Speed, current and energy against payload: flat-straight",
        "Sensitivity to the rotor inertia",
    ):
        assert f"### {title}" in out, title
    data = json.loads((tmp_path / "physics.json").read_text())
    for row in data["stand"]["rows"]:
        assert abs(row["current_error"]) < 0.03, row
        assert row["speed_error"] is None or abs(row["speed_error"]) < 0.03, row
    rows = data["scenarios"]["flat-straight"]["payload"]
    dc = {r["payload"]: r for r in rows if r["drivetrain"] == "dc_motor"}
    servo = {r["payload"]: r for r in rows if r["drivetrain"] == "servo"}
    assert dc[0.8]["speed"] < 0.7 * dc[0.0]["speed"]
    assert dc[0.8]["mean_current"] > 2 * dc[0.0]["mean_current"] > 0.0
    assert servo[0.8]["speed"] > servo[0.0]["speed"]  # the old model's defect, shown beside
    assert "mean_current" not in servo[0.0]
    assert re.search(r"^\| dc_motor \| 0\.75 \| 0\.8 \| 0\.\d{4}(?: \(stalled\))? \|", out, re.M)


@pytest.mark.slow
def test_reproduction_publishes_a_partial_report_study(tmp_path, bench_here) -> None:
    """bench/reproduction.py on the report's grid shrunk to one seed and one generation of
    tiny episodes: every section, figure and claim is written, and held-out numbers come
    from the transfers of the finished runs only."""
    import json

    import yaml

    data = yaml.safe_load((ROOT / "examples" / "study-report.yaml").read_text())
    data["output"] = str(tmp_path / "studies")
    data["set"] = {
        "evolution.generations": 1,
        "optimiser.population": 2,
        "optimiser.iterations": 1,
        "episode.steps": 100,
        "evaluation.workers": 2,
        "validation.episodes": 0,  # held-out numbers come from the transfers, not the runs
    }
    for scenario in data["scenarios"].values():
        scenario["spec"] = str(ROOT / "examples" / scenario["spec"])
    data["grids"][0]["seeds"] = [0, 1]
    data["grids"][1]["seeds"] = [0]
    for transfer in data["transfer"]:
        transfer["episodes"] = 2
    study = tmp_path / "study.yaml"
    study.write_text(yaml.safe_dump(data))
    from typer.testing import CliRunner

    from roachevo.cli.app import app

    # in this process, as tests/test_study.py runs roachevo: its imports (torch, matplotlib,
    # MuJoCo) are paid once, for the study and the page (bench_here) both
    result = CliRunner().invoke(app, ["study", str(study)])
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise result.exception
    assert result.exit_code == 0, result.output[-2000:]
    out = tmp_path / "docs"
    bench_here("reproduction.py", str(study), "--out", str(out))
    text = (out / "reproduction.md").read_text()
    assert "**Status: 25 of 25 runs finished** (complete)" in text
    for heading in ("flat-straight", "hilly-straight", "flat-curved", "hilly-curved"):
        assert f"## {heading} (report section" in text
        assert (out / "img" / f"reproduction-{heading}.png").stat().st_size > 10_000
    assert "beside Table 5.1" in text and "beside Table 5.12" in text
    assert "**In short.** 24 final designs (3 methods x 4 scenarios" in text
    numbers = json.loads((out / "reproduction.json").read_text())
    # the page rewritten from its own JSON by the same rules is the same page (no runs read)
    again = tmp_path / "again"
    again.mkdir()
    from_json = ["--from-json", str(out / "reproduction.json"), "--out", str(again)]
    bench_here("reproduction.py", *from_json)
    assert (again / "reproduction.md").read_text() == text
    assert json.loads((again / "reproduction.json").read_text()) == numbers
    # a study made again must give the same final designs: the page counts those that differ
    from reproduction import same_as

    assert same_as(numbers, numbers).endswith(": 24 of the 24 runs in both")
    changed = json.loads(json.dumps(numbers))
    changed["scenarios"]["hilly-curved"]["methods"]["reinforce"]["search_objective"][1] += 1e-3
    assert same_as(numbers, changed).endswith(
        "23 of the 24 runs in both\n  differs: hilly-curved-reinforce-1"
    )
    ids = {c["id"] for c in numbers["claims"]}
    assert {"rl_beats_hill_climbing", "spheres_preferred", "one_joint_per_leg"} <= ids
    assert {"hilly_big_heavy_tips", "flat_soft_springs", "eq33_similar"} <= ids
    verdicts = {c["id"]: c["verdict"] for c in numbers["claims"]}
    assert verdicts["spheres_preferred"].startswith("not testable yet")  # 2 starts < 3
    for heading, fig in (("flat-straight", "5.3"), ("hilly-curved", "5.19")):
        assert (out / "img" / f"reproduction-{heading}-paths.png").stat().st_size > 10_000
        assert f"**Paths beside Fig. {fig}**: the ideal path" in text
    finer = next(c for c in numbers["claims"] if c["id"] == "curved_finer_path")
    assert finer["verdict"] == "measured"
    assert "flat-curved Actor-Critic: lower in " in finer["measured"]
    assert finer["measured"].count(" of 2 seeds") == 6  # 2 curved scenarios x 3 methods
    assert "**What the searches tried**" in text and "Tried by the searches: " in text
    tried = numbers["scenarios"]["hilly-curved"]["explored"]["reinforce"]
    shapes, joints = (sum(c["evaluations"] for c in tried[k].values()) for k in tried)
    assert shapes == joints == 2 * 2  # population 2 x 1 iteration x 1 generation x 2 seeds
    methods = numbers["scenarios"]["hilly-curved"]["methods"]
    assert set(methods) == {"reinforce", "actor_critic", "hill_climb"}
    for method in methods.values():
        assert method["seeds"] == [0, 1]
        assert method["held_out"]["episodes"] == 2 and method["held_out"]["test"] == (
            "robust-hilly-curved"
        )
    # the study finished: its own transfer.json is the page's, and nothing was re-evaluated
    study_dir = tmp_path / "studies" / data["name"]
    own = json.loads((study_dir / "transfer.json").read_text())["transfers"]

    def rows(entries: list[dict]) -> dict:
        return {(e["test"], r["run"]): r["objective"] for e in entries for r in e["runs"]}

    page, study_rows = rows(numbers["transfers"]), rows(own)
    assert (
        page.keys() == study_rows.keys() and len(page) == 38
    )  # 7 + 6 flat/hilly-straight runs, twice, + 6 x 2 curved
    assert all(page[k] == pytest.approx(study_rows[k], rel=1e-5) for k in page)
    assert not (study_dir / "partial-transfers.json").exists()
    robust = [e for e in numbers["transfers"] if e["test"] == "robust-hilly-curved"]
    assert len(robust) == 3 and all([r["seed"] for r in e["runs"]] == [0, 1] for e in robust)
    assert numbers["eq3_3"]["pair"]["n_a"] == 1
    tests = [e for e in numbers["transfers"] if e["test"] == "flat-curved"]
    assert {e["group"] for e in tests} == {
        "flat-straight-reinforce",
        "flat-straight-actor_critic",
        "flat-straight-hill_climb",
        "flat-straight-eq3_3-actor_critic",
    }


def test_in_short_counts_every_final_design_and_verdict(monkeypatch) -> None:
    """The page's summary paragraph: designs below the standard on their search episode,
    held-out verdicts, shapes, joints and claim verdicts, counted from the numbers."""
    monkeypatch.syspath_prepend(str(ROOT / "bench"))
    from reproduction_doc import in_short

    def method(search: list[float], verdicts: list[str], shapes: list[str]) -> dict:
        designs = [{"primitive": p, "joints": i % 2} for i, p in enumerate(shapes)]
        paired = [{"verdict": v} for v in verdicts]
        return {
            "designs": designs,
            "search_objective": search,
            "standard_objective": 0.35,
            "held_out": {"paired": paired},
        }

    numbers = {
        "scenarios": {
            "flat-straight": {
                "methods": {
                    "reinforce": method([0.34, 0.36], ["better", "worse"], ["cube", "sphere"]),
                    "hill_climb": method([0.30], ["within noise"], ["cube"]),
                }
            }
        },
        "claims": [
            {"statement": "A holds.", "verdict": "reproduced"},
            {"statement": "B holds.", "verdict": "not testable yet (fewer than 3 starts)"},
            {"statement": "C holds.", "verdict": "not reproduced"},
        ],
    }
    text = in_short(numbers)
    assert text.startswith("3 final designs (")
    assert "2 end below the standard leg" in text
    assert "1 better, 1 worse, 1 within noise" in text
    assert "Shapes: 2 cubes, 1 spheres. Joints per leg: 0: 2, 1: 1." in text
    assert "Claims: 1 not reproduced; 1 not testable yet; 1 reproduced." in text
    assert text.endswith("Reproduced: A holds. Not reproduced: C holds.")


def test_codesign_gains_take_the_seed_as_the_replicate(monkeypatch) -> None:
    """docs/data/codesign.json stores per-seed differences and a pooled row of 240 episode
    pairs; the published comparison is over the 5 seeds (their per-seed differences)."""
    import json

    monkeypatch.syspath_prepend(str(ROOT / "bench"))
    from codesign import adjust_gains

    results = json.loads((ROOT / "docs" / "data" / "codesign.json").read_text())
    tests = adjust_gains(results)
    t = tests["codesign - tips+gait"]
    d = [results["gains"]["codesign - tips+gait"]["per_seed"][s]["difference"] for s in "01234"]
    assert t["n"] == 5 and t["mean"] == pytest.approx(sum(d) / 5)
    # the pooled row said +0.0054 [+0.0004, +0.0105], 'slightly worse'; over seeds it is
    assert t["ci"] == pytest.approx([-0.0090, 0.0198], abs=1e-4)
    assert t["verdict"] == "too few seeds to tell"
    gain = tests["codesign - tips"]  # every seed lower: p = 2 / 2^5, 3 x that after Holm
    assert gain["negative"] == 5 and gain["p"] == pytest.approx(0.0625)
    assert gain["p_adjusted"] == pytest.approx(0.1875)
    assert gain["family"] == "Holm over 3 (the study's three comparisons over seeds)"


def test_similar_results_need_a_ci_inside_the_margin(monkeypatch) -> None:
    """The report's "Eq. 3.3 gives similar results" is an equivalence claim: an interval that
    only contains 0 (too few seeds to see a difference) is too few seeds to tell, not a
    reproduction; a difference beyond noise after Holm is not similar."""
    monkeypatch.syspath_prepend(str(ROOT / "bench"))
    from reproduction_claims import SIMILAR, eq33_similar

    def verdict(low: float, high: float, same: bool = True, n: int = 5, said: str = "") -> str:
        p = {"a": "a", "b": "b", "n_a": n, "n_b": n, "n": n, "median_b": 0.4, "difference": 0.0,
             "p": 0.3, "p_adjusted": 0.9, "design": "paired by seed", "detectable": 0.01,
             "wins": {"wins": 3, "of": n}, "verdict": said or "too few seeds to tell"}  # fmt: skip
        p.update(ci={"low": low, "high": high})
        eq = {"pair": p, "same_choices": same, "choices": {}}
        return eq33_similar({}, {"eq3_3": eq})[0]

    margin = SIMILAR * 0.4
    assert verdict(-0.9 * margin, 0.9 * margin) == "reproduced"
    # every seed lower (the interval clear of 0), yet inside the margin: similar within 1 %
    assert verdict(-0.9 * margin, -0.1 * margin) == "reproduced"
    assert verdict(-3 * margin, 0.5 * margin).startswith(
        "too few seeds to tell (the interval is wider"
    )
    assert verdict(0.1 * margin, 0.9 * margin, said="worse") == "not reproduced"  # beyond noise
    assert verdict(-0.5 * margin, 0.5 * margin, same=False) == "not reproduced"  # other choices
    assert verdict(-0.5 * margin, 0.5 * margin, n=2).startswith("not testable yet")


def test_the_pages_families_are_holm_adjusted_and_paired_by_seed(monkeypatch) -> None:
    """Methods of one seed are compared paired by seed, the claims' tests are one Holm
    family, and 5 seeds cannot make a method comparison better or worse."""
    monkeypatch.syspath_prepend(str(ROOT / "bench"))
    from reproduction_claims import (
        CLAIMS_FAMILY,
        adjust_page,
        claim_tests,
        cot_deviation_linear,
        method_pairs,
        rl_beats_hill_climbing,
    )

    from roachevo.paired import holm

    seeds = [0, 1, 2, 3, 4]

    def method(held: list[float], offset: float, cot: list[float]) -> dict:
        designs = [
            {
                "primitive": "cube",
                "height": 0.005 + offset,
                "width": 0.02,
                "mass": 0.001 + offset / 5,
                "spring_constant": 0.1,
                "joints": 0,
            }
        ] * 5
        paired = [{"difference": h - 0.35, "ci": [h - 0.36, h - 0.34], "p": 0.001 * (i + 1),
                   "pairs": 32, "verdict": "worse"} for i, h in enumerate(held)]  # fmt: skip
        return {
            "seeds": seeds, "search_objective": [v - 0.05 for v in held], "designs": designs,
            "held_out": {"seeds": seeds, "objective": held, "paired": paired,
                         "metrics": [{"cost_of_transport": c, "deviation": 0.1 + 0.01 * c}
                                     for c in cot]},
        }  # fmt: skip

    base = [0.40, 0.42, 0.41, 0.43, 0.39]
    scenarios = {}
    for name in ("flat-straight", "hilly-straight", "flat-curved", "hilly-curved"):
        size = 0.001 if name.startswith("hilly") else 0.0
        methods = {
            "reinforce": method([v - 0.01 for v in base], size, [7, 8, 9, 6, 7.5]),
            "actor_critic": method([v - 0.012 for v in base], size, [7.2, 8.1, 8.9, 6.2, 7.7]),
            "hill_climb": method(base, size, [7.1, 7.9, 9.1, 6.1, 7.4]),
        }
        scenarios[name] = {"methods": methods, "pairs": method_pairs(methods)}
    numbers = {"scenarios": scenarios, "standard_design": {"height": 0.008, "mass": 0.002}}
    numbers["claim_tests"] = claim_tests(numbers)
    adjust_page(numbers)
    held = [p for s in scenarios.values() for p in s["pairs"]["held_out"]]
    assert all(p["design"] == "paired by seed" for p in held)
    # every RL seed is lower than hill climbing's: the strongest 5 seeds can say, p = 0.0625
    rl_hc = [p for p in held if p["b"] == "Hill-Climbing (Baseline)"]
    assert all(p["p"] == pytest.approx(0.0625) for p in rl_hc)
    members = held + list(numbers["claim_tests"].values())
    assert numbers["families"]["claims"]["comparisons"] == len(members) == 12 + 4 + 4
    assert [m["p_adjusted"] for m in members] == pytest.approx(holm([m["p"] for m in members]))
    assert all(m["family"].endswith(f"({CLAIMS_FAMILY})") for m in members)
    assert all(p["verdict"] == "too few seeds to tell" for p in rl_hc)
    verdict, _, measured = rl_beats_hill_climbing(scenarios, numbers)
    assert verdict == "too few seeds to tell"
    assert "the mean per-seed difference favours it in 8 of 8" in measured
    # the standard-leg tests are their own family of 4 x 3 x 5 = 60: 0.001 x 60 = 0.06
    first = scenarios["flat-straight"]["methods"]["reinforce"]["held_out"]
    assert first["paired"][0]["p_adjusted"] == pytest.approx(0.06)
    assert first["paired"][0]["verdict"] == "within noise"
    assert first["paired"][0]["verdict_unadjusted"] == "worse"
    # CoT and deviation exactly linear in every scenario: r = 1, reproduced by the stated rule
    linear, rule, _ = cot_deviation_linear(scenarios, numbers)
    assert linear == "reproduced" and "r >= 0.5" in rule


def test_finer_path_names_a_seed_whose_initial_design_has_no_path(monkeypatch) -> None:
    """Fig. 5.14's claim counts seeds with both cross-track errors; a seed whose initial
    design flipped over is named with its reason, not silently left out of the count."""
    monkeypatch.syspath_prepend(str(ROOT / "bench"))
    from reproduction_claims import curved_finer_path

    ct = {
        "initial": [0.05, None, 0.03],
        "final": [0.015, 0.016, 0.04],
        "initial_failure": [None, "body flipped", None],
    }
    scen = {
        name: {"methods": {"reinforce": {"seeds": [0, 3, 7], "cross_track": ct}}}
        for name in ("flat-curved", "hilly-curved")
    }
    verdict, _, text = curved_finer_path(scen, {})
    assert verdict == "measured"
    assert "flat-curved REINFORCE: lower in 1 of 2 seeds (median 0.0400 -> 0.0275 m)" in text
    assert "seed 3: initial design failed (body flipped), final 0.0160 m" in text


@pytest.mark.slow
def test_physics_robustness_compares_each_variant_with_the_base_model(tmp_path, bench_here) -> None:
    data = tmp_path / "robustness.json"
    args = ["--random", "2", "--finals", "1", "--spec", "flat-straight", "--workers", "1"]
    out = bench_here(
        "physics_robustness.py", *args, "--variants", "split", "condim 4", "--json", str(data)
    )
    assert "panel: 9 designs (2 random)" in out
    lines = [line for line in out.splitlines() if line.startswith("| ")]
    cut = next(i for i, line in enumerate(lines) if line.startswith("| model |"))
    rho = {line.split(" | ")[0][2:]: line for line in lines[1:cut]}
    told = {line.split(" | ")[0][2:]: line for line in lines[cut + 1 :]}
    assert list(rho) == ["split", "condim 4"] and list(told) == ["base", "split", "condim 4"]
    # the finals and the standard leg are rigid: the same model under extend and split
    assert rho["split"].endswith("| 1.00 [1.00, 1.00] |")
    rhos = [float(v) for v in re.findall(r"(-?\d\.\d\d) \[", rho["condim 4"])]
    assert len(rhos) == 4 and all(-1.0 <= r <= 1.0 for r in rhos)
    assert " of 3 | " in told["base"]  # flat-straight's first final of each method
    again = bench_here("physics_robustness.py", "--from", str(data))  # no simulation
    assert [line for line in again.splitlines() if line.startswith("| ")] == lines


def _atlas_numbers(seeds: int = 6) -> dict:
    """A synthetic atlas study with known truth: spheres cost +0.01 over cubes and cylinders
    in every run, one joint +0.03 (extend) or +0.0 with noise (split), hilly springs 2x stiffer,
    cylinders denser than spheres."""
    import numpy as np

    rng = np.random.default_rng(7)
    groups = {}
    for scenario in ("flat-straight", "flat-curved", "hilly-straight", "hilly-curved"):
        for legs in ("extend", "split"):
            runs = {}
            for seed in range(seeds):
                base = 0.35 + 0.01 * seed
                cells = {}
                for shape, cost in (("cube", 0.0), ("cylinder", 0.0), ("sphere", 0.01)):
                    for joints in (0, 1):
                        extra = (0.03 if legs == "extend" else 0.0) * joints
                        spring = 0.2 * (2.0 if scenario.startswith("hilly") else 1.0)
                        cells[f"{shape},{joints}"] = {
                            "objective": base + cost + extra + rng.normal(0, 0.001),
                            "failures": 0,
                            "design": {
                                "height": 0.008,
                                "width": 0.008,
                                "mass": 0.004 if shape == "cylinder" else 0.001,
                                "spring_constant": spring * (1 + rng.normal(0, 0.01)),
                            },
                        }
                standard = {"objective": base + 0.001, "failures": 0, "design": {}}
                runs[str(seed)] = {"standard": standard, "cells": cells, "episodes": 32}
            groups[f"{scenario}/{legs}"] = {"scenario": scenario, "legs": legs, "runs": runs}
    study = {"file": "examples/study-atlas.yaml", "runs": 8 * seeds, "finished": 8 * seeds}
    return {"format": "roachevo-atlas-study/1", "study": study, "groups": groups}


def test_the_atlas_study_answers_the_shape_joint_and_spring_claims(monkeypatch, tmp_path) -> None:
    monkeypatch.syspath_prepend(str(ROOT / "bench"))
    import atlas
    import reproduction_atlas

    numbers = atlas.restate(_atlas_numbers())
    claims = numbers["claims"]
    for legs in ("extend", "split"):
        # every run has spheres 0.01 worse: the opposite of the report's claim, 24 of 24 runs
        t = claims["sphere_vs_cube"][legs]
        assert t["n"] == 24 and t["mean"] == pytest.approx(0.01, abs=1e-3)
        assert t["p_adjusted"] < 0.05 and t["verdict"] == "opposite"
        assert claims["cylinder_density"][legs]["verdict"] == "reproduced"
        springs = claims["springs_hills"][legs]  # log10(2) = 0.301, hilly minus flat
        assert springs["n"] == 12 and springs["mean"] == pytest.approx(0.301, abs=0.02)
        assert springs["verdict"] == "reproduced"
    assert claims["one_joint"]["extend"]["verdict"] == "opposite"
    assert claims["one_joint"]["split"]["verdict"] == "within noise"
    assert claims["one_joint"]["split"]["family"].startswith("the atlas claims' tests")
    # a cell against the standard leg: paired by seed over 6 seeds, Holm over the 12 cells
    cell = numbers["groups"]["flat-straight/extend"]["tests"]["cells"]["sphere,1"]
    assert cell["n"] == 6 and cell["p"] == pytest.approx(2 / 2**6) and cell["positive"] == 6
    assert cell["p_adjusted"] == pytest.approx(6 * 2 / 2**6)  # Holm over the 6 cells
    assert cell["verdict"] == "too few seeds to tell"  # 6 x 0.031 cannot go below 0.05
    # the reproduction page takes its verdicts for these claims from the atlas
    page = {"atlas": {"study": numbers["study"], "claims": claims}}
    own = ("not testable yet", "final designs' rule", "no sphere designs")
    verdict, rule, measured = reproduction_atlas.answer("spheres_beat_cubes", page, own)
    assert verdict == "not reproduced (the opposite holds with extend and split)"
    assert "no sphere designs" in rule and "extend:" in measured and "split:" in measured
    assert "openroach" not in claims["sphere_vs_cube"]  # a model with no finished run
    assert reproduction_atlas.answer("hilly_stiff_springs", page, own)[0] == "reproduced"
    kept = ("not reproduced", "rule", "finals")
    assert reproduction_atlas.answer("one_joint_per_leg", page, kept)[0] == "not reproduced"
    assert reproduction_atlas.answer("spheres_beat_cubes", {}, own) == own
    # the page is written between its markers, and --from-json restates the same numbers
    (tmp_path / "atlas.md").write_text("# The design atlas\n\nintro\n")
    atlas.write(numbers, tmp_path)
    text = (tmp_path / "atlas.md").read_text()
    assert text.startswith("# The design atlas\n\nintro\n") and text.count(atlas.BEGIN) == 1
    again = atlas.restate(json.loads((tmp_path / "data" / "atlas.json").read_text()))
    assert again["claims"] == numbers["claims"]
    atlas.write(again, tmp_path)
    assert (tmp_path / "atlas.md").read_text() == text


def _openroach_numbers() -> dict:
    """Two arms x 6 seeds of one scenario with known fronts: tips+gait's members are 10 %
    lower in both metrics than tips', and both dominate the standard leg."""

    def run(scale: float, seed: int, gait: bool) -> dict:
        def member(e: float, d: float, on: bool) -> dict:
            design = {"primitive": "cube", "joints": 0, "height": 0.005, "width": 0.02}
            design.update({"mass": 0.01, **({"gait_frequency": 0.5} if gait else {})})
            return {"design": design, "means": [e, d], "speed": 0.1, "failures": 0,
                    "on_front": on, "both_better": on}  # fmt: skip

        k = scale * (1 + 0.01 * seed)
        members = [member(6 * k, 0.5 * k, True), member(5 * k, 0.55 * k, True)]
        members.append(member(7 * k, 0.7 * k, False))  # dominated after validation
        standard = member(7.2, 0.63, False)
        return {"metrics": ["electrical_per_metre", "deviation"], "reference": [14.3, 1.26],
                "members": members, "standard": standard, "episodes": 32}  # fmt: skip

    scenario = {
        "tips": {str(s): run(1.0, s, False) for s in range(6)},
        "tipsgait": {str(s): run(0.9, s, True) for s in range(6)},
    }
    study = {"file": "examples/study-openroach.yaml", "runs": 12, "finished": 12}
    return {"format": "roachevo-openroach-study/1", "study": study, "scenarios": {"x": scenario}}


def test_the_openroach_study_pairs_its_arms_by_seed(monkeypatch, tmp_path) -> None:
    monkeypatch.syspath_prepend(str(ROOT / "bench"))
    import openroach

    numbers = openroach.restate(_openroach_numbers())
    t = numbers["tests"]["x"]
    gain = t["gait_gain"]  # larger hypervolume in 6 of 6 seeds: p = 2 / 2^6, one comparison
    assert gain["n"] == 6 and gain["positive"] == 6 and gain["p"] == pytest.approx(2 / 2**6)
    assert gain["verdict"] == "better" and gain["mean"] > 0
    tips = t["arms"]["tips"]
    assert tips["front_members"] == 12 and tips["primitives"] == {"cube": 12}
    assert tips["dominating"] == [2] * 6 and tips["both_better"] == [2] * 6
    # margin: the member (6, 0.5) against the standard (7.2, 0.63) beats it by min(1/6, 0.206)
    assert tips["margin"][0] == pytest.approx(1 - 6 / 7.2, rel=1e-5)  # 6 digits kept
    hv = openroach.hypervolume_under([[6, 0.5], [5, 0.55]], [14.3, 1.26])
    assert tips["hypervolume"][0] == pytest.approx(hv, rel=1e-5)
    assert t["arms"]["tipsgait"]["ranges"]["gait_frequency"] == [0.5, 0.5]
    openroach.write(numbers, tmp_path)
    text = (tmp_path / "openroach.md").read_text()
    assert openroach.BEGIN in text and "**better**" in text
    again = openroach.restate(json.loads((tmp_path / "data" / "openroach.json").read_text()))
    assert again["tests"] == numbers["tests"]


def test_noise_aware_bench_pairs_arms_by_seed_and_compares_racing(monkeypatch) -> None:
    monkeypatch.syspath_prepend(str(ROOT / "bench"))
    import noise_aware

    def entry(objective: float, cpu: float) -> dict:
        return {"cpu_s": cpu, "validated": {"objective": objective}}

    plain = {str(s): entry(0.40 + 0.01 * s, 10.0) for s in range(6)}
    noisy = {str(s): entry(0.39 + 0.01 * s, 11.0) for s in range(6)}  # lower in every seed
    check = {
        "fixed": {"verdicts": ["better", "within noise"], "evaluated_episodes": 96, "cpu_s": 9},
        "racing": {"verdicts": ["better", "worse"], "evaluated_episodes": 40, "cpu_s": 4},
    }
    results = {
        "runs": {"flat": {"cmaes": plain, "cmaes+noise": noisy}},
        "validations": {"flat": {"cmaes-s0": check}},
    }
    t = noise_aware.pair_tests(results)["flat"]["cmaes"]
    assert t["n"] == 6 and t["negative"] == 6 and t["mean"] == pytest.approx(-0.01)
    assert t["p"] == pytest.approx(2 / 2**6) and t["verdict"] == "better"  # one pair: Holm = p
    assert t["cpu_ratio"] == pytest.approx(1.1)
    r = noise_aware.racing_summary(results)["flat"]
    assert r["episodes"] == [40, 96] and r["verdicts_agree"] == [1, 2]
    assert r["disagreements"] == ["within noise -> worse"]
    results["tests"], results["racing"] = {"flat": {"cmaes": t}}, {"flat": r}
    text = noise_aware.tables(results)
    assert "CPU on / off 1.10x" in text and "40 of 96 episodes (0.42x)" in text
