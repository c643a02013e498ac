"""The ``dc_motor`` drivetrain: the datasheet on a test stand, the robot under payload, the
electrical energy, and the fast loop's bitwise parity and determinism.

The motor is Pololu's 298:1 Micro Metal Gearmotor LP 6V (datasheet Rev 4.1, performance
summary row 297.92:1: no load 45 RPM and 0.02 A, stall (extrapolated) 20 kg mm and 0.36 A at
6 V). The expected numbers below come from that row and a straight line between its no-load
and stall points, never from roachevo's own formulas; tolerance 3 %.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from roachevo import motors
from roachevo.design.genome import design_from_tip
from roachevo.design.record import Design
from roachevo.sim import drivetrain, fast_loop, motor_bench
from roachevo.sim.drive import MotorDrive
from roachevo.sim.episode import EpisodeResult, run_episode
from roachevo.sim.robot import LEGS, RobotParams
from roachevo.sim.scenario import Scenario
from roachevo.sim.walker import initial_state, reset_data
from roachevo.spec.loader import load_spec

from .conftest import ROOT

TOL = 0.03  # relative tolerance against the datasheet
V, RPM0, I0, STALL_KGMM, I_STALL, N = 6.0, 45.0, 0.02, 20.0, 0.36, 297.92
W0 = RPM0 * 2.0 * math.pi / 60.0  # rad/s, no-load output speed
T_STALL = STALL_KGMM * 9.80665e-3  # N m, extrapolated stall torque
FULL_THROTTLE = 0.75  # Hz of target leg speed = 45 RPM, the no-load speed: duty saturates


def scenario(name: str = "flat-straight", *overrides: str, **robot: object) -> Scenario:
    """An example's scenario with the ``dc_motor`` drivetrain and ``robot`` changes."""
    sc = Scenario.from_spec(
        load_spec(ROOT / "examples" / f"{name}.yaml", overrides=list(overrides)).spec
    )
    changes = {"drivetrain": "dc_motor", **robot}
    return replace(sc, robot=replace(sc.robot, **changes))  # type: ignore[arg-type]


def standard(sc: Scenario) -> Design:
    return design_from_tip(sc.spec.robot.standard_tip)


# -- the motor constants ------------------------------------------------------------------


def test_constants_from_the_datasheet_row() -> None:
    lp = motors.from_sheet(motors.POLOLU_298_LP_6V)
    assert lp == motors.LP_6V
    assert lp.resistance == pytest.approx(16.667, rel=1e-4)
    assert lp.motor_constant == pytest.approx(4.036e-3, rel=1e-3)
    assert lp.gearbox_efficiency == pytest.approx(0.480, rel=1e-3)
    robot = RobotParams()
    assert (robot.motor_resistance, robot.motor_constant) == (lp.resistance, lp.motor_constant)
    assert (robot.gear_ratio, robot.gearbox_efficiency) == (N, lp.gearbox_efficiency)
    assert "Rev 4.1" in motors.POLOLU_298_LP_6V.source


@pytest.mark.parametrize(
    "row",
    [
        (6.0, 45.0, 0.4, 20.0, 0.36, N),  # no-load current above the stall current
        (6.0, 0.0, 0.02, 20.0, 0.36, N),
        (6.0, 45.0, 0.02, 20.0, 0.36, -1.0),
        (6.0, 45.0, 0.02, 200.0, 0.36, N),  # efficiency above 1
    ],
)
def test_a_row_that_is_no_motor_is_refused(row: tuple[float, ...]) -> None:
    with pytest.raises(ValueError):
        motors.motor_from_datasheet(*row)


@pytest.mark.parametrize(
    "change",
    [
        {"drivetrain": "stepper"},
        {"coupling": "per_leg_pair"},
        {"coupling": "per_side"},  # on the servo
        {"drivetrain": "dc_motor", "motor_resistance": 0.0},
        {"drivetrain": "dc_motor", "motor_constant": -1e-3},
        {"drivetrain": "dc_motor", "gear_ratio": 0.0},
        {"drivetrain": "dc_motor", "gearbox_efficiency": 1.2},
        {"drivetrain": "dc_motor", "controller_period": 0.0},
        {"drivetrain": "dc_motor", "supply_voltage": math.inf},
        {"drivetrain": "dc_motor", "pid_kp": -1.0},
        {"drivetrain": "dc_motor", "standby_power": -0.1},
        {"drivetrain": "dc_motor", "no_load_current": math.nan},
    ],
)
def test_bad_drivetrain_parameters_are_refused(change: dict[str, object]) -> None:
    with pytest.raises(ValueError):
        RobotParams(**change)  # type: ignore[arg-type]


