"""``roachevo evaluate`` from the command line."""

from __future__ import annotations

import json
import statistics

import pytest
from typer.testing import CliRunner

from roachevo.cli.app import app

from .conftest import ROOT

pytestmark = pytest.mark.slow
runner = CliRunner()
FLAT = str(ROOT / "examples" / "flat-straight.yaml")


def test_json_has_the_documented_shape() -> None:
    result = runner.invoke(app, ["evaluate", FLAT, "--json"])
    assert result.exit_code == 0, result.stderr
    data = json.loads(result.stdout)
    assert set(data) >= {"design", "feasible", "objective", "metrics"}
    assert set(data["metrics"]) == {
        "deviation",
        "cost_of_transport",
        "normalized_deviation",
        "cross_track_error",
        "progress",
        "distance",
        "energy",
        "speed",
        "electrical_energy",
        "electrical_cot",
        "electrical_per_metre",
    }
    assert data["feasible"] is True and data["design"]["primitive"] == "cylinder"
    expected = 0.025 * data["metrics"]["cost_of_transport"] + 1.0 * data["metrics"]["deviation"]
    assert data["objective"] == pytest.approx(expected)


def test_table_on_stderr_and_plot(tmp_path) -> None:
    out = tmp_path / "track.png"
    result = runner.invoke(
        app, ["evaluate", FLAT, "--design", "random", "--episodes", "2", "--plot", str(out)]
    )
    assert result.exit_code == 0, result.stderr
    assert result.stdout == ""
    assert "cost_of_transport" in result.stderr and "Eq. 3.2" in result.stderr
    assert "margin" in result.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000


def test_design_file_and_errors(tmp_path) -> None:
    good = tmp_path / "d.yaml"
    good.write_text(
        "design:\n  primitive: sphere\n  height: 0.02\n  mass: 0.01\n"
        "  spring_constant: 0.2\n  joints: 1\n"
    )
    result = runner.invoke(app, ["evaluate", FLAT, "--design", str(good), "--json"])
    assert result.exit_code == 0, result.stderr
    assert json.loads(result.stdout)["design"]["width"] == 0.02
    bad = tmp_path / "bad.yaml"
    bad.write_text("primitive: cube\nheight: -1\n")
    result = runner.invoke(app, ["evaluate", FLAT, "--design", str(bad)])
    assert result.exit_code == 2
    assert "height (line 2, column 9): Input should be greater than 0" in result.stderr
    missing = runner.invoke(app, ["evaluate", FLAT, "--design", str(tmp_path / "nope.yaml")])
    assert missing.exit_code == 2 and "no such file" in missing.stderr
    spec = runner.invoke(app, ["evaluate", str(tmp_path / "nope.yaml")])
    assert spec.exit_code == 2 and "Traceback" not in spec.output


def test_a_failed_evaluation_exits_1_with_the_reason(tmp_path) -> None:
    flip = tmp_path / "flip.yaml"
    flip.write_text(
        "primitive: sphere\nheight: 0.05\nmass: 0.05\nspring_constant: 1.0\njoints: 0\n"
    )
    result = runner.invoke(
        app, ["evaluate", FLAT, "--design", str(flip), "--set", "constraints.infeasible=penalty"]
    )
    assert result.exit_code == 1
    assert "evaluation failed: body flipped" in result.stderr


VARY = ["--set", "conditions={start: {position_noise: 0.005}}", "--set", "episode.steps=200"]


def test_episodes_under_varying_conditions_print_a_confidence_interval(tmp_path) -> None:
    from scipy import stats as scipy_stats

    args = ["evaluate", FLAT, "--episodes", "4", *VARY, "--design", "random", "--compare-standard"]
    data = json.loads(runner.invoke(app, [*args, "--json"]).stdout)
    mine = [e["objective"] for e in data["episodes"]]
    theirs = [e["objective"] for e in data["standard"]["episodes"]]
    assert len(set(mine)) == 4 and data["seeds"] == data["standard"]["seeds"]
    # the 95 % Student-t interval, computed independently: mean +- t(0.975, 3) s / sqrt(4)
    half = scipy_stats.t.ppf(0.975, 3) * statistics.stdev(mine) / 2
    assert data["ci"] == pytest.approx([statistics.mean(mine) - half, statistics.mean(mine) + half])
    assert data["objective"] == pytest.approx(statistics.mean(mine))
    spread = data["spread"]["deviation"]
    deviations = [e["metrics"]["deviation"] for e in data["episodes"]]
    assert (spread["min"], spread["max"], spread["n"]) == (min(deviations), max(deviations), 4)
    assert spread["std"] == pytest.approx(statistics.stdev(deviations))
    vs = data["vs_standard"]
    differences = [a - b for a, b in zip(mine, theirs, strict=True)]
    assert vs["difference"] == pytest.approx(statistics.mean(differences))
    assert vs["p"] == pytest.approx(scipy_stats.ttest_rel(mine, theirs).pvalue)
    expected = "worse" if vs["ci"][0] > 0 else "better" if vs["ci"][1] < 0 else "within noise"
    assert vs["verdict"] == expected and vs["pairs"] == 4

    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.stderr
    text = result.stderr
    assert f"random: objective {statistics.mean(mine):.4g} ± {half:.2g} (mean ± 95 % CI " in text
    assert "half-width, Student t, 4 episodes;" in text
    assert "random: spread over 4 episodes" in text and "standard: spread over 4" in text
    assert "│ energy               │ J    │" in text
    assert f"random - standard: {vs['difference']:+.4g} (95 % CI {vs['ci'][0]:+.4g} to " in text
    assert f"paired t-test p = {vs['p']:.2g} over 4 paired episodes: {expected}" in text
    assert "warning" not in text


def test_identical_episodes_are_warned_once() -> None:
    result = runner.invoke(
        app, ["evaluate", FLAT, "--episodes", "3", "--set", "episode.steps=200", "--json"]
    )
    assert result.exit_code == 0, result.stderr
    warnings = [line for line in result.stderr.splitlines() if "identical" in line]
    assert warnings == [
        "warning: nothing varies between episodes, so all 3 episodes are identical (add a "
        "conditions: section to vary them, or use --episodes 1)"
    ]
    data = json.loads(result.stdout)
    assert (
        len({e["objective"] for e in data["episodes"]}) == 1
        and data["spread"]["objective"]["std"] == 0.0
    )
    one = runner.invoke(app, ["evaluate", FLAT, "--set", "episode.steps=200"])
    assert "warning" not in one.stderr and "±" not in one.stderr
