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
from stable_baselines3.sac.policies import Actor, SACPolicy
from torch import nn


class AdvisedActor(Actor):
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
    """SB3's SACPolicy with an :class:`AdvisedActor` when ``advice_columns`` is given (otherwise SB3's Actor).

    :param advice_columns: (a, b) of the observation's advice, or None
    :param advice_gain: the advice's weight before the squash
    :param args, kwargs: as SB3's SACPolicy
    """

    def __init__(self, *args, advice_columns: tuple[int, int] | None = None, advice_gain: float = 2.0, **kwargs):
        self.advice_columns = tuple(advice_columns) if advice_columns is not None else None  # before _build
        self.advice_gain = advice_gain
        super().__init__(*args, **kwargs)

    def make_actor(self, features_extractor=None) -> Actor:
        if self.advice_columns is None:
            return super().make_actor(features_extractor)
        actor_kwargs = self._update_features_extractor(self.actor_kwargs, features_extractor)
        return AdvisedActor(**actor_kwargs, advice_columns=self.advice_columns,
                            advice_gain=self.advice_gain).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(advice_columns=self.advice_columns, advice_gain=self.advice_gain)
        return data
