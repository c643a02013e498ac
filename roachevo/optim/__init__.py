"""Ask/tell optimisers over genomes, loaded on demand by kind.

Kinds: ``reinforce`` (report 3.5), ``actor_critic`` (3.6), ``hill_climb`` (the report's
baseline), ``genetic`` (Algorithm 1), ``cmaes`` (the ``cma`` library),
``random`` (the floor), Optuna's ``tpe``, ``gp`` (one objective), ``nsga2`` and ``motpe``
(fronts), and ``map_elites`` (pyribs: the best design of every atlas cell).
A kind's module is imported the first time it is asked for, so a hill-climbing run never
pays for importing torch (about 1.5 s and 250 MiB), only CMA-ES imports ``cma`` and only
MAP-Elites imports ``ribs`` (7-10 s: numba, scikit-learn, pandas and torch).
"""

from __future__ import annotations

import importlib
from typing import Any

from roachevo.optim import base
from roachevo.optim.base import CellAxis, Optimiser, SearchSpace, register

MODULES = {
    "reinforce": "roachevo.optim.reinforce",
    "actor_critic": "roachevo.optim.actor_critic",
    "hill_climb": "roachevo.optim.hill_climb",
    "genetic": "roachevo.optim.genetic",
    "cmaes": "roachevo.optim.cmaes",
    "random": "roachevo.optim.random_search",
    "tpe": "roachevo.optim.optuna_samplers",
    "gp": "roachevo.optim.optuna_samplers",
    "nsga2": "roachevo.optim.optuna_samplers",
    "motpe": "roachevo.optim.optuna_samplers",
    "map_elites": "roachevo.optim.map_elites",
}
_CLASSES = {
    "Reinforce": "reinforce",
    "ActorCritic": "actor_critic",
    "HillClimb": "hill_climb",
    "Genetic": "genetic",
    "Cmaes": "cmaes",
    "RandomSearch": "random",
    "Tpe": "tpe",
    "Gp": "gp",
    "Nsga2": "nsga2",
    "Motpe": "motpe",
    "MapElites": "map_elites",
}


def load(kind: str) -> type[Optimiser]:
    """The optimiser class of ``kind``, importing its module if needed."""
    if kind not in MODULES:
        raise KeyError(f"no optimiser of kind {kind!r}; known: {sorted(MODULES)}")
    importlib.import_module(MODULES[kind])
    return base.registered()[kind]


def registered() -> dict[str, type[Optimiser]]:
    """Every optimiser class by kind (imports them all)."""
    return {kind: load(kind) for kind in MODULES}


def create(space: SearchSpace, options: Any, seed: int) -> Optimiser:
    """The optimiser of kind ``options.kind``."""
    return load(options.kind)(space, options, seed)


def __getattr__(name: str) -> Any:
    """``from roachevo.optim import Reinforce`` still works, lazily."""
    if name in _CLASSES:
        return load(_CLASSES[name])
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    *_CLASSES,
    "CellAxis",
    "Optimiser",
    "SearchSpace",
    "create",
    "load",
    "register",
    "registered",
]
