"""REINFORCE (Eqs. 3.6-3.7) and actor-critic (Eq. 3.8) against hand-computed gradients.

Tiny case: one continuous gene, one categorical gene with two choices, population 2. At the
start of a generation the policy's output is exactly its head bias (head weights are zero), so
the gradient of J with respect to that bias is the gradient with respect to the Gaussian mean,
the log-std and the two logits, which we write out by hand:

    d/d mu      (1/N) sum R_i log pi(w_i) = (1/N) sum R_i (x_i - mu) / sigma^2
    d/d log s   (1/N) sum R_i log pi(w_i) = (1/N) sum R_i ((x_i - mu)^2 / sigma^2 - 1)
    d/d logit_c (1/N) sum R_i log pi(w_i) = (1/N) sum R_i (1[c_i = c] - p_c)
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
import pytest
import torch

from roachevo.design.genome import Genome
from roachevo.optim import ActorCritic, Reinforce, SearchSpace
from roachevo.optim.base import penalise_failures
from roachevo.optim.policy import (
    CANDIDATE_PROBABILITY,
    DTYPE,
    DesignPolicy,
    candidate_bonus,
    centred_ranks,
    genomes_to_tensors,
    surrogate_loss,
    torch_generator,
)
from roachevo.optim.reinforce import shape_returns
from roachevo.spec.run import ActorCriticOptions, ReinforceOptions

SPACE = SearchSpace(1, (2,))
CANDIDATE = Genome(np.array([0.4]), (1,))
STD = 0.2


def hand_gradient(xs: list[float], cs: list[int], weights: list[float]) -> np.ndarray:
    """dJ/d(mu, log sigma, logit_0, logit_1) at the fresh policy, written out by hand."""
    mu, b = 0.4, math.log(3.0)  # candidate gene; bonus log(0.75 * 1 / 0.25)
    p = np.array([1.0, math.exp(b)]) / (1.0 + math.exp(b))
    grad = np.zeros(4)
    for x, c, r in zip(xs, cs, weights, strict=True):
        grad[0] += r * (x - mu) / STD**2
        grad[1] += r * ((x - mu) ** 2 / STD**2 - 1.0)
        grad[2:] += r * (np.eye(2)[c] - p)
    return grad / len(xs)


def fresh_policy() -> DesignPolicy:
    policy = DesignPolicy(SPACE, [3], STD)
    policy.reset(CANDIDATE, torch_generator(np.random.default_rng(0)))
    return policy


def test_fresh_policy_starts_at_the_candidate() -> None:
    dist = fresh_policy()()
    assert dist.mean.tolist() == [0.4]
    assert torch.allclose(dist.log_std.exp(), torch.tensor([STD], dtype=DTYPE))
    probs = torch.softmax(dist.logits[0], dim=0)
    assert probs[1].item() == pytest.approx(CANDIDATE_PROBABILITY, abs=1e-12)
    assert candidate_bonus(1) == 0.0  # a one-choice gene gets no (infinite) bonus


def test_surrogate_loss_backpropagates_the_hand_gradient() -> None:
    policy = fresh_policy()
    xs, cs, returns = [0.5, 0.1], [0, 1], [-1.0, -3.0]
    cont = torch.tensor([[x] for x in xs], dtype=DTYPE)
    cat = torch.tensor([[c] for c in cs])
    loss = surrogate_loss(policy(), cont, cat, torch.tensor(returns, dtype=DTYPE))
    loss.backward()
    grad_j = -policy.net.head.bias.grad.numpy()  # loss = -J
    assert np.allclose(grad_j, hand_gradient(xs, cs, returns), atol=1e-6, rtol=0)


def adam_first_step(grad: np.ndarray, lr: float) -> np.ndarray:
    """Adam's first update of a parameter along +grad (bias-corrected): lr g / (|g| + eps)."""
    return lr * grad / (np.abs(grad) + 1e-8)


def first_tell(opt: Reinforce, objectives: list[float]) -> tuple[list[Genome], np.ndarray]:
    """Start, ask, tell once; the samples and the head bias change of the actor."""
    opt.start(CANDIDATE)
    before = opt.policy.net.head.bias.detach().clone()
    genomes = opt.ask()
    opt.tell(genomes, objectives)
    return genomes, (opt.policy.net.head.bias.detach() - before).numpy()


def reinforce(**extra: Any) -> Reinforce:
    opts = ReinforceOptions(population=2, iterations=3, hidden_sizes=[3], init_std=STD, **extra)
    return Reinforce(SPACE, opts, seed=7)


@pytest.mark.parametrize(
    "extra", [{}, {"baseline": True}, {"rank_shaping": True}], ids=["report", "base", "rank"]
)
def test_reinforce_step_is_adam_ascent_on_eq_3_6(extra: dict[str, bool]) -> None:
    opt = reinforce(**extra)
    objectives = [1.0, 3.0]
    genomes, step = first_tell(opt, objectives)
    flags = {"rank_shaping": False, "baseline": False} | extra
    weights = shape_returns(-np.array(objectives), **flags)
    xs, cs = [float(g.cont[0]) for g in genomes], [g.cat[0] for g in genomes]
    expected = adam_first_step(hand_gradient(xs, cs, list(weights)), opt.options.learning_rate)
    assert np.allclose(step, expected, atol=1e-6, rtol=0)


