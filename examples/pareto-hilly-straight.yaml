# yaml-language-server: $schema=../schemas/roachevo-spec.schema.json
# The trade-off the report's weights hide: bobbing (Eq. 3.1 deviation) against efficiency
# (Eq. 3.2 cost of transport), searched as a front by NSGA-II on hilly ground, under varied
# conditions, with the front validated on held-out episodes (docs/tradeoffs.md).
version: 1
name: pareto-hilly-straight
description: "hilly surface, straight path, deviation vs cost of transport front"
seed: 0
terrain: {kind: hills, amplitude: 0.01, wavelength: 0.3, size: 4.0, seed: 0}
path: {kind: straight, length: 1.0}
controller: {kind: line_sensor}
episode: {steps: 800, control_timestep: 0.003}
conditions:
  terrain:
    friction: {min: 0.6, max: 1.0}              # ground sliding friction [-]
  start:
    heading_noise: 0.05                         # std of the start heading [rad]
    gait_phase: {min: 0.0, max: 6.2831}         # gait phase at the start [rad]
  sensing:
    line_noise: 0.005                           # std of the sensed line offset [m]
design_space:
  initial: random
constraints: {max_leg_volume_ratio: 0.25, max_leg_mass_ratio: 0.20}
objective:
  kind: pareto
  metrics: [deviation, cost_of_transport]
  # reference left out: twice the standard leg's metrics, resolved when the run starts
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
