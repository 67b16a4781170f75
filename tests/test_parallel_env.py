"""The PettingZoo ParallelEnv (and its AEC form): API conformance, determinism, validation, episode ends, and scripted
missions that use the true UUV position (read from ``env.game`` in the test only) to place the Red units."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

import uavsearch
from uavsearch.game import motion


LEVELS = (1, 2, 3)
ACTION_MODES = ("continuous", "discrete")
INFO_KEYS = {"detected", "localized", "neutralized", "success", "failed", "completion_min", "first_detection_min",
             "elapsed_min", "avoidance_overrides", "collisions"}


# -- PettingZoo's own checks ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("action_mode", ACTION_MODES)
@pytest.mark.parametrize("level", LEVELS)
@pytest.mark.parametrize("mode", uavsearch.MODES)
def test_parallel_api(mode, level, action_mode):
    parallel_api_test(uavsearch.parallel_env(mode, level, action_mode), num_cycles=100)


@pytest.mark.parametrize("action_mode", ACTION_MODES)
@pytest.mark.parametrize("level", LEVELS)
@pytest.mark.parametrize("mode", uavsearch.MODES)
def test_parallel_seed(mode, level, action_mode):
    parallel_seed_test(lambda: uavsearch.parallel_env(mode, level, action_mode), num_cycles=50)


def test_infos_of_equal_seeds_compare_equal():
    """PettingZoo's seed test compares infos with ==: a NaN in them ('not happened yet') never compares equal."""
    from gymnasium.utils.env_checker import data_equivalence

    _, i1 = uavsearch.parallel_env("surveillance").reset(seed=0)
    _, i2 = uavsearch.parallel_env("surveillance").reset(seed=0)
    nan_keys = sorted(k for k, v in i1["uav_0"].items() if isinstance(v, float) and math.isnan(v))
    assert data_equivalence(i1, i2), f"infos of equal seeds differ: NaN values in {nan_keys}"


@pytest.mark.parametrize("action_mode", ACTION_MODES)
def test_parallel_api_shared_spaces(action_mode):
    parallel_api_test(uavsearch.parallel_env("countermeasures", 1, action_mode, shared_spaces=True), num_cycles=100)


@pytest.mark.filterwarnings("ignore:Agents have different observation space sizes")
@pytest.mark.filterwarnings("ignore:Action space for each agent probably should be")
@pytest.mark.filterwarnings("ignore:Observations are different shapes")
@pytest.mark.parametrize("action_mode", ACTION_MODES)
def test_aec_api(action_mode):
    api_test(uavsearch.env("surveillance", 1, action_mode), num_cycles=100)


# -- spaces and state -------------------------------------------------------------------------------------------------
def test_spaces_are_the_same_object_every_call(small):
    env = small()
    for a in env.possible_agents:
        assert env.observation_space(a) is env.observation_space(a)
        assert env.action_space(a) is env.action_space(a)
    env.reset(seed=0)
    for a in env.possible_agents:
        assert env.observation_space(a) is env.observation_space(a)


def test_spaces_per_agent_type():
    env = uavsearch.parallel_env("surveillance", 1, "continuous")
    assert env.action_space("uav_0").shape == (3,) and env.action_space("helicopter_0").shape == (4,)
    assert env.observation_space("uav_0").shape[0] < env.observation_space("helicopter_0").shape[0]
    env = uavsearch.parallel_env("surveillance", 1, "discrete")
    np.testing.assert_array_equal(env.action_space("uav_0").nvec, [8, 2])
    np.testing.assert_array_equal(env.action_space("helicopter_0").nvec, [8, 2, 2])
    obs, _ = env.reset(seed=0)
    for a in env.agents:
        assert obs[a].shape == env.observation_space(a).shape and obs[a].dtype == np.float32
        assert env.observation_space(a).contains(obs[a])


