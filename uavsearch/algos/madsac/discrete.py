"""Discrete MADSAC: SAC-Discrete (Christodoulou 2019) with decentralized actors and a centralized critic.

Differences from :class:`~uavsearch.algos.madsac.MADSAC` (SB3's SAC with a centralized critic), and nothing else:

- actions are discrete (``action_mode: discrete``; Discrete or MultiDiscrete): the policy is
  :class:`DiscreteMADSACPolicy`, a categorical pi(a_i | o_i) over agent i's joint own action (32 for the helicopter,
  the 16 a UAV can tell apart; see :mod:`uavsearch.algos.categorical` for why joint) and twin critics
  Q_j^i(s, a_-i, .) with one output per own action, the other agents' actions from the buffer;
- ``train()``: for every agent i, with every expectation over the own action an exact sum over its K actions
  (no sampling, no reparameterization):
  target y_i = r_i + gamma (1 - d_i) V_i(s'), V_i(s') = sum_a pi(a|o'_i) [min_j Q_j^targ,i(s', a'_-i, a)
  - alpha log pi(a|o'_i)], the others' next actions a'_k ~ pi(.|o'_k) *sampled*: one draw is an unbiased estimate of
  the expectation over them, while feeding their probabilities in would show the critic inputs it never trained on
  (a one-hot is all it sees from the buffer) and is not that expectation, the critic being non-linear in them;
  critic loss = 1/2 sum_j MSE(Q_j^i(s, a_-i, a_i), y_i), a_i the stored action (a UAV's dead switch set to 0);
  actor loss = mean_i sum_a pi(a|o_i) [alpha log pi(a|o_i) - min_j Q_j^i(s, a_-i, a)], a_-i from the buffer
  (MADSAC's ``policy_gradient="own"``), on the Q values of the critic pass this gradient step already made, before
  the critic's update (one critic pass less per step; the values differ by one critic step);
  alpha loss = mean_i log(alpha) [H(pi(.|o_i)) - ratio * log |A_i|]: the target entropy is a fraction
  ``target_entropy_ratio`` of the uniform policy's over the row's *valid* actions (log 16 for a UAV, log 32 for
  the helicopter), not the continuous rule -dim(A). Christodoulou's 0.98 holds the policy near uniform, which on
  this game (rewards of ~0.05 a step) drives alpha up once the policy sharpens, the failure the issue measured; at
  60,000 agent-steps on surveillance level 1 (success on 100 tuning episodes from 10,000) 0.3 collapsed (1%, training
  seed 0), 0.5 gave 42% and 0% (seeds 0 and 1), 0.7 58% and 0%, 0.9 39% (seed 1): the default is 0.7;
- the actor and alpha update every ``policy_delay`` gradient steps (after ``actor_starts``), the targets by polyak
  averaging (``tau``) every ``target_update_interval`` steps, as MADSAC's;
- ``actor_average`` > 0 keeps a Polyak average of the actor (rate ``actor_average`` after each actor update) that
  plays the deterministic policy (evaluation, ``predict(deterministic=True)``), while collection draws from the live
  actor: a run's own evaluations swing by up to 25 points between checkpoints (docs/tuning.md), and the argmax of
  an average moves less than that of the last step's weights (measured there: smoother, not higher);
- collection may play a fraction ``uniform_exploration`` of the steps uniformly at random (hparams: 5%): the 0% runs
  above are a helicopter that never drops a buoy again, the entropy being spent on the heading (see
  :class:`~uavsearch.algos.categorical.DiscreteActionSpaces`); with 5% the seed that had collapsed gave 54% (0.5)
  and 62% (0.7), and 0.7 gave 39 to 62% on three seeds.

Of the fixes of Zhou et al. 2022 ("Revisiting Discrete SAC") none is built in: their entropy penalty needs the
behaviour policy's entropy stored with every transition (SB3's buffer keeps none), and their double *average*
Q target replaces the twin-min this algorithm keeps by design; the failure measured here was a switch given up
(entropy spent elsewhere), which uniform exploration answers and neither of their fixes does.

:class:`DiscreteSAC` is the same with one agent per copy (``n_agents=1``): independent learners, the critic on the
agent's own observation and nothing of the others (the paper's SAC row). The VecEnv is one of agent rows
(:func:`uavsearch.envs.vec.make_vec_env`); ``batch_size`` counts joint transitions (rows for DiscreteSAC).
"""

from __future__ import annotations

import math
from typing import ClassVar

import torch as th
from stable_baselines3 import SAC
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.utils import polyak_update
from torch.nn import functional as F

