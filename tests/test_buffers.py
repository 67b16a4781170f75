"""JointReplayBuffer (uavsearch/algos/buffers.py): n-step returns on joint transitions, against a hand computation
and against SB3's own NStepReplayBuffer row by row."""

from __future__ import annotations

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import NStepReplayBuffer

from uavsearch.algos import MADSAC, JointReplayBuffer
from uavsearch.envs.vec import make_vec_env
from conftest import TINY_LEARNING

OBS = spaces.Box(-np.inf, np.inf, (1,), np.float32)
ACT = spaces.Box(-1, 1, (1,), np.float32)
N_AGENTS, COPIES, GAMMA = 2, 2, 0.5


def _filled(cls, n_steps, **extra):
    """Two copies of two agents, 8 steps (room for 16: SB3 splits buffer_size over the rows); row r's reward at time t is 10 t + r; copy 0 ends its episode at t = 2
    (terminated) and copy 1 at t = 4 (truncated, a time limit)."""
    rb = cls(64, OBS, ACT, device="cpu", n_envs=N_AGENTS * COPIES, n_steps=n_steps, gamma=GAMMA, **extra)
    for t in range(8):
        obs = np.full((4, 1), t, np.float32)
        dones = np.array([t == 2, t == 2, t == 4, t == 4])
        infos = [{"TimeLimit.truncated": bool(t == 4 and r >= 2)} for r in range(4)]
        rb.add(obs, obs + 1, np.zeros((4, 1), np.float32), 10.0 * t + np.arange(4), dones, infos)
    return rb


def test_n_step_returns_by_hand():
    rb = _filled(JointReplayBuffer, 3, n_agents=N_AGENTS)
    np.random.seed(0)
    t = np.array([[1], [3]])
    data = rb._n_step_samples(t, np.array([[0, 1], [2, 3]]), None)
    # copy 0 from t = 1: steps 1, 2 (terminated at 2); copy 1 from t = 3: steps 3, 4 (truncated at 4)
    want = [[10 + 0.5 * 20, 11 + 0.5 * 21], [32 + 0.5 * 42, 33 + 0.5 * 43]]
    np.testing.assert_allclose(data.rewards.numpy(), want)
    np.testing.assert_allclose(data.discounts.numpy(), [[0.25, 0.25], [0.25, 0.25]])
    np.testing.assert_array_equal(data.dones.numpy(), [[1, 1], [0, 0]])  # a time limit is not a terminal
    np.testing.assert_array_equal(data.next_observations.numpy()[..., 0], [[3, 3], [5, 5]])
    # from t = 5 nothing ends within 3 steps: the full 3-step return (the newest step, 7, is past it)
    data = rb._n_step_samples(np.array([[5]]), np.array([[0, 1]]), None)
    np.testing.assert_allclose(data.rewards.numpy(), [[50 + 0.5 * 60 + 0.25 * 70, 51 + 0.5 * 61 + 0.25 * 71]])
    np.testing.assert_allclose(data.discounts.numpy(), [[0.125, 0.125]])


@pytest.mark.parametrize("t", range(8))
def test_each_row_matches_sb3s_n_step_buffer(t, monkeypatch):
    ours = _filled(JointReplayBuffer, 3, n_agents=N_AGENTS)
    sb3 = _filled(NStepReplayBuffer, 3)
    for copy in range(COPIES):
        rows = np.arange(copy * N_AGENTS, (copy + 1) * N_AGENTS)
        joint = ours._n_step_samples(np.array([[t]]), rows[None, :], None)
        for k, row in enumerate(rows):
            # SB3 draws the row at random: make it draw this one
            monkeypatch.setattr(np.random, "randint", lambda lo, hi, size=None, row=row: np.full(size, row))
            one = sb3._get_samples(np.array([t]))
            monkeypatch.undo()
            assert float(joint.rewards[0, k]) == pytest.approx(float(one.rewards[0, 0]))
            assert float(joint.discounts[0, k]) == pytest.approx(float(one.discounts[0, 0]))
            assert float(joint.dones[0, k]) == float(one.dones[0, 0])
            assert float(joint.next_observations[0, k, 0]) == float(one.next_observations[0, 0])


