"""The rollout team (teams/rollout.py): what its scores mean, that they never read the truth, and its parameters."""

from __future__ import annotations

import copy
from pathlib import Path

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
                                       ({"departure": "sometimes"}, "always, margin, paired"),
                                       ({"departure": "margin", "margin": -0.1}, "margin must be"),
                                       ({"margin": 0.05}, "needs departure margin or paired"),
                                       ({"departure": "paired", "samples": 1}, "needs samples >= 2"),
                                       ({"departure": "paired", "samples": 2, "confidence": 1.0}, "confidence"),
                                       ({"macro_steps": -1, "candidates": "targets"}, "macro_steps must be"),
                                       ({"macro_steps": 3}, "needs candidates targets"),
                                       ({"after_report": "yes"}, "after_report must be true or false"),
                                       ({"screen": 2, "samples": 2}, "screen must be 0"),
                                       ({"buoy_reserve": -1}, "buoy_reserve must be"),
                                       ({"buoy_reserve": 2, "samples": 4}, "needs samples >= 1 and base"),
                                       ({"candidates": "all"}, "headings, targets, none"),
                                       ({"screen": 1, "samples": 0}, "screen must be 0"),
                                       ({"screen": 1.5, "samples": 4}, "screen must be an integer"),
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


# -- issue 34, item 2: the departure rule, macro-actions, after_report -------------------------------------------
def _orders_alongside(team, others: list, seed: int, steps: int) -> list:
    """Play ``team`` ``steps`` steps of episode ``seed``; at each step every team of ``others`` plans on the same
    picture: per step, [team's orders, *others' orders]."""
    env = team.env
    env.reset(seed=seed)
    for t in [team, *others]:
        t.reset()
    out = []
    for _ in range(steps):
        pic = env.picture()
        out.append([team.plan(pic), *[o.plan(pic) for o in others]])
        _step_orders(env, out[-1][0])
        if not env.agents:
            break
    return out


@pytest.mark.parametrize("kw", [{}, {"samples": 2}, {"candidates": "targets", "n_targets": 3, "macro_steps": 2}])
def test_a_zero_margin_departs_as_the_operator_always_did(kw):
    env = uavsearch.parallel_env("surveillance", 1)
    today = RolloutTeam(env, seed=3, horizon=6, **kw)
    margin0 = RolloutTeam(env, seed=3, horizon=6, departure="margin", margin=0.0, **kw)
    steps = _orders_alongside(today, [margin0], seed=10001, steps=6)
    assert all(a == b for a, b in steps)


@pytest.mark.parametrize("kw", [{"departure": "margin", "margin": 2.0}, {"after_report": True},
                                {"departure": "paired", "margin": 1.0, "samples": 2}])
def test_an_operator_that_never_departs_plays_as_its_base(kw):
    """A margin above any score's reach (scores are probabilities), or no report yet with ``after_report``: the
    team's orders are greedy's own at every step, where the operator as first built departs from them."""
    env = uavsearch.parallel_env("surveillance", 1)
    team = RolloutTeam(env, seed=3, horizon=6, **kw)
    today = RolloutTeam(env, seed=3, horizon=6, samples=kw.get("samples", 0))
    greedy = make_team("greedy", env, search_buoys=2)
    steps = _orders_alongside(team, [greedy, today], seed=10002, steps=6)
    assert all(mine == base for mine, base, _ in steps)
    assert any(mine != other for mine, _, other in steps)  # the operator would have departed: the check can fail
    assert not team.reported  # no report within these steps (after_report's case holds the base for that reason)


def test_after_report_plays_the_base_until_the_first_report_and_the_operator_after():
    """Episode 10001 has a camera report (a false alarm) at step 2: until then the team plays greedy's orders,
    from then on the operator's."""
    env = uavsearch.parallel_env("surveillance", 1)
    team = RolloutTeam(env, seed=3, horizon=6, after_report=True)
    steps = _orders_alongside(team, [make_team("greedy", env, search_buoys=2), RolloutTeam(env, seed=3, horizon=6)],
                              seed=10001, steps=6)
    assert team.reported
    assert all(mine == base for mine, base, _ in steps[:2]) and all(mine == op for mine, _, op in steps[2:])
    assert any(mine != base for mine, base, _ in steps[2:])  # the operator departs after the report


