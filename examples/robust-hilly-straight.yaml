# yaml-language-server: $schema=../schemas/roachevo-spec.schema.json
# The thesis's hilly-straight scenario, scored under variation and validated on held-out
# conditions (docs/variation.md): every episode meets other ground, start, payload and sensor
# noise, drawn from its seed; designs of an iteration meet the same draws (paired); at the end
# the 5 best designs and the standard leg meet 32 fresh held-out episodes.
version: 1
name: robust-hilly-straight
description: "hilly surface, straight path, varied conditions, held-out validation"
seed: 0
terrain: {kind: hills, amplitude: 0.01, wavelength: 0.3, size: 4.0, seed: 0}
path: {kind: straight, length: 1.0}
controller: {kind: line_sensor}
episode: {steps: 800, control_timestep: 0.003}
conditions:
  terrain:
    seed: {min: 1, max: 1000000}                # a new hill map every episode [-]
    amplitude: {min: 0.008, max: 0.012}         # peak hill height [m]
    wavelength: {min: 0.25, max: 0.35}          # distance between hill crests [m]
    friction: {min: 0.6, max: 1.0}              # ground sliding friction [-]
  start:
    position_noise: 0.005                       # std of the start offset [m]
    heading_noise: 0.05                         # std of the start heading [rad]
    gait_phase: {min: 0.0, max: 6.2831}         # gait phase at the start [rad]
  robot:
    payload: {min: 0.0, max: 0.05}              # mass at the body's centre [kg]
    torque_scale: {min: 0.9, max: 1.1}          # hip torque limit multiplier [-]
  sensing:
    line_noise: 0.005                           # std of the sensed line offset [m]
design_space:
  initial: random
constraints: {max_leg_volume_ratio: 0.25, max_leg_mass_ratio: 0.20}
objective:
  terms:
    - {metric: cost_of_transport, weight: 0.025}
    - {metric: deviation, weight: 1.0}
optimiser:
  kind: reinforce
  population: 8
  iterations: 4
evolution:
  generations: 30
evaluation:
  episodes: 4                                   # condition draws per design
  aggregate: mean
  backend: process
validation:
  episodes: 32
  top_k: 5
