"""The headroom screens: the course screen tells the filter the course, and the rows count what they say."""

from __future__ import annotations

import math

import numpy as np
import pytest

import uavsearch
from uavsearch.experiments import headroom
from uavsearch.experiments.headroom import run_screen
from uavsearch.scenario import load_scenario

QUIET = {"uav": {"camera": {"pfa": 0.0}, "mad": {"pfa": 0.0}}, "helicopter": {"buoy": {"pfa": 0.0}}}


def test_course_screen_tells_the_filter_the_course_and_only_then():
    rows = run_screen("course", load_scenario("surveillance", 1), episodes=2, seed=10_000)
    assert len(rows) == 12 and [r["course_told"] for r in rows[:2]] == [False, True]
    # the told copy's belief drifts along route 0's course (east): its mean x moves, the untold one's does not
    sc = load_scenario("surveillance", 1)
    route = sc.uuv.routes[0]
    course = math.degrees(math.atan2(route[0][1], route[0][0]))
    means = []
    for told in (False, True):
        env = uavsearch.parallel_env(sc, 1, uuv={"routes": [[list(p) for p in route]]},
                                     reported_course_deg=course if told else None, **QUIET)
        env.reset(seed=0)
        env.game.units[:, :2] = [[1.0, 1.0]] * 3  # every unit far away: the belief only moves
        for _ in range(20):
            env.step({a: env.action_space(a).sample() * 0 for a in env.agents})
        b = env.game.belief(env.model)
        means.append(float((b.sum(axis=1) * (np.arange(b.shape[0]) + 0.5)).sum()))
    assert means[1] - means[0] > 0.5 * sc.uuv.speed_kmh * 20 * sc.step_min / 60.0


def test_rows_count_their_episodes():
    rows = run_screen("buoys", load_scenario("surveillance", 1), episodes=4, seed=10_000, ks=(0, 2))
    for r in rows:
        assert r["episodes"] == 4
        assert r["success"] <= r["detected"] + 1e-12
        assert r["buoy_first"] + r["uav_first"] == pytest.approx(r["detected"])
        assert r["success_ci95_low"] <= r["success"] <= r["success_ci95_high"]
    assert rows[1]["buoys_left"] < rows[0]["buoys_left"]  # two search buoys are laid before any contact


def test_bad_screen_and_episodes_name_the_field(tmp_path):
    sc = load_scenario("surveillance", 1)
    with pytest.raises(ValueError, match="allowed: course, buoys, sweep"):
        run_screen("lawn", sc, 1, 0)
    with pytest.raises(ValueError, match="episodes"):
        run_screen("buoys", sc, 0, 0)
    with pytest.raises(SystemExit):
        headroom.main(["sweep", "--episodes", "0", "--out", str(tmp_path)])
