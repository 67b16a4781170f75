"""Confidence intervals and the paired comparison of two teams, on ``scipy.stats``.

Every team in a table plays the same evaluation episodes (seeds ``SEED .. SEED + K - 1``), and a trained algorithm
plays them once per training seed. So the outcomes form a (seeds, episodes) matrix whose columns are shared by all
teams: episodes are paired across teams, and one training seed's episodes are not independent of another's (they
are the same games). The functions here take that layout:

- :func:`wilson_interval`: a proportion's interval over independent episodes (one seed);
- :func:`t_interval`: a mean's Student t interval, e.g. over the per-seed success rates (the seed-level interval);
- :func:`crossed_bootstrap_rate` and :func:`paired_bootstrap_diff`: a rate, and the difference in success rate to a
  reference team, resampling episodes (jointly for both teams and all seeds) and the seeds, independently;
- :func:`rate_interval` and :func:`diff_interval`: a row's primary interval, never narrower than its episodes support:
  Wilson for one seed; for several, the wider of the crossed bootstrap and Student t over the seeds (seeds that play
  alike give a t interval of zero width, the bootstrap still counts the episodes' own sampling error);
- :func:`mcnemar_exact`: McNemar's exact test on the discordant (team, reference) pairs of one seed each;
  :func:`mcnemar_per_seed` runs it per pair of seeds, never on concatenated copies of one episode.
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


def _crossed_bootstrap(sides: dict[str, tuple[float, np.ndarray]], n_resamples: int, confidence: float, seed: int,
                       method: str, batch: int | None) -> tuple[float, float]:
    """Percentile (or ``method``) interval of sum over sides of sign * mean over the drawn cells of its matrix; the
    episode indices are one draw shared by every side, each side's seeds its own draw (Owen 2007's crossed bootstrap).
    ``sides``: name -> (sign, (seeds, episodes) matrix), all with the same episodes."""
    n_eps = next(iter(sides.values()))[1].shape[1]
    if n_eps < 2:
        raise ValueError(f"the bootstrap needs at least 2 episodes, got {n_eps}")
    sizes = {"episodes": n_eps} | {k: m.shape[0] for k, (_, m) in sides.items()}
    resampled = [k for k, n in sizes.items() if n >= 2]  # a factor with one level has nothing to resample

    def statistic(*idx, axis=-1):
        draw = dict(zip(resampled, (np.asarray(i).astype(np.intp) for i in idx)))
        ep = draw["episodes"]
        batch_shape = ep.shape[:-1]
        out = np.zeros(batch_shape)
        for key, (sign, m) in sides.items():
            s = draw.get(key, np.zeros(batch_shape + (1,), dtype=np.intp))
            out += sign * m[s[..., :, None], ep[..., None, :]].mean(axis=(-2, -1))
        return out

    data = tuple(np.arange(sizes[k]) for k in resampled)
    res = stats.bootstrap(data, statistic, n_resamples=n_resamples, batch=batch, vectorized=True, paired=False,
                          confidence_level=confidence, method=method, rng=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def crossed_bootstrap_rate(outcomes, n_resamples: int = 9999, confidence: float = 0.95, seed: int = 0,
                           method: str = "percentile", batch: int | None = 1000) -> tuple[float, float]:
    """Bootstrap interval ``(low, high)`` of a success rate from a (seeds, episodes) 0/1 matrix: episodes and seeds
    drawn independently, with replacement (the crossed bootstrap of :func:`paired_bootstrap_diff`, one side). With
    seeds that play alike it is about as wide as one seed's episodes allow; with seeds that differ it also spreads
    over them (with 3 seeds, from only 10 distinct seed draws)."""
    return _crossed_bootstrap({"team": (1.0, _as_matrix(outcomes, "outcomes"))}, n_resamples, confidence, seed,
                              method, batch)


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
    return _crossed_bootstrap({"team": (1.0, t), "reference": (-1.0, r)}, n_resamples, confidence, seed, method, batch)


def matched_seeds_diff(team, reference, confidence: float = 0.95, seed: int = 0,
                       n_resamples: int = 9999) -> tuple[float, float, str]:
    """The interval ``(low, high, method)`` of ``mean(team) - mean(reference)`` where row k of both matrices is the
    same training seed (common random numbers: e.g. one run played two ways, or two settings that train the same
    live policy), so that the seeds are paired as the episodes are: the wider of the crossed bootstrap of the
    (seeds, episodes) matrix of differences (a drawn seed is drawn for both sides; ``"matched_bootstrap"``) and
    Student t over the seeds' own differences (``"matched_t_seeds"``, with two or more seeds).

    Not for learners whose seeds are independent (that is :func:`paired_bootstrap_diff`): pairing seeds that do not
    share their randomness narrows nothing honestly."""
    t, r = _paired(team, reference)
    if t.shape[0] != r.shape[0]:
        raise ValueError(f"matched seeds need as many seeds a side, got {t.shape[0]} and {r.shape[0]}")
    d = t - r
    boot = _crossed_bootstrap({"diff": (1.0, d)}, n_resamples, confidence, seed, "percentile", 1000)
    if d.shape[0] < 2:
        return (*boot, "matched_bootstrap")
    t_iv = t_interval(d.mean(axis=1), confidence)
    return (*t_iv, "matched_t_seeds") if _wider(t_iv, boot) else (*boot, "matched_bootstrap")


def _wider(a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Whether interval ``a`` is wider than ``b`` (a NaN interval is never the wider)."""
    return not math.isnan(a[0]) and (math.isnan(b[0]) or a[1] - a[0] > b[1] - b[0])


