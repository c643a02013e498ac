"""Paths drawn on the floor for the path-following task: geometry in the ground plane.

Units: m and rad (names ending in ``_deg``: degrees). Every path starts at the origin; ``s``
is the arc length from the start; ``heading`` is the direction of travel, CCW from +x,
continuous along the path (not wrapped: a 270 deg arc ends at 3 pi / 2; the start heading is
in (-pi, pi]); ``lateral`` is the signed offset, POSITIVE TO THE LEFT of travel, so that
``(x, y) == point(s) + lateral * (-sin(heading), cos(heading))`` for what :meth:`Path.project`
returns. Beyond ``[0, length]`` a path continues along its end tangents (before the start:
backwards along the start tangent), so ``project`` may return ``s < 0`` or ``s > length``.

Straight lines and arcs are analytic; S-curves and waypoint curves are polylines with a
vertex every <= 1 mm (:data:`POLYLINE_SPACING`), in :class:`_Polyline`. A polyline's heading
is constant on each segment; a point in the wedge outside a vertex projects onto the vertex,
with the heading perpendicular to the offset (between the two segments' headings).
Pass ``hint=0.0`` on an episode's first step: it keeps a path that comes back near its start
(a full circle, a loop of waypoints) from projecting the start onto its end.

Cost per call (float arguments; best of 5, 2-core machine shared with other work, CPython
3.11), measured with ``python -m timeit -s "from roachevo.sim import paths as P;
p = P.<path>; x, y = p.point(1.0)" "p.project(x, y + 0.02, hint=0.999)"`` and the like:
``StraightPath(length=1.0)``: project 0.3-0.4 us, point 0.1 us;
``ArcPath(radius=0.5, angle_deg=90.0)``: project 0.8-1.0 us (full circle with hint: 1.7 us),
point 0.2 us;
``SCurvePath(amplitude=0.1, wavelength=1.0, length=2.0)`` (2001 vertices): project with
hint 3.3 us when the foot is 1 mm from the hint, 4.5-5.6 us at 10 mm (the walk costs ~0.2 us
a segment; 800 hinted steps of a wobbly follower average 2.3 us), 22 us without a hint;
point 0.5 us. Building it takes ~1.2 ms; a 4-waypoint ``WaypointPath`` with smoothing ~7 ms.
"""

from __future__ import annotations

import bisect
import inspect
import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]

POLYLINE_SPACING = 1e-3  # m, maximum vertex spacing of the S-curve and smoothed waypoint paths
_FINE = 1e-4  # m, arc-length resolution of the dense curves the polylines are resampled from
_MAX_VERTICES = 200_000  # at most ~200 m of curve at POLYLINE_SPACING
_MAX_WALK = 64  # segments a hinted projection may walk before it falls back to a global search
_EPS = 1e-12  # m, tolerance of the arc's candidate tests
_CENTRE = 1e-9  # m, an arc projection this close to the circle centre uses the hint
_HALF_PI = 0.5 * math.pi


class Projection(NamedTuple):
    """Closest point of a path: arc length ``s`` (m), signed ``lateral`` offset (m, positive
    left of the direction of travel) and path ``heading`` there (rad)."""

    s: float
    lateral: float
    heading: float


def _wrap(angle: float) -> float:
    """``angle`` (rad) wrapped to (-pi, pi]."""
    return angle - 2.0 * math.pi * math.ceil((angle - math.pi) / (2.0 * math.pi))


