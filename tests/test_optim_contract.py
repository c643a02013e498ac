"""One contract suite that every registered optimiser must pass (optuna-style)."""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, get_args

import numpy as np
import pytest
import torch
from pydantic import TypeAdapter

from roachevo.design.genome import Genome, reflect
from roachevo.optim import Optimiser, SearchSpace, create, registered
from roachevo.spec import run as run_spec

SPACE = SearchSpace(4, (3, 3))
TARGET = np.array([0.7, 0.3, 0.8, 0.6])
TARGET_CAT = (2, 1)
CANDIDATE = Genome(np.array([0.2, 0.8, 0.2, 0.1]), (0, 0))
KINDS = sorted(registered())
VARIANTS = {
    "hill_climb+noise": ("hill_climb", {"noise_handling": True}),
    "cmaes+noise": ("cmaes", {"noise_handling": True}),
    "tpe+noise": ("tpe", {"noise_handling": True}),
}
"""Option variants that change what an optimiser asks or learns: each passes the suite too
(``gp+noise`` shares ``tpe+noise``'s driver; tests/test_pruning.py covers it, a GP suite
costs about 90 s)."""
EPISODES = 6
"""Episodes of a staged optimiser's designs in the Driver: rounds of one, reported after each
but the last (``Optimiser.report``)."""
CASES = KINDS + list(VARIANTS)
MODELS = get_args(get_args(run_spec.Optimiser)[0])
SPEC_KINDS = {get_args(m.model_fields["kind"].annotation)[0] for m in MODELS}
ADAPTER: TypeAdapter[Any] = TypeAdapter(run_spec.Optimiser)


def kind_of(case: str) -> str:
    """The optimiser kind of a case: a kind, or a name of VARIANTS."""
    return VARIANTS[case][0] if case in VARIANTS else case


def space_of(case: str) -> SearchSpace:
    """The test space; a multi-objective optimiser gets two objectives."""
    return SearchSpace(4, (3, 3), 2) if registered()[kind_of(case)].multi_objective else SPACE


def tell(opt: Optimiser, genomes: list[Genome], values: list[float]) -> None:
    """Tell ``values``; a multi-objective optimiser also gets the vectors (value, value / 2 +
    distance of the first gene to 0.7), a genuine two-objective problem."""
    if not opt.multi_objective:
        opt.tell(genomes, values)
        return
    pairs = zip(genomes, values, strict=True)
    second = [v / 2 + abs(float(reflect(g.cont)[0]) - 0.7) for g, v in pairs]
    opt.tell(genomes, values, list(zip(values, second, strict=True)))


SMALL = {"gp": 4}
"""Population of the shared tests where a method's trials are slow: 4 x 3 GP trials a
generation are 10 random ones and 2 of the model (a fit and an acquisition search each, about
0.4 s), so the model's path is played in every generation at a third of 6 x 3's cost."""


def options(case: str, population: int | None = None, iterations: int = 3) -> Any:
    """The spec's options of a case: defaults (or the variant's) except the budget."""
    kind, extra = VARIANTS.get(case, (case, {}))
    size = population if population is not None else SMALL.get(case, 6)
    budget = {"population": size, "iterations": iterations}
    return ADAPTER.validate_python({"kind": kind, **extra, **budget})


def objective(genome: Genome) -> float:
    """Squared distance of the reflected continuous genes to TARGET + 0.5 per wrong choice."""
    wrong = sum(a != b for a, b in zip(genome.cat, TARGET_CAT, strict=True))
    return float(np.sum((reflect(genome.cont) - TARGET) ** 2)) + 0.5 * wrong


def failing(genome: Genome) -> float:
    """The objective, but evaluations fail (inf) in a third of the box."""
    return math.inf if reflect(genome.cont)[0] > 0.66 else objective(genome)


def calls(generations: int, iterations: int, staged: bool = False) -> Iterator[str]:
    for _ in range(generations):
        yield "start"
        for _ in range(iterations):
            yield "ask"
            yield from ["report"] * ((EPISODES - 1) if staged else 0)
            yield "tell"


