"""MADSAC: local actor, centralized critic, joint replay samples, save/load, and an env-agnostic smoke run."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from uavsearch.algos import ALGOS, MADSAC, JointReplayBuffer, MADSACPolicy
from uavsearch.envs.vec import make_vec_env, vectorize
from conftest import TINY_LEARNING, check_actor_uses_own_observation

TINY = TINY_LEARNING  # 20 x 10 km, T_max = 10 min = 20 steps
N_AGENTS = 3
SMALL = dict(learning_starts=100, batch_size=64, buffer_size=5000, policy_kwargs=dict(net_arch=[64, 64]))

pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def model():
    """MADSAC after learn(300) on 2 copies of the tiny game (300 agent-steps = 50 env steps, 34 updates)."""
    m = MADSAC("MlpPolicy", make_vec_env(n_envs=2, seed=0, **TINY), seed=0, **SMALL)
    m.learn(total_timesteps=300)
    return m


def obs_batch(model, batch=8):
    """Joint observations and actions from the model's buffer as tensors (B, n, dim)."""
    np.random.seed(0)
    data = model.replay_buffer.sample(batch)
    return data.observations, data.actions


def test_table_and_wiring(model):
    assert ALGOS["madsac"] is MADSAC and ALGOS["sac"].__name__ == "SAC"
    assert isinstance(model.policy, MADSACPolicy) and isinstance(model.replay_buffer, JointReplayBuffer)
    assert model.n_agents == N_AGENTS and model.replay_buffer.n_copies == 2
    assert model.target_entropy == -4.0  # -dim(A) of one agent
    obs_dim, act_dim = model.observation_space.shape[0], model.action_space.shape[0]
    for critic in (model.critic, model.critic_target):
        for q_net in critic.q_networks:
            assert q_net[0].in_features == N_AGENTS * (obs_dim + act_dim) and q_net[-1].out_features == 1
    assert model.actor.latent_pi[0].in_features == obs_dim  # the actor sees one agent's observation


def test_learn_ran_and_logged(model):
    assert model.num_timesteps >= 300 and model._n_updates > 0
    model.train(gradient_steps=2, batch_size=16)
    for key in ("train/critic_loss", "train/actor_loss", "train/ent_coef", "train/ent_coef_loss", "train/n_updates"):
        assert key in model.logger.name_to_value


def test_actor_uses_its_own_observation_only(model):
    check_actor_uses_own_observation(model)


def test_critic_sees_every_agents_action_and_observation(model):
    obs, actions = obs_batch(model)
    with th.no_grad():
        q = model.critic(obs, actions)
        other_action = actions.clone()
        other_action[:, 1] = -other_action[:, 1] + 0.5  # agent 1 acts differently
        q_action = model.critic(obs, other_action)
        other_obs = obs.clone()
        other_obs[:, 2, 2:4] = 0.9  # the helicopter elsewhere
        q_obs = model.critic(other_obs, actions)
    for j in range(2):
        assert q[j].shape == (8, N_AGENTS)
        assert not th.allclose(q[j][:, 0], q_action[j][:, 0])  # agent 0's Q moves with agent 1's action
        assert not th.allclose(q[j][:, 0], q_obs[j][:, 0])  # ... and with agent 2's observation


def test_critic_puts_each_agent_first(model):
    """Q^i is the shared network on agent i's input with agent i first: swapping two agents' observations and
    actions swaps their values (one network values every agent, as one actor acts for every agent)."""
    obs, actions = obs_batch(model)
    swap = [1, 0] + list(range(2, N_AGENTS))
    with th.no_grad():
        q = model.critic(obs, actions)
        q_swapped = model.critic(obs[:, swap], actions[:, swap])
    for j in range(2):
        th.testing.assert_close(q_swapped[j][:, 0], q[j][:, 1])
        th.testing.assert_close(q_swapped[j][:, 1], q[j][:, 0])


