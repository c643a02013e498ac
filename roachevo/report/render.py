"""``roachevo render``: replay a stored evaluation exactly and draw it headless with MuJoCo.

Pipeline: :func:`~roachevo.report.export.choose_evaluation` picks the stored row;
:func:`~roachevo.report.export.replay_evaluation` re-runs it from the run's spec with the
row's own seeds (the same call the run made, so the objective must come out bit for bit; a
difference is reported as a warning); :func:`visual_model` compiles the same walker with the
path drawn and render-only extras (sky, checkered floor, lights; no change to any dynamics);
the recorded ``qpos`` of the first episode is then drawn frame by frame with
``mujoco.Renderer``.

GL backend (MuJoCo and PyOpenGL choose theirs when first imported, so this happens before
:mod:`mujoco` is imported here): :func:`ensure_gl` tries ``$MUJOCO_GL`` if set, else ``egl``
then ``osmesa``, each in a fresh Python subprocess that renders a tiny scene; the first that
works is exported as ``MUJOCO_GL`` and ``PYOPENGL_PLATFORM``. If :mod:`mujoco` was already
imported with another backend (e.g. in a notebook), its context class is switched to the
chosen one, provided PyOpenGL has not yet been bound to a different platform.
"""

from __future__ import annotations

import functools
import importlib
import math
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from roachevo.report.export import (
    ChosenEvaluation,
    Replay,
    ReportError,
    choose_evaluation,
    replay_evaluation,
)

HEADLESS_HELP = (
    "cannot render headless: install libegl1 libegl-mesa0 libgl1-mesa-dri (EGL) "
    "or libosmesa6 (OSMesa)"
)
BACKENDS = ("egl", "osmesa")
SUFFIXES = (".png", ".gif", ".mp4")
TRACK_DISTANCE = 0.42  # m, camera to torso
TRACK_ELEVATION = -22.0  # deg, looking down
TRACK_AZIMUTH = 35.0  # deg from straight behind, so the legs on one side show
SMOOTHING = 0.25  # s, half-width of the moving average of the followed pose
LR = ("left", "right")
_PROBE = """
import mujoco
m = mujoco.MjModel.from_xml_string(
    '<mujoco><worldbody><light pos="0 0 1"/><geom size="0.1" rgba="1 0 0 1"/></worldbody>'
    '</mujoco>')
d = mujoco.MjData(m)
mujoco.mj_forward(m, d)
with mujoco.Renderer(m, 16, 16) as r:
    r.update_scene(d)
    assert r.render().any()
"""
Image = NDArray[np.uint8]


class HeadlessGLError(ReportError):
    """No OpenGL backend can render off-screen here."""


def _probe(backend: str) -> bool:
    """Whether ``backend`` renders a tiny scene in a fresh Python process."""
    env = {k: v for k, v in os.environ.items() if k != "PYOPENGL_PLATFORM"}
    env["MUJOCO_GL"] = backend
    if backend in BACKENDS:
        env["PYOPENGL_PLATFORM"] = backend
    try:
        done = subprocess.run(
            [sys.executable, "-c", _PROBE], env=env, capture_output=True, timeout=120
        )
    except (OSError, subprocess.TimeoutExpired):
        return False
    return done.returncode == 0


def _activate(backend: str) -> None:
    """Make this process use ``backend``, before or after :mod:`mujoco` was imported."""
    os.environ["MUJOCO_GL"] = backend
    if backend in BACKENDS:
        os.environ["PYOPENGL_PLATFORM"] = backend
    if "mujoco" not in sys.modules:
        return
    from mujoco.rendering.classic import gl_context

    if getattr(gl_context, "_MUJOCO_GL", backend) == backend or backend not in BACKENDS:
        return
    platform = sys.modules.get("OpenGL.platform")
    bound = type(getattr(platform, "PLATFORM", None)).__module__.rsplit(".", 1)[-1]
    if platform is not None and bound != backend:
        raise HeadlessGLError(
            f"OpenGL was already set up for {bound!r} in this process; start Python with "
            f"MUJOCO_GL={backend} PYOPENGL_PLATFORM={backend}"
        )
    gl_context.GLContext = importlib.import_module(f"mujoco.{backend}").GLContext


