"""MAP-Elites through pyribs: the best design of every cell of an atlas.

MAP-Elites (Mouret & Clune 2015, arXiv:1504.04909) divides the design space into cells along a
few chosen genes and keeps, per cell, the best design found there (its *elite*). New designs
are variations of elites; a design enters the archive when its cell is empty or it beats the
cell's elite. The result is the archive, not one design, so the default restart is ``never``
(``RESTART_DEFAULTS``): one archive over the whole budget.

The contract (:mod:`roachevo.optim.base`) maps onto pyribs' ``GridArchive``, one ``Scheduler``
and ``options.emitters`` emitters, each asking ``population / emitters`` designs::

    start(candidate)   # first call: the archive; every call: fresh emitters at the candidate
    ask()              # scheduler.ask(): every emitter's solutions, decoded to genomes
    tell(g, values)    # scheduler.tell(-values, measures(g)): pyribs maximises
    best()             # the base class: the best value told since start()
    elites()           # the archive: (genome, value) of every filled cell

Emitters (``options.emitter``):

- ``iso_line``: ``IsoLineEmitter``, Iso+LineDD (Vassiliades & Mouret 2018, arXiv:1804.03906):
  for two uniformly drawn elites x_i, x_j, ``x_i + iso_sigma N(0, I) + line_sigma N(0, 1)
  (x_j - x_i)``, clipped to the box. While the archive is empty the emitters ask their initial
  solutions: the candidate plus uniform random designs (Mouret & Clune's random
  initialisation).
- ``cma_me``: ``EvolutionStrategyEmitter`` with the ``2imp`` ranker, CMA-ME's improvement
  emitter (Fontaine et al. 2020, arXiv:1912.02400): a CMA-ES from the candidate with step
  ``sigma0`` whose parents are the designs that entered the archive, ranked new cells first,
  then by the improvement of their cell; it restarts from a random elite when none entered.
  (ribs compiles its CMA-ES with numba on first use: about 10 s per process on 2 busy cores.)

Search vector x in [0, 1]^(n_cont + n_cat), as in :mod:`roachevo.optim.cmaes` (``relax`` /
``unrelax``): continuous genes, then one real per categorical gene decoded by
``floor(x * size)``.

Cells. Each :class:`~roachevo.optim.base.CellAxis` of ``space.cells`` is one archive dimension
of ``bins`` cells; its measure is taken from the decoded genome, so an asked x and its genome
land in the same cell. A categorical gene's measure is its index, range ``(-0.5, size - 0.5)``
with one cell per choice (``bins`` must equal ``size``); a continuous gene's measure is the
reflected gene in [0, 1], range ``(0, 1)``. The archive's epsilon is 0, so cell ``k`` of a
continuous axis is exactly ``min(floor(r * bins), bins - 1) == k``. Without ``space.cells``
every categorical gene is an axis (a space with none has one cell: an elitist search).

Failures (``math.inf``) never enter the archive: a failed design is no elite of its cell. The
archive filters them out of every add and reports them to the emitters as not added, with an
improvement below the batch's worst (:func:`~roachevo.optim.base.penalise_failures`), so they
rank last. A batch that failed entirely while the archive is still empty is not told to
pyribs (a CMA-ME restart would draw from the empty archive); a fresh *epoch* begins instead.

Epochs. An epoch is a set of emitters and a scheduler around the one archive, begun at the
first :meth:`start`, at every later :meth:`start` (``restart: per_generation``: the archive and
its elites are kept, an atlas accumulates; the emitters are built afresh at the new candidate)
and after an all-failed batch on an empty archive. Every draw flows from ``self.rng``: the
archive's seed at the first start, and per epoch one seed for the initial designs and one per
emitter. numpy's global RNG is never used.

State layout (no pickles; pyribs objects are rebuilt by *replay*)::

    {"archive_seed": int | None,                 # None before the first start
     "epochs": [{"x0": [float, ...],             # the candidate, relaxed
                 "seeds": [int, ...],            # initial designs, then one per emitter
                 "asked": [[[float, ...], ...]], # every ask's solutions, in order
                 "told": [[float, ...], ...]}]}  # the values told for them (inf = failed)

:meth:`load_state_dict` rebuilds the archive and replays every epoch's asks and tells,
raising if a replayed ask differs from the recorded one.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np

from roachevo.design.genome import Genome, reflect
from roachevo.optim.base import CellAxis, Optimiser, SearchSpace, penalise_failures, register
from roachevo.optim.cmaes import relax, unrelax

SEED_BOUND = 2**62


def cell_axes(space: SearchSpace) -> tuple[CellAxis, ...]:
    """``space.cells`` (checked), or one axis per categorical gene, or a single cell."""
    n = space.n_cont
    axes = space.cells or tuple(CellAxis(n + k, s) for k, s in enumerate(space.cat_sizes))
    for axis in axes:
        if not 0 <= axis.gene < n + len(space.cat_sizes) or axis.bins < 1:
            raise ValueError(f"cell axis {axis} is outside the genome or has no cells")
        if axis.gene >= n and axis.bins != space.cat_sizes[axis.gene - n]:
            size = space.cat_sizes[axis.gene - n]
            raise ValueError(f"categorical cell axis {axis} needs bins = {size}, its choices")
    return axes or (CellAxis(0, 1),)


def measure_ranges(space: SearchSpace, axes: tuple[CellAxis, ...]) -> list[tuple[float, float]]:
    """Each axis's measure range: index +- 0.5 for a categorical gene, [0, 1] otherwise."""
    n = space.n_cont
    return [(-0.5, axis.bins - 0.5) if axis.gene >= n else (0.0, 1.0) for axis in axes]


