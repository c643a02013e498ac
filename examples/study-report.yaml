# yaml-language-server: $schema=../schemas/roachevo-study.schema.json
# The report's own grid (Sheung 2020, ch. 5): four scenarios x {REINFORCE, actor-critic,
# hill climbing} x five random starts x G = 50 generations, the standard leg as every run's
# reference line; the Eq. 3.3 variant with actor-critic on flat-straight (its Fig. 5.6); and
# the designs trained on straight paths re-evaluated on the curved ones (report 5.5). Every
# final design is also validated on 32 held-out episodes of its scenario's robust variant
# (docs/variation.md: other ground, start, payload and sensor noise per episode), since the
# report's scenarios are deterministic and a search objective is no evidence of its own.
# 65 runs, about 224,000 episodes: `roachevo study examples/study-report.yaml --dry-run`.
version: 1
name: report
description: "the report's experiments at full budget (docs/reproduction.md)"
scenarios:
  flat-straight: {spec: flat-straight.yaml}
  flat-curved: {spec: flat-curved.yaml}
  hilly-straight: {spec: hilly-straight.yaml}
  hilly-curved: {spec: hilly-curved.yaml}
  robust-flat-straight: {spec: robust-flat-straight.yaml}
  robust-flat-curved:
    spec: robust-flat-straight.yaml
    set: {path: {kind: arc, radius: 0.5, angle: 90}}
  robust-hilly-straight: {spec: robust-hilly-straight.yaml}
  robust-hilly-curved:
    spec: robust-hilly-straight.yaml
    set: {path: {kind: arc, radius: 0.5, angle: 90}}
grids:
  - scenarios: [flat-straight, flat-curved, hilly-straight, hilly-curved]
    axes:
      optimiser:
        reinforce: {optimiser.kind: reinforce}
        actor_critic: {optimiser.kind: actor_critic}
        hill_climb: {optimiser.kind: hill_climb}
    seeds: 0-4
  - scenarios: [flat-straight]          # report 5.1.1, Fig. 5.6: Eq. 3.3 replaces Eq. 3.1
    axes:
      objective:
        eq3_3:
          objective.terms:
            - {metric: cost_of_transport, weight: 0.025}
            - {metric: normalized_deviation, weight: 1.0}
      optimiser:
        actor_critic: {optimiser.kind: actor_critic}
    seeds: 0-4
transfer:
  - {train: flat-straight, test: flat-curved}
  - {train: hilly-straight, test: hilly-curved}
  - {train: flat-straight, test: robust-flat-straight}     # held-out validation
  - {train: flat-curved, test: robust-flat-curved}
  - {train: hilly-straight, test: robust-hilly-straight}
  - {train: hilly-curved, test: robust-hilly-curved}
