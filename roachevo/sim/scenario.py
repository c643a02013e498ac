"""Build the simulation's plain parameter objects from a validated spec."""

from __future__ import annotations

from roachevo.design.genome import design_from_tip
from roachevo.sim.arenas import TerrainParams
from roachevo.sim.controllers import Controller, LineSensor, PurePursuit
from roachevo.sim.paths import ArcPath, Path, SCurvePath, StraightPath, WaypointPath
from roachevo.sim.walker import RobotParams
from roachevo.spec import world
from roachevo.spec.model import Spec


def path_from_spec(path: world.Path) -> Path:
    """The path geometry of a spec's ``path`` section."""
    if isinstance(path, world.StraightPath):
        return StraightPath(length=path.length, heading_deg=path.heading)
    if isinstance(path, world.ArcPath):
        return ArcPath(radius=path.radius, angle_deg=path.angle)
    if isinstance(path, world.SCurvePath):
        return SCurvePath(amplitude=path.amplitude, wavelength=path.wavelength, length=path.length)
    return WaypointPath(points=path.points, smoothing=path.smoothing)


def terrain_from_spec(terrain: world.Terrain) -> TerrainParams:
    """The arena parameters of a spec's ``terrain`` section."""
    if isinstance(terrain, world.HillsTerrain):
        return TerrainParams(
            kind="hills",
            amplitude=terrain.amplitude,
            wavelength=terrain.wavelength,
            size=terrain.size,
            seed=terrain.seed,
            friction=terrain.friction,
        )
    if isinstance(terrain, world.RoughTerrain):
        return TerrainParams(
            kind="rough",
            amplitude=terrain.amplitude,
            correlation_length=terrain.correlation_length,
            resolution=terrain.resolution,
            size=terrain.size,
            seed=terrain.seed,
            friction=terrain.friction,
        )
    if isinstance(terrain, world.StepsTerrain):
        return TerrainParams(
            kind="steps",
            step_height=terrain.height,
            step_spacing=terrain.spacing,
            step_depth=terrain.depth,
            step_start=terrain.start,
            step_profile=terrain.profile,
            size=terrain.size,
            friction=terrain.friction,
        )
    if isinstance(terrain, world.SlopeTerrain):
        return TerrainParams(kind="slope", slope=terrain.angle, friction=terrain.friction)
    return TerrainParams(kind="flat", friction=terrain.friction)


def robot_from_spec(spec: Spec) -> RobotParams:
    """The walker parameters of a spec's ``robot`` section (tip friction = terrain's)."""
    r = spec.robot
    return RobotParams(
        body_length=r.body.length,
        body_width=r.body.width,
        body_height=r.body.height,
        body_mass=r.body.mass,
        leg_length=r.leg.length,
        leg_radius=r.leg.radius,
        leg_mass=r.leg.mass,
        joint_spacing=r.leg.joint_spacing,
        standard_tip=design_from_tip(r.standard_tip),
        gait_frequency=r.gait_frequency,
        max_torque=r.max_torque,
        friction=spec.terrain.friction,
        redesigned_legs=tuple(r.redesigned_legs),
    )


def controller_from_spec(controller: world.Controller, path: Path) -> Controller:
    """The steering controller of a spec's ``controller`` section, following ``path``."""
    if isinstance(controller, world.PurePursuit):
        return PurePursuit(path, controller.lookahead, controller.gain, controller.max_steer)
    return LineSensor(
        path,
        controller.window_ahead,
        controller.window_width,
        controller.noise,
        controller.gain,
        controller.max_steer,
    )
