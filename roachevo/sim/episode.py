"""One episode of the walker following its path, and its metrics: the fast evaluator's core.

An episode is fully specified by (scenario, design, seed): the model is compiled for the
design, the data reset to a fixed initial state (warm start, contacts and warnings cleared),
the controller reseeded; nothing else carries over. Same inputs, same numbers, bitwise, in
any process and any order.

The per-step loop runs in plain Python around ``mujoco.mj_step``: read the torso pose, ask the
controller for a steering command, advance the gait, then take the ``substeps`` physics steps
one at a time, recording ``qpos`` and the hip torques of every substep (Eq. 3.2 sums the work
per substep) into preallocated arrays. The robot's centre of mass (Eq. 3.1) costs one row copy
per control step: ``mj_step`` computes ``data.subtree_com`` in its forward pass *before* it
integrates, so the value read after a control step's first substep is the CoM of the state
after the previous control step (the last one is computed once at the end, with
:func:`~roachevo.sim.walker.robot_com`). The path-frame metrics (Eqs. 3.1-3.3) are then
computed from the recorded arrays in one vectorised pass.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from roachevo.design.record import Design
from roachevo.sim import conditions as episode_conditions
from roachevo.sim.arenas import TerrainParams
from roachevo.sim.conditions import Start
from roachevo.sim.metrics import EpisodeMetrics, NonFiniteMetricError, compute_metrics, objective
from roachevo.sim.paths import Path
from roachevo.sim.scenario import (
    controller_from_spec,
    path_from_spec,
    robot_from_spec,
    terrain_from_spec,
)
from roachevo.sim.walker import (
    RobotParams,
    WalkerModel,
    build_model,
    check_state,
    initial_state,
    reset_data,
    robot_com,
)
from roachevo.spec import world
from roachevo.spec.conditions import Conditions
from roachevo.spec.model import Spec
from roachevo.spec.search import objective_terms

CHECK_EVERY = 10  # control steps between stability checks (~5 us each)


@dataclass(frozen=True)
class Scenario:
    """Everything an episode needs but the design and the seed; cheap to pickle to workers."""

    robot: RobotParams
    terrain: TerrainParams
    path_spec: world.Path
    controller: world.Controller
    steps: int
    control_timestep: float
    substeps: int
    objective_terms: tuple[tuple[str, float], ...]
    min_progress: float
    conditions: Conditions
    position: str  # metrics.position: "com" (whole robot's centre of mass) or "torso"
    spec: Spec = field(compare=False, repr=False)
    path: Path = field(init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "path", path_from_spec(self.path_spec))

    @classmethod
    def from_spec(cls, spec: Spec) -> Scenario:
        """The scenario of a validated spec."""
        return cls(
            robot=robot_from_spec(spec),
            terrain=terrain_from_spec(spec.terrain),
            path_spec=spec.path,
            controller=spec.controller,
            steps=spec.episode.steps,
            control_timestep=spec.episode.control_timestep,
            substeps=spec.episode.substeps,
            objective_terms=objective_terms(spec.objective),
            min_progress=spec.evaluation.min_progress,
            conditions=spec.conditions,
            position=spec.metrics.position,
            spec=spec,
        )

    @property
    def physics_timestep(self) -> float:
        """MuJoCo timestep [s] = control timestep / substeps."""
        return self.control_timestep / self.substeps

    def build(self, design: Design, draw_path: bool = False) -> WalkerModel:
        """Compile the walker with ``design`` in the arena (path markers only if drawn)."""
        points = self.path.sample(0.02) if draw_path else None
        return build_model(
            self.robot, design, self.terrain, points, self.physics_timestep, self.substeps
        )


@dataclass(frozen=True)
class Recording:
    """What one episode recorded, per control step t = 0..T (index 0 = initial state) or per
    physics substep k = 0..nT (n substeps per control step; row n t = after control step t)."""

    qpos: np.ndarray  # (T+1, nq) generalised positions; [:, :3] torso position [m]
    com: np.ndarray  # (T+1, 3) the whole robot's centre of mass, world frame [m]
    hip_angle: np.ndarray  # (nT+1, 6) unwrapped hip angles after substep k [rad]
    hip_torque: np.ndarray  # (nT, 6) actuator torque applied during substep k [N m]
    steer: np.ndarray  # (T,) steering command [-]
    failure: str | None  # why the physics went wrong, or None
    steps_done: int  # control steps simulated before stopping


@dataclass(frozen=True)
class EpisodeResult:
    """The outcome of one episode: metrics and objective, or a failure reason."""

    metrics: EpisodeMetrics | None
    objective: float
    failure: str | None
    wall_time: float  # [s], model compilation included
    recording: Recording | None = field(default=None, repr=False, compare=False)
    seed: int = 0
    conditions: dict[str, float] = field(default_factory=dict)  # see sim/conditions.py

    @property
    def ok(self) -> bool:
        """Whether the episode produced trustworthy metrics."""
        return self.failure is None


def start_state(
    scenario: Scenario, walker: WalkerModel, seed: int, start: Start, scratch: mujoco.MjData
) -> np.ndarray:
    """The episode's initial physics state: at the path's start, with ``start``'s noise (drawn
    from the seed's start stream) and gait phase; ``scratch`` is an ``MjData`` to compute in."""
    x0, y0, heading = scenario.path.start_pose()
    return initial_state(
        walker,
        episode_conditions.start_rng(seed),
        (x0, y0),
        heading,
        start.position_noise,
        start.heading_noise,
        scratch=scratch,
        gait_phase=start.gait_phase,
    )