@functools.cache
def ensure_gl() -> str:
    """Pick a working headless GL backend (``$MUJOCO_GL``, else egl, else osmesa); its name.

    Raises :class:`HeadlessGLError` (one line, what to install) when none works.
    """
    requested = os.environ.get("MUJOCO_GL", "").strip().lower()
    for backend in (requested,) if requested else BACKENDS:
        if _probe(backend):
            _activate(backend)
            return backend
    if requested:
        raise HeadlessGLError(
            f"MUJOCO_GL={requested} cannot render here; unset it to try egl, then osmesa "
            f"({HEADLESS_HELP})"
        )
    raise HeadlessGLError(HEADLESS_HELP)


def visual_xml(xml: str, width: int, height: int) -> str:
    """roachevo's MJCF plus render-only extras: sky, checkered floor, key and fill lights."""
    root = ET.fromstring(xml)
    visual = ET.SubElement(root, "visual")
    ET.SubElement(visual, "global", offwidth=str(width), offheight=str(height))
    ET.SubElement(visual, "headlight", ambient=".25 .25 .25", diffuse=".25 .25 .25")
    asset = root.find("asset")
    assert asset is not None
    size = {"width": "512", "height": "512"}
    sky = {"type": "skybox", "builtin": "gradient", "rgb1": ".75 .85 .95", "rgb2": ".3 .35 .45"}
    ET.SubElement(asset, "texture", {**sky, **size})
    floor = {"type": "2d", "builtin": "checker", "rgb1": ".72 .74 .68", "rgb2": ".6 .63 .57"}
    ET.SubElement(asset, "texture", {"name": "floor", **floor, **size})
    ET.SubElement(
        asset, "material", name="floor", texture="floor", texrepeat="10 10", texuniform="true"
    )
    world = root.find("worldbody")
    assert world is not None
    for geom in world.iter("geom"):
        if geom.get("name") == "floor":
            geom.set("material", "floor")
            geom.attrib.pop("rgba", None)
    for light in world.findall("light"):
        light.set("diffuse", ".3 .3 .3")
        light.set("castshadow", "false")
    key = {"name": "key", "directional": "true", "pos": "0 0 3", "dir": "0.4 0.6 -0.7"}
    ET.SubElement(world, "light", {**key, "diffuse": ".45 .45 .45", "castshadow": "false"})
    return ET.tostring(root, encoding="unicode")


def visual_model(scenario: Any, design: Any, width: int, height: int) -> Any:
    """The walker with its path drawn, compiled with :func:`visual_xml`; an ``MjModel``."""
    import mujoco

    from roachevo.sim import arenas
    from roachevo.sim.walker import model_xml

    ground = arenas.make_terrain(scenario.terrain)
    points = scenario.path.sample(0.02)
    xml = model_xml(scenario.robot, design, ground, points, scenario.physics_timestep)
    model = mujoco.MjModel.from_xml_string(visual_xml(xml, width, height))
    arenas.fill_hfield(model, ground)
    model.vis.map.znear = 0.002 / model.stat.extent  # 2 mm: close-ups of small tips
    return model


@dataclass(frozen=True)
class View:
    """A free camera: what it looks at (m) and from where (deg, deg, m)."""

    lookat: tuple[float, float, float]
    azimuth: float
    elevation: float
    distance: float


def _smooth(x: NDArray[np.float64], half: int) -> NDArray[np.float64]:
    """Centred moving average over ``2 half + 1`` samples, edges padded."""
    if half < 1 or len(x) < 2:
        return x
    padded = np.pad(x, [(half, half)] + [(0, 0)] * (x.ndim - 1), mode="edge")
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    return np.apply_along_axis(lambda c: np.convolve(c, kernel, mode="valid"), 0, padded)


def yaw_of(qpos: NDArray[np.float64]) -> NDArray[np.float64]:
    """Torso heading (rad, unwrapped) per row of free-joint ``qpos``."""
    qw, qx, qy, qz = qpos[:, 3], qpos[:, 4], qpos[:, 5], qpos[:, 6]
    return np.unwrap(np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)))


def tracking_views(qpos: NDArray[np.float64], dt: float, rows: list[int]) -> list[View]:
    """Camera behind and above the torso, following its smoothed position and heading."""
    half = round(SMOOTHING / dt)
    position = _smooth(np.asarray(qpos[:, :3], dtype=float), half)
    heading = np.degrees(_smooth(yaw_of(qpos), half))
    return [
        View(
            (float(position[i, 0]), float(position[i, 1]), float(position[i, 2])),
            float(heading[i]) + TRACK_AZIMUTH,
            TRACK_ELEVATION,
            TRACK_DISTANCE,
        )
        for i in rows
    ]


