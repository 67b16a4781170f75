"""MADSAC: multi-agent SAC with decentralized actors and a centralized critic, on SB3's SAC."""

from uavsearch.algos.madsac.madsac import MADSAC
from uavsearch.algos.madsac.policies import CentralizedCritic, MADSACPolicy

__all__ = ["MADSAC", "MADSACPolicy", "CentralizedCritic"]
