"""The intervals and the paired comparison against cases computed independently of the code under test."""

from __future__ import annotations

import math
from statistics import NormalDist

import numpy as np
import pytest

from uavsearch.evaluation.stats import (diff_interval, mcnemar_exact, mcnemar_per_seed, paired_bootstrap_diff, rate_interval,
                                        t_halfwidth, t_interval, wilson_interval)

Z = NormalDist().inv_cdf(0.975)  # the standard library's normal quantile, not scipy's


def _wilson_closed_form(k: int, n: int) -> tuple[float, float]:
    p = k / n
    centre = (p + Z * Z / (2 * n)) / (1 + Z * Z / n)
    spread = Z * math.sqrt(p * (1 - p) / n + Z * Z / (4 * n * n)) / (1 + Z * Z / n)
    return centre - spread, centre + spread


@pytest.mark.parametrize("k, n", [(50, 100), (0, 20), (20, 20), (137, 200), (3, 7)])
def test_wilson_interval_is_the_closed_form(k, n):
    assert wilson_interval(k, n) == pytest.approx(_wilson_closed_form(k, n), abs=1e-9)


def test_wilson_interval_is_asymmetric_near_the_edges():
    low, high = wilson_interval(1, 20)
    assert 0.0 < low < 0.05 < high
    assert high - 0.05 > 0.05 - low  # more room above the estimate than below
    assert wilson_interval(0, 20)[0] == pytest.approx(0.0, abs=1e-12) and wilson_interval(0, 20)[1] > 0.0
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_t_interval_matches_the_table_quantile():
    v = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    half = 2.776445 * math.sqrt(2.5) / math.sqrt(5)  # t_{0.975, 4} from a printed table; sd = sqrt(2.5)
    assert t_halfwidth(v) == pytest.approx(half, rel=1e-5)
    assert t_interval(v) == pytest.approx((3.0 - half, 3.0 + half), rel=1e-5)
    # three seeds: t_{0.975, 2} = 4.302653
    assert t_halfwidth([0.61, 0.39, 0.51]) == pytest.approx(4.302653 * np.std([0.61, 0.39, 0.51], ddof=1)
                                                            / math.sqrt(3), rel=1e-5)
    assert t_interval([0.4, 0.4, 0.4]) == pytest.approx((0.4, 0.4), abs=1e-12)
    assert math.isnan(t_halfwidth([1.0])) and all(math.isnan(x) for x in t_interval([1.0]))


def test_mcnemar_is_the_exact_binomial_on_the_discordant_pairs():
    # 10 episodes both succeed, 8 only the team, 2 only the reference, 5 neither
    team = np.array([1] * 10 + [1] * 8 + [0] * 2 + [0] * 5)
    ref = np.array([1] * 10 + [0] * 8 + [1] * 2 + [0] * 5)
    # two-sided: 2 * P(X <= 2), X ~ Bin(10, 1/2) = 2 * (1 + 10 + 45) / 1024
    assert mcnemar_exact(team, ref) == pytest.approx(2 * 56 / 1024, rel=1e-12)
    assert mcnemar_exact(ref, team) == pytest.approx(2 * 56 / 1024, rel=1e-12)  # symmetric
    assert mcnemar_exact(team, team) == 1.0  # no discordant pair
    assert mcnemar_exact([[1, 1, 0]], [0, 1, 0]) == pytest.approx(1.0)  # one row is one seed: b = 1, c = 0


def test_mcnemar_is_never_run_on_concatenated_copies():
    """Three seeds that play alike are one outcome vector, not three times the evidence: the test refuses several
    seeds, and per seed each pair gives the one seed's p (pooling them gave p**3-like figures)."""
    rng = np.random.default_rng(3)
    team, ref = _correlated_pair(rng, 200, 0.75, 0.65)
    one = mcnemar_exact(team, ref)
    with pytest.raises(ValueError, match="one seed a side"):
        mcnemar_exact(np.tile(team, (3, 1)), ref)
    assert mcnemar_per_seed(np.tile(team, (3, 1)), ref) == pytest.approx([one] * 3)
    # each (team seed, reference seed) pair, team seed by team seed
    assert mcnemar_per_seed([[1, 1, 0], [0, 0, 0]], [[0, 1, 0], [1, 1, 1]]) == pytest.approx(
        [mcnemar_exact([1, 1, 0], [0, 1, 0]), mcnemar_exact([1, 1, 0], [1, 1, 1]),
         mcnemar_exact([0, 0, 0], [0, 1, 0]), mcnemar_exact([0, 0, 0], [1, 1, 1])])