def simulate(
    scenario: Scenario, walker: WalkerModel, seed: int, start: Start | None = None
) -> Recording:
    """Run one closed-loop episode from the walker's fully specified initial state.

    ``start`` (default: none of it) sets the start-pose noise, drawn from the episode seed's
    start stream, and the gait's initial phase.
    """
    start = start or Start()
    m = walker.model
    data = mujoco.MjData(m)
    reset_data(walker, data, start_state(scenario, walker, seed, start, data))
    controller = controller_from_spec(scenario.controller, scenario.path)
    controller.reset(seed)
    gait = walker.gait()
    gait.reset(start.gait_phase, start.gait_phase)
    return _closed_loop(walker, data, scenario.steps, controller.steer, gait.step)


def _closed_loop(
    walker: WalkerModel,
    data: mujoco.MjData,
    steps: int,
    steer: Callable[[float, float, float], float],
    advance: Callable[[float], list[float]],
) -> Recording:
    """Step ``data`` for ``steps`` control steps of ``walker.substeps`` physics steps each,
    steering from the torso pose, recording every substep (see the module docstring)."""
    m, nsub = walker.model, walker.substeps
    qpos_rec = np.empty((steps * nsub + 1, m.nq))  # per physics substep
    torque_rec = np.zeros((steps * nsub, 6))
    com_rec = np.empty((steps + 1, 3))
    steer_rec = np.zeros(steps)
    qpos_rec[0] = data.qpos
    qpos, ctrl, force = data.qpos, data.ctrl, data.actuator_force
    com = data.subtree_com[walker.torso_id]  # a view, computed by each mj_step before it moves
    step, atan2 = mujoco.mj_step, math.atan2
    failure, done, more = None, steps, range(1, nsub)
    for t in range(steps):
        x, y, _, qw, qx, qy, qz = qpos[:7].tolist()
        u = steer(x, y, atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)))
        ctrl[:] = advance(u)
        k = t * nsub
        step(m, data)
        com_rec[t] = com  # the CoM of the state this step started from: after step t - 1
        torque_rec[k] = force
        qpos_rec[k + 1] = qpos
        for j in more:
            step(m, data)
            torque_rec[k + j] = force
            qpos_rec[k + j + 1] = qpos
        steer_rec[t] = u
        if t % CHECK_EVERY == CHECK_EVERY - 1 or t == steps - 1:
            failure = check_state(m, data)
            if failure is not None:
                done = t + 1
                break
    com_rec[done] = robot_com(walker, data)  # the last state's: no next step computes it
    n = done * nsub
    return Recording(
        qpos=qpos_rec[: n + 1 : nsub].copy(),
        com=com_rec[: done + 1],
        hip_angle=qpos_rec[: n + 1, list(walker.hip_qpos_adr)],
        hip_torque=torque_rec[:n],
        steer=steer_rec[:done],
        failure=failure,
        steps_done=done,
    )


def measured_point(scenario: Scenario, rec: Recording) -> np.ndarray:
    """(T+1, 3) world positions [m] of the point the metrics measure (``scenario.position``):
    the whole robot's centre of mass (``"com"``) or the torso's origin (``"torso"``)."""
    if scenario.position == "com":
        return rec.com
    if scenario.position == "torso":
        return rec.qpos[:, :3]
    raise ValueError(f"metrics position must be 'com' or 'torso', got {scenario.position!r}")


def episode_metrics(scenario: Scenario, walker: WalkerModel, rec: Recording) -> EpisodeMetrics:
    """Path-frame metrics (Eqs. 3.1-3.3 and the others) of a recording, measured at the
    scenario's point (CoM or torso origin), with the hip work summed per physics substep."""
    point = measured_point(scenario, rec)
    path = scenario.path
    s = np.empty(len(point))
    lateral = np.empty(len(point))
    hint = 0.0
    for i, (x, y) in enumerate(point[:, :2].tolist()):
        proj = path.project(x, y, hint)
        s[i], lateral[i], hint = proj.s, proj.lateral, proj.s
    height = point[:, 2] - walker.terrain.height_many(point[:, 0], point[:, 1])
    return compute_metrics(
        s, lateral, height, point, rec.hip_angle, rec.hip_torque, walker.total_mass
    )


def run_episode(
    scenario: Scenario, design: Design, seed: int, keep_recording: bool = False
) -> EpisodeResult:
    """Draw the episode's conditions from ``seed``, then compile, simulate and score it;
    failures are reported, never scored."""
    start = time.perf_counter()
    values = episode_conditions.draw(scenario.conditions, seed)
    scenario, start_pose = episode_conditions.apply(scenario, values)
    walker = scenario.build(design)
    rec = simulate(scenario, walker, seed, start_pose)
    metrics, failure = None, rec.failure
    if failure is None:
        try:
            metrics = episode_metrics(scenario, walker, rec)
        except NonFiniteMetricError as exc:
            failure = f"non-finite {exc}"
    if metrics is not None and metrics.distance < scenario.min_progress:
        failure = (
            f"did not move: {round(metrics.distance * 100, 1) + 0.0:.1f} cm along the path "
            f"(minimum {scenario.min_progress * 100:.1f} cm)"
        )
    value = math.inf if failure else objective(metrics, scenario.objective_terms)  # type: ignore[arg-type]
    wall = time.perf_counter() - start
    recording = rec if keep_recording else None
    return EpisodeResult(metrics, value, failure, wall, recording, seed, values)
