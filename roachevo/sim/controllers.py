"""Path-following steering controllers (pure Python ``math`` on the per-step hot path).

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

from roachevo.sim.paths import Path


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

    def reset(self, seed: int) -> None:
        """Forget the projection hint (no randomness)."""
        self._hint = 0.0

    def steer(self, x: float, y: float, yaw: float) -> float:
        """Heading error to the look-ahead point [rad] times the gain, saturated."""
        proj = self.path.project(x, y, self._hint)
        self._hint = proj.s
        tx, ty = self.path.point(proj.s + self.lookahead)
        error = wrap_angle(math.atan2(ty - y, tx - x) - yaw)
        return _clip(self.gain * error, self.max_steer)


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
        offset = self.sense(x, y, yaw)
        if offset is None:
            return math.copysign(self.max_steer, self._last_side) if self._last_side else 0.0
        self._last_side = offset
        return _clip(self.gain * offset, self.max_steer)