def test_the_paired_departure_needs_a_clear_gain_over_the_candidates():
    """``departs`` under ``paired``: a constant gain departs when above the margin; a noisy one when its one-sided
    t-test rejects at confidence / the candidates tried (Bonferroni), not when its mean is 0."""
    env = uavsearch.parallel_env("surveillance", 1)
    team = RolloutTeam(env, samples=2, departure="paired", margin=0.0, confidence=0.95)
    zero = np.zeros(20)
    assert team.departs(zero + 0.1, zero, 8) and not team.departs(zero, zero, 8)
    noisy = np.tile([1.0, 0.0, 0.0, 0.0], 5)  # mean 0.25 over 20 worlds: one-sided p = 0.010 (scipy)
    assert team.departs(noisy, zero, 1) and not team.departs(noisy, zero, 8)  # 0.010 < 0.05, > 0.05 / 8
    assert not team.departs(np.tile([1.0, -1.0], 10), zero, 1)


def test_a_macro_action_is_followed_for_its_steps():
    """With ``macro_steps`` H a UAV that picks a target flies towards it for H steps in all (fewer if it arrives),
    and is not decided again meanwhile (no scores); then it is decided again."""
    from uavsearch.game.motion import heading_towards

    h = 3
    env = uavsearch.parallel_env("surveillance", 1)
    team = RolloutTeam(env, seed=3, horizon=6, candidates="targets", n_targets=3, macro_steps=h)
    env.reset(seed=10001)
    team.reset()
    step_km = env.scenario.uav.speed_kmh * env.scenario.step_min / 60.0
    picked, followed = 0, 0
    for _ in range(14):
        pic, before = env.picture(), dict(team.hold)
        orders = team.plan(pic)
        for k, ((tx, ty), n) in before.items():
            x, y = pic.red_pos[k]
            if n > 0 and np.hypot(tx - x, ty - y) > step_km:
                assert orders[k][0] == heading_towards(tx - x, ty - y, env.scenario.n_headings)
                assert team.hold[k] == ((tx, ty), n - 1) and team.last_scores[k] is None
                followed += 1
            else:
                assert team.last_scores[k] is not None  # the macro-action is over: decided again
        for k, (target, n) in team.hold.items():
            if k not in before or before[k][1] == 0:
                assert n == h - 1  # a new pick: this step is the first of its H
                picked += 1
        _step_orders(env, orders)
        if not env.agents:
            break
    assert picked > 0 and followed >= h - 1


def test_a_margin_out_of_reach_on_the_held_student_plays_the_student():
    """On a learned base (models/mappo-plan4-advised, its advice columns from the env) with macro candidates and a
    margin no score reaches, the team's actions are the student's as evaluate.py plays it (TrainedTeam)."""
    from pathlib import Path

    from uavsearch import evaluation
    from uavsearch.game import actions as act

    run = Path("models/mappo-plan4-advised")
    _, _, model = evaluation.load_run(run)
    env = evaluation.model_env(model, evaluation.scenario_for_run(run, "surveillance", 1), 1)
    student = evaluation.TrainedTeam(model, env)
    team = RolloutTeam(env, horizon=2, base=str(run), candidates="targets", n_targets=2, macro_steps=3,
                       departure="margin", margin=2.0)
    today = RolloutTeam(env, horizon=2, base=str(run), candidates="targets", n_targets=2)

    def played(actions):
        return act.decode_orders(actions, env._decode_plan, env.action_mode, env.scenario.n_headings)

    obs, _ = env.reset(seed=10000)
    team.reset()
    departed = 0
    for _ in range(3):
        want, _ = student.predict(obs)
        pic = env.picture()
        departed += today.plan(pic)[:2] != team.policy.orders(env.game, env.advice)[:2]
        mine, _ = team.predict(obs)
        assert played(mine) == played(want)
        obs, *_ = env.step(mine)
    assert departed > 0  # the operator as first built departs here: the check can fail


def test_until_report_plays_the_operator_until_the_first_report_and_the_base_after():
    """On episode 10001 the team's first report (a MAD contact on this team's path) comes at step 4: until then the
    team plays the operator's orders, departing from greedy's, from then on greedy's (its base's) alone."""
    env = uavsearch.parallel_env("surveillance", 1)
    team = RolloutTeam(env, seed=3, horizon=6, until_report=True)
    steps = _orders_alongside(team, [make_team("greedy", env, search_buoys=2), RolloutTeam(env, seed=3, horizon=6)],
                              seed=10001, steps=6)
    env.reset(seed=10001)
    first = next(t for t, (mine, _, _) in enumerate(steps) if (_step_orders(env, mine), env.picture().reports)[1]) + 1
    assert team.reported and 0 < first < len(steps)
    assert all(mine == op for mine, _, op in steps[:first]) and all(mine == base for mine, base, _ in steps[first:])
    assert any(mine != base for mine, base, _ in steps[:first])  # the operator departs before the report
    assert any(mine != op for mine, _, op in steps[first:])  # and would have departed after it


