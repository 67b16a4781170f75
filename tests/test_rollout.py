"""The rollout team (teams/rollout.py): what its scores mean, that they never read the truth, and its parameters."""

from __future__ import annotations

import copy

import numpy as np
import pytest

import uavsearch
from uavsearch.teams import make_team
from uavsearch.teams.rollout import RolloutTeam, known_copy

from conftest import small_overrides, with_truth_moved


def _play(env, team, steps: int, seed: int):
    obs, _ = env.reset(seed=seed)
    team.reset()
    for _ in range(steps):
        actions, _ = team.predict(obs)
        obs, *_ = env.step(actions)
    return obs


def _step_orders(env, orders: list) -> None:
    """One env step with a team's per-unit (heading, switches) orders."""
    env.step({a: env.encode_action(a, h, sw) for a, (h, sw) in zip(env.possible_agents, orders)})


@pytest.mark.parametrize("samples, kw", [(0, {}), (2, {}),
                                         (0, {"search_buoys": 2, "plan_helicopter": True, "passes": 2})])
def test_rollout_decisions_do_not_read_the_truth(samples, kw):
    """Moving the true UUV and changing its route mid-episode changes none of the rollout's orders (the expected
    mode simulates a placeholder; the sampled one draws the UUV from the belief), the helicopter's planned
    search buoy included."""
    env = uavsearch.parallel_env("surveillance", 1)
    team = RolloutTeam(env, seed=5, horizon=6, samples=samples, **kw)
    _play(env, team, 8, seed=1)
    assert env.agents  # still in play
    moved = with_truth_moved(env)
    other = RolloutTeam(moved, seed=5, horizon=6, samples=samples, **kw)
    other.base.heli = copy.deepcopy(team.base.heli)  # the same memory of past contacts
    other.base.next_buoy = dict(team.base.next_buoy)  # and of the last step's planned buoy
    other.rng = copy.deepcopy(team.rng)
    assert team.plan(env.picture()) == other.plan(moved.picture())


def test_known_copy_hides_the_truth_and_keeps_the_picture():
    env = uavsearch.parallel_env("surveillance", 1)
    team = make_team("greedy", env)
    _play(env, team, 8, seed=2)
    g, m = env.game, env.model
    c = known_copy(m, g)
    np.testing.assert_array_equal(c.belief(m), g.belief(m))
    assert c.red_xy == g.red_xy and c.t == g.t and c.buoys_count == g.buoys_count
    assert (c.uuv.x, c.uuv.y) != (g.uuv.x, g.uuv.y) and not c.detected
    c.belief_buf[:] = 0.0  # a copy, not a view
    assert g.belief(m).sum() == pytest.approx(1.0, rel=1e-5)


def test_expected_score_is_the_chance_of_detection_under_the_belief():
    """With a UUV that does not move, no false alarms and no evasion, the game is the belief's own model, so the
    expected score (1 - prod(1 - P_t) over the horizon) must match the frequency of true detections in simulations
    whose UUV is drawn from the belief (the sampled score), within sampling error."""
    frozen = small_overrides(prior_sigma_km=2.0, intel_error_km=2.0, t_max_min=10.0,
                             uuv={"speed_kmh": 1e-3, "evasion_speed_kmh": 1e-3, "evasion": False},
                             uav={"camera": {"pfa": 0.0}, "mad": {"pfa": 0.0}}, helicopter={"buoy": {"pfa": 0.0}})
    env = uavsearch.parallel_env("surveillance", 1, **frozen)
    env.reset(seed=1)
    team = RolloutTeam(env, seed=0, horizon=8, samples=600)
    orders = team.base.plan(env.picture())
    exact = team._score(orders, [])
    from uavsearch.game.determinize import determinize

    rng = np.random.default_rng(3)
    worlds = [(determinize(env.model, env.game, rng), int(rng.integers(2**63))) for _ in range(600)]
    sampled = team._score(orders, worlds)
    se = np.sqrt(exact * (1 - exact) / 600)
    assert 0.1 < exact < 0.9  # a horizon over which detection is uncertain: the comparison can fail
    assert abs(sampled - exact) < 4 * se + 0.01, (exact, sampled)


def test_rollout_departs_from_greedy_where_its_simulation_says_so():
    """Over a level-1 episode the rollout plays headings greedy would not (it is not greedy), and each heading it
    plays scores at least greedy's own in the rollout's simulation (multiagent rollout's improvement step)."""
    env = uavsearch.parallel_env("surveillance", 1)
    team = RolloutTeam(env, horizon=10)
    env.reset(seed=7)
    team.reset()
    differ = 0
    for _ in range(25):
        pic = env.picture()
        base = copy.deepcopy(team.base)
        greedy_orders = base.plan(pic)
        orders = team.plan(pic)
        differ += sum(o[0] != g[0] for o, g in zip(orders[:2], greedy_orders[:2]))
        assert team._score(orders, []) >= team._score(greedy_orders, []) - 1e-9
        _step_orders(env, orders)
        team.base.heli = base.heli
        if not env.agents:
            break
    assert differ > 0


