"""uavsearch.experiments.plots: rolling means, the convergence episode on synthetic curves, monitor logs of resumed
runs, and every figure written as a non-empty PNG."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

import uavsearch
from uavsearch.experiments import plots
from uavsearch.teams import make_team
from conftest import TINY_LEARNING


def test_rolling_mean_matches_the_naive_one_and_skips_nans():
    rng = np.random.default_rng(0)
    x = rng.normal(size=50)
    x[[3, 4, 20]] = np.nan
    got = plots.rolling_mean(x, 7)
    for k in range(len(x)):
        win = x[max(0, k - 6):k + 1]
        want = np.nanmean(win) if (~np.isnan(win)).any() else np.nan
        assert got[k] == pytest.approx(want, nan_ok=True)
    assert np.isnan(plots.rolling_mean([np.nan, np.nan, 1.0], 2)[:2]).all()
    with pytest.raises(ValueError, match="window"):
        plots.rolling_mean(x, 0)


def test_convergence_episode_on_synthetic_curves():
    # 10 (1 - exp(-k / 50)) reaches within 5% of its final value where exp(-k / 50) < 0.05 (final ~ 10)
    k = np.arange(1000)
    curve = 10 * (1 - np.exp(-k / 50))
    final = curve[-1]
    want = int(np.flatnonzero(np.abs(curve - final) > 0.05 * final)[-1]) + 1
    assert plots.convergence_episode(curve) == want
    assert abs(want - 50 * math.log(20)) <= 2  # the analytic crossing, 149.8
    # a step up at 300 that stays: converged at 300; a late excursion moves it past the excursion
    step = np.where(k < 300, 1.0, 5.0)
    assert plots.convergence_episode(step) == 300
    step[700] = 9.0
    assert plots.convergence_episode(step) == 701
    assert plots.convergence_episode(np.full(20, 3.0)) == 0
    assert plots.convergence_episode(np.r_[np.nan, np.nan, np.full(5, 2.0)]) == 2  # no value yet: not converged
    assert plots.convergence_episode([np.nan]) is None
    # a final value of 0: the band is 5% of the curve's range (4.3 here: +-0.215)
    assert plots.convergence_episode(np.r_[np.full(10, -4.0), np.full(10, 0.3), np.zeros(5)]) == 20
    assert plots.convergence_episode(np.r_[np.full(10, -4.0), np.full(10, 0.2), np.zeros(5)]) == 10


def _monitor(path, rows, t_start=0.0):
    header = "r,l,t,detected,localized,neutralized,success,completion_min"
    lines = [f'#{{"t_start": {t_start}, "env_id": "uavsearch"}}', header]
    for r, success, minutes in rows:
        lines.append(f"{r},60,1.0,{success},{success},False,{success},{'' if minutes is None else minutes}")
    path.write_text("\n".join(lines) + "\n")


def _fake_run(folder, n, seed, resumed_at=None):
    """A run folder whose monitor logs hold ``n`` team episodes (split into a resumed part at ``resumed_at``)."""
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True)
    rows = [(float(k) / 10 + rng.normal(), bool(rng.random() < k / n), float(rng.uniform(5, 25))) for k in range(n)]
    rows = [(r, s, m if s else None) for r, s, m in rows]
    cut = resumed_at or n
    _monitor(folder / "monitor.csv", rows[:cut])
    if resumed_at:
        _monitor(folder / f"resumed-{12 * cut}.monitor.csv", rows[cut:])
    return folder, rows


def test_read_monitor_joins_the_resumed_parts(tmp_path):
    folder, rows = _fake_run(tmp_path / "run", 30, 0, resumed_at=12)
    _monitor(folder / "resumed-99999.monitor.csv", [])  # a later part that played nothing yet
    m = plots.read_monitor(folder)
    np.testing.assert_allclose(m["r"], [r for r, _, _ in rows])
    np.testing.assert_array_equal(m["success"], [float(s) for _, s, _ in rows])
    assert np.isnan(m["completion_min"][[k for k, (_, s, _) in enumerate(rows) if not s]]).all()


def _png(path):
    assert path.is_file() and path.stat().st_size > 5000
    with Image.open(path) as im:
        assert im.format == "PNG" and im.size[0] > 300 and im.size[1] > 200
        arr = np.asarray(im.convert("RGB"))
    assert arr.std() > 10  # something is drawn, not a blank canvas


def test_training_figures(tmp_path):
    runs = {name: [_fake_run(tmp_path / name / f"s{s}", 40 + 5 * s, 10 * i + s, resumed_at=15 if s else None)[0]
                   for s in range(3)] for i, name in enumerate(("madsac", "maddpg", "sac"))}
    _png(plots.training_curves(runs["madsac"], tmp_path / "fig3.png", window=5))
    path, marks = plots.return_curves(runs, tmp_path / "fig4.png", window=5)
    _png(path)
    assert set(marks) == {"madsac", "maddpg", "sac"} and all(1 <= ep <= 40 for ep in marks.values())
    with pytest.raises(ValueError, match="no training episodes"):
        plots.training_curves([tmp_path / "nowhere"], tmp_path / "x.png")


def test_table_bars_and_heatmap(tmp_path):
    rows = []
    for name, rate in (("rule", 0.5), ("greedy", 0.68), ("madsac", 0.36)):
        rows.append({"algorithm": name, "seeds": 3.0 if name == "madsac" else 1.0, "episodes": 600.0 if name ==
                     "madsac" else 200.0, "detection_rate": rate, "detection_rate_ci95_low": rate - 0.07,
                     "detection_rate_ci95_high": rate + 0.07})
    table = tmp_path / "table.csv"
    table.write_text("algorithm,seeds,episodes,detection_rate,detection_rate_ci95_low,detection_rate_ci95_high,"
                     "reference,mcnemar_p\n" + "\n".join(
                         f"{r['algorithm']},{r['seeds']},{r['episodes']},{r['detection_rate']},"
                         f"{r['detection_rate_ci95_low']},{r['detection_rate_ci95_high']},greedy," for r in rows) + "\n")
    read = plots.read_table(table)
    assert [r["algorithm"] for r in read] == ["rule", "greedy", "madsac"] and read[1]["detection_rate"] == 0.68
    assert math.isnan(read[0]["mcnemar_p"]) and read[0]["reference"] == "greedy"
    _png(plots.table_bars(read, tmp_path / "bars.png"))
    cells = {"greedy": {"surveillance-1": 0.68, "surveillance-2": 0.4}, "madsac": {"surveillance-1": 0.36}}
    _png(plots.escalation_heatmap(cells, tmp_path / "heat.png"))


def test_episode_panels(tmp_path):
    episodes = {}
    for name in ("greedy", "random"):
        env = uavsearch.parallel_env("surveillance", **TINY_LEARNING)
        episodes[name] = ep = plots.play_episode(env, make_team(name, env, 3), seed=3)
        steps = int(TINY_LEARNING["t_max_min"] / 0.5)
        assert ep["red"].shape[1:] == (3, 2) and ep["uuv"].shape == (ep["red"].shape[0], 2)
        assert ep["red"].shape[0] <= steps + 1 and ep["belief"].shape == (20, 10)
    # the same seed: the same true start for every team
    np.testing.assert_array_equal(episodes["greedy"]["uuv"][0], episodes["random"]["uuv"][0])
    assert not np.array_equal(episodes["greedy"]["red"][-1], episodes["random"]["red"][-1])
    _png(plots.episode_panels(episodes, tmp_path / "ep.png"))
