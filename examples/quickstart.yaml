# yaml-language-server: $schema=../schemas/roachevo-spec.schema.json
# Quick start: a small REINFORCE run on flat ground and a straight path.
# Five generations of 2 iterations x 8 designs, one 800-step episode each.
version: 1
name: quickstart
description: Small REINFORCE run on a flat straight path; finishes in well under a minute.
seed: 0
terrain: {kind: flat}
path: {kind: straight, length: 1.0}
controller: {kind: pure_pursuit}
design_space:
  initial: random
objective:
  terms:
    - {metric: cost_of_transport, weight: 0.025}
    - {metric: deviation, weight: 1.0}
optimiser:
  kind: reinforce
  population: 8
  iterations: 2
evolution:
  generations: 5
evaluation:
  episodes: 1
  backend: serial
