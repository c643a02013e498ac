"""Ground that tests legs: rough heightfields, bars or stairs across the path, inclines.

Three generators, pure functions of their numbers (no MuJoCo, no arena state), used by
:func:`roachevo.sim.arenas.make_terrain` and :func:`roachevo.sim.arenas.arena_xml`:

- :func:`rough_heights`: a stationary Gaussian random field with a Gaussian autocorrelation
  ``C(r) = sigma^2 exp(-r^2 / l^2)`` (``l`` = correlation length: the correlation falls to
  1/e at ``r = l``), built by spectral synthesis: the Fourier coefficients of white noise
  (drawn directly, complex Gaussian with the Hermitian symmetry of a real field's FFT, which
  saves the forward transform) multiplied by the square root of the Gaussian power spectrum,
  ``exp(-k^2 l^2 / 8)``, then one inverse real FFT. That is Gaussian-filtered white noise
  (kernel std ``l / 2``), periodic over an FFT grid at least as large as the map (a periodic
  field is still stationary; only the map's opposite edges correlate). Scaled so that
  max |height| = amplitude: the RMS height is then about amplitude / 4.5 on the default 3 m
  map (the peak of a Gaussian field over ~10^4 correlation areas is 4-4.5 sigma). The default
  301 x 301 map costs a few ms (see docs/simulation.md, "Ground that tests legs").
- :class:`Steps` / :func:`step_layout`: a floor height that depends on x only, piecewise
  constant: ``bars`` (up by ``height`` for ``depth`` metres, every ``spacing`` metres from
  ``start``) or ``stairs`` (up by ``height`` every ``spacing`` metres from ``start``). The
  arena builds each raised interval as one static **box geom** on the plane, spanning the
  arena's width, rather than a heightfield: a box has exact vertical faces and sharp edges
  (a heightfield turns every edge into a one-cell ramp, 63 degrees for a 1 cm step on a 5 mm
  grid), box contacts are analytic (cheaper than heightfield prisms), and there is no grid
  to store or fill. :meth:`Steps.height` is the same step function, exact away from the edges
  (it agrees with ``mujoco.mj_ray``; tested).
- :func:`slope_gravity`: an incline of ``angle`` degrees (positive = uphill along +x) made by
  tilting gravity over the flat plane: ``g = 9.81 (-sin a, 0, -cos a)`` m/s^2. In the
  incline's frame that is exactly an infinite inclined plane (friction cones, contacts and
  inertia are frame-independent), it costs nothing, the floor's height stays 0, so every
  metric, the initial clearance and the failure checks (flip, |z| > 1 m) are measured in the
  incline's frame; a heightfield incline would meet the 1 m height check after 1.7 m at
  30 degrees and add a grid. The incline rises along world +x whatever the path's heading.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
StepProfile = Literal["bars", "stairs"]

GRAVITY = 9.81  # m/s^2, MuJoCo's default |gravity|
STEP_RGBA = "0.5 0.55 0.6 1"


def _fft_size(n: int) -> int:
    """Smallest even 2^a 3^b 5^c >= n (sizes numpy's FFT computes fastest)."""
    size = n + n % 2
    while True:
        m = size
        for p in (2, 3, 5):
            while m % p == 0:
                m //= p
        if m == 1:
            return size
        size += 2


def _white_spectrum(rng: np.random.Generator, m: int) -> NDArray[np.complex128]:
    """``np.fft.rfft2`` of an (m, m) white noise, m even, drawn directly in Fourier space:
    independent complex Gaussians, except that the columns kx = 0 and kx = Nyquist are
    Hermitian along ky (row m - i = conj(row i); rows 0 and m / 2 real), as a real field's."""
    half = m // 2
    real = rng.standard_normal((m, half + 1))
    imag = rng.standard_normal((m, half + 1))
    spectrum = np.empty((m, half + 1), dtype=np.complex128)
    spectrum.real = real * (m / math.sqrt(2.0))
    spectrum.imag = imag * (m / math.sqrt(2.0))
    for j in (0, half):
        column = spectrum[:, j]
        column[half + 1 :] = np.conj(column[1:half][::-1])
        column[0], column[half] = m * real[0, j], m * real[half, j]
    return spectrum


def rough_heights(
    size: float, resolution: float, amplitude: float, correlation_length: float, seed: int
) -> FloatArray:
    """(n, n) heights [m] of a Gaussian random field, n = round(size / resolution) + 1.

    ``heights[r, c]`` is at x = -size/2 + c resolution, y = -size/2 + r resolution (MuJoCo's
    layout); max |height| = ``amplitude`` [m]; autocorrelation ``exp(-r^2 / l^2)`` with
    ``l = correlation_length`` [m]. Deterministic in ``seed`` (``np.random.default_rng``).
    """
    n = round(size / resolution) + 1
    m = _fft_size(n)
    spectrum = _white_spectrum(np.random.default_rng(seed), m)
    ky = 2.0 * math.pi * np.fft.fftfreq(m, d=resolution)  # rows: y
    kx = 2.0 * math.pi * np.fft.rfftfreq(m, d=resolution)  # columns: x
    c = correlation_length * correlation_length / 8.0
    spectrum *= np.exp(-c * ky * ky)[:, None]
    spectrum *= np.exp(-c * kx * kx)[None, :]
    z = np.fft.irfft2(spectrum, s=(m, m))[:n, :n]
    peak = float(np.abs(z).max())
    return np.ascontiguousarray(z * (amplitude / peak if peak > 0.0 else 0.0))


@dataclass(frozen=True)
class Steps:
    """A piecewise-constant floor height [m] along x, 0 outside ``|y| <= half_width``.

    ``levels[i]`` is the height for ``edges[i - 1] <= x < edges[i]`` (``levels[0]`` = 0 before
    the first edge, the last level after the last edge).
    """

    edges: tuple[float, ...]
    levels: tuple[float, ...]
    half_width: float

    def height(self, x: float, y: float) -> float:
        """Floor height [m] at world (x, y)."""
        if abs(y) > self.half_width:
            return 0.0
        return self.levels[bisect_right(self.edges, x)]

    def height_many(self, x: FloatArray, y: FloatArray) -> FloatArray:
        """Vectorised :meth:`height` over arrays of x and y (same shape)."""
        x = np.asarray(x, dtype=float)
        index = np.searchsorted(np.asarray(self.edges), x, side="right")
        z = np.asarray(self.levels)[index]
        return np.where(np.abs(np.asarray(y, dtype=float)) > self.half_width, 0.0, z)

    def boxes(self) -> list[tuple[float, float, float]]:
        """``(x_start, x_end, top)`` [m] of every raised interval: one box geom each."""
        return [
            (self.edges[i - 1], self.edges[i], self.levels[i])
            for i in range(1, len(self.edges))
            if self.levels[i] > 0.0
        ]

    def boxes_xml(self, name: str, surface: str) -> str:
        """Static box geoms (MJCF) standing on the plane z = 0, named ``{name}_step{i}``."""
        parts = []
        for i, (x0, x1, top) in enumerate(self.boxes()):
            size = f"{(x1 - x0) / 2!r} {self.half_width!r} {top / 2!r}"
            parts.append(
                f'<geom name="{name}_step{i}" type="box" pos="{(x0 + x1) / 2!r} 0 {top / 2!r}" '
                f'size="{size}" {surface} rgba="{STEP_RGBA}"/>'
            )
        return "".join(parts)


def step_layout(
    profile: StepProfile, height: float, spacing: float, depth: float, start: float, size: float
) -> Steps:
    """The bars or stairs of a ``size`` x ``size`` m arena centred on the origin [m].

    ``bars``: the floor is ``height`` high on ``[start + k spacing, start + k spacing + depth)``
    for every bar that ends inside the arena, 0 elsewhere. ``stairs``: the floor rises by
    ``height`` at every ``start + k spacing`` inside the arena (``depth`` unused), and drops
    back to 0 at the arena's edge ``x = size / 2``.
    """
    half = size / 2.0
    edges: list[float] = []
    levels: list[float] = [0.0]
    k = 0
    while True:
        x0 = start + k * spacing
        if profile == "bars":
            if x0 + depth > half:
                break
            edges += [x0, x0 + depth]
            levels += [height, 0.0]
        else:
            if x0 >= half:
                break
            edges.append(x0)
            levels.append((k + 1) * height)
        k += 1
    if profile == "stairs" and edges:
        edges.append(half)
        levels.append(0.0)
    return Steps(tuple(edges), tuple(levels), half)


def slope_gravity(angle_deg: float) -> tuple[float, float, float]:
    """Gravity [m/s^2] that makes the plane z = 0 an incline rising at ``angle_deg`` along +x."""
    a = math.radians(angle_deg)
    return (-GRAVITY * math.sin(a), 0.0, -GRAVITY * math.cos(a))