def test_actor_loss_replaces_only_the_own_action(model):
    """_q_own_action_replaced gives, for agent i, Q^i with agent i's action from the actor, the others' from the buffer."""
    obs, actions = obs_batch(model, batch=4)
    actions_pi = th.rand_like(actions) * 2 - 1
    with th.no_grad():
        got = model._q_own_action_replaced(obs, actions, actions_pi)
        for i in range(N_AGENTS):
            joint = actions.clone()
            joint[:, i] = actions_pi[:, i]
            want = th.min(th.stack(model.critic(obs, joint)), dim=0).values[:, i]
            th.testing.assert_close(got[:, i], want)


def test_buffer_samples_rows_of_one_copy_and_time(model):
    rb = model.replay_buffer
    n_copies, pos = rb.n_copies, rb.pos

    def by_copy(a):  # (pos, rows, ...) -> (pos, copy, agent, ...)
        return a[:pos].reshape(pos, n_copies, N_AGENTS, *a.shape[2:])

    stored = [by_copy(rb.observations), by_copy(rb.actions), by_copy(rb.next_observations), by_copy(rb.rewards)]
    np.random.seed(1)
    data = rb.sample(64)
    sampled = [data.observations, data.actions, data.next_observations, data.rewards]
    assert data.observations.shape == (64, N_AGENTS, model.observation_space.shape[0])
    assert data.rewards.shape == data.dones.shape == (64, N_AGENTS)
    for b in range(64):
        match = np.ones((pos, n_copies), dtype=bool)  # (time, copy) pairs that hold all of sample b
        for s, x in zip(stored, sampled):
            x = x[b].cpu().numpy()
            match &= (s == x).reshape(pos, n_copies, -1).all(axis=2)
        assert match.any(), f"sample {b} is not the joint transition of one copy at one time"


@pytest.mark.parametrize("optimize_memory_usage", [False, True])
def test_joint_buffer_on_known_rows(optimize_memory_usage):
    """obs[t, row] = (t, row): a sample's rows must be c*n .. c*n + n - 1 of one time t; next obs is t + 1."""
    n, copies, dim = 3, 4, 2
    box = spaces.Box(-np.inf, np.inf, (dim,), np.float32)
    rb = JointReplayBuffer(50, box, spaces.Box(-1, 1, (1,), np.float32), device="cpu", n_envs=n * copies,
                           optimize_memory_usage=optimize_memory_usage,
                           handle_timeout_termination=not optimize_memory_usage, n_agents=n)
    rows = np.arange(n * copies)
    for t in range(30):
        obs = np.stack([np.full(n * copies, t), rows], axis=1).astype(np.float32)
        nxt = np.stack([np.full(n * copies, t + 1), rows], axis=1).astype(np.float32)
        rb.add(obs, nxt, (rows[:, None] / 100.0).astype(np.float32), rows + 1000.0 * t, np.zeros(n * copies),
               [{} for _ in rows])
    data = rb.sample(256)
    o, a, nx, r = (x.numpy() for x in (data.observations, data.actions, data.next_observations, data.rewards))
    t, row = o[..., 0], o[..., 1]
    assert (t == t[:, :1]).all() and (row[:, 0] % n == 0).all()
    assert (row == row[:, :1] + np.arange(n)).all()
    assert (nx[..., 0] == t + 1).all() and (nx[..., 1] == row).all()
    np.testing.assert_allclose(a[..., 0], row / 100.0, rtol=1e-6)
    np.testing.assert_allclose(r, row + 1000.0 * t)
    assert len(set(row[:, 0].tolist())) == copies  # every copy gets sampled


def test_policy_delay():
    m = MADSAC("MlpPolicy", make_vec_env(n_envs=1, seed=0, **TINY), seed=0, policy_delay=2, **SMALL)
    m.learn(total_timesteps=120)  # fills the buffer past learning_starts
    m._n_updates = 0
    actor = [p.detach().clone() for p in m.actor.parameters()]
    critic = [p.detach().clone() for p in m.critic.parameters()]

    def moved(before, module):
        return any(not th.equal(a, b) for a, b in zip(before, module.parameters()))

    m.train(gradient_steps=1, batch_size=16)  # update 1: critic only
    assert moved(critic, m.critic) and not moved(actor, m.actor)
    m.train(gradient_steps=1, batch_size=16)  # update 2: the actor too
    assert moved(actor, m.actor)


