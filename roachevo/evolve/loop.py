"""Algorithm 2 of the report: an evolutionary loop whose inner step is an optimiser.

For each generation g: start the inner optimiser at the candidate, run its iterations (ask,
evaluate through the backend, tell), take the generation's best design, mutate it slightly:
that is the next candidate. The standard design is evaluated in every generation as the
reference line, and the initial design once, in generation 0.

Seeds (``roachevo.seeding.SEED_SCHEME``): episode e of candidate c in iteration i of generation
g uses ``derive_seed(run_seed, EVALUATION, g, i, c, e)``; the standard design uses iteration
index ``iterations`` and the initial design ``iterations + 1``. Under common random numbers
(``spec.common_conditions``, on by default when conditions vary) every candidate of an
iteration meets candidate 0's seeds, and the standard and initial designs those of iteration 0,
so every comparison the optimiser makes within an iteration is paired. A slot the optimiser
marks fresh (:meth:`~roachevo.optim.base.Optimiser.fresh_slots`: a re-evaluation, CMA-ES's
noise handling) keeps its own ``(EVALUATION, g, i, c, e)`` under common random numbers too:
slot 0 is never fresh, so those episodes are disjoint from the iteration's shared ones, and no
other design of the run meets them. A staged optimiser (``Optimiser.staged``: ``tpe``/``gp``
with noise handling) has its designs scored one episode per round with the same seeds and may
prune some (``roachevo.evolve.staged``): a pruned design ran a prefix of its episodes, and it
is never the generation's best nor a member of the front archive. Mutation draws come from
``rng_for(run_seed, MUTATION, g)`` and the optimiser from ``derive_seed(run_seed, OPTIMISER)``.
So a run is a pure function of its spec, whatever the backend, and resuming from a snapshot
taken after generation g continues exactly as the uninterrupted run.

``evolution.restart``: under ``per_generation`` (Algorithm 2) the optimiser restarts at every
generation's candidate and the generation's best is mutated into the next one; under ``never``
it starts once, at the initial design, and a generation is only a bookkeeping unit of
``population x iterations`` evaluations: no restart, no mutation.

A pareto objective (``roachevo.evolve.front``): a multi-objective optimiser is told each
design's normalised metric vector; any other optimiser is told the generation's Chebyshev
scores, which also pick the generation's best. The front archive is updated after every
generation and travels in the snapshot.

Infeasible designs: under ``reject`` an infeasible asked design is never simulated (its
evaluation fails with the reason and scores ``inf`` for the optimiser); the loop's own draws
(a random initial design, each mutation) are resampled until feasible.
"""

from __future__ import annotations

import time
from typing import Any

from roachevo.backends.base import Backend
from roachevo.design.atlas import axes_of, gene_axes
from roachevo.design.constraints import check, penalty
from roachevo.design.genome import DesignSpace, Genome, design_from_tip
from roachevo.design.io import initial_design
from roachevo.evolve.events import (
    EvaluationsDone,
    EventBus,
    GenerationFinished,
    GenerationStarted,
    RunStarted,
)
from roachevo.evolve.front import FrontArchive, generation_weights, normalised
from roachevo.evolve.staged import evaluate_in_rounds
from roachevo.optim import create
from roachevo.optim.base import CellAxis, Optimiser, SearchSpace
from roachevo.optim.pareto import chebyshev as chebyshev_score
from roachevo.seeding import EVALUATION, MUTATION, OPTIMISER, derive_seed, rng_for
from roachevo.sim.evaluate import Evaluation
from roachevo.spec.model import Spec
from roachevo.spec.search import ParetoObjective

SNAPSHOT_VERSION = 2  # 2: "started" and "front"; a version-1 snapshot restores as started, no front
RESTORES = (1, SNAPSHOT_VERSION)  # the snapshot versions :meth:`Evolution.restore` reads


