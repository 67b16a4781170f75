"""Learning algorithms on the SB3 training path (:func:`uavsearch.envs.vec.make_vec_env`), by name.

- ``sac``: SB3's SAC, one actor and one critic shared by all agents, each agent row its own transition;
- ``madsac``: :class:`MADSAC`, the same shared actor with a centralized critic over the joint transition of a copy;
- ``maddpg``: :class:`MADDPG`, TD3's deterministic actor shared by all agents, with the same centralized critic;
- ``ippo`` and ``mappo``: SB3's PPO with the policies of :mod:`uavsearch.algos.ppo` (own value; value on the state).

``ALGOS`` names the classes of continuous actions (PPO takes both kinds itself); with ``action_mode: discrete``
``sac``, ``madsac`` and ``maddpg`` are :class:`DiscreteSAC`, :class:`DiscreteMADSAC` and :class:`DiscreteMADDPG`
(:func:`algo_class`), and a saved model loads as the class of its own action mode (:func:`saved_class`).
"""

from stable_baselines3 import PPO, SAC

from uavsearch.algos.buffers import JointReplayBuffer
from uavsearch.algos.categorical import saved_class
from uavsearch.algos.maddpg import MADDPG, DiscreteMADDPG, MADDPGPolicy
from uavsearch.algos.madsac import MADSAC, DiscreteMADSAC, DiscreteSAC, MADSACPolicy

ALGOS = {"madsac": MADSAC, "maddpg": MADDPG, "sac": SAC, "ippo": PPO, "mappo": PPO}
ON_POLICY = ("ippo", "mappo")
DISCRETE = {"madsac": DiscreteMADSAC, "maddpg": DiscreteMADDPG, "sac": DiscreteSAC}  # PPO takes both itself


def algo_class(name: str, action_mode: str = "continuous") -> type:
    """The algorithm class of ``name`` (a key of :data:`ALGOS`) for ``action_mode`` (``continuous``|``discrete``)."""
    return DISCRETE.get(name, ALGOS[name]) if action_mode == "discrete" else ALGOS[name]


__all__ = ["ALGOS", "ON_POLICY", "DISCRETE", "PPO", "MADDPG", "MADDPGPolicy", "MADSAC", "MADSACPolicy",
           "JointReplayBuffer", "SAC", "DiscreteMADSAC", "DiscreteSAC", "DiscreteMADDPG", "algo_class", "saved_class"]
