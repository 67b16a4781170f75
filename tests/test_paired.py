"""Rows of separate evaluate.py calls, paired on their shared episodes (uavsearch.analysis.paired)."""

from __future__ import annotations

import csv
import math
from statistics import mean, stdev

import numpy as np
import pytest

from uavsearch.analysis import paired
from uavsearch.config import ConfigError

EPISODE_COLUMNS = ["algorithm", "run", "seed", "episode_seed", "success"]


def _write(path, rows: dict[str, dict[str, list[int]]], first_episode: int = 0):
    """An episodes.csv as evaluate.py writes it: {row: {seed: outcomes}}."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(EPISODE_COLUMNS)
        for name, seeds in rows.items():
            for seed, outcomes in seeds.items():
                for k, s in enumerate(outcomes):
                    w.writerow([name, "", seed, first_episode + k, s])
    return path


def _outcomes(rate: float, n: int = 20) -> list[int]:
    k = round(rate * n)
    return [1] * k + [0] * (n - k)


def test_a_team_met_in_two_files_is_one_row_and_a_disagreeing_one_is_refused(tmp_path):
    greedy = {"": _outcomes(0.7)}
    a = _write(tmp_path / "a.csv", {"greedy": greedy, "x": {"0": _outcomes(0.5)}})
    b = _write(tmp_path / "b.csv", {"greedy": greedy, "y": {"0": _outcomes(0.3)}})
    assert set(paired.read_rows([a, b])) == {"greedy", "x", "y"}
    c = _write(tmp_path / "c.csv", {"greedy": {"": _outcomes(0.2)}})
    with pytest.raises(ConfigError, match="row 'greedy' differs"):
        paired.read_rows([a, c])


def test_two_learners_get_welch_t_over_their_seeds(tmp_path):
    """Per-seed rates 50/60/70% against 20/30/40%: the seed term is Welch's t computed here by hand, and it is wider
    than the bootstrap (the episodes are few and each seed's outcomes are sorted alike)."""
    team = {str(s): _outcomes(r) for s, r in enumerate((0.5, 0.6, 0.7))}
    ref = {str(s): _outcomes(r) for s, r in enumerate((0.2, 0.3, 0.4))}
    rows = paired.read_rows([_write(tmp_path / "e.csv", {"team": team, "ref": ref})])
    table = paired.compare(rows, "ref", n_resamples=999)
    row = next(r for r in table if r["row"] == "team")
    assert row["diff"] == pytest.approx(0.3)
    a, b = [0.5, 0.6, 0.7], [0.2, 0.3, 0.4]
    se = math.sqrt(stdev(a) ** 2 / 3 + stdev(b) ** 2 / 3)
    df = se ** 4 / ((stdev(a) ** 2 / 3) ** 2 / 2 + (stdev(b) ** 2 / 3) ** 2 / 2)  # Welch-Satterthwaite: 4
    from scipy.stats import t
    half = t.ppf(0.975, df) * se
    assert row["diff_ci95_method"] == "welch_t_seeds"
    assert (row["diff_ci95_low"], row["diff_ci95_high"]) == pytest.approx((0.3 - half, 0.3 + half))
    assert row["mcnemar_method"] == "median_over_seed_pairs"
    assert table[0]["row"] == "ref" and table[0]["diff"] == 0.0


def test_a_single_seed_row_against_a_multi_seed_reference_counts_the_reference_seeds(tmp_path):
    ref = {str(s): _outcomes(r) for s, r in enumerate((0.2, 0.5, 0.8))}
    rows = paired.read_rows([_write(tmp_path / "e.csv", {"rule": {"": _outcomes(0.5)}, "madsac": ref})])
    row = next(r for r in paired.compare(rows, "madsac", n_resamples=999) if r["row"] == "rule")
    spread = np.array([0.5 - v for v in (0.2, 0.5, 0.8)])
    from scipy.stats import t
    half = t.ppf(0.975, 2) * spread.std(ddof=1) / math.sqrt(3)
    assert row["diff_ci95_method"] == "t_seeds"
    assert row["diff_ci95_high"] - row["diff_ci95_low"] == pytest.approx(2 * half)
    assert row["diff"] == pytest.approx(0.5 - mean([0.2, 0.5, 0.8]))


def test_rows_of_other_episodes_and_unknown_names_are_refused(tmp_path):
    a = _write(tmp_path / "a.csv", {"greedy": {"": _outcomes(0.7)}})
    b = _write(tmp_path / "b.csv", {"x": {"0": _outcomes(0.5)}}, first_episode=90_000)
    rows = paired.read_rows([a, b])
    with pytest.raises(ConfigError, match="played other episodes"):
        paired.compare(rows, "greedy")
    with pytest.raises(ConfigError, match="--reference 'nope'.*allowed: greedy, x"):
        paired.compare(rows, "nope")


def test_the_command_writes_both_tables_and_never_overwrites(tmp_path, capsys):
    e = _write(tmp_path / "e.csv", {"greedy": {"": _outcomes(0.7)}, "x": {"0": _outcomes(0.5), "1": _outcomes(0.4)}})
    out = tmp_path / "out"
    assert paired.main([str(e), "--reference", "greedy", "--out", str(out)]) == 0
    assert (out / "paired.md").read_text().count("\n| ") == 3
    with open(out / "paired.csv") as fh:
        assert [r["row"] for r in csv.DictReader(fh)] == ["greedy", "x"]
    before = (out / "paired.md").read_text()
    assert paired.main([str(e), "--reference", "x", "--out", str(out)]) == 2
    assert "nothing was overwritten" in capsys.readouterr().err
    assert (out / "paired.md").read_text() == before
    assert paired.main([str(e), "--reference", "x", "--out", str(out), "--overwrite"]) == 0


def test_matched_seeds_pair_each_seed_with_its_own_and_narrow_only_where_they_share_randomness(tmp_path):
    """Seeds whose rates spread widely (20/50/80%) played two ways, the second winning 20 more episodes of 200 on
    every seed: matched, the difference is t over the three per-seed differences (all +0.10: a zero-width t, so
    the bootstrap of the matched difference matrix, which keeps the episodes' spread) and far narrower than the
    unmatched Welch term; McNemar is per matched seed. Seeds that are not the reference's are refused."""
    rng = np.random.default_rng(0)
    ref, team = {}, {}
    for s, r in zip(("100", "101", "102"), (0.2, 0.5, 0.8)):
        base = np.array(_outcomes(r, 200))
        rng.shuffle(base)
        better = base.copy()
        better[np.flatnonzero(base == 0)[:20]] = 1  # 20 more successes on this seed
        ref[s], team[s] = base.tolist(), better.tolist()
    greedy_team = {"": _outcomes(0.6, 200)}
    rows = paired.read_rows([_write(tmp_path / "e.csv", {"avg": team, "plain": ref, "greedy": greedy_team})])
    table = paired.compare(rows, "plain", n_resamples=999, matched_seeds=True)
    matched = next(r for r in table if r["row"] == "avg")
    greedy = next(r for r in table if r["row"] == "greedy")  # a non-learned team: compared as without the option
    assert greedy == next(r for r in paired.compare(rows, "plain", n_resamples=999) if r["row"] == "greedy")
    loose = next(r for r in paired.compare(rows, "plain", n_resamples=999) if r["row"] == "avg")
    assert matched["diff"] == pytest.approx(0.1) == loose["diff"]
    assert matched["diff_ci95_method"] == "matched_bootstrap" and loose["diff_ci95_method"] == "welch_t_seeds"
    assert 0.0 < matched["diff_ci95_low"] <= 0.1 <= matched["diff_ci95_high"]
    assert matched["diff_ci95_high"] - matched["diff_ci95_low"] < (loose["diff_ci95_high"] - loose["diff_ci95_low"]) / 4
    from scipy.stats import binomtest
    assert matched["mcnemar_p"] == pytest.approx(binomtest(20, 20, 0.5).pvalue)
    assert matched["mcnemar_method"] == "median_over_matched_seeds"
    other = paired.read_rows([_write(tmp_path / "o.csv", {"avg": {"7": team["100"]}, "plain": ref})])
    with pytest.raises(ConfigError, match=r"--matched-seeds: row 'avg' has training seeds \['7'\]"):
        paired.compare(other, "plain", matched_seeds=True)


def test_matched_seeds_t_is_taken_where_the_seeds_differences_differ():
    from uavsearch.evaluation.stats import matched_seeds_diff, t_interval

    ref = np.zeros((3, 200))
    team = np.zeros((3, 200))
    for k, gain in enumerate((0, 20, 80)):  # per-seed differences 0, +0.1, +0.4
        team[k, :gain] = 1
    low, high, method = matched_seeds_diff(team, ref, n_resamples=999)
    assert method == "matched_t_seeds"
    assert (low, high) == pytest.approx(t_interval(np.array([0.0, 0.1, 0.4])))
    with pytest.raises(ValueError, match="as many seeds a side"):
        matched_seeds_diff(team[:2], ref)