from uavsearch.algos.categorical import DiscreteActionSpaces, entropy_of
from uavsearch.algos.madsac.discrete_policies import DiscreteMADSACPolicy
from uavsearch.algos.madsac.madsac import MADSAC


def soft_value(probs: th.Tensor, log_probs: th.Tensor, q: th.Tensor, alpha: th.Tensor | float) -> th.Tensor:
    """V = sum_a pi(a) [Q(a) - alpha log pi(a)] over the last axis (K own actions): (..., K) -> (...)."""
    return (probs * (q - alpha * log_probs)).sum(-1)


def td_target(rewards: th.Tensor, dones: th.Tensor, discounts: th.Tensor | float, next_value: th.Tensor) -> th.Tensor:
    """y = r + gamma (1 - d) V(s'), elementwise (d excludes time-limit truncations, as SB3's buffer gives it)."""
    return rewards + (1 - dones) * discounts * next_value


def critic_loss(q_values: tuple[th.Tensor, ...], taken: th.Tensor, target: th.Tensor) -> th.Tensor:
    """1/2 sum_j MSE(Q_j(a_taken), y): ``q_values`` each (..., K), ``taken`` (...) joint indices, ``target`` (...)."""
    index = taken.unsqueeze(-1)
    return 0.5 * sum(F.mse_loss(q.gather(-1, index).squeeze(-1), target) for q in q_values)


def actor_loss(probs: th.Tensor, log_probs: th.Tensor, q_min: th.Tensor, alpha: th.Tensor | float) -> th.Tensor:
    """mean sum_a pi(a) [alpha log pi(a) - min_j Q_j(a)] (``q_min`` is not differentiated): (..., K) -> ()."""
    return (probs * (alpha * log_probs - q_min.detach())).sum(-1).mean()


def alpha_loss(log_alpha: th.Tensor, entropy: th.Tensor, target_entropy: th.Tensor | float) -> th.Tensor:
    """mean log(alpha) (H - H_target), H not differentiated: alpha falls while the entropy is above its target
    (SB3's ``-log_alpha (log pi + target)`` with the exact entropy in place of -log pi of a sample)."""
    return (log_alpha * (entropy - target_entropy).detach()).mean()