# -- the test stand -----------------------------------------------------------------------


def line_speed(load: float) -> float:
    """The datasheet's straight torque-speed line [rad/s] at output ``load`` [N m]."""
    return W0 * (1.0 - load / T_STALL)


def line_current(load: float) -> float:
    """The datasheet's straight torque-current line [A]."""
    return I0 + (I_STALL - I0) * load / T_STALL


@pytest.mark.slow
def test_the_stand_reproduces_the_datasheet_line() -> None:
    """A free shaft at full duty turns at 45 RPM drawing 0.02 A; three loads fall on the line
    between the no-load and stall points; a braked shaft draws the stall current, and the line
    through the moving points meets zero speed at the stall torque (the datasheet's
    'extrapolated' stall). A braked shaft holds the stall torque plus the gearbox's Coulomb
    friction (eta N K I0 = 0.0115 N m, 5.9 %): at rest the friction no longer opposes motion."""
    robot = RobotParams(drivetrain="dc_motor")
    loads = [0.0, 0.25 * T_STALL, 0.5 * T_STALL, 0.75 * T_STALL]
    points = motor_bench.measure(robot, [*loads, None])
    free, *loaded, braked = points
    assert free.speed == pytest.approx(W0, rel=TOL)
    assert free.speed * 60.0 / (2.0 * math.pi) == pytest.approx(RPM0, rel=TOL)
    assert free.current == pytest.approx(I0, rel=TOL)
    for point in loaded:
        assert point.speed == pytest.approx(line_speed(point.torque), rel=TOL)
        assert point.current == pytest.approx(line_current(point.torque), rel=TOL)
    assert abs(braked.speed) < 1e-6
    assert braked.current == pytest.approx(I_STALL, rel=TOL)
    w0, stall, stall_current = motor_bench.stall_from_line(points)
    assert (w0, stall, stall_current) == pytest.approx((W0, T_STALL, I_STALL), rel=TOL)
    friction = motors.friction_torque(drivetrain.motor(robot))
    assert braked.torque == pytest.approx(T_STALL + friction, rel=1e-6)
    assert friction / T_STALL == pytest.approx(0.0588, abs=1e-3)


@pytest.mark.slow
def test_the_hip_sees_the_rotor_reflected_by_gear_squared() -> None:
    robot = RobotParams(drivetrain="dc_motor")
    model = mujoco.MjModel.from_xml_string(motor_bench.stand_xml(robot, [False] * 6))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    disk = 0.003 * 0.02**2 / 2  # the stand's 3 g, 2 cm disk about its axis, the hinge's
    assert np.diag(full) == pytest.approx(robot.rotor_inertia * N**2 + disk, rel=1e-6)
    half = motor_bench.measure(robot, [0.0], duty=0.5)[0]  # speed follows the voltage
    assert half.speed == pytest.approx((0.5 * V - I0 * V / I_STALL) / (V - I0 * V / I_STALL) * W0)


@pytest.mark.slow
def test_motor_currents_are_mujocos_winding_currents() -> None:
    """``motor_bench.motor_currents`` (bench/physics.py's currents) from the hips' output
    torques equals MuJoCo's ``actuator_force / (K eta)`` on a loaded, accelerating stand;
    per_side keeps the two driven hips; the servo has no winding."""
    robot = RobotParams(drivetrain="dc_motor", coupling="per_leg")
    model = mujoco.MjModel.from_xml_string(motor_bench.stand_xml(robot, [False] * 6))
    data = mujoco.MjData(model)
    data.ctrl[:] = [V, V, 0.5 * V, -V, 0.2 * V, V]
    for _ in range(50):
        data.qfrc_applied[:] = [0.0, -0.05, -0.1, 0.02, 0.0, -0.15]
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    m = drivetrain.motor(robot)
    winding = data.actuator_force / (m.motor_constant * m.gearbox_efficiency)
    assert len(set(np.round(winding, 6))) == 6  # six different currents
    torque = data.qfrc_actuator[None, :].copy()
    assert motor_bench.motor_currents(robot, torque)[0] == pytest.approx(winding, rel=1e-12)
    side = replace(robot, coupling="per_side")
    assert motor_bench.motor_currents(side, torque)[0] == pytest.approx(winding[:2], rel=1e-12)
    with pytest.raises(ValueError, match="dc_motor"):
        motor_bench.motor_currents(RobotParams(), torque)


