"""Racing validation: the boundaries and the decision rule of a group-sequential race.

Contract. ``k`` candidates and the standard leg are scored on the same held-out episodes, in
rounds of ``max(4, N // 8)`` episodes; the race looks after the second round and after each
later one, the last look at ``N`` (:func:`looks`: 8, 12, ..., 32 for ``N = 32``; a
4-episode t statistic, on 3 degrees of freedom, is too noisy to stop on). Look ``j`` sees every
running design's first ``n_j`` episodes, so a design's episodes are always a prefix of the
stream and every pair is exact. :class:`Race` decides from those prefixes only which designs
keep running; nothing runs past ``N``. It is vectorised over independent races (the synthetic
error-rate test drives 1,000 at once) and reads numbers only (numpy and scipy).

Each look compares every running candidate ``i`` with the standard leg on the paired
differences ``d_e = J_i,e - J_standard,e`` (finite pairs): the paired t statistic on ``n - 1``
degrees of freedom (Student 1908), carried to the normal scale at the same two-sided p
(:func:`z_of_t`; normal boundaries used at their nominal significance levels, Jennison &
Turnbull 2000, *Group Sequential Methods with Applications to Clinical Trials*, ch. 11).

* **Efficacy** (``better`` / ``worse`` than the standard): only when ``|z_j|`` crosses the
  two-sided group-sequential boundary of look ``j`` at level ``alpha / k`` (Bonferroni over the
  family), from Lan & DeMets' (1983) alpha spending with the O'Brien-Fleming-type function
  ``alpha(t) = 2 - 2 Phi(z_{1 - alpha/2} / sqrt(t))`` at information fraction ``t = n_j / N``
  (:func:`boundary_table`, the recursion of Armitage, McPherson & Rowe 1969).
* **Futility** (``within noise`` decided): the conditional power of crossing the last boundary
  at ``N`` under the current estimate, ``CP = Phi((|t_j| / sqrt(t) - c_K) / sqrt(1 - t))``, is
  below :data:`FUTILITY` (:func:`conditional_power`). The boundaries ignore it (non-binding),
  so stopping for futility never adds a false ``better``; a design that keeps running (the
  best, the others' reference) is still tested at every later look.
* The verdicts are Holm's (1979) over the ``k`` **repeated p-values** (Jennison & Turnbull 2000,
  ch. 9): ``p_i`` is the smallest level at which the group-sequential test of ``i`` crossed at
  one of its looks (:func:`look_p`). Each is a valid p-value under any stopping rule, so Holm
  over them controls the family-wise error, a rejection using alpha recycled from another one
  (Maurer & Bretz 2013); a Bonferroni crossing in the race is always a Holm rejection at the end.
* **The best** is the running, not eliminated candidate with the fewest failed episodes, then
  the lowest mean. Every other running candidate is compared with it the same way (``d_e = J_i,e
  - J_best,e``), for elimination only: ``worse than the best`` when ``|z_j|`` crosses a
  Pocock-type boundary (``alpha ln(1 + (e - 1) t)``, Lan & DeMets 1983) at level ``alpha``,
  ``within noise of the best`` by the futility rule against that boundary's last value. It is a
  selection device, not a reported verdict.
* **Stopping**: a candidate other than the best stops once its comparisons with the standard
  and with the best are both decided; the best runs until its comparison with the standard is
  decided and no other candidate runs; the standard runs while any candidate does. At ``N``
  every comparison is decided.

A stopped design's mean difference is biased by the optional stopping; its interval is the
repeated confidence interval (Jennison & Turnbull 1989) at its last look
(:func:`repeated_interval`), wider than a fixed sample's. Fixed validation (every design all
``N`` episodes) is the default for that reason (docs/method.md, "Racing validation").
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.special import expit, logit, ndtr, ndtri, stdtr, stdtrit

from roachevo.paired import ALPHA, holm

MIN_ROUND = 4  # episodes per round at least
ROUNDS = 8  # rounds of N // ROUNDS episodes when N is large
FIRST = 2  # rounds before the first look
FUTILITY = 0.2  # stop for futility when the conditional power at N falls below this
GRID = 101  # Simpson points of the boundary recursion (odd)
SPAN = 9.0  # the recursion's range in standard deviations of B(t)
CAP = 40.0  # the largest boundary searched (a normal tail of 1e-350)
P_GRID = expit(np.linspace(logit(1e-10), logit(0.99), 101))  # levels of the repeated p table
STANDARD, BEST = "obrien-fleming", "pocock"
RULE = (
    "efficacy: |z| crosses Lan-DeMets O'Brien-Fleming-type boundaries at alpha/k; futility: "
    f"conditional power at N below {FUTILITY}; elimination: worse than the best across a "
    "Pocock-type boundary at alpha, or within noise of it by the futility rule; verdicts: "
    "Holm over the repeated p-values"
)
UNDECIDED, NOISE, BETTER, WORSE = 0, 1, 2, 3  # vs_standard codes (vs_best: NOISE or WORSE)


def round_size(n: int) -> int:
    """Episodes per round for ``n`` validation episodes: ``max(4, n // 8)``."""
    return max(MIN_ROUND, n // ROUNDS)


def looks(n: int) -> list[int]:
    """The episode counts at which a race looks: every round, and ``n``."""
    r = round_size(n)
    return [*range(FIRST * r, n, r), n] if n > 0 else []


def spending(name: str, t: float, alpha: float) -> float:
    """Lan & DeMets (1983) spending functions: the two-sided alpha spent by fraction ``t``."""
    if name == STANDARD:  # O'Brien-Fleming type: 2 - 2 Phi(z_{1-alpha/2} / sqrt(t))
        return float(2.0 * ndtr(ndtri(alpha / 2.0) / math.sqrt(t)))
    if name == BEST:  # Pocock type: alpha ln(1 + (e - 1) t)
        return alpha * math.log(1.0 + (math.e - 1.0) * t)
    raise ValueError(f"unknown spending function {name!r}")


def _simpson(half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Simpson nodes on ``[-half, half]`` (one row per entry of ``half``) and their weights."""
    x = np.linspace(-half, half, GRID, axis=-1)
    w = np.ones(GRID)
    w[1:-1:2], w[2:-1:2] = 4.0, 2.0
    return x, w * (x[:, 1:2] - x[:, :1]) / 3.0


def boundary_table(fractions: tuple[float, ...], alphas: np.ndarray, name: str) -> np.ndarray:
    """Two-sided critical values ``c_j`` of ``|Z_j|`` at the information ``fractions``
    (columns), one row per level in ``alphas``: under the null, P(first crossing at look j)
    is the spending increment ``alpha(t_j) - alpha(t_{j-1})`` (Lan & DeMets 1983), computed
    by the recursion of Armitage, McPherson & Rowe (1969) on ``B(t) = Z sqrt(t)``, Brownian
    under the null; the sub-density of not having crossed is integrated by Simpson's rule."""
    a = np.asarray(alphas, dtype=float)
    out = np.empty((a.size, len(fractions)))
    x, f = np.zeros((a.size, 1)), np.ones((a.size, 1))  # B(0) = 0, mass 1 on one node
    spent, previous = np.zeros(a.size), 0.0
    for j, t in enumerate(fractions):
        target = np.minimum([spending(name, t, v) for v in a], 1.0) - spent
        sd = math.sqrt(t - previous)
        c = _bisect(x, f, sd, math.sqrt(t), target)
        out[:, j], spent = c, spent + target
        y, w = _simpson(np.minimum(c, SPAN) * math.sqrt(t))
        kernel = np.exp(-0.5 * ((y[:, :, None] - x[:, None, :]) / sd) ** 2)
        f = np.einsum("ayx,ax->ay", kernel, f) * w / (sd * math.sqrt(2.0 * math.pi))
        x, previous = y, t  # f: the sub-density times the Simpson weight at each node
    return out


def _bisect(
    x: np.ndarray, f: np.ndarray, sd: float, root_t: float, target: np.ndarray
) -> np.ndarray:
    """The ``c`` (per row) at which the mass ``f`` at ``x`` crosses ``|B| >= c sqrt(t)`` with
    probability ``target`` after a N(0, sd^2) step (bisection on [0, CAP]; CAP when even CAP is
    crossed more often, inf when nothing is left to spend)."""
    lo, hi = np.zeros(target.size), np.full(target.size, CAP)
    for _ in range(48):
        mid = (lo + hi) / 2.0
        b = (mid * root_t)[:, None]
        exceed = (f * (ndtr((-b - x) / sd) + ndtr((x - b) / sd))).sum(axis=1)
        above = exceed > target
        lo, hi = np.where(above, mid, lo), np.where(above, hi, mid)
    return np.where(target <= 1e-300, np.inf, (lo + hi) / 2.0)


@lru_cache(maxsize=512)
def boundaries(fractions: tuple[float, ...], alpha: float, name: str) -> tuple[float, ...]:
    """:func:`boundary_table` at one level."""
    return tuple(float(c) for c in boundary_table(fractions, np.array([alpha]), name)[0])


@lru_cache(maxsize=64)
def _p_table(fractions: tuple[float, ...]) -> np.ndarray:
    """``c_j`` at every level of :data:`P_GRID` (rows) for the efficacy spending."""
    table = boundary_table(fractions, P_GRID, STANDARD)
    return np.minimum.accumulate(table, axis=0)  # non-increasing in the level, as it must be


def look_p(z: np.ndarray, look: int, fractions: tuple[float, ...]) -> np.ndarray:
    """The smallest level at which ``|z|`` crosses look ``look``'s efficacy boundary: the
    boundaries of :data:`P_GRID`'s levels interpolated linearly in the log-odds of the level
    (to 0.1 % of a level below 0.05); 1 below the largest level's boundary."""
    c = _p_table(fractions)[:, look]
    keep = np.isfinite(c)
    c, odds = c[keep][::-1], logit(P_GRID[keep])[::-1]  # c ascending
    p = expit(np.interp(np.abs(z), c, odds))
    return np.where(np.abs(z) < c[0], 1.0, p)


def z_of_t(t: np.ndarray, df: np.ndarray) -> np.ndarray:
    """The normal deviate with the same two-sided p as Student's ``t`` on ``df`` (signed)."""
    p = 2.0 * stdtr(df, -np.abs(t))
    return np.sign(t) * -ndtri(np.maximum(p, 1e-300) / 2.0)


def t_of_z(z: float, df: int) -> float:
    """Student's t on ``df`` with the same two-sided p as the normal deviate ``z``."""
    return float(stdtrit(df, ndtr(z))) if math.isfinite(z) else math.inf


def paired_z(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, ...]:
    """Over the last axis, the finite pairs of ``a - b``: ``(z, t, n)``, the paired t statistic
    ``t = mean / (s / sqrt(n))`` (Student 1908; 0 below 2 pairs, +-inf for equal non-zero
    differences) and its normal deviate ``z`` (:func:`z_of_t`)."""
    with np.errstate(invalid="ignore"):  # inf - inf (both failed): not a pair
        d = a - b
    ok = np.isfinite(d)
    n = ok.sum(axis=-1)
    dz = np.where(ok, d, 0.0)
    mean = dz.sum(axis=-1) / np.maximum(n, 1)
    ss = np.where(ok, (dz - mean[..., None]) ** 2, 0.0).sum(axis=-1)
    sd = np.sqrt(ss / np.maximum(n - 1, 1))
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(sd > 0, mean / (sd / np.sqrt(np.maximum(n, 1))), np.sign(mean) * np.inf)
    t = np.nan_to_num(t, nan=0.0, posinf=np.inf, neginf=-np.inf)
    t = np.where(n >= 2, t, 0.0)
    return z_of_t(t, np.maximum(n - 1, 1)), t, n


def conditional_power(t_stat: np.ndarray, t: float, c_last: float) -> np.ndarray:
    """P(|Z(1)| >= c_last | B(t)) under the current estimate of the drift, ``t_stat /
    sqrt(t)`` (the paired t statistic at information fraction ``t`` standing for ``Z(t)``):
    ``Phi((|t_stat| / sqrt(t) - c_last) / sqrt(1 - t))``, the far side's mass left out
    (Jennison & Turnbull 2000, ch. 10)."""
    return ndtr((np.abs(t_stat) / math.sqrt(t) - c_last) / math.sqrt(1.0 - t))


def repeated_interval(
    mean: float, sd: float, n: int, look: int, fractions: tuple[float, ...], alpha: float = ALPHA
) -> list[float] | None:
    """The ``1 - alpha`` repeated confidence interval of a mean paired difference at ``look``
    (Jennison & Turnbull 1989): ``mean +- t c_j s / sqrt(n)``, ``c_j`` the level-``alpha``
    efficacy boundary carried to ``n - 1`` degrees of freedom (:func:`t_of_z`)."""
    if n < 2:
        return None
    half = t_of_z(boundaries(fractions, alpha, STANDARD)[look], n - 1) * sd / math.sqrt(n)
    return [mean - half, mean + half]


class Race:
    """The state of ``races`` independent races of ``k`` candidates and the standard leg over
    ``n`` episodes; call :meth:`look` once per entry of :attr:`looks` (or until no design is
    :attr:`active`), then :meth:`verdicts`.

    Arrays are ``(races, k)``: ``active`` (still running), ``episodes`` (run so far),
    ``vs_standard`` and ``vs_best`` (the race's decisions: :data:`UNDECIDED`, :data:`NOISE`,
    :data:`BETTER`, :data:`WORSE`; ``vs_best`` stays undecided for the best), ``decided_at``
    (the look that decided ``vs_standard``), ``stopped_at`` (the look a design stopped at; -1
    while running), ``p`` (the repeated p-value against the standard), ``sign`` (of ``z``
    where it was reached) and ``tested`` (ever 2 pairs); ``best`` and ``standard_episodes``
    are ``(races,)``."""

    def __init__(self, k: int, n: int, races: int = 1, alpha: float = ALPHA):
        self.k, self.n, self.alpha = k, n, alpha
        self.looks = looks(n)
        self.fractions = tuple(m / n for m in self.looks)
        self.c_standard = np.array(boundaries(self.fractions, alpha / max(k, 1), STANDARD))
        self.c_best = np.array(boundaries(self.fractions, alpha, BEST))
        shape = (races, k)
        self.active = np.ones(shape, dtype=bool)
        self.vs_standard = np.zeros(shape, dtype=np.int8)
        self.vs_best = np.zeros(shape, dtype=np.int8)
        self.episodes = np.zeros(shape, dtype=int)
        self.decided_at, self.stopped_at = np.full(shape, -1), np.full(shape, -1)
        self.p, self.sign = np.ones(shape), np.zeros(shape)
        self.tested = np.zeros(shape, dtype=bool)
        self.best = np.zeros(races, dtype=int)
        self.standard_episodes = np.zeros(races, dtype=int)
        self.done = 0  # looks taken

    def withdraw(self, mask: np.ndarray) -> None:
        """Take the ``mask`` designs out before any look (they cannot be simulated): never
        tested, never the best."""
        self.active &= ~mask
        self.stopped_at[mask] = 0
        self.vs_best[mask] = NOISE

    def look(self, objectives: np.ndarray) -> None:
        """Decide on the first ``n_j`` episodes: ``objectives`` is ``(races, k + 1, n_j)``,
        the candidates then the standard leg (``inf``: a failed episode); entries of designs
        that have stopped are never read."""
        j = self.done
        last = j == len(self.looks) - 1
        run = self.active.copy()
        self.episodes[run] = self.looks[j]
        self.standard_episodes[run.any(axis=1)] = self.looks[j]
        self._versus_standard(objectives, j, run, last)
        self._choose_best(objectives, run)
        self._versus_best(objectives, j, run, last)
        self._stop(j, run, last)
        self.done += 1

    def _versus_standard(self, obj: np.ndarray, j: int, run: np.ndarray, last: bool) -> None:
        z, t_stat, n = paired_z(obj[:, : self.k], obj[:, self.k :])
        testable = run & (n >= 2)
        p = look_p(z, j, self.fractions)  # the repeated p-value so far: its smallest level
        lower = testable & (p < self.p)
        self.p[lower], self.sign[lower] = p[lower], np.sign(z[lower])
        self.tested |= testable
        before = self.vs_standard.copy()
        decided = (before == BETTER) | (before == WORSE)
        cross = testable & ~decided & (np.abs(z) >= self.c_standard[j])  # Lan & DeMets 1983
        self.vs_standard[cross] = np.where(z < 0, BETTER, WORSE)[cross]
        undecided = run & (self.vs_standard == UNDECIDED)
        if last:
            self.vs_standard[undecided] = NOISE
        else:
            cp = conditional_power(t_stat, self.fractions[j], self.c_standard[-1])
            self.vs_standard[undecided & testable & (cp < FUTILITY)] = NOISE
        self.decided_at[self.vs_standard != before] = j

    def _choose_best(self, obj: np.ndarray, run: np.ndarray) -> None:
        values = obj[:, : self.k]
        ok = np.isfinite(values)
        failures = (~ok).sum(axis=-1)
        mean = np.where(ok, values, 0.0).sum(axis=-1) / np.maximum(ok.sum(axis=-1), 1)
        mean = np.where(ok.any(axis=-1), mean, np.finfo(float).max)
        contender = run & (self.vs_best == UNDECIDED)
        fewest = np.where(contender, failures, np.iinfo(int).max).min(axis=1, keepdims=True)
        key = np.where(contender & (failures == fewest), mean, np.inf)
        races = contender.any(axis=1)
        self.best[races] = np.argmin(key, axis=1)[races]

    def _versus_best(self, obj: np.ndarray, j: int, run: np.ndarray, last: bool) -> None:
        reference = obj[np.arange(obj.shape[0]), self.best][:, None, :]
        z, t_stat, n = paired_z(obj[:, : self.k], reference)
        others = run & (self.vs_best == UNDECIDED) & self._not_best()
        testable = others & (n >= 2)
        self.vs_best[testable & (np.abs(z) >= self.c_best[j])] = WORSE  # Pocock type
        if last:
            self.vs_best[others & (self.vs_best == UNDECIDED)] = NOISE
            return
        cp = conditional_power(t_stat, self.fractions[j], self.c_best[-1])
        self.vs_best[testable & (self.vs_best == UNDECIDED) & (cp < FUTILITY)] = NOISE

    def _not_best(self) -> np.ndarray:
        return np.arange(self.k)[None, :] != self.best[:, None]

    def _stop(self, j: int, run: np.ndarray, last: bool) -> None:
        not_best = self._not_best()
        stop = run & not_best & (self.vs_standard > 0) & (self.vs_best > 0)
        if last:
            stop = run
        else:
            others = (run & ~stop & not_best).any(axis=1, keepdims=True)
            stop |= run & ~not_best & (self.vs_standard > 0) & ~others
        self.active &= ~stop
        self.stopped_at[stop] = j

    def verdicts(self) -> tuple[np.ndarray, np.ndarray]:
        """Holm's (1979) adjustment of each race's repeated p-values over its tested
        candidates (NaN: not tested) and the verdict codes from it (:data:`UNDECIDED`: not
        tested); a rejection's direction is the sign of ``z`` where its p was reached."""
        adjusted = np.full(self.p.shape, np.nan)
        for r in range(self.p.shape[0]):
            raw = [float(p) if t else None for p, t in zip(self.p[r], self.tested[r], strict=True)]
            adjusted[r] = [np.nan if a is None else a for a in holm(raw)]
        rejected = adjusted < self.alpha
        codes = np.where(rejected, np.where(self.sign < 0, BETTER, WORSE), NOISE)
        return adjusted, np.where(self.tested, codes, UNDECIDED).astype(np.int8)

    @property
    def spent(self) -> np.ndarray:
        """Episodes run per race, the standard leg's included."""
        return self.episodes.sum(axis=1) + self.standard_episodes
