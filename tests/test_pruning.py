"""Pruning for ``tpe`` and ``gp`` (issue 26): ``noise_handling: true`` scores an iteration's
designs one episode per round and stops those that Optuna's ``WilcoxonPruner`` finds worse
than the iteration's leader on the same episodes. No MuJoCo: a synthetic backend whose
episodes score a design's distance to the box's centre plus the episode's common luck."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from roachevo.backends.base import Backend
from roachevo.cli.app import app
from roachevo.design.genome import DesignSpace
from roachevo.design.record import Design
from roachevo.evolve.events import EvaluationsDone
from roachevo.evolve.loop import Evolution
from roachevo.optim import create
from roachevo.optim.pruning import pruned
from roachevo.sim.episode import EpisodeResult
from roachevo.sim.evaluate import EpisodeJob, Evaluation
from roachevo.sim.metrics import EpisodeMetrics
from roachevo.spec.loader import load_spec, spec_hash
from roachevo.spec.model import Spec
from roachevo.spec.run import PRUNING_MIN_EPISODES

from .conftest import ROOT
from .test_optim_contract import CANDIDATE, SPACE, objective, options

ROBUST = ROOT / "examples" / "robust-flat-straight.yaml"
EPISODES = 6


class Episodic(Backend):
    """Runs each (design, seed) episode as the squared distance of the design's genes to the
    centre (its true value) + the seed's luck, shared by every design (N(0, 1): the episode's
    conditions) + a little noise of its own (0.002 sd); records every call's seeds."""

    name = "episodic"

    def __init__(self, spec: Spec):
        super().__init__(spec, 1)
        self.space = DesignSpace.of(spec)
        self.calls: list[list[tuple[int, ...]]] = []

    def true_value(self, design: Design) -> float:
        return float(np.sum((np.asarray(self.space.encode(design).cont) - 0.5) ** 2))

    def run_episodes(self, jobs: Sequence[EpisodeJob]) -> list[EpisodeResult]:
        out = []
        for design, seed in jobs:
            truth = self.true_value(design)
            own = np.random.default_rng([seed, round(1e9 * truth)]).normal()
            value = truth + float(np.random.default_rng(seed).normal()) + 0.002 * own
            metrics = EpisodeMetrics(*([value] * 11), trajectory=np.zeros((2, 3)))
            out.append(EpisodeResult(metrics, value, None, 0.0, seed=seed))
        return out

    def evaluate(
        self, designs: Sequence[Design], seeds: Sequence[Sequence[int]]
    ) -> list[Evaluation]:
        self.calls.append([tuple(s) for s in seeds])
        return super().evaluate(designs, seeds)


def evolution(kind: str = "tpe", on: bool = True) -> tuple[Evolution, Episodic, list[Any]]:
    """6 designs x 2 iterations x 6 common episodes per generation (the first 10 trials
    random), restart never (the samplers' default); and the search evaluations it emits."""
    sets = [
        f"optimiser.kind={kind}",
        "optimiser.population=6",
        "optimiser.iterations=2",
        f"optimiser.noise_handling={str(on).lower()}",
        f"evaluation.episodes={EPISODES}",
        "constraints.infeasible=penalty",
    ]
    spec = load_spec(ROBUST, overrides=sets).spec
    backend = Episodic(spec)
    run, rows = Evolution(spec, backend), []
    run.bus.subscribe(
        lambda e: (
            rows.extend(e.evaluations)
            if isinstance(e, EvaluationsDone) and e.role == "search"
            else None
        )
    )
    return run, backend, rows


def test_the_pruner_stops_a_clearly_worse_design_after_four_paired_episodes() -> None:
    luck = [0.3, -1.2, 0.8, 2.0, -0.4]
    worse = [x + 0.1 for x in luck]  # worse on every episode, by far less than the luck
    assert pruned({0: luck[:3], 1: worse[:3]}) == set()  # p = 1/8 at 3 pairs
    assert pruned({0: luck[:4], 1: worse[:4]}) == {1}  # p = 1/16 < 0.1
    assert pruned({0: luck[:4], 1: luck[:4], 2: worse[:4]}) == {2}  # a tie with the leader stays
    mixed = [x + d for x, d in zip(luck, [0.1, -0.1, 0.1, -0.1, 0.1], strict=True)]
    assert pruned({0: luck, 1: mixed}) == set()  # not clearly worse: it runs on
    assert PRUNING_MIN_EPISODES == 5  # 4 pairs, then at least one episode left to save