# -- the robot ----------------------------------------------------------------------------


def speeds(sc: Scenario, payloads: list[float]) -> list[float]:
    design = standard(sc)
    out = []
    for payload in payloads:
        result = run_episode(replace(sc, robot=replace(sc.robot, payload=payload)), design, 0)
        assert result.metrics is not None, result.failure
        out.append(result.metrics.speed)
    return out


@pytest.mark.slow
def test_speed_falls_with_payload() -> None:
    """OpenRoACH-like: two motors, one per side, at full throttle (the target leg speed is
    the no-load speed, so the PID saturates and the load decides the speed). Measured
    (flat-straight, seed 0): 0.113, 0.105, 0.099, 0.093, 0.021 m/s at 0, 0.1, 0.2, 0.4,
    0.8 kg: it carries 0.2 kg at 88 % of its unloaded speed and barely moves with 0.8 kg."""
    sc = scenario(coupling="per_side", gait_frequency=FULL_THROTTLE)
    payloads = [0.0, 0.1, 0.2, 0.4, 0.8]
    v = speeds(sc, payloads)
    assert all(a > b for a, b in itertools.pairwise(v)), v
    assert v[2] > 0.05  # it still walks with 0.2 kg, > 5 cm/s
    assert v[4] < 0.3 * v[0]  # with 0.8 kg it is much slower than unloaded
    assert v[0] < 0.2  # and nowhere near the 3 Hz servo's 0.23 m/s


def phase_errors(sc: Scenario, result: EpisodeResult) -> np.ndarray:
    """The front-left motor's phase error [rad] at each controller update, recomputed from the
    recording (the gait's clock advanced by the recorded steering)."""
    walker = sc.build(standard(sc))
    rec = result.recording
    assert rec is not None
    drive = MotorDrive(walker.robot, walker.gait(), walker.control_timestep)
    every = round(drive.period / walker.control_timestep)
    gait, k, dt_w = walker.gait(), sc.robot.steer_gain, 2 * math.pi * sc.robot.gait_frequency
    errors = []
    for t, u in enumerate(np.clip(rec.steer, -1.0, 1.0).tolist()):
        if t % every == 0:
            errors.append(gait.hip_angles()[0] - rec.qpos[t, walker.hip_qpos_adr[0]])
        gait.left += dt_w * walker.control_timestep * (1.0 - k * u)
        gait.right += dt_w * walker.control_timestep * (1.0 + k * u)
    return np.array(errors)


