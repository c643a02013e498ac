"""The ``optimiser``, ``evolution``, ``evaluation`` and ``output`` sections: how a run runs."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, ValidationInfo, field_validator, model_validator

from roachevo.spec.base import SpecModel

Count = Annotated[int, Field(ge=1, le=100_000)]
Hidden = Annotated[list[Annotated[int, Field(ge=1, le=4096)]], Field(max_length=8)]


class _Budget(SpecModel):
    """Evaluation budget shared by every optimiser, so curves compare at equal cost."""

    population: Count = Field(16, description="Designs evaluated per iteration [-].")
    iterations: Count = Field(
        4, description="Ask/tell iterations per generation, starting at the candidate [-]."
    )

    @property
    def evaluations_per_generation(self) -> int:
        """Designs evaluated per generation (episodes multiply this)."""
        return self.population * self.iterations


class _PolicyGradient(_Budget):
    learning_rate: Annotated[float, Field(gt=0, le=10)] = Field(
        0.05, description="Adam step size of the policy (Eq. 3.7) [-]."
    )
    hidden_sizes: Hidden = Field(
        default_factory=lambda: [32], description="Hidden layer widths of the policy network."
    )
    init_std: Annotated[float, Field(gt=0, le=1)] = Field(
        0.1, description="Initial std of the Gaussian genes, in normalised units [-]."
    )
    rank_shaping: bool = Field(
        False, description="Replace returns by centred ranks (off = the report's estimator)."
    )
    antithetic: bool = Field(
        False, description="Sample mirrored pairs of designs (off = the report's sampler)."
    )


class ReinforceOptions(_PolicyGradient):
    """REINFORCE over designs (report 3.5, Eqs. 3.4-3.7)."""

    kind: Literal["reinforce"] = Field("reinforce", description="Optimiser kind.")
    baseline: bool = Field(
        False, description="Subtract the population's mean return (off = Eq. 3.6 literally)."
    )


class ActorCriticOptions(_PolicyGradient):
    """Actor-critic: the REINFORCE actor with a learned value baseline (report 3.6, Eq. 3.8)."""

    kind: Literal["actor_critic"] = Field("actor_critic", description="Optimiser kind.")
    critic_learning_rate: Annotated[float, Field(gt=0, le=10)] = Field(
        0.01, description="Adam step size of the critic V(s) [-]."
    )
    discount: Annotated[float, Field(ge=0, le=1)] = Field(
        1.0, description="Discount factor gamma of Eq. 3.8 over iterations [-]."
    )


class HillClimbOptions(_Budget):
    """Hill climbing, the report's baseline: keep the best of a neighbourhood."""

    kind: Literal["hill_climb"] = Field("hill_climb", description="Optimiser kind.")
    step_size: Annotated[float, Field(gt=0, le=1)] = Field(
        0.1, description="Std of the neighbour perturbation, in normalised units [-]."
    )
    noise_handling: bool = Field(
        False,
        description=(
            "Re-score the incumbent on every iteration's common episodes, beside its "
            "neighbours, instead of carrying its first (possibly lucky) value forward "
            "(off = the report's hill climbing)."
        ),
    )


class GeneticOptions(_Budget):
    """Algorithm 1 of the report: keep the best parents, mutate them into a new population."""

    kind: Literal["genetic"] = Field("genetic", description="Optimiser kind.")
    parents: Count = Field(4, description="Best designs kept as parents each iteration [-].")
    mutation_scale: Annotated[float, Field(gt=0, le=1)] = Field(
        0.1, description="Std of the Gaussian mutation, in normalised units [-]."
    )
    flip_probability: Annotated[float, Field(ge=0, le=1)] = Field(
        0.1, description="Probability that a categorical gene is redrawn [-]."
    )

    @model_validator(mode="after")
    def _parents_fit(self) -> GeneticOptions:
        if self.parents >= self.population:
            raise ValueError(
                f"parents ({self.parents}) must be fewer than population ({self.population}), "
                "or no mutant is ever made"
            )
        return self


