"""What the centralized-critic algorithms (MADSAC, MADDPG) share: the joint-transition setup and finding n_agents."""

from __future__ import annotations

import warnings

import numpy as np

from uavsearch.algos.buffers import JointReplayBuffer
from uavsearch.algos.categorical import saved_class


def n_agents_of(env, n_agents: int | None, algo: str) -> int | None:
    """``n_agents`` if given, else ``env.n_agents`` (set by :func:`uavsearch.envs.vec.make_vec_env` and ``vectorize``);
    None when there is no env (SB3's ``load`` sets it from the saved data)."""
    if n_agents is None and env is not None:
        try:
            n_agents = int(env.n_agents)
        except AttributeError:
            raise ValueError(f"{algo} needs n_agents (agents per copy): pass n_agents=, or build the env with "
                             "uavsearch.envs.vec.make_vec_env / vectorize") from None
    return n_agents


class JointTransitions:
    """Mixin for an SB3 off-policy algorithm whose critic takes the joint transition of one game copy.

    Put it before the SB3 class (``class MADSAC(JointTransitions, SAC)``); the subclass's ``__init__`` builds the SB3
    part with ``_init_setup_model=False``, then calls :meth:`_init_joint`. It defaults the replay buffer to
    :class:`uavsearch.algos.buffers.JointReplayBuffer` and passes ``n_agents`` to the policy and the buffer.
    """

    n_agents: int | None

    def _init_joint(self, n_agents: int | None, init_setup_model: bool) -> None:
        if self.replay_buffer_class is None:  # SB3 would pick its ReplayBuffer, which mixes rows of all copies
            self.replay_buffer_class = JointReplayBuffer
        self.n_agents = n_agents_of(self.env, n_agents, type(self).__name__)
        if init_setup_model:  # SB3's load() sets n_agents from the saved data, then calls _setup_model()
            self._setup_model()

    def _setup_model(self) -> None:
        if self.policy_kwargs.get("critic_observes") == "state":  # the state's length, for the critic and buffer
            dim = self.policy_kwargs.get("state_dim") or self._env_state_dim()
            self.policy_kwargs = {**self.policy_kwargs, "state_dim": dim}
            self.replay_buffer_kwargs = {**self.replay_buffer_kwargs, "state_dim": dim}
        if self.n_envs % self.n_agents:
            raise ValueError(f"the env's {self.n_envs} rows do not split into copies of n_agents = {self.n_agents}")
        # New dicts: SB3 keeps the caller's dicts, which may be passed on to another model (e.g. a SAC baseline)
        self.policy_kwargs = {**self.policy_kwargs, "n_agents": self.n_agents}
        self.replay_buffer_kwargs = {**self.replay_buffer_kwargs, "n_agents": self.n_agents}
        if self.n_steps > 1 and issubclass(self.replay_buffer_class, JointReplayBuffer):
            self.replay_buffer_kwargs.update(n_steps=self.n_steps, gamma=self.gamma)
        with warnings.catch_warnings():  # SB3 warns that n_steps is ignored with a custom buffer: ours takes it
            warnings.filterwarnings("ignore", message=r"`n_steps=\d+` is ignored")
            super()._setup_model()

    @staticmethod
    def _optimize(optimizer, loss) -> None:
        """One optimizer step on ``loss``: zero the gradients, back-propagate, step."""
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()

    @classmethod
    def load(cls, path, *args, **kwargs):
        """SB3's ``load``, as the class of the model's action mode: a model saved with discrete actions loads as
        the discrete twin (``MADSAC.load`` of a discrete MADSAC gives a DiscreteMADSAC), and the reverse."""
        own = saved_class(cls, path)
        return own.load(path, *args, **kwargs) if own is not cls else super().load(path, *args, **kwargs)

    def _env_state_dim(self) -> int:
        try:
            space = self.env.get_attr("state_space", [0])[0]
        except AttributeError:
            raise ValueError("critic_observes='state' needs an env with a state_space (a PettingZoo env with state(), "
                             "vectorized by uavsearch.envs.vec.make_vec_env / vectorize with with_state=True)") from None
        return int(np.prod(space.shape))
