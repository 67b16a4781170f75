"""The non-learned teams: interface, both action modes, no ground truth, and that rule and greedy really search."""

from __future__ import annotations

import math

import numpy as np
import pytest

import uavsearch
from uavsearch import evaluation
from uavsearch.teams import TEAMS, GreedyTeam, HelicopterRules, RuleTeam, make_team
from uavsearch.teams.rule import lawnmower

from conftest import small_overrides

SMALL_SURVEILLANCE = small_overrides(prior_sigma_km=2.0, intel_error_km=2.0, t_max_min=15.0)


@pytest.mark.parametrize("name", list(TEAMS))
@pytest.mark.parametrize("action_mode", ["continuous", "discrete"])
def test_predict_returns_valid_actions_for_every_agent(name, action_mode, tmp_path):
    env = uavsearch.parallel_env("countermeasures", 1, action_mode)
    kwargs = {}
    if name == "plan":  # no plan ships for this mode: one made from greedy's path
        import yaml

        from uavsearch.experiments.openloop import start_plan

        (tmp_path / "plan.yml").write_text(yaml.safe_dump(start_plan(env, "greedy").to_yaml()))
        kwargs = {"path": str(tmp_path / "plan.yml")}
    team = make_team(name, env, seed=0, **kwargs)
    obs, _ = env.reset(seed=0)
    for _ in range(20):
        if not env.agents:
            break
        actions, state = team.predict(obs, episode_start=np.array([False]))
        assert state is None and set(actions) == set(env.agents)
        for a, act in actions.items():
            assert env.action_space(a).contains(act), (a, act)
        obs, *_ = env.step(actions)


def test_unknown_team_names_the_allowed_ones():
    env = uavsearch.parallel_env()
    with pytest.raises(ValueError, match="allowed: rule, greedy, random"):
        make_team("maddpg", env)


@pytest.mark.parametrize("name", ["rule", "greedy"])
def test_teams_do_not_read_the_true_uuv(name):
    """Moving the true UUV (ground truth the team must not see) leaves the team's orders unchanged."""
    env = uavsearch.parallel_env("surveillance", 1)
    obs, _ = env.reset(seed=3)
    team = make_team(name, env)
    first, _ = team.predict(obs)
    team.reset()
    env.game.uuv = env.game.uuv._replace(x=1.0, y=1.0)
    second, _ = team.predict(obs)
    for a in first:
        np.testing.assert_array_equal(first[a], second[a])


def test_lawnmower_covers_the_box_in_parallel_tracks():
    pts = lawnmower(0.0, 10.0, 0.0, 9.0, 3.0)
    assert pts.shape == (6, 2)
    np.testing.assert_allclose(pts[:, 1], [1.5, 1.5, 4.5, 4.5, 7.5, 7.5])
    np.testing.assert_allclose(pts[:, 0], [0, 10, 10, 0, 0, 10])


def test_rule_team_lanes_split_the_box_between_uavs():
    env = uavsearch.parallel_env("surveillance", 1)
    team = RuleTeam(env)
    (r0, r1) = team.routes
    assert r0[:, 1].max() < r1[:, 1].min()  # UAV 0 sweeps the southern lane, UAV 1 the northern


def _two_uavs_over_three_patches(env):
    """A picture with both UAVs at (40, 25) km and the belief on three cells, each about 20.5 km off: A east (mass
    0.5), C 3 km north of A (0.3: every cell whose camera footprint covers C lies inside the 6 km claim of a pick
    on A; C is still east of the UAVs), B north of the UAVs (0.2)."""
    import dataclasses

    env.reset(seed=0)
    pic = env.picture()
    belief = np.zeros_like(pic.belief)
    belief[60, 25], belief[60, 28], belief[40, 45] = 0.5, 0.3, 0.2  # cell (i, j) has its centre at (i + .5, j + .5) km
    pos = pic.red_pos.copy()
    pos[:2] = (40.0, 25.0)
    return dataclasses.replace(pic, belief=belief, red_pos=pos)


def test_greedy_uavs_pick_different_ground():
    """The second UAV leaves ground within the claim radius (6 km here) of the first's pick to the first: from the
    same point, the first heads east for A, and the second, whose best ground (around A and C, C 3 km from A) lies
    inside that claim, heads north for B, 28 km from A. With a 3 km claim, ground over C is free and both head east."""
    env = uavsearch.parallel_env("surveillance", 1)
    sc = env.scenario
    assert sc.n_uavs == 2 and sc.n_headings == 8 and sc.cell_km == 1.0  # the geometry the picture is drawn for
    pic = _two_uavs_over_three_patches(env)
    east, north = 0, 2
    team = GreedyTeam(env)
    assert team.claim_radius_km == pytest.approx(6.0)
    orders = team.plan(pic)
    assert len(orders) == sc.n_uavs + sc.n_helicopters
    assert (orders[0][0], orders[1][0]) == (east, north)
    narrow = GreedyTeam(env, claim_radius_km=3.0).plan(pic)
    assert (narrow[0][0], narrow[1][0]) == (east, east)  # ground over C is outside a 3 km claim


