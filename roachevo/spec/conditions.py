"""The ``conditions`` section: what varies from episode to episode, and the ``metrics`` section.

Every entry of ``conditions`` is one of

* a fixed number (``friction: 0.7``): the same value in every episode;
* a uniform range (``friction: {min: 0.6, max: 1.0}``): drawn per episode;
* a list to choose from (``seed: [1, 2, 3]``): one element drawn per episode, uniformly.

An entry left out (``null``) keeps the nominal value of the rest of the spec. Without a
``conditions`` section nothing varies and every episode of a design is the same episode. The
draws themselves live in :mod:`roachevo.sim.conditions`; here are only their shapes and bounds.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import Discriminator, Field, Tag, ValidationInfo, field_validator, model_validator

from roachevo.spec.base import SpecModel


class UniformRange(SpecModel):
    """A uniform draw from ``[min, max]`` per episode, in the field's unit."""

    min: float = Field(description="Lower bound (inclusive).")
    max: float = Field(description="Upper bound (inclusive).")

    @model_validator(mode="after")
    def _ordered(self) -> UniformRange:
        if self.min > self.max:
            raise ValueError(f"min ({self.min:g}) must be <= max ({self.max:g})")
        return self


class IntUniformRange(SpecModel):
    """A uniform draw of an integer from ``[min, max]`` per episode."""

    min: Annotated[int, Field(ge=0, le=2**32 - 1)] = Field(description="Lowest (inclusive).")
    max: Annotated[int, Field(ge=0, le=2**32 - 1)] = Field(description="Highest (inclusive).")

    @model_validator(mode="after")
    def _ordered(self) -> IntUniformRange:
        if self.min > self.max:
            raise ValueError(f"min ({self.min}) must be <= max ({self.max})")
        return self


def _shape(value: Any) -> str:
    if isinstance(value, (dict, UniformRange, IntUniformRange)):
        return "range"
    if isinstance(value, (list, tuple)):
        return "choices"
    return "value"


_SHAPE_ERROR = {
    "custom_error_type": "condition",
    "custom_error_message": "expected a number, a {min, max} range or a list of numbers",
}
Varying = Annotated[
    Annotated[float, Tag("value")]
    | Annotated[UniformRange, Tag("range")]
    | Annotated[list[float], Field(min_length=1, max_length=10_000), Tag("choices")],
    Discriminator(_shape, **_SHAPE_ERROR),
]
SeedInt = Annotated[int, Field(ge=0, le=2**32 - 1)]
VaryingSeed = Annotated[
    Annotated[SeedInt, Tag("value")]
    | Annotated[IntUniformRange, Tag("range")]
    | Annotated[list[SeedInt], Field(min_length=1, max_length=10_000), Tag("choices")],
    Discriminator(_shape, **_SHAPE_ERROR),
]
AnyVarying = float | int | UniformRange | IntUniformRange | list[float] | list[int]


def bounds(entry: AnyVarying) -> tuple[float, float]:
    """Smallest and largest value an entry can take."""
    if isinstance(entry, (UniformRange, IntUniformRange)):
        return float(entry.min), float(entry.max)
    if isinstance(entry, list):
        return float(min(entry)), float(max(entry))
    return float(entry), float(entry)


def varies(entry: AnyVarying | None) -> bool:
    """Whether an entry can take more than one value."""
    if entry is None:
        return False
    lo, hi = bounds(entry)
    return hi > lo


# field name -> (lowest allowed, lowest is exclusive, highest allowed, unit)
_LIMITS: dict[str, tuple[float, bool, float, str]] = {
    "amplitude": (0.0, True, 0.2, "m"),
    "wavelength": (0.02, True, 10.0, "m"),
    "friction": (0.0, True, 5.0, "-"),
    "position_noise": (0.0, False, 0.5, "m"),
    "heading_noise": (0.0, False, math.pi, "rad"),
    "gait_phase": (-2 * math.pi, False, 2 * math.pi, "rad"),
    "payload": (0.0, False, 10.0, "kg"),
    "torque_scale": (0.0, True, 10.0, "-"),
    "line_noise": (0.0, False, 0.5, "m"),
    "correlation_length": (0.005, False, 0.5, "m"),
    "step_height": (0.0, True, 0.1, "m"),
    "slope": (-30.0, False, 30.0, "deg"),
}


