"""The headroom screens: the sweep team flies its lanes and hands over, the course screen tells the filter the course,
and the rows count what they say."""

from __future__ import annotations

import math

import numpy as np
import pytest

import uavsearch
from uavsearch.experiments import headroom
from uavsearch.experiments.headroom import SweepThenGreedy, run_screen
from uavsearch.scenario import load_scenario

QUIET = {"uav": {"camera": {"pfa": 0.0}, "mad": {"pfa": 0.0}}, "helicopter": {"buoy": {"pfa": 0.0}}}


def test_sweep_lanes_start_nearest_the_datum_and_alternate_between_the_uavs():
    env = uavsearch.parallel_env("surveillance", 1)
    team = SweepThenGreedy(env, spacing_km=3.0, half_width_km=9.0)
    cy = env.scenario.datum_km[1]
    first = [lane[0][1] - cy for lane in team.lanes]
    assert sorted(abs(o) for o in first) == [1.5, 1.5] and first[0] * first[1] < 0  # one each side of the datum
    for lane in team.lanes:
        ys = [y for _, y in lane]
        assert ys[0::2] == ys[1::2]  # each lane is flown end to end at one y
        assert [abs(y - cy) for y in ys[0::2]] == sorted(abs(y - cy) for y in ys[0::2])  # outwards
        xs = [x for x, _ in lane]
        assert all(xs[i] == xs[i + 1] for i in range(1, len(xs) - 1, 2))  # the next lane starts where one ended
    # the formation's southern UAV (uav_0) sweeps the southern side: no UAV crosses the other's path
    assert team.lanes[0][0][1] < cy < team.lanes[1][0][1]


def test_sweep_team_flies_its_lanes_with_the_mad_on_until_a_report_then_plays_greedy():
    env = uavsearch.parallel_env("surveillance", 1, **QUIET)
    team = SweepThenGreedy(env, spacing_km=3.0, half_width_km=9.0)
    obs, _ = env.reset(seed=0)
    team.reset()
    env.game.uuv = env.game.uuv._replace(x=99.0, y=49.0)  # nothing is ever reported
    env.game.route_list = [[99.0, 49.0]]
    start = env.game.red_pos[:2].copy()
    for _ in range(20):
        orders = team.plan(env.picture())
        assert all(orders[k][1] == [True] for k in range(2))
        env.step(env.encode_orders(orders))
    # each UAV is on its lanes' side of the datum and has moved along x past the start of its first lane
    cy = env.scenario.datum_km[1]
    pos = env.game.red_pos[:2]
    assert (pos[0, 1] - cy) * (team.lanes[0][0][1] - cy) > 0 and (pos[1, 1] - cy) * (team.lanes[1][0][1] - cy) > 0
    assert np.all(team.next_wp) and not team.handed_over and not np.allclose(pos, start)
    # a report hands every unit to greedy: the orders are then greedy's own
    pic = env.picture()
    pic.reports = (("camera", 0, *pic.red_pos[0].tolist()),)
    assert team.plan(pic) == team.greedy.plan(pic) and team.handed_over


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
    with pytest.raises(ValueError, match="spacing_km"):
        SweepThenGreedy(uavsearch.parallel_env(), spacing_km=0.0)
    with pytest.raises(SystemExit):
        headroom.main(["sweep", "--episodes", "0", "--out", str(tmp_path)])
