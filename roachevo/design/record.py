"""The design record: the leg-tip design vector in SI units, as users see it.

A :class:`Design` describes the tip of each redesigned leg (thesis section 3.3): its primitive
shape, size, mass, the stiffness of its compliant hinge(s) and the number of such hinges.
It is a plain frozen dataclass; the YAML spec models are adapted to it elsewhere.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields
from typing import Any, get_args

from roachevo.spec.base import LegShape, Primitive
from roachevo.spec.geometry import tip_volume

PRIMITIVES: tuple[str, ...] = get_args(Primitive)
LEG_SHAPES: tuple[str, ...] = get_args(LegShape)
MAX_JOINTS = 3
GROUPS: tuple[str, ...] = ("front", "middle", "rear")  # leg pairs, each left-right symmetric


def coerce_numbers(obj: Any) -> None:
    """Turn a frozen dataclass's ``float``/``int`` fields into plain Python numbers, in place.

    numpy scalars (``np.float64(0.01)``) would otherwise leak their repr into MJCF text and
    JSON. Raises ``ValueError`` for a bool or a non-number, or a non-integral ``int`` field.
    """
    for f in fields(obj):
        value = getattr(obj, f.name)
        if f.type not in ("float", "int", "float | None"):
            continue
        if value is None and f.type == "float | None":
            continue
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ValueError(f"{f.name} must be a number, got {value!r}")
        if f.type == "int" and not isinstance(value, numbers.Integral):
            raise ValueError(f"{f.name} must be an int, got {value!r}")
        number = float(value)
        object.__setattr__(obj, f.name, int(number) if f.type == "int" else number)


def _positive_finite(name: str, value: float) -> None:
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")


@dataclass(frozen=True)
class LegDesign:
    """One redesigned leg (both legs of its pair identical), SI units.

    Attributes:
        primitive: tip shape: ``"cube"``, ``"cylinder"``, ``"sphere"``, ``"capsule"`` or
            ``"ellipsoid"`` (see :mod:`roachevo.spec.geometry`).
        height: extent of the tip along the leg (m).
        width: cross-section of the tip (cube side, cylinder/capsule/ellipsoid diameter);
            a sphere's equals its height and a capsule's is at most its height (m).
        mass: mass of the tip (kg).
        spring_constant: stiffness of each compliant hinge (N m/rad); no effect when
            ``joints == 0`` but still validated.
        joints: number of compliant hinges in the leg, 0 (rigid tip) to 3.
        spoke_length: hip axis to the tip's attachment of a straight spoke (m); ``None``
            keeps the robot's ``leg.length`` (and its fixed spoke mass).
        shape: ``"spoke"`` (straight) or ``"c_leg"`` (a circular arc, RHex-style).
        arc_radius: radius of a C-leg's arc (m).
        arc_angle: angle a C-leg's arc turns through (rad).
        thickness: diameter of a C-leg's section (m).
    """

    primitive: Primitive = "cylinder"
    height: float = 0.008
    width: float = 0.008
    mass: float = 0.002
    spring_constant: float = 0.05
    joints: int = 0
    spoke_length: float | None = None
    shape: LegShape = "spoke"
    arc_radius: float = 0.025
    arc_angle: float = 2.0
    thickness: float = 0.004

    def __post_init__(self) -> None:
        coerce_numbers(self)
        if self.primitive not in PRIMITIVES:
            raise ValueError(f"primitive must be one of {PRIMITIVES}, got {self.primitive!r}")
        if self.shape not in LEG_SHAPES:
            raise ValueError(f"shape must be one of {LEG_SHAPES}, got {self.shape!r}")
        for name in ("height", "width", "mass", "spring_constant"):
            _positive_finite(name, getattr(self, name))
        for name in ("arc_radius", "arc_angle", "thickness"):
            _positive_finite(name, getattr(self, name))
        if self.spoke_length is not None:
            _positive_finite("spoke_length", self.spoke_length)
        if self.primitive == "sphere" and not math.isclose(
            self.height, self.width, rel_tol=1e-9, abs_tol=1e-12
        ):
            raise ValueError(
                f"a sphere needs height == width (its diameter), got {self.height} != {self.width}"
            )
        if self.primitive == "capsule" and self.width > self.height * (1.0 + 1e-9):
            raise ValueError(f"a capsule needs width <= height, got {self.width} > {self.height}")
        if not 0 <= self.joints <= MAX_JOINTS:
            raise ValueError(f"joints must be in 0..{MAX_JOINTS}, got {self.joints}")
        if self.arc_angle > 2.0 * math.pi or self.thickness >= 2.0 * self.arc_radius:
            raise ValueError("a C-leg needs arc_angle <= 2 pi and thickness < 2 arc_radius")

    @property
    def volume(self) -> float:
        """Tip volume in m^3 (see :func:`tip_volume`)."""
        return tip_volume(self.primitive, self.height, self.width)

    def leg(self) -> LegDesign:
        """This leg as a plain :class:`LegDesign` (drops a :class:`Design`'s extras)."""
        return LegDesign(**{f.name: getattr(self, f.name) for f in fields(LegDesign)})

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable dict: the six tip fields always, every other field only
        where it differs from its default (so a report-style design keeps its old form)."""
        out: dict[str, Any] = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in TIP_FIELDS or value != f.default:
                out[f.name] = value.to_dict() if isinstance(value, LegDesign) else value
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Any:
        """Inverse of :meth:`to_dict`; unknown keys raise ``ValueError``."""
        unknown = set(data) - set(cls.__dataclass_fields__)
        if unknown:
            raise ValueError(f"unknown {cls.__name__} fields: {sorted(unknown)}")
        values = dict(data)
        for group in ("middle", "rear"):
            if isinstance(values.get(group), dict):
                values[group] = LegDesign.from_dict(values[group])
        return cls(**values)


TIP_FIELDS = ("primitive", "height", "width", "mass", "spring_constant", "joints")
STRUCTURE_FIELDS = ("spoke_length", "shape", "arc_radius", "arc_angle", "thickness")
GAIT_FIELDS = ("gait_frequency", "duty", "stance_sweep", "steer_gain")  # Design's, None = robot's


@dataclass(frozen=True)
class Design(LegDesign):
    """A whole design: the front legs (this record's :class:`LegDesign` fields, the report's
    tip design vector), optional middle and rear legs, and optional gait values.

    Attributes (beyond :class:`LegDesign`'s, which describe the front pair):
        middle, rear: the middle / rear pair's legs, ``None`` = the robot's standard legs.
        gait_frequency: leg revolutions per second at zero steering (Hz); ``None`` = robot's.
        duty: fraction of a revolution in stance (-); ``None`` = robot's.
        stance_sweep: angle swept in stance (rad); ``None`` = robot's.
        steer_gain: steering gain k of the gait's phase rates (-); ``None`` = robot's.
    """

    middle: LegDesign | None = None
    rear: LegDesign | None = None
    gait_frequency: float | None = None
    duty: float | None = None
    stance_sweep: float | None = None
    steer_gain: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("gait_frequency", "stance_sweep"):
            value = getattr(self, name)
            if value is not None:
                _positive_finite(name, value)
        if self.duty is not None and not 0.0 < self.duty < 1.0:
            raise ValueError(f"duty must be in (0, 1), got {self.duty}")
        if self.steer_gain is not None and not 0.0 <= self.steer_gain <= 1.0:
            raise ValueError(f"steer_gain must be in [0, 1], got {self.steer_gain}")
        for group in ("middle", "rear"):
            value = getattr(self, group)
            if value is not None and not isinstance(value, LegDesign):
                raise ValueError(f"{group} must be a LegDesign or None")

    def group(self, name: str) -> LegDesign | None:
        """The legs of group ``front`` | ``middle`` | ``rear`` (``None``: standard legs)."""
        if name == "front":
            return self.leg()
        if name in ("middle", "rear"):
            leg: LegDesign | None = getattr(self, name)
            return leg
        raise ValueError(f"unknown leg group {name!r}; expected one of {GROUPS}")