def test_identical_seeds_keep_the_width_the_episodes_support():
    """Three seeds that play the same 200 episodes alike: Student t over their rates has zero width; the primary
    interval is the crossed bootstrap's, about as wide as one seed's Wilson interval."""
    rng = np.random.default_rng(4)
    one = (rng.random(200) < 0.7).astype(float)
    three = np.tile(one, (3, 1))
    assert t_interval(three.mean(axis=1)) == pytest.approx((one.mean(), one.mean()))  # zero width
    low, high, method = rate_interval(three)
    assert method == "crossed_bootstrap"
    w_low, w_high = wilson_interval(int(one.sum()), 200)
    assert low < one.mean() < high and 0.8 * (w_high - w_low) < high - low < 1.2 * (w_high - w_low)
    assert rate_interval(one) == pytest.approx((w_low, w_high, "wilson"))
    # seeds far apart: t over seeds is the wider, and it is named
    spread = np.stack([np.ones(200), np.zeros(200), one])
    assert rate_interval(spread)[2] == "t_seeds"
    # a difference: the same rule, the paired bootstrap where seeds agree
    ref = (rng.random(200) < 0.5).astype(float)
    d_low, d_high, d_method = diff_interval(three, ref)
    assert d_method == "crossed_bootstrap" and d_high - d_low > 0.05
    assert diff_interval(one, ref)[2] == "bootstrap"


def test_mcnemar_rejects_unpaired_input():
    with pytest.raises(ValueError, match="same episodes"):
        mcnemar_exact([1, 0, 1], [1, 0])


def _correlated_pair(rng, n: int, p_team: float, p_ref: float) -> tuple[np.ndarray, np.ndarray]:
    """Outcomes driven by a shared episode difficulty u, so the two teams succeed on the same easy episodes."""
    u = rng.random(n)
    return (u < p_team).astype(float), (u < p_ref).astype(float)


def test_paired_bootstrap_covers_the_true_difference_at_its_level():
    rng = np.random.default_rng(12345)
    covered = []
    for rep in range(400):
        team, ref = _correlated_pair(rng, 100, 0.7, 0.5)
        low, high = paired_bootstrap_diff(team, ref, n_resamples=499, seed=rep)
        covered.append(low <= 0.2 <= high)
    # 400 draws at 95%: a binomial standard error of 1.1 points
    assert 0.91 <= np.mean(covered) <= 0.98


def test_pairing_narrows_the_interval_of_correlated_outcomes():
    rng = np.random.default_rng(0)
    team, ref = _correlated_pair(rng, 200, 0.7, 0.6)
    low, high = paired_bootstrap_diff(team, ref, seed=1)
    assert low <= team.mean() - ref.mean() <= high
    # unpaired, the two teams' episodes resampled independently: var(a) + var(b), no covariance to subtract
    diffs = [team[rng.integers(0, 200, 200)].mean() - ref[rng.integers(0, 200, 200)].mean() for _ in range(2000)]
    unpaired = np.percentile(diffs, 97.5) - np.percentile(diffs, 2.5)
    assert high - low < 0.6 * unpaired


def test_bootstrap_resamples_the_seeds_too():
    """Three seeds far apart: the interval over episodes and seeds is much wider than the one over episodes alone
    (the pooled seeds read as one long run)."""
    rng = np.random.default_rng(3)
    u = rng.random(200)
    ref = (u < 0.5).astype(float)
    seeds = np.stack([(u < p).astype(float) for p in (0.3, 0.5, 0.8)])
    low, high = paired_bootstrap_diff(seeds, ref, seed=0)
    flat_low, flat_high = paired_bootstrap_diff(seeds.reshape(1, -1), np.tile(ref, 3), seed=0)
    assert low <= seeds.mean() - ref.mean() <= high
    assert high - low > 3 * (flat_high - flat_low)


def test_bootstrap_is_seeded_and_degenerate_data_give_the_point():
    rng = np.random.default_rng(4)
    team, ref = _correlated_pair(rng, 50, 0.6, 0.4)
    assert paired_bootstrap_diff(team, ref, seed=7) == paired_bootstrap_diff(team, ref, seed=7)
    assert paired_bootstrap_diff(ref, ref) == (0.0, 0.0)
    with pytest.raises(ValueError, match="at least 2 episodes"):
        paired_bootstrap_diff([1.0], [0.0])
