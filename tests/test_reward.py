"""Reward terms, alone and as the environment pays them."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from uavsearch.game import reward

from conftest import small_overrides

import uavsearch

BONUS = dict(detect_bonus=0.5, localize_bonus=1.0, neutralize_bonus=2.0)


def test_event_bonus_each_event():
    assert reward.event_bonus(False, False, False, **BONUS) == 0.0
    assert reward.event_bonus(True, False, False, **BONUS) == pytest.approx(0.5)
    assert reward.event_bonus(False, True, False, **BONUS) == pytest.approx(1.0)
    assert reward.event_bonus(False, False, True, **BONUS) == pytest.approx(2.0)
    for ev in itertools.product((False, True), repeat=3):
        assert reward.event_bonus(*ev, **BONUS) == pytest.approx(0.5 * ev[0] + 1.0 * ev[1] + 2.0 * ev[2])


def test_agent_reward_weights_each_term():
    l1, l2, l3, l4 = 5.0, 0.1, 1.0, 2.0
    assert reward.agent_reward(1.0, 0.0, 0.0, 0.0, l1, l2, l3, l4) == pytest.approx(5.0)
    assert reward.agent_reward(0.0, 1.0, 0.0, 0.0, l1, l2, l3, l4) == pytest.approx(0.1)
    assert reward.agent_reward(0.0, 0.0, 1.0, 0.0, l1, l2, l3, l4) == pytest.approx(-1.0)
    assert reward.agent_reward(0.0, 0.0, 0.0, 1.0, l1, l2, l3, l4) == pytest.approx(-2.0)
    assert reward.agent_reward(0.3, 0.7, 0.02, 2.0, l1, l2, l3, l4) == pytest.approx(5 * 0.3 + 0.1 * 0.7 - 0.02 - 4.0)
    assert reward.agent_reward(0.3, 0.7, 0.02, 2.0, 0.0, 0.0, 0.0, 0.0) == 0.0


# -- as the environment pays them -------------------------------------------------------------------------------------
ONLY = {k: {"target": 0.0, "explore": 0.0, "execution": 0.0, "collision": 0.0, k: 1.0}
        for k in ("target", "explore", "execution", "collision")}


def _env(term, **extra):
    return uavsearch.parallel_env("surveillance", 1, "discrete", **small_overrides(reward=ONLY[term], **extra))


def _act(env, heading, mad=0):
    return {a: [heading, mad] if a.startswith("uav") else [heading, 0, 0] for a in env.agents}


def test_execution_cost_is_time_plus_fuel():
    env = _env("execution")
    env.reset(seed=0)
    sc = env.scenario
    _, r, *_ = env.step(_act(env, 4))
    assert r["uav_0"] == pytest.approx(-(sc.step_min / sc.t_max_min + sc.step_min / sc.uav.endurance_min))
    assert r["helicopter_0"] == pytest.approx(
        -(sc.step_min / sc.t_max_min + sc.step_min / sc.helicopter.endurance_min))
    _, r, *_ = env.step(_act(env, 4, mad=1))  # MAD on burns mad_extra_burn more fuel
    assert r["uav_1"] == pytest.approx(
        -(sc.step_min / sc.t_max_min + sc.step_min / sc.uav.endurance_min * (1 + sc.uav.mad_extra_burn)))


def test_collision_cost_counts_the_other_units_within_d_col():
    env = _env("collision", formation_spacing_km=0.0, collision_avoidance=False)
    env.reset(seed=0)
    # all three start at one point; after a step east the UAVs are together and the faster helicopter 1/3 km ahead
    _, r, _, _, infos = env.step(_act(env, 0))
    assert r == pytest.approx({"uav_0": -2.0, "uav_1": -2.0, "helicopter_0": -2.0})
    assert [infos[a]["collisions"] for a in env.possible_agents] == [2, 2, 2]
    _, r, _, _, infos = env.step(_act(env, 0))  # now 2/3 km: the helicopter is clear
    assert r == pytest.approx({"uav_0": -1.0, "uav_1": -1.0, "helicopter_0": 0.0})


def test_collision_avoidance_keeps_the_team_apart():
    env = _env("collision", formation_spacing_km=0.0, collision_avoidance=True)
    env.reset(seed=0)
    _, r, _, _, infos = env.step(_act(env, 0))
    assert infos["uav_0"]["avoidance_overrides"] == 2  # uav_1 and the helicopter turn away from uav_0
    assert r == {"uav_0": 0.0, "uav_1": 0.0, "helicopter_0": 0.0}


def test_exploration_pays_fresh_ground_and_evaporates():
    env = _env("explore")
    env.reset(seed=0)
    _, r, *_ = env.step(_act(env, 0))  # east
    assert r["uav_0"] == pytest.approx(1.0) and r["uav_1"] == pytest.approx(1.0)
    assert r["helicopter_0"] == 0.0  # no search sensor of its own
    # uav_0 flies (5, 1) -> (6.5, 1) -> (5, 1) -> (6.5, 1); its 3 x 3 camera box is centred on cell column 6, then 5,
    # then 6 again: of the last box's three columns, 5 and 6 were sensed one step ago and 7 two steps ago
    env.step(_act(env, 4))
    _, r, *_ = env.step(_act(env, 0))
    decay = (1.0 - env.scenario.reward.pheromone_evaporation_per_min) ** env.scenario.step_min
    assert r["uav_0"] == pytest.approx((2 * (1.0 - decay) + (1.0 - decay**2)) / 3.0, abs=1e-6)


def test_target_term_is_the_covered_probability():
    env = _env("target")
    env.reset(seed=0)
    # uav_0 (5, 1) flies east towards the datum (10, 5), uav_1 (5, 9) west away from it: mirror images in y
    _, r, *_ = env.step({"uav_0": [0, 0], "uav_1": [4, 0], "helicopter_0": [4, 0, 0]})
    assert r["helicopter_0"] == 0.0  # no buoys in the water
    assert 0.0 < r["uav_1"] < r["uav_0"] < env.scenario.uav.camera.pd
    env.reset(seed=0)
    _, r_mad, *_ = env.step({"uav_0": [0, 1], "uav_1": [4, 0], "helicopter_0": [4, 0, 0]})
    assert r_mad["uav_0"] > r["uav_0"]  # the MAD adds detection probability
    assert r_mad["uav_1"] == pytest.approx(r["uav_1"])


def test_detection_gain_sums_to_the_cumulative_detection_probability():
    from uavsearch.game.reward import detection_gain

    undetected, total = 1.0, 0.0
    for cover in ([0.2, 0.1, 0.0], [0.3, 0.0, 0.1], [0.5, 0.4, 0.3]):
        gain, new = detection_gain(np.array(cover), undetected)
        assert gain.tolist() == pytest.approx([c * undetected for c in cover])
        total += sum(gain)
        undetected = new
    # U = (1 - 0.3)(1 - 0.4)(1 - 1.0): the team detected for sure by the third step; the gains sum to P(detected)
    assert undetected == pytest.approx(0.0)
    assert total == pytest.approx(0.3 + 0.7 * 0.4 + 0.7 * 0.6 * 1.2)
    gain, new = detection_gain(np.array([0.1]), 0.0)
    assert (gain.tolist(), new) == ([0.0], 0.0)  # nothing left to gain once detection is certain


def test_event_gain_stops_with_each_agents_event():
    cover = np.array([0.1, 0.2, 0.3])  # two UAVs, then the helicopter
    assert reward.event_gain(cover, 2, detected=False, localized=False).tolist() == cover.tolist()
    assert reward.event_gain(cover, 2, detected=True, localized=False).tolist() == [0.0, 0.0, 0.3]
    assert reward.event_gain(cover, 2, detected=True, localized=True).tolist() == [0.0, 0.0, 0.0]


def test_event_gain_sums_to_the_events_probability():
    """A still UUV, one sensor over three of ten cells: the P_i of the Bayes filter, paid until the detection, have
    the expectation of the detection's probability, mass(footprint) (1 - (1 - pd)^T)."""
    import numpy as np

    from uavsearch.game import belief as bf

    pd, steps = 0.5, 6
    b = np.full((1, 10), 0.1)
    kernel = np.full((1, 3), 1 - pd)
    expected_paid, survive = 0.0, 1.0
    for _ in range(steps):
        p = reward.event_gain(np.array([pd * float(b[0, :3].sum())]), 1, detected=False, localized=False)[0]
        expected_paid += survive * p  # paid on this step only on paths where it has not happened yet
        survive *= 1 - p
        bf.apply_miss(b, 0, 0, kernel)
        bf.normalize(b)
    assert expected_paid == pytest.approx(0.3 * (1 - (1 - pd) ** steps))


def test_team_share_mixes_each_reward_with_the_team_mean():
    from uavsearch.game.reward import share

    r = np.array([1.0, 0.0, -2.0])
    assert share(r, 0.0).tolist() == r.tolist()
    assert share(r, 1.0).tolist() == pytest.approx([-1 / 3] * 3)
    assert share(r, 0.5).tolist() == pytest.approx([(1.0 - 1 / 3) / 2, -1 / 6, (-2.0 - 1 / 3) / 2])
    assert share(r, 0.3).sum() == pytest.approx(r.sum())  # the team's total is kept


def test_team_share_in_the_env_gives_every_agent_the_team_mean():
    import uavsearch

    own = uavsearch.parallel_env("surveillance", 1)
    shared = uavsearch.parallel_env("surveillance", 1, reward={"team_share": 1.0})
    own.reset(seed=2)
    shared.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(10):
        acts = {a: rng.uniform(-1, 1, own.action_space(a).shape).astype(np.float32) for a in own.agents}
        _, r_own, *_ = own.step(acts)
        _, r_shared, *_ = shared.step(acts)
        mean = sum(r_own.values()) / len(r_own)
        assert list(r_shared.values()) == pytest.approx([mean] * len(r_own))