def test_shaping_changes_the_returns_as_documented() -> None:
    r = np.array([-3.0, -1.0, -2.0])
    assert shape_returns(r, rank_shaping=False, baseline=False).tolist() == r.tolist()
    assert shape_returns(r, rank_shaping=False, baseline=True).tolist() == [-1.0, 1.0, 0.0]
    assert shape_returns(r, rank_shaping=True, baseline=False).tolist() == [-0.5, 0.5, 0.0]
    assert shape_returns(r, rank_shaping=True, baseline=True).tolist() == [-0.5, 0.5, 0.0]
    assert centred_ranks(np.array([5.0])).tolist() == [0.0]


def test_failures_become_the_worst_value_plus_a_margin() -> None:
    values = penalise_failures([1.0, math.inf, 3.0])
    assert values is not None and values.tolist() == [1.0, 5.0, 3.0]
    single = penalise_failures([2.0, math.inf])
    assert single is not None and single.tolist() == [2.0, 3.0]
    assert penalise_failures([math.inf, math.inf]) is None


def test_antithetic_pairs_mirror_the_continuous_genes() -> None:
    opt = reinforce(antithetic=True)
    opt.start(CANDIDATE)
    a, b = opt.ask()
    assert a.cont + b.cont == pytest.approx(2 * CANDIDATE.cont, abs=1e-12)
    assert a.cat == b.cat


def actor_critic(discount: float = 0.9) -> ActorCritic:
    opts = ActorCriticOptions(
        population=2, iterations=3, hidden_sizes=[3], init_std=STD, discount=discount
    )
    return ActorCritic(SPACE, opts, seed=7)


def test_advantage_is_return_minus_value() -> None:
    opt = actor_critic(discount=0.9)
    opt.start(CANDIDATE)
    for t in range(3):
        genomes = opt.ask()
        returns = -np.array([1.0 + t, 2.0])
        targets, advantages = opt.returns_and_advantages(returns)
        with torch.no_grad():
            v_now, v_next = float(opt.value(t)), float(opt.value(t + 1))
        assert np.allclose(targets, returns + 0.9 * v_next, atol=1e-12)
        assert np.allclose(advantages, targets - v_now, atol=1e-12)
        opt.tell(genomes, list(-returns))
    assert opt.horizon(3) == 0.0 and opt.horizon(0) == pytest.approx(1 + 0.9 + 0.81)


def test_actor_critic_step_is_adam_ascent_on_eq_3_8() -> None:
    # First tell: the critic starts at v = mean return, so A_i = R_i + g h(1) v - h(0) v
    # = R_i - mean R (h(0) = 1 + g h(1)), and the actor steps along Eq. 3.8 with those A_i.
    opt = actor_critic()
    objectives = [1.0, 3.0]
    genomes, step = first_tell(opt, objectives)
    advantages = [1.0, -1.0]
    xs, cs = [float(g.cont[0]) for g in genomes], [g.cat[0] for g in genomes]
    expected = adam_first_step(hand_gradient(xs, cs, advantages), opt.options.learning_rate)
    assert np.allclose(step, expected, atol=1e-6, rtol=0)


def test_critic_fits_observed_discounted_returns_and_persists() -> None:
    opt = actor_critic(discount=0.5)
    opt.start(CANDIDATE)
    told = [[1.0, 3.0], [5.0, 5.0], [0.0, 4.0]]  # objectives; returns are their negatives
    for values in told[:2]:
        opt.tell(opt.ask(), values)
    observed = opt.observed_returns()  # before the fit (generation not over)
    assert observed[0][1].tolist() == [-1.0 + 0.5 * -5.0, -3.0 + 0.5 * -5.0]
    assert observed[1][1].tolist() == [-5.0, -5.0]

    def critic_loss(critic: torch.nn.Module) -> float:
        with torch.no_grad():
            return sum(
                float(((opt.horizon(t) * critic(opt.state(t))[0] - torch.tensor(g)) ** 2).sum())
                for t, g in opt.observed_returns()
            )

    genomes = opt.ask()
    critic = copy.deepcopy(opt.critic)
    opt.tell(genomes, told[2])  # last iteration of the generation: the critic is fitted
    assert critic_loss(opt.critic) < 0.9 * critic_loss(critic)
    fitted = {k: v.clone() for k, v in opt.critic.state_dict().items()}
    opt.start(Genome(np.array([0.9]), (0,)))  # the actor restarts, the critic persists
    assert all(torch.equal(fitted[k], v) for k, v in opt.critic.state_dict().items())
    assert opt.policy().mean.tolist() == [0.9]


def test_policy_samples_are_what_tell_scores() -> None:
    opt = reinforce()
    opt.start(CANDIDATE)
    genomes = opt.ask()
    cont, cat = genomes_to_tensors(genomes)
    assert cont.shape == (2, 1) and cat.shape == (2, 1)
    assert cont[:, 0].tolist() == [float(g.cont[0]) for g in genomes]
