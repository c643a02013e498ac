# yaml-language-server: $schema=../schemas/roachevo-study.schema.json
# The report's grid on the robust scenarios of docs/variation.md: every episode meets other
# ground, start, payload and sensor noise, and each run's 5 best designs and the standard leg
# are validated on 32 held-out episodes. The curved scenarios are the straight ones with the
# report's arc path. A second grid searches the deviation / cost-of-transport front with
# NSGA-II (docs/tradeoffs.md). Budgets are those of the robust and pareto examples.
version: 1
name: robust
description: "the report's grid under varied conditions, validated on held-out episodes"
scenarios:
  robust-flat-straight: {spec: robust-flat-straight.yaml}
  robust-flat-curved:
    spec: robust-flat-straight.yaml
    set: {path: {kind: arc, radius: 0.5, angle: 90}}
  robust-hilly-straight: {spec: robust-hilly-straight.yaml}
  robust-hilly-curved:
    spec: robust-hilly-straight.yaml
    set: {path: {kind: arc, radius: 0.5, angle: 90}}
  pareto-flat-straight: {spec: pareto-flat-straight.yaml}
  pareto-hilly-straight: {spec: pareto-hilly-straight.yaml}
grids:
  - scenarios: [robust-flat-straight, robust-flat-curved, robust-hilly-straight, robust-hilly-curved]
    axes:
      optimiser:
        reinforce: {optimiser.kind: reinforce}
        actor_critic: {optimiser.kind: actor_critic}
        hill_climb: {optimiser.kind: hill_climb}
    seeds: 0-4
  - scenarios: [pareto-flat-straight, pareto-hilly-straight]
    axes:
      optimiser:
        nsga2: {optimiser.kind: nsga2}
    seeds: 0-4
transfer:
  - {train: robust-flat-straight, test: robust-flat-curved}
  - {train: robust-hilly-straight, test: robust-hilly-curved}
