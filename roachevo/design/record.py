"""The design record: the leg-tip design vector in SI units, as users see it.

A :class:`Design` describes the tip of each redesigned leg (thesis section 3.3): its primitive
shape, size, mass, the stiffness of its compliant hinge(s) and the number of such hinges.
It is a plain frozen dataclass; the YAML spec models are adapted to it elsewhere.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, fields
from typing import Any, Literal, get_args

from roachevo.spec.geometry import tip_volume

Primitive = Literal["cube", "cylinder", "sphere"]
PRIMITIVES: tuple[str, ...] = get_args(Primitive)
MAX_JOINTS = 3


def coerce_numbers(obj: Any) -> None:
    """Turn a frozen dataclass's ``float``/``int`` fields into plain Python numbers, in place.

    numpy scalars (``np.float64(0.01)``) would otherwise leak their repr into MJCF text and
    JSON. Raises ``ValueError`` for a bool or a non-number, or a non-integral ``int`` field.
    """
    for f in fields(obj):
        value = getattr(obj, f.name)
        if f.type not in ("float", "int"):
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
class Design:
    """Tip design of each redesigned leg (both front legs identical), SI units.

    Attributes:
        primitive: tip shape, ``"cube"``, ``"cylinder"`` or ``"sphere"``.
        height: extent of the tip along the leg (m).
        width: cube: side of the square cross-section; cylinder: diameter; sphere: diameter
            (``height == width`` is enforced) (m).
        mass: mass of the tip (kg).
        spring_constant: stiffness of each compliant hinge (N m/rad); unused when
            ``joints == 0`` but still validated.
        joints: number of compliant hinges in the leg, 0 (rigid tip) to 3.
    """

    primitive: Primitive = "cylinder"
    height: float = 0.008
    width: float = 0.008
    mass: float = 0.002
    spring_constant: float = 0.05
    joints: int = 0

    def __post_init__(self) -> None:
        coerce_numbers(self)
        if self.primitive not in PRIMITIVES:
            raise ValueError(f"primitive must be one of {PRIMITIVES}, got {self.primitive!r}")
        for name in ("height", "width", "mass", "spring_constant"):
            _positive_finite(name, getattr(self, name))
        if self.primitive == "sphere" and not math.isclose(
            self.height, self.width, rel_tol=1e-9, abs_tol=1e-12
        ):
            raise ValueError(
                f"a sphere needs height == width (its diameter), got {self.height} != {self.width}"
            )
        if not 0 <= self.joints <= MAX_JOINTS:
            raise ValueError(f"joints must be in 0..{MAX_JOINTS}, got {self.joints}")

    @property
    def volume(self) -> float:
        """Tip volume in m^3 (see :func:`tip_volume`)."""
        return tip_volume(self.primitive, self.height, self.width)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-serialisable dict of the fields."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Design:
        """Inverse of :meth:`to_dict`; unknown keys raise ``ValueError``."""
        unknown = set(data) - set(cls.__dataclass_fields__)
        if unknown:
            raise ValueError(f"unknown Design fields: {sorted(unknown)}")
        return cls(**data)
