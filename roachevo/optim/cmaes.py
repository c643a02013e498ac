"""CMA-ES through the ``cma`` library, categorical genes relaxed to reals.

Search vector x in [0, 1]^(n_cont + n_cat): the continuous genes (the candidate's, reflected
into [0, 1]) followed by one real per categorical gene, relaxed as ``(index + 0.5) / size`` (the
centre of the index's cell) and decoded by ``floor(x * size)`` clipped to ``size - 1``. cma's own
``BoundTransform`` keeps every asked x inside [0, 1], so asked genomes need no reflection.

Per generation (one :meth:`start`) a fresh ES is centred on the candidate with step size
``sigma0`` and ``popsize = population`` (less the re-evaluations below; cma needs at least 3;
mirrored sampling is off). cma draws its normal samples through the ``randn`` option from a
numpy generator of our own, seeded from ``self.rng`` at :meth:`start`, so nothing touches
numpy's global RNG. Failed evaluations are told as the worst finite value plus
``max(1, worst - best)``; an all-failed batch is told as a flat fitness (zeros).

``noise_handling: true``: pycma's uncertainty handling, ``cma.NoiseHandler`` (Hansen,
Niederberger, Guzzella & Koumoutsakos 2009, "A method for handling uncertainty in evolutionary
optimization with an application to feedback control of combustion", IEEE TEC 13(1)). Of
``population`` slots the ES samples ``lam = population - r``, and the last
``r = 2 + population // 20`` slots re-evaluate its first ``r`` samples (pycma's default
``2 + popsize / 20``, without its random fraction). The loop scores those slots on episodes of
their own (:meth:`~roachevo.optim.base.Optimiser.fresh_slots`), disjoint from the episodes the
other slots share: under common random numbers the same design on the same episodes would
score the same. At tell the ES learns from the ``lam`` first scores, as in ``cma.fmin``; then
the handler's own ``__call__`` measures the rank changes between first scores and
re-evaluations (``update_measure``) and returns its step-size factor (``treat``:
``alphasigma`` when the ranking is noise, else 1), which multiplies ``sigma``. Two of the
handler's choices are pinned, because the loop, not the optimiser, runs the simulator:

- which samples: pycma's ``indices`` takes the first ``ceil(r/2)`` and the best of the rest,
  which needs the batch's first scores before the batch that re-evaluates them is asked, and
  it draws the fractional count from numpy's global RNG. Here it returns the first ``r``
  samples (i.i.d. draws, so an unbiased choice), and the handler's ``func`` hands it the
  re-evaluations the loop measured;
- how much: ``maxevals = 1`` and ``epsilon = 0``: a re-evaluation is one evaluation of the
  identical genome (over the spec's ``evaluation.episodes`` fresh episodes), and the handler's
  second remedy, more evaluations per design, stays off: noise is treated through ``sigma``.

A flat batch (all values equal, as an all-failed one is told) measures nothing and leaves
``sigma`` alone. ``population`` must leave ``lam >= 3`` (at least 5 at the default ``r``);
pycma warns that rank-change measurement is likely to fail for ``popsize <= 5``.

The state dict does not pickle the ES: it holds the generation's seed, x0 and the history of
asked solutions and told values, and :meth:`load_state_dict` rebuilds the ES by *replaying*
them (cheap in this small dimension), checking that every replayed ask is identical.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterator
from typing import Any

import numpy as np

from roachevo.design.genome import Genome, reflect
from roachevo.optim.base import Optimiser, SearchSpace, penalise_failures, register
from roachevo.spec.errors import SpecError, SpecProblem

MIN_POPULATION = 3


def reevaluations(population: int) -> int:
    """Slots a noise-handling CMA-ES re-evaluates per iteration: pycma's ``2 + popsize / 20``
    default, without its random fraction."""
    return 2 + population // 20


@functools.cache
def _handler_class() -> type:
    """``cma.NoiseHandler`` whose re-evaluated samples are the first ``lam_reeval`` of the batch
    (chosen when the batch is asked), not drawn from numpy's global RNG."""
    import cma

    class FirstSamplesNoiseHandler(cma.NoiseHandler):
        def indices(self, fit: Any) -> np.ndarray:
            return np.arange(int(self.lam_reeval))

    return FirstSamplesNoiseHandler


def relax(genome: Genome, space: SearchSpace) -> list[float]:
    """The real vector of a genome: reflected continuous genes, then (index + 0.5) / size."""
    cats = [(i + 0.5) / n for i, n in zip(genome.cat, space.cat_sizes, strict=True)]
    return [float(v) for v in reflect(np.asarray(genome.cont, dtype=float))] + cats


def unrelax(x: np.ndarray, space: SearchSpace) -> Genome:
    """The genome of a real vector: floor(x * size) clipped into range for categorical genes."""
    n = space.n_cont
    cat = tuple(
        min(max(math.floor(float(x[n + k]) * size), 0), size - 1)
        for k, size in enumerate(space.cat_sizes)
    )
    return Genome(np.array(x[:n], dtype=float), cat)


