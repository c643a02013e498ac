# yaml-language-server: $schema=../schemas/roachevo-spec.schema.json
# Rough ground at leg scale, straight path (issue 8: ground that tests legs)
# Otherwise the report's settings (Sheung 2020, ch. 4): 800 control steps of 3 ms, G = 50
# generations, objective 0.025 * cost of transport (Eq. 3.2) + 1.0 * deviation (Eq. 3.1),
# a random start. bench/evaluate.py times the evaluator on it.
version: 1
name: rough-straight
description: "rough ground at leg scale (6 mm bumps, 3 cm correlation length), straight path"
seed: 0
terrain: {kind: rough, amplitude: 0.006, correlation_length: 0.03, resolution: 0.01, size: 3.0}
path: {kind: straight, length: 1.0}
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
