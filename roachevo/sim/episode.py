"""One episode of the walker following its path, and its metrics: the fast evaluator's core.

An episode is fully specified by (scenario, design, seed): the model is compiled for the
design, the data reset to a fixed initial state (warm start, contacts and warnings cleared),
the controller reseeded; nothing else carries over. Same inputs, same numbers, bitwise, in
any process and any order.

The per-step loop runs in plain Python around ``mujoco.mj_step`` (``substeps`` physics steps
per control step): read the torso pose, ask the controller for a steering command, advance the
gait, step, record ``qpos`` and the hip torques into preallocated arrays. The path-frame
metrics (Eqs. 3.1-3.3) are then computed from the recorded arrays in one vectorised pass.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from roachevo.design.record import Design
from roachevo.sim.arenas import TerrainParams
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
)
from roachevo.spec import world
from roachevo.spec.model import Spec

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
            objective_terms=tuple((t.metric, t.weight) for t in spec.objective.terms),
            min_progress=spec.evaluation.min_progress,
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
    """What one episode recorded, per control step t = 0..T (index 0 = initial state)."""

    qpos: np.ndarray  # (T+1, nq) generalised positions; [:, :3] torso position [m]
    hip_torque: np.ndarray  # (T, 6) actuator torque applied during step t [N m]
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

    @property
    def ok(self) -> bool:
        """Whether the episode produced trustworthy metrics."""
        return self.failure is None


def simulate(scenario: Scenario, walker: WalkerModel, seed: int) -> Recording:
    """Run one closed-loop episode from the walker's fully specified initial state."""
    m = walker.model
    data = mujoco.MjData(m)
    x0, y0, heading = scenario.path.start_pose()
    state = initial_state(walker, seed, (x0, y0), heading, scratch=data)
    reset_data(walker, data, state)
    controller = controller_from_spec(scenario.controller, scenario.path)
    controller.reset(seed)
    gait = walker.gait()
    steps, nsub = scenario.steps, walker.substeps
    qpos_rec = np.empty((steps + 1, m.nq))
    torque_rec = np.zeros((steps, 6))
    steer_rec = np.zeros(steps)
    qpos_rec[0] = data.qpos
    qpos, ctrl, force = data.qpos, data.ctrl, data.actuator_force
    step, atan2, steer, advance = mujoco.mj_step, math.atan2, controller.steer, gait.step
    failure, done = None, steps
    for t in range(steps):
        x, y, _, qw, qx, qy, qz = qpos[:7].tolist()
        u = steer(x, y, atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)))
        ctrl[:] = advance(u)
        step(m, data, nsub)
        qpos_rec[t + 1] = qpos
        torque_rec[t] = force
        steer_rec[t] = u
        if t % CHECK_EVERY == CHECK_EVERY - 1 or t == steps - 1:
            failure = check_state(m, data)
            if failure is not None:
                done = t + 1
                break
    return Recording(qpos_rec[: done + 1], torque_rec[:done], steer_rec[:done], failure, done)


def episode_metrics(scenario: Scenario, walker: WalkerModel, rec: Recording) -> EpisodeMetrics:
    """Path-frame metrics (Eqs. 3.1-3.3 and the others) of a recording."""
    com = rec.qpos[:, :3]
    path = scenario.path
    s = np.empty(len(com))
    lateral = np.empty(len(com))
    hint = 0.0
    for i, (x, y) in enumerate(com[:, :2].tolist()):
        proj = path.project(x, y, hint)
        s[i], lateral[i], hint = proj.s, proj.lateral, proj.s
    height = com[:, 2] - walker.terrain.height_many(com[:, 0], com[:, 1])
    hips = rec.qpos[:, list(walker.hip_qpos_adr)]
    return compute_metrics(s, lateral, height, com, hips, rec.hip_torque, walker.total_mass)


def run_episode(
    scenario: Scenario, design: Design, seed: int, keep_recording: bool = False
) -> EpisodeResult:
    """Compile, simulate and score one episode; failures are reported, never scored."""
    start = time.perf_counter()
    walker = scenario.build(design)
    rec = simulate(scenario, walker, seed)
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
    return EpisodeResult(metrics, value, failure, wall, rec if keep_recording else None)