@register
class Cmaes(Optimiser):
    """CMA-ES (Hansen's ``cma``) with a [0, 1] box and relaxed categorical genes."""

    kind = "cmaes"

    def __init__(self, space: SearchSpace, options: Any, seed: int):
        super().__init__(space, options, seed)
        if self.population < MIN_POPULATION:
            raise ValueError(f"cmaes needs population >= {MIN_POPULATION}, not {self.population}")
        self.reevals = reevaluations(self.population) if options.noise_handling else 0
        self.lam = self.population - self.reevals  # the ES's own samples per ask
        if self.lam < MIN_POPULATION:
            message = (
                f"cmaes with noise_handling re-evaluates {self.reevals} designs per iteration: "
                f"population must be at least {MIN_POPULATION + self.reevals}"
            )
            raise SpecError("spec", [SpecProblem("optimiser.population", message)])
        self.handler: Any = None
        self.x0: list[float] | None = None
        self.es_seed = 0
        self.asked: list[list[list[float]]] = []  # every ask's solutions since start()
        self.told: list[list[float]] = []  # the values told for them
        self.sampler = np.random.default_rng(0)
        self.es: Any = None
        self.last: list[np.ndarray] = []  # the exact arrays of the last ask (cma needs them)

    def _build(self) -> None:
        self.sampler = np.random.default_rng(self.es_seed)
        opts = {
            "popsize": self.lam,
            "bounds": [0.0, 1.0],
            "randn": lambda lam, n: self.sampler.standard_normal((lam, n)),
            "seed": math.nan,  # never seed (or use) numpy's global RNG
            "CMA_mirrors": 0,
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
        }
        import cma  # imported here: it costs ~1.5 s (scipy.stats) and only CMA-ES needs it

        self.es = cma.CMAEvolutionStrategy(self.x0, self.options.sigma0, opts)
        if self.reevals:
            n = len(self.x0 or ())
            self.handler = _handler_class()(n, 1, reevals=self.reevals, epsilon=0.0)

    def _start(self, candidate: Genome) -> None:
        self.x0 = relax(candidate, self.space)
        self.es_seed = int(self.rng.integers(2**62))
        self.asked, self.told = [], []
        self._build()

    def _ask_es(self) -> list[np.ndarray]:
        self.last = [np.asarray(x, dtype=float) for x in self.es.ask()]
        return self.last

    def _ask(self) -> list[Genome]:
        if self.es is None:
            raise RuntimeError("ask() before start()")
        solutions = self._ask_es()
        self.asked.append([x.tolist() for x in solutions])
        genomes = [unrelax(x, self.space) for x in solutions]
        return genomes + genomes[: self.reevals]  # the re-evaluations, in fresh_slots()

    def _fresh_slots(self) -> tuple[int, ...]:
        return tuple(range(self.lam, self.population))

    def _tell(self, genomes: list[Genome], objectives: list[float]) -> None:
        penalised = penalise_failures(objectives)
        values = [0.0] * len(objectives) if penalised is None else penalised.tolist()
        self._update(self.last, values)
        self.told.append(values)

    def _update(self, solutions: list[np.ndarray], values: list[float]) -> None:
        """Tell the ES the samples' first values; with noise handling, scale ``sigma`` by the
        handler's verdict on the re-evaluations (``cma.fmin``'s order: tell, then measure)."""
        first, again = values[: self.lam], values[self.lam :]
        self.es.tell(solutions, first)
        if self.handler is None or len(set(values)) == 1:
            return
        measured: Iterator[float] = iter(again)  # in the handler's order: samples 0 .. r-1
        self.es.sigma *= self.handler(solutions, first, lambda _x: next(measured))

    def _state(self) -> dict[str, Any]:
        return {
            "x0": self.x0,
            "es_seed": self.es_seed,
            "asked": self.asked,
            "told": self.told,
            "sampler": self.sampler.bit_generator.state,
        }

    def _load(self, state: dict[str, Any]) -> None:
        self.x0 = None if state["x0"] is None else [float(v) for v in state["x0"]]
        self.es_seed = int(state["es_seed"])
        self.asked = [[[float(v) for v in x] for x in xs] for xs in state["asked"]]
        self.told = [[float(v) for v in vs] for vs in state["told"]]
        self.es = None
        if self.x0 is not None:
            self._replay()
        if self.sampler.bit_generator.state != state["sampler"]:
            raise RuntimeError("cmaes replay did not reproduce the sampler state")

    def _replay(self) -> None:
        """Rebuild the ES from the seed and replay every ask (checked) and tell since start()."""
        self._build()
        for i, recorded in enumerate(self.asked):
            solutions = self._ask_es()
            if not np.array_equal(np.array(solutions), np.array(recorded)):
                raise RuntimeError(f"cmaes replay diverged at ask {i}")
            if i < len(self.told):
                self._update(solutions, self.told[i])
