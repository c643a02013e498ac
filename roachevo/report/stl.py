"""Binary STL of a leg-tip primitive or a C-leg, written with numpy (no mesh library).

The tip is centred on the origin with the leg axis along z, in the sizes of
:func:`roachevo.design.record.tip_volume`:

- ``cube``: a box ``width`` (x) x ``width`` (y) x ``height`` (z), 12 triangles;
- ``cylinder``: diameter ``width``, length ``height`` along z, ``segments`` sides,
  ``4 * segments`` triangles;
- ``sphere``: diameter ``height``, a UV sphere of ``segments`` meridians and
  ``segments / 2`` parallels, ``segments * (segments - 2)`` triangles;
- ``capsule``: diameter ``width``, overall length ``height`` along z: a ``segments``-sided
  tube closed by two UV hemispheres, ``segments ** 2`` triangles (the sphere's when
  ``width == height``);
- ``ellipsoid``: the UV sphere scaled to semi-axes ``width / 2``, ``width / 2``, ``height / 2``.

:func:`write_leg_stl` writes a C-leg's arc the same way (:func:`c_leg_mesh`: the capsule's
tube bent along the arc, with hemispherical ends; its volume is ``c_leg_volume`` less the
faceting error).

Meshes are closed (every edge is shared by exactly two triangles, traversed once in each
direction) and wound counter-clockwise seen from outside, so the facet normals point outwards
and the divergence theorem gives the enclosed volume (:func:`enclosed_volume`). The polygonal
cylinder and sphere are inscribed in the true shapes: their volume is short by the faceting
error (0.16 % for a 64-sided cylinder, 0.5 % for a 64 x 32 sphere). A cylinder's or sphere's
bounding box still equals the true one when ``segments`` is a multiple of 4.

File layout (little-endian): an 80-byte header (never starting with ``solid``), a uint32
triangle count, then per triangle a float32 normal, three float32 vertices and a uint16 zero.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

UNIT_SCALE = {"m": 1.0, "mm": 1000.0}
DEFAULT_SEGMENTS = 64
_RECORD = np.dtype([("normal", "<f4", (3,)), ("vertices", "<f4", (3, 3)), ("attr", "<u2")])


def box_mesh(x: float, y: float, z: float) -> tuple[FloatArray, IntArray]:
    """Vertices (8, 3) and faces (12, 3) of a centred box of sides ``x``, ``y``, ``z``."""
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    vertices = signs * (x / 2, y / 2, z / 2)
    # vertex index = 4 i + 2 j + k with i, j, k in {0, 1} for -/+ on x, y, z
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    faces = [(a, b, c) for a, b, c, d in quads] + [(a, c, d) for a, b, c, d in quads]
    return vertices, np.array(faces, dtype=np.int64)


def cylinder_mesh(diameter: float, length: float, segments: int) -> tuple[FloatArray, IntArray]:
    """A centred ``segments``-sided prism inscribed in the cylinder, axis along z."""
    n = segments
    angle = 2.0 * math.pi * np.arange(n) / n
    ring = np.stack([np.cos(angle), np.sin(angle)], axis=1) * (diameter / 2)
    bottom = np.column_stack([ring, np.full(n, -length / 2)])
    top = np.column_stack([ring, np.full(n, length / 2)])
    centres = np.array([[0.0, 0.0, -length / 2], [0.0, 0.0, length / 2]])
    vertices = np.vstack([bottom, top, centres])
    i = np.arange(n)
    j = (i + 1) % n
    low, high = 2 * n, 2 * n + 1
    faces = np.vstack(
        [
            np.column_stack([i, j, n + j]),  # sides, two triangles per quad
            np.column_stack([i, n + j, n + i]),
            np.column_stack([np.full(n, low), j, i]),  # bottom cap, seen from below
            np.column_stack([np.full(n, high), n + i, n + j]),  # top cap
        ]
    )
    return vertices, faces.astype(np.int64)


def sphere_mesh(diameter: float, segments: int) -> tuple[FloatArray, IntArray]:
    """A centred UV sphere: ``segments`` meridians, ``segments // 2`` latitude bands."""
    n_lon, n_lat = segments, segments // 2
    polar = math.pi * np.arange(1, n_lat) / n_lat  # the rings between the poles
    azimuth = 2.0 * math.pi * np.arange(n_lon) / n_lon
    pp, aa = np.meshgrid(polar, azimuth, indexing="ij")
    rings = np.stack([np.sin(pp) * np.cos(aa), np.sin(pp) * np.sin(aa), np.cos(pp)], axis=-1)
    r = diameter / 2
    vertices = np.vstack([rings.reshape(-1, 3), [[0, 0, 1], [0, 0, -1]]]) * r
    north, south = len(vertices) - 2, len(vertices) - 1
    i = np.arange(n_lon)
    j = (i + 1) % n_lon
    faces = [np.column_stack([np.full(n_lon, north), i, j])]
    for band in range(n_lat - 2):
        a, b = band * n_lon + i, band * n_lon + j
        c, d = a + n_lon, b + n_lon
        faces += [np.column_stack([a, c, d]), np.column_stack([a, d, b])]
    last = (n_lat - 2) * n_lon
    faces.append(np.column_stack([np.full(n_lon, south), last + j, last + i]))
    return vertices, np.vstack(faces).astype(np.int64)