def leg_box(model: Any, data: Any, leg: str) -> tuple[NDArray[np.float64], float]:
    """(centre [m], half-diagonal [m]) of a box around every geom of leg ``leg`` (the
    ``leg_<leg>`` body and its descendants: structure and tip, any shape), from the geoms'
    bounding spheres at ``data``'s kinematics."""
    import mujoco

    root = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"leg_{leg}")
    bodies = {root}
    for b in range(root + 1, model.nbody):  # MuJoCo numbers a body after its parent
        if int(model.body_parentid[b]) in bodies:
            bodies.add(b)
    geoms = [g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in bodies]
    centres, bound = data.geom_xpos[geoms], model.geom_rbound[geoms][:, None]
    low, high = (centres - bound).min(axis=0), (centres + bound).max(axis=0)
    return (low + high) / 2.0, float(np.linalg.norm(high - low) / 2.0)


def closeup_view(model: Any, qpos: NDArray[np.float64], design: Any) -> View:
    """Close to the front legs, from ahead and to the left, at the state ``qpos``: looking at
    the whole front legs (spoke or C-leg, with the tip), far enough that the nearer (left)
    one fits the 45 deg view with a margin, and no nearer than the tips' own framing (0.08 m
    + 5 x the larger of the tip's height and width)."""
    import mujoco

    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    (left, radius), (right, _) = (leg_box(model, data, f"front_{s}") for s in LR)
    x, y, z = (0.6 * left + 0.4 * right).tolist()
    yaw = float(np.degrees(yaw_of(qpos[None, :])[0]))
    distance = max(0.08 + 5.0 * max(design.height, design.width), 4.0 * radius)
    return View((x, y, z), yaw + 215.0, -12.0, distance)


def _key_direction(view: View) -> NDArray[np.float64]:
    """The key light shines from above, behind and left of the camera."""
    a, e = math.radians(view.azimuth - 40.0), math.radians(-50.0)
    return np.array([math.cos(a) * math.cos(e), math.sin(a) * math.cos(e), math.sin(e)])


def draw(
    model: Any, states: list[NDArray[np.float64]], views: list[View], width: int, height: int
) -> Iterator[Image]:
    """Render each (qpos, view) pair; yields (height, width, 3) uint8 images."""
    import mujoco

    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_LIGHT, "key")
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    with mujoco.Renderer(model, height, width) as renderer:
        for qpos, view in zip(states, views, strict=True):
            data.qpos[:] = qpos
            model.light_dir[key] = _key_direction(view)
            mujoco.mj_kinematics(model, data)
            mujoco.mj_camlight(model, data)  # lights and cameras (mj_kinematics skips them)
            camera.lookat[:] = view.lookat
            camera.azimuth, camera.elevation = view.azimuth, view.elevation
            camera.distance = view.distance
            renderer.update_scene(data, camera)
            yield renderer.render().copy()


@dataclass(frozen=True)
class RenderRequest:
    """What ``roachevo render`` was asked for."""

    run_dir: Path
    out: Path
    which: str = "best"
    closeup: bool = False
    width: int = 640
    height: int = 480
    fps: float = 30.0
    at: float | None = None  # s of simulated time for a still; None = the last frame


@dataclass(frozen=True)
class RenderResult:
    """What :func:`render_run` wrote."""

    path: Path
    frames: int
    backend: str
    chosen: ChosenEvaluation
    objective: float  # replayed
    warnings: tuple[str, ...]


def default_out(run_dir: Path, which: str, closeup: bool) -> Path:
    """``NAME-DESIGN.png`` (``NAME-DESIGN-closeup.png``) in the current directory."""
    return Path(f"{run_dir.resolve().name}-{which}{'-closeup' if closeup else ''}.png")


def check_request(request: RenderRequest) -> None:
    """Refuse, in one line, what cannot be rendered, before any work is done."""
    out, suffix = request.out, request.out.suffix.lower()
    if suffix not in SUFFIXES:
        raise ReportError(f"{out}: --out must end in {', '.join(SUFFIXES)}")
    if out.is_dir():
        raise ReportError(f"{out} is a directory; --out names the file to write")
    if request.closeup and (suffix != ".png" or request.at is not None):
        raise ReportError("--closeup is a still of the initial state: use a .png and no --at")
    if min(request.width, request.height) < 16 or max(request.width, request.height) > 4096:
        raise ReportError("--width and --height must be within 16..4096 pixels")
    if suffix == ".mp4" and (request.width % 2 or request.height % 2):
        raise ReportError("an .mp4 needs an even --width and --height")
    if not request.fps > 0.0:
        raise ReportError("--fps must be > 0")
    if suffix == ".mp4":
        try:
            importlib.import_module("imageio_ffmpeg")
        except ImportError:
            raise ReportError(
                "writing .mp4 needs imageio-ffmpeg (pip install imageio-ffmpeg); "
                "or write a .gif instead"
            ) from None


