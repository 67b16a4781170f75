"""The centralized gymnasium view: registration, joint spaces, determinism, action validation."""

from __future__ import annotations

import subprocess
import sys

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uavsearch
from uavsearch.envs.centralized import CentralizedSearchEnv

ACTION_MODES = ("continuous", "discrete")


def test_check_env_registered_default():
    env = gymnasium.make("uavsearch/Surveillance-v0")
    assert isinstance(env.unwrapped, CentralizedSearchEnv)
    check_env(env.unwrapped)


@pytest.mark.parametrize("action_mode", ACTION_MODES)
@pytest.mark.parametrize("mode", uavsearch.MODES)
def test_check_env_every_mode(mode, action_mode):
    env = gymnasium.make(f"uavsearch/{mode.capitalize()}-v0", action_mode=action_mode)
    assert env.unwrapped.scenario.mode == mode
    check_env(env.unwrapped)


def test_check_env_with_rgb_array_render():
    env = gymnasium.make("uavsearch/Interception-v0", render_mode="rgb_array").unwrapped
    check_env(env, skip_render_check=False)  # also renders in the other mode, human
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3
    env.close()


def test_make_with_level_and_overrides():
    env = gymnasium.make("uavsearch/Surveillance-v0", level=2, action_mode="discrete", t_max_min=5.0)
    u = env.unwrapped
    from uavsearch.scenario import load_scenario

    assert u.scenario == load_scenario("surveillance", 2, t_max_min=5.0) and u.scenario.n_steps == 10
    assert isinstance(env.action_space, gymnasium.spaces.MultiDiscrete)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    steps, done = 0, False
    while not done:
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        done = term or trunc
        steps += 1
    assert steps <= 10


@pytest.mark.parametrize("action_mode", ACTION_MODES)
def test_joint_space_sizes(action_mode):
    env = CentralizedSearchEnv("countermeasures", action_mode=action_mode)
    pe = env.parallel_env
    agents = pe.possible_agents
    assert env.possible_agents == agents and pe.shared_spaces is False
    assert env.observation_space.dtype == np.float32
    assert env.observation_space.shape == (sum(pe.observation_space(a).shape[0] for a in agents),)
    if action_mode == "continuous":
        assert isinstance(env.action_space, gymnasium.spaces.Box)
        assert env.action_space.shape == (sum(pe.action_space(a).shape[0] for a in agents),)
        assert np.all(env.action_space.low == -1.0) and np.all(env.action_space.high == 1.0)
    else:
        assert isinstance(env.action_space, gymnasium.spaces.MultiDiscrete)
        assert env.action_space.nvec.tolist() == sum((pe.action_space(a).nvec.tolist() for a in agents), [])
    # the slices tile the joint vectors in agent order
    assert [s.start for s in env.obs_slices.values()][0] == 0
    assert list(env.obs_slices.values())[-1].stop == env.observation_space.shape[0]
    assert list(env.action_slices.values())[-1].stop == env.action_space.shape[0]


def test_joint_observation_and_reward_match_parallel_env():
    env = CentralizedSearchEnv("surveillance")
    ref = uavsearch.parallel_env("surveillance")
    obs, info = env.reset(seed=5)
    robs, rinfos = ref.reset(seed=5)
    for a, s in env.obs_slices.items():
        np.testing.assert_array_equal(obs[s], robs[a])
    assert info["elapsed_min"] == 0.0 and info["completion_min"] is None
    env.action_space.seed(0)
    for _ in range(5):
        act = env.action_space.sample()
        obs, r, term, trunc, info = env.step(act)
        robs, rr, rterm, rtrunc, rinfo = ref.step({a: act[s] for a, s in env.action_slices.items()})
        assert r == pytest.approx(sum(rr.values()))
        for a, s in env.obs_slices.items():
            np.testing.assert_array_equal(obs[s], robs[a])
        first = ref.possible_agents[0]
        assert term == rterm[first] and trunc == rtrunc[first]
        assert info["collisions"] == rinfo[first]["collisions"]


@pytest.mark.parametrize("action_mode", ACTION_MODES)
def test_same_seed_same_rollout(action_mode):
    def rollout():
        env = gymnasium.make("uavsearch/Countermeasures-v0", action_mode=action_mode)
        env.action_space.seed(7)
        obs, _ = env.reset(seed=11)
        out = [obs]
        done = False
        while not done:
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            out += [obs, np.array([r, term, trunc])]
            done = term or trunc
        return out

    a, b = rollout(), rollout()
    assert len(a) == len(b)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)


def test_different_seeds_differ():
    env = CentralizedSearchEnv("surveillance")
    env.reset(seed=0)
    s0 = (env.parallel_env.game.uuv.x, env.parallel_env.game.uuv.y)
    env.reset(seed=1)
    assert (env.parallel_env.game.uuv.x, env.parallel_env.game.uuv.y) != s0


@pytest.mark.parametrize("action_mode,expected", [("continuous", r"\(10,\)"), ("discrete", r"\(7,\)")])
def test_bad_action_shape_raises(action_mode, expected):
    env = CentralizedSearchEnv("surveillance", action_mode=action_mode)
    env.reset(seed=0)
    for bad in (np.zeros(3), np.zeros((2, 5)), 0.0):
        with pytest.raises(ValueError, match=expected):
            env.step(bad)


def test_bad_action_values_raise():
    env = CentralizedSearchEnv("surveillance", action_mode="discrete")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="out of range"):
        env.step(np.array([9, 0, 0, 0, 0, 0, 0]))
    cenv = CentralizedSearchEnv("surveillance")
    cenv.reset(seed=0)
    with pytest.raises(ValueError, match="NaN"):
        cenv.step(np.full(10, np.nan, dtype=np.float32))


def test_metadata_and_render_forwarding():
    env = CentralizedSearchEnv("surveillance")
    assert set(env.metadata["render_modes"]) == {"human", "rgb_array"} and env.metadata["render_fps"] > 0
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
    env.close()
    assert "CentralizedSearchEnv" in repr(env)


def test_gymnasium_makes_it_in_a_fresh_interpreter_without_an_import():
    """Gymnasium 1.x dropped the `gymnasium.envs` entry-point plugins; its `module:id` form imports the package
    that registers the ids, so no `import uavsearch` is needed (as `ale_py:ALE/Pong-v5`)."""
    code = ("import sys, gymnasium; env = gymnasium.make('uavsearch:uavsearch/Interception-v0'); "
            "obs, _ = env.reset(seed=0); assert env.observation_space.contains(obs); "
            "print(type(env.unwrapped).__name__)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "CentralizedSearchEnv"