class CmaesOptions(_Budget):
    """CMA-ES (the ``cma`` library) over the continuous genes, categorical genes relaxed."""

    kind: Literal["cmaes"] = Field("cmaes", description="Optimiser kind.")
    population: Annotated[int, Field(ge=3, le=100_000)] = Field(
        16, description="Designs evaluated per iteration (CMA-ES needs at least 3) [-]."
    )
    sigma0: Annotated[float, Field(gt=0, le=1)] = Field(
        0.2, description="Initial step size, in normalised units [-]."
    )
    noise_handling: bool = Field(
        False,
        description=(
            "pycma's uncertainty handling (cma.NoiseHandler, Hansen et al. 2009): re-evaluate "
            "some designs on fresh episodes and raise the step size when the ranking is noise."
        ),
    )

    @model_validator(mode="after")
    def _room_for_reevaluations(self) -> CmaesOptions:
        # 2 + population // 20 slots re-evaluate (roachevo.optim.cmaes.reevaluations); the ES
        # keeps the rest and needs 3 of its own
        if self.noise_handling and self.population < 5:
            raise ValueError(
                f"noise_handling re-evaluates 2 designs per iteration: population must be at "
                f"least 5, not {self.population}"
            )
        return self


class RandomOptions(_Budget):
    """Uniform random search: the sanity floor every method must beat."""

    kind: Literal["random"] = Field("random", description="Optimiser kind.")


class _ModelBased(_Budget):
    n_startup_trials: Annotated[int, Field(ge=0, le=100_000)] = Field(
        10, description="Random trials before the model proposes (Optuna's default) [-]."
    )


class _Pruned(_ModelBased):
    noise_handling: bool = Field(
        False,
        description=(
            "Score each iteration's designs one episode per round and stop those that "
            "optuna.pruners.WilcoxonPruner finds worse than the iteration's leader on the "
            "same episodes (Wilcoxon 1945); needs varied, common episodes and "
            "evaluation.episodes >= 5 (off = every design gets every episode)."
        ),
    )


class TpeOptions(_Pruned):
    """Optuna's multivariate tree-structured Parzen estimator, one objective."""

    kind: Literal["tpe"] = Field("tpe", description="Optimiser kind.")


class GpOptions(_Pruned):
    """Optuna's Gaussian-process Bayesian optimisation (log EI), one objective."""

    kind: Literal["gp"] = Field("gp", description="Optimiser kind.")


# WilcoxonPruner (p < 0.1) can prune after 4 paired episodes at the earliest (the exact
# one-sided p of n pairs is at least 2^-n; roachevo.optim.pruning): fewer episodes save none
PRUNING_MIN_EPISODES = 5


def pruning_problems(
    optimiser: object, episodes: int, varied: bool, common: bool, pareto: bool
) -> list[tuple[tuple[str, ...], str]]:
    """Why ``noise_handling`` of ``tpe``/``gp`` has nothing to prune, as (location, message)."""
    if not isinstance(optimiser, _Pruned) or not optimiser.noise_handling:
        return []
    if episodes < PRUNING_MIN_EPISODES:
        message = (
            f"prunes a design after 4 paired episodes at the earliest (WilcoxonPruner, "
            f"p < 0.1): evaluation.episodes must be at least {PRUNING_MIN_EPISODES}, not "
            f"{episodes}"
        )
    elif not varied:
        message = "prunes on varied episodes, but no condition varies (add a conditions: section)"
    elif not common:
        message = "pairs an iteration's designs on the same episodes: needs common_conditions"
    elif pareto:
        message = "prunes on a scalar objective, not on objective.kind 'pareto'"
    else:
        return []
    return [(("optimiser", "noise_handling"), message)]


