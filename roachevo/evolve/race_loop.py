"""Racing validation through a backend: rounds of held-out episodes, and the race's record.

:func:`race` scores the candidates and the standard leg round by round at the looks of
``roachevo.evolve.racing`` (``backend.evaluate``, only the designs still running, each on the
next slice of the same validation seeds, so a design's episodes are always a prefix of the
stream and its pairs with the standard leg are exact); :class:`~roachevo.evolve.racing.Race`
decides after each round who runs on. A design the constraints reject (no episode simulated)
leaves the race at once, untested. :func:`race_record` writes the race into the entries of
``validation.json`` (``roachevo.evolve.validation``): per design ``episodes`` and ``stopped``
(look and reason), the comparison with the standard leg from the race (repeated p-value, its
Holm adjustment, repeated confidence interval, verdict), and the ``racing`` section.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from roachevo.backends.base import Backend
from roachevo.design.record import Design
from roachevo.evolve import racing
from roachevo.evolve.racing import BETTER, NOISE, WORSE, Race
from roachevo.sim.episode import EpisodeResult
from roachevo.sim.evaluate import Evaluation, combine
from roachevo.spec.model import Spec
from roachevo.stats import paired_difference

RACED = ", on the race's repeated p-values"
VERDICTS = {NOISE: "within noise", BETTER: "better", WORSE: "worse"}
CI = "95 % repeated confidence interval at the design's last look (Jennison & Turnbull 1989)"
P = "repeated p-value: the smallest level whose boundary the design crossed (ch. 9)"


def race(
    spec: Spec, backend: Backend, designs: Sequence[Design], seeds: Sequence[int]
) -> tuple[list[Evaluation], Race]:
    """Race ``designs`` (the candidates, then the standard leg) on ``seeds`` in rounds; each
    design's evaluation covers the episodes it ran (a prefix of ``seeds``)."""
    k = len(designs) - 1
    state = Race(k, len(seeds))
    first: list[Evaluation | None] = [None] * len(designs)
    episodes: list[list[EpisodeResult]] = [[] for _ in designs]
    start = 0
    for n in state.looks:
        running = [i for i in range(k) if state.active[0, i]] + [k]
        got = backend.evaluate([designs[i] for i in running], [list(seeds[start:n])] * len(running))
        for i, result in zip(running, got, strict=True):
            first[i] = first[i] or result
            episodes[i].extend(result.episodes)
        if start == 0:
            state.withdraw(np.array([[not episodes[i] for i in range(k)]]))
        state.look(_objectives(episodes, n))
        start = n
        if not state.active.any():
            break
    results = [
        combine(spec, f.design, f.feasibility, e, seeds[: len(e)]) if e else f
        for f, e in zip(first, episodes, strict=True)
        if f is not None
    ]
    return results, state


def _objectives(episodes: Sequence[Sequence[EpisodeResult]], n: int) -> np.ndarray:
    """``(1, designs, n)``: each design's episode objectives so far, NaN where it stopped."""
    out = np.full((1, len(episodes), n), np.nan)
    for i, mine in enumerate(episodes):
        out[0, i, : len(mine)] = [e.objective for e in mine]
    return out


def _values(entry: dict[str, Any]) -> list[float]:
    return [math.inf if v is None else float(v) for v in entry["episode_objectives"]]


def race_record(
    state: Race, entries: list[dict[str, Any]], family: Callable[[int], str]
) -> dict[str, Any]:
    """Fill each design entry (candidates, then the standard leg) with its race; return the
    ``racing`` section and the validated ``best`` (the race's best, None if it has no mean).
    ``family(m)`` words the family of the ``m`` tested comparisons."""
    adjusted, codes = state.verdicts()
    caption = family(int(state.tested[0].sum())) + RACED
    reference = _values(entries[-1])
    for i, entry in enumerate(entries[:-1]):
        mine = _values(entry)
        vs = paired_difference(mine, reference[: len(mine)]) if mine else None
        if vs is not None and state.tested[0, i]:
            _from_race(vs, state, i, mine, reference, float(adjusted[0, i]), int(codes[0, i]))
            vs["family"] = caption
        elif vs is not None:
            vs["verdict"], vs["p"], vs["ci"] = "not tested", None, None
        entry["vs_standard"] = vs
        entry["episodes"] = len(mine)
        entry["stopped"] = {"look": int(state.stopped_at[0, i]) + 1, "reason": _reason(state, i)}
    entries[-1]["vs_standard"] = None
    entries[-1]["episodes"] = len(reference)
    entries[-1]["stopped"] = {"look": state.done, "reason": "ran while any candidate ran"}
    best = int(state.best[0])
    usable = entries[best]["objective"] is not None and state.episodes[0, best] > 0
    return {"racing": _section(state), "best": best if usable else None}


def _from_race(
    vs: dict[str, Any],
    state: Race,
    i: int,
    mine: list[float],
    reference: list[float],
    adjusted: float,
    code: int,
) -> None:
    """The comparison's interval, p and verdict from the race instead of a fixed sample's."""
    d = np.array([a - b for a, b in zip(mine, reference, strict=False)], dtype=float)
    d = d[np.isfinite(d)]
    sd = float(d.std(ddof=1)) if d.size > 1 else 0.0
    look = int(state.stopped_at[0, i])
    vs["ci"] = racing.repeated_interval(float(d.mean()), sd, int(d.size), look, state.fractions)
    vs["p"], vs["p_adjusted"] = float(state.p[0, i]), adjusted
    vs["verdict"] = VERDICTS[code]


def _reason(state: Race, i: int) -> str:
    """Why design ``i`` stopped where it did, in words."""
    if state.episodes[0, i] == 0:
        return "not simulated (rejected by the constraints)"
    at = int(state.decided_at[0, i])
    n = state.looks[at]
    code = int(state.vs_standard[0, i])
    words = {NOISE: "within noise of", BETTER: "better than", WORSE: "worse than"}[code]
    futile = code == NOISE and at < len(state.looks) - 1
    how = f" (conditional power < {racing.FUTILITY})" if futile else ""
    versus = f"{words} the standard leg at {n} episodes{how}"
    if i == int(state.best[0]):
        return f"{versus}; the best"
    best = "worse than" if state.vs_best[0, i] == WORSE else "within noise of"
    return f"{versus}; {best} the best"


def _section(state: Race) -> dict[str, Any]:
    """The ``racing`` section of validation.json: looks, round, boundaries, alpha, rule."""
    return {
        "round": racing.round_size(state.n),
        "looks": list(state.looks),
        "looks_taken": state.done,
        "alpha": state.alpha,
        "futility": racing.FUTILITY,
        "boundaries": {
            "vs_standard": [float(c) for c in state.c_standard],
            "vs_best": [float(c) for c in state.c_best],
        },
        "spending": {
            "vs_standard": f"Lan-DeMets O'Brien-Fleming type at alpha / {state.k}",
            "vs_best": "Lan-DeMets Pocock type at alpha",
        },
        "rule": racing.RULE,
        "p": P,
        "ci": CI,
    }
