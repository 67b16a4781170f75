"""MADDPG policy: SB3's TD3Policy with a decentralized deterministic actor and a centralized critic.

The actor is TD3's: mu(o_i), deterministic, on one agent's own observation, shared by all agents (parameter sharing;
with ``shared_spaces=True`` the observation starts with the agent-type indicator). The critic is MADSAC's
:class:`~uavsearch.algos.madsac.policies.CentralizedCritic` with one Q network (``n_critics=1``, as in MADDPG):
Q(o_1..o_n, a_1..a_n) -> (Q^1 .. Q^n), one output per agent.
"""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.td3.policies import TD3Policy

from uavsearch.algos.madsac.policies import CentralizedCritic


class MADDPGPolicy(TD3Policy):
    """TD3Policy whose critic (and target) is a :class:`CentralizedCritic`; ``predict`` takes local observations.

    Shapes: the actor maps (B, *obs_shape) -> (B, A), one agent per row; the critic maps obs (B, n, *obs_shape) and
    actions (B, n, A) -> a tuple of ``n_critics`` tensors (B, n).

    :param n_agents: agents per copy, the critic's joint input size; MADDPG passes it
    :param n_critics: Q networks in the critic; 1 (MADDPG) by default, where TD3 has 2
    :param args, kwargs: as :class:`stable_baselines3.td3.policies.TD3Policy`
    """

    critic: CentralizedCritic
    critic_target: CentralizedCritic
    critic_class: type[CentralizedCritic] = CentralizedCritic  # the discrete policy's gives one Q per own action

    def __init__(self, *args, n_agents: int = 1, n_critics: int = 1, critic_observes: str = "joint",
                 state_dim: int = 0, action_masks: list[list[float]] | None = None, **kwargs):
        self.n_agents = n_agents  # before TD3Policy.__init__, whose _build calls make_critic
        self.critic_observes, self.state_dim, self.action_masks = critic_observes, state_dim, action_masks
        super().__init__(*args, n_critics=n_critics, **kwargs)

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> CentralizedCritic:
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return self.critic_class(n_agents=self.n_agents, observe=self.critic_observes, state_dim=self.state_dim,
                                 action_masks=self.action_masks, **critic_kwargs).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()  # TD3's already holds n_critics and share_features_extractor
        data.update(n_agents=self.n_agents, critic_observes=self.critic_observes, state_dim=self.state_dim,
                    action_masks=self.action_masks)
        return data
