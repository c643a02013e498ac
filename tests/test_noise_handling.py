"""Noise-aware search (issue 26): hill climbing re-scores its incumbent, CMA-ES runs pycma's
``NoiseHandler`` on re-evaluations the loop scores on fresh episodes. No MuJoCo: a synthetic
objective, and a synthetic backend whose scores depend on the design and its episode seeds."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest

from roachevo.backends.base import Backend
from roachevo.design.constraints import check
from roachevo.design.genome import DesignSpace, Genome
from roachevo.design.record import Design
from roachevo.evolve.loop import Evolution
from roachevo.optim import create
from roachevo.optim.cmaes import reevaluations, relax
from roachevo.seeding import EVALUATION, derive_seed
from roachevo.sim.episode import EpisodeResult
from roachevo.sim.evaluate import EpisodeJob, Evaluation
from roachevo.spec.errors import SpecError
from roachevo.spec.loader import load_spec
from roachevo.spec.model import Spec

from .conftest import ROOT
from .test_optim_contract import CANDIDATE, SPACE, objective, options


def noise_options(kind: str, on: bool, population: int = 6) -> Any:
    return options(kind, population=population).model_copy(update={"noise_handling": on})


def climb(on: bool, iterations: int = 30) -> tuple[list[list[float]], list[float], list[bool]]:
    """Hill climbing on a flat objective plus N(0, 1) noise: every told batch, the incumbent's
    value after each tell, and whether each ask led with the incumbent."""
    opt = create(SPACE, noise_options("hill_climb", on), 0)
    noise = np.random.default_rng(1)
    opt.start(CANDIDATE)
    told, values, led = [], [], []
    for _ in range(iterations):
        incumbent = opt.current
        genomes = opt.ask()
        led.append(genomes[0] == incumbent)
        told.append(noise.standard_normal(len(genomes)).tolist())
        opt.tell(genomes, told[-1])
        values.append(opt.value)
    return told, values, led


def test_hill_climbing_with_noise_handling_keeps_no_lucky_incumbent() -> None:
    told, values, led = climb(on=True)
    assert all(led)  # the incumbent is re-scored in every ask, beside 5 neighbours
    # its value is this iteration's fresh score, or the neighbour that beat it on the same draw
    assert values == [min(batch) for batch in told]
    assert max(values[10:]) > min(values[:10])  # it forgets a lucky draw

    told, values, led = climb(on=False)  # the report's climber: the best draw ever, kept
    assert led == [True] + [False] * (len(led) - 1)
    assert values == list(np.minimum.accumulate([min(batch) for batch in told]))
    assert values[-1] < -2.0  # the luckiest of 180 standard normal draws


def test_cmaes_without_noise_handling_asks_what_pycma_asks() -> None:
    """Off, the optimiser is pycma's ES as before: the same asks as a plain
    ``CMAEvolutionStrategy`` with the documented options, fed the same values."""
    import cma

    opt = create(SPACE, noise_options("cmaes", False), 7)
    opt.start(CANDIDATE)
    sampler = np.random.default_rng(np.random.default_rng(7).integers(2**62))
    es = cma.CMAEvolutionStrategy(
        relax(CANDIDATE, SPACE),
        0.2,
        {
            "popsize": 6,
            "bounds": [0.0, 1.0],
            "randn": lambda lam, n: sampler.standard_normal((lam, n)),
            "seed": math.nan,
            "CMA_mirrors": 0,
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
        },
    )
    for _ in range(5):
        genomes, solutions = opt.ask(), es.ask()
        assert opt.fresh_slots() == ()
        assert np.array_equal(opt.asked[-1], np.array(solutions))
        values = [objective(g) for g in genomes]
        opt.tell(genomes, values)
        es.tell(solutions, values)
    assert opt.es.sigma == es.sigma


def test_cmaes_noise_handling_re_evaluates_and_widens_sigma_on_noise_only() -> None:
    """Population 16 = 14 samples + 2 re-evaluations of the first 2. Where re-evaluations agree
    (an exact objective), pycma's measure is negative and the ES is exactly a plain popsize-14
    one; where they swap best and worst, sigma is widened by the handler's ``alphasigma``."""
    r = reevaluations(16)
    assert r == 2  # pycma's 2 + popsize / 20, without its random fraction
    for swapped in (False, True):
        on = create(SPACE, noise_options("cmaes", True, 16), 0)
        plain = create(SPACE, noise_options("cmaes", False, 16 - r), 0)
        on.start(CANDIDATE)
        plain.start(CANDIDATE)
        for _ in range(1 if swapped else 5):
            genomes, samples = on.ask(), plain.ask()
            assert on.fresh_slots() == (14, 15) and genomes[14:] == genomes[:2]
            assert genomes[:14] == samples
            values = [objective(g) for g in genomes]
            if swapped:  # the best first score re-scores worst, and the worst best
                values[0], values[1], values[14], values[15] = -10.0, 10.0, 10.0, -10.0
            on.tell(genomes, values)
            plain.tell(samples, values[:14])
        factor = on.handler.alphasigma if swapped else 1.0
        assert (on.handler.noiseS > 0) == swapped
        assert on.es.sigma == plain.es.sigma * factor
    with pytest.raises(SpecError, match="population must be at least 5"):
        create(SPACE, noise_options("cmaes", True, population=4), 0)


