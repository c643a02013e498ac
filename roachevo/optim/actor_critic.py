"""Actor-critic over designs (report 3.6, Eq. 3.8): REINFORCE's actor with a learned baseline.

The "time" of Eq. 3.8 is the iteration t = 0..T-1 of a generation (T = ``iterations``), and
the state is ``s_t = (candidate genome, t / T)``: the candidate is where the generation's search
starts (the value landscape), t / T how much of the generation remains. The critic is

    V(s_t) = h(t) * v_phi(s_t),   h(t) = sum_{k=0}^{T-1-t} gamma^k   (h(T) = 0)

with v_phi an MLP: h(t) is the exact discounted count of the remaining iterations, so the
network only learns the level of the return per iteration. At iteration t, with (shaped)
returns R_i of the designs w_i sampled by the actor::

    G_i = R_i + gamma * V(s_{t+1})         # Eq. 3.8's return-to-go; the unobserved future
                                           # iterations of the generation estimated by V
    A_i = G_i - V(s_t)                     # Eq. 3.8: return minus the baseline b(s_t) = V(s_t)
    theta <- theta + alpha * 1/N sum_i A_i grad log pi(w_i, theta)    # Eq. 3.7 with Adam

At the end of each generation the critic is fitted by MSE on the *observed* discounted
returns-to-go ``R_i^t + sum_{t' > t} gamma^(t'-t) mean_j R_j^t'`` (:data:`CRITIC_STEPS` Adam
steps per iteration of the generation, at ``critic_learning_rate``). The actor restarts at each
candidate (as in REINFORCE); the critic persists across generations, learning the value
landscape.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
import torch

from roachevo.design.genome import Genome
from roachevo.optim.base import SearchSpace, penalise_failures, register
from roachevo.optim.policy import DTYPE, MLP, centred_ranks
from roachevo.optim.reinforce import Reinforce

CRITIC_STEPS = 10
"""Critic Adam steps per iteration of a generation, taken at the generation's end."""


@register
class ActorCritic(Reinforce):
    """REINFORCE's actor, advantages from a persistent critic V(s) (Eq. 3.8)."""

    kind = "actor_critic"

    def __init__(self, space: SearchSpace, options: Any, seed: int):
        super().__init__(space, options, seed)
        n_state = space.n_cont + sum(space.cat_sizes) + 1
        self.critic = MLP(n_state, options.hidden_sizes, 1)
        self.critic.reset(self.generator, torch.zeros(1, dtype=DTYPE))
        self.critic_adam = self._new_critic_adam()
        self.critic_ready = False  # the head bias is set from the first observed returns
        self.history: list[tuple[int, list[float]]] = []  # (t, shaped returns) this generation

    def _new_critic_adam(self) -> torch.optim.Adam:
        lr = self.options.critic_learning_rate
        return torch.optim.Adam(self.critic.parameters(), lr=lr)

    def _start(self, candidate: Genome) -> None:
        super()._start(candidate)  # the actor restarts at the candidate, the critic persists
        self.history = []

    def state(self, t: int) -> torch.Tensor:
        """s_t = (candidate encoding, t / T)."""
        progress = torch.tensor([t / self.options.iterations], dtype=DTYPE)
        return torch.cat([self.policy.candidate, progress])

    def horizon(self, t: int) -> float:
        """h(t) = sum_{k=0}^{T-1-t} gamma^k, the discounted number of iterations left."""
        return float(sum(self.options.discount**k for k in range(self.options.iterations - t)))

    def value(self, t: int) -> torch.Tensor:
        """V(s_t) = h(t) v_phi(s_t)."""
        return self.horizon(t) * self.critic(self.state(t))[0]

    def returns_and_advantages(self, returns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """G_i = R_i + gamma V(s_{t+1}) and A_i = G_i - V(s_t) at the current iteration."""
        t = self.iteration
        with torch.no_grad():
            v_now, v_next = float(self.value(t)), float(self.value(t + 1))
        targets = returns + self.options.discount * v_next  # Eq. 3.8, inner sum
        return targets, targets - v_now  # Eq. 3.8, minus b(s_t) = V(s_t)

    def _tell(self, genomes: list[Genome], objectives: list[float]) -> None:
        penalised = penalise_failures(objectives)
        if penalised is not None:
            returns = -penalised
            shaped = centred_ranks(returns) if self.options.rank_shaping else returns
            if not self.critic_ready:  # v_phi starts at the first mean return per iteration
                with torch.no_grad():
                    self.critic.head.bias.fill_(float(shaped.mean()))
                self.critic_ready = True
            _, advantages = self.returns_and_advantages(shaped)
            self._ascend(genomes, advantages)
            self.history.append((self.iteration, shaped.tolist()))
        self.iteration += 1
        if self.iteration == self.options.iterations:
            self._fit_critic()

    def observed_returns(self) -> list[tuple[int, np.ndarray]]:
        """The generation's discounted returns-to-go R_i^t + sum_{t'>t} gamma^(t'-t) mean R^t'."""
        means = {t: float(np.mean(r)) for t, r in self.history}
        gamma = self.options.discount
        out = []
        for t, r in self.history:
            tail = sum(gamma ** (u - t) * m for u, m in means.items() if u > t)
            out.append((t, np.asarray(r) + tail))
        return out

    def _fit_critic(self) -> None:
        """MSE regression of V(s_t) on the observed returns-to-go (CRITIC_STEPS Adam steps per
        iteration of the generation, all of its (s_t, return) pairs in each step)."""
        data = self.observed_returns()
        if not data:
            return
        ts = [t for t, g in data for _ in g]
        states = torch.stack([self.state(t) for t in ts])
        horizons = torch.tensor([self.horizon(t) for t in ts], dtype=DTYPE)
        targets = torch.as_tensor(np.concatenate([g for _, g in data]), dtype=DTYPE)
        for _ in range(CRITIC_STEPS * self.options.iterations):
            values = horizons * self.critic(states)[:, 0]  # V(s_t) = h(t) v_phi(s_t)
            loss = (values - targets).pow(2).mean()
            self.critic_adam.zero_grad()
            loss.backward()
            self.critic_adam.step()

    def _state(self) -> dict[str, Any]:
        state = super()._state()
        state["critic"] = {k: v.detach().clone() for k, v in self.critic.state_dict().items()}
        state["critic_adam"] = copy.deepcopy(self.critic_adam.state_dict())
        state["critic_ready"] = self.critic_ready
        state["history"] = [[t, list(r)] for t, r in self.history]
        return state

    def _load(self, state: dict[str, Any]) -> None:
        super()._load(state)
        self.critic.load_state_dict(state["critic"])
        self.critic_adam = self._new_critic_adam()
        self.critic_adam.load_state_dict(state["critic_adam"])
        self.critic_ready = bool(state["critic_ready"])
        self.history = [(int(t), [float(v) for v in r]) for t, r in state["history"]]
