"""An actor that starts from the search-theory advice in its observation (``Scenario.obs_advice``), for SAC and MADSAC.

SB3's SAC actor outputs a Gaussian mean mu(o) before the tanh squash. :class:`AdvisedActor` outputs
``advice_gain * advice(o) + mu(o)`` instead, where ``advice(o)`` are the observation's advice columns (the greedy
team's order as a continuous action) and ``mu``'s last layer starts at zero: the deterministic policy plays the
advice at first, and learning moves it away only where the critic finds better. (A gain of 2 keeps the squashed
heading exact, tanh(2 cos), tanh(2 sin), and the switches at tanh(+-1) = +-0.76.) It is a residual policy on a
hand-made controller; the rest (entropy, critics, targets) is SB3's.
"""

from __future__ import annotations

from typing import Any

import torch as th
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.sac.policies import Actor, SACPolicy
from torch import nn


def used_dims(obs: th.Tensor, masks: th.Tensor) -> th.Tensor:
    """(..., dim(A)): 1 where the row's agent type uses the action dimension. ``obs`` (..., obs_dim) starts with the
    agent-type flags ([is_uav, is_helicopter], shared spaces); ``masks`` (n_types, dim(A)), one row per flag."""
    return (obs[..., : masks.shape[0]].float() @ masks).clamp(0.0, 1.0)


class MaskedActor(Actor):
    """SB3's SAC Actor whose log-probability counts only the action dimensions the agent's type uses.

    With shared spaces a UAV ignores a3; counted, a3's noise would meet the entropy target with a dimension that
    does nothing. The squashed Gaussian's log-density is summed over the used dimensions only (tanh correction
    included). ``action_masks`` None is SB3's Actor.

    :param action_masks: one row per agent-type flag column, each of length dim(A) (see :func:`used_dims`)
    """

    def __init__(self, *args, action_masks: list[list[float]] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.action_masks = action_masks
        if action_masks is not None:
            self.register_buffer("_masks", th.as_tensor(action_masks, dtype=th.float32))

    def action_log_prob(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        if self.action_masks is None:
            return super().action_log_prob(obs)
        mean_actions, log_std, _ = self.get_action_dist_params(obs)
        gaussian = self.action_dist.proba_distribution(mean_actions, log_std).distribution.rsample()
        return th.tanh(gaussian), self.log_prob_of(obs, mean_actions, log_std, gaussian)

    def log_prob_of(self, obs: th.Tensor, mean_actions: th.Tensor, log_std: th.Tensor, gaussian: th.Tensor):
        """log pi(tanh(gaussian) | o) over the dimensions the row's agent type uses (B,)."""
        dist = self.action_dist.proba_distribution(mean_actions, log_std)
        per_dim = dist.distribution.log_prob(gaussian) - th.log(1 - th.tanh(gaussian) ** 2 + dist.epsilon)
        return (per_dim * used_dims(obs, self._masks)).sum(dim=1)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "action_masks": self.action_masks}


class MaskedCritic(ContinuousCritic):
    """SB3's ContinuousCritic fed each row's action with the dimensions its agent type ignores set to zero, so that
    Q(o, a) cannot depend on them (``action_masks`` as :class:`MaskedActor`'s; None is SB3's critic)."""

    def __init__(self, *args, action_masks: list[list[float]] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.action_masks = action_masks
        if action_masks is not None:
            self.register_buffer("_masks", th.as_tensor(action_masks, dtype=th.float32))

    def _mask(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        return actions if self.action_masks is None else actions * used_dims(obs, self._masks)

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        return super().forward(obs, self._mask(obs, actions))

    def q1_forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        return super().q1_forward(obs, self._mask(obs, actions))


class AdvisedActor(MaskedActor):
    """:class:`stable_baselines3.sac.policies.Actor` whose pre-squash mean is ``advice_gain * obs[..., a:b] + mu``.

    :param advice_columns: (a, b), the observation's advice columns; ``b - a`` must equal the action's length
    :param advice_gain: the advice's weight before the squash
    :param args, kwargs: as SB3's Actor
    """

    def __init__(self, *args, advice_columns: tuple[int, int], advice_gain: float = 2.0, **kwargs):
        super().__init__(*args, **kwargs)
        a, b = (int(v) for v in advice_columns)
        n_obs, n_act = self.observation_space.shape[0], self.action_space.shape[0]
        if not (0 <= a < b <= n_obs and b - a == n_act):
            raise ValueError(f"advice_columns = {[a, b]} must be {n_act} columns (the action's length) inside the "
                             f"observation's {n_obs}")
        self.advice_columns, self.advice_gain = (a, b), float(advice_gain)
        self.last_correction: th.Tensor | None = None
        # the network starts as no correction at all, so the deterministic policy starts as the advice
        nn.init.zeros_(self.mu.weight)
        nn.init.zeros_(self.mu.bias)

    def get_action_dist_params(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor, dict[str, th.Tensor]]:
        mean_actions, log_std, kwargs = super().get_action_dist_params(obs)
        a, b = self.advice_columns
        self.last_correction = mean_actions  # mu(o), for a penalty on departing from the advice (MADSAC)
        return mean_actions + self.advice_gain * obs[..., a:b].float(), log_std, kwargs

    def _get_constructor_parameters(self) -> dict[str, Any]:
        return {**super()._get_constructor_parameters(), "advice_columns": self.advice_columns,
                "advice_gain": self.advice_gain}


class AdvisedSACPolicy(SACPolicy):
    """SB3's SACPolicy with an :class:`AdvisedActor` when ``advice_columns`` is given (otherwise a
    :class:`MaskedActor`, SB3's Actor without ``action_masks``), and a :class:`MaskedCritic`.

    :param advice_columns: (a, b) of the observation's advice, or None
    :param advice_gain: the advice's weight before the squash
    :param action_masks: per agent type, the action dimensions it uses (None: all, as SB3)
    :param args, kwargs: as SB3's SACPolicy
    """

    def __init__(self, *args, advice_columns: tuple[int, int] | None = None, advice_gain: float = 2.0,
                 action_masks: list[list[float]] | None = None, **kwargs):
        self.advice_columns = tuple(advice_columns) if advice_columns is not None else None  # before _build
        self.advice_gain = advice_gain
        self.action_masks = action_masks
        super().__init__(*args, **kwargs)

    def make_actor(self, features_extractor=None) -> Actor:
        actor_kwargs = self._update_features_extractor(self.actor_kwargs, features_extractor)
        if self.advice_columns is None:
            return MaskedActor(**actor_kwargs, action_masks=self.action_masks).to(self.device)
        return AdvisedActor(**actor_kwargs, advice_columns=self.advice_columns, advice_gain=self.advice_gain,
                            action_masks=self.action_masks).to(self.device)

    def make_critic(self, features_extractor=None) -> ContinuousCritic:
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return MaskedCritic(**critic_kwargs, action_masks=self.action_masks).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(advice_columns=self.advice_columns, advice_gain=self.advice_gain, action_masks=self.action_masks)
        return data
