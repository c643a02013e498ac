"""Volumes of the leg-tip primitives and of a whole leg (pure math, SI units).

Conventions (shared by the spec's feasibility checks, the constraints and the simulator):
``height`` is the tip's extent along the leg, ``width`` its cross-section.

- cube: a box ``height x width x width``;
- cylinder: axis along the leg, length ``height``, diameter ``width``;
- sphere: diameter ``height`` (== ``width``).
"""

from __future__ import annotations

import math


def tip_volume(primitive: str, height: float, width: float) -> float:
    """Volume of a tip primitive [m^3] from its height and width [m]."""
    if primitive == "cube":
        return height * width * width
    if primitive == "cylinder":
        return math.pi * width * width * height / 4.0
    if primitive == "sphere":
        return math.pi * height**3 / 6.0
    raise ValueError(f"unknown primitive {primitive!r}")


def spoke_volume(length: float, radius: float) -> float:
    """Volume of a leg spoke modelled as a cylinder of ``radius`` and ``length`` [m^3]."""
    return math.pi * radius * radius * length


def body_volume(length: float, width: float, height: float) -> float:
    """Volume of the box body [m^3]."""
    return length * width * height
