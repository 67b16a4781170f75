"""MADDPG: multi-agent DDPG with decentralized actors and a centralized critic, on SB3's TD3; continuous actions
(:class:`MADDPG`, deterministic) or discrete (:class:`DiscreteMADDPG`, a Gumbel-softmax actor)."""

from uavsearch.algos.maddpg.discrete import DiscreteMADDPG, DiscreteMADDPGPolicy
from uavsearch.algos.maddpg.maddpg import MADDPG
from uavsearch.algos.maddpg.policies import MADDPGPolicy

__all__ = ["MADDPG", "MADDPGPolicy", "DiscreteMADDPG", "DiscreteMADDPGPolicy"]