def _real(name: str, value: object, positive: bool = False) -> float:
    """``value`` as a finite float (> 0 if ``positive``), else ValueError naming ``name``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v) or (positive and v <= 0.0):
        raise ValueError(f"{name} must be finite{' and > 0' if positive else ''}, got {v}")
    return v


class Path(ABC):
    """A path in the ground plane that starts at the origin; see the module docstring."""

    length: float  # total arc length (m)

    @abstractmethod
    def point(self, s: float) -> tuple[float, float]:
        """``(x, y)`` (m) at arc length ``s`` (m), extrapolated along the end tangents."""

    @abstractmethod
    def heading(self, s: float) -> float:
        """Direction of travel (rad, CCW from +x) at arc length ``s`` (m)."""

    @abstractmethod
    def project(self, x: float, y: float, hint: float | None = None) -> Projection:
        """Closest point of the (extended) path to ``(x, y)`` (m).

        ``hint`` is the ``s`` (m) of the previous call; polylines then search locally.
        """

    def sample(self, spacing: float = 0.01) -> FloatArray:
        """(N, 2) points (m) at equal arc-length steps <= ``spacing`` (m), both ends included."""
        spacing = _real("spacing", spacing, positive=True)
        n = max(1, math.ceil(self.length / spacing - 1e-9))
        if n > 10 * _MAX_VERTICES:
            raise ValueError(f"spacing {spacing} m gives too many points ({n + 1})")
        s = np.linspace(0.0, self.length, n + 1)
        return np.array([self.point(float(si)) for si in s], dtype=float)

    def start_pose(self) -> tuple[float, float, float]:
        """``(x, y, heading)`` (m, m, rad) at the start of the path."""
        x, y = self.point(0.0)
        return x, y, self.heading(0.0)


class StraightPath(Path):
    """A straight line of ``length`` (m) from the origin in direction ``heading_deg`` (deg)."""

    def __init__(self, *, length: float, heading_deg: float = 0.0) -> None:
        self.length = _real("length", length, positive=True)
        self.heading_rad = _wrap(math.radians(_real("heading_deg", heading_deg)))
        self._c = math.cos(self.heading_rad)
        self._s = math.sin(self.heading_rad)

    def point(self, s: float) -> tuple[float, float]:
        return s * self._c, s * self._s

    def heading(self, s: float) -> float:
        return self.heading_rad

    def project(self, x: float, y: float, hint: float | None = None) -> Projection:
        """Analytic; ``hint`` is ignored."""
        x, y = float(x), float(y)
        c, sn = self._c, self._s
        return Projection(x * c + y * sn, y * c - x * sn, self.heading_rad)


class ArcPath(Path):
    """A circular arc of ``radius`` (m) turning ``angle_deg`` (deg, 0 < |angle| <= 360).

    It starts at the origin heading +x; a positive angle turns left (CCW, centre at
    ``(0, radius)``), a negative one right (centre at ``(0, -radius)``).
    The code works in the mirrored frame ``(u, v) = (x, sign * y)``, where every arc turns left.
    """

    def __init__(self, *, radius: float, angle_deg: float) -> None:
        self.radius = _real("radius", radius, positive=True)
        angle = _real("angle_deg", angle_deg)
        if angle == 0.0 or abs(angle) > 360.0:
            raise ValueError(f"angle_deg must be non-zero and within [-360, 360], got {angle}")
        self.angle_deg = angle
        self._sign = 1.0 if angle > 0 else -1.0
        self._theta = math.radians(abs(angle))
        self.length = self.radius * self._theta
        self._ec, self._es = math.cos(self._theta), math.sin(self._theta)
        self._ex = self.radius * self._es  # end point, mirrored frame
        self._ey = self.radius * (1.0 - self._ec)

    def point(self, s: float) -> tuple[float, float]:
        if s <= 0.0:
            return s, 0.0
        if s >= self.length:
            t = s - self.length
            return self._ex + t * self._ec, self._sign * (self._ey + t * self._es)
        phi = s / self.radius
        return self.radius * math.sin(phi), self._sign * self.radius * (1.0 - math.cos(phi))

    def heading(self, s: float) -> float:
        return self._sign * min(max(s, 0.0), self.length) / self.radius

    def project(self, x: float, y: float, hint: float | None = None) -> Projection:
        """Analytic, over start ray + arc + end ray (the extended curve).

        Candidates are the perpendicular feet that lie on their piece (each a local minimum
        of the distance). Without a hint the nearest wins; with one, the one whose ``s`` is
        nearest the hint, so that a follower is not thrown between pieces that come close
        (the end tangent of a >= 180 deg arc, the seam of a full circle). Within 1 nm of the
        centre every arc point is equally near: the arc foot is then at ``hint`` (clamped
        to the arc), or at the start without a hint.
        """
        r0, length = self.radius, self.length
        u = float(x)
        v = self._sign * float(y)
        dy = r0 - v  # centre minus point, v component
        r = math.hypot(u, dy)
        if r < _CENTRE:
            phi = 0.0 if hint is None else min(max(float(hint), 0.0), length) / r0
        else:
            phi = math.atan2(u, dy)
            if phi < 0.0:
                phi += 2.0 * math.pi
        feet: list[tuple[float, float, float, float]] = []  # (distance, s, lateral, heading)
        if phi <= self._theta + _EPS:
            feet.append((abs(r0 - r), r0 * phi, r0 - r, phi))
        if u <= _EPS:  # start ray, s <= 0
            feet.append((abs(v), u, v, 0.0))
        wx, wy = u - self._ex, v - self._ey
        t = wx * self._ec + wy * self._es
        if t >= -_EPS:  # end ray, s >= length
            cross = self._ec * wy - self._es * wx
            feet.append((abs(cross), length + t, cross, self._theta))
        if hint is None or len(feet) == 1:
            _, s, lat, head = min(feet)
        else:
            h = float(hint)
            _, s, lat, head = min(feet, key=lambda f: (abs(f[1] - h), f[0]))
        return Projection(s, self._sign * lat, self._sign * head)


class _Polyline(Path):
    """A path given by polyline vertices (N, 2) (m) starting at the origin.

    Scalar queries use Python lists (``math`` is ~5x cheaper than numpy per call); the global
    search is vectorised with numpy.
    """

    def __init__(self, vertices: FloatArray) -> None:
        v = np.array(vertices, dtype=float)
        d = np.diff(v, axis=0)
        seg = np.hypot(d[:, 0], d[:, 1])
        if len(v) > _MAX_VERTICES or not np.all(seg > 0.0):
            raise ValueError(f"need 2..{_MAX_VERTICES} polyline vertices, consecutive distinct")
        cum = np.concatenate([[0.0], np.cumsum(seg)])
        ux, uy = d[:, 0] / seg, d[:, 1] / seg
        self.vertices = v
        self.length = float(cum[-1])
        self._n = len(seg)
        self._cum: list[float] = cum.tolist()
        self._x: list[float] = v[:, 0].tolist()  # vertices
        self._y: list[float] = v[:, 1].tolist()
        self._c: list[float] = ux.tolist()  # segment directions, lengths and headings
        self._s: list[float] = uy.tolist()
        self._len: list[float] = seg.tolist()
        self._h: list[float] = np.unwrap(np.arctan2(d[:, 1], d[:, 0])).tolist()
        self._np = (v[:-1, 0], v[:-1, 1], ux, uy)
        # foot limits for the global search: the first / last segment extend without end
        self._lo = np.r_[-np.inf, np.zeros(self._n - 1)]
        self._hi = np.r_[seg[:-1], np.inf]

    def _segment(self, s: float) -> int:
        """Index of the segment that holds arc length ``s`` (m), clamped to the ends."""
        return min(max(bisect.bisect_right(self._cum, s) - 1, 0), self._n - 1)

    def point(self, s: float) -> tuple[float, float]:
        i = self._segment(s)
        t = s - self._cum[i]
        return self._x[i] + t * self._c[i], self._y[i] + t * self._s[i]

    def heading(self, s: float) -> float:
        return self._h[self._segment(s)]

    def project(self, x: float, y: float, hint: float | None = None) -> Projection:
        """Descend from the hint's segment to a local minimum of the distance.

        Without a hint, or if the walk needs more than 64 segments, start instead from the
        globally nearest segment (numpy, O(N)). With a hint the answer is the local minimum
        next to the hint: the global one unless the path comes back within reach of itself,
        which keeps a follower on the branch it is on.
        """
        x, y = float(x), float(y)
        if hint is not None:
            found = self._walk(self._segment(float(hint)), x, y, _MAX_WALK)
            if found is not None:
                return found
        found = self._walk(self._nearest_segment(x, y), x, y, self._n + 1)
        if found is None:  # pragma: no cover - a walk over every segment always ends
            raise RuntimeError("polyline projection did not converge")
        return found

    def _walk(self, i: int, x: float, y: float, max_steps: int) -> Projection | None:
        """Walk from segment ``i`` towards the foot of ``(x, y)``; None after ``max_steps``."""
        xs, ys, cs, ss, lens = self._x, self._y, self._c, self._s, self._len
        last = self._n - 1
        step = 0
        for _ in range(max_steps):
            dx = x - xs[i]
            dy = y - ys[i]
            t = dx * cs[i] + dy * ss[i]
            if t < 0.0 and i > 0:
                if step > 0:  # came from i - 1, which wanted to go forward: vertex i
                    return self._at_vertex(i, x, y)
                step, i = -1, i - 1
            elif t > lens[i] and i < last:
                if step < 0:
                    return self._at_vertex(i + 1, x, y)
                step, i = 1, i + 1
            else:  # foot on segment i, or on the extended first / last segment
                return self._foot(i, x, y)
        return None

    def _foot(self, i: int, x: float, y: float) -> Projection:
        """The nearest perpendicular foot on segment ``i`` (which has one) or a neighbour.

        Inside a bend the point can lie in front of two adjacent segments (for distances
        below the radius of curvature, no more than two); the nearer one is taken.
        """
        xs, ys, cs, ss, lens = self._x, self._y, self._c, self._s, self._len
        best_d, best = math.inf, (i, 0.0, 0.0)
        for j in range(max(i - 1, 0), min(i + 2, self._n)):
            dx = x - xs[j]
            dy = y - ys[j]
            t = dx * cs[j] + dy * ss[j]
            if (t >= 0.0 or j == 0) and (t <= lens[j] or j == self._n - 1):
                lat = dy * cs[j] - dx * ss[j]
                if abs(lat) < best_d:
                    best_d, best = abs(lat), (j, t, lat)
        j, t, lat = best
        return Projection(self._cum[j] + t, lat, self._h[j])

    def _at_vertex(self, k: int, x: float, y: float) -> Projection:
        """Projection onto interior vertex ``k`` (``(x, y)`` in the wedge outside it)."""
        dx = x - self._x[k]
        dy = y - self._y[k]
        dist = math.hypot(dx, dy)
        hk = self._h[k]
        if dist == 0.0:
            return Projection(self._cum[k], 0.0, hk)
        side = dy * (self._c[k - 1] + self._c[k]) - dx * (self._s[k - 1] + self._s[k])
        lat = dist if side >= 0.0 else -dist
        raw = math.atan2(dy, dx) - math.copysign(_HALF_PI, lat)
        return Projection(self._cum[k], lat, hk + _wrap(raw - hk))

    def _nearest_segment(self, x: float, y: float) -> int:
        """Index of the segment (ends extended) nearest to ``(x, y)`` (m), vectorised."""
        ax, ay, ux, uy = self._np
        t = np.clip((x - ax) * ux + (y - ay) * uy, self._lo, self._hi)
        return int(np.argmin(np.square(ax + t * ux - x) + np.square(ay + t * uy - y)))


def _resample(curve: FloatArray, spacing: float) -> FloatArray:
    """Points at equal chord-length steps <= ``spacing`` (m) along the dense (M, 2) ``curve``,
    both ends included exactly."""
    d = np.hypot(*np.diff(curve, axis=0).T)
    keep = np.concatenate([[True], d > 0.0])
    curve = curve[keep]
    cum = np.concatenate([[0.0], np.cumsum(d[d > 0.0])])
    n = max(1, math.ceil(cum[-1] / spacing - 1e-9))
    s = np.linspace(0.0, cum[-1], n + 1)
    return np.column_stack([np.interp(s, cum, curve[:, 0]), np.interp(s, cum, curve[:, 1])])


class SCurvePath(_Polyline):
    """The wave ``y = amplitude * sin(2 pi x / wavelength)`` (m) from the origin, cut at arc
    length ``length`` (m); a 1 mm polyline. It starts heading ``atan(2 pi A / wavelength)``.

    A negative amplitude mirrors the wave; 0 gives a straight line along +x.
    """

    def __init__(self, *, amplitude: float, wavelength: float, length: float) -> None:
        self.amplitude = _real("amplitude", amplitude)
        self.wavelength = _real("wavelength", wavelength, positive=True)
        target = _real("length", length, positive=True)
        if target / POLYLINE_SPACING >= _MAX_VERTICES:
            raise ValueError(f"length {target} m is too long (at most ~200 m)")
        k = 2.0 * math.pi / self.wavelength
        # x(s) from a table of one period (or of the x range needed, if shorter)
        x_ext = min(self.wavelength, target)  # arc length >= x, so x(target) <= target
        slope = abs(self.amplitude) * k
        n_tab = math.ceil(x_ext * math.hypot(1.0, slope) / _FINE) + 64
        x_tab = np.linspace(0.0, x_ext, n_tab + 1)
        y_tab = self.amplitude * np.sin(k * x_tab)
        s_tab = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x_tab), np.diff(y_tab)))])
        n = max(1, math.ceil(target / POLYLINE_SPACING))
        s = np.linspace(0.0, target, n + 1)
        periods = np.floor(s / s_tab[-1]) if x_ext == self.wavelength else np.zeros_like(s)
        x = periods * self.wavelength + np.interp(s - periods * s_tab[-1], s_tab, x_tab)
        super().__init__(np.column_stack([x, self.amplitude * np.sin(k * x)]))


class WaypointPath(_Polyline):
    """A curve through (x, y) ``points`` (m), translated so that the first one is the origin.

    ``smoothing`` in [0, 1]: 0 gives the straight polyline through the points (corners kept,
    vertices = waypoints); > 0 a centripetal Catmull-Rom spline whose tangents are scaled by
    ``smoothing`` (1 = the standard spline), resampled to a 1 mm polyline. It passes through
    every waypoint (each is a vertex), is tangent-continuous there, and starts / ends along
    the first / last segment. The tightest turn radius shrinks roughly as smoothing**2 (at a
    90 deg corner between 0.6 m legs: ~2 cm at 0.5, ~11 cm at 1). Consecutive duplicates
    (< 1 nm apart) and exact U-turns (straight back along the previous segment) are rejected.
    """

    def __init__(self, *, points: ArrayLike, smoothing: float = 0.5) -> None:
        p = _waypoints(points)
        sm = _real("smoothing", smoothing)
        if not 0.0 <= sm <= 1.0:
            raise ValueError(f"smoothing must be in [0, 1], got {sm}")
        self.waypoints = p
        self.smoothing = sm
        super().__init__(p if sm == 0.0 else _catmull_rom(p, sm))


def _waypoints(points: ArrayLike) -> FloatArray:
    """Validated waypoints (N, 2) (m), translated to start at the origin."""
    try:
        p = np.array(points, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"points must be a sequence of (x, y) pairs: {err}") from err
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
        raise ValueError(f"points must be at least 2 (x, y) pairs, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("points must be finite")
    p = p - p[0]
    d = np.diff(p, axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    if np.any(seg < 1e-9):
        i = int(np.argmax(seg < 1e-9))
        raise ValueError(f"waypoints {i} and {i + 1} coincide")
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    dot = np.sum(d[:-1] * d[1:], axis=1)
    u_turn = (dot < 0.0) & (np.abs(cross) <= 1e-9 * seg[:-1] * seg[1:])
    if np.any(u_turn):
        raise ValueError(f"waypoint {int(np.argmax(u_turn)) + 1} is an exact U-turn")
    return p


def _catmull_rom(p: FloatArray, smoothing: float) -> FloatArray:
    """Centripetal Catmull-Rom spline through ``p`` (N, 2) (m), tangents scaled by
    ``smoothing``, as a polyline with vertices every <= 1 mm and at every waypoint."""
    d = np.diff(p, axis=0)
    dt = np.sqrt(np.hypot(d[:, 0], d[:, 1]))  # centripetal knot steps
    m = np.empty_like(p)  # tangents d(point)/d(knot)
    m[0], m[-1] = d[0] / dt[0], d[-1] / dt[-1]
    m[1:-1] = (
        d[:-1] / dt[:-1, None]
        - (p[2:] - p[:-2]) / (dt[:-1] + dt[1:])[:, None]
        + d[1:] / dt[1:, None]
    )
    tan0 = smoothing * dt[:, None] * m[:-1]  # Hermite tangents of each piece
    tan1 = smoothing * dt[:, None] * m[1:]
    # Bezier control-polygon bound of each piece's length -> number of fine samples
    bound = np.hypot(*d.T) + np.hypot(*tan0.T) + np.hypot(*tan1.T)
    counts = np.ceil(bound / _FINE).astype(int) + 8
    if counts.sum() > 20 * _MAX_VERTICES:
        raise ValueError(f"waypoint path too long ({bound.sum():.1f} m, at most ~200 m)")
    pieces = []
    for i, n in enumerate(counts):
        u = np.linspace(0.0, 1.0, n + 1)[:, None]
        u2, u3 = u * u, u * u * u
        fine = (
            (2 * u3 - 3 * u2 + 1) * p[i]
            + (u3 - 2 * u2 + u) * tan0[i]
            + (3 * u2 - 2 * u3) * p[i + 1]
            + (u3 - u2) * tan1[i]
        )
        pieces.append(_resample(fine, POLYLINE_SPACING)[:-1])
    pieces.append(p[-1:])
    return np.concatenate(pieces)


_KINDS: dict[str, Callable[..., Path]] = {
    "straight": StraightPath,
    "arc": ArcPath,
    "s_curve": SCurvePath,
    "waypoints": WaypointPath,
}


def make_path(kind: str, **params: Any) -> Path:
    """The path of ``kind`` ("straight", "arc", "s_curve", "waypoints") from keyword
    ``params`` (SI units, see each class); ValueError on an unknown kind or bad parameters."""
    if kind not in _KINDS:
        raise ValueError(f"unknown path kind {kind!r}; expected one of {sorted(_KINDS)}")
    cls = _KINDS[kind]
    try:
        inspect.signature(cls).bind(**params)
    except TypeError as err:
        raise ValueError(f"bad parameters for path kind {kind!r}: {err}") from err
    return cls(**params)
