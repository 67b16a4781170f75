"""uavsearch/game/world.py: the knowledge context in the observation, and the price of expendables in C_exec."""

from __future__ import annotations

import numpy as np
import pytest

import uavsearch
from uavsearch.config import ConfigError
from uavsearch.game import world


def _concentrate(env, cell):
    """Put all the belief on one cell (the team 'knows' where the UUV is)."""
    m, g = env.model, env.game
    g.belief_buf[:] = 0.0
    g.belief_buf[cell[0] + m.pad, cell[1] + m.pad] = 1.0
    g.belief_scale = 1.0


def test_context_points_at_the_belief_peak():
    env = uavsearch.parallel_env("surveillance", 1)
    env.reset(seed=0)
    m, g = env.model, env.game
    sc = env.scenario
    _concentrate(env, (62, 30))  # the cell whose centre is (62.5, 30.5) km
    obs = world.observe(m, g, shared=False)
    mc, bl = sc.obs_context_cells, sc.obs_context_block_cells
    start = 3 + sc.obs_patch_cells**2
    for k, (x, y) in enumerate(g.red_pos.tolist()):
        ctx = obs[k, start:start + m.ctx_dim]
        patch = ctx[:mc * mc].reshape(mc, mc)
        ui, uj = g.red_cells[k]
        # the peak's block, relative to the unit's block, lies at the centre plus the block offset (if in view)
        di, dj = 62 // bl - ui // bl, 30 // bl - uj // bl
        if abs(di) <= mc // 2 and abs(dj) <= mc // 2:
            assert patch[mc // 2 + di, mc // 2 + dj] == pytest.approx(1.0)
            assert patch.sum() == pytest.approx(1.0)
        else:
            assert patch.sum() == 0.0
        dx, dy, mass, elapsed = ctx[mc * mc:]
        assert dx == pytest.approx((62.5 - x) / sc.width_km, abs=1e-6)
        assert dy == pytest.approx((30.5 - y) / sc.height_km, abs=1e-6)
        assert mass == pytest.approx(1.0)
        assert elapsed == 0.0


def test_context_mass_and_time_follow_the_game():
    env = uavsearch.parallel_env("surveillance", 1)
    env.reset(seed=0)
    start = 3 + env.scenario.obs_patch_cells**2 + env.scenario.obs_context_cells**2
    obs, *_ = env.step({a: env.action_space(a).sample() * 0 for a in env.agents})
    row = obs["uav_0"][start:start + 4]
    # the prior's mass within 2 km (a 5 x 5 box) of its peak: a small share of a 5.8 km Gaussian, not all of it
    assert 0.0 < row[2] < 0.3
    assert row[3] == pytest.approx(1 / env.scenario.n_steps)


def test_context_off_gives_table_3_row():
    on = uavsearch.parallel_env("surveillance", 1)
    off = uavsearch.parallel_env("surveillance", 1, obs_context_cells=0)
    n = len(off.possible_agents)
    assert off.observation_space("uav_0").shape == (3 + 11 * 11 + 3 * (n - 1),)
    assert on.observation_space("uav_0").shape[0] - off.observation_space("uav_0").shape[0] == 5 * 5 + 4
    # the Table 3 fields are the same with the context on and off
    a, _ = on.reset(seed=3)
    b, _ = off.reset(seed=3)
    cut = 3 + 121
    np.testing.assert_array_equal(a["helicopter_0"][:cut], b["helicopter_0"][:cut])
    np.testing.assert_array_equal(a["helicopter_0"][cut + 29:], b["helicopter_0"][cut:])


def test_even_context_size_is_rejected():
    with pytest.raises(ConfigError, match="obs_context_cells"):
        uavsearch.parallel_env("surveillance", 1, obs_context_cells=4)


@pytest.mark.parametrize("stores", [0.0, 1.0, 3.0])
def test_a_dropped_buoy_costs_its_share_of_the_stores(stores):
    """With only C_exec in the reward, dropping one of B0 buoys costs l3 * stores / B0 more than not dropping."""
    kw = dict(reward={"target": 0.0, "explore": 0.0, "collision": 0.0, "stores": stores})
    rewards = []
    for deploy in (False, True):
        env = uavsearch.parallel_env("surveillance", 1, action_mode="discrete", **kw)
        env.reset(seed=1)
        acts = {a: np.array([0, 0] if a.startswith("uav") else [0, 0, int(deploy)]) for a in env.agents}
        _, r, *_ = env.step(acts)
        assert env.game.buoys_left[0] == env.scenario.helicopter.sonar_buoys - deploy
        rewards.append(r)
    b0 = env.scenario.helicopter.sonar_buoys
    assert rewards[0]["helicopter_0"] - rewards[1]["helicopter_0"] == pytest.approx(stores / b0)
    assert rewards[0]["uav_0"] == pytest.approx(rewards[1]["uav_0"])  # a UAV pays nothing for the helicopter's stores


@pytest.mark.parametrize("mode", ["surveillance", "interception", "countermeasures"])
def test_a_fresh_games_observation_is_the_same_every_game_and_a_new_array(mode):
    env = uavsearch.parallel_env(mode, 1)
    m = env.model
    for seed in range(4):
        for shared in (False, True):
            g = world.new_game(m, np.random.default_rng(seed))
            got = world.observe_new(m, g, shared)
            assert np.array_equal(got.view(np.uint32), world.observe(m, g, shared).view(np.uint32))
            got[:] = -1.0  # the cached rows are not handed out
    assert not (world.observe_new(m, world.new_game(m, np.random.default_rng(9)), False) == -1.0).any()


@pytest.mark.parametrize("clone", ["pickle", "deepcopy"])
def test_a_cloned_env_mid_episode_plays_on_like_the_original(clone):
    """The game keeps views of its buffers for the prediction step; a clone must not keep views of the copies' old
    buffers (a pickled or deep-copied view is a separate array)."""
    import copy
    import pickle

    env = uavsearch.parallel_env("surveillance", 1)
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    plan = [{a: rng.uniform(-1, 1, env.action_space(a).shape).astype(np.float32) for a in env.possible_agents}
            for _ in range(12)]
    for acts in plan[:4]:
        env.step(acts)
    twin = pickle.loads(pickle.dumps(env)) if clone == "pickle" else copy.deepcopy(env)
    for acts in plan[4:]:
        a, b = env.step(acts), twin.step(acts)
        for agent in env.possible_agents:
            assert np.array_equal(a[0][agent], b[0][agent]) and a[1][agent] == b[1][agent]
        np.testing.assert_array_equal(env.game.belief(env.model), twin.game.belief(twin.model))


def test_a_copied_game_plays_on_as_a_deep_copy_and_apart_from_its_original():
    """``Game.copy`` (the rollout's copy per simulation) plays on step for step as ``copy.deepcopy`` of the same game,
    and neither its steps nor its buoys touch the original's state."""
    import copy

    env = uavsearch.parallel_env("surveillance", 1)
    env.reset(seed=4)
    m, rng = env.model, np.random.default_rng(1)
    orders = lambda drop: [(int(rng.integers(m.sc.n_headings)), [True] if k < m.n_uavs else [False, drop])
                           for k in range(m.n_units)]
    for _ in range(6):
        world.advance(m, env.game, world.order_array(orders(False)), np.random.default_rng(2))
    before = copy.deepcopy(env.game)
    mine, deep = env.game.copy(), copy.deepcopy(env.game)
    for k in range(10):
        row = world.order_array(orders(True))
        world.advance(m, mine, row, np.random.default_rng(k))
        world.advance(m, deep, row, np.random.default_rng(k))
        np.testing.assert_array_equal(world.observe(m, mine, True), world.observe(m, deep, True))
    np.testing.assert_array_equal(mine.belief(m), deep.belief(m))
    assert len(mine.buoys) > len(before.buoys) and mine.buoys_count == deep.buoys_count  # the copy laid buoys
    assert len(env.game.buoys) == len(before.buoys) and env.game.buoys_count == before.buoys_count
    assert env.game.t == before.t and np.array_equal(env.game.units, before.units)
    np.testing.assert_array_equal(env.game.belief(m), before.belief(m))


def _reports_env(**kw):
    return uavsearch.parallel_env("surveillance", 1, action_mode="discrete", obs_reports=True, **kw)


def test_report_columns_sit_after_the_context_and_change_nothing_else():
    on, off = _reports_env(), uavsearch.parallel_env("surveillance", 1, action_mode="discrete")
    assert on.observation_space("uav_0").shape[0] == off.observation_space("uav_0").shape[0] + world.REPORTS_DIM
    a, _ = on.reset(seed=3)
    b, _ = off.reset(seed=3)
    cut = 3 + 11 * 11 + 5 * 5 + 4
    for agent in on.agents:
        np.testing.assert_array_equal(a[agent][:cut], b[agent][:cut])
        np.testing.assert_array_equal(a[agent][cut:cut + world.REPORTS_DIM], np.zeros(world.REPORTS_DIM))
        np.testing.assert_array_equal(a[agent][cut + world.REPORTS_DIM:], b[agent][cut:])


def test_report_columns_remember_a_uavs_first_report_and_a_buoys_latest():
    """A camera that always reports: its column reads 1 from the first step on, and the time since its first report
    grows one step at a time; the buoy columns stay 0 until a buoy (one that always reports) is laid."""
    env = _reports_env(uav={"camera": {"pfa": 1.0}}, helicopter={"buoy": {"pfa": 1.0}})
    env.reset(seed=0)
    n, cut = env.scenario.n_steps, 3 + 11 * 11 + 5 * 5 + 4
    still = {a: np.array([0, 0] if a.startswith("uav") else [0, 0, 0]) for a in env.agents}
    for t in range(1, 4):
        obs, *_ = env.step(still)
        for agent in env.agents:
            np.testing.assert_allclose(obs[agent][cut:cut + 4], [1.0, (t - 1) / n, 0.0, 0.0], atol=1e-7)
    obs, *_ = env.step({**still, "helicopter_0": np.array([0, 0, 1])})  # lay a buoy: it looks this step
    assert env.game.buoys
    for agent in env.agents:
        np.testing.assert_allclose(obs[agent][cut:cut + 4], [1.0, 3 / n, 1.0, 0.0], atol=1e-7)


@pytest.mark.parametrize("known_false", [False, True])
def test_a_buoys_report_known_false_updates_the_belief_as_its_miss(known_false):
    """Two games on one seed, one with buoys that always report and one with buoys that never do. With
    ``buoy_reports_known_false`` their beliefs stay the same (a report in an episode that goes on is false, so it is
    weighed as a miss); with the paper's filter the report is weighed by pd / pfa (0.8 here, against a miss's 0.2),
    so the ground under the buoys keeps more belief than a miss leaves it. The report itself stays."""
    beliefs, reports = [], []
    for pfa in (1.0, 0.0):
        env = uavsearch.parallel_env("surveillance", 1, action_mode="discrete", helicopter={"buoy": {"pfa": pfa}},
                                     buoy_reports_known_false=known_false)
        env.reset(seed=0)
        still = {a: np.array([0, 0] if a.startswith("uav") else [0, 0, 1]) for a in env.agents}  # lay every step
        kinds = []
        for _ in range(3):
            env.step(still)
            kinds += [r[0] for r in env.game.reports]
        assert not env.game.detected and len(env.game.buoys) == 3
        beliefs.append(env.game.belief(env.model))
        cell = env.game.buoys[0].cell
        reports.append(kinds.count("buoy"))
    assert reports == [6, 0]  # 1 + 2 + 3 looks, every one a report
    if known_false:
        np.testing.assert_allclose(beliefs[0], beliefs[1], rtol=1e-5, atol=1e-12)
    else:
        assert beliefs[0][cell] > 2 * beliefs[1][cell]


def test_buoy_reports_known_false_is_refused_where_a_buoy_does_not_end_the_episode():
    with pytest.raises(ConfigError, match="buoy_reports_known_false.*countermeasures"):
        uavsearch.parallel_env("countermeasures", 1, buoy_reports_known_false=True)