LUCK = np.random.default_rng(11).normal(0.0, 0.3, (16, EPISODES))
"""Each ask's episode luck, shared by its designs (common random numbers)."""


@dataclass
class Driver:
    """Algorithm 2 around an optimiser, one call at a time; logs every ask, stop and best.
    A staged optimiser's designs meet EPISODES episodes in rounds, each scoring objective +
    the ask's luck + a little noise of their own; a failed (inf) episode stops a design."""

    objective: Callable[[Genome], float] = objective
    asked: list[Genome] = field(default_factory=list)
    started: bool = False
    log: list[Any] = field(default_factory=list)
    asks: int = 0
    episode: int = 0  # the next episode of the pending ask
    ran: list[list[float]] = field(default_factory=list)  # each slot's episode values so far
    running: set[int] = field(default_factory=set)

    def step(self, opt: Optimiser, call: str) -> None:
        if call == "start":  # the next candidate is the previous generation's best
            opt.start(opt.best()[0] if self.started else CANDIDATE)
            self.started = True
        elif call == "ask":
            self.asked = opt.ask()
            self.log.append([g.to_list() for g in self.asked])
            self.ran, self.running = [[] for _ in self.asked], set(range(len(self.asked)))
            self.asks, self.episode = self.asks + 1, 0
            if opt.staged:
                self.run_round()
        elif call == "report":
            stop = opt.report(self.episode - 1, {c: self.ran[c][-1] for c in self.running})
            self.running -= set(stop)
            self.log.append(["stop", list(stop)])
            self.run_round()
        else:
            told = [self.objective(g) for g in self.asked]
            if opt.staged:
                told = [float(np.mean(v)) for v in self.ran]
            tell(opt, self.asked, told)
            genome, value = opt.best()
            self.log.append([genome.to_list(), value])

    def run_round(self) -> None:
        """The next episode of every running design; a failed one stops running."""
        luck = LUCK[self.asks % len(LUCK), self.episode]
        for c in sorted(self.running):
            genome = self.asked[c]
            own = 0.01 * math.sin(1e3 * float(np.sum(genome.cont)) + self.episode)
            self.ran[c].append(self.objective(genome) + luck + own)
            if not math.isfinite(self.ran[c][-1]):
                self.running.discard(c)
        self.episode += 1


def play(case: str, seed: int, generations: int = 2, **budget: int) -> list[Any]:
    opts = options(case, **budget)
    opt, driver = create(space_of(case), opts, seed), Driver()
    for call in calls(generations, opts.iterations, opt.staged):
        driver.step(opt, call)
    return driver.log


