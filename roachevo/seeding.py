"""Every random draw of a run flows from its seed through :func:`derive_seed`.

A seed is derived from the run seed and a path of non-negative integers naming what it is for
(e.g. ``(EVALUATION, generation, iteration, candidate, episode)``), with numpy's
``SeedSequence``: independent streams, no dependence on the order or process in which they are
drawn.
"""

from __future__ import annotations

import numpy as np

# First element of a seed path: what the stream is for.
EVALUATION = 0  # (EVALUATION, generation, iteration, candidate, episode)
OPTIMISER = 1  # (OPTIMISER,)
MUTATION = 2  # (MUTATION, generation)
INITIAL = 3  # (INITIAL,)
RESAMPLE = 4  # (RESAMPLE, generation, iteration)
STANDALONE = 5  # (STANDALONE, episode): `roachevo evaluate`
VALIDATION = 6  # (VALIDATION, episode): held-out validation, disjoint from the search's
REFERENCE = 7  # (REFERENCE, episode) under root 0: a front's default reference point
SCALARISATION = 8  # (SCALARISATION, generation): ParEGO weights of a pareto objective

SEED_SCHEME = 2
"""Version of how a run's episode seeds are derived, stored in every run's manifest.

1 (roachevo 0.1): episode e of candidate c in iteration i of generation g has
``(EVALUATION, g, i, c, e)``; the standard design uses ``i = iterations``, the initial design
``i = iterations + 1``. 2: each episode seed also draws the episode's conditions (spawn key 0 of
the seed) and start-pose noise (spawn key 1); under common random numbers
(``evaluation.common_conditions``) every candidate of an iteration uses candidate 0's seeds
``(EVALUATION, g, i, 0, e)``, and the standard and initial designs those of iteration 0;
without them the seeds are scheme 1's; a slot the optimiser marks fresh (a re-evaluation,
``Optimiser.fresh_slots``; never slot 0) keeps scheme 1's ``(EVALUATION, g, i, c, e)`` under
common random numbers too, episodes no other design of the run meets. Validation episodes use
``(VALIDATION, e)``.
The streams added since (REFERENCE, SCALARISATION, fresh slots) draw nothing that existed
before them, so they leave scheme 2's numbers as they were."""


def derive_seed(root: int, *path: int) -> int:
    """A 32-bit seed for the stream named by ``path`` under the run seed ``root``."""
    if root < 0 or any(p < 0 for p in path):
        raise ValueError("seeds and seed paths are non-negative integers")
    return int(np.random.SeedSequence(root, spawn_key=path).generate_state(1)[0])


def rng_for(root: int, *path: int) -> np.random.Generator:
    """A numpy generator for the stream named by ``path``."""
    return np.random.default_rng(np.random.SeedSequence(root, spawn_key=path))
