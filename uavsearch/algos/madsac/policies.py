"""MADSAC policy: SB3's SACPolicy with a decentralized actor and a centralized twin critic.

The actor is SB3's: pi(a_i | o_i) on one agent's own observation, shared by all agents (parameter sharing; with
``shared_spaces=True`` the observation starts with the agent-type indicator). The critic sees the whole copy:
Q_j(o_1..o_n, a_1..a_n) for j = 1..n_critics, with one output per agent (Q_j^i for agent i's own return, since the
agents' rewards differ). Its input is the joint observation of the n agents of one copy (not ``state()``: the
joint observation holds each agent's view and needs nothing beyond the VecEnv rows) plus all agents' actions.
"""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, create_mlp
from stable_baselines3.sac.policies import SACPolicy
from torch import nn


class CentralizedCritic(ContinuousCritic):
    """Twin centralized critics: Q_j(o_1..o_n, a_1..a_n) -> (Q_j^1 .. Q_j^n).

    Every agent's observation goes through the same features extractor. With ``observe="joint"`` (default) the n
    feature vectors and the n actions are concatenated in agent (row) order and fed to each Q network, which outputs
    one value per agent. With ``observe="own"`` agent i's value comes from its own features and all actions (its own
    first, then the others' in row order), one Q network shared by the agents: Q_j(o_i, a_i, a_-i) -> Q_j^i.

    Shapes: ``obs`` (B, n_agents, *obs_shape), ``actions`` (B, n_agents, action_dim) -> each Q (B, n_agents).

    :param n_agents: agents per copy
    :param observe: ``"joint"`` (all agents' observations) or ``"own"`` (the agent's own; the actions stay joint)
    :param other params: as :class:`stable_baselines3.common.policies.ContinuousCritic` (``observation_space`` and
        ``action_space`` are one agent's, ``features_dim`` one agent's features)
    """

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Box, net_arch: list[int],
                 features_extractor: BaseFeaturesExtractor, features_dim: int, activation_fn: type[nn.Module] = nn.ReLU,
                 normalize_images: bool = True, n_critics: int = 2, share_features_extractor: bool = True,
                 n_agents: int = 1, observe: str = "joint"):
        if observe not in ("joint", "own"):
            raise ValueError(f"observe {observe!r} is not allowed; allowed: 'joint', 'own'")
        # n_critics=0: SB3 builds no Q network (its take one agent's input and give one value); ours follow.
        super().__init__(observation_space, action_space, net_arch, features_extractor, features_dim, activation_fn,
                         normalize_images, n_critics=0, share_features_extractor=share_features_extractor)
        self.n_agents = n_agents
        self.n_critics = n_critics
        self.observe = observe
        action_dim = get_action_dim(action_space)
        if observe == "joint":
            in_dim, out_dim = n_agents * (features_dim + action_dim), n_agents
        else:
            in_dim, out_dim = features_dim + n_agents * action_dim, 1
            # row i: agent i first, then the others in row order
            order = [[i] + [k for k in range(n_agents) if k != i] for i in range(n_agents)]
            self.register_buffer("action_order", th.tensor(order, dtype=th.long), persistent=False)
        for idx in range(n_critics):
            q_net = nn.Sequential(*create_mlp(in_dim, out_dim, net_arch, activation_fn))
            self.add_module(f"qf{idx}", q_net)
            self.q_networks.append(q_net)

    def _joint_input(self, obs: th.Tensor, actions: th.Tensor, grad: bool) -> th.Tensor:
        """joint: (B, n, *obs_shape), (B, n, A) -> (B, n * (features_dim + A));
        own: -> (B, n, features_dim + n * A), row i holding agent i's features and actions in its order."""
        batch, n = obs.shape[:2]
        with th.set_grad_enabled(grad):
            features = self.extract_features(obs.flatten(0, 1), self.features_extractor).reshape(batch, n, -1)
        if self.observe == "joint":
            return th.cat([features.flatten(1), actions.flatten(1)], dim=1)
        return th.cat([features, actions[:, self.action_order].flatten(2)], dim=2)

    def _q(self, q_net: nn.Module, q_input: th.Tensor) -> th.Tensor:
        out = q_net(q_input)
        return out if self.observe == "joint" else out.squeeze(-1)  # (B, n) either way

    def forward(self, obs: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, ...]:
        # As SB3: learn a shared features extractor with the policy loss only
        q_input = self._joint_input(obs, actions, grad=not self.share_features_extractor)
        return tuple(self._q(q_net, q_input) for q_net in self.q_networks)

    def q1_forward(self, obs: th.Tensor, actions: th.Tensor) -> th.Tensor:
        return self._q(self.q_networks[0], self._joint_input(obs, actions, grad=False))


class MADSACPolicy(SACPolicy):
    """SACPolicy whose critic (and target) is a :class:`CentralizedCritic`; ``predict`` takes local observations.

    :param n_agents: agents per copy, the critic's joint input size; MADSAC passes it
    :param critic_observes: the critic's ``observe``: ``"joint"`` (default) or ``"own"``
    :param args, kwargs: as :class:`stable_baselines3.sac.policies.SACPolicy`
    """

    critic: CentralizedCritic
    critic_target: CentralizedCritic

    def __init__(self, *args, n_agents: int = 1, critic_observes: str = "joint", **kwargs):
        self.n_agents = n_agents  # before SACPolicy.__init__, whose _build calls make_critic
        self.critic_observes = critic_observes
        super().__init__(*args, **kwargs)

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> CentralizedCritic:
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return CentralizedCritic(n_agents=self.n_agents, observe=self.critic_observes, **critic_kwargs).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        # share_features_extractor: SB3's SACPolicy leaves it out, so a loaded policy alone would lose it
        data.update(n_agents=self.n_agents, share_features_extractor=self.share_features_extractor,
                    critic_observes=self.critic_observes)
        return data