def measures_of(genome: Genome, space: SearchSpace, axes: tuple[CellAxis, ...]) -> list[float]:
    """The genome's measures: categorical index, or reflected continuous gene in [0, 1]."""
    n = space.n_cont
    cont = reflect(np.asarray(genome.cont, dtype=float))
    return [float(genome.cat[a.gene - n]) if a.gene >= n else float(cont[a.gene]) for a in axes]


@functools.cache
def _archive_class() -> type:
    """``SuccessArchive``: a ``GridArchive`` that never stores a failed evaluation."""
    from ribs.archives import GridArchive  # here: ribs imports numba, sklearn, torch (7-10 s)

    class SuccessArchive(GridArchive):
        """Adds only the rows not ``failed``; failed rows come back as not added (status 0)
        with an improvement below the batch's worst, so every ranker puts them last."""

        def add(  # type: ignore[override]
            self, solution: Any, objective: Any, measures: Any, failed: Any, **fields: Any
        ) -> dict[str, np.ndarray]:
            ok = ~np.asarray(failed, dtype=bool)
            status = np.zeros(len(ok), dtype=np.int32)
            value = np.full(len(ok), math.inf)  # minus the improvement; inf = failed
            if ok.any():
                rows = {k: np.asarray(v)[ok] for k, v in fields.items()}
                args = (np.asarray(solution)[ok], np.asarray(objective)[ok])
                info = super().add(*args, np.asarray(measures)[ok], **rows)
                status[ok], value[ok] = info["status"], -info["value"]
            ranked = penalise_failures(value.tolist())  # failures below the batch's worst
            return {"status": status, "value": np.zeros(len(ok)) if ranked is None else -ranked}

    return SuccessArchive


