"""The sweep team (teams/sweep.py): its lanes, that it flies them and hands over to greedy, and as a rollout's base."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from conftest import with_truth_moved

import uavsearch
from uavsearch.teams import make_team
from uavsearch.teams.rollout import RolloutTeam
from uavsearch.teams.sweep import SweepTeam

QUIET = {"uav": {"camera": {"pfa": 0.0}, "mad": {"pfa": 0.0}}, "helicopter": {"buoy": {"pfa": 0.0}}}


def test_sweep_lanes_start_nearest_the_datum_and_alternate_between_the_uavs():
    env = uavsearch.parallel_env("surveillance", 1)
    team = SweepTeam(env, spacing_km=3.0, half_width_km=9.0)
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
    team = SweepTeam(env, spacing_km=3.0, half_width_km=9.0)
    env.reset(seed=0)
    team.reset()
    env.game.uuv = env.game.uuv._replace(x=99.0, y=49.0)  # nothing is ever reported
    env.game.route = np.array([[99.0, 49.0]])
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


def test_fork_leaves_the_team_as_it_was():
    env = uavsearch.parallel_env("surveillance", 1)
    team = SweepTeam(env)
    env.reset(seed=3)
    team.reset()
    for _ in range(6):
        env.step(env.encode_orders(team.plan(env.picture())))
    wp, heli = list(team.next_wp), copy.copy(team.greedy.heli.__dict__)
    twin = team.fork()
    for _ in range(10):
        twin.plan(env.picture())
        twin.next_wp[0] += 1
        twin.greedy.heli.last_contact_min = 1.0
    assert team.next_wp == wp and team.greedy.heli.__dict__ == heli


def test_rollout_on_the_sweep_improves_on_it_in_its_simulation():
    """With the sweep as its base, each order the rollout plays scores at least the sweep's own in the rollout's
    simulation, and over an episode it plays some heading the sweep would not."""
    env = uavsearch.parallel_env("surveillance", 1)
    team = RolloutTeam(env, horizon=8, base="sweep")
    assert isinstance(team.base, SweepTeam)
    env.reset(seed=7)
    team.reset()
    differ = 0
    for _ in range(25):
        pic = env.picture()
        own = team.base.fork().plan(pic)
        orders = team.plan(pic)
        differ += sum(o[0] != p[0] for o, p in zip(orders[:2], own[:2]))
        assert team._score(orders, []) >= team._score(own, []) - 1e-9
        env.step(env.encode_orders(orders))
        if not env.agents:
            break
    assert differ > 0


def test_rollout_on_the_sweep_does_not_read_the_truth():
    env = uavsearch.parallel_env("surveillance", 1)
    team = RolloutTeam(env, horizon=6, base="sweep")
    env.reset(seed=1)
    team.reset()
    for _ in range(8):
        env.step(env.encode_orders(team.plan(env.picture())))
    assert env.agents
    moved = with_truth_moved(env)
    other = RolloutTeam(moved, horizon=6, base="sweep")
    other.base = team.base.fork()  # the same lanes flown and the same memory of contacts
    other.base.env = other.base.greedy.env = moved
    other.base.greedy.heli.env = moved
    assert team.plan(env.picture()) == other.plan(moved.picture())


@pytest.mark.parametrize("kw, match", [({"spacing_km": 0.0}, "spacing_km must be a number > 0"),
                                       ({"half_width_km": -1.0}, "half_width_km must be a number > 0"),
                                       ({"search_buoys": 9}, "search_buoys")])
def test_bad_parameters_name_the_field(kw, match):
    with pytest.raises(ValueError, match=match):
        make_team("sweep", uavsearch.parallel_env("surveillance", 1), **kw)


def test_rollout_on_the_sweep_refuses_plan_helicopter():
    with pytest.raises(ValueError, match="needs base greedy"):
        make_team("rollout", uavsearch.parallel_env("surveillance", 1), base="sweep", plan_helicopter=True)