@pytest.mark.parametrize("kw, match", [({"horizon": 0}, "horizon"), ({"samples": -1}, "samples"),
                                       ({"discount": 1.5}, "discount"), ({"search_buoys": 9}, "search_buoys"),
                                       ({"passes": 0}, "passes"), ({"buoy_candidates": 0}, "buoy_candidates"),
                                       ({"plan_helicopter": True, "search_buoys": 0}, "needs search_buoys"),
                                       ({"plan_helicopter": "yes", "search_buoys": 2}, "true or false"),
                                       ({"depth": 3}, "allowed: horizon, samples")])
def test_bad_parameters_name_the_field(kw, match):
    env = uavsearch.parallel_env("surveillance", 1)
    with pytest.raises(ValueError, match=match):
        make_team("rollout", env, **kw)


def test_evaluate_runs_the_rollout_with_team_set(tmp_path):
    from uavsearch.cli import evaluate_main

    out = tmp_path / "eval"
    assert evaluate_main(["--baselines", "greedy,rollout", "--team-set", "rollout.horizon=3", "--episodes", "2",
                          "--no-progress", "--out", str(out)]) == 0
    assert "rollout" in (out / "table.md").read_text()


@pytest.mark.parametrize("argv, match", [(["--team-set", "rollout.depth=2"], "no parameter"),
                                         (["--team-set", "greedy.horizon=2"], "no parameter"),
                                         (["--team-set", "rule.box_sigmas=1"], "not a --baselines team"),
                                         (["--team-set", "rollout.horizon=-2"], "horizon")])
def test_evaluate_team_set_errors_name_the_field(tmp_path, capsys, argv, match):
    from uavsearch.cli import evaluate_main

    out = tmp_path / "eval"
    assert evaluate_main(["--baselines", "greedy,rollout", *argv, "--episodes", "1", "--no-progress",
                          "--out", str(out)]) == 2
    assert match in capsys.readouterr().err and not out.exists()


def test_last_scores_rank_the_played_heading_first():
    """After a plan, each UAV's scores hold every heading's simulated score; the heading played has the highest
    (greedy's own wins ties), and UAV 0's greedy heading scores what the simulation of greedy's orders does."""
    env = uavsearch.parallel_env("surveillance", 1)
    team = RolloutTeam(env, horizon=10)
    _play(env, team, 6, seed=3)
    pic = env.picture()
    greedy_orders = copy.deepcopy(team.base).plan(pic)
    orders = team.plan(pic)
    assert team.last_scores[2] is None  # the helicopter plays greedy's rules
    for k in range(2):
        q = team.last_scores[k]
        assert q.shape == (8,) and np.isfinite(q).all()
        assert q[orders[k][0]] == q.max()
    assert team.last_scores[0][greedy_orders[0][0]] == pytest.approx(team._score(greedy_orders, []))
    assert np.ptp(team.last_scores[0]) > 0  # the heading matters here: the check can fail


def test_planned_search_buoy_departs_from_greedy_where_its_simulation_says_so():
    """With ``plan_helicopter`` the helicopter lays a search buoy where greedy would not, at some step of a level-1
    episode, and at every step the planned orders score at least greedy's own in the simulation; once the search
    buoys are out, it plays greedy's rules again."""
    env = uavsearch.parallel_env("surveillance", 1)
    team = RolloutTeam(env, horizon=40, search_buoys=2, plan_helicopter=True)
    env.reset(seed=10000)
    team.reset()
    differ = 0
    for _ in range(30):
        pic = env.picture()
        base = copy.deepcopy(team.base)
        greedy_orders = base.plan(pic)
        before = dict(team.base.next_buoy)
        orders = team.plan(pic)
        differ += orders[2] != greedy_orders[2]
        planned, team.base.next_buoy = team.base.next_buoy, before  # greedy's orders, scored with what it knew
        assert team._score(orders, [], buoys=planned) >= team._score(greedy_orders, []) - 1e-9
        team.base.next_buoy = planned
        _step_orders(env, orders)
        team.base.heli = base.heli
        if not env.agents:
            break
    assert differ > 0
    assert env.picture().buoys_left[0] <= 4 and not team.base.next_buoy  # both search buoys laid, the plan lapsed