def rate_interval(outcomes, confidence: float = 0.95, seed: int = 0,
                  n_resamples: int = 9999) -> tuple[float, float, str]:
    """A row's primary interval ``(low, high, method)`` of its success rate, from a (seeds, episodes) 0/1 matrix
    whose columns are the same episodes for every seed: one seed, ``"wilson"`` over its episodes; several, the wider
    of ``"t_seeds"`` (Student t over the seeds' rates, clipped to [0, 1]) and ``"crossed_bootstrap"``
    (:func:`crossed_bootstrap_rate`), so that seeds that play alike never give a zero-width interval."""
    m = _as_matrix(outcomes, "outcomes")
    if m.shape[0] == 1:
        return (*wilson_interval(int(m.sum()), m.shape[1], confidence), "wilson")
    low, high = t_interval(m.mean(axis=1), confidence)
    t_iv = (max(0.0, low), min(1.0, high))
    boot = crossed_bootstrap_rate(m, n_resamples, confidence, seed) if m.shape[1] >= 2 else (math.nan, math.nan)
    return (*boot, "crossed_bootstrap") if _wider(boot, t_iv) else (*t_iv, "t_seeds")


def diff_interval(team, reference, confidence: float = 0.95, seed: int = 0,
                  n_resamples: int = 9999) -> tuple[float, float, str]:
    """The primary interval ``(low, high, method)`` of ``mean(team) - mean(reference)`` on the same episodes:
    the crossed bootstrap (:func:`paired_bootstrap_diff`, ``"crossed_bootstrap"``), or, where the team has several
    seeds and that is wider, Student t over the seeds' own differences to the reference's mean (``"t_seeds"``)."""
    t, r = _paired(team, reference)
    boot = (paired_bootstrap_diff(t, r, n_resamples, confidence, seed) if t.shape[1] >= 2
            else (math.nan, math.nan))
    if t.shape[0] < 2:
        return (*boot, "bootstrap" if r.shape[0] < 2 else "crossed_bootstrap")
    t_iv = t_interval(t.mean(axis=1) - r.mean(), confidence)
    return (*t_iv, "t_seeds") if _wider(t_iv, boot) else (*boot, "crossed_bootstrap")


def mcnemar_exact(team, reference) -> float:
    """Two-sided exact McNemar p-value of one seed of ``team`` against one seed of ``reference`` (outcome vectors over
    the same episodes, 1 success, 0 not, or matrices of one row): a binomial test at 1/2 of the discordant pairs, b
    (team succeeds, reference fails) out of b + c (either one alone succeeds); 1 when no pair is discordant.

    Several seeds are refused: the copies of one episode played by several seeds are not independent pairs, so
    pooling them would make the p-value as small as the number of copies allows. Use :func:`mcnemar_per_seed`.
    """
    t, r = _paired(team, reference)
    if t.shape[0] != 1 or r.shape[0] != 1:
        raise ValueError(f"McNemar's test takes one seed a side, got {t.shape[0]} and {r.shape[0]}: pairs of one "
                         "episode's copies are not independent; use mcnemar_per_seed")
    b = int(((t[0] == 1) & (r[0] == 0)).sum())
    c = int(((t[0] == 0) & (r[0] == 1)).sum())
    if b + c == 0:
        return 1.0
    return float(stats.binomtest(b, b + c, 0.5).pvalue)


def mcnemar_per_seed(team, reference) -> list[float]:
    """:func:`mcnemar_exact` for every (team seed, reference seed) pair, team seed by team seed: each p-value is on
    independent episodes. A table reports the one p-value (one seed each) or their median."""
    t, r = _paired(team, reference)
    return [mcnemar_exact(ti, ri) for ti in t for ri in r]