@pytest.mark.slow
def test_the_pid_tracks_half_a_hertz_without_oscillating() -> None:
    """The default gains (kp 2 /rad, ki 2 /(rad s), kd 0) follow 0.5 Hz on flat ground: the
    front hip turns at the target speed and its phase error, sampled at the 0.1 s updates,
    settles within a second to a small, slowly varying value (positively correlated from one
    update to the next: no ringing)."""
    sc = scenario("flat-straight", "episode.steps=1600", coupling="per_side", gait_frequency=0.5)
    result = run_episode(sc, standard(sc), 0, keep_recording=True)
    assert result.ok, result.failure
    errors = phase_errors(sc, result)
    late = errors[len(errors) // 2 :]
    assert abs(late.mean()) < 0.1 and np.sqrt(np.mean(late**2)) < 0.15
    assert np.abs(errors[10:]).max() < 0.25
    centred = late - late.mean()
    assert np.mean(centred[1:] * centred[:-1]) / np.var(centred) > 0.3
    rec = result.recording
    assert rec is not None
    hip = rec.hip_angle[:: sc.substeps, 0]
    half = len(hip) // 2
    speed = (hip[-1] - hip[half]) / ((len(hip) - 1 - half) * sc.control_timestep)
    assert speed == pytest.approx(2 * math.pi * 0.5, rel=0.03)


@pytest.mark.slow
def test_per_side_legs_turn_together() -> None:
    """One motor per side: rear legs in phase with the front one, middle half a turn out,
    within a few milliradians (the equality constraints' stiffness), on hills too."""
    sc = scenario("hilly-straight", coupling="per_side", gait_frequency=FULL_THROTTLE)
    walker = sc.build(standard(sc))
    assert walker.model.nu == 2 and walker.model.neq == 4
    result = run_episode(sc, standard(sc), 0, keep_recording=True)
    assert result.ok and result.recording is not None
    theta = result.recording.hip_angle
    legs = {leg: theta[:, i] for i, leg in enumerate(LEGS)}
    for leg, (front, offset) in drivetrain.LINKED.items():
        assert np.abs(legs[leg] - legs[front] - offset).max() < 5e-3, leg
    assert legs["front_left"][-1] > 2 * math.pi  # more than a revolution in 2.4 s
    linked = [LEGS.index(leg) for leg in drivetrain.LINKED]
    assert not result.recording.hip_torque[:, linked].any()  # no motor there: Eq. 3.2 sees 0


# -- electrical energy --------------------------------------------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("coupling", ["per_side", "per_leg"])
def test_electrical_energy_is_mujocos_current_times_voltage(coupling: str) -> None:
    """Eq. E2 against MuJoCo: the episode stepped again by hand with the recorded voltages;
    ``v i`` with ``i = actuator_force / (K eta)`` summed over motors and substeps. Eq. 3.2's
    torque is the output torque ``N actuator_force``. The electrical energy is at least the
    positive mechanical work, and Eq. E1 (an ideal motor) would have been far less."""
    sc = scenario(coupling=coupling, gait_frequency=0.5)
    design = standard(sc)
    result = run_episode(sc, design, 0, keep_recording=True)
    assert result.ok and result.metrics is not None and result.recording is not None
    rec, m = result.recording, drivetrain.motor(sc.robot)
    walker = sc.build(design)
    data = mujoco.MjData(walker.model)
    x0, y0, heading = sc.path.start_pose()
    reset_data(walker, data, initial_state(walker, 0, (x0, y0), heading, scratch=data))
    dt, driven = float(walker.model.opt.timestep), drivetrain.hip_actuators(sc.robot)
    electrical = positive_work = 0.0
    for t, ctrl in enumerate(rec.ctrl):
        data.ctrl[:] = ctrl
        for j in range(walker.substeps):
            before = data.qpos[list(walker.hip_qpos_adr)].copy()
            mujoco.mj_step(walker.model, data)
            current = data.actuator_force / (m.motor_constant * m.gearbox_efficiency)
            electrical += float(np.maximum(ctrl * current, 0.0).sum()) * dt
            torque = rec.hip_torque[t * walker.substeps + j]
            hips = [i for i, a in enumerate(driven) if a >= 0]
            assert torque[hips] == pytest.approx(N * data.actuator_force[[driven[h] for h in hips]])
            after = data.qpos[list(walker.hip_qpos_adr)]
            positive_work += float(np.maximum(torque * (after - before), 0.0).sum())
    assert np.array_equal(data.qpos, rec.qpos[-1])  # the same episode
    metrics = result.metrics
    assert metrics.electrical_energy == pytest.approx(electrical, rel=1e-9)
    assert metrics.electrical_energy > 1.5 * positive_work > 0.0
    assert metrics.energy >= positive_work  # Eq. 3.2 counts |work|
    ecot = metrics.electrical_energy / (walker.total_mass * 9.81 * metrics.distance)
    assert metrics.electrical_cot == pytest.approx(ecot, rel=1e-12)
    per_metre = metrics.electrical_energy / metrics.distance  # independent of the mass
    assert metrics.electrical_per_metre == pytest.approx(per_metre, rel=1e-12)
    assert metrics.speed == pytest.approx(metrics.distance / (sc.steps * sc.control_timestep))


@pytest.mark.slow
@pytest.mark.parametrize("drive", ["servo", "dc_motor"])
def test_standby_power_adds_exactly_p_times_t(drive: str) -> None:
    sc = scenario("flat-curved", "episode.steps=300", drivetrain=drive, gait_frequency=0.5)
    design = standard(sc)
    plain = run_episode(sc, design, 0)
    standby = run_episode(replace(sc, robot=replace(sc.robot, standby_power=0.5)), design, 0)
    assert plain.metrics is not None and standby.metrics is not None
    extra = standby.metrics.electrical_energy - plain.metrics.electrical_energy
    assert extra == pytest.approx(0.5 * 300 * sc.control_timestep, rel=1e-9)
    same = {k: v for k, v in standby.metrics.as_dict().items() if not k.startswith("electrical")}
    assert same == {k: plain.metrics.as_dict()[k] for k in same}  # the physics is untouched


@pytest.mark.slow
def test_servo_electrical_energy_is_the_positive_hip_work() -> None:
    """Eq. E1: a lossless motor per hip pays ``max(F dtheta, 0)`` per substep, recomputed here
    from the recording: less than Eq. 3.2's ``|F| |dtheta|``, which also counts braking."""
    sc = scenario(drivetrain="servo")
    result = run_episode(sc, standard(sc), 0, keep_recording=True)
    assert result.metrics is not None and result.recording is not None
    rec = result.recording
    work = rec.hip_torque * np.diff(rec.hip_angle, axis=0)
    assert result.metrics.electrical_energy == pytest.approx(np.maximum(work, 0).sum(), rel=1e-9)
    assert result.metrics.electrical_energy < 0.8 * result.metrics.energy


# -- fast loop, determinism, the dm-control task ------------------------------------------


PARITY = {  # id -> (example, overrides, robot changes, seeds)
    "side-flat": ("flat-straight", (), {"coupling": "per_side", "gait_frequency": 0.5}, [0, 3]),
    "side-hills-curved": (
        "hilly-curved",
        (),
        {"coupling": "per_side", "gait_frequency": FULL_THROTTLE, "payload": 0.2},
        [1],
    ),
    "leg-rough": ("rough-straight", (), {"coupling": "per_leg", "gait_frequency": 0.5}, [2]),
    "leg-substeps-1": (
        "robust-hilly-straight",
        ("episode.substeps=1",),
        {"coupling": "per_leg", "gait_frequency": 0.6, "controller_period": 0.05},
        [4],
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(PARITY))
def test_fast_loop_is_bitwise_the_reference_loop(case: str) -> None:
    example, overrides, robot, seeds = PARITY[case]
    sc = scenario(example, *overrides, **robot)
    designs = [standard(sc), Design("cylinder", 0.01, 0.012, 0.004, 0.1, 1)]
    for design in designs:
        assert fast_loop.recorder_of(sc.build(design, recorder=True)) is not None  # it runs
        for seed in seeds:
            fast = run_episode(sc, design, seed, keep_recording=True)
            ref = run_episode(sc, design, seed, keep_recording=True, reference=True)
            again = run_episode(sc, design, seed, keep_recording=True)
            assert not (fast.failure or "").startswith("MuJoCo warning")  # no fallback
            for other in (ref, again):
                assert fast.failure == other.failure and fast.objective == other.objective
                assert fast.metrics is not None and other.metrics is not None
                assert fast.metrics.as_dict() == other.metrics.as_dict()
                a, b = fast.recording, other.recording
                assert a is not None and b is not None
                for name in ("qpos", "com", "hip_angle", "hip_torque", "steer", "ctrl"):
                    assert np.array_equal(getattr(a, name), getattr(b, name)), name
            assert fast.metrics.electrical_energy > 0.0


@pytest.mark.slow
def test_dm_control_task_gives_the_evaluators_metrics_bitwise() -> None:
    from roachevo.sim.scenario import controller_from_spec
    from roachevo.sim.task import make_environment

    sc = scenario("hilly-curved", "episode.steps=300", coupling="per_side", gait_frequency=0.5)
    design = standard(sc)
    reference = run_episode(sc, design, 2, keep_recording=True)
    env = make_environment(sc, design, seed=2, draw_path=False)
    controller = controller_from_spec(sc.controller, sc.path)
    controller.reset(2)
    step, total = env.reset(), 0.0
    while not step.last():
        q = env.physics.data.qpos
        yaw = math.atan2(2 * (q[3] * q[6] + q[4] * q[5]), 1 - 2 * (q[5] ** 2 + q[6] ** 2))
        step = env.step([controller.steer(float(q[0]), float(q[1]), yaw)])
        total += step.reward
    assert reference.metrics is not None
    assert env.task.metrics().as_dict() == reference.metrics.as_dict()
    assert total == pytest.approx(-reference.objective, rel=1e-9)
