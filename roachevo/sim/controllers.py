"""Path-following steering controllers (pure Python ``math`` on the per-step hot path).

``steer`` is called once per control step of every episode, so it is written out in full
(no helper calls: :func:`wrap_angle`, :func:`_clip` and :meth:`LineSensor.sense` are inlined,
and so is a straight path's projection, see :func:`straight_line`: the same operations in the same
order, hence bitwise the same commands).

Both controllers map the body pose to a steering command ``u`` in ``[-max_steer, max_steer]``:
``u > 0`` turns left (the left tripod slows down, the right one speeds up, see
``roachevo.sim.walker.Gait``). ``u`` is a fraction of the gait speed, so the actuator limits are
never exceeded by steering alone.

- :class:`PurePursuit` knows the whole path: it aims at the point ``lookahead`` metres further
  along the path than the body's projection and steers proportionally to the heading error.
- :class:`LineSensor` emulates the report's vision line follower (ch. 4): it only sees the
  painted line inside a small window ahead of the body, in the body frame, with optional
  Gaussian noise, and steers proportionally to the sensed offset. When the line leaves the
  window it keeps turning towards the side where it was last seen, at full steer.
"""

from __future__ import annotations

import math
import random
from typing import Protocol

from roachevo.sim.paths import Path, StraightPath

_PI = math.pi
_TWO_PI = 2.0 * math.pi
_PROBES = ((0.3, -0.2), (-1.7, 2.9), (12.5, 0.01))  # points (m) to check a straight line on


def straight_line(path: Path) -> tuple[float, float, float] | None:
    """``(cos, sin, heading)`` of a :class:`~roachevo.sim.paths.StraightPath`, whose
    projection (``s = x c + y s``, ``lateral = y c - x s``) and point (``(s c, s s)``) the
    controllers (and the metrics, vectorised) then compute inline (a path method call and a
    ``Projection`` cost more than the arithmetic), provided they give its own results on a few
    probe points; None for any other path (and for a straight one that would not agree)."""
    if type(path) is not StraightPath:
        return None
    heading = path.heading_rad
    c, sn = math.cos(heading), math.sin(heading)
    for x, y in _PROBES:
        s = x * c + y * sn
        if path.project(x, y) != (s, y * c - x * sn, heading) or path.point(s) != (s * c, s * sn):
            return None
    return c, sn, heading


def wrap_angle(angle: float) -> float:
    """Wrap an angle to ``[-pi, pi)`` [rad]."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _clip(value: float, bound: float) -> float:
    return bound if value > bound else -bound if value < -bound else value


class Controller(Protocol):
    """A steering controller: ``reset`` once per episode, then ``steer`` once per control step."""

    def reset(self, seed: int) -> None:
        """Start an episode; ``seed`` drives any sensor noise."""

    def steer(self, x: float, y: float, yaw: float) -> float:
        """Steering command for a body at ``(x, y)`` [m] with heading ``yaw`` [rad]."""
        ...


class PurePursuit:
    """Aim at a look-ahead point on the path; ``u = clip(gain * heading_error)``."""

    def __init__(self, path: Path, lookahead: float, gain: float, max_steer: float):
        self.path = path
        self.lookahead = lookahead
        self.gain = gain
        self.max_steer = max_steer
        self._hint: float = 0.0
        self._line = straight_line(path)

    def reset(self, seed: int) -> None:
        """Forget the projection hint (no randomness)."""
        self._hint = 0.0

    def steer(self, x: float, y: float, yaw: float) -> float:
        """Heading error to the look-ahead point [rad] times the gain, saturated."""
        line = self._line
        if line is None:
            path = self.path
            s = self._hint = path.project(x, y, self._hint).s
            tx, ty = path.point(s + self.lookahead)
        else:  # StraightPath.project and .point
            c, sn, _ = line
            s = self._hint = x * c + y * sn
            ahead = s + self.lookahead
            tx, ty = ahead * c, ahead * sn
        u = self.gain * ((math.atan2(ty - y, tx - x) - yaw + _PI) % _TWO_PI - _PI)
        bound = self.max_steer
        return bound if u > bound else -bound if u < -bound else u


class LineSensor:
    """See the line only in a window ``window_ahead`` ahead of the body, ``window_width`` wide."""

    def __init__(
        self,
        path: Path,
        window_ahead: float,
        window_width: float,
        noise: float,
        gain: float,
        max_steer: float,
    ):
        self.path = path
        self.window_ahead = window_ahead
        self.half_width = window_width / 2.0
        self.noise = noise
        self.gain = gain
        self.max_steer = max_steer
        self._rng = random.Random(0)
        self._hint: float = 0.0
        self._last_side = 0.0
        self._line = straight_line(path)

    def reset(self, seed: int) -> None:
        """Reseed the sensor noise and forget what was seen."""
        self._rng = random.Random(seed)
        self._hint = 0.0
        self._last_side = 0.0

    def sense(self, x: float, y: float, yaw: float) -> float | None:
        """Offset of the line across the window, positive to the left [m]; None if unseen."""
        cx = x + self.window_ahead * math.cos(yaw)
        cy = y + self.window_ahead * math.sin(yaw)
        proj = self.path.project(cx, cy, self._hint)
        self._hint = proj.s
        cos_rel = math.cos(wrap_angle(proj.heading - yaw))
        if cos_rel < 0.2:  # line nearly parallel to the window: it spans no single point
            return None
        offset = -proj.lateral / cos_rel
        if self.noise > 0.0:
            offset += self._rng.gauss(0.0, self.noise)
        return offset if abs(offset) <= self.half_width else None

    def steer(self, x: float, y: float, yaw: float) -> float:
        """Steer towards the sensed line; full steer towards where it was last seen."""
        ahead = self.window_ahead  # from here to `seen`: sense(), inlined
        cx, cy = x + ahead * math.cos(yaw), y + ahead * math.sin(yaw)
        line = self._line
        if line is None:
            self._hint, lateral, heading = self.path.project(cx, cy, self._hint)
        else:  # StraightPath.project
            c, sn, heading = line
            self._hint, lateral = cx * c + cy * sn, cy * c - cx * sn
        cos_rel = math.cos((heading - yaw + _PI) % _TWO_PI - _PI)
        seen = False
        if not cos_rel < 0.2:
            offset = -lateral / cos_rel
            if self.noise > 0.0:
                offset += self._rng.gauss(0.0, self.noise)
            seen = abs(offset) <= self.half_width
        if not seen:
            return math.copysign(self.max_steer, self._last_side) if self._last_side else 0.0
        self._last_side = offset
        u, bound = self.gain * offset, self.max_steer
        return bound if u > bound else -bound if u < -bound else u
