"""Learning algorithms on the SB3 training path (:func:`uavsearch.vec.make_vec_env`), by name.

- ``sac``: SB3's SAC, one actor and one critic shared by all agents, each agent row its own transition;
- ``madsac``: :class:`MADSAC`, the same shared actor with a centralized critic over the joint transition of a copy;
- ``maddpg``: :class:`MADDPG`, TD3's deterministic actor shared by all agents, with the same centralized critic;
- ``ippo`` and ``mappo``: SB3's PPO with the policies of :mod:`uavsearch.algos.ppo` (own value; value on the state).
"""

from stable_baselines3 import PPO, SAC

from uavsearch.algos.buffers import JointReplayBuffer
from uavsearch.algos.maddpg import MADDPG, MADDPGPolicy
from uavsearch.algos.madsac import MADSAC, MADSACPolicy

ALGOS = {"madsac": MADSAC, "maddpg": MADDPG, "sac": SAC, "ippo": PPO, "mappo": PPO}
ON_POLICY = ("ippo", "mappo")

__all__ = ["ALGOS", "ON_POLICY", "PPO", "MADDPG", "MADDPGPolicy", "MADSAC", "MADSACPolicy", "JointReplayBuffer", "SAC"]
