"""MADSAC policy: SB3's SACPolicy with a decentralized actor and a centralized twin critic.

The actor is SB3's: pi(a_i | o_i) on one agent's own observation, shared by all agents (parameter sharing; with
``shared_spaces=True`` the observation starts with the agent-type indicator). The critic sees the whole copy:
Q_j^i(o_1..o_n, a_1..a_n) for j = 1..n_critics and each agent i (its own return, since the agents' rewards differ),
with agent i's observation and action first. Its input is, by default, the joint observation of the n agents of one
copy (it holds each agent's view and needs nothing beyond the VecEnv rows) plus all agents' actions; with
``critic_observes="state"`` it is agent i's own observation and the env's global ``state()`` instead of the others'
observations.
"""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.common.preprocessing import get_action_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, create_mlp
from torch import nn

from uavsearch.algos.advice import AdvisedSACPolicy, used_dims


class CentralizedCritic(ContinuousCritic):
    """Twin centralized critics: Q_j(o_i, o_-i, a_i, a_-i) -> Q_j^i, agent i's own return, for every agent i.

    Every agent's observation goes through the same features extractor. Agent i's input puts agent i first: its
    features, then (``observe="joint"``, default) the other agents' features in row order, then its own action and
    the others' actions in the same order. One Q network per j is shared by the agents (parameter sharing, as the
    actor): it learns the effect of "my" action from every agent's samples, which a network with one fixed input slot
    and one output head per agent would have to learn n times over. With ``observe="own"`` the other agents'
    features are left out (the actions stay joint); with ``observe="state"`` the global state (B, state_dim) takes
    their place. The agent-type indicator in the observation (``shared_spaces=True``) tells the network whose return
    it values.

    Shapes: ``obs`` (B, n_agents, *obs_shape), ``actions`` (B, n_agents, action_dim), ``states`` (B, state_dim)
    -> each Q (B, n_agents).

    :param n_agents: agents per copy
    :param observe: ``"joint"`` (all agents' observations), ``"own"`` (the agent's own; the actions stay joint) or
        ``"state"`` (the agent's own and the global state)
    :param state_dim: the global state's length (``observe="state"`` only)
    :param other params: as :class:`stable_baselines3.common.policies.ContinuousCritic` (``observation_space`` and
        ``action_space`` are one agent's, ``features_dim`` one agent's features)
    """

    def __init__(self, observation_space: spaces.Space, action_space: spaces.Box, net_arch: list[int],
                 features_extractor: BaseFeaturesExtractor, features_dim: int, activation_fn: type[nn.Module] = nn.ReLU,
                 normalize_images: bool = True, n_critics: int = 2, share_features_extractor: bool = True,
                 n_agents: int = 1, observe: str = "joint", state_dim: int = 0,
                 action_masks: list[list[float]] | None = None):
        if observe not in ("joint", "own", "state"):
            raise ValueError(f"observe {observe!r} is not allowed; allowed: 'joint', 'own', 'state'")
        if (observe == "state") != (state_dim > 0):
            raise ValueError(f"state_dim = {state_dim} with observe {observe!r}; allowed: state_dim > 0 exactly when "
                             "observe is 'state'")
        # n_critics=0: SB3 builds no Q network (its take one agent's input); ours follow.
        super().__init__(observation_space, action_space, net_arch, features_extractor, features_dim, activation_fn,
                         normalize_images, n_critics=0, share_features_extractor=share_features_extractor)
        self.n_agents = n_agents
        self.n_critics = n_critics
        self.observe, self.state_dim = observe, state_dim
        self.action_masks = action_masks  # each agent's ignored action dimensions enter as zeros (see used_dims)
        if action_masks is not None:
            self.register_buffer("_masks", th.as_tensor(action_masks, dtype=th.float32))
        seen = n_agents if observe == "joint" else 1
        in_dim = seen * features_dim + state_dim + self._actions_input_dim(action_space, n_agents)
        # row i: agent i first, then the others in row order
        order = [[i] + [k for k in range(n_agents) if k != i] for i in range(n_agents)]
        self.register_buffer("agent_order", th.tensor(order, dtype=th.long), persistent=False)
        for idx in range(n_critics):
            q_net = nn.Sequential(*create_mlp(in_dim, self._q_outputs(action_space), net_arch, activation_fn))
            self.add_module(f"qf{idx}", q_net)
            self.q_networks.append(q_net)

    @staticmethod
    def _actions_input_dim(action_space: spaces.Space, n_agents: int) -> int:
        """The Q network's action inputs: every agent's action (a subclass may take others)."""
        return n_agents * get_action_dim(action_space)

    @staticmethod
    def _q_outputs(action_space: spaces.Space) -> int:
        """Outputs of each Q network: one value (a subclass may give one per own action)."""
        return 1

    def _seen(self, obs: th.Tensor, grad: bool, states: th.Tensor | None = None) -> th.Tensor:
        """What agent i's row sees besides the actions: (B, n, *obs_shape) -> (B, n, seen_dim), agent i first
        (``observe``: every agent's features, its own, or its own and ``states`` (B, state_dim))."""
        batch, n = obs.shape[:2]
        with th.set_grad_enabled(grad):
            features = self.extract_features(obs.flatten(0, 1), self.features_extractor).reshape(batch, n, -1)
        if self.observe == "joint":
            seen = features[:, self.agent_order].flatten(2)
        elif self.observe == "state":
            if states is None or states.shape != (batch, self.state_dim):
                got = None if states is None else tuple(states.shape)
                raise ValueError(f"a critic on state() needs states of shape {(batch, self.state_dim)}; got {got}")
            seen = th.cat([features, states.unsqueeze(1).expand(batch, n, -1)], dim=2)
        else:
            seen = features
        return seen

    def _joint_input(self, obs: th.Tensor, actions: th.Tensor, grad: bool, own_actions: th.Tensor | None = None,
                     states: th.Tensor | None = None) -> th.Tensor:
        """(B, n, *obs_shape), (B, n, A) -> (B, n, in_dim): row i holds agent i's input, agent i first.
        ``own_actions`` (B, n, A), if given, replaces each agent's own action in its row (the others' stay);
        ``states`` (B, state_dim) is required with ``observe="state"``."""
        seen = self._seen(obs, grad, states)
        if self.action_masks is not None:
            used = used_dims(obs, self._masks)  # (B, n, A)
            actions = actions * used
            own_actions = None if own_actions is None else own_actions * used
        acts = actions[:, self.agent_order]  # (B, n rows, n agents, A); [:, i, 0] is agent i's own action
        if own_actions is not None:
            acts = th.cat([own_actions.unsqueeze(2), acts[:, :, 1:]], dim=2)
        return th.cat([seen, acts.flatten(2)], dim=2)

    def forward(self, obs: th.Tensor, actions: th.Tensor, own_actions: th.Tensor | None = None,
                states: th.Tensor | None = None) -> tuple[th.Tensor, ...]:
        """Q_j^i for every critic j: a tuple of (B, n). With ``own_actions``, Q_j^i(s, a_1 .. a~_i .. a_n): agent
        i's action from ``own_actions``, the others' from ``actions`` (MADDPG's policy gradient, in one pass)."""
        # As SB3: learn a shared features extractor with the policy loss only
        q_input = self._joint_input(obs, actions, not self.share_features_extractor, own_actions, states)
        return tuple(q_net(q_input).squeeze(-1) for q_net in self.q_networks)

    def q1_forward(self, obs: th.Tensor, actions: th.Tensor, own_actions: th.Tensor | None = None,
                   states: th.Tensor | None = None) -> th.Tensor:
        return self.q_networks[0](self._joint_input(obs, actions, False, own_actions, states)).squeeze(-1)