def test_until_report_ends_a_macro_action_under_way_at_the_report():
    env = uavsearch.parallel_env("surveillance", 1)
    team = RolloutTeam(env, seed=3, horizon=6, until_report=True, candidates="targets", n_targets=3, macro_steps=4)
    env.reset(seed=10001)
    team.reset()
    greedy = make_team("greedy", env, search_buoys=2)
    greedy.reset()
    team.hold, team.reported = {0: ((90.0, 45.0), 3)}, True  # a UAV on its way to a far corner when a report came
    pic = env.picture()
    assert team.plan(pic) == greedy.plan(pic) and not team.hold


def test_after_report_and_until_report_are_refused_together():
    with pytest.raises(ValueError, match="after_report and until_report: at most one"):
        RolloutTeam(uavsearch.parallel_env("surveillance", 1), after_report=True, until_report=True)


def test_a_success_score_counts_the_worlds_localized_within_the_horizon():
    """On the same 16 sampled worlds of episode 10001's first state, ``score: success`` counts a world only where the
    base goes on to localize the UUV within the horizon: a subset of the worlds with a detection, here a strict one
    (a detection the 40 steps leave unlocalized)."""
    from uavsearch.game.determinize import determinize

    env = uavsearch.parallel_env("surveillance", 1)
    env.reset(seed=10001)
    detection = RolloutTeam(env, seed=3, horizon=40, samples=16)
    success = RolloutTeam(env, seed=3, horizon=40, samples=16, score="success")
    orders = detection.base.plan(env.picture())
    rng = np.random.default_rng(5)
    worlds = [(determinize(env.model, env.game, rng), int(rng.integers(2**63))) for _ in range(16)]
    found, localized = detection._values(orders, worlds), success._values(orders, worlds)
    assert localized.sum() > 0 and (localized <= found).all() and localized.sum() < found.sum()


@pytest.mark.parametrize("kw, match", [({"score": "kills"}, "score must be one of: detection, success"),
                                       ({"score": "success"}, "score success is counted on sampled worlds: it needs "
                                                              "samples >= 1")])
def test_a_bad_score_is_refused(kw, match):
    with pytest.raises(ValueError, match=match):
        RolloutTeam(uavsearch.parallel_env("surveillance", 1), **kw)


@pytest.mark.parametrize("run, score", [("models/mappo-surveillance-1", "success"),
                                        ("models/mappo-plan4-advised", "detection")])
def test_lockstep_simulations_score_as_one_at_a_time(run, score):
    """On a learned base the candidates' simulations in all worlds are played together (one actor pass a step);
    each world's score is the one its simulation alone gives (with advice columns from forked advisors too), for
    the base's orders and for macro-actions to targets, on a state some steps into episode 10002."""
    from pathlib import Path

    from uavsearch import evaluation
    from uavsearch.game.determinize import determinize

    _, _, model = evaluation.load_run(Path(run))
    env = evaluation.model_env(model, evaluation.scenario_for_run(Path(run), "surveillance", 1), 1)
    team = RolloutTeam(env, seed=3, horizon=40, samples=6, base=run, candidates="targets", n_targets=3,
                       macro_steps=6, score=score)
    _play(env, team, 5, seed=10002)
    pic = env.picture()
    orders = team.policy.orders(env.game, env.advice)
    x, y = pic.red_pos[0]
    trials = [(orders, None)] + [(orders, {0: ((tx, ty), 6)}) for tx, ty in team._targets(pic, 0)]
    rng = np.random.default_rng(7)
    worlds = [(determinize(env.model, env.game, rng), int(rng.integers(2**63))) for _ in range(6)]
    together = team._values_many(trials, worlds)
    alone = np.array([[team._simulate(copy.deepcopy(g), o, np.random.default_rng(s), c) for g, s in worlds]
                      for o, c in trials])
    assert together.shape == (len(trials), 6) and np.array_equal(together, alone)
    assert 0 < alone.sum() < alone.size  # some worlds score and some do not: the comparison can fail



