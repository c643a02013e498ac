# yaml-language-server: $schema=../schemas/roachevo-study.schema.json
# The report's shape and joint claims asked of design atlases (docs/atlas.md, docs/
# reproduction.md): on the report's four scenarios, scored under the robust variation, the best
# tip of every shape x joint count, each validated on 32 held-out episodes paired with the
# standard leg. Three robot models: the thesis's legs (every joint lengthens the leg,
# `extend`), legs whose joints divide the existing spoke (`split`), so "a knee" is not also "a
# longer leg", and OpenRoACH's DC-motor drivetrain with split legs (`openroach`).
# Six seeds per arm: the smallest exact signed-rank p over seeds is 2 / 2^6 = 0.031, so a
# difference can be declared between seeds at all (five seeds cannot go below 0.0625).
# `python bench/atlas.py` turns the finished runs into docs/data/atlas.json and the tables of
# docs/atlas.md. `roachevo study examples/study-atlas.yaml --dry-run` lists the runs and cost.
version: 1
name: atlas
description: "atlases of the report's four scenarios: extend and split legs, and OpenRoACH's drivetrain (docs/atlas.md)"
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
  # the same atlases on OpenRoACH's drivetrain (docs/physics.md): two DC gearmotors, one per
  # side, at the real robot's 0.6 Hz (4.8 s episodes, about three revolutions), split joints,
  # payloads up to the robot's own 0.2 kg; 10 generations (640 designs), the straight paths
  - scenarios: [flat-straight, hilly-straight]
    axes:
      legs:
        openroach:
          robot.drivetrain: {kind: dc_motor, motor: pololu_298_lp, coupling: per_side}
          robot.joint_placement: split
          robot.gait_frequency: 0.6
          episode.steps: 1600
          conditions.robot: {payload: {min: 0.0, max: 0.2}}
          evolution.generations: 10
    seeds: 0-5
