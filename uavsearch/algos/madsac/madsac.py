"""MADSAC: multi-agent SAC with decentralized actors and a centralized critic (SB3's SAC, train() replaced).

Differences from SB3's SAC, and nothing else:

- the policy is :class:`MADSACPolicy` (shared actor pi(a_i|o_i), twin critic Q_j(o_1..o_n, a_1..a_n) per agent);
- the replay buffer is :class:`JointReplayBuffer`: a sample is every agent's row of one copy at one time;
- ``train()``: for every agent i,
  target y_i = r_i + gamma (1 - d_i) (min_j Q_j^targ,i(s', a'_1..a'_n) - alpha log pi(a'_i|o'_i)), a'_k ~ pi(.|o'_k);
  actor loss = mean_i [alpha log pi(a~_i|o_i) - min_j Q_j^i(s, a~_1..a~_n)], a~_k ~ pi(.|o_k) for every agent
  (``policy_gradient="joint"``, FACMAC's centralised gradient) or with only agent i's action from pi and the
  others' from the buffer (``"own"``, MADDPG's form); alpha is tuned against
  ``target_entropy`` (default -dim(A), one agent's action); the actor and alpha update every ``policy_delay``
  gradient steps, from gradient step ``actor_starts`` on (the critic learns first);
- with ``policy_kwargs["critic_observes"] = "state"`` the critic sees the env's global ``state()`` (the buffer keeps
  it per copy; the VecEnv must put it in the infos: ``make_vec_env(..., with_state=True)``);
- with an :class:`~uavsearch.algos.advice.AdvisedActor`, ``advice_weight`` adds advice_weight * mean(mu(o)^2), the
  squared departure from the advice before the squash, to the actor loss.

The VecEnv is one of agent rows (:func:`uavsearch.envs.vec.make_vec_env`): timesteps count agent-steps, as for SAC on the
same VecEnv, and ``batch_size`` counts joint transitions (each holds n_agents rows).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import ClassVar

import numpy as np
import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.utils import polyak_update
from torch.nn import functional as F

from uavsearch.algos.advice import AdvisedActor
from uavsearch.algos.common import JointTransitions
from uavsearch.algos.madsac.policies import MADSACPolicy


class MADSAC(JointTransitions, SAC):
    """Multi-agent SAC with a centralized critic; takes SB3 SAC's arguments, plus:

    :param n_agents: agents per game copy (rows per copy in the VecEnv); read from ``env.n_agents`` when None
        (:func:`uavsearch.envs.vec.make_vec_env` and :func:`uavsearch.envs.vec.vectorize` set it)
    :param policy_delay: the actor and the entropy temperature update once every ``policy_delay`` gradient steps
        (1, the SAC default, updates them at every step)
    :param policy_gradient: ``"own"`` (default): the actor loss evaluates min_j Q_j^i(s, a_1..a~_i..a_n) with
        only agent i's action from the actor and the others' from the buffer (MADDPG's form); ``"joint"``: every
        agent's action drawn from the current actor (the centralised policy gradient of FACMAC, Peng et al. 2021),
        which on our game let the actor exploit the critic's errors off the data (docs/research_log.md, "Actor
        loss"). One critic pass either way
    :param actor_starts: gradient steps of the critic alone before the actor and the temperature first update
        (0: from the first); a policy that starts from good advice is not then moved by an untrained critic
    :param advice_weight: weight of the penalty on the advised actor's departure from the advice (0: none; needs
        an AdvisedActor when > 0); a sequence gives one weight per agent slot of a copy (e.g. the UAVs held to the
        advice, the helicopter free)
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MADSACPolicy, "MADSACPolicy": MADSACPolicy}
    policy: MADSACPolicy

    def __init__(self, policy, env, *args, n_agents: int | None = None, policy_delay: int = 1,
                 policy_gradient: str = "own", actor_starts: int = 0, advice_weight: float | Sequence[float] = 0.0,
                 **kwargs):
        if policy_gradient not in ("joint", "own"):
            raise ValueError(f"policy_gradient {policy_gradient!r} is not allowed; allowed: 'joint', 'own'")
        self.policy_gradient = policy_gradient
        self.actor_starts, self.advice_weight = actor_starts, advice_weight
        init_setup_model = kwargs.pop("_init_setup_model", True)
        super().__init__(policy, env, *args, _init_setup_model=False, **kwargs)
        self.policy_delay = policy_delay
        self._init_joint(n_agents, init_setup_model)
        if self.n_agents is not None:
            weights = self.advice_weights or []
            if not np.isscalar(advice_weight) and len(advice_weight) != self.n_agents or any(w < 0 for w in weights):
                raise ValueError(f"advice_weight = {advice_weight}; allowed: a number >= 0, or one per agent of a "
                                 f"copy ({self.n_agents})")
            if init_setup_model and weights and not isinstance(self.actor, AdvisedActor):
                raise ValueError(f"advice_weight = {advice_weight} needs an advised actor (policy_kwargs "
                                 "advice_columns, or train.py's policy.advice_gain > 0); allowed without one: 0")

    @property
    def advice_weights(self) -> list[float] | None:
        """``advice_weight`` as one weight per agent slot, or None when every weight is 0."""
        w = self.advice_weight
        weights = [float(w)] * self.n_agents if np.isscalar(w) else [float(v) for v in w]
        return weights if any(weights) else None

    def _actor_action_log_prob(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """a_i ~ pi(.|o_i) for every agent of every sample: obs (B, n, *obs_shape) -> (B, n, A), log_prob (B, n)."""
        batch, n = obs.shape[:2]
        actions, log_prob = self.actor.action_log_prob(obs.flatten(0, 1))
        return actions.reshape(batch, n, -1), log_prob.reshape(batch, n)

    def _q_own_action_replaced(self, obs: th.Tensor, actions: th.Tensor, actions_pi: th.Tensor,
                               states: th.Tensor | None = None) -> th.Tensor:
        """min_j Q_j^i(s, a_1 .. a~_i .. a_n) for every agent i: (B, n, *obs_shape), (B, n, A), (B, n, A) -> (B, n).
        One critic pass: agent i's row takes its own action from ``actions_pi``, the others' from the buffer."""
        return th.stack(self.critic(obs, actions, own_actions=actions_pi, states=states)).min(dim=0).values

    def train(self, gradient_steps: int, batch_size: int = 64) -> None:
        # Switch to train mode (this affects batch norm / dropout)
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers += [self.ent_coef_optimizer]
        self._update_learning_rate(optimizers)

        logs: dict[str, list[float]] = {key: [] for key in self.logged}
        for gradient_step in range(gradient_steps):
            self._n_updates += 1
            # Joint transitions: observations (B, n, *obs_shape), actions (B, n, A), rewards and dones (B, n)
            replay_data = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            if self.use_sde:
                self.actor.reset_noise()

            if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
                ent_coef = th.exp(self.log_ent_coef.detach())
            else:
                ent_coef = self.ent_coef_tensor
            logs["ent_coef"].append(ent_coef.item())
            self._update(replay_data, ent_coef, logs)

            # Update target networks
            if gradient_step % self.target_update_interval == 0:
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                # Copy running stats, see SB3 GH issue #996
                polyak_update(self.batch_norm_stats, self.batch_norm_stats_target, 1.0)

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        for key, values in logs.items():
            if values:  # the actor's and the temperature's only on the steps they update
                self.logger.record(f"train/{key}", np.mean(values))

    # what train() logs (means over its gradient steps), in this order
    logged: ClassVar[tuple[str, ...]] = ("ent_coef", "critic_loss", "actor_loss", "ent_coef_loss")

    def _actor_due(self) -> bool:
        """The delayed actor and temperature update on this gradient step (every ``policy_delay``, after
        ``actor_starts``)."""
        return self._n_updates % self.policy_delay == 0 and self._n_updates > self.actor_starts

    def _update(self, replay_data, ent_coef: th.Tensor, logs: dict[str, list[float]]) -> None:
        """One gradient step's losses on one batch: the critic's, then (delayed) the temperature's and the actor's."""
        states = getattr(replay_data, "states", None)  # (B, state_dim) for a critic on state(), else None
        next_states = getattr(replay_data, "next_states", None)
        with th.no_grad():
            # a'_k ~ pi(.|o'_k) for every agent, each from its own observation only
            next_actions, next_log_prob = self._actor_action_log_prob(replay_data.next_observations)
            next_q_values = th.stack(self.critic_target(replay_data.next_observations, next_actions,
                                                        states=next_states))
            next_q_values = next_q_values.min(dim=0).values - ent_coef * next_log_prob  # (B, n)
            discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma  # n-step
            target_q_values = replay_data.rewards + (1 - replay_data.dones) * discounts * next_q_values

        current_q_values = self.critic(replay_data.observations, replay_data.actions, states=states)
        critic_loss = 0.5 * sum(F.mse_loss(current_q, target_q_values) for current_q in current_q_values)
        assert isinstance(critic_loss, th.Tensor)  # for type checker
        logs["critic_loss"].append(critic_loss.item())
        self._optimize(self.critic.optimizer, critic_loss)

        # Delayed actor and temperature updates
        if not self._actor_due():
            return
        actions_pi, log_prob = self._actor_action_log_prob(replay_data.observations)
        if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
            # As SB3: detach log_prob, so that only alpha moves with this loss
            ent_coef_loss = -(self.log_ent_coef * (log_prob + self.target_entropy).detach()).mean()
            logs["ent_coef_loss"].append(ent_coef_loss.item())
            self._optimize(self.ent_coef_optimizer, ent_coef_loss)

        if self.policy_gradient == "joint":  # every agent acts from pi: one critic pass (as FACMAC)
            min_qf_pi = th.stack(self.critic(replay_data.observations, actions_pi, states=states))
            min_qf_pi = min_qf_pi.min(dim=0).values
        else:  # only agent i's action from pi, the others' from the buffer (as MADDPG)
            min_qf_pi = self._q_own_action_replaced(replay_data.observations, replay_data.actions, actions_pi, states)
        actor_loss = (ent_coef * log_prob - min_qf_pi).mean()
        weights = self.advice_weights
        if weights:
            departure = self.actor.last_correction.reshape(*actions_pi.shape).pow(2).mean(dim=2)  # (B, n)
            actor_loss = actor_loss + (departure * departure.new_tensor(weights)).mean()
        logs["actor_loss"].append(actor_loss.item())
        self._optimize(self.actor.optimizer, actor_loss)