def frame_rows(steps: int, dt: float, fps: float) -> list[int]:
    """Recording rows (0..steps) nearest to t = 0, 1/fps, 2/fps, ... up to the end."""
    times = np.arange(0.0, steps * dt + 1e-9, 1.0 / fps)
    return sorted({min(steps, round(t / dt)) for t in times.tolist()})


def _plan(
    request: RenderRequest, replay: Replay, model: Any, design: Any
) -> tuple[list[Any], list[View]]:
    """The states to draw and the camera for each."""
    qpos = replay.recording.qpos
    steps, dt = len(qpos) - 1, replay.scenario.control_timestep
    if request.closeup:
        return [qpos[0]], [closeup_view(model, qpos[0], design)]
    if request.out.suffix.lower() == ".png":
        at = steps * dt if request.at is None else request.at
        rows = [min(steps, max(0, round(at / dt)))]
    else:
        rows = frame_rows(steps, dt, request.fps)
    return [qpos[i] for i in rows], tracking_views(qpos, dt, rows)


def _write(out: Path, frames: Iterator[Image], fps: float) -> int:
    """Write the frames to ``out`` (PNG: the first only) atomically; the frame count."""
    from PIL import Image as Pil

    partial = out.with_name(f".{out.stem}.partial{out.suffix}")
    suffix, count = out.suffix.lower(), 0
    try:
        if suffix == ".mp4":
            count = _write_mp4(partial, frames, fps)
        else:
            images = [Pil.fromarray(f) for f in frames]
            count = len(images)
            if suffix == ".png":
                images[0].save(partial, format="PNG")
            else:  # GIF: one adaptive palette per frame, durations in ms
                palette = [im.quantize(colors=256) for im in images]
                duration = max(20, round(1000.0 / fps))
                palette[0].save(
                    partial, format="GIF", save_all=True, append_images=palette[1:],
                    duration=duration, loop=0,
                )  # fmt: skip
        partial.replace(out)
    finally:
        partial.unlink(missing_ok=True)
    return count


def _write_mp4(path: Path, frames: Iterator[Image], fps: float) -> int:
    imageio_ffmpeg = importlib.import_module("imageio_ffmpeg")
    writer, count = None, 0
    for frame in frames:
        if writer is None:
            size = (frame.shape[1], frame.shape[0])
            writer = imageio_ffmpeg.write_frames(
                str(path), size, fps=fps, codec="libx264", macro_block_size=2, quality=7
            )
            writer.send(None)
        writer.send(np.ascontiguousarray(frame))
        count += 1
    if writer is not None:
        writer.close()
    return count


def _checked(frames: Iterator[Image], backend: str) -> Iterator[Image]:
    """Pass frames through, refusing a blank first one (a broken GL driver)."""
    for i, frame in enumerate(frames):
        if i == 0 and int(frame.min()) == int(frame.max()):
            raise ReportError(f"the {backend} GL backend rendered a blank image")
        yield frame


def render_run(request: RenderRequest) -> RenderResult:
    """Replay the chosen evaluation of a run and write a still, a GIF or an MP4 of it."""
    check_request(request)
    chosen = choose_evaluation(request.run_dir, request.which)
    backend = ensure_gl()
    replay = replay_evaluation(chosen)
    model = visual_model(replay.scenario, chosen.design, request.width, request.height)
    states, views = _plan(request, replay, model, chosen.design)
    try:
        request.out.parent.mkdir(parents=True, exist_ok=True)
        frames = _checked(draw(model, states, views, request.width, request.height), backend)
        count = _write(request.out, frames, request.fps)
    except OSError as exc:
        raise ReportError(f"{request.out}: cannot write: {exc.strerror or exc}") from None
    warnings = (replay.warning,) if replay.warning else ()
    return RenderResult(request.out, count, backend, chosen, replay.objective, warnings)
