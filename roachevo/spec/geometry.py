"""Volumes of the leg-tip primitives and of a whole leg (pure math, SI units).

Conventions (shared by the spec's feasibility checks, the constraints and the simulator):
``height`` is the tip's extent along the leg, ``width`` its cross-section.

- cube: a box ``height x width x width``;
- cylinder: axis along the leg, length ``height``, diameter ``width``;
- sphere: diameter ``height`` (== ``width``);
- capsule: axis along the leg, overall length ``height`` (caps included), diameter ``width``
  (``width <= height``);
- ellipsoid: semi-axes ``height / 2`` along the leg and ``width / 2`` across it.

A leg's structure is a straight ``spoke`` (a cylinder of the leg radius) or a ``c_leg``: a
circular arc of radius ``R`` and angle ``phi`` swept by a sphere of diameter ``thickness``,
like the C-shaped legs of RHex and OpenRoACH.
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
    if primitive == "capsule":
        w = min(width, height)
        return math.pi * w * w * (height - w) / 4.0 + math.pi * w**3 / 6.0
    if primitive == "ellipsoid":
        return math.pi * height * width * width / 6.0
    raise ValueError(f"unknown primitive {primitive!r}")


def spoke_volume(length: float, radius: float) -> float:
    """Volume of a leg spoke modelled as a cylinder of ``radius`` and ``length`` [m^3]."""
    return math.pi * radius * radius * length


def c_leg_volume(arc_radius: float, arc_angle: float, thickness: float) -> float:
    """Volume of a C-leg [m^3]: a torus sector (Pappus: ``pi r^2 R phi``, tube radius
    ``r = thickness / 2``) closed by two hemispherical end caps (``4/3 pi r^3``). Exact for
    ``r < R`` (the tube does not overlap itself), which the design space enforces."""
    r = thickness / 2.0
    return math.pi * r * r * arc_radius * arc_angle + 4.0 / 3.0 * math.pi * r**3


def c_leg_chord(arc_radius: float, arc_angle: float) -> float:
    """Straight distance from a C-leg's hip end to its far end [m]: ``2 R sin(phi / 2)``."""
    return 2.0 * arc_radius * math.sin(arc_angle / 2.0)


def body_volume(length: float, width: float, height: float) -> float:
    """Volume of the box body [m^3]."""
    return length * width * height
