"""The ask/tell contract every optimiser follows, and the registry of optimisers.

An optimiser searches over :class:`~roachevo.design.genome.Genome` vectors only: it never sees
the simulator, files or the console. Lower objective values are better.

Call order, once per generation of the outer loop (Algorithm 2 of the report)::

    opt.start(candidate)              # centre the search on the generation's candidate
    for _ in range(options.iterations):
        genomes = opt.ask()           # exactly options.population genomes
        fresh = opt.fresh_slots()     # slots scored on episodes of their own (usually none)
        opt.tell(genomes, objectives) # the same genomes, one objective each (math.inf = failed)
    best, value = opt.best()          # best genome told since start()

With ``evolution.restart: never`` the loop calls ``start`` once, before the first generation,
and then only ask/tell for the whole budget.

Fronts: with ``SearchSpace.n_objectives = k > 1`` the loop also passes ``vectors`` to
``tell``, one k-vector per genome (each objective normalised by its reference, minimised,
``math.inf`` = failed). An optimiser with ``multi_objective = True`` learns from the vectors
(:meth:`Optimiser._tell_front`); every other one from the scalar ``objectives`` alone (the loop
scalarises the vectors for it). ``best()`` always ranks by the scalar objectives.

Fresh episodes (noise-aware search): after each ``ask()`` the loop calls ``fresh_slots()``,
the slots of that ask (never slot 0) whose genomes must be scored on episodes of their own,
disjoint from the episodes the iteration's other slots share under common random numbers; an
optimiser re-evaluates a genome there to measure how much its score owes to its episodes
(CMA-ES's ``noise_handling``). Default: none, and every slot is scored as before. The answer
must follow from the optimiser's state (so a restored optimiser gives the same one) and never
changes what ``population`` counts: every slot, fresh or not, is one evaluation.

Staged evaluation (noise-aware search by pruning): an optimiser whose ``staged`` is true
has each ask's designs scored in rounds of one episode, in episode order, and may stop some
of them early::

    genomes = opt.ask()
    for e in range(episodes - 1):     # after every round but the last
        stop = opt.report(e, {c: value_c_e for c in running})
        running -= stop               # their remaining episodes are never run
    opt.tell(genomes, objectives)     # each design's aggregate over the episodes it ran

``value_c_e`` is slot ``c``'s objective on episode ``e`` plus its constraint penalty; a slot
whose episode failed is never reported again (its evaluation has failed whatever follows),
so every reported value is finite. Under common random numbers episode ``e`` of every slot
met the same seed: the values of one round are paired. ``report`` returns the slots to stop
(a subset of those reported; never all of them) and must follow from the optimiser's state.
A stopped slot is *pruned*: its objective at ``tell`` is the aggregate of a prefix of its
episodes, so it never becomes ``best()`` and the loop never ranks it as a generation's best.
An ask told without reports is a full evaluation. Default: ``staged`` is false, ``report`` is
never called, and every design gets all its episodes in one call, as before.

``state_dict()`` may be called between any two calls; ``load_state_dict(opt.state_dict())`` on
a freshly constructed optimiser with the same arguments must make it continue exactly as the
original would (same asks, same bests). State dicts hold only JSON-compatible values, numpy
arrays and torch tensors, never pickled objects.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from roachevo.design.genome import Genome


@dataclass(frozen=True)
class CellAxis:
    """One axis of an atlas's cells, as an optimiser sees it (``roachevo.evolve.atlas``).

    ``gene`` indexes the genome's flat form (:meth:`Genome.to_list`: continuous genes first,
    then categorical ones). A categorical gene has one cell per choice (``bins`` = its number
    of choices); a continuous gene has ``bins`` equal cells over its normalised range
    ``[0, 1]`` (after reflection), so a log-scaled gene gets log-spaced cells in SI units.
    """

    gene: int
    bins: int


@dataclass(frozen=True)
class SearchSpace:
    """What an optimiser knows of the design space: gene counts, and the atlas's cell axes
    (empty without an atlas; a quality-diversity optimiser needs them)."""

    n_cont: int
    cat_sizes: tuple[int, ...]
    n_objectives: int = 1
    cells: tuple[CellAxis, ...] = ()


class Optimiser(ABC):
    """Base class: public methods do the bookkeeping, ``_ask``/``_tell`` hold the algorithm."""

    kind: str = ""
    multi_objective: bool = False

    def __init__(self, space: SearchSpace, options: Any, seed: int):
        self.space = space
        self.options = options
        self.population: int = options.population
        self.rng = np.random.default_rng(seed)
        self._pending: list[Genome] | None = None
        self._best: tuple[Genome, float] | None = None
        self._rounds = 0  # reports on the pending ask (staged evaluation)
        self._stopped: set[int] = set()  # slots of the pending ask stopped by report()

    @property
    def staged(self) -> bool:
        """Whether the loop scores this optimiser's asks in rounds (:meth:`report`)."""
        return False

    def start(self, candidate: Genome) -> None:
        """Begin a generation centred on ``candidate``; forgets the previous best."""
        self._pending = None
        self._best = None
        self._start(candidate)

    def ask(self) -> list[Genome]:
        """Exactly ``population`` genomes to evaluate next."""
        if self._pending is not None:
            raise RuntimeError("ask() called twice without tell()")
        genomes = self._ask()
        if len(genomes) != self.population:
            raise AssertionError(f"{self.kind} asked {len(genomes)} != {self.population}")
        self._pending = genomes
        self._rounds, self._stopped = 0, set()
        return genomes

    def fresh_slots(self) -> tuple[int, ...]:
        """The slots of the pending ask to score on fresh episodes of their own (ascending,
        each in ``1 .. population - 1``); empty unless the optimiser re-evaluates."""
        if self._pending is None:
            raise RuntimeError("fresh_slots() without a pending ask()")
        slots = tuple(int(c) for c in self._fresh_slots())
        if list(slots) != sorted(set(slots)) or any(not 0 < c < self.population for c in slots):
            raise AssertionError(f"{self.kind} marked fresh slots {slots} of {self.population}")
        return slots

    def report(self, episode: int, values: Mapping[int, float]) -> tuple[int, ...]:
        """Episode ``episode``'s value of each running slot of the pending ask (staged
        evaluation); returns the slots to stop, ascending."""
        if self._pending is None or not self.staged:
            raise RuntimeError("report() needs a pending ask() of a staged optimiser")
        running = {c for c in range(self.population) if c not in self._stopped}
        if episode != self._rounds or not set(values) <= running:
            raise RuntimeError(f"report() of episode {episode} for slots {sorted(values)}")
        reported = {int(c): float(v) for c, v in sorted(values.items())}
        if not all(math.isfinite(v) for v in reported.values()):
            raise ValueError("report() takes finite values (a failed episode is not reported)")
        stop = tuple(sorted({int(c) for c in self._report(episode, reported)}))
        if not set(stop) <= set(values) or (values and len(stop) == len(values)):
            raise AssertionError(f"{self.kind} stopped {stop} of the running {sorted(values)}")
        self._rounds += 1
        self._stopped.update(stop)
        return stop

    def tell(
        self,
        genomes: Sequence[Genome],
        objectives: Sequence[float],
        vectors: Sequence[Sequence[float]] | None = None,
    ) -> None:
        """Report the objectives (lower is better; ``math.inf`` = failed) of the last ask, and
        for a front the objective vectors (required by a ``multi_objective`` optimiser)."""
        if self._pending is None or list(genomes) != self._pending:
            raise RuntimeError("tell() must receive exactly the genomes of the last ask()")
        values = [float(v) if math.isfinite(v) else math.inf for v in objectives]
        if len(values) != len(genomes):
            raise ValueError(f"{len(genomes)} genomes but {len(values)} objectives")
        fronts = self._vectors(vectors, len(values))
        for c, (genome, value) in enumerate(zip(genomes, values, strict=True)):
            if c in self._stopped:  # pruned: a prefix of its episodes, never the best
                continue
            if self._best is None or value < self._best[1]:
                self._best = (genome, value)
        self._pending, self._rounds, self._stopped = None, 0, set()
        if self.multi_objective:
            self._tell_front(list(genomes), fronts)
        else:
            self._tell(list(genomes), values)

    def _vectors(
        self, vectors: Sequence[Sequence[float]] | None, n: int
    ) -> list[tuple[float, ...]]:
        if vectors is None:
            if self.multi_objective:
                raise ValueError(f"{self.kind} searches a front: tell() needs vectors")
            return []
        k = self.space.n_objectives
        out = [tuple(float(x) if math.isfinite(x) else math.inf for x in v) for v in vectors]
        if len(out) != n or any(len(v) != k for v in out):
            raise ValueError(f"tell() needs {n} vectors of {k} objectives")
        return out

    def best(self) -> tuple[Genome, float]:
        """The best genome told since :meth:`start` and its objective."""
        if self._best is None:
            raise RuntimeError("best() before any tell()")
        return self._best

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue exactly: RNG state, best, algorithm state."""
        best = None if self._best is None else [self._best[0].to_list(), self._best[1]]
        state: dict[str, Any] = {
            "kind": self.kind,
            "rng": self.rng.bit_generator.state,
            "best": best,
            "pending": None if self._pending is None else [g.to_list() for g in self._pending],
            "algorithm": self._state(),
        }
        if self.staged:  # only then: every other optimiser's state is as before
            state["rounds"], state["stopped"] = self._rounds, sorted(self._stopped)
        return state

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`state_dict` of an optimiser built with the same arguments."""
        if state.get("kind") != self.kind:
            raise ValueError(f"state of a {state.get('kind')!r} optimiser, not {self.kind!r}")
        self.rng.bit_generator.state = state["rng"]
        best = state["best"]
        n = self.space.n_cont
        self._best = None if best is None else (Genome.from_list(best[0], n), float(best[1]))
        pending = state["pending"]
        self._pending = None if pending is None else [Genome.from_list(g, n) for g in pending]
        self._rounds = int(state.get("rounds", 0))
        self._stopped = {int(c) for c in state.get("stopped", ())}
        self._load(state["algorithm"])

    @abstractmethod
    def _start(self, candidate: Genome) -> None: ...

    @abstractmethod
    def _ask(self) -> list[Genome]: ...

    @abstractmethod
    def _tell(self, genomes: list[Genome], objectives: list[float]) -> None: ...

    def _fresh_slots(self) -> tuple[int, ...]:
        """The fresh slots of the pending ask (:meth:`fresh_slots`); none by default."""
        return ()

    def _report(self, episode: int, values: dict[int, float]) -> tuple[int, ...]:
        """The slots to stop after ``episode`` (:meth:`report`; staged optimisers only)."""
        raise NotImplementedError(f"{self.kind} does not stage its evaluations")

    def _tell_front(self, genomes: list[Genome], vectors: list[tuple[float, ...]]) -> None:
        """The algorithm's update from objective vectors (``multi_objective`` optimisers)."""
        raise NotImplementedError(f"{self.kind} does not search fronts")

    @abstractmethod
    def _state(self) -> dict[str, Any]: ...

    @abstractmethod
    def _load(self, state: dict[str, Any]) -> None: ...


def penalise_failures(objectives: Sequence[float]) -> np.ndarray | None:
    """Objectives with ``inf`` (failed evaluations) replaced by the worst finite value plus
    ``max(1, worst - best)``, so a failure ranks last; ``None`` when nothing is finite."""
    values = np.asarray(objectives, dtype=float)
    finite = np.isfinite(values)
    if not finite.any():
        return None
    worst, best = values[finite].max(), values[finite].min()
    return np.where(finite, values, worst + max(1.0, worst - best))


Factory = Callable[[SearchSpace, Any, int], Optimiser]
_REGISTRY: dict[str, type[Optimiser]] = {}


def register(cls: type[Optimiser]) -> type[Optimiser]:
    """Class decorator: add an optimiser under its ``kind``; duplicate kinds are refused."""
    if not cls.kind:
        raise ValueError(f"{cls.__name__} has no kind")
    if cls.kind in _REGISTRY:
        raise ValueError(f"an optimiser named {cls.kind!r} is already registered")
    _REGISTRY[cls.kind] = cls
    return cls


def registered() -> dict[str, type[Optimiser]]:
    """The registered optimiser classes by kind (a copy)."""
    return dict(_REGISTRY)
