"""Confidence intervals and the paired comparison of two teams, on ``scipy.stats``.

Every team in a table plays the same evaluation episodes (seeds ``SEED .. SEED + K - 1``), and a trained algorithm
plays them once per training seed. So the outcomes form a (seeds, episodes) matrix whose columns are shared by all
teams: episodes are paired across teams, and one training seed's episodes are not independent of another's (they
are the same games). The functions here take that layout:

- :func:`wilson_interval`: a proportion's interval over independent episodes (one seed);
- :func:`t_interval`: a mean's Student t interval, e.g. over the per-seed success rates (the seed-level interval);
- :func:`paired_bootstrap_diff`: the difference in success rate to a reference team, resampling episodes jointly
  for both teams and all seeds, and resampling the seeds too;
- :func:`mcnemar_exact`: McNemar's exact test on the discordant (team, reference) pairs of each episode.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval ``(low, high)`` of a proportion ``successes / n`` (asymmetric, never of zero
    width, unlike the Wald interval); ``(nan, nan)`` for ``n = 0``."""
    if n == 0:
        return math.nan, math.nan
    ci = stats.binomtest(int(successes), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def t_halfwidth(values, confidence: float = 0.95) -> float:
    """Half-width of the Student t interval of the mean of ``values``; NaN for fewer than 2 values, 0 when they are
    all equal."""
    v = np.asarray(values, dtype=float)
    if len(v) < 2:
        return math.nan
    q = float(stats.t.ppf(0.5 + confidence / 2.0, df=len(v) - 1))
    return q * float(v.std(ddof=1)) / math.sqrt(len(v))


def t_interval(values, confidence: float = 0.95) -> tuple[float, float]:
    """The Student t interval ``(low, high)`` of the mean of ``values`` (symmetric about the mean);
    ``(nan, nan)`` for fewer than 2 values."""
    v = np.asarray(values, dtype=float)
    h = t_halfwidth(v, confidence)
    if math.isnan(h):
        return math.nan, math.nan
    m = float(v.mean())
    return m - h, m + h


def _as_matrix(outcomes, what: str) -> np.ndarray:
    m = np.asarray(outcomes, dtype=float)
    if m.ndim == 1:
        m = m[None, :]
    if m.ndim != 2 or m.shape[0] < 1 or m.shape[1] < 1:
        raise ValueError(f"{what}: expected outcomes of shape (seeds, episodes) or (episodes,), got {m.shape}")
    return m


def _paired(team, reference) -> tuple[np.ndarray, np.ndarray]:
    t, r = _as_matrix(team, "team"), _as_matrix(reference, "reference")
    if t.shape[1] != r.shape[1]:
        raise ValueError(f"team and reference must play the same episodes: {t.shape[1]} vs {r.shape[1]} episodes")
    return t, r


def paired_bootstrap_diff(team, reference, n_resamples: int = 9999, confidence: float = 0.95, seed: int = 0,
                          method: str = "percentile", batch: int | None = 1000) -> tuple[float, float]:
    """Bootstrap interval ``(low, high)`` of ``mean(team) - mean(reference)``, the difference in success rate.

    ``team`` is a (team seeds, episodes) matrix of outcomes (1 success, 0 not), ``reference`` a (reference seeds,
    episodes) one; column k of both is the same evaluation episode (a 1-D array is one seed). Each bootstrap sample
    draws, with replacement and independently of each other, the episode indices (one draw, used for both teams and
    every seed: the pairing is kept), the team's training seeds and the reference's training seeds, and takes the
    difference of the two means over the drawn cells. This is the crossed two-way ("pigeonhole") bootstrap of Owen
    (2007) over the episode and seed factors; it is mildly conservative, and with a few seeds the seed factor's
    spread is estimated from very few values (with 3 seeds, only 10 distinct draws), so read it beside the
    seed-level t interval. A factor with one level (a non-learned team's single seed) is not resampled, and with one
    seed on both sides this is the plain paired bootstrap over episodes.

    It runs :func:`scipy.stats.bootstrap` on the index arrays with ``paired=False`` (independent draws per factor).
    ``method`` defaults to ``"percentile"``: BCa's acceleration comes from a jackknife, unreliable over 3 seeds and
    undefined when every draw gives the same difference (e.g. two identical teams), where the percentile interval
    is simply that difference.

    :param n_resamples: bootstrap samples
    :param confidence: the interval's coverage, e.g. 0.95
    :param seed: seed of the resampling generator (the interval is reproducible)
    :param method: ``"percentile"``, ``"basic"`` or ``"BCa"`` (see :func:`scipy.stats.bootstrap`)
    :param batch: bootstrap samples computed at once (bounds memory: ``batch * seeds * episodes`` floats)
    """
    t, r = _paired(team, reference)
    n_eps = t.shape[1]
    if n_eps < 2:
        raise ValueError(f"the paired bootstrap needs at least 2 episodes, got {n_eps}")
    sizes = {"episodes": n_eps, "team": t.shape[0], "reference": r.shape[0]}
    resampled = [k for k, n in sizes.items() if n >= 2]  # a factor with one level has nothing to resample

    def statistic(*idx, axis=-1):
        draw = dict(zip(resampled, (np.asarray(i).astype(np.intp) for i in idx)))
        ep = draw["episodes"]
        batch_shape = ep.shape[:-1]
        out = np.zeros(batch_shape)
        for sign, m, key in ((1.0, t, "team"), (-1.0, r, "reference")):
            s = draw.get(key, np.zeros(batch_shape + (1,), dtype=np.intp))
            out += sign * m[s[..., :, None], ep[..., None, :]].mean(axis=(-2, -1))
        return out

    data = tuple(np.arange(sizes[k]) for k in resampled)
    res = stats.bootstrap(data, statistic, n_resamples=n_resamples, batch=batch, vectorized=True, paired=False,
                          confidence_level=confidence, method=method, rng=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def mcnemar_exact(team, reference) -> float:
    """Two-sided exact McNemar p-value of ``team`` against ``reference`` (outcome matrices as in
    :func:`paired_bootstrap_diff`): a binomial test at 1/2 of the discordant pairs, b (team succeeds, reference
    fails) out of b + c (either one alone succeeds); 1 when no pair is discordant.

    The pairs are pooled over seeds: every team seed's episode k is paired with every reference seed's episode k
    (with a one-seed reference, each seed's episode k with the reference's episode k). Pooled pairs of one episode
    are not independent, so with several seeds the p-value is optimistic; the bootstrap interval accounts for that,
    this test does not.
    """
    t, r = _paired(team, reference)
    wins_t, wins_r = t.sum(axis=0), r.sum(axis=0)  # successes per episode over each side's seeds
    b = int(round(float((wins_t * (r.shape[0] - wins_r)).sum())))
    c = int(round(float(((t.shape[0] - wins_t) * wins_r).sum())))
    if b + c == 0:
        return 1.0
    return float(stats.binomtest(b, b + c, 0.5).pvalue)
