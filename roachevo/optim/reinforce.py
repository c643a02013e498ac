"""REINFORCE over designs (report 3.5, Eqs. 3.4-3.7), one policy per generation.

Per generation (one :meth:`start`): a fresh policy centred on the candidate (Algorithm 2,
"start at the candidate") and a fresh Adam. The policy restarts because the candidate changes
between generations by the outer loop's mutation: a policy still concentrated on the previous
generation's optimum would ignore the mutation, which is what lets Algorithm 2 leave a local
optimum. Per iteration::

    w_i ~ pi(., theta), i = 1..N                       # Eq. 3.4's distribution over designs
    R_i = -objective_i                                 # failures: worst finite + margin
    grad J ~= 1/N sum_i R_i grad log pi(w_i, theta)    # Eq. 3.6
    theta <- theta + alpha grad J                      # Eq. 3.7, Adam with alpha = learning_rate

Options: ``rank_shaping`` replaces R_i by centred ranks in [-0.5, 0.5]; ``baseline`` subtracts
the population's mean return; both off is the report's estimator literally.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch

from roachevo.design.genome import Genome
from roachevo.optim.base import Optimiser, SearchSpace, penalise_failures, register
from roachevo.optim.policy import (
    DTYPE,
    DesignPolicy,
    centred_ranks,
    genomes_to_tensors,
    surrogate_loss,
    torch_generator,
)


def shape_returns(returns: np.ndarray, rank_shaping: bool, baseline: bool) -> np.ndarray:
    """The weights of Eq. 3.6: raw returns, centred ranks, and/or minus their mean."""
    weights = centred_ranks(returns) if rank_shaping else np.asarray(returns, dtype=float)
    return weights - weights.mean() if baseline else weights


@register
class Reinforce(Optimiser):
    """REINFORCE (Williams 1992) on a Gaussian/softmax policy network over genomes."""

    kind = "reinforce"

    def __init__(self, space: SearchSpace, options: Any, seed: int):
        super().__init__(space, options, seed)
        self.generator = torch_generator(self.rng)
        self.policy = DesignPolicy(space, options.hidden_sizes, options.init_std)
        self.adam = self._new_adam()
        self.candidate: Genome | None = None
        self.iteration = 0

    def _new_adam(self) -> torch.optim.Adam:
        return torch.optim.Adam(self.policy.parameters(), lr=self.options.learning_rate)

    def _start(self, candidate: Genome) -> None:
        self.candidate = candidate
        self.policy.reset(candidate, self.generator)
        self.adam = self._new_adam()
        self.iteration = 0

    def _ask(self) -> list[Genome]:
        if self.candidate is None:
            raise RuntimeError("ask() before start()")
        with torch.no_grad():
            dist = self.policy()
            cont, cat = dist.sample(self.population, self.generator, self.options.antithetic)
        return [
            Genome(c.numpy().copy(), tuple(int(i) for i in k))
            for c, k in zip(cont, cat, strict=True)
        ]

    def _tell(self, genomes: list[Genome], objectives: list[float]) -> None:
        penalised = penalise_failures(objectives)
        if penalised is not None:  # an all-failed batch carries no information: no step
            returns = -penalised  # R(w_i): lower objective = higher return
            self._ascend(genomes, self._weights(returns))
        self.iteration += 1

    def _weights(self, returns: np.ndarray) -> np.ndarray:
        return shape_returns(returns, self.options.rank_shaping, self.options.baseline)

    def _ascend(self, genomes: list[Genome], weights: np.ndarray) -> None:
        """One policy-gradient step: Eq. 3.6 (or 3.8) estimate, Eq. 3.7 ascent with Adam."""
        cont, cat = genomes_to_tensors(genomes)
        loss = surrogate_loss(self.policy(), cont, cat, torch.as_tensor(weights, dtype=DTYPE))
        self.adam.zero_grad()
        loss.backward()  # grad(loss) = -grad J of Eq. 3.6
        self.adam.step()  # theta <- theta + alpha grad J (Eq. 3.7)

    def _state(self) -> dict[str, Any]:
        return {
            "generator": self.generator.get_state(),
            "policy": copy.deepcopy(self.policy.state_dict()),
            "adam": copy.deepcopy(self.adam.state_dict()),
            "candidate": None if self.candidate is None else self.candidate.to_list(),
            "iteration": self.iteration,
        }

    def _load(self, state: dict[str, Any]) -> None:
        self.generator.set_state(state["generator"])
        self.policy.load_state_dict(state["policy"])
        self.adam = self._new_adam()
        self.adam.load_state_dict(state["adam"])
        candidate = state["candidate"]
        n = self.space.n_cont
        self.candidate = None if candidate is None else Genome.from_list(candidate, n)
        self.iteration = int(state["iteration"])
