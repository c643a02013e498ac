"""``roachevo export``: a stored design as a standalone MJCF, a design file and a tip STL.

Records first: :func:`choose_evaluation` picks one stored evaluation row of a run (``best``:
the lowest finite objective among the search rows, earliest on ties; ``initial``: the initial
design's row; ``standard``: the standard leg's last row; ``front:K``: the search row of a
pareto run's K-th front member, see :mod:`roachevo.report.front_records`) together with the
run's validated spec; :func:`replay_evaluation` re-runs it exactly (``roachevo render`` draws
that). Writers second: :func:`robot_mjcf` (``robot.xml``), :func:`design_yaml_text`
(``design.yaml``) and :func:`roachevo.report.stl.write_tip_stl` (``tip.stl``; a C-leg's arc
as ``leg.stl``, :func:`roachevo.report.stl.write_leg_stl`).

Nothing here unpickles anything: the run is read through its ``spec.yaml`` and its SQLite
store only (never the checkpoints). MuJoCo is imported only by the functions that build a
model, so :mod:`roachevo.report.render` can pick a GL backend before it is imported.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from roachevo import __version__
from roachevo.design.constraints import check
from roachevo.design.record import Design
from roachevo.report.atlas_records import is_cell_pick, pick_cell
from roachevo.report.errors import ReportError
from roachevo.report.front_records import is_front_pick, member_row, pick_member
from roachevo.report.stl import write_leg_stl, write_tip_stl
from roachevo.sim.metrics import METRIC_UNITS
from roachevo.spec.gene_catalog import GAIT_GENES, LEG_GENES
from roachevo.spec.model import Spec
from roachevo.spec.yamlio import dump
from roachevo.store import EvaluationRow, RunDir

DESIGN_CHOICES = ("best", "initial", "standard")
"""The named choices; ``front:K`` (K from 1, a pareto run's front member) is accepted too."""
DESIGN_UNITS = {info.field: info.unit or "-" for info in LEG_GENES + GAIT_GENES}
DESIGN_NOTES = {
    "primitive": "cube | cylinder | sphere | capsule | ellipsoid",
    "height": "m, tip extent along the leg (sphere: diameter)",
    "width": "m, cube side | cylinder, capsule, ellipsoid diameter | sphere diameter",
    "mass": "kg, each redesigned tip",
    "spring_constant": "N m/rad, stiffness of each compliant hinge",
    "joints": "compliant hinges per redesigned leg (0 = rigid tip)",
    "shape": "spoke | c_leg",
    "middle": "the middle pair's legs",
    "rear": "the rear pair's legs",
} | {
    info.field: f"{info.unit}, {info.label}"
    for info in LEG_GENES + GAIT_GENES
    if info.field not in ("primitive", "height", "width", "mass", "spring_constant", "joints")
    and not info.categorical
}
_ELEVATION = "@ROACHEVO_ELEVATION@"
FloatVec = NDArray[np.float64]


@dataclass(frozen=True)
class ChosenEvaluation:
    """One stored evaluation of a run and what is needed to rebuild it."""

    run_dir: Path
    run_name: str
    spec_hash: str
    spec: Spec
    which: str  # best | initial | standard | front:K | cell:KEY
    row: EvaluationRow
    design: Design
    versions: dict[str, str] = field(default_factory=dict)


def choose_evaluation(run_dir: str | Path, which: str) -> ChosenEvaluation:
    """The stored row of ``which`` design in the run at ``run_dir``; StoreError/ReportError."""
    from roachevo.report.summary import run_best_row

    if which not in DESIGN_CHOICES and not is_front_pick(which) and not is_cell_pick(which):
        raise ReportError(
            f"--design must be one of {', '.join(DESIGN_CHOICES)}, front:K or cell:KEY, "
            f"got {which!r}"
        )
    run = RunDir.open(run_dir)
    spec = run.loaded_spec().spec
    with run.database(readonly=True) as db:
        if is_front_pick(which):
            row = member_row(db, pick_member(run, db, which))
        elif is_cell_pick(which):
            row = pick_cell(run, db, which)
        elif which == "best":
            row = run_best_row(run, db)
        else:
            rows = db.evaluations(role=which)
            row = (rows[0] if which == "initial" else rows[-1]) if rows else None
    if row is None:
        what = {"best": "no successful search evaluation"}.get(which, f"no {which} evaluation")
        raise ReportError(f"{run.path}: {what} stored yet")
    try:
        design = Design.from_dict(row.design)
    except (TypeError, ValueError) as exc:
        raise ReportError(f"{run.path}: stored design is not valid: {exc}") from None
    versions = {str(k): str(v) for k, v in (run.manifest().get("versions") or {}).items()}
    return ChosenEvaluation(run.path, run.name, run.spec_hash, spec, which, row, design, versions)


def prepare_out_dir(out: str | Path) -> Path:
    """Create ``out`` (and its parents); refuse an existing file."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise ReportError(f"{path} is a file; --out must be a directory (it is created)")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ReportError(f"{path}: cannot create the directory: {exc.strerror}") from None
    return path


def _describe(chosen: ChosenEvaluation) -> list[str]:
    """Header lines shared by the exported files."""
    row = chosen.row
    objective = f"{row.objective!r}" if math.isfinite(row.objective) else "failed"
    d = chosen.design
    return [
        f"roachevo {__version__} export of run {chosen.run_name!r}, spec hash {chosen.spec_hash}",
        f"{chosen.which} design: role {row.role}, generation {row.generation}, iteration "
        f"{row.iteration}, candidate {row.candidate}, seeds {list(row.seeds)}, "
        f"stored objective {objective}",
        f"tip: primitive {d.primitive}, height {d.height!r} m, width {d.width!r} m, mass "
        f"{d.mass!r} kg, spring_constant {d.spring_constant!r} N m/rad, joints {d.joints}",
    ]


def _start(chosen: ChosenEvaluation) -> tuple[Any, FloatVec, FloatVec]:
    """(scenario, qpos, hip targets) of the evaluated episode's initial state (first seed):
    the first recorded row of the episode, set up by roachevo's own ``simulate``."""
    from roachevo.sim.episode import simulate
    from roachevo.sim.scenario import Scenario

    scenario = Scenario.from_spec(chosen.spec)
    walker = scenario.build(chosen.design)
    seed = chosen.row.seeds[0] if chosen.row.seeds else 0
    recording = simulate(replace(scenario, steps=0), walker, seed)
    return scenario, recording.qpos[0].copy(), np.array(walker.gait().hip_angles())


def _numbers(values: Any) -> str:
    return " ".join(repr(float(v)) for v in values)


def _tracking_camera(torso: ET.Element, heading: float) -> None:
    """A camera 0.45 m behind and 0.25 m above the torso, following it (``trackcom``)."""
    back, up = np.array([-math.cos(heading), -math.sin(heading), 0.0]), np.array([0.0, 0, 1])
    offset = 0.45 * back + 0.25 * up
    z_axis = offset / np.linalg.norm(offset)  # a camera looks along its -z
    x_axis = np.cross(up, z_axis)
    x_axis /= np.linalg.norm(x_axis)
    y_axis = np.cross(z_axis, x_axis)
    ET.SubElement(
        torso,
        "camera",
        name="track",
        mode="trackcom",
        pos=_numbers(offset),
        xyaxes=_numbers([*x_axis, *y_axis]),
    )


def _elevation_text(heights: FloatVec) -> str:
    """MuJoCo's ``elevation``: normalised heights, first row = largest y (MuJoCo flips it)."""
    grid = np.asarray(heights, dtype=np.float32)
    rows = [" ".join(f"{v:.9g}" for v in row) for row in grid[::-1]]
    return "\n" + "\n".join(rows) + "\n"


def robot_mjcf(chosen: ChosenEvaluation) -> str:
    """Standalone MJCF text: the robot with the design, its arena, actuators and keyframe.

    The XML is the one roachevo compiles (:func:`roachevo.sim.walker.model_xml`, numbers at
    full precision) plus the heightfield's ``elevation`` (float32 values normalised to
    [0, 1], exactly what roachevo writes into ``hfield_data``), a ``start`` keyframe (the
    evaluated episode's initial state, hips held at their phase-0 targets) and a ``track``
    camera. Path markers are visual only (group 1, no contacts).
    """
    from roachevo.sim import arenas
    from roachevo.sim.walker import model_xml

    scenario, qpos, ctrl = _start(chosen)
    ground = arenas.make_terrain(scenario.terrain)
    points = scenario.path.sample(0.02)
    root = ET.fromstring(
        model_xml(scenario.robot, chosen.design, ground, points, scenario.physics_timestep)
    )
    if ground.heights is not None:
        hfield = root.find(f"asset/hfield[@name='{arenas.HFIELD_NAME}']")
        assert hfield is not None
        hfield.set("elevation", _ELEVATION)
    torso = root.find("worldbody/body")
    assert torso is not None
    _tracking_camera(torso, scenario.path.start_pose()[2])
    keyframe = ET.SubElement(root, "keyframe")
    ET.SubElement(keyframe, "key", name="start", qpos=_numbers(qpos), ctrl=_numbers(ctrl))
    ET.indent(root, space="  ")
    body = ET.tostring(root, encoding="unicode")
    if ground.heights is not None:
        body = body.replace(_ELEVATION, _elevation_text(ground.normalized().reshape(ground.n, -1)))
    return _xml_header(chosen, scenario) + body + "\n"


def _xml_header(chosen: ChosenEvaluation, scenario: Any) -> str:
    spec = chosen.spec
    lines = [
        *_describe(chosen),
        f"arena: {spec.terrain.kind} terrain, {spec.path.kind} path (red capsules, visual "
        "only); SI units throughout (m, kg, s, rad, N m)",
        f"physics timestep {scenario.physics_timestep!r} s; roachevo holds each control for "
        f"{scenario.substeps} steps ({scenario.control_timestep!r} s)",
        "actuators: position servos, ctrl = hip angle target [rad]; roachevo's gait",
        "(roachevo.sim.walker.Gait) computes the targets in Python and is not in this file",
        'keyframe "start": the evaluated episode\'s initial state (mj_resetDataKeyframe(m, d, 0))',
    ]
    text = "\n".join(f"  {line}" for line in lines).replace("--", "- -")
    return f"<!--\n{text}\n-->\n"


def _scalar(value: Any) -> str:
    return dump(value).split("\n", 1)[0]


def _evaluation_record(chosen: ChosenEvaluation) -> dict[str, Any]:
    row = chosen.row
    return {
        "design": chosen.which,
        "role": row.role,
        "generation": row.generation,
        "iteration": row.iteration,
        "candidate": row.candidate,
        "seeds": list(row.seeds),
        "objective": row.objective if math.isfinite(row.objective) else None,
        "failure": row.failure,
        "metrics": dict(row.metrics),
    }


def _design_lines(values: dict[str, Any], indent: str) -> list[str]:
    """``name: value  # unit, note`` lines of a design dict; nested leg groups indented."""
    lines = []
    for name, value in values.items():
        if isinstance(value, dict):
            lines.append(f"{indent}{name}:".ljust(34) + f"# {DESIGN_NOTES[name]}")
            lines += _design_lines(value, indent + "  ")
            continue
        entry = f"{indent}{name}: {_scalar(value)}"
        lines.append(f"{entry.ljust(max(34, len(entry) + 2))}# {DESIGN_NOTES[name]}")
    return lines


def design_yaml_text(chosen: ChosenEvaluation) -> str:
    """``design.yaml``: the design under ``design:`` (what ``--design FILE`` reads), with units,
    its constraint ratios and margins, the stored objective and metrics, and the run."""
    design = chosen.design
    feasibility = check(design, chosen.spec)
    header = "\n".join(f"# {line}" for line in _describe(chosen))
    lines = [
        header,
        "# SI units; `roachevo evaluate SPEC --design design.yaml` reads it.",
        "design:",
    ]
    lines += _design_lines(design.to_dict(), "  ")
    constraints = {
        **feasibility.as_dict(),
        "max_volume_ratio": feasibility.max_volume_ratio,
        "max_mass_ratio": feasibility.max_mass_ratio,
    }
    rest = {
        "units": {**DESIGN_UNITS, "tip_volume": "m^3", "constraints": "-", "metrics": METRIC_UNITS},
        "tip_volume": design.volume,
        "constraints": constraints,
        "evaluation": _evaluation_record(chosen),
        "run": {
            "name": chosen.run_name,
            "spec_hash": chosen.spec_hash,
            "versions": chosen.versions,
        },
        "exported_by": f"roachevo {__version__}",
    }
    return "\n".join(lines) + "\n" + dump(rest)


@dataclass(frozen=True)
class Replay:
    """The re-run of a stored evaluation: its scenario and first episode's recording."""

    scenario: Any  # roachevo.sim.episode.Scenario
    recording: Any  # roachevo.sim.episode.Recording
    objective: float  # replayed (mean over the row's seeds, as stored)
    warning: str | None


def _same(a: float, b: float) -> bool:
    return a == b or (math.isinf(a) and math.isinf(b))


def replay_evaluation(chosen: ChosenEvaluation) -> Replay:
    """Re-evaluate the row's design with its seeds (as the run did); keep the recordings."""
    import mujoco

    from roachevo.sim.episode import run_episode
    from roachevo.sim.evaluate import evaluate_design
    from roachevo.sim.scenario import Scenario

    scenario = Scenario.from_spec(chosen.spec)
    seeds = chosen.row.seeds or (0,)
    result = evaluate_design(scenario, chosen.design, seeds, keep_recordings=True)
    warning = None
    if result.episodes:
        recording = result.episodes[0].recording
    else:  # infeasible and rejected: never simulated; show what it would have done
        recording = run_episode(scenario, chosen.design, seeds[0], keep_recording=True).recording
        warning = (
            f"the stored evaluation was not simulated ({result.failure}); showing seed {seeds[0]}"
        )
    stored = chosen.row.objective
    if warning is None and not _same(result.objective, stored):
        built = chosen.versions.get("mujoco", "unknown")
        warning = (
            f"replayed objective {result.objective!r} differs from the stored {stored!r} "
            f"(MuJoCo {mujoco.__version__} here, {built} in the run's manifest); the images "
            "show this replay, not exactly the stored episode"
        )
    elif warning is None and result.failure:
        warning = f"the stored evaluation failed ({result.failure}); showing it until it did"
    from roachevo.sim import conditions

    drawn = conditions.draw(scenario.conditions, seeds[0])
    episode_scenario = conditions.apply(scenario, drawn)[0]  # the first episode's world
    return Replay(episode_scenario, recording, result.objective, warning)


@dataclass(frozen=True)
class ExportResult:
    """What :func:`export_run` wrote."""

    chosen: ChosenEvaluation
    files: tuple[Path, ...]
    triangles: int


def export_run(
    run_dir: str | Path, out: str | Path, which: str = "best", units: str = "m"
) -> ExportResult:
    """Write ``robot.xml``, ``design.yaml`` and ``tip.stl`` for one stored design into ``out``,
    and ``leg.stl`` (:func:`~roachevo.report.stl.write_leg_stl`) when its front legs are
    C-legs: the front pair's tip and arc, each in its own frame."""
    if units not in ("m", "mm"):
        raise ReportError(f"--units must be m or mm, got {units!r}")
    chosen = choose_evaluation(run_dir, which)
    target = prepare_out_dir(out)
    d = chosen.design
    c_leg = d.shape == "c_leg"
    names = ("robot.xml", "design.yaml", "tip.stl") + (("leg.stl",) if c_leg else ())
    files = tuple(target / name for name in names)
    try:
        _atomic_text(files[0], robot_mjcf(chosen))
        _atomic_text(files[1], design_yaml_text(chosen))
        partial = files[2].with_name(".tip.stl.tmp")
        triangles = write_tip_stl(partial, d.primitive, d.height, d.width, units)
        partial.replace(files[2])
        if c_leg:
            partial = files[3].with_name(".leg.stl.tmp")
            write_leg_stl(partial, d.arc_radius, d.arc_angle, d.thickness, units)
            partial.replace(files[3])
    except OSError as exc:
        raise ReportError(f"{target}: cannot write: {exc.strerror or exc}") from None
    return ExportResult(chosen, files, triangles)


def _atomic_text(path: Path, text: str) -> None:
    partial = path.with_name(f".{path.name}.tmp")
    partial.write_text(text, encoding="utf-8")
    partial.replace(path)
