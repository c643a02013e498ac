# yaml-language-server: $schema=../schemas/roachevo-spec.schema.json
# Thesis scenario: flat surface, curved path (report section 5.3)
# Report settings (Sheung 2020, ch. 4): 800 control steps of 3 ms, G = 50 generations,
# objective 0.025 * cost of transport (Eq. 3.2) + 1.0 * deviation (Eq. 3.1), a random start.
version: 1
name: flat-curved
description: "flat surface, curved path (report section 5.3)"
seed: 0
terrain: {kind: flat}
path: {kind: arc, radius: 0.5, angle: 90}
controller: {kind: line_sensor}
episode: {steps: 800, control_timestep: 0.003}
design_space:
  initial: random
constraints: {max_leg_volume_ratio: 0.25, max_leg_mass_ratio: 0.20}
objective:
  terms:
    - {metric: cost_of_transport, weight: 0.025}
    - {metric: deviation, weight: 1.0}
optimiser:
  kind: reinforce
  population: 16
  iterations: 4
evolution:
  generations: 50
evaluation:
  episodes: 1
  backend: process
