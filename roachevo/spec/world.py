"""The ``terrain``, ``path``, ``episode`` and ``controller`` sections: the scenario."""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, field_validator, model_validator

from roachevo.spec.base import NonNegative, Seed, SpecModel

Friction = Annotated[float, Field(gt=0, le=5)]
MAX_ROUGH_AMPLITUDE = 0.05  # m
MIN_CORRELATION_LENGTH, MAX_CORRELATION_LENGTH = 0.005, 0.5  # m
MAX_STEP_HEIGHT = 0.1  # m
MAX_SLOPE = 30.0  # deg


class FlatTerrain(SpecModel):
    """A flat plane."""

    kind: Literal["flat"] = Field("flat", description="Terrain kind.")
    friction: Friction = Field(0.8, description="Sliding friction coefficient [-].")


class HillsTerrain(SpecModel):
    """A heightfield of smooth random hills, generated from its own seed."""

    kind: Literal["hills"] = Field("hills", description="Terrain kind.")
    amplitude: Annotated[float, Field(gt=0, le=0.2)] = Field(
        0.01, description="Peak height of the hills above the mean level [m]."
    )
    wavelength: Annotated[float, Field(gt=0.02, le=10)] = Field(
        0.3, description="Typical distance between neighbouring hill crests [m]."
    )
    size: Annotated[float, Field(gt=0.2, le=50)] = Field(
        4.0, description="Side length of the square heightfield, centred on the start [m]."
    )
    seed: Seed = Field(0, description="Seed of the hill pattern, independent of the run seed.")
    friction: Friction = Field(0.8, description="Sliding friction coefficient [-].")


class RoughTerrain(SpecModel):
    """A rough heightfield at leg scale: a Gaussian random field with a Gaussian
    autocorrelation ``exp(-r^2 / correlation_length^2)``, generated from its own seed."""

    kind: Literal["rough"] = Field("rough", description="Terrain kind.")
    amplitude: Annotated[float, Field(gt=0, le=MAX_ROUGH_AMPLITUDE)] = Field(
        0.006, description="Peak |height| of the bumps above the mean level [m]."
    )
    correlation_length: Annotated[
        float, Field(ge=MIN_CORRELATION_LENGTH, le=MAX_CORRELATION_LENGTH)
    ] = Field(
        0.03,
        description="Distance at which the heights' correlation falls to 1/e: bump size [m].",
    )
    resolution: Annotated[float, Field(ge=0.001, le=0.05)] = Field(
        0.01, description="Grid spacing of the heightfield; <= correlation_length / 2 [m]."
    )
    size: Annotated[float, Field(gt=0.2, le=20)] = Field(
        3.0, description="Side length of the square heightfield, centred on the start [m]."
    )
    seed: Seed = Field(0, description="Seed of the map, independent of the run seed.")
    friction: Friction = Field(0.8, description="Sliding friction coefficient [-].")

    @model_validator(mode="after")
    def _resolved(self) -> RoughTerrain:
        if self.resolution > self.correlation_length / 2:
            raise ValueError(
                f"resolution {self.resolution:g} m is too coarse for correlation_length "
                f"{self.correlation_length:g} m: needs <= correlation_length / 2"
            )
        if self.size / self.resolution > 2000:
            raise ValueError(
                f"size / resolution = {self.size / self.resolution:g} grid cells per side; "
                "at most 2000"
            )
        return self


class StepsTerrain(SpecModel):
    """Bars (up and down) or stairs (up at every step) across the path's +x direction, built
    as box geoms with sharp edges on a flat floor."""

    kind: Literal["steps"] = Field("steps", description="Terrain kind.")
    height: Annotated[float, Field(gt=0, le=MAX_STEP_HEIGHT)] = Field(
        0.01, description="Height of a bar, or rise of each stair [m]."
    )
    spacing: Annotated[float, Field(gt=0.005, le=5)] = Field(
        0.15, description="Distance between the starts of neighbouring bars or stairs along +x [m]."
    )
    depth: Annotated[float, Field(gt=0.001, le=5)] = Field(
        0.05, description="Length of each bar along x (bars only) [m]."
    )
    start: Annotated[float, Field(ge=0.1, le=10)] = Field(
        0.15, description="x where the first bar or stair begins, beyond the start area [m]."
    )
    profile: Literal["bars", "stairs"] = Field(
        "bars", description="'bars' go up and down; 'stairs' climb by height at each step."
    )
    size: Annotated[float, Field(gt=0.2, le=50)] = Field(
        4.0, description="Side length of the square arena the steps span, centred on the start [m]."
    )
    friction: Friction = Field(0.8, description="Sliding friction coefficient [-].")

    @model_validator(mode="after")
    def _fits(self) -> StepsTerrain:
        if self.profile == "bars" and self.depth >= self.spacing:
            raise ValueError(
                f"depth {self.depth:g} m must be < spacing {self.spacing:g} m, or the bars merge"
            )
        if self.start >= self.size / 2:
            raise ValueError(
                f"start {self.start:g} m lies beyond the arena's edge (size / 2 = "
                f"{self.size / 2:g} m)"
            )
        return self


class SlopeTerrain(SpecModel):
    """An incline: the floor rises at ``angle`` degrees along +x (gravity tilted over a plane,
    so metrics are measured in the incline's frame)."""

    kind: Literal["slope"] = Field("slope", description="Terrain kind.")
    angle: Annotated[float, Field(ge=-MAX_SLOPE, le=MAX_SLOPE)] = Field(
        10.0, description="Incline, positive = uphill along +x, negative = downhill [deg]."
    )
    friction: Friction = Field(0.8, description="Sliding friction coefficient [-].")


