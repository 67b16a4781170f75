"""Discrete MADDPG: MADDPG for discrete actions as Lowe et al. 2017 built it, with a Gumbel-softmax actor.

Differences from :class:`~uavsearch.algos.maddpg.MADDPG` (SB3's TD3 with a centralized critic), and nothing else:

- actions are discrete (``action_mode: discrete``): the policy is :class:`DiscreteMADDPGPolicy`, the categorical
  actor of :mod:`uavsearch.algos.categorical` over agent i's joint own action (a UAV's dead switch masked out) and
  discrete MADSAC's critic Q^i(s, a_-i, .), one output per own action, the others' actions one-hot from the buffer;
- exploration is the actor's own sampling (a Gumbel-max draw from the categorical), not ``action_noise``;
  ``predict(deterministic=True)`` plays the most likely joint action;
- ``train()``: for every agent i,
  target y_i = r_i + gamma (1 - d_i) Q^targ,i(s', a'_-i, a'_i), every a'_k a one-hot Gumbel-softmax draw of the
  *target* actor (as Lowe et al.'s code draws the target policy's actions);
  critic loss = 1/2 MSE(Q^i(s, a_-i, a_i), y_i) (discrete MADSAC's, on the stored action);
  actor loss = -mean_i sum_a y_i(a) Q^i(s, a_-i, a) + ``logits_penalty`` * mean(logits^2), where y_i is the
  straight-through Gumbel-softmax of pi(.|o_i): one-hot forward (the action the env would take), the gradient of
  the relaxed softmax((logits + g) / ``gumbel_temperature``) backward; the logits penalty is Lowe et al.'s code's
  (1e-3), which keeps the logits, and so the gradient's softmax, from saturating; Q^i on the critic pass this
  gradient step already made (before the critic's update).
"""

from __future__ import annotations

from typing import ClassVar

import torch as th
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch.nn import functional as F

from uavsearch.algos.categorical import CategoricalActor, DiscreteActionSpaces, actor_kwargs_of
from uavsearch.algos.maddpg.maddpg import MADDPG
from uavsearch.algos.maddpg.policies import MADDPGPolicy
from uavsearch.algos.madsac.discrete import critic_loss, td_target
from uavsearch.algos.madsac.discrete_policies import DiscreteCentralizedCritic


def gumbel_noise(like: th.Tensor) -> th.Tensor:
    """Standard Gumbel noise g = -log(-log(u)), u ~ U(0, 1), of ``like``'s shape."""
    return -th.empty_like(like).exponential_().log()


def straight_through(logits: th.Tensor, gumbels: th.Tensor, temperature: float = 1.0) -> th.Tensor:
    """The straight-through Gumbel-softmax of ``logits`` (..., K) with noise ``gumbels``: forward the one-hot of
    argmax(logits + g), backward the gradient of softmax((logits + g) / temperature). -inf logits get nothing."""
    soft = th.softmax((logits + gumbels) / temperature, dim=-1)
    hard = F.one_hot(soft.argmax(-1), logits.shape[-1]).to(soft.dtype)
    return hard - soft.detach() + soft


class DiscreteMADDPGPolicy(MADDPGPolicy):
    """MADDPGPolicy with a :class:`~uavsearch.algos.categorical.CategoricalActor` (and its target) and a
    :class:`~uavsearch.algos.madsac.discrete_policies.DiscreteCentralizedCritic`; ``predict`` samples the
    categorical unless ``deterministic`` (TD3's deterministic actor ignores it).

    :param args, kwargs: as :class:`~uavsearch.algos.maddpg.policies.MADDPGPolicy`
    """

    actor: CategoricalActor
    actor_target: CategoricalActor
    critic_class = DiscreteCentralizedCritic

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> CategoricalActor:
        actor_kwargs = actor_kwargs_of(self._update_features_extractor(self.actor_kwargs, features_extractor))
        return CategoricalActor(**actor_kwargs, action_masks=self.action_masks).to(self.device)

    def _predict(self, observation: th.Tensor, deterministic: bool = False) -> th.Tensor:
        return self.actor(observation, deterministic)