@pytest.mark.parametrize("name", ["rule", "greedy"])
def test_search_teams_beat_random_on_a_small_sea(name):
    def make_env():
        return uavsearch.parallel_env("surveillance", 1, **SMALL_SURVEILLANCE)

    def rate(team_name):
        eps = evaluation.evaluate(make_env, lambda env, seed: make_team(team_name, env, seed), 40, 0)
        return np.mean([e.success for e in eps])

    assert rate(name) >= rate("random") + 0.3


def _play_far_from_the_uuv(env, team):
    """An episode whose true UUV sits in the sea's far corner (no false alarms): nothing is ever reported."""
    obs, _ = env.reset(seed=0)
    team.reset()
    env.game.uuv = env.game.uuv._replace(x=99.0, y=49.0)
    env.game.route = np.array([[99.0, 49.0]])
    while env.agents:
        actions, _ = team.predict(obs)
        obs, *_ = env.step(actions)
        assert not env.game.reports
    return env.game


def test_greedy_search_buoys_lays_that_many_before_any_contact_and_spreads_them():
    """``search_buoys=2``: with no contact to serve, the helicopter lays exactly two buoys, on different ground (the
    second where the first's misses have not taken the belief), and keeps the rest."""
    quiet = {"uav": {"camera": {"pfa": 0.0}, "mad": {"pfa": 0.0}}, "helicopter": {"buoy": {"pfa": 0.0}}}
    env = uavsearch.parallel_env("surveillance", 1, **quiet)
    g = _play_far_from_the_uuv(env, GreedyTeam(env, search_buoys=2))
    assert len(g.buoys) == 2 and g.buoys_count == [env.scenario.helicopter.sonar_buoys - 2]
    (x0, y0), (x1, y1) = [(b.x, b.y) for b in g.buoys]
    assert np.hypot(x1 - x0, y1 - y0) >= env.scenario.helicopter.buoy.radius_km
    assert not _play_far_from_the_uuv(env, GreedyTeam(env)).buoys  # without search buoys none is laid


def test_greedy_late_buoys_turn_kept_buoys_into_search_buoys_at_their_minutes():
    """``late_buoys=(20, 25)``: with no contact, two more buoys are laid as search buoys, the first not before minute
    20, the second not before 25, each on ground no buoy watches; without them the helicopter keeps its four."""
    quiet = {"uav": {"camera": {"pfa": 0.0}, "mad": {"pfa": 0.0}}, "helicopter": {"buoy": {"pfa": 0.0}}}
    env = uavsearch.parallel_env("surveillance", 1, **quiet)
    g = _play_far_from_the_uuv(env, GreedyTeam(env, search_buoys=2, late_buoys=(20.0, 25.0)))
    assert len(g.buoys) == 4 and g.buoys_count == [env.scenario.helicopter.sonar_buoys - 4]
    assert max(b.deployed_min for b in g.buoys[:2]) < 20.0
    assert 20.0 <= g.buoys[2].deployed_min < 25.0 <= g.buoys[3].deployed_min
    r = env.scenario.helicopter.buoy.radius_km
    for k in (2, 3):
        assert min(math.hypot(g.buoys[k].x - b.x, g.buoys[k].y - b.y) for b in g.buoys[:k]) >= r
    assert len(_play_far_from_the_uuv(env, GreedyTeam(env, search_buoys=2)).buoys) == 2


@pytest.mark.parametrize("late", [(25.0, 20.0), (31.0,), (0.0,), (1.0, 2.0, 3.0, 4.0, 5.0), ("soon",), 26.0])
def test_greedy_bad_late_buoys_name_the_field_and_the_allowed_values(late):
    env = uavsearch.parallel_env("surveillance", 1)
    with pytest.raises(ValueError, match=r"greedy late_buoys must be a list of at most 4 minutes .*ascending, each "
                                         r"in \(0, 30\]"):
        GreedyTeam(env, search_buoys=2, late_buoys=late)


