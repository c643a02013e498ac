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


def derive_seed(root: int, *path: int) -> int:
    """A 32-bit seed for the stream named by ``path`` under the run seed ``root``."""
    if root < 0 or any(p < 0 for p in path):
        raise ValueError("seeds and seed paths are non-negative integers")
    return int(np.random.SeedSequence(root, spawn_key=path).generate_state(1)[0])


def rng_for(root: int, *path: int) -> np.random.Generator:
    """A numpy generator for the stream named by ``path``."""
    return np.random.default_rng(np.random.SeedSequence(root, spawn_key=path))