class DiscreteMADSAC(MADSAC, DiscreteActionSpaces):
    """MADSAC on discrete actions; takes MADSAC's arguments (SB3 SAC's, plus ``n_agents``, ``policy_delay``,
    ``actor_starts``), plus:

    :param target_entropy_ratio: the entropy target of automatic alpha, as a fraction of log |A_i| (nats), |A_i|
        the row's valid joint actions; in [0, 1]
    :param uniform_exploration: fraction of an agent's collection steps played uniformly at random (see
        :class:`~uavsearch.algos.categorical.DiscreteActionSpaces`); in [0, 1]
    :param actor_average: rate of the Polyak-averaged actor that plays deterministically, per actor update; in
        [0, 1), 0 for none (the live actor plays)
    :param policy_gradient: ``"own"`` only (the others' actions from the buffer)
    :param target_entropy: ``"auto"`` only (set by ``target_entropy_ratio``; a number is the continuous rule)
    :param advice_weight: 0 only (the advised actor is continuous)
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {
        "MlpPolicy": DiscreteMADSACPolicy, "DiscreteMADSACPolicy": DiscreteMADSACPolicy}
    policy: DiscreteMADSACPolicy
    continuous_class = MADSAC  # the twin a continuous model loads as

    actor_average: float = 0.0  # a class default: a model saved before the option loads without it

    def __init__(self, policy, env, *args, target_entropy_ratio: float = 0.7, uniform_exploration: float = 0.0,
                 actor_average: float = 0.0, **kwargs):
        for name, allowed in (("policy_gradient", "own"), ("target_entropy", "auto")):
            if kwargs.get(name, allowed) != allowed:
                raise ValueError(f"{type(self).__name__}: {name} = {kwargs[name]!r}; allowed with discrete actions: "
                                 f"{allowed!r}" + (" (set target_entropy_ratio)" if name == "target_entropy" else ""))
        if not 0.0 <= target_entropy_ratio <= 1.0:
            raise ValueError(f"target_entropy_ratio = {target_entropy_ratio}; allowed: a number in [0, 1]")
        if not 0.0 <= actor_average < 1.0:
            raise ValueError(f"actor_average = {actor_average}; allowed: a number in [0, 1) (0: no averaged actor)")
        self.target_entropy_ratio, self.actor_average = float(target_entropy_ratio), float(actor_average)
        self._set_uniform_exploration(uniform_exploration)
        super().__init__(policy, env, *args, **kwargs)

    def _setup_model(self) -> None:
        super()._setup_model()
        if self.actor_average > 0:  # after SB3's load too, which sets actor_average from the saved data first
            self.policy.add_actor_average()

    def _target_entropy(self, valid: th.Tensor | None) -> th.Tensor | float:
        """ratio * log |A_i| (nats) per row, |A_i| the row's valid joint actions (valid (..., K) or None: all K)."""
        if valid is None:
            return self.target_entropy_ratio * math.log(self.actor.joint.n)
        return self.target_entropy_ratio * valid.sum(-1).float().log()

    def _probs(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """pi and log pi of every agent of every sample: (B, n, *obs_shape) -> each (B, n, K)."""
        probs, log_probs = self.actor.probs(obs.flatten(0, 1))
        return probs.reshape(*obs.shape[:2], -1), log_probs.reshape(*obs.shape[:2], -1)

    logged: ClassVar[tuple[str, ...]] = (*MADSAC.logged, "entropy")  # entropy: mean H(pi(.|o_i)), nats

    def _update(self, replay_data, ent_coef: th.Tensor, logs: dict[str, list[float]]) -> None:
        """One gradient step's losses on one batch: the critic's, then (delayed) the temperature's and the actor's.
        Observations (B, n, *obs_shape), actions (B, n, D) digits; every Q is (B, n, K)."""
        states = getattr(replay_data, "states", None)  # (B, state_dim) for a critic on state(), else None
        next_states = getattr(replay_data, "next_states", None)
        obs, next_obs, joint = replay_data.observations, replay_data.next_observations, self.actor.joint
        with th.no_grad():
            next_probs, next_log_probs = self._probs(next_obs)
            # the others' next actions a'_k ~ pi(.|o'_k), one draw each (agent i's own is summed over exactly)
            drawn = th.multinomial(next_probs.flatten(0, 1), 1).reshape(next_probs.shape[:2])
            next_q = th.stack(self.critic_target(next_obs, joint.to_digits(drawn), states=next_states))
            next_value = soft_value(next_probs, next_log_probs, next_q.min(dim=0).values, ent_coef)  # (B, n)
            discounts = replay_data.discounts if replay_data.discounts is not None else self.gamma  # n-step
            target_q_values = td_target(replay_data.rewards, replay_data.dones, discounts, next_value)

        current_q_values = self.critic(obs, replay_data.actions, states=states)
        taken = joint.index(joint.canonical(replay_data.actions, obs))  # (B, n): a UAV's dead switch read as 0
        loss = critic_loss(current_q_values, taken, target_q_values)
        logs["critic_loss"].append(loss.item())
        self._optimize(self.critic.optimizer, loss)

        # Delayed actor and temperature updates
        if not self._actor_due():
            return
        probs, log_probs = self._probs(obs)
        entropy = entropy_of(probs, log_probs)  # (B, n)
        logs["entropy"].append(entropy.mean().item())
        if self.ent_coef_optimizer is not None and self.log_ent_coef is not None:
            ent_coef_loss = alpha_loss(self.log_ent_coef, entropy, self._target_entropy(joint.valid(obs)))
            logs["ent_coef_loss"].append(ent_coef_loss.item())
            self._optimize(self.ent_coef_optimizer, ent_coef_loss)

        q_min = th.stack(current_q_values).min(dim=0).values  # this step's critic pass, before its update
        policy_loss = actor_loss(probs, log_probs, q_min, ent_coef)
        logs["actor_loss"].append(policy_loss.item())
        self._optimize(self.actor.optimizer, policy_loss)
        if self.actor_average > 0:
            polyak_update(self.actor.parameters(), self.policy.actor_average.parameters(), self.actor_average)


class DiscreteSAC(DiscreteMADSAC):
    """SAC-Discrete for parameter-shared independent learners (the ``sac`` algorithm with ``action_mode:
    discrete``): :class:`DiscreteMADSAC` with one agent per copy, so that every agent row is its own transition, the
    critic Q_j(o_i, .) sees the agent's own observation only and no other agent's action, and ``batch_size`` counts
    rows, as SB3's SAC. The actor and alpha update at every gradient step (``policy_delay=1``), as SAC's."""

    continuous_class = SAC

    def __init__(self, policy, env, *args, n_agents: int | None = 1, policy_delay: int = 1, **kwargs):
        if n_agents not in (None, 1):
            raise ValueError(f"DiscreteSAC: n_agents = {n_agents}; allowed: 1 (independent learners; DiscreteMADSAC "
                             "takes the copy's agents)")
        super().__init__(policy, env, *args, n_agents=1, policy_delay=policy_delay, **kwargs)