def test_a_screened_candidate_is_scored_on_the_screen_worlds_and_the_pick_on_all():
    """``screen`` S of ``samples`` N: every candidate on the first S worlds, then the base's order and the
    screen's best on the other N - S, the pick (and its departure test) on all N: a candidate best on the screen
    but no better than the base's on all N worlds is not played; with none better on the screen nothing more is
    simulated. The simulations are a table here (row 0 the base's orders, then the targets; a column a world)."""
    env = uavsearch.parallel_env("surveillance", 1)
    team = RolloutTeam(env, seed=3, horizon=4, samples=6, candidates="targets", n_targets=3, macro_steps=2, screen=2)
    env.reset(seed=10001)
    calls = []

    def decide(table):
        """UAV 0's decision at the first step (True: it leaves the base's order) and the calls made for it."""
        table = np.asarray(table, dtype=float)
        screened_best = int(np.argmax(table[:, :2].mean(axis=1)))

        def values_many(trials, worlds, buoys=None):
            calls.append((len(trials), len(worlds)))
            if len(trials) > 2:  # every run on the screen's worlds
                assert len(worlds) == 2
                return table[:len(trials), :2]
            assert len(worlds) == 4  # the base's order and the screen's best on the others
            return table[[0, screened_best], 2:]

        team.reset()
        calls.clear()
        team._values_many = values_many
        team.plan(env.picture())
        return 0 in team.hold, calls[:2] if len(calls) > 1 and calls[1] == (2, 4) else calls[:1]

    base, best, other = [0, 0, 0, 0, 0, 0], [1, 1, 1, 1, 1, 1], [0, 1, 0, 0, 0, 0]
    assert decide([base, other, best, other]) == (True, [(4, 2), (2, 4)])  # best on the screen and on all six
    # best on the screen (worlds 0-1), worse than the base's on all six: the base's order stays
    assert decide([base, [1, 1, -1, -1, -1, -1], other, other]) == (False, [(4, 2), (2, 4)])
    assert decide([best, other, other, other]) == (False, [(4, 2)])  # none above the base's on the screen


def _learned_env():
    from uavsearch import evaluation

    _, _, model = evaluation.load_run(LEARNED)
    return evaluation.model_env(model, evaluation.scenario_for_run(LEARNED, "surveillance", 1), 1)


LEARNED = Path(__file__).resolve().parents[1] / "models" / "mappo-surveillance-1"


def test_a_buoy_reserve_in_a_simulation_keeps_the_last_buoys_until_a_uav_reports():
    """The reserve's entry in a simulation's commitments: the helicopter's deploy switch is held off while it has at
    most K buoys and no UAV has reported (its other orders the base's), and the entry ends at the first UAV report."""
    env = _learned_env()
    team = RolloutTeam(env, seed=3, samples=2, base=str(LEARNED), candidates="none", buoy_reserve=2)
    env.reset(seed=10001)
    g, h = env.game.copy(), env.model.n_uavs
    deploy = [(0, [False, False])] * h + [(3, [False, True])]
    for left, held in [(3, False), (2, True), (1, True)]:
        g.buoys_count[0], orders, commit = left, list(deploy), {h: (None, 2)}
        team._fly_commits(g, orders, commit, 0)
        assert orders[h] == ((3, [False, False]) if held else deploy[h]) and h in commit
    g.first_uav_report_t, orders, commit = 4, list(deploy), {h: (None, 2)}
    team._fly_commits(g, orders, commit, 0)
    assert orders[h] == deploy[h] and commit == {}


def test_the_reserve_is_kept_where_its_simulations_are_better():
    """``buoy_reserve`` on a trained base (the UAVs on the base's orders, ``candidates: none``): at a step where the
    base's helicopter deploys one of its last K buoys before any UAV report, the order that keeps it replaces the
    base's where the reserve's simulations score higher (a table here), and not where they score lower; nothing is
    simulated at a step where the base keeps its buoys."""
    env = _learned_env()
    team = RolloutTeam(env, seed=3, samples=4, base=str(LEARNED), candidates="none", buoy_reserve=6)
    env.reset(seed=10001)
    h = env.model.n_uavs
    base = team.policy.orders(env.game, env.advice)
    calls = []

    def plan(deploy_values, keep_values, deploys=True):
        def values_many(trials, worlds, buoys=None):
            calls.append([commit.get(h) for _, commit in trials])
            return np.array([deploy_values, keep_values], dtype=float)
        team.reset()
        calls.clear()
        team._values_many = values_many
        team.policy.orders = lambda game, advice: [*base[:h], (base[h][0], [False, deploys])]
        return team.plan(env.picture())[h]

    assert plan([0, 1, 0, 1], [1, 1, 1, 1]) == (base[h][0], [False, False])
    assert calls == [[None, (None, 6)]]
    assert plan([1, 1, 1, 1], [0, 1, 0, 1]) == (base[h][0], [False, True])
    assert plan([0, 0, 0, 0], [1, 1, 1, 1], deploys=False) == (base[h][0], [False, False]) and calls == []
