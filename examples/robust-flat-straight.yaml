# yaml-language-server: $schema=../schemas/roachevo-spec.schema.json
# The thesis's flat-straight scenario, scored under variation and validated on held-out
# conditions (docs/variation.md): every episode meets other ground, start, payload and sensor
# noise, drawn from its seed; designs of an iteration meet the same draws (paired); at the end
# the 5 best designs and the standard leg meet 32 fresh held-out episodes.
version: 1
name: robust-flat-straight
description: "flat surface, straight path, varied conditions, held-out validation"
seed: 0
terrain: {kind: flat, friction: 0.8}
path: {kind: straight, length: 1.0}
controller: {kind: line_sensor}
episode: {steps: 800, control_timestep: 0.003}
conditions:
  terrain:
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
