"""Replay buffers for centralized critics: SB3's storage, sampled as joint transitions of one game copy."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize


class JointReplayBuffer(ReplayBuffer):
    """SB3's ReplayBuffer whose samples are whole joint transitions: all agents' rows of one copy at one time.

    Storage, ``add``, ``optimize_memory_usage``, timeout handling and pickling are SB3's: arrays of shape
    (buffer_size, n_envs, ...) where the VecEnv's ``n_envs`` rows are ``n_envs // n_agents`` copies of the game,
    copy ``c`` in rows ``c * n_agents .. (c + 1) * n_agents - 1`` (as :func:`uavsearch.vec.vectorize` lays them out).
    Only the choice of what to return changes: a sample is a (time, copy) pair.

    Sample shapes (B = batch size, n = n_agents): ``observations``, ``next_observations`` (B, n, *obs_shape);
    ``actions`` (B, n, action_dim); ``rewards``, ``dones`` (B, n) (dones exclude time-limit truncations).

    With ``n_steps`` > 1 the reward is the n-step return sum_k gamma^k r_{t+k} up to the episode's end, the next
    observation and done are those of its last step, and ``discounts`` (B, n) holds gamma^(steps used) for the
    bootstrap, as SB3's :class:`~stable_baselines3.common.buffers.NStepReplayBuffer` does for one row.

    :param n_agents: agents (rows) per copy
    :param n_steps: steps of the return (1: one-step transitions, SB3's ReplayBuffer samples)
    :param gamma: the discount of the n-step return
    :param other params: as :class:`stable_baselines3.common.buffers.ReplayBuffer`
    """

    # class defaults, so that a buffer pickled before n-step returns existed loads as a one-step buffer
    n_steps: int = 1
    gamma: float = 0.99

    def __init__(self, buffer_size: int, observation_space: spaces.Space, action_space: spaces.Space,
                 device="auto", n_envs: int = 1, optimize_memory_usage: bool = False,
                 handle_timeout_termination: bool = True, n_agents: int = 1, n_steps: int = 1, gamma: float = 0.99):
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
        return ReplayBufferSamples(*tuple(map(self.to_torch, data)))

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
        return ReplayBufferSamples(*tuple(map(self.to_torch, data)))