class Evolution:
    """The loop's state between generations; :meth:`snapshot` / :meth:`restore` resume it."""

    def __init__(self, spec: Spec, backend: Backend, bus: EventBus | None = None):
        self.spec = spec
        self.backend = backend
        self.bus = bus or EventBus()
        self.space = DesignSpace.of(spec)
        objective = spec.objective
        self.pareto = objective if isinstance(objective, ParetoObjective) else None
        k = len(self.pareto.metrics) if self.pareto else 1
        axes = axes_of(spec.atlas, self.space) if spec.atlas else ()
        cells = tuple(CellAxis(gene, bins) for gene, bins in gene_axes(axes))
        search = SearchSpace(self.space.n_cont, self.space.cat_sizes, k, cells)
        self.optimiser: Optimiser = create(
            search, spec.optimiser, derive_seed(spec.seed, OPTIMISER)
        )
        self.standard = design_from_tip(spec.robot.standard_tip)
        self.initial = initial_design(spec)
        self.candidate = self.space.encode(self.initial)
        self.generation = 0
        self.started = False
        self.best_so_far: dict[str, Any] | None = None
        self.front = FrontArchive(self.pareto) if self.pareto else None

    # -- resuming ------------------------------------------------------------------------------
    def snapshot(self) -> dict[str, Any]:
        """Everything needed to continue after the last finished generation."""
        return {
            "version": SNAPSHOT_VERSION,
            "generation": self.generation,
            "candidate": self.candidate.to_list(),
            "optimiser": self.optimiser.state_dict(),
            "best_so_far": self.best_so_far,
            "started": self.started,
            "front": None if self.front is None else self.front.state(),
        }

    def foreign(self, snapshot: Any) -> str | None:
        """Why this roachevo cannot :meth:`restore` ``snapshot`` (another snapshot version, or
        another optimiser's state), or ``None``."""
        version = snapshot.get("version") if isinstance(snapshot, dict) else None
        if version not in RESTORES:
            return f"unknown loop snapshot version {version!r}"
        state = snapshot.get("optimiser")
        kind = state.get("kind") if isinstance(state, dict) else None
        if kind != self.optimiser.kind:
            return f"the state of a {kind!r} optimiser, not of {self.optimiser.kind!r}"
        return None

    def restore(self, snapshot: dict[str, Any]) -> None:
        """Continue from a :meth:`snapshot` (check it with :meth:`foreign` first)."""
        problem = self.foreign(snapshot)
        if problem is not None:
            raise ValueError(problem)
        self.generation = int(snapshot["generation"])
        self.candidate = Genome.from_list(snapshot["candidate"], self.space.n_cont)
        self.optimiser.load_state_dict(snapshot["optimiser"])
        self.best_so_far = snapshot["best_so_far"]
        self.started = bool(snapshot.get("started", self.generation > 0))
        if self.front is not None:
            self.front.load(snapshot.get("front") or [])

    # -- the loop --------------------------------------------------------------------------------
    def run(self, generations: int | None = None) -> None:
        """Run generations until ``generations`` (default: the spec's) are done."""
        total = generations if generations is not None else self.spec.evolution.generations
        opts = self.spec.optimiser
        per_gen = opts.population * opts.iterations
        self.bus.emit(RunStarted(self.generation, total, per_gen, self.initial))
        while self.generation < total:
            self._generation(self.generation)

    def _generation(self, g: int) -> None:
        start = time.perf_counter()
        candidate = self.space.decode(self.candidate)
        self.bus.emit(GenerationStarted(g, candidate))
        restart = self.spec.evolution.restart != "never"
        if restart or not self.started:
            self.optimiser.start(self.candidate)
            self.started = True
        references: dict[str, Evaluation] = {}
        told, entries = self._iterations(g, references)
        # a pruned design (a prefix of its episodes) ranks after every fully evaluated one
        best_genome, best, _, _ = min(told, key=lambda entry: (entry[3], entry[2]))
        self._update_best(best, best_genome, g)
        if restart:
            self.candidate = self._mutate(best_genome if best.ok else self.candidate, g)
        if self.front is not None:
            self.front.update(entries)
        self.generation = g + 1
        self.bus.emit(
            GenerationFinished(
                generation=g,
                candidate=candidate,
                best=best,
                best_so_far=self.best_so_far,
                standard=references["standard"],
                next_candidate=self.space.decode(self.candidate),
                evaluations=len(told),
                failures=sum(not r.ok for _, r, _, _ in told),
                wall_time=time.perf_counter() - start,
                snapshot=self.snapshot(),
                front=None if self.front is None else self.front.state(),
                hypervolume=None if self.front is None else self.front.hypervolume,
            )
        )

    def _iterations(
        self, g: int, references: dict[str, Evaluation]
    ) -> tuple[list[tuple[Genome, Evaluation, float, bool]], list[Any]]:
        """The generation's ask/evaluate/tell iterations: every (genome, evaluation, ranking
        score, pruned) told, and the front archive's entries (pruned designs left out)."""
        told: list[tuple[Genome, Evaluation, float, bool]] = []
        entries = []
        for i in range(self.spec.optimiser.iterations):
            genomes = self.optimiser.ask()
            fresh = self.optimiser.fresh_slots()
            results, pruned = self._evaluate_iteration(g, i, genomes, references, fresh)
            values = self._tell(g, genomes, results)
            flags = [c in pruned for c in range(len(genomes))]
            told += zip(genomes, results, values, flags, strict=True)
            pairs = enumerate(zip(genomes, results, strict=True))
            entries += [(g, i, c, x, r) for c, (x, r) in pairs if c not in pruned]
        return told, entries

    def _tell(self, g: int, genomes: list[Genome], results: list[Evaluation]) -> list[float]:
        """Tell the optimiser; return the scores that rank this generation's designs."""
        objectives = [r.objective for r in results]
        if self.pareto is None:
            self.optimiser.tell(genomes, objectives)
            return objectives
        vectors = [self._vector(r) for r in results]
        if self.optimiser.multi_objective:
            self.optimiser.tell(genomes, objectives, vectors)
            return objectives
        weights = generation_weights(self.spec.seed, g, len(self.pareto.metrics))
        chebyshev = [chebyshev_score(v, weights.tolist()) for v in vectors]
        self.optimiser.tell(genomes, chebyshev, vectors)
        return chebyshev

    def _vector(self, result: Evaluation) -> tuple[float, ...]:
        """Normalised metrics, each plus the constraint penalty (``infeasible: penalty``)."""
        assert self.pareto is not None
        extra = penalty(self.spec, result.feasibility)
        return tuple(v + extra for v in normalised(self.pareto, result.metrics))

    def _evaluate_iteration(
        self,
        g: int,
        i: int,
        genomes: list[Genome],
        references: dict[str, Evaluation],
        fresh: tuple[int, ...] = (),
    ) -> tuple[list[Evaluation], frozenset[int]]:
        """The asked designs (``fresh`` slots on their own episodes; a staged optimiser's
        in rounds, ``roachevo.evolve.staged``) and the slots it pruned, plus (first iteration)
        the standard and, in generation 0, the initial design."""
        designs = [self.space.decode(x) for x in genomes]
        seeds = [self._seeds(g, i, c, own=c in fresh) for c in range(len(designs))]
        extra: list[tuple[str, Any, list[int]]] = []
        if i == 0:
            iters = self.spec.optimiser.iterations
            standard_i, initial_i = (0, 0) if self.spec.common_conditions else (iters, iters + 1)
            extra.append(("standard", self.standard, self._seeds(g, standard_i, 0)))
            if g == 0:
                extra.append(("initial", self.initial, self._seeds(g, initial_i, 0)))
        pruned: frozenset[int] = frozenset()
        if self.optimiser.staged:
            others = [(d, s) for _, d, s in extra]
            search, tail, pruned = evaluate_in_rounds(
                self.spec, self.backend, self.optimiser, designs, seeds, others
            )
        else:
            results = self.backend.evaluate(
                designs + [d for _, d, _ in extra], seeds + [s for _, _, s in extra]
            )
            search, tail = results[: len(designs)], results[len(designs) :]
        self.bus.emit(EvaluationsDone(g, i, "search", tuple(genomes), tuple(search)))
        for (role, _, _), result in zip(extra, tail, strict=True):
            references[role] = result
            self.bus.emit(EvaluationsDone(g, -1, role, (None,), (result,)))
        return search, pruned

    def _seeds(self, g: int, i: int, c: int, own: bool = False) -> list[int]:
        root = self.spec.seed
        if self.spec.common_conditions and not own:
            c = 0
        return [
            derive_seed(root, EVALUATION, g, i, c, e) for e in range(self.spec.evaluation.episodes)
        ]

    def _mutate(self, genome: Genome, g: int) -> Genome:
        """Perturb ``genome``; under ``reject`` redraw until the design is feasible."""
        m = self.spec.evolution.mutation
        rng = rng_for(self.spec.seed, MUTATION, g)
        tries = self.spec.constraints.max_resamples
        for _ in range(tries):
            child = self.space.mutate(genome, rng, m.continuous_scale, m.categorical_flip)
            if self.spec.constraints.infeasible != "reject":
                return child
            if check(self.space.decode(child), self.spec).feasible:
                return child
        return genome

    def _update_best(self, best: Evaluation, genome: Genome, g: int) -> None:
        current = self.best_so_far
        if best.ok and (current is None or best.objective < current["objective"]):
            self.best_so_far = {
                "generation": g,
                "genome": genome.to_list(),
                "design": best.design.to_dict(),
                "objective": best.objective,
                "metrics": dict(best.metrics),
            }
