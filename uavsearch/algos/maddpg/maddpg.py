"""MADDPG (Lowe et al. 2017): decentralized deterministic actors, a centralized critic (SB3's TD3, train() replaced).

Differences from SB3's TD3, and nothing else:

- the policy is :class:`MADDPGPolicy`: TD3's deterministic actor mu(o_i), shared by all agents, and MADSAC's
  centralized critic Q(o_1..o_n, a_1..a_n) with one output per agent (Q^i for agent i's own return);
- the replay buffer is :class:`JointReplayBuffer`: a sample is every agent's row of one copy at one time;
- defaults: ``n_critics=1`` (in ``policy_kwargs``), ``policy_delay=1``, ``target_policy_noise=0.0`` and
  ``target_noise_clip=0.0``: no target policy smoothing (TD3's clipped noise is used when set > 0);
- ``train()``: for every agent i,
  target y_i = r_i + gamma (1 - d_i) min_j Q_j^targ,i(s', a'_1..a'_n), a'_k = mu^targ(o'_k) for every agent
  (min over j is Q^targ,i itself with one critic);
  critic loss = sum_j MSE(Q_j^i(s, a_1..a_n), y_i) over samples and agents;
  actor loss = -mean_i Q_1^i(s, a_1..mu(o_i)..a_n): only agent i's action from the current actor, the others' from
  the buffer (MADDPG's form; the n variants in one critic pass of B * n).

As in TD3: the actor and both targets (polyak, ``tau``) update every ``policy_delay`` gradient steps; exploration is
SB3's ``action_noise`` (e.g. ``NormalActionNoise``), drawn independently per row (agent) by SB3's
``VectorizedActionNoise``. The VecEnv is one of agent rows (:func:`uavsearch.envs.vec.make_vec_env`): timesteps count
agent-steps, and ``batch_size`` counts joint transitions (each holds n_agents rows). n-step returns are not supported.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.utils import polyak_update
from torch.nn import functional as F

from uavsearch.algos.common import JointTransitions
from uavsearch.algos.maddpg.policies import MADDPGPolicy


class MADDPG(JointTransitions, TD3):
    """Multi-agent DDPG with a shared deterministic actor and a centralized critic; takes SB3 TD3's arguments, plus:

    :param n_agents: agents per game copy (rows per copy in the VecEnv); read from ``env.n_agents`` when None
        (:func:`uavsearch.envs.vec.make_vec_env` and :func:`uavsearch.envs.vec.vectorize` set it)
    :param policy_delay: the actor and the targets update once every ``policy_delay`` gradient steps (1: MADDPG)
    :param target_policy_noise: std of TD3's target policy smoothing noise; 0 (MADDPG) for none
    :param target_noise_clip: clip of that noise
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MADDPGPolicy, "MADDPGPolicy": MADDPGPolicy}
    policy: MADDPGPolicy

    def __init__(self, policy, env, *args, n_agents: int | None = None, policy_delay: int = 1,
                 target_policy_noise: float = 0.0, target_noise_clip: float = 0.0, **kwargs):
        init_setup_model = kwargs.pop("_init_setup_model", True)
        super().__init__(policy, env, *args, policy_delay=policy_delay, target_policy_noise=target_policy_noise,
                         target_noise_clip=target_noise_clip, _init_setup_model=False, **kwargs)
        self._init_joint(n_agents, init_setup_model)

    @staticmethod
    def _act(actor: th.nn.Module, obs: th.Tensor) -> th.Tensor:
        """mu(o_k) for every agent of every sample, each on its own observation: (B, n, *obs_shape) -> (B, n, A)."""
        return actor(obs.flatten(0, 1)).reshape(*obs.shape[:2], -1)

    def train(self, gradient_steps: int, batch_size: int = 100) -> None:
        # Switch to train mode (this affects batch norm / dropout)
        self.policy.set_training_mode(True)

        # Update learning rate according to lr schedule
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])

        logs: dict[str, list[float]] = {"critic_loss": [], "actor_loss": []}
        for _ in range(gradient_steps):
            self._n_updates += 1
            # Joint transitions: observations (B, n, *obs_shape), actions (B, n, A), rewards and dones (B, n)
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            self._update(replay_data, logs)

            # Delayed target updates, after the actor's
            if self._n_updates % self.policy_delay == 0:
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)
                # Copy running stats, see GH issue #996
                polyak_update(self.critic_batch_norm_stats, self.critic_batch_norm_stats_target, 1.0)
                polyak_update(self.actor_batch_norm_stats, self.actor_batch_norm_stats_target, 1.0)

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        for key, values in logs.items():
            if values:  # the actor's only on the steps it updates
                self.logger.record(f"train/{key}", np.mean(values))

    def _update(self, replay_data, logs: dict[str, list[float]]) -> None:
        """One gradient step's losses on one batch: the critic's, then (every ``policy_delay`` steps) the actor's."""
        states = getattr(replay_data, "states", None)  # (B, state_dim) for a critic on a state, else None
        next_states = getattr(replay_data, "next_states", None)
        with th.no_grad():
            # a'_k = mu^targ(o'_k) for every agent, plus TD3's clipped smoothing noise only when asked for
            next_actions = self._act(self.actor_target, replay_data.next_observations)
            if self.target_policy_noise > 0:
                noise = next_actions.clone().normal_(0, self.target_policy_noise)
                noise = noise.clamp(-self.target_noise_clip, self.target_noise_clip)
                next_actions = (next_actions + noise).clamp(-1, 1)

            # Min over the critics' targets (Q^targ itself with one critic): (B, n), one value per agent
            next_q_values = th.stack(self.critic_target(replay_data.next_observations, next_actions,
                                                        states=next_states))
            next_q_values = next_q_values.min(dim=0).values
            discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma  # n-step
            target_q_values = replay_data.rewards + (1 - replay_data.dones) * discounts * next_q_values

        # Get current Q-values estimates for each critic network: each (B, n)
        current_q_values = self.critic(replay_data.observations, replay_data.actions, states=states)

        # Compute critic loss
        critic_loss = sum(F.mse_loss(current_q, target_q_values) for current_q in current_q_values)
        assert isinstance(critic_loss, th.Tensor)
        logs["critic_loss"].append(critic_loss.item())
        self._optimize(self.critic.optimizer, critic_loss)

        # Delayed policy updates
        if self._n_updates % self.policy_delay == 0:
            # Actor loss: -mean_i Q_1^i(s, a_1..mu(o_i)..a_n), the other agents' actions from the buffer
            actions_pi = self._act(self.actor, replay_data.observations)
            q_pi = self.critic.q1_forward(replay_data.observations, replay_data.actions, own_actions=actions_pi,
                                          states=states)
            actor_loss = -q_pi.mean()
            logs["actor_loss"].append(actor_loss.item())
            self._optimize(self.actor.optimizer, actor_loss)