class MotpeOptions(_ModelBased):
    """Optuna's TPE on several objectives (MOTPE): needs objective.kind 'pareto'."""

    kind: Literal["motpe"] = Field("motpe", description="Optimiser kind.")


class Nsga2Options(_Budget):
    """Optuna's NSGA-II, one of its generations per iteration: needs objective.kind 'pareto'."""

    kind: Literal["nsga2"] = Field("nsga2", description="Optimiser kind.")
    population: Annotated[int, Field(ge=2, le=100_000)] = Field(
        16, description="Designs per iteration = NSGA-II's population size (at least 2) [-]."
    )
    crossover_prob: Annotated[float, Field(ge=0, le=1)] = Field(
        0.9, description="Probability that a child is made by crossover [-]."
    )
    mutation_prob: Annotated[float, Field(ge=0, le=1)] | None = Field(
        None, description="Per-gene mutation probability; null = 1 / number of genes [-]."
    )


class MapElitesOptions(_Budget):
    """MAP-Elites through pyribs: the best design of every atlas cell, Iso+LineDD or CMA-ME."""

    kind: Literal["map_elites"] = Field("map_elites", description="Optimiser kind.")
    emitter: Literal["iso_line", "cma_me"] = Field(
        "iso_line",
        description=(
            "'iso_line': Gaussian + line variation of archived elites (Vassiliades & Mouret "
            "2018); 'cma_me': a CMA-ES per emitter ranked by archive improvement (Fontaine et "
            "al. 2020)."
        ),
    )
    iso_sigma: Annotated[float, Field(gt=0, le=1)] = Field(
        0.05, description="iso_line: std of the isotropic Gaussian, in normalised units [-]."
    )
    line_sigma: Annotated[float, Field(ge=0, le=10)] = Field(
        0.2, description="iso_line: std of the step along the line between two elites [-]."
    )
    sigma0: Annotated[float, Field(gt=0, le=1)] = Field(
        0.2, description="cma_me: initial step size of each ES, in normalised units [-]."
    )
    emitters: Count = Field(
        1, description="Emitters sharing the archive; each asks population / emitters [-]."
    )

    @field_validator("emitters")
    @classmethod
    def _emitters_divide_population(cls, emitters: int, info: ValidationInfo) -> int:
        population = info.data.get("population")
        if population is not None and population % emitters:
            raise ValueError(
                f"population ({population}) must be a multiple of emitters ({emitters}): "
                "every emitter asks the same number of designs"
            )
        return emitters

    @model_validator(mode="after")
    def _cma_me_needs_two(self) -> MapElitesOptions:
        if self.emitter == "cma_me" and self.population < 2 * self.emitters:
            raise ValueError(
                f"cma_me needs at least 2 designs per emitter, not {self.population} for "
                f"{self.emitters} emitter(s)"
            )
        return self


Optimiser = Annotated[
    ReinforceOptions
    | ActorCriticOptions
    | HillClimbOptions
    | GeneticOptions
    | CmaesOptions
    | RandomOptions
    | TpeOptions
    | GpOptions
    | Nsga2Options
    | MotpeOptions
    | MapElitesOptions,
    Field(discriminator="kind"),
]


class MutationSpec(SpecModel):
    """The mutation that turns a generation's best design into the next candidate."""

    continuous_scale: Annotated[float, Field(ge=0, le=1)] = Field(
        0.05, description="Std of the Gaussian on continuous genes, in normalised units [-]."
    )
    categorical_flip: Annotated[float, Field(ge=0, le=1)] = Field(
        0.1, description="Probability that each categorical gene is redrawn [-]."
    )


