"""Optuna's samplers behind roachevo's ask/tell contract: ``tpe``, ``gp``, ``nsga2``, ``motpe``.

We drive Optuna from outside (``study.ask`` / ``study.tell``) and never let it own state:

- Genes: continuous gene i is the float parameter ``c{i}`` in [0, 1] (a genome's gene inside
  [0, 1] decodes as itself); categorical gene k is ``k{k}`` over its indices.
- History: every told trial is kept as JSON (params, values, state, system attributes). Each
  :meth:`ask` builds a fresh in-memory study from that history with
  ``optuna.trial.create_trial`` + ``study.add_trials``, then asks ``population`` trials from a
  sampler seeded with a number drawn from ``self.rng`` (itself seeded from the run seed): the
  same history and the same draw give the same asks, in the first run and after a resume, and
  nothing is pickled. The batch's trials stay running in that study while it is asked, so
  TPE's constant liar and NSGA-II's generation bookkeeping see them as Optuna intends.
- :meth:`start` clears the history and enqueues the candidate as the first trial (with
  ``evolution.restart: never`` that happens once, at the initial design).
- Failed evaluations (``inf``) are told as the batch's worst finite value plus
  ``max(1, worst - best)``, per objective, so a failure ranks last; a batch where every
  evaluation failed is told as failed trials, which the samplers skip.

Pruning (``tpe`` and ``gp`` with ``noise_handling: true``): the sampler is staged
(``roachevo.optim.base``). Each reported episode value joins its trial's intermediate values
(step = episode index); after each round ``roachevo.optim.pruning.pruned`` asks Optuna's
``WilcoxonPruner`` which running trials are worse than the batch's leader on their paired
episodes, and those stop. A pruned trial enters the history as ``TrialState.PRUNED`` with its
intermediate values and no value (TPE ranks it as worse than every complete trial,
later-pruned first; GP fits complete trials only); a complete trial keeps its reported values
too, so the history replays exactly. Failures are penalised among the unpruned trials only.

Samplers (Optuna defaults unless stated): ``tpe`` = ``TPESampler(multivariate=True)`` (Bergstra
et al. 2011; Falkner et al. 2018), ``gp`` = ``GPSampler`` (Gaussian-process Bayesian optimisation
with log expected improvement), ``nsga2`` = ``NSGAIISampler(population_size=population)`` (Deb et
al. 2002), ``motpe`` = ``TPESampler(multivariate=True)`` on a multi-objective study (Ozaki et
al. 2020). ``n_startup_trials`` random trials come first for the model-based ones.
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from roachevo.design.genome import Genome, reflect
from roachevo.optim.base import Optimiser, SearchSpace, penalise_failures, register
from roachevo.optim.pruning import pruned

_COMPLETE, _FAIL, _PRUNED = "complete", "fail", "pruned"


def _optuna() -> Any:
    import optuna  # imported here: about 0.5 s, and only these samplers need it

    optuna.logging.set_verbosity(optuna.logging.ERROR)  # no per-trial logs, no greenlet hint
    return optuna


class _OptunaSampler(Optimiser):
    """Shared driver: subclasses say which sampler and how many objectives."""

    def __init__(self, space: SearchSpace, options: Any, seed: int):
        super().__init__(space, options, seed)
        self.history: list[dict[str, Any]] = []  # told trials since start()
        self.enqueued: dict[str, Any] | None = None  # the candidate, until first asked
        self.asked: list[dict[str, Any]] = []  # params + system attrs of the pending ask
        self.started = False

    @property
    def staged(self) -> bool:
        """``noise_handling`` (``tpe``, ``gp``): episodes in rounds, WilcoxonPruner between."""
        return bool(getattr(self.options, "noise_handling", False))

    @property
    def n_objectives(self) -> int:
        return self.space.n_objectives if self.multi_objective else 1

    def _sampler(self, seed: int) -> Any:
        raise NotImplementedError

    def _distributions(self) -> dict[str, Any]:
        dist = _optuna().distributions
        out: dict[str, Any] = {
            f"c{i}": dist.FloatDistribution(0.0, 1.0) for i in range(self.space.n_cont)
        }
        for k, size in enumerate(self.space.cat_sizes):
            out[f"k{k}"] = dist.CategoricalDistribution(tuple(range(size)))
        return out

    def _params(self, genome: Genome) -> dict[str, Any]:
        cont = reflect(np.asarray(genome.cont, dtype=float))
        params: dict[str, Any] = {f"c{i}": float(v) for i, v in enumerate(cont)}
        params.update({f"k{k}": int(v) for k, v in enumerate(genome.cat)})
        return params

    def _genome(self, params: dict[str, Any]) -> Genome:
        cont = np.array([float(params[f"c{i}"]) for i in range(self.space.n_cont)])
        return Genome(cont, tuple(int(params[f"k{k}"]) for k in range(len(self.space.cat_sizes))))

    def _study(self, seed: int) -> Any:
        optuna = _optuna()
        directions = ["minimize"] * self.n_objectives
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # ExperimentalWarning of multivariate TPE and GP
            study = optuna.create_study(directions=directions, sampler=self._sampler(seed))
        dists = self._distributions()
        state = optuna.trial.TrialState
        states = {_COMPLETE: state.COMPLETE, _FAIL: state.FAIL, _PRUNED: state.PRUNED}
        study.add_trials(
            [
                optuna.trial.create_trial(
                    state=states[t["state"]],
                    values=t["values"],
                    params=t["params"],
                    distributions=dists,
                    system_attrs=t["system_attrs"],
                    intermediate_values=dict(enumerate(t.get("intermediate", ()))),
                )
                for t in self.history
            ]
        )
        return study

    def _start(self, candidate: Genome) -> None:
        self.history = []
        self.asked = []
        self.enqueued = self._params(candidate)
        self.started = True

    def _ask(self) -> list[Genome]:
        if not self.started:
            raise RuntimeError("ask() before start()")
        study = self._study(int(self.rng.integers(2**32)))
        if self.enqueued is not None:
            study.enqueue_trial(self.enqueued)
            self.enqueued = None
        dists = self._distributions()
        self.asked = []
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for _ in range(self.population):
                trial = study.ask(dists)
                self.asked.append({"params": dict(trial.params), "trial": trial})
        trials = {t.number: t for t in study.get_trials(deepcopy=False)}
        out = []
        for entry in self.asked:
            frozen = trials[entry.pop("trial").number]
            entry["system_attrs"] = _plain(frozen.system_attrs)  # e.g. NSGA-II's generation
            out.append(self._genome(entry["params"]))
        return out

    def _report(self, episode: int, values: dict[int, float]) -> tuple[int, ...]:
        for c, value in values.items():  # a new list: a state dict taken earlier stays as it was
            self.asked[c]["intermediate"] = [*self.asked[c].get("intermediate", ()), value]
        stop = pruned({c: self.asked[c]["intermediate"] for c in values})
        for c in stop:
            self.asked[c]["pruned"] = True
        return tuple(sorted(stop))

    def _record(self, rows: list[list[float]] | None) -> None:
        for k, entry in enumerate(self.asked):
            if entry.pop("pruned", False):
                self.history.append({**entry, "values": None, "state": _PRUNED})
                continue
            values = None if rows is None else [float(v) for v in rows[k]]
            state = _FAIL if rows is None else _COMPLETE
            self.history.append({**entry, "values": values, "state": state})
        self.asked = []

    def _tell(self, genomes: list[Genome], objectives: list[float]) -> None:
        kept = [v for v, e in zip(objectives, self.asked, strict=True) if not e.get("pruned")]
        penalised = penalise_failures(kept)
        if penalised is None:
            self._record(None)
            return
        told = iter(penalised.tolist())  # a pruned trial's partial value is not told
        self._record([[math.nan] if e.get("pruned") else [next(told)] for e in self.asked])

    def _tell_front(self, genomes: list[Genome], vectors: list[tuple[float, ...]]) -> None:
        columns = [penalise_failures([v[j] for v in vectors]) for j in range(self.n_objectives)]
        failed = [all(not math.isfinite(x) for x in v) for v in vectors]
        if all(failed) or any(c is None for c in columns):
            self._record(None)
            return
        self._record([[float(c[i]) for c in columns] for i in range(len(vectors))])  # type: ignore[index]

    def _state(self) -> dict[str, Any]:
        return {
            "history": self.history,
            "enqueued": self.enqueued,
            "asked": self.asked,
            "started": self.started,
        }

    def _load(self, state: dict[str, Any]) -> None:
        self.history = [dict(t) for t in state["history"]]
        self.enqueued = None if state["enqueued"] is None else dict(state["enqueued"])
        self.asked = [dict(t) for t in state["asked"]]
        self.started = bool(state["started"])


def _plain(attrs: dict[str, Any]) -> dict[str, Any]:
    """System attributes as JSON-compatible values (Optuna stores them as JSON already)."""
    import json

    return json.loads(json.dumps(attrs))


@register
class Tpe(_OptunaSampler):
    """Optuna's multivariate TPE, one objective."""

    kind = "tpe"

    def _sampler(self, seed: int) -> Any:
        samplers = _optuna().samplers
        startup = self.options.n_startup_trials
        return samplers.TPESampler(seed=seed, multivariate=True, n_startup_trials=startup)


@register
class Motpe(Tpe):
    """Optuna's multivariate TPE on a multi-objective study (MOTPE)."""

    kind = "motpe"
    multi_objective = True


@register
class Gp(_OptunaSampler):
    """Optuna's Gaussian-process sampler, one objective."""

    kind = "gp"

    def _sampler(self, seed: int) -> Any:
        samplers = _optuna().samplers
        return samplers.GPSampler(seed=seed, n_startup_trials=self.options.n_startup_trials)


@register
class Nsga2(_OptunaSampler):
    """Optuna's NSGA-II, one generation of it per iteration (population_size = population)."""

    kind = "nsga2"
    multi_objective = True

    def _sampler(self, seed: int) -> Any:
        samplers = _optuna().samplers
        return samplers.NSGAIISampler(
            seed=seed,
            population_size=self.population,
            crossover_prob=self.options.crossover_prob,
            mutation_prob=self.options.mutation_prob,
        )