def test_greedy_search_buoys_out_of_range_names_the_field():
    with pytest.raises(ValueError, match="search_buoys"):
        GreedyTeam(uavsearch.parallel_env("surveillance", 1), search_buoys=7)


def test_greedy_helicopter_waits_by_the_uav_nearest_the_belief_centre():
    """With no concentrated contact and its search buoys laid, the helicopter heads for the belief's centre of mass
    (``centre``) or for the UAV nearest that centre (``uav``): here the centre is north-east of it, that UAV south-east. The plan team's helicopter does the same once
    the plan's search buoys are laid."""
    import dataclasses

    from uavsearch.game.motion import heading_towards

    env = uavsearch.parallel_env("surveillance", 1)
    sc = env.scenario
    env.reset(seed=0)
    pic = env.picture()
    belief = np.zeros_like(pic.belief)
    belief[55:75, 25:45] = 1.0 / 400.0  # centre (65, 35) km; no 5 x 5 box holds theta_deploy's 0.25
    pos = pic.red_pos.copy()
    pos[0], pos[1], pos[2] = (20.0, 45.0), (65.0, 10.0), (50.0, 25.0)  # UAV 1 is the one nearer the centre
    pic = dataclasses.replace(pic, belief=belief, red_pos=pos)
    to_centre, to_uav = heading_towards(15.0, 10.0, sc.n_headings), heading_towards(15.0, -15.0, sc.n_headings)
    assert to_centre != to_uav
    assert GreedyTeam(env).plan(pic)[2][0] == to_centre
    assert GreedyTeam(env, helicopter_waits="uav").plan(pic)[2][0] == to_uav
    laid = dataclasses.replace(pic, buoys_left=np.array([sc.helicopter.sonar_buoys - 2]))  # the plan's 2 are out
    assert make_team("plan", env, path="surveillance-1", helicopter_waits="uav").plan(laid)[2][0] == to_uav
    assert make_team("plan", env, path="surveillance-1").plan(laid)[2][0] == to_centre


@pytest.mark.parametrize("name", ["greedy", "plan", "rollout"])
def test_helicopter_waits_out_of_range_names_the_field_and_the_values(name):
    with pytest.raises(ValueError, match="helicopter_waits.*centre, uav"):
        make_team(name, uavsearch.parallel_env("surveillance", 1), helicopter_waits="datum")


def test_cover_drop_lands_the_buoy_over_the_contact_not_a_step_past_it():
    """A contact on the 9 cells around (60.5, 25.5) km, the helicopter 0.5 km west of it. Algorithm 2's rule drops
    now, and the helicopter, which always flies a full step, lands the buoy 1.8 km east, over 0.8 of the contact's
    belief. ``buoy_drop="cover"`` holds the buoy, since no landing point of this move holds nine tenths of what one
    of the next does, and drops one move later over all of it."""
    import dataclasses

    from uavsearch.teams.base import _under_buoy

    env = uavsearch.parallel_env("surveillance", 1)
    sc, m = env.scenario, env.model
    env.reset(seed=0)
    belief = np.zeros((sc.nx, sc.ny))
    belief[59:62, 24:27] = 0.1
    belief[60, 25] = 0.2  # the peak
    step = sc.helicopter.speed_kmh * sc.step_min / 60.0

    def at(x, y):
        pos = env.picture().red_pos.copy()
        pos[2] = (x, y)
        return dataclasses.replace(env.picture(), belief=belief.astype(np.float32), red_pos=pos)

    def landing(x, y, heading):
        return x + step * m.vectors[heading, 0], y + step * m.vectors[heading, 1]

    def watched(x, y):
        return _under_buoy(belief, x, y, m.buoy.mask, sc.cell_km)

    heading, (_, deploy) = HelicopterRules(env).order(at(60.0, 25.5), 2, (0.0, 0.0))
    assert deploy and watched(*landing(60.0, 25.5, heading)) == pytest.approx(0.8)
    cover = HelicopterRules(env, buoy_drop="cover")
    heading, (_, deploy) = cover.order(at(60.0, 25.5), 2, (0.0, 0.0))
    assert not deploy
    x, y = landing(60.0, 25.5, heading)
    heading, (_, deploy) = cover.order(at(x, y), 2, (0.0, 0.0))
    assert deploy and watched(*landing(x, y, heading)) == pytest.approx(1.0)


@pytest.mark.parametrize("name", ["greedy", "plan", "rollout"])
def test_buoy_drop_out_of_range_names_the_field_and_the_values(name):
    with pytest.raises(ValueError, match="buoy_drop.*peak, cover"):
        make_team(name, uavsearch.parallel_env("surveillance", 1), buoy_drop="datum")