@pytest.fixture(scope="module", autouse=True)
def one_torch_thread() -> Iterator[None]:
    """GP fits (torch) on one thread: on 2 busy cores two threads take 2.5x as long; the
    results compared here never cross a thread-count change (each test runs on one)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def test_every_spec_kind_is_registered() -> None:
    assert set(KINDS) == SPEC_KINDS
    assert len(KINDS) >= 6
    for kind in KINDS:
        assert registered()[kind].kind == kind
        assert type(create(space_of(kind), options(kind), 0)).kind == kind


@pytest.mark.parametrize("case", CASES)
def test_ask_returns_population_valid_genomes(case: str) -> None:
    opt = create(space_of(case), options(case, population=7), 0)
    opt.start(CANDIDATE)
    for _ in range(3):
        genomes = opt.ask()
        assert len(genomes) == 7
        for g in genomes:
            assert g.cont.shape == (SPACE.n_cont,) and np.isfinite(g.cont).all()
            assert len(g.cat) == len(SPACE.cat_sizes)
            pairs = zip(g.cat, SPACE.cat_sizes, strict=True)
            assert all(isinstance(i, int) and 0 <= i < n for i, n in pairs)
        tell(opt, genomes, [objective(g) for g in genomes])
    genome, value = opt.best()
    assert value == objective(genome)


@pytest.mark.parametrize("case", CASES)
def test_misuse_raises(case: str) -> None:
    opt = create(space_of(case), options(case), 0)
    opt.start(CANDIDATE)
    genomes = opt.ask()
    with pytest.raises(RuntimeError):
        opt.ask()
    other = [Genome(g.cont + 0.01, g.cat) for g in genomes]
    with pytest.raises(RuntimeError):
        tell(opt, other, [1.0] * len(other))
    with pytest.raises(RuntimeError):
        tell(opt, genomes[:-1], [1.0] * (len(genomes) - 1))
    with pytest.raises(ValueError):
        tell(opt, genomes, [1.0])
    with pytest.raises(RuntimeError):
        create(space_of(case), options(case), 0).ask()  # before start()
    if opt.multi_objective:
        with pytest.raises(ValueError, match="needs vectors"):
            opt.tell(genomes, [1.0] * len(genomes))


@pytest.mark.parametrize("case", CASES)
def test_fresh_slots_follow_the_state(case: str) -> None:
    """Only a re-evaluating optimiser marks slots fresh, and a restored one marks the same."""
    opt = create(space_of(case), options(case), 0)
    opt.start(CANDIDATE)
    with pytest.raises(RuntimeError):
        opt.fresh_slots()  # no pending ask
    genomes = opt.ask()
    fresh = opt.fresh_slots()
    assert bool(fresh) == (case == "cmaes+noise")
    restored = create(space_of(case), options(case), 99)
    restored.load_state_dict(opt.state_dict())
    assert restored.fresh_slots() == fresh
    tell(restored, genomes, [objective(g) for g in genomes])


@pytest.mark.parametrize("case", CASES)
def test_only_a_staged_optimiser_takes_reports_and_in_order(case: str) -> None:
    opt = create(space_of(case), options(case), 0)
    assert opt.staged == (case == "tpe+noise")
    opt.start(CANDIDATE)
    genomes = opt.ask()
    if not opt.staged:
        with pytest.raises(RuntimeError, match="staged"):
            opt.report(0, {0: 1.0})
        return
    with pytest.raises(RuntimeError):
        opt.report(1, {0: 1.0})  # episode 0 first
    with pytest.raises(ValueError, match="finite"):
        opt.report(0, {0: math.inf})
    assert opt.report(0, {c: objective(g) for c, g in enumerate(genomes)}) == ()
    with pytest.raises(RuntimeError):
        opt.report(1, {len(genomes): 1.0})  # no such slot
    tell(opt, genomes, [objective(g) for g in genomes])  # reports are optional at any round
    assert opt.best()[1] == min(objective(g) for g in genomes)


@pytest.mark.parametrize("case", CASES)
def test_same_seed_same_run_and_different_seeds_differ(case: str) -> None:
    first = play(case, seed=3)
    assert play(case, seed=3) == first
    assert play(case, seed=4) != first


CUTS = {"after a tell": 3, "between ask and tell": 4, "before start": 7, "mid generation 2": 10}


@functools.cache
def uninterrupted(case: str) -> list[Any]:
    """The log of the round-trip schedule run without a cut (shared by every cut's test)."""
    opts = options(case)
    reference = Driver(failing)
    opt = create(space_of(case), opts, 5)
    for call in calls(2, opts.iterations, opt.staged):
        reference.step(opt, call)
    return reference.log


@pytest.mark.parametrize("cut", CUTS.values(), ids=list(CUTS))
@pytest.mark.parametrize("case", CASES)
def test_state_round_trip_through_a_file(case: str, cut: int, tmp_path: Path) -> None:
    opts = options(case)
    resumed = Driver(failing)
    opt = create(space_of(case), opts, 5)
    schedule = list(calls(2, opts.iterations, opt.staged))
    for call in schedule[:cut]:
        resumed.step(opt, call)
    torch.save(opt.state_dict(), tmp_path / "state.pt")
    opt = create(space_of(case), opts, 99)  # another seed: everything must come from the state
    opt.load_state_dict(torch.load(tmp_path / "state.pt", weights_only=True))
    for call in schedule[cut:]:
        resumed.step(opt, call)
    assert resumed.log == uninterrupted(case)


@pytest.mark.parametrize("case", CASES)
def test_failed_evaluations_rank_last(case: str) -> None:
    opt = create(space_of(case), options(case, population=6), 1)
    opt.start(CANDIDATE)
    genomes = opt.ask()
    tell(opt, genomes, [math.inf] * len(genomes))  # all failed: still a valid state
    assert opt.best()[1] == math.inf
    for _ in range(2):
        genomes = opt.ask()
        values = [math.inf if i % 2 else objective(g) for i, g in enumerate(genomes)]
        tell(opt, genomes, values)
        assert all(np.isfinite(g.cont).all() for g in genomes)
    genome, value = opt.best()
    assert math.isfinite(value) and value == objective(genome)


SHORTER = {"gp": (2, 3)}
"""(generations, iterations) where a method's asks are slow: a GP ask of 8 trials takes about
3 s (a model fit and an acquisition search per trial), and 2 generations of 3 x 8 give it 2
model-based asks after its 10 random startup trials (its median best is 0.09 where random's
own best is 0.36)."""


def best_after(case: str, seed: int) -> tuple[float, list[float]]:
    """Algorithm 2, 3 generations of 4 x 8 evaluations (or SHORTER's); the best value and
    every value."""
    generations, iterations = SHORTER.get(case, (3, 4))
    opt = create(space_of(case), options(case, population=8, iterations=iterations), seed)
    values: list[float] = []
    candidate = CANDIDATE
    for _ in range(generations):
        opt.start(candidate)
        for _ in range(iterations):
            genomes = opt.ask()
            told = [objective(g) for g in genomes]
            tell(opt, genomes, told)
            values += told
        candidate, best = opt.best()
    return best, values


@pytest.mark.parametrize("case", CASES)
def test_improves_on_a_synthetic_objective(case: str) -> None:
    results = [best_after(case, seed) for seed in range(3)]
    if case == "random":  # the floor: it only has to run
        assert all(math.isfinite(best) for best, _ in results)
        return
    random_median = float(np.median(best_after("random", 0)[1]))
    best = float(np.median([b for b, _ in results]))
    start = objective(CANDIDATE)
    assert best < 0.4 * start, f"{case}: {best:.3f} vs candidate {start:.3f}"
    assert best < 0.75 * random_median, f"{case}: {best:.3f} vs random {random_median:.3f}"


@pytest.mark.parametrize("case", CASES)
def test_no_global_random_state_is_used(case: str) -> None:
    np.random.seed(0)
    torch.manual_seed(0)
    numpy_state, torch_state = np.random.get_state()[1].copy(), torch.get_rng_state()
    play(case, seed=2)
    assert np.array_equal(np.random.get_state()[1], numpy_state)
    assert torch.equal(torch.get_rng_state(), torch_state)


@pytest.mark.parametrize("case", ["hill_climb", "hill_climb+noise", "genetic"])
def test_elitist_methods_never_end_worse_than_the_candidate(case: str) -> None:
    opt = create(space_of(case), options(case), 0)
    candidate = Genome(TARGET + 0.01, TARGET_CAT)  # nearly optimal: neighbours are worse
    opt.start(candidate)
    for _ in range(3):
        genomes = opt.ask()
        tell(opt, genomes, [objective(g) for g in genomes])
    assert opt.best()[1] <= objective(candidate)


def test_cmaes_state_is_a_replayable_history() -> None:
    with pytest.raises(ValueError, match="greater than or equal to 3"):
        options("cmaes", population=2)  # the spec refuses what cma cannot run
    opt = create(SPACE, options("cmaes"), 0)
    opt.start(CANDIDATE)
    for _ in range(2):
        genomes = opt.ask()
        tell(opt, genomes, [objective(g) for g in genomes])
    state = opt.state_dict()["algorithm"]
    assert set(state) == {"x0", "es_seed", "asked", "told", "sampler"}
    state["asked"][1][0][0] += 1e-3  # a history that the seed cannot reproduce
    with pytest.raises(RuntimeError, match="replay diverged"):
        create(SPACE, options("cmaes"), 0).load_state_dict(opt.state_dict() | {"algorithm": state})
