# yaml-language-server: $schema=../schemas/roachevo-spec.schema.json
# A design atlas of the report's flat-straight scenario (docs/atlas.md): the best leg tip of
# every shape and joint count, each validated on 32 held-out episodes, paired with the standard
# leg and with the atlas's best. It answers "I want a rounded tip, or a knee, for other
# reasons: what does it cost me?", which a single-best search cannot. The thesis's legs
# (joints extend the leg, robot.joint_placement: extend) and its objective, scored under the
# variation of examples/robust-flat-straight.yaml; MAP-Elites (pyribs) fills the cells.
version: 1
name: atlas-flat-straight
description: "flat surface, straight path: the best tip of every shape x joint count, validated"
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
  primitives: [cube, cylinder, sphere]
  joints: {min: 0, max: 3}
  initial: random
constraints: {max_leg_volume_ratio: 0.25, max_leg_mass_ratio: 0.20}
objective:
  terms:
    - {metric: cost_of_transport, weight: 0.025}
    - {metric: deviation, weight: 1.0}
optimiser:
  kind: map_elites                              # pyribs: one elite per cell
  emitter: iso_line
  population: 16
  iterations: 4
evolution:
  generations: 15                               # 960 designs in all
evaluation:
  episodes: 2                                   # condition draws per design
  aggregate: mean
  backend: process
validation:
  episodes: 32                                  # per cell, the standard leg on the same ones
  top_k: 3
atlas:
  cells: [primitive, joints]                    # 3 shapes x 4 joint counts = 12 cells