Terrain = Annotated[
    FlatTerrain | HillsTerrain | RoughTerrain | StepsTerrain | SlopeTerrain,
    Field(discriminator="kind"),
]


class StraightPath(SpecModel):
    """A straight line from the start."""

    kind: Literal["straight"] = Field("straight", description="Path kind.")
    length: Annotated[float, Field(gt=0, le=100)] = Field(1.0, description="Path length [m].")
    heading: Annotated[float, Field(ge=-180, le=180)] = Field(
        0.0, description="Direction of the line, counter-clockwise from +x [deg]."
    )


class ArcPath(SpecModel):
    """A circular arc; a positive angle turns left, a negative one right."""

    kind: Literal["arc"] = Field("arc", description="Path kind.")
    radius: Annotated[float, Field(gt=0.05, le=100)] = Field(0.5, description="Arc radius [m].")
    angle: Annotated[float, Field(ge=-360, le=360)] = Field(
        90.0, description="Turned angle, positive = left (counter-clockwise) [deg]."
    )

    @field_validator("angle")
    @classmethod
    def _nonzero(cls, angle: float) -> float:
        if angle == 0:
            raise ValueError("an arc needs a non-zero angle; use kind: straight for a line")
        return angle


class SCurvePath(SpecModel):
    """A sine wave ``y = amplitude * sin(2 pi x / wavelength)`` of a given arc length."""

    kind: Literal["s_curve"] = Field("s_curve", description="Path kind.")
    amplitude: Annotated[float, Field(gt=0, le=10)] = Field(
        0.1, description="Lateral amplitude of the wave [m]."
    )
    wavelength: Annotated[float, Field(gt=0.05, le=100)] = Field(
        1.0, description="Wavelength of the wave along x [m]."
    )
    length: Annotated[float, Field(gt=0, le=100)] = Field(
        1.5, description="Arc length of the path [m]."
    )


Point = Annotated[list[float], Field(min_length=2, max_length=2)]


class WaypointsPath(SpecModel):
    """A smoothed curve through ``(x, y)`` waypoints, translated to start at the origin."""

    kind: Literal["waypoints"] = Field("waypoints", description="Path kind.")
    points: Annotated[list[Point], Field(min_length=2, max_length=10_000)] = Field(
        description="Waypoints as [x, y] pairs [m]."
    )
    smoothing: Annotated[float, Field(ge=0, le=1)] = Field(
        0.5, description="0 = straight segments, 1 = smoothest curve [-]."
    )

    @field_validator("points")
    @classmethod
    def _distinct(cls, points: list[list[float]]) -> list[list[float]]:
        for i in range(1, len(points)):
            if math.dist(points[i - 1], points[i]) < 1e-9:
                raise ValueError(f"waypoints {i - 1} and {i} coincide")
        return points


Path = Annotated[StraightPath | ArcPath | SCurvePath | WaypointsPath, Field(discriminator="kind")]


class EpisodeSpec(SpecModel):
    """Length and time step of one evaluation episode (report: 800 steps of 3 ms)."""

    steps: Annotated[int, Field(ge=1, le=1_000_000)] = Field(
        800, description="Control steps per episode [-]."
    )
    control_timestep: Annotated[float, Field(gt=0, le=0.1)] = Field(
        0.003, description="Duration of one control step [s]."
    )
    substeps: Annotated[int, Field(ge=1, le=100)] = Field(
        3, description="Physics steps per control step; physics step = control_timestep/substeps."
    )

    @property
    def duration(self) -> float:
        """Simulated time of one episode [s]."""
        return self.steps * self.control_timestep


class PurePursuit(SpecModel):
    """Steer towards a look-ahead point on the path (full knowledge of the path)."""

    kind: Literal["pure_pursuit"] = Field("pure_pursuit", description="Controller kind.")
    lookahead: Annotated[float, Field(gt=0, le=2)] = Field(
        0.05, description="Distance along the path to the aimed-at point [m]."
    )
    gain: NonNegative = Field(
        3.0, description="Steering command per radian of heading error [1/rad]."
    )
    max_steer: Annotated[float, Field(ge=0, le=1)] = Field(
        1.0, description="Saturation of the steering command [-]; 1 = the gait's full turn."
    )


class LineSensor(SpecModel):
    """Emulates the report's vision line follower: sees the painted line only in a window."""

    kind: Literal["line_sensor"] = Field("line_sensor", description="Controller kind.")
    window_ahead: Annotated[float, Field(gt=0, le=1)] = Field(
        0.06, description="Distance of the sensing window's centre ahead of the body centre [m]."
    )
    window_width: Annotated[float, Field(gt=0, le=2)] = Field(
        0.08, description="Width of the sensing window across the body [m]."
    )
    noise: NonNegative = Field(
        0.0, le=0.5, description="Standard deviation of the sensed line offset [m]."
    )
    gain: NonNegative = Field(
        25.0, description="Steering command per metre of sensed line offset [1/m]."
    )
    max_steer: Annotated[float, Field(ge=0, le=1)] = Field(
        1.0, description="Saturation of the steering command [-]; 1 = the gait's full turn."
    )


Controller = Annotated[PurePursuit | LineSensor, Field(discriminator="kind")]
