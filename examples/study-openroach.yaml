# yaml-language-server: $schema=../schemas/roachevo-study.schema.json
# The report's questions asked again of the real robot (docs/openroach.md): OpenRoACH's DC
# gearmotors, one per side, jointed legs that keep their length, payloads up to 0.2 kg, and a
# front of battery energy per metre against deviation under a speed floor. Which tip shape
# wins, do joints help now, does co-designing the gait still gain, and how far is the standard
# leg from the front? Six seeds per arm, every front validated on held-out episodes: the arms
# are compared paired by seed, and 6 seeds are the fewest whose exact signed-rank test can go
# below 0.05 (2 / 2^6 = 0.031; five give at best 0.0625).
# `roachevo study examples/study-openroach.yaml --dry-run` lists the runs and their cost.
version: 1
name: openroach
description: "the report's questions on OpenRoACH's drivetrain (docs/openroach.md)"
scenarios:
  openroach-flat-straight: {spec: openroach-flat-straight.yaml}
  openroach-hilly-straight: {spec: openroach-hilly-straight.yaml}
grids:
  - scenarios: [openroach-flat-straight, openroach-hilly-straight]
    axes:
      genes:
        tips: {}                                # the report's six front-tip genes
        tipsgait: {design_space.gait: {frequency: {min: 0.3, max: 0.75}}}   # + leg speed [Hz]
    seeds: 0-5
