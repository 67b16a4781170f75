"""PPO policies for the agent rows: per-type action masks (IPPO) and a value function on the global state (MAPPO).

With shared spaces every agent has the helicopter's action (a0, a1, a2, a3), and a UAV ignores a3. Counted in the
log-probability, a3's noise would move PPO's ratio and fill its entropy bonus with nothing the UAV does. The
observation's first columns are the agent-type flags ([is_uav, is_helicopter]); ``action_masks[k]`` lists, for the
type of flag column k, which action dimensions that type uses (1) or ignores (0). The log-probability and entropy
are summed over the used dimensions only: the Gaussian's (Box actions) or the categoricals' (MultiDiscrete actions,
one categorical per dimension: the heading, then each switch).
"""

from __future__ import annotations

import torch as th
from stable_baselines3.common.distributions import MultiCategoricalDistribution
from stable_baselines3.common.policies import ActorCriticPolicy
from torch import nn


class MaskedActorCriticPolicy(ActorCriticPolicy):
    """SB3's ActorCriticPolicy with the log-probability and entropy over each agent type's own action dimensions.

    :param action_masks: one row per agent-type flag column of the observation (column k is 1 for agents of type k),
        each of length dim(A): 1 where that type's action uses the dimension. None: every dimension counts (SB3's)
    """

    def __init__(self, *args, action_masks: list[list[float]] | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.action_masks = action_masks
        if action_masks is not None:
            masks = th.as_tensor(action_masks, dtype=th.float32)
            if masks.ndim != 2 or masks.shape[1] != self.action_space.shape[0]:
                raise ValueError(f"action_masks of shape {tuple(masks.shape)}; allowed: (n_types, "
                                 f"{self.action_space.shape[0]})")
            self.register_buffer("_masks", masks.to(self.device))

    def _get_constructor_parameters(self) -> dict:
        return {**super()._get_constructor_parameters(), "action_masks": self.action_masks}

    def used_dims(self, obs: th.Tensor) -> th.Tensor | None:
        """(B, dim(A)): 1 where the row's agent type uses the action dimension (None without masks)."""
        if self.action_masks is None:
            return None
        flags = obs.float()[:, : self._masks.shape[0]]
        return (flags @ self._masks).clamp(0.0, 1.0)

    def _latents(self, obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        features = self.extract_features(obs)
        if self.share_features_extractor:
            return self.mlp_extractor(features)
        pi_features, vf_features = features
        return self.mlp_extractor.forward_actor(pi_features), self.mlp_extractor.forward_critic(vf_features)

    def _log_prob_entropy(self, distribution, actions: th.Tensor, obs: th.Tensor, entropy: bool = True):
        mask = self.used_dims(obs)
        if mask is None:
            return distribution.log_prob(actions), (distribution.entropy() if entropy else None)
        if isinstance(distribution, MultiCategoricalDistribution):  # a list of torch Categoricals, one per dimension
            cats = distribution.distribution
            log_probs = th.stack([c.log_prob(a) for c, a in zip(cats, th.unbind(actions, dim=1))], dim=1)
            entropies = th.stack([c.entropy() for c in cats], dim=1) if entropy else None
        else:
            normal = distribution.distribution  # DiagGaussian: a torch Normal over (B, dim(A))
            log_probs, entropies = normal.log_prob(actions), (normal.entropy() if entropy else None)
        return (log_probs * mask).sum(dim=1), ((entropies * mask).sum(dim=1) if entropy else None)

    def forward(self, obs: th.Tensor, deterministic: bool = False):
        latent_pi, latent_vf = self._latents(obs)
        values = self.value_net(latent_vf)
        distribution = self._get_action_dist_from_latent(latent_pi)
        actions = distribution.get_actions(deterministic=deterministic)
        log_prob, _ = self._log_prob_entropy(distribution, actions, obs, entropy=False)
        return actions.reshape((-1, *self.action_space.shape)), values, log_prob

    def evaluate_actions(self, obs: th.Tensor, actions: th.Tensor):
        latent_pi, latent_vf = self._latents(obs)
        distribution = self._get_action_dist_from_latent(latent_pi)
        log_prob, entropy = self._log_prob_entropy(distribution, actions, obs)
        return self.value_net(latent_vf), log_prob, entropy


class SplitMlpExtractor(nn.Module):
    """SB3's MlpExtractor with the actor on the first ``actor_dim`` features only and the value on all of them."""

    def __init__(self, actor_dim: int, feature_dim: int, net_arch, activation_fn: type[nn.Module]):
        super().__init__()
        pi_arch, vf_arch = (net_arch.get("pi", []), net_arch.get("vf", [])) if isinstance(net_arch, dict) \
            else (net_arch, net_arch)
        self.actor_dim = actor_dim

        def mlp(in_dim: int, sizes) -> tuple[nn.Sequential, int]:
            layers = []
            for size in sizes:
                layers += [nn.Linear(in_dim, size), activation_fn()]
                in_dim = size
            return nn.Sequential(*layers), in_dim

        self.policy_net, self.latent_dim_pi = mlp(actor_dim, pi_arch)
        self.value_net, self.latent_dim_vf = mlp(feature_dim, vf_arch)

    def forward(self, features: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        return self.forward_actor(features), self.forward_critic(features)

    def forward_actor(self, features: th.Tensor) -> th.Tensor:
        return self.policy_net(features[:, : self.actor_dim])

    def forward_critic(self, features: th.Tensor) -> th.Tensor:
        return self.value_net(features)


class MAPPOPolicy(MaskedActorCriticPolicy):
    """The actor reads a row's first ``actor_obs_dim`` columns (the agent's own observation); the value function
    reads the whole row (own observation + the copy's state, see :class:`uavsearch.envs.vec.StateObservation`).

    At execution the state columns are never read (a test checks it); :meth:`pad` fills them with zeros so that a
    team can act from its own observations alone.

    :param actor_obs_dim: length of the agent's own observation at the start of each row
    """

    def __init__(self, *args, actor_obs_dim: int, **kwargs):
        self.actor_obs_dim = int(actor_obs_dim)
        super().__init__(*args, **kwargs)

    def _get_constructor_parameters(self) -> dict:
        return {**super()._get_constructor_parameters(), "actor_obs_dim": self.actor_obs_dim}

    def _build_mlp_extractor(self) -> None:
        if not 0 < self.actor_obs_dim <= self.features_dim:
            raise ValueError(f"actor_obs_dim = {self.actor_obs_dim}; allowed: 1..{self.features_dim} (the row's length)")
        self.mlp_extractor = SplitMlpExtractor(self.actor_obs_dim, self.features_dim, self.net_arch,
                                               self.activation_fn).to(self.device)

    def pad(self, own_obs):
        """Rows of own observations (B, actor_obs_dim) as full rows, the state columns zero (the actor ignores them)."""
        import numpy as np

        own_obs = np.asarray(own_obs, dtype=np.float32)
        full = np.zeros((*own_obs.shape[:-1], self.observation_space.shape[0]), dtype=np.float32)
        full[..., : self.actor_obs_dim] = own_obs
        return full