@pytest.mark.parametrize("action_mode", ACTION_MODES)
def test_shared_spaces(action_mode):
    env = uavsearch.parallel_env("surveillance", 1, action_mode, shared_spaces=True)
    agents = env.possible_agents
    for a in agents[1:]:
        assert env.observation_space(a) == env.observation_space(agents[0])
        assert env.action_space(a) == env.action_space(agents[0])
    assert env.action_space("uav_0") == uavsearch.parallel_env("surveillance", 1, action_mode).action_space(
        "helicopter_0")
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        for a in agents:
            assert obs[a].shape == env.observation_space(a).shape
            expected = [1.0, 0.0] if a.startswith("uav") else [0.0, 1.0]
            np.testing.assert_array_equal(obs[a][:2], expected)
        obs, *_ = env.step({a: env.action_space(a).sample() for a in agents})
    # a UAV takes the helicopter's action and ignores its last component
    results = []
    for last in (0, 1):
        env.reset(seed=4)
        acts = {a: env.encode_action(a, 1, [True, bool(last)] if a.startswith("uav") else [False, False])
                for a in agents}
        results.append(env.step(acts))
    assert _same(results[0][0], results[1][0]) and _same(results[0][1], results[1][1])
    # the rest of a UAV row is its unshared observation, padded with zeros
    plain = uavsearch.parallel_env("surveillance", 1, action_mode)
    p_obs, _ = plain.reset(seed=3)
    s_obs, _ = env.reset(seed=3)
    n = p_obs["uav_0"].shape[0]
    np.testing.assert_array_equal(s_obs["uav_0"][2:2 + n], p_obs["uav_0"])
    assert not s_obs["uav_0"][2 + n:].any()
    np.testing.assert_array_equal(s_obs["helicopter_0"][2:], p_obs["helicopter_0"])


@pytest.mark.parametrize("mode", uavsearch.MODES)
def test_state_matches_state_space(mode):
    env = uavsearch.parallel_env(mode, 2)
    with pytest.raises(RuntimeError):
        env.state()
    env.reset(seed=1)
    for _ in range(10):
        s = env.state()
        assert s.shape == env.state_space.shape and s.dtype == np.float32
        assert env.state_space.contains(s)
        if not env.agents:
            break
        env.step({a: env.action_space(a).sample() for a in env.agents})