class Synthetic(Backend):
    """Scores a design by its distance to the centre of the normalised box plus noise drawn
    from its episode seeds; records every batch's seeds and scores."""

    name = "synthetic"

    def __init__(self, spec: Spec):
        super().__init__(spec, 1)
        self.space = DesignSpace.of(spec)
        self.calls: list[Any] = []
        self.genomes: list[list[Genome]] = []

    def run_episodes(self, jobs: Sequence[EpisodeJob]) -> list[EpisodeResult]:
        raise AssertionError("the synthetic backend runs no episodes")

    def evaluate(self, designs: Sequence[Design], seeds: Sequence[Sequence[int]]) -> list[Any]:
        out = []
        for design, episode_seeds in zip(designs, seeds, strict=True):
            cont = np.asarray(self.space.encode(design).cont)
            noise = np.mean([np.random.default_rng(s).normal() for s in episode_seeds])
            value = float(np.sum((cont - 0.5) ** 2) + 0.05 * noise)
            feasibility = check(design, self.spec)
            out.append(Evaluation(design, feasibility, value, {}, None, tuple(episode_seeds), 0))
        self.calls.append([[list(s) for s in seeds], [e.objective for e in out]])
        self.genomes.append([self.space.encode(d) for d in designs])
        return out


def evolution(kind: str, restart: str) -> tuple[Evolution, Synthetic]:
    """A varied-conditions spec (common random numbers on), 6 designs x 2 iterations x 2
    episodes per generation, noise handling on."""
    overrides = [
        f"optimiser.kind={kind}",
        "optimiser.population=6",
        "optimiser.iterations=2",
        "optimiser.noise_handling=true",
        f"evolution.restart={restart}",
        "evaluation.episodes=2",
    ]
    spec = load_spec(ROOT / "examples" / "robust-flat-straight.yaml", overrides=overrides).spec
    assert spec.common_conditions
    backend = Synthetic(spec)
    return Evolution(spec, backend), backend


@pytest.mark.parametrize(
    ("kind", "restart"),
    [("cmaes", "never"), ("cmaes", "per_generation"), ("hill_climb", "per_generation")],
)
def test_fresh_slots_meet_their_own_episodes_and_the_run_resumes_exactly(
    kind: str, restart: str
) -> None:
    reference, backend = evolution(kind, restart)
    reference.run(3)
    fresh = range(6 - reevaluations(6), 6) if kind == "cmaes" else range(0)
    shared: set[int] = set()  # every episode seed that some slot shares, references included
    own: list[int] = []  # every fresh slot's episode seed
    for n, (seeds, _) in enumerate(backend.calls):  # one batch per iteration, search slots first
        g, i = divmod(n, 2)
        for c, slot in enumerate(seeds[:6]):
            shares = c not in fresh  # under common random numbers: candidate 0's episodes
            expected = [derive_seed(0, EVALUATION, g, i, 0 if shares else c, e) for e in (0, 1)]
            assert slot == expected
            if shares:
                shared.update(slot)
            else:
                own.extend(slot)
        shared.update(s for slot in seeds[6:] for s in slot)  # the standard and initial designs
    assert len(own) == len(set(own)) == 3 * 2 * len(fresh) * 2  # generations x iterations x ..
    assert not shared & set(own)  # fresh episodes: no other design of the run meets them
    if kind == "cmaes":
        values = backend.calls[0][1]
        assert backend.genomes[0][4:6] == backend.genomes[0][0:2]
        assert values[4:6] != values[0:2]  # the same designs, other episodes: other scores

    again, again_backend = evolution(kind, restart)
    again.run(1)
    snapshot = json.loads(json.dumps(again.snapshot()))  # what a checkpoint holds
    resumed, resumed_backend = evolution(kind, restart)
    resumed.restore(snapshot)
    resumed.run(3)
    assert again_backend.calls + resumed_backend.calls == backend.calls
    assert resumed.snapshot() == reference.snapshot()


def test_hill_climbing_re_scores_its_incumbent_in_every_iteration_of_the_loop() -> None:
    run, backend = evolution("hill_climb", "per_generation")
    run.run(1)
    first, second = backend.genomes
    values = backend.calls[0][1][:6]
    assert second[0] == first[int(np.argmin(values))]  # the incumbent, re-scored on new episodes
    assert backend.calls[1][0][0] != backend.calls[0][0][0]
    assert run.optimiser.value == min(backend.calls[1][1][:6])  # its fresh score or a better one


def test_cmaes_noise_handling_needs_room_for_its_reevaluations_at_load_time() -> None:
    sets = ["optimiser.kind=cmaes", "optimiser.noise_handling=true"]
    with pytest.raises(SpecError) as info:
        load_spec(
            ROOT / "examples" / "quickstart.yaml", overrides=[*sets, "optimiser.population=4"]
        )
    (problem,) = info.value.problems
    assert problem.message.endswith("population must be at least 5, not 4")
    assert reevaluations(5) == 2  # the ES keeps 3, cma's minimum
    load_spec(ROOT / "examples" / "quickstart.yaml", overrides=[*sets, "optimiser.population=5"])
