"""``roachevo evaluate`` from the command line."""

from __future__ import annotations

import json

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
