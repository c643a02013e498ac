"""A whole design as a user writes it (``--design FILE``, ``roachevo export``'s design.yaml).

The report's six tip fields (:class:`~roachevo.spec.robot.TipSpec`) describe the front legs;
a co-designed robot adds the leg's structure, the middle and rear pairs and the gait. Field
names are the :class:`roachevo.design.record.Design` record's, SI units throughout.
"""

from __future__ import annotations

import math
from typing import Annotated

from pydantic import Field

from roachevo.spec.base import LegShape, Positive
from roachevo.spec.robot import TipSpec


class LegFile(TipSpec):
    """One leg pair: its tip, and the structure that carries it."""

    spoke_length: Positive | None = Field(
        None, description="Hip to tip of a straight spoke [m]; null = the robot's leg length."
    )
    shape: LegShape = Field("spoke", description="'spoke' (straight) or 'c_leg' (an arc).")
    arc_radius: Positive = Field(0.025, description="Radius of a C-leg's arc [m].")
    arc_angle: Annotated[float, Field(gt=0, le=2 * math.pi)] = Field(
        2.0, description="Angle a C-leg's arc turns through [rad]."
    )
    thickness: Positive = Field(0.004, description="Diameter of a C-leg's section [m].")


class DesignFile(LegFile):
    """A design: the front legs (the fields above), optional middle / rear legs and gait."""

    middle: LegFile | None = Field(None, description="The middle pair; null = standard legs.")
    rear: LegFile | None = Field(None, description="The rear pair; null = standard legs.")
    gait_frequency: Annotated[float, Field(gt=0, le=8)] | None = Field(
        None, description="Leg revolutions per second [Hz]; null = the robot's."
    )
    duty: Annotated[float, Field(ge=0.1, le=0.9)] | None = Field(
        None, description="Fraction of a revolution in stance [-]; null = the robot's."
    )
    stance_sweep: Annotated[float, Field(gt=0, lt=2 * math.pi)] | None = Field(
        None, description="Angle swept in stance [rad]; null = the robot's."
    )
    steer_gain: Annotated[float, Field(ge=0, le=1)] | None = Field(
        None, description="Left/right phase-rate gain of steering [-]; null = the robot's."
    )