class MADSACPolicy(AdvisedSACPolicy):
    """SACPolicy whose critic (and target) is a :class:`CentralizedCritic`; ``predict`` takes local observations.
    With ``advice_columns`` the actor is an :class:`~uavsearch.algos.advice.AdvisedActor`.

    :param n_agents: agents per copy, the critic's joint input size; MADSAC passes it
    :param critic_observes: the critic's ``observe``: ``"joint"`` (default), ``"own"`` or ``"state"``
    :param state_dim: the global state's length, with ``critic_observes="state"`` (MADSAC reads it from the env)
    :param args, kwargs: as :class:`~uavsearch.algos.advice.AdvisedSACPolicy` (SB3's SACPolicy)
    """

    critic: CentralizedCritic
    critic_target: CentralizedCritic
    critic_class: type[CentralizedCritic] = CentralizedCritic  # the discrete policy's gives one Q per own action

    def __init__(self, *args, n_agents: int = 1, critic_observes: str = "joint", state_dim: int = 0, **kwargs):
        self.n_agents = n_agents  # before SACPolicy.__init__, whose _build calls make_critic
        self.critic_observes, self.state_dim = critic_observes, state_dim
        super().__init__(*args, **kwargs)

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> CentralizedCritic:
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return self.critic_class(n_agents=self.n_agents, observe=self.critic_observes, state_dim=self.state_dim,
                                 action_masks=self.action_masks, **critic_kwargs).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        # share_features_extractor: SB3's SACPolicy leaves it out, so a loaded policy alone would lose it
        data.update(n_agents=self.n_agents, share_features_extractor=self.share_features_extractor,
                    critic_observes=self.critic_observes, state_dim=self.state_dim)
        return data
