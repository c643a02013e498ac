# yaml-language-server: $schema=../schemas/roachevo-study.schema.json
# The report's shape and joint claims asked of design atlases (docs/atlas.md, docs/
# reproduction.md): on the report's four scenarios, scored under the robust variation, the best
# tip of every shape x joint count, each validated on 32 held-out episodes paired with the
# standard leg. Two leg models: the thesis's (every joint lengthens the leg, `extend`) and
# legs whose joints divide the existing spoke (`split`), so "a knee" is not also "a longer leg".
# Six seeds per arm: the smallest exact signed-rank p over seeds is 2 / 2^6 = 0.031, so a
# difference can be declared between seeds at all (five seeds cannot go below 0.0625).
# `python bench/atlas.py` turns the finished runs into docs/data/atlas.json and the tables of
# docs/atlas.md. `roachevo study examples/study-atlas.yaml --dry-run` lists the runs and cost.
version: 1
name: atlas
description: "atlases of the report's four scenarios, extend and split legs (docs/atlas.md)"
scenarios:
  flat-straight: {spec: atlas-flat-straight.yaml}
  flat-curved:
    spec: atlas-flat-straight.yaml
    set: {path: {kind: arc, radius: 0.5, angle: 90}}
  hilly-straight:
    spec: atlas-flat-straight.yaml
    set:
      terrain: {kind: hills, amplitude: 0.01, wavelength: 0.3, size: 4.0, seed: 0}
      conditions.terrain:
        friction: {min: 0.6, max: 1.0}
        seed: {min: 1, max: 1000000}
        amplitude: {min: 0.008, max: 0.012}
        wavelength: {min: 0.25, max: 0.35}
  hilly-curved:
    spec: atlas-flat-straight.yaml
    set:
      path: {kind: arc, radius: 0.5, angle: 90}
      terrain: {kind: hills, amplitude: 0.01, wavelength: 0.3, size: 4.0, seed: 0}
      conditions.terrain:
        friction: {min: 0.6, max: 1.0}
        seed: {min: 1, max: 1000000}
        amplitude: {min: 0.008, max: 0.012}
        wavelength: {min: 0.25, max: 0.35}
grids:
  - scenarios: [flat-straight, flat-curved, hilly-straight, hilly-curved]
    axes:
      legs:
        extend: {robot.joint_placement: extend}
        split: {robot.joint_placement: split}
    seeds: 0-5
