"""IPPO and MAPPO: SB3's PPO, parameter shared over the agent rows, with the policies of :mod:`.policies`.

- ``ippo``: PPO with :class:`MaskedActorCriticPolicy`, actor and value on the agent's own observation (independent
  PPO, de Witt et al. 2020);
- ``mappo``: PPO with :class:`MAPPOPolicy`, the actor on the agent's own observation and the value on it plus the
  copy's global ``state()`` (or the privileged state with the UUV's truth), appended to each row by
  :class:`uavsearch.envs.vec.StateObservation` (MAPPO, Yu et al. 2022).

Both mask the action dimensions an agent's type does not use (a UAV's a3) out of the log-probability and the
entropy, so PPO's ratio and entropy bonus see only what the agent's action does. The algorithm is SB3's PPO itself.
"""

from uavsearch.algos.ppo.policies import MAPPOPolicy, MaskedActorCriticPolicy

__all__ = ["MAPPOPolicy", "MaskedActorCriticPolicy"]
