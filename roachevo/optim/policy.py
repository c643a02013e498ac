"""The policy network over designs shared by REINFORCE and actor-critic (report 3.5-3.6).

The policy pi(w, theta) of Eq. 3.4 is a distribution over genomes ``w``:

- continuous genes: independent Gaussians N(mean_j, std_j), mean and log-std output by the net;
- each categorical gene: a softmax over its choices, the logits output by the net.

The network's input is the generation's candidate genome (continuous genes reflected into
[0, 1], categorical genes one-hot). :meth:`DesignPolicy.reset` re-draws the hidden layers and
sets the output layer to zero weights and a bias equal to ``[candidate (reflected into
[0, 1]), log(init_std), bonus * one_hot(candidate)]``, so at the start of a generation the mean
*is* the candidate, the std is ``init_std`` and each categorical gene keeps the candidate's
choice with probability :data:`CANDIDATE_PROBABILITY` ("start at the candidate" of
Algorithm 2, literally).

The output layer reads the last hidden layer's features divided by their count (a mean-field
head): with Adam, every weight moves by about ``learning_rate`` per step, so a plain head would
move the outputs by about ``learning_rate * width``; the division keeps one Adam step at about
``learning_rate`` normalised gene units whatever the width.

Asked genomes are the raw Gaussian samples (any real is a valid genome; the design space
reflects it on decoding), so ``log pi`` is evaluated on exactly what was asked.

Everything runs in float64 on the CPU, and all randomness comes from an explicit
``torch.Generator`` (never torch's global RNG).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from roachevo.design.genome import Genome, reflect
from roachevo.optim.base import SearchSpace

DTYPE = torch.float64
CANDIDATE_PROBABILITY = 0.75
"""Probability that a fresh policy keeps the candidate's choice of a categorical gene."""
LOG_STD_MIN, LOG_STD_MAX = math.log(1e-4), math.log(2.0)
"""The Gaussian's log-std is clamped to this range (std from 1e-4 to 2 normalised units)."""


def torch_generator(rng: np.random.Generator) -> torch.Generator:
    """A CPU torch generator seeded from a numpy generator (the one seeding block)."""
    return torch.Generator().manual_seed(int(rng.integers(2**62)))


def encode(genome: Genome, space: SearchSpace) -> torch.Tensor:
    """Network input of a genome: reflected continuous genes, then one-hot categorical genes."""
    parts = [torch.as_tensor(reflect(np.asarray(genome.cont, dtype=float)), dtype=DTYPE)]
    for index, size in zip(genome.cat, space.cat_sizes, strict=True):
        parts.append(nn.functional.one_hot(torch.tensor(index), size).to(DTYPE))
    return torch.cat(parts)


def centred_ranks(values: np.ndarray) -> np.ndarray:
    """Ranks scaled to [-0.5, 0.5] (lowest value -0.5); ties keep their order of appearance."""
    n = len(values)
    if n < 2:
        return np.zeros(n)
    ranks = np.empty(n)
    ranks[np.argsort(values, kind="stable")] = np.arange(n)
    return ranks / (n - 1) - 0.5


def candidate_bonus(size: int) -> float:
    """Logit bonus giving the candidate's choice probability CANDIDATE_PROBABILITY among
    ``size`` choices: p = e^b / (e^b + size - 1)  <=>  b = log(p (size - 1) / (1 - p))."""
    if size < 2:
        return 0.0
    return math.log(CANDIDATE_PROBABILITY * (size - 1) / (1 - CANDIDATE_PROBABILITY))


class MLP(nn.Module):
    """tanh MLP with a mean-field linear head; parameters are initialised only by :meth:`reset`."""

    def __init__(self, n_in: int, hidden_sizes: Sequence[int], n_out: int):
        super().__init__()
        sizes = [n_in, *hidden_sizes]
        self.hidden = nn.ModuleList(
            nn.utils.skip_init(nn.Linear, a, b, dtype=DTYPE) for a, b in itertools.pairwise(sizes)
        )
        self.head = nn.utils.skip_init(nn.Linear, sizes[-1], n_out, dtype=DTYPE)

    def layers(self) -> list[nn.Linear]:
        """The hidden layers, input first."""
        return [m for m in self.hidden if isinstance(m, nn.Linear)]

    def reset(self, generator: torch.Generator, head_bias: torch.Tensor) -> None:
        """Hidden layers ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in)) (torch's default range); head
        weights zero and head bias ``head_bias``, so the output is ``head_bias`` for any input."""
        with torch.no_grad():
            for layer in self.layers():
                bound = 1.0 / math.sqrt(layer.in_features)
                layer.weight.uniform_(-bound, bound, generator=generator)
                layer.bias.uniform_(-bound, bound, generator=generator)
            self.head.weight.zero_()
            self.head.bias.copy_(head_bias)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        for layer in self.layers():
            x = torch.tanh(layer(x))
        return self.head(x / x.shape[-1])


