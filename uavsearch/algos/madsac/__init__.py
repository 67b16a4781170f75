"""MADSAC: multi-agent SAC with decentralized actors and a centralized critic, on SB3's SAC; continuous actions
(:class:`MADSAC`) or discrete (:class:`DiscreteMADSAC`, SAC-Discrete; :class:`DiscreteSAC` its independent learners)."""

from uavsearch.algos.madsac.discrete import DiscreteMADSAC, DiscreteSAC
from uavsearch.algos.madsac.discrete_policies import DiscreteCentralizedCritic, DiscreteMADSACPolicy
from uavsearch.algos.madsac.madsac import MADSAC
from uavsearch.algos.madsac.policies import CentralizedCritic, MADSACPolicy

__all__ = ["MADSAC", "MADSACPolicy", "CentralizedCritic", "DiscreteMADSAC", "DiscreteSAC", "DiscreteMADSACPolicy",
           "DiscreteCentralizedCritic"]
