"""Steering controllers on a kinematic unicycle: they bring the robot onto the path."""

from __future__ import annotations

import math

import pytest

from roachevo.sim.controllers import LineSensor, PurePursuit, wrap_angle
from roachevo.sim.paths import ArcPath, SCurvePath, StraightPath

SPEED = 0.2  # m/s, forward speed of the unicycle
TURN = 4.0  # rad/s of yaw rate per unit of steering command
DT = 0.003


def drive(controller, start=(0.0, 0.0, 0.0), steps=1500, seed=0):
    """Unicycle: yaw rate = TURN * u; returns the poses and the commands."""
    controller.reset(seed)
    x, y, yaw = start
    poses, commands = [], []
    for _ in range(steps):
        u = controller.steer(x, y, yaw)
        commands.append(u)
        yaw += TURN * u * DT
        x += SPEED * math.cos(yaw) * DT
        y += SPEED * math.sin(yaw) * DT
        poses.append((x, y, yaw))
    return poses, commands


def lateral_errors(path, poses):
    return [abs(path.project(x, y, None).lateral) for x, y, _ in poses]


def make(kind, path, **kw):
    if kind == "pure_pursuit":
        return PurePursuit(path, lookahead=0.08, gain=1.5, max_steer=kw.get("max_steer", 0.6))
    return LineSensor(
        path, 0.06, 0.08, kw.get("noise", 0.0), gain=12.0, max_steer=kw.get("max_steer", 0.6)
    )


@pytest.mark.parametrize("kind", ["pure_pursuit", "line_sensor"])
def test_converges_to_a_straight_path_from_an_offset(kind: str) -> None:
    path = StraightPath(length=2.0)
    poses, _ = drive(make(kind, path), start=(0.0, 0.02, 0.3))
    errors = lateral_errors(path, poses)
    assert errors[-1] < 0.003
    assert max(errors[-300:]) < 0.005


@pytest.mark.parametrize("kind", ["pure_pursuit", "line_sensor"])
@pytest.mark.parametrize("angle", [90.0, -90.0])
def test_follows_arcs_both_ways(kind: str, angle: float) -> None:
    path = ArcPath(radius=0.5, angle_deg=angle)
    poses, commands = drive(make(kind, path), steps=1200)
    assert max(lateral_errors(path, poses)) < 0.02
    # it turned the right way: the mean command has the sign of the arc
    assert math.copysign(1.0, sum(commands)) == math.copysign(1.0, angle)


def test_follows_an_s_curve() -> None:
    path = SCurvePath(amplitude=0.1, wavelength=1.0, length=1.5)
    for kind in ("pure_pursuit", "line_sensor"):
        poses, _ = drive(make(kind, path), steps=2000)
        assert max(lateral_errors(path, poses)) < 0.03, kind


@pytest.mark.parametrize("kind", ["pure_pursuit", "line_sensor"])
def test_commands_saturate(kind: str) -> None:
    path = StraightPath(length=2.0)
    controller = make(kind, path, max_steer=0.25)
    controller.reset(0)
    for yaw in (-1.0, -0.2, 0.0, 0.2, 1.0):
        for y in (-0.03, 0.0, 0.03):
            assert abs(controller.steer(0.0, y, yaw)) <= 0.25


def test_line_sensor_sees_only_its_window() -> None:
    path = StraightPath(length=2.0)
    sensor = LineSensor(path, window_ahead=0.06, window_width=0.08, noise=0.0, gain=1, max_steer=1)
    sensor.reset(0)
    assert sensor.sense(0.0, 0.0, 0.0) == pytest.approx(0.0)
    assert sensor.sense(0.0, -0.02, 0.0) == pytest.approx(0.02)  # line 2 cm to the left
    assert sensor.sense(0.0, 0.05, 0.0) is None  # outside the 4 cm half-width
    # once lost, it turns towards the side where it last saw the line
    sensor.reset(0)
    sensor.steer(0.0, -0.03, 0.0)
    assert sensor.steer(0.0, -0.2, 0.0) == 1.0


def test_line_sensor_noise_is_seeded() -> None:
    path = StraightPath(length=2.0)
    a = drive(make("line_sensor", path, noise=0.005), steps=300, seed=4)[1]
    b = drive(make("line_sensor", path, noise=0.005), steps=300, seed=4)[1]
    c = drive(make("line_sensor", path, noise=0.005), steps=300, seed=5)[1]
    assert a == b != c


def test_wrap_angle() -> None:
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(-0.5) == pytest.approx(-0.5)
