"""Discrete MADSAC's policy: a categorical actor over the joint own action, twin critics with one Q per own action.

The actor is :class:`~uavsearch.algos.categorical.CategoricalActor`, pi(a_i | o_i) over agent i's K joint own
actions, shared by all agents. The critic is :class:`DiscreteCentralizedCritic`: for agent i it sees what
:class:`~uavsearch.algos.madsac.policies.CentralizedCritic` sees (``critic_observes``: every agent's observation,
its own, or its own and the state) and the *other* agents' actions, one-hot, and outputs Q_j^i(s, a_-i, a) for every
own action a at once: the expectations over the own action in discrete SAC are then sums over one output row.
"""

from __future__ import annotations

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

from uavsearch.algos.categorical import CategoricalActor, JointActions, actor_kwargs_of, nvec_of
from uavsearch.algos.madsac.policies import CentralizedCritic, MADSACPolicy


class DiscreteCentralizedCritic(CentralizedCritic):
    """Twin centralized critics over discrete actions: Q_j^i(s, a_-i, .) -> (K,), one value per own joint action.

    Agent i's input is :class:`CentralizedCritic`'s without its own action: what it sees (agent i first), then the
    other agents' actions in row order, each as one one-hot per action dimension (a dimension its agent's type does
    not use is all zeros: the critic never sees a UAV's dead switch). With one agent per copy (``n_agents=1``: SAC's
    independent learners) there are no others: Q_j(o_i, .).

    Shapes: ``obs`` (B, n, *obs_shape), ``actions`` (B, n, D) digits, ``states`` (B, state_dim) -> each Q (B, n, K).

    :param params: as :class:`CentralizedCritic` (``action_space`` one agent's Discrete or MultiDiscrete)
    """

    def __init__(self, *args, action_masks: list[list[float]] | None = None, **kwargs):
        super().__init__(*args, action_masks=action_masks, **kwargs)
        self.joint = JointActions(self.action_space, action_masks)

    @staticmethod
    def _actions_input_dim(action_space: spaces.Space, n_agents: int) -> int:
        return (n_agents - 1) * int(sum(nvec_of(action_space)))

    @staticmethod
    def _q_outputs(action_space: spaces.Space) -> int:
        return int(np.prod(nvec_of(action_space)))

    def _joint_input(self, obs: th.Tensor, actions: th.Tensor, grad: bool, states: th.Tensor | None = None):
        """(B, n, *obs_shape), (B, n, D) -> (B, n, in_dim): row i holds what agent i sees, then the others' actions."""
        seen = self._seen(obs, grad, states)
        if self.n_agents == 1:
            return seen
        others = self.joint.one_hot(actions, obs)[:, self.agent_order[:, 1:]]  # (B, n rows, n - 1, sum(nvec))
        return th.cat([seen, others.flatten(2)], dim=2)

    def forward(self, obs: th.Tensor, actions: th.Tensor, states: th.Tensor | None = None) -> tuple[th.Tensor, ...]:
        """Q_j^i(s, a_-i, a) for every critic j: a tuple of (B, n, K); each row's own action in ``actions`` is not read."""
        # As SB3: learn a shared features extractor with the policy loss only
        q_input = self._joint_input(obs, actions, not self.share_features_extractor, states)
        return tuple(q_net(q_input) for q_net in self.q_networks)

    def q1_forward(self, obs: th.Tensor, actions: th.Tensor, states: th.Tensor | None = None) -> th.Tensor:
        return self.q_networks[0](self._joint_input(obs, actions, False, states))


class DiscreteMADSACPolicy(MADSACPolicy):
    """MADSACPolicy with a :class:`~uavsearch.algos.categorical.CategoricalActor` and a
    :class:`DiscreteCentralizedCritic` (and target); ``predict`` takes local observations and returns digits.

    :param args, kwargs: as :class:`~uavsearch.algos.madsac.policies.MADSACPolicy` (SAC's Gaussian options are
        taken and not used; no advised actor)
    """

    actor: CategoricalActor
    critic: DiscreteCentralizedCritic
    critic_target: DiscreteCentralizedCritic
    critic_class = DiscreteCentralizedCritic

    def __init__(self, *args, advice_columns: tuple[int, int] | None = None, **kwargs):
        if advice_columns is not None:
            raise ValueError(f"advice_columns = {advice_columns}: the advised actor is continuous only; allowed with "
                             "discrete actions: None")
        super().__init__(*args, **kwargs)

    def make_actor(self, features_extractor: BaseFeaturesExtractor | None = None) -> CategoricalActor:
        actor_kwargs = actor_kwargs_of(self._update_features_extractor(self.actor_kwargs, features_extractor))
        return CategoricalActor(**actor_kwargs, action_masks=self.action_masks).to(self.device)

    def add_actor_average(self) -> None:
        """Add ``actor_average``, a copy of the actor that the algorithm moves towards it by Polyak averaging and
        that plays when ``deterministic`` (evaluation); it is a module of the policy, so its weights are saved and
        loaded with the policy's (a rebuilt model needs ``actor_average > 0`` in its config to load them)."""
        with th.random.fork_rng():  # no draw from torch's RNG: the same seed collects and learns as without it
            self.actor_average = self.make_actor()
        self.actor_average.load_state_dict(self.actor.state_dict())
        self.actor_average.requires_grad_(False)

    def _predict(self, observation: th.Tensor, deterministic: bool = False) -> th.Tensor:
        # the averaged actor plays deterministically; collection (deterministic=False) draws from the live actor
        average = getattr(self, "actor_average", None)
        return (average if deterministic and average is not None else self.actor)(observation, deterministic)
