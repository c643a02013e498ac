"""Staged evaluation: an iteration's designs scored one episode per round, some stopped early.

For an optimiser whose ``staged`` is true (``roachevo.optim.base``; ``tpe`` and ``gp`` with
``noise_handling``) the loop evaluates the asked designs in rounds through the same
``backend.evaluate(designs, seeds)``. Round ``e`` gives every running design the ``e``-th of
the seeds it would have had in one call, so under common random numbers the designs of a round
meet the same episode, and a stopped design's episodes are a prefix of its full list. After
every round but the last, the optimiser's ``report(e, values)`` gets episode ``e``'s value of
each running design (its episode objective plus the design's constraint penalty) and names
the designs to stop (pruned). A design whose episode failed, or that was never simulated
(``infeasible: reject``), stops too without being reported: its evaluation has failed whatever
follows. The standard and initial designs get all their episodes in the first round's call.

A design's evaluation is then :func:`merge` of its rounds: exactly what one call with the
seeds it ran would give (``roachevo.sim.evaluate.combine`` over its episodes in seed order;
only ``wall_time``, a measurement, differs), so its stored row and episode rows are those of
the episodes it ran. A pruned row is an unfailed search row with fewer ``seeds`` than
``evaluation.episodes``; its objective is the aggregate over those episodes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace

from roachevo.backends.base import Backend
from roachevo.design.constraints import penalty
from roachevo.design.record import Design
from roachevo.optim.base import Optimiser
from roachevo.sim.evaluate import Evaluation, combine
from roachevo.spec.model import Spec


def evaluate_in_rounds(
    spec: Spec,
    backend: Backend,
    optimiser: Optimiser,
    designs: Sequence[Design],
    seeds: Sequence[Sequence[int]],
    extra: Sequence[tuple[Design, Sequence[int]]] = (),
) -> tuple[list[Evaluation], list[Evaluation], frozenset[int]]:
    """(the designs' evaluations, the ``extra`` designs' full evaluations, the pruned slots)."""
    n = len(designs)
    first = backend.evaluate(
        [*designs, *(d for d, _ in extra)], [*(s[:1] for s in seeds), *(s for _, s in extra)]
    )
    parts = [[result] for result in first[:n]]
    pruned: set[int] = set()
    done = {c for c in range(n) if math.isinf(episode_value(spec, first[c]))}
    for e in range(1, len(seeds[0]) if n else 0):
        values = {c: episode_value(spec, parts[c][-1]) for c in range(n) if c not in done}
        stop = optimiser.report(e - 1, values) if values else ()
        pruned.update(stop)
        done.update(stop)
        running = [c for c in range(n) if c not in done]
        if not running:
            break
        results = backend.evaluate(
            [designs[c] for c in running], [seeds[c][e : e + 1] for c in running]
        )
        for c, result in zip(running, results, strict=True):
            parts[c].append(result)
            if math.isinf(episode_value(spec, result)):
                done.add(c)  # failed: never reported again
    return [merge(spec, p) for p in parts], list(first[n:]), frozenset(pruned)


def episode_value(spec: Spec, part: Evaluation) -> float:
    """The value of a one-episode round: the episode's objective plus the design's penalty
    (not the round's own aggregate, which would apply ``min_speed`` to one episode);
    ``inf`` when the episode failed or the design was not simulated."""
    if not part.episodes or part.episodes[-1].failure is not None:
        return math.inf
    return part.episodes[-1].objective + penalty(spec, part.feasibility)


def merge(spec: Spec, parts: Sequence[Evaluation]) -> Evaluation:
    """One design's evaluation over its rounds, as one call with their seeds would give it."""
    first = parts[0]
    seeds = tuple(s for p in parts for s in p.seeds)
    episodes = tuple(x for p in parts for x in p.episodes)
    if not episodes:  # never simulated: rejected with its reason
        return replace(first, seeds=seeds)
    return combine(spec, first.design, first.feasibility, episodes, seeds)