class DiscreteMADDPG(MADDPG, DiscreteActionSpaces):
    """MADDPG on discrete actions; takes MADDPG's arguments, plus:

    :param gumbel_temperature: the relaxed softmax's temperature in the actor's gradient (> 0; 1: Lowe et al.)
    :param logits_penalty: weight of mean(logits^2) in the actor loss (>= 0; 1e-3: Lowe et al.'s code)
    :param uniform_exploration: fraction of an agent's collection steps played uniformly at random (see
        :class:`~uavsearch.algos.categorical.DiscreteActionSpaces`); in [0, 1]
    :param action_noise, target_policy_noise: None and 0 only (the actor explores by sampling)
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": DiscreteMADDPGPolicy, "DiscreteMADDPGPolicy": DiscreteMADDPGPolicy}
    policy: DiscreteMADDPGPolicy
    continuous_class = MADDPG  # the twin a continuous model loads as

    def __init__(self, policy, env, *args, gumbel_temperature: float = 1.0, logits_penalty: float = 1e-3,
                 uniform_exploration: float = 0.0, **kwargs):
        if kwargs.get("action_noise") is not None or kwargs.get("target_policy_noise", 0.0):
            raise ValueError("DiscreteMADDPG explores by sampling its categorical actor; allowed: action_noise=None, "
                             "target_policy_noise=0")
        if not gumbel_temperature > 0 or logits_penalty < 0:
            raise ValueError(f"gumbel_temperature = {gumbel_temperature}, logits_penalty = {logits_penalty}; allowed: "
                             "a temperature > 0 and a penalty >= 0")
        self.gumbel_temperature, self.logits_penalty = float(gumbel_temperature), float(logits_penalty)
        self._set_uniform_exploration(uniform_exploration)
        super().__init__(policy, env, *args, **kwargs)

    @staticmethod
    def _logits(actor: CategoricalActor, obs: th.Tensor) -> th.Tensor:
        """pi's logits for every agent of every sample: (B, n, *obs_shape) -> (B, n, K), -inf on invalid actions."""
        return actor.logits(obs.flatten(0, 1)).reshape(*obs.shape[:2], -1)

    def _update(self, replay_data, logs: dict[str, list[float]]) -> None:
        """One gradient step's losses on one batch: the critic's, then (every ``policy_delay`` steps) the actor's.
        Observations (B, n, *obs_shape), actions (B, n, D) digits; every Q is (B, n, K)."""
        states = getattr(replay_data, "states", None)  # (B, state_dim) for a critic on a state, else None
        next_states = getattr(replay_data, "next_states", None)
        obs, next_obs, joint = replay_data.observations, replay_data.next_observations, self.actor.joint
        with th.no_grad():
            # a'_k: one Gumbel-max draw of the target actor for every agent (its one-hot picks agent i's own Q)
            next_logits = self._logits(self.actor_target, next_obs)
            next_one_hot = straight_through(next_logits, gumbel_noise(next_logits), self.gumbel_temperature)
            next_actions = joint.to_digits(next_one_hot.argmax(-1))
            next_q = th.stack(self.critic_target(next_obs, next_actions, states=next_states)).min(dim=0).values
            discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma  # n-step
            target_q_values = td_target(replay_data.rewards, replay_data.dones, discounts,
                                        (next_one_hot * next_q).sum(-1))

        current_q_values = self.critic(obs, replay_data.actions, states=states)
        loss = critic_loss(current_q_values, joint.index(joint.canonical(replay_data.actions, obs)), target_q_values)
        logs["critic_loss"].append(loss.item())
        self._optimize(self.critic.optimizer, loss)

        # Delayed policy updates: -Q^i at the straight-through draw of pi(.|o_i), the others' actions from the buffer
        if self._n_updates % self.policy_delay == 0:
            logits = self._logits(self.actor, obs)
            chosen = straight_through(logits, gumbel_noise(logits), self.gumbel_temperature)
            q_pi = (chosen * current_q_values[0].detach()).sum(-1)
            policy_loss = -q_pi.mean() + self.logits_penalty * logits.masked_fill(logits.isinf(), 0.0).pow(2).mean()
            logs["actor_loss"].append(policy_loss.item())
            self._optimize(self.actor.optimizer, policy_loss)
