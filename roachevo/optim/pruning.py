"""Pruning a batch on its paired episodes with Optuna's ``WilcoxonPruner`` (``tpe``, ``gp``).

With ``noise_handling: true`` the Optuna samplers are staged (``roachevo.optim.base``): after
each round of one episode, :func:`pruned` gets every running trial's episode values so far
(its intermediate values, step = episode index, as ``trial.report(value, step=e)`` records
them) and returns those that ``optuna.pruners.WilcoxonPruner`` prunes.

Against which best trial. The pruner compares a trial with ``study.best_trial`` by the
one-sided Wilcoxon signed-rank test (Wilcoxon 1945) of their differences on the steps both
reported, and prunes at ``p < p_threshold`` unless the trial's mean is not above the best's.
In the ask study the batch's trials are running, so its best trial would always be a complete
trial of an earlier iteration: one whose episode ``e`` met another seed than this
iteration's (under common random numbers each iteration has its own episodes), so the test
would not be paired, and the luckiest trial of the search so far (the issue's lucky episodes),
so designs as good as it would be pruned more often than ``p_threshold`` says. We therefore
ask the same pruner on a study of the batch's running trials alone, each complete with its
mean so far: the best trial is the batch's leader on the very episodes the others met, and
every test is paired, as the signed-rank test intends. The leader is never pruned (a trial
against itself has ``p = 1``), nor is any trial whose mean ties it.

Optuna's defaults: ``p_threshold = 0.1`` and ``n_startup_steps = 2``. The exact one-sided
p-value of ``n`` pairs is at least ``2^-n``, so the first prune can come after 4 episodes
(``p = 0.0625``), and only a spec with at least 5 episodes can save any (``roachevo.spec.run``
refuses fewer). The pruner repeats its test after every episode without a correction, so a
design as good as the leader is pruned more often than ``p_threshold`` (the pruner's own note).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

P_THRESHOLD = 0.1  # WilcoxonPruner's default
N_STARTUP_STEPS = 2  # WilcoxonPruner's default
FIRST_PRUNE = 4  # pairs before any p < P_THRESHOLD is possible: 2^-4 = 0.0625
MIN_EPISODES = FIRST_PRUNE + 1  # fewer: a prune could only come after the last episode


def pruned(episodes: Mapping[int, Sequence[float]]) -> set[int]:
    """The slots whose episode values (finite, the same episodes for every slot) the
    ``WilcoxonPruner`` finds worse than the batch leader's (module docstring)."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.ERROR)  # no "A new study created" lines
    state = optuna.trial.TrialState
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ExperimentalWarning of WilcoxonPruner
        pruner = optuna.pruners.WilcoxonPruner(
            p_threshold=P_THRESHOLD, n_startup_steps=N_STARTUP_STEPS
        )
        study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0), pruner=pruner)
    slots = sorted(episodes)
    study.add_trials(
        [
            optuna.trial.create_trial(
                state=state.COMPLETE,
                value=math.fsum(episodes[c]) / len(episodes[c]),
                intermediate_values={e: float(v) for e, v in enumerate(episodes[c])},
            )
            for c in slots
        ]
    )
    trials: list[Any] = study.get_trials(deepcopy=False)
    return {c for c, trial in zip(slots, trials, strict=True) if pruner.prune(study, trial)}