def test_one_step_samples_have_no_discounts_and_n_steps_reaches_the_buffer():
    rb = _filled(JointReplayBuffer, 1, n_agents=N_AGENTS)
    assert rb.sample(4).discounts is None
    model = MADSAC("MlpPolicy", make_vec_env(n_envs=1, seed=0, **TINY_LEARNING), seed=0, n_steps=3, gamma=0.9,
                   learning_starts=30, batch_size=8, buffer_size=500, policy_kwargs=dict(net_arch=[8]))
    assert isinstance(model.replay_buffer, JointReplayBuffer)
    assert (model.replay_buffer.n_steps, model.replay_buffer.gamma) == (3, 0.9)
    model.learn(90)
    data = model.replay_buffer.sample(8)
    assert data.discounts.shape == data.rewards.shape and th.all(data.discounts <= 0.9 + 1e-6)


def test_bad_n_steps():
    with pytest.raises(ValueError, match="n_steps"):
        JointReplayBuffer(8, OBS, ACT, n_envs=2, n_agents=2, n_steps=0)


def test_a_buffer_pickled_without_n_steps_loads_as_one_step(tmp_path):
    """Replay buffers saved before n-step returns existed have no n_steps attribute: they must still sample."""
    import pickle

    rb = _filled(JointReplayBuffer, 1, n_agents=N_AGENTS)
    del rb.n_steps, rb.gamma  # as an old pickle holds it
    path = tmp_path / "old.pkl"
    path.write_bytes(pickle.dumps(rb))
    old = pickle.loads(path.read_bytes())
    assert old.n_steps == 1 and old.sample(4).discounts is None


@pytest.mark.parametrize("n_steps", [1, 3])
def test_states_belong_to_the_sampled_copy_and_time(n_steps):
    """A critic on state() gets the state of the very transition: the state's unit positions (its first 2n
    entries, x / W and y / H per unit) equal the observations' own positions (columns 2, 3 after the agent-type
    indicator) of that sample's rows, before and after the step (after the last step of a multi-step return)."""
    m = MADSAC("MlpPolicy", make_vec_env(n_envs=2, seed=0, with_state=True, **TINY_LEARNING), seed=0, n_steps=n_steps,
               learning_starts=50, batch_size=16, buffer_size=3000, policy_kwargs={"net_arch": [16, 16],
                                                                                  "critic_observes": "state"})
    m.learn(240)
    rb = m.replay_buffer
    assert rb.state_dim == m.policy.critic.state_dim > 0 and rb.states.shape[1:] == (2, rb.state_dim)
    np.random.seed(1)
    data = rb.sample(64)
    n = 3
    for states, obs in ((data.states, data.observations), (data.next_states, data.next_observations)):
        assert states.shape == (64, rb.state_dim)
        np.testing.assert_allclose(states[:, :2 * n].reshape(64, n, 2).numpy(), obs[:, :, 2:4].numpy(), atol=1e-6)
    with th.no_grad():  # and the critic takes them in
        q = m.critic(data.observations, data.actions, states=data.states)[0]
        other = m.critic(data.observations, data.actions, states=data.states.flip(0))[0]
    assert q.shape == (64, n) and not th.allclose(q, other)


def test_a_state_buffer_needs_the_states_in_the_infos():
    with pytest.raises(KeyError, match="with_state=True"):
        MADSAC("MlpPolicy", make_vec_env(n_envs=1, seed=0, **TINY_LEARNING), learning_starts=10, batch_size=8,
               buffer_size=500, policy_kwargs={"net_arch": [8], "critic_observes": "state"}).learn(30)
