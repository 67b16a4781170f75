"""MADDPG: local deterministic actor, centralized critic, exact targets and losses, save/load, other envs, learning."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.noise import NormalActionNoise, VectorizedActionNoise
from test_madsac import Rendezvous  # the tiny cooperative ParallelEnv unrelated to the game

from uavsearch.algos import ALGOS, MADDPG, JointReplayBuffer, MADDPGPolicy
from uavsearch.algos.madsac.policies import CentralizedCritic
from uavsearch.envs.vec import make_vec_env, vectorize
from conftest import check_actor_uses_own_observation, team_return

TINY = dict(width_km=20.0, height_km=10.0, datum_km=[10.0, 5.0], red_start_km=[5.0, 5.0])
N_AGENTS = 3
SMALL = dict(learning_starts=100, batch_size=64, buffer_size=5000, policy_kwargs=dict(net_arch=[64, 64]))


def noise(dim: int, std: float = 0.1) -> NormalActionNoise:
    return NormalActionNoise(np.zeros(dim), std * np.ones(dim))


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def model():
    """MADDPG after learn(300) on 2 copies of the tiny game (300 agent-steps = 50 env steps, 34 updates)."""
    m = MADDPG("MlpPolicy", make_vec_env("surveillance", 1, n_envs=2, seed=0, **TINY), seed=0, action_noise=noise(4),
               **SMALL)
    m.learn(total_timesteps=300)
    return m


def joint_batch(model, batch=8, seed=0):
    """A joint sample from the model's buffer: observations, actions, next observations (B, n, dim), rewards, dones."""
    np.random.seed(seed)
    return model.replay_buffer.sample(batch)


def test_table_and_wiring(model):
    assert ALGOS["maddpg"] is MADDPG
    assert isinstance(model.policy, MADDPGPolicy) and isinstance(model.replay_buffer, JointReplayBuffer)
    assert model.n_agents == N_AGENTS and model.replay_buffer.n_copies == 2
    assert (model.policy_delay, model.target_policy_noise, model.target_noise_clip) == (1, 0.0, 0.0)
    obs_dim, act_dim = model.observation_space.shape[0], model.action_space.shape[0]
    for critic in (model.critic, model.critic_target):
        assert isinstance(critic, CentralizedCritic) and len(critic.q_networks) == 1  # one critic, as MADDPG
        q_net = critic.q_networks[0]
        assert q_net[0].in_features == N_AGENTS * (obs_dim + act_dim) and q_net[-1].out_features == 1
    for actor in (model.actor, model.actor_target):
        assert actor.mu[0].in_features == obs_dim  # the actor sees one agent's observation


def test_learn_ran_and_logged(model):
    assert model.num_timesteps >= 300 and model._n_updates > 0
    for key in ("train/critic_loss", "train/actor_loss", "train/n_updates"):
        assert key in model.logger.name_to_value


def test_exploration_noise_is_drawn_per_row(model):
    assert isinstance(model.action_noise, VectorizedActionNoise) and model.action_noise.n_envs == model.n_envs
    draws = model.action_noise()
    assert draws.shape == (model.n_envs, 4) and len({tuple(d) for d in draws}) == model.n_envs


def test_actor_uses_its_own_observation_only(model):
    check_actor_uses_own_observation(model)


def test_critic_sees_every_agents_action_and_observation(model):
    data = joint_batch(model)
    obs, actions = data.observations, data.actions
    with th.no_grad():
        (q,) = model.critic(obs, actions)
        other_action = actions.clone()
        other_action[:, 1] = -other_action[:, 1] + 0.5  # agent 1 acts differently
        (q_action,) = model.critic(obs, other_action)
        other_obs = obs.clone()
        other_obs[:, 2, 2:4] = 0.9  # the helicopter elsewhere
        (q_obs,) = model.critic(other_obs, actions)
    assert q.shape == (8, N_AGENTS)
    assert not th.allclose(q[:, 0], q_action[:, 0])  # agent 0's Q moves with agent 1's action
    assert not th.allclose(q[:, 0], q_obs[:, 0])  # ... and with agent 2's observation


def test_own_action_replaced_helper(model):
    """Q^i with agent i's action from the actor, the others' from the buffer, for every agent i in one pass."""
    data = joint_batch(model, batch=4)
    obs, actions = data.observations, data.actions
    actions_pi = th.rand_like(actions) * 2 - 1
    with th.no_grad():
        got = model.critic.q1_forward(obs, actions, own_actions=actions_pi)
        assert got.shape == (4, N_AGENTS)
        for i in range(N_AGENTS):
            joint = actions.clone()
            joint[:, i] = actions_pi[:, i]
            th.testing.assert_close(got[:, i], model.critic.q1_forward(obs, joint)[:, i])


