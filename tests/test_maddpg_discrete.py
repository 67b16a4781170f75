"""Discrete MADDPG (uavsearch.algos.maddpg.discrete): the straight-through Gumbel-softmax by hand, one update against
its formulas, exploration by sampling, save/load, and learning on a tiny sea."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import torch as th

from conftest import tiny_sea_success
from test_madsac_discrete import MASKS, discrete_env, trained  # the same tiny game

from uavsearch.algos import ALGOS, DiscreteMADDPG, MADDPG, algo_class
from uavsearch.algos.maddpg.discrete import DiscreteMADDPGPolicy, gumbel_noise, straight_through
from uavsearch.algos.run_folder import load_model
from uavsearch.evaluation import TrainedTeam
from uavsearch.teams import make_team

pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(scope="module")
def model():
    """DiscreteMADDPG after learn(300) on 2 copies of the tiny game."""
    return trained(DiscreteMADDPG)


def test_straight_through_by_hand():
    logits = th.tensor([[0.0, math.log(3.0)]], requires_grad=True)
    gumbels = th.zeros(1, 2)  # no noise: softmax (1/4, 3/4), argmax the second action
    y = straight_through(logits, gumbels)
    assert y.tolist() == [[0.0, 1.0]]  # forward: the one-hot of the drawn action
    (y * th.tensor([1.0, 2.0])).sum().backward()
    # backward: d/dz sum_a s_a c_a = s (c - s.c) with s = (1/4, 3/4), c = (1, 2), s.c = 7/4
    assert logits.grad[0].tolist() == pytest.approx([0.25 * (1 - 1.75), 0.75 * (2 - 1.75)])
    hot = straight_through(th.tensor([[0.0, 0.0, 0.0]]), th.tensor([[0.1, 2.0, 0.3]]), temperature=0.5)
    assert hot.tolist() == [[0.0, 1.0, 0.0]]  # the noise decides the draw
    masked = th.tensor([[-math.inf, 0.0, 1.0]], requires_grad=True)
    y = straight_through(masked, gumbel_noise(masked))
    assert y[0, 0] == 0 and y.sum() == 1
    (y * th.tensor([5.0, 1.0, 2.0])).sum().backward()
    assert th.isfinite(masked.grad).all() and masked.grad[0, 0] == 0


def test_table_wiring_and_exploration(model):
    assert algo_class("maddpg", "discrete") is DiscreteMADDPG and ALGOS["maddpg"] is MADDPG
    assert isinstance(model.policy, DiscreteMADDPGPolicy) and model.action_noise is None
    assert model.critic.q_networks[0][-1].out_features == 32 and len(model.critic.q_networks) == 1
    obs = model.env.reset()
    greedy = [model.predict(obs, deterministic=True)[0] for _ in range(3)]
    assert all(np.array_equal(g, greedy[0]) for g in greedy) and greedy[0].dtype.kind == "i"
    drawn = np.concatenate([model.predict(obs, deterministic=False)[0] for _ in range(20)])
    assert len(np.unique(drawn[:, 0])) > 1  # collection samples the categorical
    is_uav = obs[:, 0] > 0.5
    assert (drawn.reshape(20, -1, 3)[:, is_uav, 2] == 0).all()  # never the UAV's dead switch
    with pytest.raises(ValueError, match="action_noise=None"):
        from stable_baselines3.common.noise import NormalActionNoise

        DiscreteMADDPG("MlpPolicy", discrete_env(), action_noise=NormalActionNoise(np.zeros(3), np.ones(3)))


def test_one_update_is_discrete_maddpgs(model, monkeypatch):
    """One gradient step on a fixed batch: y_i = r_i + gamma (1 - d_i) Q^targ,i(s', a'_-i, a'_i), every a'_k a
    Gumbel-max draw of the target actor; the actor loss -mean_i sum_a y_ST(a) Q^i(s, a_-i, a) + 1e-3 mean(logits^2);
    both targets move by polyak."""
    np.random.seed(2)
    data = model.replay_buffer.sample(8)
    monkeypatch.setattr(model.replay_buffer, "sample", lambda *args, **kwargs: data)
    actor, actor_target, critic, critic_target = (copy.deepcopy(m) for m in (
        model.actor, model.actor_target, model.critic, model.critic_target))
    joint, n = model.actor.joint, data.observations.shape[1]
    th.manual_seed(11)
    model.train(gradient_steps=1, batch_size=8)
    logged = model.logger.name_to_value
    th.manual_seed(11)  # the same Gumbel noise, drawn in the same order
    with th.no_grad():
        next_logits = actor_target.logits(data.next_observations.flatten(0, 1)).reshape(8, n, -1)
        drawn = (next_logits + gumbel_noise(next_logits)).argmax(-1)  # (B, n)
        q_next = critic_target(data.next_observations, joint.to_digits(drawn))[0]
        y = data.rewards + model.gamma * (1 - data.dones) * q_next.gather(-1, drawn.unsqueeze(-1)).squeeze(-1)
        q = critic(data.observations, data.actions)[0]
        taken = joint.index(joint.canonical(data.actions, data.observations))
        want_critic = 0.5 * ((q.gather(-1, taken.unsqueeze(-1)).squeeze(-1) - y) ** 2).mean()
        logits = actor.logits(data.observations.flatten(0, 1)).reshape(8, n, -1)
        chosen = (logits + gumbel_noise(logits)).argmax(-1)
        penalty = logits.masked_fill(logits.isinf(), 0.0).pow(2).mean()
        want_actor = -q.gather(-1, chosen.unsqueeze(-1)).mean() + 1e-3 * penalty
    assert logged["train/critic_loss"] == pytest.approx(want_critic.item(), rel=1e-4)
    assert logged["train/actor_loss"] == pytest.approx(want_actor.item(), rel=1e-4)
    for new, old_target, target in ((model.actor, actor_target, model.actor_target),
                                    (model.critic, critic_target, model.critic_target)):
        for p, p_old, p_target in zip(new.parameters(), old_target.parameters(), target.parameters()):
            th.testing.assert_close(p_target, (1 - model.tau) * p_old + model.tau * p)


def test_save_load_round_trip(model, tmp_path):
    path = tmp_path / "m.zip"
    model.save(path)
    obs = model.env.reset()
    want, _ = model.predict(obs, deterministic=True)
    for loaded in (MADDPG.load(path), load_model(MADDPG, path), DiscreteMADDPG.load(path, env=model.env)):
        assert type(loaded) is DiscreteMADDPG and loaded.logits_penalty == model.logits_penalty
        np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], want)
    loaded.learn(total_timesteps=60, reset_num_timesteps=False)


def test_learns_on_a_tiny_sea():
    """6,000 agent-steps (~15 s): discrete MADDPG finds the UUV near the datum clearly more often than random."""
    m = DiscreteMADDPG("MlpPolicy", discrete_env(n_envs=4), seed=0, learning_rate=1e-3, batch_size=64,
                       buffer_size=20_000, gamma=0.95, tau=0.01, learning_starts=300,
                       policy_kwargs={"net_arch": [64, 64], "action_masks": MASKS})
    m.learn(6_000)
    learned = tiny_sea_success(lambda e, s: TrainedTeam(m, e), "discrete")
    random = tiny_sea_success(lambda e, s: make_team("random", e, s), "discrete")
    assert learned >= random + 0.25, (learned, random)