@register
class MapElites(Optimiser):
    """MAP-Elites / CMA-ME (pyribs) over relaxed genomes; :meth:`elites` is the archive."""

    kind = "map_elites"

    def __init__(self, space: SearchSpace, options: Any, seed: int):
        super().__init__(space, options, seed)
        if self.population % options.emitters:
            raise ValueError(f"population {self.population} is no multiple of emitters")
        self.axes = cell_axes(space)
        self.dim = space.n_cont + len(space.cat_sizes)
        self.archive_seed: int | None = None
        self.epochs: list[dict[str, Any]] = []
        self.archive: Any = None
        self.scheduler: Any = None
        self.last = np.zeros((0, self.dim))  # the solutions of the last ask

    # -- the ask/tell contract ---------------------------------------------------------------

    def _start(self, candidate: Genome) -> None:
        if self.archive is None:
            self.archive_seed = int(self.rng.integers(SEED_BOUND))
            self.archive = self._new_archive()
        self._begin_epoch(relax(candidate, self.space))

    def _ask(self) -> list[Genome]:
        if self.scheduler is None:
            raise RuntimeError("ask() before start()")
        solutions = self._ask_ribs()
        self.epochs[-1]["asked"].append(solutions.tolist())
        return [unrelax(x, self.space) for x in solutions]

    def _tell(self, genomes: list[Genome], objectives: list[float]) -> None:
        self.epochs[-1]["told"].append(list(objectives))
        if not self._tell_ribs(objectives):
            self._begin_epoch(self.epochs[-1]["x0"])

    def elites(self) -> list[tuple[Genome, float]]:
        """The elite of every filled cell and its (minimised) objective, in cell order."""
        if self.archive is None or self.archive.empty:
            return []
        data = self.archive.data(["solution", "objective", "index"])
        order = np.argsort(data["index"])
        return [
            (unrelax(data["solution"][i], self.space), -float(data["objective"][i])) for i in order
        ]

    # -- pyribs -------------------------------------------------------------------------------

    def _new_archive(self) -> Any:
        return _archive_class()(
            solution_dim=self.dim,
            dims=[axis.bins for axis in self.axes],
            ranges=measure_ranges(self.space, self.axes),
            epsilon=0.0,  # cells are exactly floor(measure * bins): see the module docstring
            seed=self.archive_seed,
        )

    def _begin_epoch(self, x0: list[float]) -> None:
        seeds = self.rng.integers(SEED_BOUND, size=1 + self.options.emitters)
        epoch = {"x0": list(x0), "seeds": [int(s) for s in seeds], "asked": [], "told": []}
        self.epochs.append(epoch)
        self._build(epoch)

    def _build(self, epoch: dict[str, Any]) -> None:
        """The epoch's emitters and scheduler around the archive."""
        from ribs.schedulers import Scheduler

        batch = self.population // self.options.emitters
        x0 = np.asarray(epoch["x0"], dtype=float)
        initial = np.random.default_rng(epoch["seeds"][0]).uniform(
            0.0, 1.0, (self.population, self.dim)
        )
        initial[0] = x0
        emitters = [
            self._emitter(x0, seed, initial[k * batch : (k + 1) * batch], batch)
            for k, seed in enumerate(epoch["seeds"][1:])
        ]
        self.scheduler = Scheduler(self.archive, emitters)

    def _emitter(self, x0: np.ndarray, seed: int, initial: np.ndarray, batch: int) -> Any:
        from ribs.emitters import EvolutionStrategyEmitter, IsoLineEmitter

        bounds = [(0.0, 1.0)] * self.dim
        opts = self.options
        if opts.emitter == "cma_me":
            return EvolutionStrategyEmitter(
                self.archive,
                x0=x0,
                sigma0=opts.sigma0,
                ranker="2imp",
                bounds=bounds,
                batch_size=batch,
                seed=seed,
            )
        start = {"initial_solutions": initial} if self.archive.empty else {"x0": x0}
        return IsoLineEmitter(
            self.archive,
            iso_sigma=opts.iso_sigma,
            line_sigma=opts.line_sigma,
            bounds=bounds,
            batch_size=batch,
            seed=seed,
            **start,
        )

    def _ask_ribs(self) -> np.ndarray:
        self.last = np.array(self.scheduler.ask(), dtype=float)
        return self.last

    def _tell_ribs(self, objectives: list[float]) -> bool:
        """Tell pyribs the last ask's values; False for an all-failed batch on an empty
        archive, which pyribs is not told (a new epoch follows)."""
        failed = np.array([not math.isfinite(v) for v in objectives])
        if failed.all() and self.archive.empty:
            return False
        penalised = penalise_failures(objectives)  # finite where failed: pyribs checks
        objective = np.zeros(len(objectives)) if penalised is None else -penalised
        genomes = [unrelax(x, self.space) for x in self.last]
        measures = [measures_of(g, self.space, self.axes) for g in genomes]
        self.scheduler.tell(objective, measures, failed=failed)
        return True

    # -- state: seeds and history, replayed ---------------------------------------------------

    def _state(self) -> dict[str, Any]:
        epochs = [_epoch(e) for e in self.epochs]  # a copy: later asks must not change it
        return {"archive_seed": self.archive_seed, "epochs": epochs}

    def _load(self, state: dict[str, Any]) -> None:
        seed = state["archive_seed"]
        self.archive_seed = None if seed is None else int(seed)
        self.epochs = [_epoch(e) for e in state["epochs"]]
        self.archive = self.scheduler = None
        if self.archive_seed is not None:
            self._replay()

    def _replay(self) -> None:
        """Rebuild the archive, then each epoch's scheduler, replaying asks (checked) and tells."""
        self.archive = self._new_archive()
        for i, epoch in enumerate(self.epochs):
            self._build(epoch)
            for j, recorded in enumerate(epoch["asked"]):
                if not np.array_equal(self._ask_ribs(), np.array(recorded, dtype=float)):
                    raise RuntimeError(f"map_elites replay diverged at ask {j} of epoch {i}")
                if j < len(epoch["told"]):
                    self._tell_ribs(epoch["told"][j])


def _epoch(state: dict[str, Any]) -> dict[str, Any]:
    """A copy of an epoch's record with plain Python numbers."""
    return {
        "x0": [float(v) for v in state["x0"]],
        "seeds": [int(s) for s in state["seeds"]],
        "asked": [[[float(v) for v in x] for x in xs] for xs in state["asked"]],
        "told": [[float(v) for v in vs] for vs in state["told"]],
    }