def test_one_update_is_maddpgs(model, monkeypatch):
    """One train() step on a fixed batch: the logged critic loss uses y_i = r_i + gamma (1 - d_i) Q^targ,i(s',
    mu^targ(o'_1)..mu^targ(o'_n)), the actor loss -mean_i Q^i(s, a_1..mu(o_i)..a_n) on the updated critic, and
    both targets move by polyak with tau."""
    data = joint_batch(model, batch=16, seed=3)
    monkeypatch.setattr(model.replay_buffer, "sample", lambda *args, **kwargs: data)
    actor, actor_target, critic_target = (copy.deepcopy(m) for m in (model.actor, model.actor_target,
                                                                      model.critic_target))
    with th.no_grad():
        next_actions = actor_target(data.next_observations.flatten(0, 1)).reshape(16, N_AGENTS, -1)
        y = data.rewards + model.gamma * (1 - data.dones) * critic_target(data.next_observations, next_actions)[0]
        want_critic_loss = th.nn.functional.mse_loss(model.critic(data.observations, data.actions)[0], y).item()
    model.train(gradient_steps=1, batch_size=16)
    logged = model.logger.name_to_value
    assert logged["train/critic_loss"] == pytest.approx(want_critic_loss, rel=1e-5)
    with th.no_grad():
        actions_pi = actor(data.observations.flatten(0, 1)).reshape(16, N_AGENTS, -1)
        q_pi = []
        for i in range(N_AGENTS):  # agent i's action from the actor, the others' from the buffer
            joint = data.actions.clone()
            joint[:, i] = actions_pi[:, i]
            q_pi.append(model.critic.q1_forward(data.observations, joint)[:, i])
        want_actor_loss = -th.stack(q_pi).mean().item()
    assert logged["train/actor_loss"] == pytest.approx(want_actor_loss, rel=1e-5)
    for new, old_target, target in ((model.actor, actor_target, model.actor_target),
                                    (model.critic, critic_target, model.critic_target)):
        for p, p_old, p_target in zip(new.parameters(), old_target.parameters(), target.parameters()):
            th.testing.assert_close(p_target, (1 - model.tau) * p_old + model.tau * p)


def test_policy_delay_and_target_smoothing_option():
    m = MADDPG("MlpPolicy", make_vec_env("surveillance", 1, n_envs=1, seed=0, **TINY), seed=0, policy_delay=2,
               target_policy_noise=0.2, target_noise_clip=0.5, **SMALL)
    m.learn(total_timesteps=120)  # fills the buffer past learning_starts, and trains with TD3's smoothing noise
    m._n_updates = 0
    nets = {name: getattr(m, name) for name in ("actor", "critic", "actor_target", "critic_target")}
    before = {name: [p.detach().clone() for p in net.parameters()] for name, net in nets.items()}

    def moved(name):
        return any(not th.equal(a, b) for a, b in zip(before[name], nets[name].parameters()))

    m.train(gradient_steps=1, batch_size=16)  # update 1: critic only
    assert moved("critic") and not any(moved(n) for n in ("actor", "actor_target", "critic_target"))
    m.train(gradient_steps=1, batch_size=16)  # update 2: the actor and both targets too
    assert all(moved(n) for n in ("actor", "actor_target", "critic_target"))


def test_save_load_round_trip(model, tmp_path):
    path = tmp_path / "maddpg.zip"
    model.save(path)
    obs = model.env.reset()
    want, _ = model.predict(obs, deterministic=True)
    for env in (None, model.env):
        loaded = MADDPG.load(path, env=env)
        assert isinstance(loaded.policy, MADDPGPolicy) and loaded.n_agents == N_AGENTS
        assert len(loaded.critic.q_networks) == 1 and loaded.target_policy_noise == 0.0
        got, _ = loaded.predict(obs, deterministic=True)
        np.testing.assert_array_equal(got, want)
        data = joint_batch(model, batch=4)
        with th.no_grad():
            th.testing.assert_close(model.critic(data.observations, data.actions)[0],
                                    loaded.critic(data.observations, data.actions)[0])
    loaded.learn(total_timesteps=60, reset_num_timesteps=False)  # and it trains on


def test_runs_on_another_parallel_env():
    venv = vectorize(Rendezvous(n=2), n_envs=2, seed=0)
    m = MADDPG("MlpPolicy", venv, seed=0, action_noise=noise(2), **SMALL)
    assert m.n_agents == 2 and m.critic.q_networks[0][0].in_features == 2 * (3 + 2)
    m.learn(total_timesteps=300)
    assert m._n_updates > 0 and m.replay_buffer.timeouts.sum() > 0
    assert len(m.ep_info_buffer) == venv.episode_count > 0


def test_learns_rendezvous():
    """2,000 agent-steps (~450 updates, ~2 s): the agents, blind to each other, learn to meet in the middle; the
    learned team return (about -2.5) beats a random policy's (about -13) and standing still (about -11)."""
    m = MADDPG("MlpPolicy", vectorize(Rendezvous(n=2), n_envs=2, seed=0), seed=0, learning_starts=200, batch_size=64,
               buffer_size=10_000, gamma=0.9, policy_kwargs=dict(net_arch=[64, 64]), action_noise=noise(2, 0.3))
    m.learn(total_timesteps=2000)
    rng = np.random.default_rng(0)
    evaluate = {
        "learned": lambda obs: m.predict(obs, deterministic=True)[0],
        "random": lambda obs: rng.uniform(-1, 1, (len(obs), 2)).astype(np.float32),
        "still": lambda obs: np.zeros((len(obs), 2), np.float32),
    }
    got = {name: team_return(vectorize(Rendezvous(n=2), n_envs=2, seed=1000), act) for name, act in evaluate.items()}
    assert got["learned"] > got["still"] + 3 and got["learned"] > got["random"] + 3, got


def test_needs_n_agents_for_a_plain_vec_env():
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env

    with pytest.raises(ValueError, match="n_agents"):
        MADDPG("MlpPolicy", sb3_make_vec_env("Pendulum-v1", n_envs=2), **SMALL)
    MADDPG("MlpPolicy", sb3_make_vec_env("Pendulum-v1", n_envs=2), n_agents=2, **SMALL)  # 1 copy of 2 "agents"
