"""The advised actor (uavsearch/algos/advice.py): it starts as the advice, it learns away from it, it saves and loads,
and its configuration errors are clear."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from stable_baselines3 import SAC

import uavsearch
from uavsearch.algos import MADSAC
from uavsearch.algos.advice import AdvisedActor, AdvisedSACPolicy
from uavsearch.cli import train_main
from uavsearch.evaluation import TrainedTeam, run_episode
from uavsearch.game import actions as act
from uavsearch.game.world import advice_columns
from uavsearch.teams import make_team
from uavsearch.envs.vec import make_vec_env
from conftest import TINY_LEARNING

ADVISED = dict(TINY_LEARNING, obs_advice=True)
SMALL = dict(learning_starts=60, batch_size=32, buffer_size=2000)

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _policy_kwargs(scenario, gain=2.0):
    return dict(net_arch=[32, 32], advice_columns=list(advice_columns(scenario, True)), advice_gain=gain)


@pytest.mark.parametrize("algo", ["sac", "madsac"])
def test_the_untrained_actor_plays_the_advice_that_is_greedy(algo):
    env = uavsearch.parallel_env("surveillance", 1, shared_spaces=True, **ADVISED)
    vec = make_vec_env(n_envs=1, seed=0, **ADVISED)
    cls, policy = (SAC, AdvisedSACPolicy) if algo == "sac" else (MADSAC, "MlpPolicy")
    model = cls(policy, vec, seed=0, policy_kwargs=_policy_kwargs(env.scenario), **SMALL)
    assert isinstance(model.policy.actor, AdvisedActor)
    plain = uavsearch.parallel_env("surveillance", 1, **TINY_LEARNING)
    for seed in range(3):
        assert run_episode(env, TrainedTeam(model, env), seed) == run_episode(plain, make_team("greedy", plain, 0), seed)


def test_learning_moves_the_actor_away_from_the_advice_and_save_load_keeps_it(tmp_path):
    env = uavsearch.parallel_env("surveillance", 1, shared_spaces=True, **ADVISED)
    model = MADSAC("MlpPolicy", make_vec_env(n_envs=2, seed=0, **ADVISED), seed=0,
                   policy_kwargs=_policy_kwargs(env.scenario), **SMALL)
    obs = th.as_tensor(np.stack([env.reset(seed=1)[0][a] for a in env.possible_agents]))
    a, b = model.policy.actor.advice_columns
    with th.no_grad():
        before, _, _ = model.policy.actor.get_action_dist_params(obs)
    assert th.allclose(before, 2.0 * obs[:, a:b])  # mu starts at zero
    model.learn(300)
    with th.no_grad():
        after, _, _ = model.policy.actor.get_action_dist_params(obs)
    assert not th.allclose(after, before)  # the network's correction is learned
    model.save(tmp_path / "m")
    loaded = MADSAC.load(tmp_path / "m")
    assert isinstance(loaded.policy.actor, AdvisedActor)
    assert loaded.policy.actor.advice_columns == (a, b) and loaded.policy.actor.advice_gain == 2.0
    rows = obs.numpy()
    np.testing.assert_array_equal(loaded.predict(rows, deterministic=True)[0], model.predict(rows, deterministic=True)[0])


def test_the_advice_columns_must_fit_the_action():
    env = uavsearch.parallel_env("surveillance", 1, shared_spaces=True, **ADVISED)
    vec = make_vec_env(n_envs=1, seed=0, **ADVISED)
    a, _ = advice_columns(env.scenario, True)
    with pytest.raises(ValueError, match="advice_columns"):
        SAC(AdvisedSACPolicy, vec, policy_kwargs=dict(advice_columns=[a, a + 3]), **SMALL)
    with pytest.raises(ValueError, match="advice_columns"):
        SAC(AdvisedSACPolicy, vec, policy_kwargs=dict(advice_columns=[10_000, 10_004]), **SMALL)


def test_advice_columns_hold_the_encoded_greedy_order():
    env = uavsearch.parallel_env("surveillance", 1, shared_spaces=True, **ADVISED)
    obs, _ = env.reset(seed=0)
    a, b = advice_columns(env.scenario, True)
    orders = make_team("greedy", env, 0).plan(env.picture())
    for agent, (heading, switches) in zip(env.possible_agents, orders):
        want = act.encode(heading, switches, "continuous", env.scenario.n_headings, 4)
        np.testing.assert_allclose(obs[agent][a:b], want, atol=1e-6)


@pytest.mark.parametrize("argv, message", [
    (["--algo", "madsac", "--set", "policy.advice_gain=2", "--set", "action_mode=continuous"], "obs_advice"),
    (["--algo", "maddpg", "--set", "policy.advice_gain=2", "--set", "env_kwargs.obs_advice=true"], "sac and madsac"),
    (["--algo", "sac", "--set", "policy.advice_gain=-1"], "advice_gain"),
])
def test_bad_advice_settings_are_clear_errors(tmp_path, capsys, argv, message):
    rc = train_main(["--timesteps", "10", "--log-dir", str(tmp_path), "--no-progress", *argv])
    assert rc == 2
    assert message in capsys.readouterr().err


def test_per_agent_advice_weights_hold_only_their_agents_to_the_advice():
    """advice_weight per agent slot: the slots at 0 learn freely, the others pay for departing. With a large price
    on the UAVs (slots 0, 1) and none on the helicopter (slot 2), the helicopter's correction grows more."""
    env = uavsearch.parallel_env("surveillance", 1, shared_spaces=True, **ADVISED)
    model = MADSAC("MlpPolicy", make_vec_env(n_envs=2, seed=0, **ADVISED), seed=0, advice_weight=[100.0, 100.0, 0.0],
                   policy_kwargs=_policy_kwargs(env.scenario), **SMALL)
    assert model.advice_weights == [100.0, 100.0, 0.0]
    model.learn(600)
    obs = th.as_tensor(np.stack([env.reset(seed=2)[0][a] for a in env.possible_agents]))
    with th.no_grad():
        model.policy.actor.get_action_dist_params(obs)
    correction = model.policy.actor.last_correction.abs().mean(dim=1)
    assert correction[2] > correction[:2].max()
    with pytest.raises(ValueError, match="one per agent"):
        MADSAC("MlpPolicy", make_vec_env(n_envs=1, seed=0, **ADVISED), advice_weight=[0.1, 0.1],
               policy_kwargs=_policy_kwargs(env.scenario), **SMALL)


def test_a_model_saved_with_one_advice_weight_keeps_paying_it_after_load(tmp_path):
    env = uavsearch.parallel_env("surveillance", 1, shared_spaces=True, **ADVISED)
    model = MADSAC("MlpPolicy", make_vec_env(n_envs=1, seed=0, **ADVISED), seed=0, advice_weight=0.5,
                   policy_kwargs=_policy_kwargs(env.scenario), **SMALL)
    model.save(tmp_path / "m")
    loaded = MADSAC.load(tmp_path / "m", env=make_vec_env(n_envs=1, seed=0, **ADVISED))
    assert loaded.advice_weights == [0.5, 0.5, 0.5]  # derived from the saved advice_weight, as for older models
    loaded.learn(120)
    assert loaded.advice_weights == [0.5, 0.5, 0.5]