def test_save_load_round_trip(model, tmp_path):
    path = tmp_path / "madsac.zip"
    model.save(path)
    obs = model.env.reset()
    want, _ = model.predict(obs, deterministic=True)
    for env in (None, model.env):
        loaded = MADSAC.load(path, env=env)
        assert isinstance(loaded.policy, MADSACPolicy) and loaded.n_agents == N_AGENTS
        got, _ = loaded.predict(obs, deterministic=True)
        np.testing.assert_array_equal(got, want)
        o, a = obs_batch(model, batch=4)
        with th.no_grad():
            for q_a, q_b in zip(model.critic(o, a), loaded.critic(o, a)):
                th.testing.assert_close(q_a, q_b)
    loaded.learn(total_timesteps=60, reset_num_timesteps=False)  # and it trains on


class Rendezvous(ParallelEnv):
    """A tiny cooperative ParallelEnv unrelated to the game: agents on a line move by 0.2 a_0 and are paid
    -|x_i - mean of the others' x|. Observation (own x, own index / n, t / T); action Box(2) in [-1, 1]."""

    metadata = {"name": "rendezvous_v0", "render_modes": []}
    render_mode = None

    def __init__(self, n: int = 2, horizon: int = 8):
        self.possible_agents = [f"agent_{i}" for i in range(n)]
        self.agents = []
        self.horizon = horizon
        self.np_random, _ = seeding.np_random(None)
        self._obs_space = spaces.Box(-1.0, 1.0, (3,), np.float32)
        self._act_space = spaces.Box(-1.0, 1.0, (2,), np.float32)

    def observation_space(self, agent):
        return self._obs_space

    def action_space(self, agent):
        return self._act_space

    def _obs(self):
        n = len(self.possible_agents)
        return {a: np.array([self.x[i], i / n, self.t / self.horizon], np.float32)
                for i, a in enumerate(self.possible_agents)}

    def reset(self, seed=None, options=None):
        if seed is not None:
            self.np_random, _ = seeding.np_random(seed)
        self.agents = list(self.possible_agents)
        self.x = self.np_random.uniform(-1, 1, len(self.agents))
        self.t = 0
        return self._obs(), {a: {} for a in self.agents}

    def step(self, actions):
        self.x = np.clip(self.x + 0.2 * np.array([actions[a][0] for a in self.possible_agents]), -1, 1)
        self.t += 1
        n = len(self.x)
        others = (self.x.sum() - self.x) / (n - 1)
        rewards = {a: float(-abs(self.x[i] - others[i])) for i, a in enumerate(self.possible_agents)}
        done = self.t >= self.horizon
        terms = {a: False for a in self.agents}
        truncs = {a: done for a in self.agents}
        if done:
            self.agents = []
        return self._obs(), rewards, terms, truncs, {a: {} for a in self.possible_agents}


def test_runs_on_another_parallel_env(tmp_path):
    venv = vectorize(Rendezvous(n=2), n_envs=2, seed=0)
    m = MADSAC("MlpPolicy", venv, seed=0, **SMALL)
    assert m.n_agents == 2 and m.critic.q_networks[0][0].in_features == 2 * (3 + 2)
    m.learn(total_timesteps=300)
    assert m._n_updates > 0 and m.replay_buffer.timeouts.sum() > 0
    assert len(m.ep_info_buffer) == venv.episode_count > 0
    m.save(tmp_path / "m.zip")
    obs = venv.reset()
    np.testing.assert_array_equal(MADSAC.load(tmp_path / "m.zip").predict(obs, deterministic=True)[0],
                                  m.predict(obs, deterministic=True)[0])


def test_callers_kwargs_are_left_alone():
    policy_kwargs, buffer_kwargs = dict(net_arch=[8]), dict(handle_timeout_termination=True)
    MADSAC("MlpPolicy", make_vec_env(n_envs=1, seed=0, **TINY), policy_kwargs=policy_kwargs,
           replay_buffer_kwargs=buffer_kwargs, buffer_size=100)
    # (SB3 itself adds use_sde to policy_kwargs; n_agents would break a SAC built from the same dict)
    assert "n_agents" not in policy_kwargs and "n_agents" not in buffer_kwargs