def tube_mesh(
    centres: FloatArray, tangents: FloatArray, normal: FloatArray, radius: float, segments: int
) -> tuple[FloatArray, IntArray]:
    """A tube of ``radius`` around a planar centre line, closed by hemispheres: a sphere
    swept along ``centres`` (K, 3) with unit ``tangents`` (K, 3); ``normal`` is the unit
    normal of the line's plane. Each station and each of the ``segments / 4 - 1`` latitude
    rings of a cap is a ring of ``segments`` vertices; a pole closes each cap."""
    angle = 2.0 * math.pi * np.arange(segments) / segments
    cos, sin = np.cos(angle)[:, None], np.sin(angle)[:, None]
    lat = 0.5 * math.pi * np.arange(1, segments // 4) / (segments // 4)  # pole -> equator

    def ring(centre: FloatArray, tangent: FloatArray, rho: float) -> FloatArray:
        return np.asarray(centre + rho * (cos * normal + sin * np.cross(tangent, normal)))

    t0, t1, c0, c1 = tangents[0], tangents[-1], centres[0], centres[-1]
    rings = [ring(c0 - radius * math.cos(a) * t0, t0, radius * math.sin(a)) for a in lat]
    rings += [ring(c, t, radius) for c, t in zip(centres, tangents, strict=True)]
    rings += [ring(c1 + radius * math.cos(a) * t1, t1, radius * math.sin(a)) for a in lat[::-1]]
    poles = np.array([c0 - radius * t0, c1 + radius * t1])
    vertices = np.vstack([*rings, poles])
    n, count = segments, len(rings)
    i = np.arange(n)
    j = (i + 1) % n
    faces = [np.column_stack([np.full(n, count * n), j, i])]  # the start pole's fan
    for k in range(count - 1):
        a, b = k * n + i, k * n + j
        faces += [np.column_stack([a, b, b + n]), np.column_stack([a, b + n, a + n])]
    last = (count - 1) * n
    faces.append(np.column_stack([np.full(n, count * n + 1), last + i, last + j]))
    faces_array = np.vstack(faces).astype(np.int64)
    if enclosed_volume(vertices[faces_array]) < 0.0:  # wound inwards: turn every triangle
        faces_array = faces_array[:, ::-1].copy()
    return vertices, faces_array


def capsule_mesh(diameter: float, length: float, segments: int) -> tuple[FloatArray, IntArray]:
    """A centred capsule along z, ``length`` overall (caps included), inscribed polygonal."""
    half = (length - diameter) / 2.0
    if half <= 0.0:  # a ball (as the simulated tip is)
        return sphere_mesh(diameter, segments)
    centres = np.array([[0.0, 0.0, -half], [0.0, 0.0, half]])
    tangents = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    return tube_mesh(centres, tangents, np.array([1.0, 0.0, 0.0]), diameter / 2.0, segments)


def c_leg_mesh(
    arc_radius: float, arc_angle: float, thickness: float, segments: int
) -> tuple[FloatArray, IntArray]:
    """A C-leg's arc (:mod:`roachevo.sim.legs_mjcf`): it starts at the origin heading down
    (-z) and bends towards +x in the x-z plane, centre at (``arc_radius``, 0, 0); a tube of
    diameter ``thickness`` with hemispherical ends, one station per 2 pi / ``segments`` rad."""
    stations = max(2, math.ceil(arc_angle / (2.0 * math.pi) * segments) + 1)
    a = np.linspace(0.0, arc_angle, stations)
    zero = np.zeros_like(a)
    centres = np.column_stack([arc_radius * (1.0 - np.cos(a)), zero, -arc_radius * np.sin(a)])
    tangents = np.column_stack([np.sin(a), zero, -np.cos(a)])
    return tube_mesh(centres, tangents, np.array([0.0, 1.0, 0.0]), thickness / 2.0, segments)


def tip_mesh(
    primitive: str, height: float, width: float, segments: int = DEFAULT_SEGMENTS
) -> tuple[FloatArray, IntArray]:
    """The tip primitive as an indexed mesh (vertices in the units of height and width)."""
    if segments < 8 or segments % 4:
        raise ValueError(f"segments must be a multiple of 4 and >= 8, got {segments}")
    if primitive == "cube":
        return box_mesh(width, width, height)
    if primitive == "cylinder":
        return cylinder_mesh(width, height, segments)
    if primitive == "sphere":
        return sphere_mesh(height, segments)
    if primitive == "capsule":
        return capsule_mesh(min(width, height), height, segments)
    if primitive == "ellipsoid":
        vertices, faces = sphere_mesh(1.0, segments)
        return vertices * (width, width, height), faces
    raise ValueError(f"unknown primitive {primitive!r}")


def stl_bytes(vertices: FloatArray, faces: IntArray, header: str) -> bytes:
    """A binary STL of the mesh; facet normals from the (outward) winding."""
    tris = vertices[faces]
    normal = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    records = np.zeros(len(tris), dtype=_RECORD)
    records["normal"] = normal / np.where(length > 0.0, length, 1.0)
    records["vertices"] = tris
    text = header.encode("ascii", "replace")[:80]
    if text.lower().startswith(b"solid"):
        text = b"binary " + text[:73]
    return text.ljust(80, b" ") + np.uint32(len(tris)).tobytes() + records.tobytes()


def write_tip_stl(
    path: str | Path,
    primitive: str,
    height: float,
    width: float,
    units: str = "m",
    segments: int = DEFAULT_SEGMENTS,
) -> int:
    """Write the tip (sizes in m) to ``path`` in ``units`` (``m`` or ``mm``); triangle count."""
    if units not in UNIT_SCALE:
        raise ValueError(f"units must be one of {', '.join(UNIT_SCALE)}, got {units!r}")
    scale = UNIT_SCALE[units]
    vertices, faces = tip_mesh(primitive, height * scale, width * scale, segments)
    header = f"roachevo tip, units {units}: {primitive} height {height:.6g} m width {width:.6g} m"
    Path(path).write_bytes(stl_bytes(vertices, faces, header))
    return len(faces)


def write_leg_stl(
    path: str | Path,
    arc_radius: float,
    arc_angle: float,
    thickness: float,
    units: str = "m",
    segments: int = DEFAULT_SEGMENTS,
) -> int:
    """Write a C-leg's arc (sizes in m, see :func:`c_leg_mesh`) to ``path`` in ``units``;
    the triangle count."""
    if units not in UNIT_SCALE:
        raise ValueError(f"units must be one of {', '.join(UNIT_SCALE)}, got {units!r}")
    if segments < 8 or segments % 4:
        raise ValueError(f"segments must be a multiple of 4 and >= 8, got {segments}")
    scale = UNIT_SCALE[units]
    vertices, faces = c_leg_mesh(arc_radius * scale, arc_angle, thickness * scale, segments)
    header = (
        f"roachevo C-leg, units {units}: arc radius {arc_radius:.6g} m angle {arc_angle:.6g} "
        f"rad thickness {thickness:.6g} m"
    )
    Path(path).write_bytes(stl_bytes(vertices, faces, header))
    return len(faces)


def read_stl(path: str | Path) -> tuple[str, FloatArray, FloatArray]:
    """(header, normals (F, 3), triangles (F, 3, 3)) of a binary STL file."""
    data = Path(path).read_bytes()
    if len(data) < 84:
        raise ValueError(f"{path}: too short for a binary STL")
    count = int(np.frombuffer(data, "<u4", 1, 80)[0])
    if len(data) != 84 + count * _RECORD.itemsize:
        raise ValueError(f"{path}: {len(data)} bytes, expected {84 + count * _RECORD.itemsize}")
    records = np.frombuffer(data, _RECORD, count, 84)
    header = data[:80].decode("ascii", "replace").rstrip()
    return header, records["normal"].astype(float), records["vertices"].astype(float)


def enclosed_volume(triangles: FloatArray) -> float:
    """Volume enclosed by a closed, outward-wound triangle soup (divergence theorem)."""
    a, b, c = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
