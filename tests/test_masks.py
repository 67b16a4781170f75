"""The UAVs' dead action dimension (a3 with shared spaces) is masked out of the SAC family's log-probability, entropy
target and critic input: a UAV's entropy term and Q do not move with its a3; the helicopter's do."""

from __future__ import annotations

import pytest
import torch as th

from uavsearch.algos import MADDPG, MADSAC, SAC
from uavsearch.algos.advice import AdvisedSACPolicy, MaskedActor
from uavsearch.training.experiment import TrainArgs, train, type_action_masks
from uavsearch.envs.vec import make_vec_env
from conftest import TINY_LEARNING

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def kw() -> dict:  # a fresh dict each time: SB3 writes into policy_kwargs (use_sde for SAC)
    return dict(learning_starts=10, batch_size=16, buffer_size=500,
                policy_kwargs=dict(net_arch=[32, 32], action_masks=type_action_masks(4)))


def _rows(env):
    return th.as_tensor(env.reset())[:3]  # uav_0, uav_1, helicopter_0 of copy 0


def _a3(actions, value):
    out = actions.clone()
    out[..., 3] = value
    return out


def test_sac_uav_log_prob_and_q_ignore_a3():
    env = make_vec_env(n_envs=1, seed=0, **TINY_LEARNING)
    model = SAC(AdvisedSACPolicy, env, seed=0, **kw())
    actor, critic = model.actor, model.critic
    assert isinstance(actor, MaskedActor)
    obs = _rows(env)
    mean, log_std, _ = actor.get_action_dist_params(obs)
    g = th.zeros(3, 4)
    lp, lp2 = actor.log_prob_of(obs, mean, log_std, g), actor.log_prob_of(obs, mean, log_std, _a3(g, 1.5))
    assert th.allclose(lp[:2], lp2[:2]) and not th.isclose(lp[2], lp2[2])
    a = th.zeros(3, 4)
    q, q2 = critic(obs, a)[0], critic(obs, _a3(a, 0.9))[0]
    assert th.allclose(q[:2], q2[:2]) and not th.isclose(q[2], q2[2])


@pytest.mark.parametrize("algo", [MADSAC, MADDPG])
def test_centralized_q_ignores_uav_a3(algo):
    env = make_vec_env(n_envs=1, seed=0, **TINY_LEARNING)
    model = algo("MlpPolicy", env, seed=0, **kw())
    obs = _rows(env).unsqueeze(0)  # (1, n, obs)
    a = th.zeros(1, 3, 4)
    for changed_agent, moves in ((0, False), (1, False), (2, True)):
        b = a.clone()
        b[0, changed_agent, 3] = 0.9
        q, q2 = model.critic(obs, a)[0], model.critic(obs, b)[0]
        assert th.allclose(q, q2) != moves  # every agent's Q_i moves with the helicopter's a3 only


def test_train_masks_and_scales_the_entropy_target(tmp_path):
    # the continuous relaxation's rule (madsac's default is discrete: tests/test_madsac_discrete.py)
    run = train(TrainArgs(algo="madsac", timesteps=30, log_dir=str(tmp_path), progress=False,
                          set=("learning_starts=10", "env_kwargs.t_max_min=2", "target_entropy=-2",
                               "action_mode=continuous")))
    from uavsearch.algos import MADSAC as M

    model = M.load(run / "model.zip")
    assert model.policy.action_masks == type_action_masks(4)
    assert model.target_entropy == pytest.approx(-2.0 * (3 + 3 + 4) / 3 / 4)  # over the dimensions used
    run = train(TrainArgs(algo="madsac", timesteps=30, log_dir=str(tmp_path / "off"), progress=False,
                          set=("learning_starts=10", "env_kwargs.t_max_min=2", "target_entropy=-2",
                               "mask_unused_actions=false", "action_mode=continuous")))
    model = M.load(run / "model.zip")
    assert model.policy.action_masks is None and model.target_entropy == -2.0
