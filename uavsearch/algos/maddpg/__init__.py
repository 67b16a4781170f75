"""MADDPG: multi-agent DDPG with decentralized deterministic actors and a centralized critic, on SB3's TD3."""

from uavsearch.algos.maddpg.maddpg import MADDPG
from uavsearch.algos.maddpg.policies import MADDPGPolicy

__all__ = ["MADDPG", "MADDPGPolicy"]