@dataclass
class DesignDistribution:
    """pi(w, theta): Gaussians over the continuous genes, one softmax per categorical gene."""

    mean: torch.Tensor
    log_std: torch.Tensor
    logits: list[torch.Tensor]

    def log_prob(self, cont: torch.Tensor, cat: torch.Tensor) -> torch.Tensor:
        """log pi(w) of each row of ``cont`` (N x n_cont) and ``cat`` (N x n_cat indices)."""
        z = (cont - self.mean) / self.log_std.exp()
        gauss = -0.5 * z**2 - self.log_std - 0.5 * math.log(2 * math.pi)
        total = gauss.sum(dim=1)
        for k, logits in enumerate(self.logits):
            total = total + torch.log_softmax(logits, dim=0)[cat[:, k]]
        return total

    def sample(
        self, n: int, generator: torch.Generator, antithetic: bool
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``n`` designs; antithetic: pairs (mean + s*eps, mean - s*eps) that share their
        categorical draws (an odd ``n`` ends with the first half of a pair)."""
        draws = (n + 1) // 2 if antithetic else n
        eps = torch.randn(draws, len(self.mean), generator=generator, dtype=DTYPE)
        probs = [torch.softmax(logits, dim=0) for logits in self.logits]
        cats = [torch.multinomial(p, draws, replacement=True, generator=generator) for p in probs]
        cat = torch.stack(cats, dim=1) if cats else torch.zeros(draws, 0, dtype=torch.long)
        if antithetic:
            eps = torch.stack([eps, -eps], dim=1).reshape(-1, len(self.mean))[:n]
            cat = cat.repeat_interleave(2, dim=0)[:n]
        return self.mean + self.log_std.exp() * eps, cat


class DesignPolicy(nn.Module):
    """The actor: candidate genome -> :class:`DesignDistribution`."""

    candidate: torch.Tensor  # buffer: the network input, encode(candidate)

    def __init__(self, space: SearchSpace, hidden_sizes: Sequence[int], init_std: float):
        super().__init__()
        self.space = space
        self.init_std = init_std
        n_in = space.n_cont + sum(space.cat_sizes)
        self.net = MLP(n_in, hidden_sizes, 2 * space.n_cont + sum(space.cat_sizes))
        self.register_buffer("candidate", torch.zeros(n_in, dtype=DTYPE))

    def reset(self, candidate: Genome, generator: torch.Generator) -> None:
        """Re-draw the network so that its distribution starts at ``candidate``."""
        n = self.space.n_cont
        bias = [torch.as_tensor(reflect(np.asarray(candidate.cont, dtype=float)), dtype=DTYPE)]
        bias.append(torch.full((n,), math.log(self.init_std), dtype=DTYPE))
        for index, size in zip(candidate.cat, self.space.cat_sizes, strict=True):
            bonus = candidate_bonus(size)
            bias.append(nn.functional.one_hot(torch.tensor(index), size).to(DTYPE) * bonus)
        self.candidate.copy_(encode(candidate, self.space))
        self.net.reset(generator, torch.cat(bias))

    def forward(self) -> DesignDistribution:
        out = self.net(self.candidate)
        n = self.space.n_cont
        log_std = out[n : 2 * n].clamp(LOG_STD_MIN, LOG_STD_MAX)
        logits = list(torch.split(out[2 * n :], list(self.space.cat_sizes)))
        return DesignDistribution(out[:n], log_std, logits)


def surrogate_loss(
    dist: DesignDistribution, cont: torch.Tensor, cat: torch.Tensor, weights: torch.Tensor
) -> torch.Tensor:
    """-(1/N) sum_i weight_i log pi(w_i): its negative gradient is Eq. 3.6 (weights = returns)
    or Eq. 3.8 (weights = advantages); minimising it is the ascent step of Eq. 3.7."""
    return -(weights * dist.log_prob(cont, cat)).mean()


def genomes_to_tensors(genomes: Sequence[Genome]) -> tuple[torch.Tensor, torch.Tensor]:
    """The sampled designs ``w_i`` as tensors (N x n_cont reals, N x n_cat indices)."""
    cont = torch.as_tensor(np.stack([g.cont for g in genomes]), dtype=DTYPE)
    cat = torch.as_tensor([list(g.cat) for g in genomes], dtype=torch.long)
    return cont, cat.reshape(len(genomes), -1)
