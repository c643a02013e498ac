"""Tests of roachevo.sim.paths: lengths, projection round trips and optimality, sign
convention, extrapolation, hinted == global projection, sampling, validation, factory."""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import cache

import numpy as np
import numpy.typing as npt
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from roachevo.sim.paths import (
    POLYLINE_SPACING,
    ArcPath,
    Path,
    Projection,
    SCurvePath,
    StraightPath,
    WaypointPath,
    make_path,
)

Arr = npt.NDArray[np.float64]

WAYPOINTS = [(0.5, 0.2), (1.2, 0.2), (1.6, 0.8), (1.0, 1.4), (0.3, 1.0)]
CORNERS = [(0.0, 0.0), (0.6, 0.0), (0.6, 0.5), (1.2, 0.9)]
PATHS: dict[str, Path] = {
    "straight": StraightPath(length=1.0, heading_deg=30.0),
    "arc_left": ArcPath(radius=0.5, angle_deg=120.0),
    "arc_right": ArcPath(radius=0.4, angle_deg=-270.0),
    "circle": ArcPath(radius=0.3, angle_deg=360.0),
    "s_curve": SCurvePath(amplitude=0.1, wavelength=0.8, length=1.5),
    "waypoints": WaypointPath(points=WAYPOINTS, smoothing=1.0),
    "waypoints_tight": WaypointPath(points=WAYPOINTS, smoothing=0.5),  # 4 cm radius at (1.6, 0.8)
    "corners": WaypointPath(points=CORNERS, smoothing=0.0),
}
ANALYTIC = ["straight", "arc_left", "arc_right", "circle"]
SMOOTH = ["straight", "arc_left", "arc_right", "circle", "s_curve", "waypoints"]
POLYLINES = ["s_curve", "waypoints", "waypoints_tight", "corners"]
NEAR = 0.03  # m, lateral offsets below every test path's minimum radius of curvature
fractions = st.floats(0.0, 1.0)


def left_normal(heading: float) -> tuple[float, float]:
    return -math.sin(heading), math.cos(heading)


def offset_point(path: Path, s: float, lateral: float) -> tuple[float, float]:
    """The point ``lateral`` (m) left of the path at arc length ``s`` (m)."""
    x, y = path.point(s)
    nx, ny = left_normal(path.heading(s))
    return x + lateral * nx, y + lateral * ny


def wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


@cache
def dense(name: str) -> Arr:
    """Points every <= 1 mm along the EXTENDED path, 0.5 m beyond each end."""
    path = PATHS[name]
    s = np.linspace(-0.5, path.length + 0.5, math.ceil((path.length + 1.0) / 1e-3) + 1)
    return np.array([path.point(float(si)) for si in s])


def assert_round_trip(path: Path, x: float, y: float, pr: Projection) -> None:
    qx, qy = path.point(pr.s)
    nx, ny = left_normal(pr.heading)
    assert qx + pr.lateral * nx == pytest.approx(x, abs=1e-9)
    assert qy + pr.lateral * ny == pytest.approx(y, abs=1e-9)


def test_min_radius_of_curvature_exceeds_near() -> None:
    """The premise of the 'near' tests: projections within NEAR of the path are unique."""
    for name in ["s_curve", "waypoints"]:
        path = PATHS[name]
        s = np.arange(0.0, path.length, 2e-3)
        h = np.array([path.heading(float(si)) for si in s])
        assert np.max(np.abs(np.diff(h))) / 2e-3 < 1.0 / (2 * NEAR), name


# --- lengths and shapes ---------------------------------------------------------------


def test_straight_path() -> None:
    path = StraightPath(length=2.0, heading_deg=90.0)
    assert path.length == 2.0
    assert path.point(1.5) == pytest.approx((0.0, 1.5), abs=1e-15)
    assert path.heading(0.3) == pytest.approx(math.pi / 2)
    pr = path.project(-0.2, 0.7)  # travel is +y, so -x is to the left
    assert (pr.s, pr.lateral, pr.heading) == pytest.approx((0.7, 0.2, math.pi / 2))
    assert StraightPath(length=1.0, heading_deg=270.0).heading(0.0) == pytest.approx(-math.pi / 2)
    assert StraightPath(length=1.0, heading_deg=-180.0).heading(0.0) == pytest.approx(math.pi)