def test_state_starts_with_positions_and_carries_elapsed_time(small):
    env = small()
    env.reset(seed=0)
    s0 = env.state()
    sc = env.scenario
    pos = s0[:2 * 3].reshape(3, 2) * (sc.width_km, sc.height_km)
    np.testing.assert_allclose(pos, [[5.0, 1.0], [5.0, 5.0], [5.0, 9.0]], atol=1e-4)  # the formation at red_start
    elapsed = 2 * 3 + 3 + 2  # after positions, energies, B / B0 and T / T0
    assert s0[elapsed] == 0.0
    for k in range(1, 4):
        env.step(_valid(env))
        assert env.state()[elapsed] == pytest.approx(k / sc.n_steps)
    # the rest is the pooled belief over its maximum
    coarse = env.state()[elapsed + 1:]
    pool = sc.state_pool_cells
    assert coarse.size == -(-sc.nx // pool) * -(-sc.ny // pool)
    assert coarse.max() == pytest.approx(1.0)


# -- determinism -------------------------------------------------------------------------------------------------------
def _rollout(env, seed, n_steps, action_seed=0):
    obs, infos = env.reset(seed=seed)
    rng = np.random.default_rng(action_seed)
    out = [(obs, None, infos)]
    for _ in range(n_steps):
        if not env.agents:
            break
        acts = {}
        for a in env.agents:
            sp = env.action_space(a)
            acts[a] = (rng.uniform(-1, 1, sp.shape).astype(np.float32) if env.action_mode == "continuous"
                       else rng.integers(0, sp.nvec))
        obs, rew, _, _, infos = env.step(acts)
        out.append((obs, rew, infos))
    return out


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, np.ndarray):
        return a.shape == b.shape and bool(np.array_equal(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


@pytest.mark.parametrize("mode", uavsearch.MODES)
def test_same_seed_gives_the_same_episode(mode, small):
    noisy = {"uav": {"camera": {"pfa": 0.2}}}  # frequent reports, so the random stream matters
    r1 = _rollout(small(mode, 2, **noisy), 123, 40)
    r2 = _rollout(small(mode, 2, **noisy), 123, 40)
    assert len(r1) == len(r2)
    for (o1, w1, i1), (o2, w2, i2) in zip(r1, r2):
        assert _same(o1, o2) and _same(w1, w2) and _same(i1, i2)


def test_different_seeds_give_different_episodes(small):
    noisy = {"uav": {"camera": {"pfa": 0.2}}}
    r1 = _rollout(small("surveillance", **noisy), 1, 30)
    r2 = _rollout(small("surveillance", **noisy), 2, 30)
    assert not all(_same(o1, o2) for (o1, _, _), (o2, _, _) in zip(r1, r2))
    assert not all(_same(w1, w2) for (_, w1, _), (_, w2, _) in zip(r1, r2))


def test_reset_without_a_seed_continues_the_random_stream(small):
    env = small("surveillance", uav={"camera": {"pfa": 0.2}})
    first = _rollout(env, 7, 30)
    second = _rollout(env, None, 30)
    assert not all(_same(o1, o2) for (o1, _, _), (o2, _, _) in zip(first, second))
    again = _rollout(env, 7, 30)  # a seed starts the stream again
    assert all(_same(o1, o2) for (o1, _, _), (o2, _, _) in zip(first, again))


# -- action validation ---------------------------------------------------------------------------------------------
def _valid(env):
    return {a: env.encode_action(a, 0, []) for a in env.agents}


@pytest.mark.parametrize(
    "agent, action",
    [("uav_0", [0.5, 0.5]), ("uav_1", np.zeros((1, 3))), ("helicopter_0", [0.0, 0.0, 0.0]),
     ("uav_0", [float("nan"), 0.0, 0.0]), ("helicopter_0", [0.0, 0.0, 0.0, float("nan")]),
     ("uav_1", [1.5, 0.0, 0.0]), ("helicopter_0", [0.0, -1.2, 0.0, 0.0]), ("uav_0", [0.0, 0.0, float("inf")])],
)
def test_bad_continuous_actions_name_the_agent(small, agent, action):
    env = small()
    env.reset(seed=0)
    acts = _valid(env)
    acts[agent] = action
    with pytest.raises(ValueError, match=agent):
        env.step(acts)
    # nothing happened: the next valid step is the first
    _, _, _, _, infos = env.step(_valid(env))
    assert infos["uav_0"]["elapsed_min"] == env.scenario.step_min


@pytest.mark.parametrize(
    "agent, action",
    [("uav_0", [8, 0]), ("uav_0", [-1, 0]), ("uav_1", [0, 2]), ("helicopter_0", [0, 0, 3]), ("uav_0", [1.0, 0.0]),
     ("helicopter_0", np.array([1.0, 0.0, 1.0])), ("uav_1", [3]), ("helicopter_0", [0, 1])],
)
def test_bad_discrete_actions_name_the_agent(small, agent, action):
    env = small(action_mode="discrete")
    env.reset(seed=0)
    acts = _valid(env)
    acts[agent] = action
    with pytest.raises(ValueError, match=agent):
        env.step(acts)


def test_missing_and_unknown_agents_are_named(small):
    env = small()
    env.reset(seed=0)
    acts = _valid(env)
    del acts["uav_1"]
    with pytest.raises(ValueError, match="uav_1"):
        env.step(acts)
    acts = _valid(env)
    acts["uav_7"] = acts["uav_0"]
    with pytest.raises(ValueError, match="uav_7"):
        env.step(acts)
    acts = _valid(env)
    acts["drone"] = acts.pop("uav_0")
    with pytest.raises(ValueError, match="drone") as info:
        env.step(acts)
    assert "uav_0" in str(info.value)
    with pytest.raises(ValueError, match="must be a dict"):
        env.step(list(_valid(env).values()))


def test_continuous_actions_accept_the_bounds_and_lists(small):
    env = small()
    env.reset(seed=0)
    env.step({"uav_0": [1.0, -1.0, 1.0], "uav_1": (0, 0, 0), "helicopter_0": np.array([-1.0, 1.0, -1.0, -1.0])})


def test_bad_constructor_arguments():
    with pytest.raises(ValueError, match="action_mode"):
        uavsearch.parallel_env("surveillance", action_mode="hybrid")
    with pytest.raises(ValueError, match="render_mode"):
        uavsearch.parallel_env("surveillance", render_mode="ascii")


def test_step_after_the_episode_ended_raises(small):
    env = small(t_max_min=1.0)  # two steps
    env.reset(seed=0)
    for _ in range(2):
        _, _, terms, truncs, _ = env.step(_valid(env))
    assert all(truncs.values()) and not any(terms.values())
    assert env.agents == []
    with pytest.raises(RuntimeError):
        env.step({a: env.encode_action(a, 0, []) for a in env.possible_agents})
    env.reset(seed=0)
    env.step(_valid(env))  # a reset starts a new episode


# -- infos and episode ends -------------------------------------------------------------------------------------------
def test_infos_carry_the_mission_events(small):
    env = small("countermeasures")
    _, infos = env.reset(seed=0)
    for a in env.possible_agents:
        assert INFO_KEYS <= set(infos[a])
        i = infos[a]
        assert i["detected"] is False and i["localized"] is False and i["neutralized"] is False
        assert i["completion_min"] is None and i["first_detection_min"] is None  # None (not NaN) until the event
        assert i["elapsed_min"] == 0.0
    _, _, _, _, infos = env.step(_valid(env))
    assert INFO_KEYS <= set(infos["helicopter_0"]) and infos["helicopter_0"]["elapsed_min"] == 0.5


def _head_west(env):
    return {a: env.encode_action(a, env.scenario.n_headings // 2, []) for a in env.agents}


@pytest.mark.parametrize("mode, level", [("surveillance", 1), ("surveillance", 3), ("countermeasures", 1)])
@pytest.mark.parametrize("action_mode", ACTION_MODES)
def test_an_idle_team_far_from_the_uuv_is_truncated_at_t_max(mode, level, action_mode):
    env = uavsearch.parallel_env(mode, level, action_mode)
    env.reset(seed=0)
    steps = 0
    while env.agents:
        _, _, terms, truncs, infos = env.step(_head_west(env))
        steps += 1
        assert not any(terms.values())
    assert steps == env.scenario.n_steps
    assert all(truncs.values())
    i = infos["uav_0"]
    assert i["success"] is False and i["localized"] is False and i["neutralized"] is False
    assert i["elapsed_min"] == pytest.approx(env.scenario.t_max_min)
    assert i["completion_min"] is None


def test_interception_fails_when_the_uuv_reaches_the_protected_point():
    env = uavsearch.parallel_env("interception", 1)
    env.reset(seed=0)
    steps = 0
    while env.agents:
        _, _, terms, truncs, infos = env.step(_head_west(env))
        steps += 1
    assert all(terms.values()) and not any(truncs.values())
    assert steps < env.scenario.n_steps
    assert infos["uav_0"]["failed"] is True and infos["uav_0"]["success"] is False
    u, (px, py) = env.game.uuv, env.scenario.protected_point_km
    assert math.hypot(u.x - px, u.y - py) <= env.scenario.protect_radius_km


def test_countermeasures_without_weapons_left_terminates_without_success(small):
    env = small("countermeasures", red_start_km=[1.0, 5.0], datum_km=[18.0, 5.0], intel_error_km=0.5)
    env.reset(seed=0)
    t0 = env.scenario.helicopter.torpedoes
    for k in range(t0):
        obs, _, terms, _, infos = env.step({"uav_0": env.encode_action("uav_0", 4, []),
                                            "uav_1": env.encode_action("uav_1", 4, []),
                                            "helicopter_0": env.encode_action("helicopter_0", 4, [True, False])})
        assert obs["helicopter_0"][-1] == pytest.approx((t0 - k - 1) / t0)  # T / T0 in the helicopter's observation
    assert all(terms.values())
    assert infos["helicopter_0"]["neutralized"] is False and infos["helicopter_0"]["success"] is False
    assert env.agents == []


# -- scripted missions: the test reads the true UUV position to place the units ---------------------------------------
def _unit_pos(env, k):
    sc = env.scenario
    s = env.state()
    return float(s[2 * k]) * sc.width_km, float(s[2 * k + 1]) * sc.height_km


def _best_heading(env, k, target, step_km):
    """The heading whose move takes unit k closest to ``target``, and that distance."""
    x, y = _unit_pos(env, k)
    sc = env.scenario
    best = None
    for h, (vx, vy) in enumerate(motion.heading_vectors(sc.n_headings).tolist()):
        nx = min(max(x + vx * step_km, 0.0), sc.width_km)
        ny = min(max(y + vy * step_km, 0.0), sc.height_km)
        d = math.hypot(nx - target[0], ny - target[1])
        if best is None or d < best[1]:
            best = (h, d)
    return best


@pytest.mark.parametrize("seed", range(5))
def test_a_buoy_dropped_on_the_uuv_localizes_it(small, seed):
    env = small("surveillance")
    sc = env.scenario
    heli = sc.n_uavs
    step_km = sc.helicopter.speed_kmh * sc.step_min / 60.0
    env.reset(seed=seed)
    dropped_at = None
    for t in range(sc.n_steps):
        u = env.game.uuv  # ground truth, read by the test only
        h, d = _best_heading(env, heli, (u.x, u.y), step_km)
        deploy = dropped_at is None and d < 1.0
        if dropped_at is not None:
            h = sc.n_headings // 2  # fly away west
        acts = {a: env.encode_action(a, sc.n_headings // 2, []) for a in env.agents if a.startswith("uav")}
        acts["helicopter_0"] = env.encode_action("helicopter_0", h, [False, deploy])
        obs, rew, terms, truncs, infos = env.step(acts)
        if deploy:
            dropped_at = t
            assert obs["helicopter_0"][-2] == pytest.approx((sc.helicopter.sonar_buoys - 1) / sc.helicopter.sonar_buoys)
        if not env.agents:
            break
    assert dropped_at is not None
    assert all(terms.values()) and not any(truncs.values())
    i = infos["uav_0"]
    assert i["localized"] is True and i["success"] is True and i["detected"] is True
    assert t - dropped_at <= 4  # within a few looks of pd = 0.8
    assert i["completion_min"] == pytest.approx((t + 1) * sc.step_min) == pytest.approx(i["elapsed_min"])
    assert i["first_detection_min"] <= i["completion_min"]
    # the localization bonus is paid to every agent on that step
    bonus = sc.reward.target * sc.reward.localize_bonus
    assert all(r > bonus - 0.1 for r in rew.values())


def test_a_weapon_released_over_the_uuv_usually_neutralizes_it(small):
    hits, releases = 0, 0
    for seed in range(20):
        env = small("countermeasures", helicopter={"speed_kmh": 40.0})  # slow enough to sit right over the UUV
        sc = env.scenario
        heli = sc.n_uavs
        step_km = sc.helicopter.speed_kmh * sc.step_min / 60.0
        env.reset(seed=seed)
        prev = None
        while env.agents:
            u = env.game.uuv  # ground truth, read by the test only
            target = (u.x, u.y) if prev is None else (2 * u.x - prev[0], 2 * u.y - prev[1])  # where it goes next
            prev = (u.x, u.y)
            h, d = _best_heading(env, heli, target, step_km)
            release = d < 0.2
            acts = {a: env.encode_action(a, sc.n_headings // 2, []) for a in env.agents if a.startswith("uav")}
            acts["helicopter_0"] = env.encode_action("helicopter_0", h, [release, False])
            _, _, terms, _, infos = env.step(acts)
            if release:
                releases += 1
                x, y = _unit_pos(env, heli)
                assert math.hypot(x - env.game.uuv.x, y - env.game.uuv.y) < 0.35
                i = infos["helicopter_0"]
                hits += i["neutralized"]
                if i["neutralized"]:
                    assert all(terms.values()) and i["success"] is True
                    assert i["completion_min"] == i["elapsed_min"]
                else:
                    assert not any(terms.values())  # torpedoes are left
                break  # one release per episode
    assert releases == 20
    assert hits >= 15  # P_kill = 0.9 exp(-d^2 / (2 0.7^2)) is about 0.85 at d = 0.25 km


def test_a_weapon_released_far_from_the_uuv_misses(small):
    for seed in range(10):
        env = small("countermeasures", red_start_km=[1.0, 5.0], datum_km=[18.0, 5.0], intel_error_km=0.5)
        env.reset(seed=seed)
        acts = {a: env.encode_action(a, 4, []) for a in env.agents}
        acts["helicopter_0"] = env.encode_action("helicopter_0", 4, [True, False])
        _, _, terms, _, infos = env.step(acts)
        assert infos["helicopter_0"]["neutralized"] is False
        assert not any(terms.values())


@pytest.mark.parametrize("mode", ["surveillance", "countermeasures"])
def test_obs_advice_is_the_greedy_order_and_following_it_replays_greedy(mode):
    """With ``obs_advice`` the four advice columns are the greedy team's order: a policy that plays them as its
    action plays greedy's episode exactly (same steps, rewards and events)."""
    from uavsearch.evaluation import run_episode
    from uavsearch.game import world
    from uavsearch.teams import make_team

    advised = uavsearch.parallel_env(mode, 1, shared_spaces=True, obs_advice=True)
    plain = uavsearch.parallel_env(mode, 1, shared_spaces=True)
    assert advised.observation_space("uav_0").shape[0] == plain.observation_space("uav_0").shape[0] + world.ADVICE_DIM
    sc = advised.scenario
    start = 2 + 3 + sc.obs_patch_cells**2 + world.context_dim(plain.scenario)  # after the knowledge context

    class FollowTheAdvice:
        def predict(self, obs, episode_start=None, deterministic=True, state=None):
            return {a: o[start:start + world.ADVICE_DIM] for a, o in obs.items()}, None

    for seed in range(3):
        followed = run_episode(advised, FollowTheAdvice(), seed)
        greedy = run_episode(plain, make_team("greedy", plain, seed=0), seed)
        assert followed == greedy
    # the columns are a continuous action: a unit heading (cos, sin) and switches at +-0.5
    obs, _ = advised.reset(seed=0)
    for o in obs.values():
        adv = o[start:start + world.ADVICE_DIM]
        assert math.hypot(adv[0], adv[1]) == pytest.approx(1.0, abs=1e-6)
        assert set(np.round(adv[2:], 6)) <= {-0.5, 0.5}


def test_the_advisors_helicopter_is_the_scenarios_and_after_a_report_its_orders_are_the_plan_teams():
    """``advisor`` sets the advising greedy team's helicopter: following the advice replays greedy with those settings
    (not greedy's defaults), and once the plan team with the same helicopter hands over at a UAV's report, the
    advice columns are its orders for every unit, the teacher's play a student distilled from it sees."""
    from uavsearch.evaluation import run_episode
    from uavsearch.game import actions as act
    from uavsearch.game import world
    from uavsearch.teams import make_team
    from uavsearch.teams.plan import PlanTeam

    heli = dict(helicopter_waits="uav", buoy_drop="cover", late_buoys=[26, 28])
    advised = uavsearch.parallel_env("surveillance", 1, shared_spaces=True, obs_advice=True,
                                     advisor=dict(heli, search_buoys=4))
    assert advised.scenario.advisor.search_buoys == 4
    plain = uavsearch.parallel_env("surveillance", 1, shared_spaces=True)
    lo, hi = world.advice_columns(advised.scenario, True)

    class FollowTheAdvice:
        def predict(self, obs, episode_start=None, deterministic=True, state=None):
            return {a: o[lo:hi] for a, o in obs.items()}, None

    differs = 0
    for seed in range(3):
        followed = run_episode(advised, FollowTheAdvice(), seed)
        assert followed == run_episode(plain, make_team("greedy", plain, seed=0, search_buoys=4, **heli), seed)
        differs += followed != run_episode(plain, make_team("greedy", plain, seed=0), seed)
    assert differs  # the settings are not greedy's defaults
    teacher = PlanTeam(advised, path="surveillance-1-4buoys-late", **heli)
    after = 0
    for seed in range(10000, 10012):
        obs, _ = advised.reset(seed=seed)
        teacher.reset()
        while advised.agents:
            orders = teacher.plan(advised.picture())
            if teacher.handed_over:
                for (h, sw), a in zip(orders, advised.possible_agents):
                    want = act.encode(h, sw, "continuous", advised.scenario.n_headings, world.ADVICE_DIM)
                    np.testing.assert_allclose(obs[a][lo:hi], want, atol=1e-6)
                    after += 1
            obs, *_ = advised.step({a: advised.encode_action(a, h, sw)
                                    for (h, sw), a in zip(orders, advised.possible_agents)})
    assert after > 30  # some of the 12 episodes had a UAV report


def test_obs_advice_off_leaves_the_observation_unchanged(small):
    env, ref = small(obs_advice=False), small()
    a, _ = env.reset(seed=4)
    b, _ = ref.reset(seed=4)
    assert all(np.array_equal(a[k], b[k]) for k in a)


def test_parallel_api_with_obs_advice(small):
    parallel_api_test(small("countermeasures", obs_advice=True), num_cycles=200)


def test_the_env_knows_no_team_its_advisor_is_given():
    """The layers stay one-way: the env and the game import no team; an ``obs_advice`` env built without an
    advisor is a clear error, and ``uavsearch.parallel_env`` gives it the greedy team."""
    import ast
    from pathlib import Path

    from uavsearch.envs.parallel import SearchParallelEnv
    from uavsearch.teams.greedy import GreedyTeam

    root = Path(uavsearch.__file__).parent
    for path in [root / "envs" / "parallel.py", *sorted((root / "game").glob("*.py"))]:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [node.module or ""] if isinstance(node, ast.ImportFrom) else [a.name for a in node.names]
                assert not any(n.startswith("uavsearch.teams") for n in names), (path.name, names)
    with pytest.raises(ValueError, match="obs_advice: true needs an advisor"):
        SearchParallelEnv("surveillance", 1, obs_advice=True)
    env = uavsearch.parallel_env("surveillance", 1, obs_advice=True)
    env.reset(seed=0)
    assert isinstance(env._advisor, GreedyTeam)


def test_before_a_true_detection_the_team_sees_nothing_of_the_uuv():
    """What any team can know before its first true detection does not depend on the UUV: two games on one seed,
    the second given another episode's UUV (its start, route and so its evasion), give the same observations, global
    state and rewards at every step until either has a true detection, false reports included. So until then a team
    flies one path per history of false alarms whatever the UUV does: the premise of the open-loop bound on any
    team's detection (docs/results.md, "What any team can detect")."""
    from uavsearch.teams import make_team

    steps = reports = 0
    for seed in range(10000, 10030):
        a, b = uavsearch.parallel_env("surveillance", 1), uavsearch.parallel_env("surveillance", 1)
        obs_a, _ = a.reset(seed=seed)
        obs_b, _ = b.reset(seed=seed)
        other = uavsearch.parallel_env("surveillance", 1)
        other.reset(seed=seed + 500)
        g = b.game
        g.uuv, g.route = other.game.uuv, other.game.route.copy()
        assert (g.uuv.x, g.uuv.y) != (a.game.uuv.x, a.game.uuv.y)
        team = make_team("greedy", a)
        team.reset()
        while a.agents and b.agents and not (a.game.detected or b.game.detected):
            assert all(np.array_equal(obs_a[k], obs_b[k]) for k in a.agents)
            assert np.array_equal(a.state(), b.state())
            actions, _ = team.predict(obs_a)
            obs_a, rew_a, *_ = a.step(actions)
            obs_b, rew_b, *_ = b.step(actions)
            if not (a.game.detected or b.game.detected):
                assert rew_a == rew_b
            steps += 1
            reports += bool(a.game.reports) and not a.game.detected
    assert steps > 400 and reports > 0