def test_pruning_spends_fewer_episodes_and_never_prunes_the_leader() -> None:
    run, backend, rows = evolution()
    run.run(2)
    assert len(rows) == 2 * 2 * 6  # population x iterations still counts the trials
    spent = [len(r.seeds) for r in rows]
    assert min(spent) == 4 and sum(spent) < len(rows) * EPISODES  # pruned after 4 or 5
    # one call per round, each with the running designs; the first one with the references
    assert len(backend.calls) == 2 * 2 * EPISODES and len(backend.calls[0]) == 6 + 2
    assert all(len(s) == 1 for call in backend.calls for s in call[:6])  # search: one each
    for k, (trial, row) in enumerate(zip(run.optimiser.history, rows, strict=True)):
        iteration = rows[6 * (k // 6) : 6 * (k // 6) + 6]
        leader = min(iteration, key=lambda r: backend.true_value(r.design))
        assert len(leader.seeds) == EPISODES  # the iteration's truly best design runs on
        assert row.seeds == leader.seeds[: len(row.seeds)]  # a prefix of the common episodes
        assert (trial["state"] == "pruned") == (len(row.seeds) < EPISODES)
        assert len(trial["intermediate"]) == min(len(row.seeds), EPISODES - 1)
        assert row.objective == pytest.approx(np.mean([e.objective for e in row.episodes]))
    _, value = run.optimiser.best()  # the best never is a pruned design's partial mean
    assert value == min(r.objective for r in rows if len(r.seeds) == EPISODES)
    assert run.best_so_far is not None and run.best_so_far["objective"] == value


def test_a_pruned_run_is_deterministic_and_resumes_exactly() -> None:
    reference, backend, _ = evolution()
    reference.run(3)
    again, again_backend, _ = evolution()
    again.run(1)
    snapshot = json.loads(json.dumps(again.snapshot()))  # what a checkpoint holds
    resumed, resumed_backend, _ = evolution()
    resumed.restore(snapshot)
    resumed.run(3)
    assert again_backend.calls + resumed_backend.calls == backend.calls
    assert resumed.snapshot() == reference.snapshot()
    assert any(t["state"] == "pruned" for t in reference.optimiser.history)


@pytest.mark.parametrize("kind", ["tpe", "gp"])
def test_noise_handling_off_evaluates_every_episode_in_one_call(kind: str) -> None:
    run, backend, rows = evolution(kind, on=False)
    run.run(1)
    assert not run.optimiser.staged
    assert [len(call) for call in backend.calls] == [6 + 2, 6]  # search + standard, initial
    assert all(len(r.seeds) == EPISODES for r in rows)
    assert all(
        set(t) == {"params", "system_attrs", "values", "state"} for t in run.optimiser.history
    )
    on = load_spec(ROBUST, overrides=[f"optimiser.kind={kind}"]).spec
    off = on.model_copy(
        update={"optimiser": on.optimiser.model_copy(update={"noise_handling": False})}
    )
    assert spec_hash(off) == spec_hash(on)


def test_gp_with_noise_handling_is_staged_and_round_trips() -> None:
    """GP's pruning is the shared driver's (TPE runs the contract suite as ``tpe+noise``):
    here its random startup asks, reported and pruned, and a state restored mid-round."""
    opts = options("gp").model_copy(update={"noise_handling": True})
    opt = create(SPACE, opts, 0)
    assert opt.staged
    opt.start(CANDIDATE)
    genomes = opt.ask()
    luck = [0.5, -1.0, 1.5, 0.0, 0.7]
    values = [[objective(g) + x for x in luck] for g in genomes]
    for e in range(3):
        assert opt.report(e, {c: v[e] for c, v in enumerate(values)}) == ()
    restored = create(SPACE, opts, 99)
    restored.load_state_dict(json.loads(json.dumps(opt.state_dict())))
    stops = [o.report(3, {c: v[3] for c, v in enumerate(values)}) for o in (opt, restored)]
    assert stops[0] == stops[1] and stops[0]
    leader = int(np.argmin([objective(g) for g in genomes]))
    assert leader not in stops[0]
    with pytest.raises(RuntimeError):  # a stopped slot is not reported again
        opt.report(4, {c: v[4] for c, v in enumerate(values)})
    tell = [float(np.mean(v[: 4 if c in stops[0] else 5])) for c, v in enumerate(values)]
    opt.tell(genomes, tell)
    assert opt.best() == (genomes[leader], tell[leader])
    states = [t["state"] for t in opt.history]
    assert states == ["pruned" if c in stops[0] else "complete" for c in range(len(genomes))]
    opt.ask()  # the history with pruned trials rebuilds


def test_noise_handling_with_one_episode_is_refused_in_one_line() -> None:
    sets = ["optimiser.kind=tpe", "optimiser.noise_handling=true", "evaluation.episodes=1"]
    args = ["validate", str(ROBUST), *(a for s in sets for a in ("--set", s))]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert "1 problem(s)" in result.stderr and len(result.stderr.splitlines()) == 2
    assert "optimiser.noise_handling (--set): " in result.stderr
    assert "evaluation.episodes must be at least 5, not 1" in result.stderr
    quick = ["validate", str(ROOT / "examples" / "quickstart.yaml"), *args[2:-2]]
    quick += ["--set", "evaluation.episodes=8"]
    result = CliRunner().invoke(app, quick)
    assert result.exit_code == 2 and "no condition varies" in result.stderr


def test_validation_and_atlases_never_pick_a_pruned_designs_partial_mean() -> None:
    from roachevo.evolve.candidates import distinct_best
    from roachevo.store import unpruned

    run, _, rows = evolution()
    run.run(2)
    kept = unpruned(rows, EPISODES)
    pruned = [r for r in rows if r not in kept]
    assert pruned and all(len(r.seeds) < EPISODES and r.failure is None for r in pruned)
    assert all(len(r.seeds) == EPISODES or r.failure is not None for r in kept)
    best = distinct_best([(r.design.to_dict(), r.objective, 0) for r in kept], 3)
    full = {r.design.to_dict()["height"] for r in kept}
    assert all(c.design.to_dict()["height"] in full for c in best)