def test_needs_n_agents_for_a_plain_vec_env():
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env

    with pytest.raises(ValueError, match="n_agents"):
        MADSAC("MlpPolicy", sb3_make_vec_env("Pendulum-v1", n_envs=2), **SMALL)
    MADSAC("MlpPolicy", sb3_make_vec_env("Pendulum-v1", n_envs=2), n_agents=2, **SMALL)  # 1 copy of 2 "agents"


def test_critic_that_observes_only_the_own_agent():
    m = MADSAC("MlpPolicy", make_vec_env(n_envs=1, seed=0, **TINY), seed=0,
               **{**SMALL, "policy_kwargs": {"net_arch": [16, 16], "critic_observes": "own"}})
    obs = th.rand(5, N_AGENTS, *m.observation_space.shape)
    act = th.rand(5, N_AGENTS, m.action_space.shape[0]) * 2 - 1
    q = m.critic(obs, act)[0]
    other_obs, other_act = obs.clone(), act.clone()
    other_obs[:, 1] *= 0.5
    other_act[:, 1] = -other_act[:, 1]
    assert th.equal(m.critic(other_obs, act)[0][:, 0], q[:, 0])  # agent 0 does not see agent 1's observation
    assert not th.allclose(m.critic(obs, other_act)[0][:, 0], q[:, 0])  # but its value depends on agent 1's action
    m.learn(150)


@pytest.mark.parametrize("form", ["own", "joint"])
def test_policy_gradient_form_picks_the_actor_loss(model, monkeypatch, form):
    """'own' (the default) values the actor's action with the others' from the buffer; 'joint' with all from the
    actor. Checked by which critic call the actor loss goes through."""
    assert MADSAC.__init__.__kwdefaults__["policy_gradient"] == "own"
    calls = []
    real = model._q_own_action_replaced
    monkeypatch.setattr(model, "_q_own_action_replaced", lambda *a: calls.append(1) or real(*a))
    monkeypatch.setattr(model, "policy_gradient", form)
    monkeypatch.setattr(model, "policy_delay", 1)
    model.train(gradient_steps=3, batch_size=8)
    assert len(calls) == (3 if form == "own" else 0)
    with pytest.raises(ValueError, match="policy_gradient"):
        MADSAC("MlpPolicy", make_vec_env(n_envs=1, seed=0, **TINY), policy_gradient="both", **SMALL)


def test_critic_on_state_sees_its_own_observation_and_the_state(tmp_path):
    m = MADSAC("MlpPolicy", make_vec_env(n_envs=1, seed=0, with_state=True, **TINY), seed=0,
               **{**SMALL, "policy_kwargs": {"net_arch": [16, 16], "critic_observes": "state"}})
    dim = m.env.get_attr("state_space", [0])[0].shape[0]
    assert m.policy.critic.state_dim == dim and m.replay_buffer.state_dim == dim
    obs = th.rand(5, N_AGENTS, *m.observation_space.shape)
    act = th.rand(5, N_AGENTS, m.action_space.shape[0]) * 2 - 1
    states = th.rand(5, dim)
    q = m.critic(obs, act, states=states)[0]
    other_obs = obs.clone()
    other_obs[:, 1] *= 0.5
    assert th.equal(m.critic(other_obs, act, states=states)[0][:, 0], q[:, 0])  # not agent 1's observation
    assert not th.allclose(m.critic(obs, act, states=states * 0.5)[0][:, 0], q[:, 0])  # the state, yes
    with pytest.raises(ValueError, match="needs states of shape"):
        m.critic(obs, act)
    m.learn(150)
    m.save(tmp_path / "m.zip")
    loaded = MADSAC.load(tmp_path / "m.zip")  # no env: the state's length comes with the policy
    with th.no_grad():
        th.testing.assert_close(loaded.critic(obs, act, states=states)[0], m.critic(obs, act, states=states)[0])
