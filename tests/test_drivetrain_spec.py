"""The ``robot.drivetrain``, ``robot.joint_placement`` and ``constraints.min_speed`` fields of
the spec: presets from the datasheet, hashes of old specs unchanged, and bad input told in one
located line each."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from typer.testing import CliRunner

from roachevo.cli.app import app
from roachevo.motors import KGF_MM as KG_MM
from roachevo.spec.drivetrain import DATASHEETS, motor_constants
from roachevo.spec.loader import load_spec

from .conftest import ROOT

EXAMPLES = sorted(p for p in (ROOT / "examples").glob("*.yaml") if "study" not in p.name)


def test_the_lp_preset_is_the_datasheet_line() -> None:
    sheet = DATASHEETS["pololu_298_lp"]
    assert (sheet.voltage, sheet.no_load_rpm, sheet.stall_current) == (6.0, 45.0, 0.36)
    assert sheet.stall_torque_kgmm == 20.0 and "Rev 4.1" in sheet.source
    c = motor_constants(sheet)
    r = 6.0 / 0.36  # hand-computed from the datasheet's four figures
    k = (6.0 - 0.02 * r) / (297.92 * 45.0 * 2 * math.pi / 60)
    eta = 20 * 9.80665e-3 / (297.92 * k * (0.36 - 0.02))
    assert c["resistance"] == pytest.approx(r, rel=1e-12) == pytest.approx(16.6667, abs=1e-4)
    assert c["motor_constant"] == pytest.approx(k, rel=1e-12)
    assert c["motor_constant"] == pytest.approx(4.0363e-3, abs=1e-7)
    assert c["gearbox_efficiency"] == pytest.approx(eta, rel=1e-12) == pytest.approx(0.4797, 1e-3)
    # the line the constants give back: stall torque and no-load speed as published
    stall = c["gear_ratio"] * c["motor_constant"] * c["gearbox_efficiency"] * (0.36 - 0.02)
    assert stall == pytest.approx(20 * KG_MM, rel=1e-12)
    free = (6.0 - 0.02 * r) / (c["motor_constant"] * c["gear_ratio"]) * 60 / (2 * math.pi)
    assert free == pytest.approx(45.0, rel=1e-12)


def test_a_preset_fills_only_what_the_spec_leaves_out() -> None:
    spec = load_spec(
        ROOT / "examples" / "flat-straight.yaml",
        overrides=["robot.drivetrain={kind: dc_motor, supply_voltage: 7.4, gear_ratio: 150}"],
    ).spec
    drive = spec.robot.drivetrain
    assert drive.kind == "dc_motor" and drive.coupling == "per_side"
    assert (drive.supply_voltage, drive.gear_ratio) == (7.4, 150.0)
    assert drive.resistance == pytest.approx(16.6667, abs=1e-4)  # from the preset


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_the_new_fields_at_their_defaults_keep_every_examples_hash(path: Path) -> None:
    plain = load_spec(path)
    spec = plain.spec
    overrides = []
    if spec.robot.drivetrain.kind == "servo":
        overrides.append("robot.drivetrain={kind: servo, standby_power: 0}")
    if spec.robot.joint_placement == "extend":
        overrides.append("robot.joint_placement=extend")
    if spec.constraints.min_speed == 0:
        overrides.append("constraints.min_speed=0")
    if not overrides:
        pytest.skip("this example sets every new field")
    assert load_spec(path, overrides=overrides).hash == plain.hash


def _errors(tmp_path: Path, *overrides: str) -> list[str]:
    args = ["validate", str(ROOT / "examples" / "codesign-rough.yaml")]
    for item in overrides:
        args += ["--set", item]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output
    return [line.strip() for line in result.stderr.splitlines()[1:]]


@pytest.mark.parametrize(
    ("override", "field", "message"),
    [
        ("robot.drivetrain.resistance=0", "resistance", "greater than 0"),
        ("robot.drivetrain.motor_constant=-0.004", "motor_constant", "greater than 0"),
        ("robot.drivetrain.gear_ratio=0", "gear_ratio", "greater than 0"),
        ("robot.drivetrain.gearbox_efficiency=1.5", "gearbox_efficiency", "less than or equal"),
    ],
)
def test_a_non_positive_motor_constant_is_one_located_line(
    tmp_path: Path, override: str, field: str, message: str
) -> None:
    [line] = _errors(tmp_path, "robot.drivetrain.kind=dc_motor", override)
    assert line.startswith(f"robot.drivetrain.{field} (--set):") and message in line


def test_a_dc_motor_key_on_a_servo_is_named_as_such(tmp_path: Path) -> None:
    [line] = _errors(tmp_path, "robot.drivetrain.resistance=3")
    assert "unknown key 'resistance'; it is an option of dc_motor, not of servo" in line


def test_a_negative_min_speed_is_refused(tmp_path: Path) -> None:
    [line] = _errors(tmp_path, "constraints.min_speed=-0.01")
    assert line.startswith("constraints.min_speed (--set):") and "greater than or equal" in line


def test_per_side_coupling_refuses_gait_genes_that_need_independent_hips(tmp_path: Path) -> None:
    gait = (
        "design_space.gait={frequency: {min: 0.3, max: 1}, "
        "duty_factor: {min: 0.3, max: 0.7}, stance_sweep: {min: 0.5, max: 1.5}}"
    )
    lines = _errors(tmp_path, "robot.drivetrain.kind=dc_motor", gait)
    assert [line.split(" (")[0] for line in lines] == [
        "design_space.gait.duty_factor",
        "design_space.gait.stance_sweep",
    ]
    assert all("needs independent hips" in line for line in lines)
    per_leg = CliRunner().invoke(
        app,
        [
            "validate",
            str(ROOT / "examples" / "codesign-rough.yaml"),
            "--set",
            "robot.drivetrain={kind: dc_motor, coupling: per_leg}",
            "--set",
            gait,
        ],
    )
    assert per_leg.exit_code == 0, per_leg.stderr


def test_a_servo_torque_condition_on_dc_motors_is_refused(tmp_path: Path) -> None:
    # the servo's torque limit does not exist on a dc_motor: the draw would do nothing
    drive = "robot.drivetrain={kind: dc_motor, coupling: per_leg}"  # codesign's gait allows it
    [line] = _errors(tmp_path, drive, "conditions.robot.torque_scale={min: 0.9, max: 1.1}")
    assert line.startswith("conditions.robot.torque_scale (--set):")
    assert "which robot.drivetrain dc_motor does not have" in line


def test_split_joints_add_no_volume_to_the_satisfiability_check() -> None:
    from roachevo.spec.model import leg_volume_ratio

    extend = load_spec(ROOT / "examples" / "flat-straight.yaml").spec
    split = load_spec(
        ROOT / "examples" / "flat-straight.yaml", overrides=["robot.joint_placement=split"]
    ).spec
    assert leg_volume_ratio(split, 1e-6, 3) == leg_volume_ratio(split, 1e-6, 0)
    assert leg_volume_ratio(extend, 1e-6, 3) > leg_volume_ratio(extend, 1e-6, 0)
    assert leg_volume_ratio(extend, 1e-6, 0) == leg_volume_ratio(split, 1e-6, 0)
