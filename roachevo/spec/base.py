"""Shared base of every spec model and small reusable field types.

Every section forbids unknown keys, rejects NaN and infinities, and is immutable once
validated: a validated :class:`~roachevo.spec.model.Spec` is the single source of truth of a run.
"""

from __future__ import annotations

import types
import typing
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Primitive = Literal["cube", "cylinder", "sphere", "capsule", "ellipsoid"]
PRIMITIVES: tuple[Primitive, ...] = ("cube", "cylinder", "sphere", "capsule", "ellipsoid")
REPORT_PRIMITIVES: tuple[Primitive, ...] = ("cube", "cylinder", "sphere")  # the default space
LegShape = Literal["spoke", "c_leg"]
LEG_SHAPES: tuple[LegShape, ...] = ("spoke", "c_leg")

LegName = Literal[
    "front_left", "front_right", "middle_left", "middle_right", "rear_left", "rear_right"
]
LEG_NAMES: tuple[LegName, ...] = typing.get_args(LegName)

Positive = Annotated[float, Field(gt=0)]
NonNegative = Annotated[float, Field(ge=0)]
Seed = Annotated[int, Field(ge=0, le=2**32 - 1)]


class SpecModel(BaseModel):
    """Base of every spec section: unknown keys forbidden, finite numbers, immutable."""

    model_config = ConfigDict(
        extra="forbid",
        allow_inf_nan=False,
        frozen=True,
        validate_default=True,
        use_attribute_docstrings=False,
    )


class Range(SpecModel):
    """A closed interval ``[min, max]`` of a continuous design gene, in the field's unit."""

    min: float = Field(description="Lower bound (inclusive), in the gene's unit.")
    max: float = Field(description="Upper bound (inclusive), in the gene's unit.")

    @model_validator(mode="after")
    def _ordered(self) -> Range:
        if self.min > self.max:
            raise ValueError(f"min ({self.min:g}) must be <= max ({self.max:g})")
        return self

    def contains(self, value: float) -> bool:
        """Whether ``value`` lies inside the closed interval."""
        return self.min <= value <= self.max


class PositiveRange(Range):
    """A ``[min, max]`` interval whose bounds must be strictly positive."""

    min: Positive = Field(description="Lower bound (inclusive, > 0), in the gene's unit.")
    max: Positive = Field(description="Upper bound (inclusive, > 0), in the gene's unit.")


class IntRange(SpecModel):
    """A closed interval ``[min, max]`` of integers."""

    min: Annotated[int, Field(ge=0, le=3)] = Field(0, description="Lowest value (inclusive).")
    max: Annotated[int, Field(ge=0, le=3)] = Field(3, description="Highest value (inclusive).")

    @model_validator(mode="after")
    def _ordered(self) -> IntRange:
        if self.min > self.max:
            raise ValueError(f"min ({self.min}) must be <= max ({self.max})")
        return self


def union_members(annotation: Any) -> list[Any]:
    """Flatten Annotated / Optional / Union into member annotations."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return union_members(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        return [m for arg in typing.get_args(annotation) for m in union_members(arg)]
    return [annotation]