class _Section(SpecModel):
    """A group of condition entries, each checked against its physical limits."""

    @field_validator("*")
    @classmethod
    def _within_limits(cls, entry: Any, info: ValidationInfo) -> Any:
        limits = _LIMITS.get(info.field_name or "")
        if entry is None or limits is None:
            return entry
        lo, open_lo, hi, unit = limits
        low, high = bounds(entry)
        if (low <= lo if open_lo else low < lo) or high > hi:
            sign = ">" if open_lo else ">="
            span = "" if low == high else f" (values from {low:g} to {high:g})"
            raise ValueError(f"must be {sign} {lo:g} and <= {hi:g} {unit}{span}")
        return entry


class TerrainConditions(_Section):
    """The ground: a map per episode (hills, rough), its shape, steps, slope and friction.

    An entry that does not apply to ``terrain.kind`` is refused (``TERRAIN_CONDITION_KINDS``).
    """

    seed: VaryingSeed | None = Field(
        None,
        description="Seed of the map (hills, rough only): each episode meets other ground.",
    )
    amplitude: Varying | None = Field(
        None, description="Peak height of the hills or bumps (hills, rough only) [m]."
    )
    wavelength: Varying | None = Field(
        None, description="Distance between hill crests (hills only) [m]."
    )
    friction: Varying | None = Field(None, description="Ground sliding friction [-].")
    correlation_length: Varying | None = Field(
        None, description="Bump size: correlation length of the rough map (rough only) [m]."
    )
    step_height: Varying | None = Field(
        None, description="Height of the bars, or rise of the stairs (steps only) [m]."
    )
    slope: Varying | None = Field(
        None, description="Incline, positive = uphill along +x (slope only) [deg]."
    )


# terrain condition -> the terrain kinds it applies to (others refuse it)
TERRAIN_CONDITION_KINDS: dict[str, tuple[str, ...]] = {
    "seed": ("hills", "rough"),
    "amplitude": ("hills", "rough"),
    "wavelength": ("hills",),
    "correlation_length": ("rough",),
    "step_height": ("steps",),
    "slope": ("slope",),
}


class StartConditions(_Section):
    """Where and how the robot starts."""

    position_noise: Varying | None = Field(
        None, description="Std of the Gaussian start offset on x and y [m]."
    )
    heading_noise: Varying | None = Field(
        None, description="Std of the Gaussian start heading offset [rad]."
    )
    gait_phase: Varying | None = Field(
        None, description="Phase offset of the gait at the start, both sides [rad]."
    )


class RobotConditions(_Section):
    """The robot's load and motors."""

    payload: Varying | None = Field(
        None, description="Payload mass at the body's centre [kg] (OpenRoACH carries 0.2 kg)."
    )
    torque_scale: Varying | None = Field(
        None, description="Multiplier of the hip motors' torque limit [-]."
    )


class SensingConditions(_Section):
    """The line sensor (``controller: line_sensor`` only)."""

    line_noise: Varying | None = Field(
        None, description="Std of the sensed line offset [m]; replaces controller.noise."
    )


class Conditions(SpecModel):
    """What varies between episodes; every draw comes from the episode's seed."""

    terrain: TerrainConditions = Field(default_factory=TerrainConditions, description="Ground.")
    start: StartConditions = Field(default_factory=StartConditions, description="Start pose.")
    robot: RobotConditions = Field(default_factory=RobotConditions, description="Load, motors.")
    sensing: SensingConditions = Field(
        default_factory=SensingConditions, description="Line sensor."
    )

    def entries(self) -> list[tuple[str, str, AnyVarying]]:
        """Every set entry as ``(section, name, entry)``, in a fixed order (the draw order)."""
        out = []
        for section in ("terrain", "start", "robot", "sensing"):
            part = getattr(self, section)
            for name in type(part).model_fields:
                entry = getattr(part, name)
                if entry is not None:
                    out.append((section, name, entry))
        return out

    @property
    def vary(self) -> bool:
        """Whether an episode can differ from another: an entry that takes several values, or
        a noise whose standard deviation is not 0 (drawn afresh in every episode)."""
        if any(varies(entry) for _, _, entry in self.entries()):
            return True
        noises = (self.start.position_noise, self.start.heading_noise, self.sensing.line_noise)
        return any(entry is not None and bounds(entry)[1] > 0.0 for entry in noises)


class MetricsSpec(SpecModel):
    """How the metrics are measured (docs/metrics.md)."""

    position: Literal["com", "torso"] = Field(
        "com",
        description=(
            "Point whose y and z enter Eq. 3.1 and whose projection gives the distance: 'com' = "
            "the whole robot's centre of mass (the report's definition), 'torso' = the body's "
            "origin (roachevo 0.1)."
        ),
    )
