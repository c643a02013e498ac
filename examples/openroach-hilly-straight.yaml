# yaml-language-server: $schema=../schemas/roachevo-spec.schema.json
# The report's question asked of the real robot (docs/physics.md, docs/openroach.md): OpenRoACH's
# two DC gearmotors (Pololu 298:1 LP 6V, one per side through its linkage, a PID on PWM every
# 0.1 s), jointed legs that keep their length (joint_placement: split), and a payload of up to
# its own 0.2 kg, on hills. The objective is a front of what a designer pays for, the
# battery's energy per metre [J/m], against bobbing (Eq. 3.1 deviation). Not the electrical
# cost of transport: dividing by the robot's own mass credits heavy tips (a search under it ends
# at the tip-mass bound, docs/openroach.md). Speed is a requirement, not a trade: a design
# slower than min_speed is refused, which closes the exploit of walking slowly (Eq. 3.2 and the
# report's weights reward it).
version: 1
name: openroach-hilly-straight
description: "OpenRoACH drivetrain, hilly terrain, straight path, energy per metre vs deviation front"
seed: 0
robot:
  gait_frequency: 0.6                           # commanded leg revolutions per second [Hz]
  drivetrain: {kind: dc_motor, motor: pololu_298_lp, coupling: per_side}
  joint_placement: split
terrain: {kind: hills, amplitude: 0.01, wavelength: 0.3, size: 4.0, seed: 0, friction: 0.8}
path: {kind: straight, length: 1.0}
controller: {kind: line_sensor}
episode: {steps: 1600, control_timestep: 0.003}  # 4.8 s: about 3 leg revolutions
conditions:
  terrain:
    seed: {min: 1, max: 1000000}                # another hill map per episode
    amplitude: {min: 0.008, max: 0.012}         # hill height [m]
    friction: {min: 0.6, max: 1.0}              # ground sliding friction [-]
  start:
    position_noise: 0.005                       # std of the start offset [m]
    heading_noise: 0.05                         # std of the start heading [rad]
    gait_phase: {min: 0.0, max: 6.2831}         # gait phase at the start [rad]
  robot:
    payload: {min: 0.0, max: 0.2}               # mass at the body's centre [kg]
  sensing:
    line_noise: 0.005                           # std of the sensed line offset [m]
design_space:
  initial: random
constraints:
  max_leg_volume_ratio: 0.25
  max_leg_mass_ratio: 0.20
  min_speed: 0.06                               # [m/s]: the standard leg walks about 0.09
objective:
  kind: pareto
  metrics: [electrical_per_metre, deviation]
  # twice the standard leg's metrics on 8 varied episodes (7.00 J/m, 0.629 m; `roachevo
  # evaluate ... --design standard --episodes 8`), stated so every run and arm shares it
  reference: {electrical_per_metre: 14.0, deviation: 1.26}
optimiser:
  kind: nsga2
  population: 16
  iterations: 4
evolution:
  generations: 10                               # 640 evaluations; restart: never (nsga2's default)
evaluation:
  episodes: 4                                   # condition draws per design
  aggregate: mean
  backend: process
validation:
  episodes: 32
  top_k: 8                                      # front members validated beside the standard leg