@pytest.mark.parametrize(
    ("radius", "angle"), [(0.5, 90.0), (0.3, -45.0), (1.0, 270.0), (0.2, -360)]
)
def test_arc_length_end_and_circle(radius: float, angle: float) -> None:
    path = ArcPath(radius=radius, angle_deg=angle)
    theta = math.radians(angle)
    sign = math.copysign(1.0, angle)
    assert path.length == pytest.approx(radius * abs(theta), rel=1e-15)
    end = (radius * math.sin(abs(theta)), sign * radius * (1 - math.cos(theta)))
    assert path.point(path.length) == pytest.approx(end, abs=1e-12)
    assert path.heading(path.length) == pytest.approx(theta, rel=1e-12)
    centre = np.array([0.0, sign * radius])
    pts = path.sample(0.01)
    assert np.hypot(*(pts - centre).T) == pytest.approx(radius, abs=1e-12)
    for s in np.linspace(0.0, path.length, 11):  # heading = s / r, tangent to the circle
        assert path.heading(float(s)) == pytest.approx(sign * s / radius, abs=1e-12)


def test_s_curve_length_and_shape() -> None:
    amp, lam, length = 0.12, 0.7, 2.3
    path = SCurvePath(amplitude=amp, wavelength=lam, length=length)
    k = 2 * math.pi / lam
    assert abs(path.length - length) < 1e-5
    v = path.vertices
    assert v[:, 1] == pytest.approx(amp * np.sin(k * v[:, 0]), abs=1e-9)  # on the wave
    assert np.all(np.hypot(*np.diff(v, axis=0).T) <= POLYLINE_SPACING * (1 + 1e-5))
    # independent arc length of the wave up to the last vertex's x (trapezoid, 1e6 steps)
    x = np.linspace(0.0, v[-1, 0], 1_000_001)
    f = np.sqrt(1 + (amp * k * np.cos(k * x)) ** 2)
    assert float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(x))) == pytest.approx(length, abs=1e-6)
    assert path.heading(0.0) == pytest.approx(math.atan(amp * k), abs=1e-3)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(v, axis=0).T))])
    for i in [0, 700, len(v) // 2, len(v) - 2]:  # a segment's heading = tangent at its middle
        x_mid = 0.5 * (v[i, 0] + v[i + 1, 0])
        expected = math.atan(amp * k * math.cos(k * x_mid))
        assert path.heading(0.5 * (cum[i] + cum[i + 1])) == pytest.approx(expected, abs=1e-5)


def test_s_curve_shorter_than_a_wavelength_and_flat() -> None:
    short = SCurvePath(amplitude=0.05, wavelength=3.0, length=0.4)
    assert abs(short.length - 0.4) < 1e-5
    flat = SCurvePath(amplitude=0.0, wavelength=1.0, length=0.8)
    assert flat.point(flat.length) == pytest.approx((0.8, 0.0), abs=1e-12)
    mirrored = SCurvePath(amplitude=-0.05, wavelength=0.5, length=1.0)
    assert mirrored.heading(0.0) < 0.0


def test_waypoints_polyline_length_and_translation() -> None:
    pts = np.array([(2.0, 3.0), (3.0, 3.0), (3.0, 4.5), (1.0, 4.0)])
    path = WaypointPath(points=pts, smoothing=0.0)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    assert path.length == pytest.approx(float(seg.sum()), abs=1e-12)
    assert path.waypoints == pytest.approx(pts - pts[0])
    assert path.point(0.0) == (0.0, 0.0)
    assert path.point(1.0) == pytest.approx((1.0, 0.0))
    assert path.point(2.5) == pytest.approx((1.0, 1.5))
    assert path.heading(0.5) == 0.0
    assert path.heading(1.7) == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("smoothing", [0.0, 0.7])
def test_two_waypoints_make_a_straight_line(smoothing: float) -> None:
    path = WaypointPath(points=[(1.0, 1.0), (1.3, 1.4)], smoothing=smoothing)
    assert path.length == pytest.approx(0.5, abs=1e-12)
    assert path.heading(0.2) == pytest.approx(math.atan2(0.4, 0.3), abs=1e-12)
    for s, lat in [(-0.3, 0.05), (0.25, -0.02), (0.9, 0.01)]:  # before, on, after the line
        x, y = offset_point(path, s, lat)
        assert path.project(x, y) == pytest.approx((s, lat, math.atan2(0.4, 0.3)), abs=1e-12)


@pytest.mark.parametrize("smoothing", [0.1, 0.5, 1.0])
def test_smoothed_waypoints_pass_through_points(smoothing: float) -> None:
    path = WaypointPath(points=WAYPOINTS, smoothing=smoothing)
    chord = float(np.hypot(*np.diff(np.array(WAYPOINTS), axis=0).T).sum())
    assert path.length > chord  # a curve through the points is longer than their polyline
    assert path.length < 1.5 * chord
    for wp in path.waypoints:
        assert np.min(np.hypot(*(path.vertices - wp).T)) < 1e-12  # every waypoint is a vertex
        pr = path.project(*wp)
        assert abs(pr.lateral) < 1e-12
    assert np.all(np.hypot(*np.diff(path.vertices, axis=0).T) <= POLYLINE_SPACING + 1e-12)
    h = np.array([path.heading(float(s)) for s in np.arange(0.0, path.length, 1e-3)])
    # G1 everywhere, but the turn radius at a waypoint shrinks ~ smoothing**2 (3 mm at 0.1)
    assert np.max(np.abs(np.diff(h))) < {0.1: 0.5, 0.5: 0.05, 1.0: 0.01}[smoothing]
    d = np.diff(np.array(WAYPOINTS), axis=0)
    assert path.heading(0.0) == pytest.approx(math.atan2(d[0, 1], d[0, 0]), abs=0.02)
    end = path.heading(path.length)
    assert wrap(end - math.atan2(d[-1, 1], d[-1, 0])) == pytest.approx(0.0, abs=0.02)


# --- projection -----------------------------------------------------------------------


@pytest.mark.parametrize("name", PATHS)
def test_points_on_path_project_to_themselves(name: str) -> None:
    path = PATHS[name]
    for s in np.linspace(0.0, path.length, 41):
        x, y = path.point(float(s))
        pr = path.project(x, y, hint=float(s))
        assert pr.s == pytest.approx(s, abs=1e-9)
        assert pr.lateral == pytest.approx(0.0, abs=1e-9)
        if name != "corners":
            assert wrap(pr.heading - path.heading(float(s))) == pytest.approx(0.0, abs=0.03)
        free = path.project(x, y)  # the same, but a full circle's end is also its start
        assert free.lateral == pytest.approx(0.0, abs=1e-9)
        assert path.point(free.s) == pytest.approx((x, y), abs=1e-9)
        if name != "circle":
            assert free.s == pytest.approx(s, abs=1e-9)


@pytest.mark.parametrize("name", PATHS)
@settings(max_examples=150, deadline=None)
@given(fx=fractions, fy=fractions)
def test_projection_round_trip_and_optimal(name: str, fx: float, fy: float) -> None:
    """Any point near the path: point(s) + lateral * normal(heading) == p, and |lateral| is
    no more than the distance to any point of the extended path."""
    path = PATHS[name]
    pts = dense(name)
    lo, hi = pts.min(axis=0) - 0.3, pts.max(axis=0) + 0.3
    x, y = lo[0] + fx * (hi[0] - lo[0]), lo[1] + fy * (hi[1] - lo[1])
    pr = path.project(x, y)
    assert_round_trip(path, x, y, pr)
    nearest = float(np.min(np.hypot(pts[:, 0] - x, pts[:, 1] - y)))
    if -0.5 <= pr.s <= path.length + 0.5:  # foot within the densely sampled extent
        assert abs(pr.lateral) <= nearest + 1e-9
        assert abs(pr.lateral) >= nearest - 1e-3
    h_before, h_after = path.heading(pr.s - 1e-7), path.heading(pr.s + 1e-7)
    low, high = min(h_before, h_after), max(h_before, h_after)
    assert low - 1e-9 <= pr.heading <= high + 1e-9  # between the headings either side


@pytest.mark.parametrize("name", SMOOTH)
@settings(max_examples=150, deadline=None)
@given(fs=st.floats(-0.15, 1.15), fl=st.floats(-1.0, 1.0))
def test_offset_point_projects_back(name: str, fs: float, fl: float) -> None:
    """A point `lat` left of the path at `s` projects to (s, lat) with hint s, beyond the ends
    too; without a hint to a point at least as near, the same one unless pieces overlap."""
    path = PATHS[name]
    s, lat = fs * path.length, fl * NEAR
    x, y = offset_point(path, s, lat)
    pr = path.project(x, y, hint=s)
    tol_s, tol_lat = (1e-9, 1e-9) if name in ANALYTIC else (1e-3, 1e-5)
    assert pr.s == pytest.approx(s, abs=tol_s)
    assert pr.lateral == pytest.approx(lat, abs=tol_lat)
    assert wrap(pr.heading - path.heading(s)) == pytest.approx(0.0, abs=0.02)
    free = path.project(x, y)
    assert_round_trip(path, x, y, free)
    assert abs(free.lateral) <= abs(lat) + 1e-12
    if name != "circle":  # a full circle's end tangent runs over its start
        assert free == pytest.approx(pr, abs=1e-9)


def test_full_circle_seam_needs_the_hint() -> None:
    """Just outside a full circle, near its start, the end tangent is nearer than the arc."""
    path = PATHS["circle"]
    x, y = offset_point(path, 0.02, -0.01)
    free = path.project(x, y)
    assert free.s > path.length  # on the end tangent, which passes through the origin
    assert abs(free.lateral) < 0.01
    pr = path.project(x, y, hint=0.0)
    assert (pr.s, pr.lateral) == pytest.approx((0.02, -0.01), abs=1e-12)
    assert path.project(0.0, 0.0) == (0.0, 0.0, 0.0)
    back = path.project(-0.01, 0.001, hint=0.0)  # just behind the start
    assert (back.s, back.lateral) == pytest.approx((-0.01, 0.001), abs=1e-12)
    end = path.project(*offset_point(path, path.length - 0.01, 0.002), hint=path.length)
    assert (end.s, end.lateral) == pytest.approx((path.length - 0.01, 0.002), abs=1e-12)


@pytest.mark.parametrize(
    ("path", "s", "left"),
    [
        (StraightPath(length=1.0), 0.5, (0.0, 1.0)),
        (StraightPath(length=1.0, heading_deg=180.0), 0.5, (0.0, -1.0)),
        (ArcPath(radius=0.5, angle_deg=90.0), 0.4, None),  # left arc: centre is on the left
        (ArcPath(radius=0.5, angle_deg=-90.0), 0.4, None),  # right arc: centre on the right
        (PATHS["s_curve"], 0.2, None),
        (PATHS["corners"], 0.9, (-1.0, 0.0)),
    ],
)
def test_sign_convention(path: Path, s: float, left: tuple[float, float] | None) -> None:
    x, y = path.point(s)
    if left is None:
        left = left_normal(path.heading(s))
    pos = path.project(x + 0.02 * left[0], y + 0.02 * left[1])
    neg = path.project(x - 0.02 * left[0], y - 0.02 * left[1])
    assert pos.lateral == pytest.approx(0.02, abs=1e-6)
    assert neg.lateral == pytest.approx(-0.02, abs=1e-6)


def test_sign_convention_from_geometry() -> None:
    left, right = ArcPath(radius=0.5, angle_deg=90.0), ArcPath(radius=0.5, angle_deg=-90.0)
    assert left.project(0.2, 0.2).lateral > 0.0  # between the path and the centre (0, 0.5)
    assert right.project(0.2, -0.2).lateral < 0.0  # between the path and the centre (0, -0.5)
    assert left.project(0.6, -0.1).lateral < 0.0  # outside the circle
    assert right.project(0.6, 0.1).lateral > 0.0
    wave = PATHS["s_curve"]  # crest at (0.2, 0.1), trough at (0.6, -0.1), travelling +x
    assert wave.project(0.2, 0.13).lateral == pytest.approx(0.03, abs=1e-6)
    assert wave.project(0.6, -0.13).lateral == pytest.approx(-0.03, abs=1e-6)


def test_arc_centre_uses_hint() -> None:
    path = ArcPath(radius=0.5, angle_deg=180.0)
    assert path.project(0.0, 0.5) == pytest.approx((0.0, 0.5, 0.0))
    pr = path.project(0.0, 0.5, hint=0.3)
    assert (pr.s, pr.lateral) == pytest.approx((0.3, 0.5))
    assert_round_trip(path, 0.0, 0.5, pr)
    right = ArcPath(radius=0.5, angle_deg=-180.0).project(0.0, -0.5, hint=10.0)
    assert (right.s, right.lateral) == pytest.approx((0.5 * math.pi, -0.5))


def test_polyline_corner_wedge() -> None:
    """Outside a corner the closest point is the corner; the heading is perpendicular to the
    offset, between the two segments' headings."""
    path = PATHS["corners"]  # turns left by 90 deg at (0.6, 0), s = 0.6
    pr = path.project(0.7, -0.1)
    assert pr.s == pytest.approx(0.6)
    assert pr.lateral == pytest.approx(-math.hypot(0.1, 0.1))
    assert pr.heading == pytest.approx(math.pi / 4)
    inner = path.project(0.55, 0.02)  # inside the corner: nearer the first segment
    assert (inner.s, inner.lateral, inner.heading) == pytest.approx((0.55, 0.02, 0.0))


# --- extrapolation --------------------------------------------------------------------


@pytest.mark.parametrize("name", PATHS)
def test_extrapolation_along_end_tangents(name: str) -> None:
    path = PATHS[name]
    h0, h1 = path.heading(0.0), path.heading(path.length)
    ex, ey = path.point(path.length)
    for d in [0.01, 0.3, 2.0]:
        assert path.point(-d) == pytest.approx((-d * math.cos(h0), -d * math.sin(h0)), abs=1e-12)
        assert path.point(path.length + d) == pytest.approx(
            (ex + d * math.cos(h1), ey + d * math.sin(h1)), abs=1e-12
        )
        assert path.heading(-d) == h0
        assert path.heading(path.length + d) == pytest.approx(h1, abs=1e-15)
    beyond = path.project(*offset_point(path, path.length + 0.2, 0.01))
    assert (beyond.s, beyond.lateral) == pytest.approx((path.length + 0.2, 0.01), abs=1e-9)
    before = path.project(*offset_point(path, -0.2, -0.01))
    assert (before.s, before.lateral) == pytest.approx((-0.2, -0.01), abs=1e-9)


# --- hints ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", POLYLINES)
@settings(max_examples=100, deadline=None)
@given(fs=st.floats(-0.1, 1.1), fl=st.floats(-1.0, 1.0), dh=st.floats(-0.03, 0.03))
def test_hint_gives_global_answer(name: str, fs: float, fl: float, dh: float) -> None:
    path = PATHS[name]
    s = fs * path.length
    x, y = offset_point(path, s, fl * NEAR)
    assert path.project(x, y, hint=s + dh) == path.project(x, y)


@pytest.mark.parametrize("name", ["s_curve", "corners"])
def test_far_hint_still_finds_global_answer(name: str) -> None:
    """On paths with no other local minimum of the distance: the walk from a far hint either
    descends to the answer or (after 64 segments) falls back to the global search."""
    path = PATHS[name]
    x, y = offset_point(path, 0.9 * path.length, 0.01)
    for hint in [-5.0, 0.0, 0.1, path.length + 3.0]:
        assert path.project(x, y, hint=hint) == path.project(x, y)


def test_hint_keeps_the_local_branch() -> None:
    """Where the path passes itself, the hint decides which branch a point belongs to."""
    path = WaypointPath(points=[(0, 0), (1, 0), (1, 0.5), (0.5, 0.5), (0.5, -0.5)], smoothing=0)
    # (0.52, 0.01) is 0.01 m from the first leg (s = 0.52) and 0.02 m from the last one
    assert path.project(0.52, 0.01).s == pytest.approx(0.52)
    last = path.project(0.52, 0.01, hint=2.45)  # coming down the last leg (x = 0.5, s >= 2)
    assert (last.s, last.lateral) == pytest.approx((2.49, 0.02))


@pytest.mark.parametrize("name", PATHS)
def test_tracking_with_chained_hints(name: str) -> None:
    """A wobbly follower, one projection per control step with the previous s as hint."""
    path = PATHS[name]
    s_prev = None
    for t in np.linspace(-0.05, path.length + 0.05, 800):
        x, y = offset_point(path, float(t), 0.02 * math.sin(40.0 * t))
        pr = path.project(x, y, hint=s_prev)
        if name == "circle":  # the global answer may jump to the other side of the seam
            assert pr.s == pytest.approx(t, abs=1e-9)
        else:
            assert pr == path.project(x, y)
        s_prev = pr.s


# --- sampling and start ---------------------------------------------------------------


@pytest.mark.parametrize("name", PATHS)
@pytest.mark.parametrize("spacing", [0.01, 0.037])
def test_sample_spacing_and_ends(name: str, spacing: float) -> None:
    path = PATHS[name]
    pts = path.sample(spacing)
    assert pts.shape == (math.ceil(path.length / spacing) + 1, 2)
    assert pts[0] == pytest.approx((0.0, 0.0), abs=1e-15)
    assert pts[-1] == pytest.approx(path.point(path.length), abs=1e-12)
    step = np.hypot(*np.diff(pts, axis=0).T)
    assert np.all(step <= spacing + 1e-12)
    if name not in ("corners", "waypoints_tight"):  # chords of equal arc steps: nearly equal
        assert np.all(step >= 0.99 * path.length / (len(pts) - 1))
    assert len(path.sample()) == math.ceil(path.length / 0.01) + 1


@pytest.mark.parametrize("name", PATHS)
def test_start_pose(name: str) -> None:
    path = PATHS[name]
    x, y, h = path.start_pose()
    assert (x, y) == (0.0, 0.0)
    assert h == path.heading(0.0)
    assert -math.pi < h <= math.pi


def test_heading_is_continuous_and_unwrapped() -> None:
    arc = PATHS["arc_right"]
    s = np.linspace(0.0, arc.length, 1001)
    h = np.array([arc.heading(float(si)) for si in s])
    assert np.all(np.diff(h) < 0.0)  # a right turn: heading decreases ...
    assert h[-1] == pytest.approx(-1.5 * math.pi)  # ... past -pi without a jump
    loop = WaypointPath(
        points=[(0, 0), (1, 0), (1, 1), (0, 1), (0, 0.1), (0.9, 0.1)], smoothing=0.7
    )
    hs = np.array([loop.heading(float(si)) for si in np.arange(0.0, loop.length, 1e-3)])
    assert np.max(np.abs(np.diff(hs))) < 0.05
    assert hs[-1] - hs[0] == pytest.approx(2 * math.pi, abs=0.05)  # one full left turn


# --- validation and factory -----------------------------------------------------------

BAD: list[tuple[Callable[[], object], str]] = [
    (lambda: StraightPath(length=0.0), "length"),
    (lambda: StraightPath(length=-1.0), "length"),
    (lambda: StraightPath(length=math.nan), "length"),
    (lambda: StraightPath(length="1"), "length"),  # type: ignore[arg-type]
    (lambda: StraightPath(length=True), "length"),
    (lambda: StraightPath(length=1.0, heading_deg=math.inf), "heading_deg"),
    (lambda: ArcPath(radius=0.0, angle_deg=90.0), "radius"),
    (lambda: ArcPath(radius=0.5, angle_deg=0.0), "angle_deg"),
    (lambda: ArcPath(radius=0.5, angle_deg=361.0), "angle_deg"),
    (lambda: SCurvePath(amplitude=0.1, wavelength=0.0, length=1.0), "wavelength"),
    (lambda: SCurvePath(amplitude=0.1, wavelength=1.0, length=-2.0), "length"),
    (lambda: SCurvePath(amplitude=math.nan, wavelength=1.0, length=1.0), "amplitude"),
    (lambda: SCurvePath(amplitude=0.1, wavelength=1.0, length=1e4), "too long"),
    (lambda: WaypointPath(points=[(0.0, 0.0)]), "at least 2"),
    (lambda: WaypointPath(points=[(0, 0), (1, 0), (1, 0), (2, 1)]), "coincide"),
    (lambda: WaypointPath(points=[(0, 0), (math.nan, 1.0)]), "finite"),
    (lambda: WaypointPath(points=[(0, 0, 0), (1, 1, 1)]), "pairs"),
    (lambda: WaypointPath(points=[(0, 0), (1,)]), "pairs"),
    (lambda: WaypointPath(points="abc"), "pairs"),
    (lambda: WaypointPath(points=[(0, 0), (1, 0), (0.5, 0)]), "U-turn"),
    (lambda: WaypointPath(points=[(0, 0), (1, 0)], smoothing=1.5), "smoothing"),
    (lambda: WaypointPath(points=[(0, 0), (1, 0)], smoothing=-0.1), "smoothing"),
    (lambda: PATHS["straight"].sample(0.0), "spacing"),
]


@pytest.mark.parametrize(("build", "match"), BAD)
def test_bad_arguments_raise_value_error(build: Callable[[], object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        build()


def test_constructor_arguments_are_keyword_only() -> None:
    with pytest.raises(TypeError):
        StraightPath(1.0)  # type: ignore[call-arg]


def test_make_path_dispatch() -> None:
    cases: list[tuple[str, dict[str, object], type[Path]]] = [
        ("straight", {"length": 1.0, "heading_deg": 10.0}, StraightPath),
        ("arc", {"radius": 0.5, "angle_deg": -60.0}, ArcPath),
        ("s_curve", {"amplitude": 0.1, "wavelength": 1.0, "length": 1.5}, SCurvePath),
        ("waypoints", {"points": [[0, 0], [1, 0], [1, 1]], "smoothing": 0.0}, WaypointPath),
    ]
    for kind, params, cls in cases:
        path = make_path(kind, **params)
        assert type(path) is cls
        assert np.array_equal(path.sample(0.05), cls(**params).sample(0.05))
    assert make_path("arc", radius=0.5, angle_deg=-60.0).length == pytest.approx(0.5 * math.pi / 3)
    assert make_path("waypoints", points=[[0, 0], [1, 0], [1, 1]], smoothing=0.0).length == 2.0


@pytest.mark.parametrize(
    ("kind", "params", "match"),
    [
        ("spiral", {}, "unknown path kind 'spiral'"),
        ("straight", {}, "bad parameters .*length"),
        ("arc", {"radius": 0.5, "angle": 90.0}, "bad parameters"),
        ("arc", {"radius": 0.5, "angle_deg": 0.0}, "angle_deg"),
    ],
)
def test_make_path_errors(kind: str, params: dict[str, object], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        make_path(kind, **params)