class EvolutionSpec(SpecModel):
    """The outer loop, Algorithm 2 of the report."""

    generations: Annotated[int, Field(ge=1, le=100_000)] = Field(
        50, description="Generations G [-]."
    )
    mutation: MutationSpec = Field(default_factory=MutationSpec, description="Mutation.")
    restart: Literal["per_generation", "never"] | None = Field(
        None,
        description=(
            "'per_generation': Algorithm 2, a fresh inner optimiser at each generation's "
            "candidate, then the mutation; 'never': one optimiser state over the whole budget, "
            "no outer mutation. null = the optimiser's own default (RESTART_DEFAULTS)."
        ),
    )


# The report's methods and the baselines that only move locally restart at every generation, as
# in Algorithm 2; model-based samplers and evolution strategies learn over the whole budget.
RESTART_DEFAULTS = {
    "reinforce": "per_generation",
    "actor_critic": "per_generation",
    "hill_climb": "per_generation",
    "genetic": "per_generation",
    "random": "per_generation",
    "cmaes": "never",
    "tpe": "never",
    "gp": "never",
    "nsga2": "never",
    "motpe": "never",
    "map_elites": "never",  # the archive is the result: it must persist over the budget
}


class EvaluationSpec(SpecModel):
    """How and where designs are evaluated."""

    episodes: Annotated[int, Field(ge=1, le=1000)] = Field(
        1,
        description=(
            "Episodes per design, each with its own seed and its own draw of the conditions; "
            "they combine by `aggregate`."
        ),
    )
    aggregate: Literal["mean", "median", "cvar", "worst"] = Field(
        "mean",
        description=(
            "How a design's episodes combine into its objective and metrics: mean, median, "
            "cvar (mean of the worst `alpha` fraction) or worst."
        ),
    )
    alpha: Annotated[float, Field(gt=0, le=1)] = Field(
        0.25, description="Worst fraction of episodes averaged by aggregate 'cvar' [-]."
    )
    common_conditions: bool | None = Field(
        None,
        description=(
            "Every design of an iteration (and the standard leg, in each generation) meets the "
            "same episode seeds, so comparisons are paired; null = on when conditions vary."
        ),
    )
    backend: Literal["serial", "process", "ray"] = Field(
        "serial", description="Where evaluations run."
    )
    workers: Annotated[int, Field(ge=1, le=4096)] | None = Field(
        None, description="Parallel workers (process/ray); null = number of CPUs."
    )
    address: str | None = Field(
        None, description="Ray cluster address ('auto', 'ray://host:port'); ray backend only."
    )
    min_progress: Annotated[float, Field(ge=0, le=100)] = Field(
        0.05,
        description=(
            "Distance along the path an episode must cover to count [m]; a robot that does not "
            "walk (tips off the floor, stuck) is a failed evaluation, never a good score."
        ),
    )

    @model_validator(mode="after")
    def _address_needs_ray(self) -> EvaluationSpec:
        if self.address is not None and self.backend != "ray":
            raise ValueError(f"address is only used by backend 'ray', not {self.backend!r}")
        return self


class ValidationSpec(SpecModel):
    """Held-out validation at the end of a run: the best designs on fresh condition draws."""

    episodes: Annotated[int, Field(ge=0, le=10_000)] = Field(
        32,
        description=(
            "Held-out episodes per validated design, from a seed stream disjoint from the "
            "search's; 0 = no validation. When no condition varies one episode is run."
        ),
    )
    top_k: Annotated[int, Field(ge=1, le=1000)] = Field(
        5, description="Distinct best designs of the search validated beside the standard leg."
    )
    racing: bool = Field(
        False,
        description=(
            "Validate in rounds of paired episodes and stop a design once its comparisons "
            "with the standard leg and the best are decided (a group-sequential test); never "
            "more than `episodes`. Off: every design gets all `episodes` (docs/method.md)."
        ),
    )


class OutputSpec(SpecModel):
    """Where the run is stored."""

    runs_dir: str = Field("runs", min_length=1, description="Directory that holds run dirs.")
    checkpoint_every: Annotated[int, Field(ge=1, le=100_000)] = Field(
        1, description="Write a checkpoint every N generations [-]."
    )
