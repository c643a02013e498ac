"""Ask/tell optimisers over genomes; importing this package registers all of them.

Kinds: ``reinforce`` (report 3.5), ``actor_critic`` (3.6), ``hill_climb`` (the report's
baseline), ``genetic`` (Algorithm 1), ``cmaes`` (the ``cma`` library), ``random`` (the floor).
"""

from __future__ import annotations

from typing import Any

from roachevo.optim.actor_critic import ActorCritic
from roachevo.optim.base import Optimiser, SearchSpace, register, registered
from roachevo.optim.cmaes import Cmaes
from roachevo.optim.genetic import Genetic
from roachevo.optim.hill_climb import HillClimb
from roachevo.optim.random_search import RandomSearch
from roachevo.optim.reinforce import Reinforce


def create(space: SearchSpace, options: Any, seed: int) -> Optimiser:
    """The registered optimiser of kind ``options.kind``."""
    kinds = registered()
    if options.kind not in kinds:
        raise KeyError(f"no optimiser of kind {options.kind!r}; known: {sorted(kinds)}")
    return kinds[options.kind](space, options, seed)


__all__ = [
    "ActorCritic",
    "Cmaes",
    "Genetic",
    "HillClimb",
    "Optimiser",
    "RandomSearch",
    "Reinforce",
    "SearchSpace",
    "create",
    "register",
    "registered",
]
