"""Replay buffers for centralized critics: SB3's storage, sampled as joint transitions of one game copy."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize


class JointReplayBufferSamples(NamedTuple):
    """SB3's ReplayBufferSamples (same fields, same order) plus each sample's global states (B, state_dim), or None
    when the buffer keeps none."""

    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    dones: th.Tensor
    rewards: th.Tensor
    discounts: th.Tensor | None = None
    states: th.Tensor | None = None
    next_states: th.Tensor | None = None


class JointReplayBuffer(ReplayBuffer):
    """SB3's ReplayBuffer whose samples are whole joint transitions: all agents' rows of one copy at one time.

    Storage, ``add``, ``optimize_memory_usage``, timeout handling and pickling are SB3's: arrays of shape
    (buffer_size, n_envs, ...) where the VecEnv's ``n_envs`` rows are ``n_envs // n_agents`` copies of the game,
    copy ``c`` in rows ``c * n_agents .. (c + 1) * n_agents - 1`` (as :func:`uavsearch.envs.vec.vectorize` lays them out).
    Only the choice of what to return changes: a sample is a (time, copy) pair.

    Sample shapes (B = batch size, n = n_agents): ``observations``, ``next_observations`` (B, n, *obs_shape);
    ``actions`` (B, n, action_dim); ``rewards``, ``dones`` (B, n) (dones exclude time-limit truncations).

    With ``n_steps`` > 1 the reward is the n-step return sum_k gamma^k r_{t+k} up to the episode's end, the next
    observation and done are those of its last step, and ``discounts`` (B, n) holds gamma^(steps used) for the
    bootstrap, as SB3's :class:`~stable_baselines3.common.buffers.NStepReplayBuffer` does for one row.

    With ``state_dim`` > 0 it also keeps each copy's global state before and after every step, read from the
    infos of the copy's first row (``prev_state`` and ``state``, which :func:`uavsearch.envs.vec.vectorize` puts there
    with ``with_state=True``; from ``final_info`` on an episode's last step), and samples carry ``states`` and
    ``next_states`` (B, state_dim).

    :param n_agents: agents (rows) per copy
    :param n_steps: steps of the return (1: one-step transitions, SB3's ReplayBuffer samples)
    :param gamma: the discount of the n-step return
    :param state_dim: length of the env's ``state()`` to keep per copy (0: none)
    :param other params: as :class:`stable_baselines3.common.buffers.ReplayBuffer`
    """

    # class defaults, so that a buffer pickled before n-step returns existed loads as a one-step buffer
    n_steps: int = 1
    gamma: float = 0.99
    state_dim: int = 0

    def __init__(self, buffer_size: int, observation_space: spaces.Space, action_space: spaces.Space,
                 device="auto", n_envs: int = 1, optimize_memory_usage: bool = False,
                 handle_timeout_termination: bool = True, n_agents: int = 1, n_steps: int = 1, gamma: float = 0.99,
                 state_dim: int = 0):
        if n_envs % n_agents:
            raise ValueError(f"n_envs = {n_envs} rows do not split into copies of n_agents = {n_agents}")
        if n_steps < 1:
            raise ValueError(f"n_steps = {n_steps}; allowed: an integer >= 1")
        if n_steps > 1 and optimize_memory_usage:
            raise NotImplementedError("JointReplayBuffer with n_steps > 1 does not support optimize_memory_usage (as SB3)")
        super().__init__(buffer_size, observation_space, action_space, device, n_envs, optimize_memory_usage,
                         handle_timeout_termination)
        self.n_agents = n_agents
        self.n_copies = n_envs // n_agents
        self.n_steps, self.gamma = n_steps, gamma
        self.state_dim = int(state_dim)
        if self.state_dim:
            if optimize_memory_usage:
                raise NotImplementedError("JointReplayBuffer with state_dim > 0 does not support optimize_memory_usage")
            self.states = np.zeros((self.buffer_size, self.n_copies, self.state_dim), dtype=np.float32)
            self.next_states = np.zeros_like(self.states)

    def add(self, obs, next_obs, action, reward, done, infos) -> None:
        if self.state_dim:
            for c in range(self.n_copies):
                info = infos[c * self.n_agents]
                info = info.get("final_info", info)  # the last step's own info survives SuperSuit's auto-reset there
                if "prev_state" not in info or "state" not in info:
                    raise KeyError("a replay buffer with state_dim > 0 needs each step's states in the infos: build "
                                   "the VecEnv with uavsearch.envs.vec.vectorize(..., with_state=True)")
                self.states[self.pos, c] = info["prev_state"]
                self.next_states[self.pos, c] = info["state"]
        super().add(obs, next_obs, action, reward, done, infos)

    def joint_indices(self, batch_inds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For times ``batch_inds`` (B,), draw a copy per sample: (times (B, 1), rows (B, n_agents)) to index storage."""
        copies = np.random.randint(0, self.n_copies, size=len(batch_inds))
        rows = copies[:, None] * self.n_agents + np.arange(self.n_agents)
        return batch_inds[:, None], rows

    def _get_samples(self, batch_inds: np.ndarray, env: VecNormalize | None = None) -> ReplayBufferSamples:
        t, rows = self.joint_indices(batch_inds)
        if self.n_steps > 1:
            return self._n_step_samples(t, rows, env)
        if self.optimize_memory_usage:
            next_obs = self.observations[(t + 1) % self.buffer_size, rows]
        else:
            next_obs = self.next_observations[t, rows]
        data = (
            self._normalize_obs(self.observations[t, rows], env),
            self.actions[t, rows],
            self._normalize_obs(next_obs, env),
            # Only use dones that are not due to timeouts (as SB3)
            self.dones[t, rows] * (1 - self.timeouts[t, rows]),
            self._normalize_reward(self.rewards[t, rows], env),
        )
        return self._samples(data, t[:, 0], rows, t[:, 0])

    def _samples(self, data: tuple, t: np.ndarray, rows: np.ndarray, t_next: np.ndarray):
        """The samples as tensors (``data``: SB3's five fields, then n-step discounts if any); with states, the
        copies' states at ``t`` and next states at ``t_next`` (B,)."""
        tensors = tuple(map(self.to_torch, data))
        if not self.state_dim:
            return ReplayBufferSamples(*tensors)
        copies = rows[:, 0] // self.n_agents
        return JointReplayBufferSamples(*tensors, states=self.to_torch(self.states[t, copies]),
                                        next_states=self.to_torch(self.next_states[t_next, copies]))

    def _n_step_samples(self, t: np.ndarray, rows: np.ndarray, env: VecNormalize | None) -> ReplayBufferSamples:
        """As SB3's NStepReplayBuffer._get_samples, on (time (B, 1), rows (B, n)) pairs."""
        k = self.n_steps
        # the newest time step ends every sequence (past it lie older episodes), as SB3 does
        last = self.pos - 1
        saved = self.timeouts[last].copy()
        self.timeouts[last] = np.logical_or(saved, np.logical_not(self.dones[last]))
        seq = ((t + np.arange(k))[:, None, :] % self.buffer_size, rows[:, :, None])  # index (B, n, k)
        rewards = self._normalize_reward(self.rewards[seq], env)
        ended = np.logical_or(self.dones[seq], self.timeouts[seq])
        end = np.where(ended.any(axis=2), ended.argmax(axis=2), k - 1)  # (B, n): the last step used
        used = np.arange(k) <= end[:, :, None]
        returns = (rewards * self.gamma ** np.arange(k, dtype=np.float32) * used).sum(axis=2)
        t_end = (t + end) % self.buffer_size
        data = (
            self._normalize_obs(self.observations[t, rows], env),
            self.actions[t, rows],
            self._normalize_obs(self.next_observations[t_end, rows], env),
            self.dones[t_end, rows] * (1 - self.timeouts[t_end, rows]),
            returns,
            (self.gamma ** (end + 1)).astype(np.float32),
        )
        self.timeouts[last] = saved
        # the agents of a copy end their episodes together: one end per sample
        return self._samples(data, t[:, 0], rows, t_end[:, 0])
