"""The SB3 training path: the ParallelEnv as a Stable-Baselines3 VecEnv of agent rows, through SuperSuit.

``make_vec_env`` stacks ``n_envs`` copies of the game; each copy gives ``n_agents`` rows (one per agent, in
``possible_agents`` order), and the rows of one copy are contiguous: copy ``c`` holds rows
``c * n_agents .. (c + 1) * n_agents - 1``. A parameter-shared learner (SB3's SAC) sees every row as its own env;
MADSAC's centralized critic regroups the rows of one copy into a joint transition.

The stack is ParallelEnv -> :class:`EpisodeEndInfo` -> SuperSuit ``pettingzoo_env_to_vec_env_v1`` ->
``concat_vec_envs_v1(base_class="stable_baselines3")`` -> :class:`TeamVecEnv` -> :class:`TeamMonitor`.
It closes four traps of SuperSuit 3.11 with SB3 2.x (each has a regression test in ``tests/test_vec.py``):

1. ``SAC(..., seed=0)`` raises AttributeError ('ConcatVecEnv' object has no attribute 'seed'):
   :class:`TeamVecEnv` implements ``seed``.
2. The copies are cloudpickled clones; unseeded, their episodes are not reproducible (and clones of an env that was
   already reset play the very same episode): :class:`TeamVecEnv` seeds copy ``c`` with ``seed + c`` at the first
   reset; auto-resets then draw from each copy's own generator, so copies differ and a run is reproducible.
3. SuperSuit folds truncation into ``dones`` and never sets ``info["TimeLimit.truncated"]``, so SAC would treat
   T_max as terminal: :class:`EpisodeEndInfo` sets it (truncated and not terminated) on the last step.
4. On auto-reset SuperSuit merges the new episode's reset infos over the last step's infos, so ``localized``,
   ``completion_min``, ... of the finished episode are lost: :class:`EpisodeEndInfo` keeps a copy in
   ``info["final_info"]``, which :class:`TeamMonitor` logs.

Critic input: MADSAC builds it from the joint observations of one copy (all rows of that copy), so it needs nothing
beyond the rows; with ``with_state=True`` each step's ``state()`` also travels in the infos, for MADSAC's critic on
``state()`` (``critic_observes="state"``), and :meth:`TeamVecEnv.copy_states` gives each copy's current one.
"""

from __future__ import annotations

import time

import numpy as np
import supersuit as ss
from gymnasium.spaces import Box as gym_box
from pettingzoo import ParallelEnv
from pettingzoo.utils.wrappers import BaseParallelWrapper
from stable_baselines3.common.monitor import ResultsWriter
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

import uavsearch

# The game's episode outcome, logged per team episode by make_vec_env's TeamMonitor.
TEAM_INFO_KEYS = ("detected", "localized", "neutralized", "success", "completion_min")
# what ``with_state`` may ask for: nothing, the env's ``state()`` (True or "state"), or ``privileged_state()``
STATE_KINDS = (False, True, "state", "privileged")


class EpisodeEndInfo(BaseParallelWrapper):
    """On the last step of an episode, adds to every agent's info what SuperSuit would lose.

    - ``TimeLimit.truncated``: True when the agent was truncated and not terminated (SB3's replay buffer then
      bootstraps from the terminal observation instead of treating T_max as terminal);
    - ``final_info``: a copy of the step's own info (SuperSuit's auto-reset overwrites its keys with the reset infos
      of the next episode).

    With ``with_state``, every step also puts the env's global ``state()`` before the step (``prev_state``) and after
    it (``state``) in the first agent's info, for a critic on ``state()`` (a transition's own states, so that no
    reset or auto-reset has to be tracked). The env must implement ``state()``.
    """

    def __init__(self, env: ParallelEnv, with_state: bool | str = False):
        super().__init__(env)
        if with_state not in STATE_KINDS:
            raise ValueError(f"with_state {with_state!r} is not allowed; allowed: {', '.join(map(repr, STATE_KINDS))}")
        self.with_state = with_state
        # ``True`` and ``"state"``: the env's state(); ``"privileged"``: its privileged_state() (the truth too)
        self._state_fn = (getattr(env, "privileged_state") if with_state == "privileged" else env.state) \
            if with_state else None
        self._state = None

    def reset(self, seed=None, options=None):
        obs, infos = self.env.reset(seed=seed, options=options)
        if self.with_state:
            self._state = self._state_fn()
        return obs, infos

    def step(self, actions):
        obs, rewards, terms, truncs, infos = self.env.step(actions)
        if self.with_state:
            first = self.possible_agents[0]
            prev, self._state = self._state, self._state_fn()
            infos[first] = {**infos.get(first, {}), "prev_state": prev, "state": self._state}
        if all(terms[a] or truncs[a] for a in terms):
            for a in terms:
                info = infos.get(a, {})
                infos[a] = {**info, "final_info": dict(info), "TimeLimit.truncated": bool(truncs[a] and not terms[a])}
        return obs, rewards, terms, truncs, infos


# training episodes: run seed s, copy c plays seed TRAIN_SEED_BASE + s * TRAIN_SEED_STRIDE + c first (evaluation
# plays 0.., tuning 10,000..; the EvalCallback copy 1,000,000 + s), so up to 1,000 copies per run never overlap
TRAIN_SEED_BASE = 100_000_000
TRAIN_SEED_STRIDE = 1_000


class TeamVecEnv(VecEnvWrapper):
    """SuperSuit's SB3 VecEnv of agent rows, with ``seed`` and per-copy seeding.

    :param venv: ``concat_vec_envs_v1(..., base_class="stable_baselines3")`` of a ``pettingzoo_env_to_vec_env_v1``
    :param n_agents: agents per copy (rows per copy)
    :param seed: seed of the first reset (copy ``c`` gets ``seed_base + seed * seed_stride + c``); None draws one,
        so copies still differ
    :param seed_base, seed_stride: where a run's episode seeds lie; training passes :data:`TRAIN_SEED_BASE` and
        :data:`TRAIN_SEED_STRIDE` so that its episodes are disjoint from evaluation's (0..) and tuning's (10,000..),
        and the copies of runs with different seeds never share one
    """

    def __init__(self, venv: VecEnv, n_agents: int, seed: int | None = None, seed_base: int = 0,
                 seed_stride: int = 1):
        if venv.num_envs % n_agents:
            raise ValueError(f"{venv.num_envs} rows do not split into copies of n_agents = {n_agents}")
        self.n_agents = n_agents  # before VecEnv.__init__, which calls get_attr("render_mode")
        self.n_copies = venv.num_envs // n_agents
        super().__init__(venv)
        self._next_seed: int | None = None
        self.seed_base, self.seed_stride = int(seed_base), int(seed_stride)
        self.seed(seed)

    @property
    def copy_envs(self) -> list[ParallelEnv]:
        """The ParallelEnv of each copy, in row order (SuperSuit's ConcatVecEnv under its SB3 wrapper)."""
        return [markov.par_env for markov in self.venv.venv.vec_envs]

    def copy_states(self) -> np.ndarray:
        """Every copy's global ``state()``, shape (n_copies, state_dim)."""
        return np.stack([env.state() for env in self.copy_envs])

    def get_attr(self, attr_name: str, indices=None) -> list:
        """The attribute of the ParallelEnv of each row's copy (SuperSuit's ConcatVecEnv has no get_attr)."""
        envs = self.copy_envs
        return [getattr(envs[row // self.n_agents], attr_name) for row in self._get_indices(indices)]

    def seed(self, seed: int | None = None) -> list[int]:
        """Seed the next reset: copy ``c`` gets ``seed_base + seed * seed_stride + c``. Returns each row's seed."""
        if seed is None:
            self._next_seed = int(np.random.randint(0, np.iinfo(np.uint32).max - self.n_copies, dtype=np.uint32))
        else:
            self._next_seed = self.seed_base + int(seed) * self.seed_stride
        return [self._next_seed + c for c in range(self.n_copies) for _ in range(self.n_agents)]

    def reset(self) -> VecEnvObs:
        # SuperSuit's SB3 wrapper would call its own (missing) seed(); its ConcatVecEnv takes the seed and gives
        # copy c seed + c. Later resets (and auto-resets) pass None: each copy goes on with its own generator.
        obs, infos = self.venv.venv.reset(seed=self._next_seed)
        self._next_seed = None
        self.reset_infos = self.venv.reset_infos = infos
        return obs

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        return obs, rewards, dones.astype(bool), infos  # SuperSuit's are uint8 (``~dones`` would be all True)


class TeamMonitor(VecEnvWrapper):
    """VecMonitor for agent rows: one team episode = the ``n_agents`` rows of a copy finishing together.

    Each team episode is counted once: ``info["episode"]`` (and ``is_success`` when the env reports ``success``)
    is put on the first row of the copy only, so SB3's ``rollout/ep_rew_mean`` and ``ep_len_mean`` average team
    episodes. ``r`` is the team return: the SUM over the copy's agents of their rewards over the episode. ``l`` is
    the episode length in env steps; ``info_keywords`` are read from the last step's info (``final_info``).

    :param venv: a VecEnv whose rows of one copy are contiguous (e.g. :class:`TeamVecEnv`)
    :param n_agents: agents per copy; read from ``venv.n_agents`` when None
    :param filename: where to write a monitor CSV (SB3's format, ``.monitor.csv`` appended); None for none
    :param info_keywords: outcome keys to log from the last step's info
    """

    def __init__(self, venv: VecEnv, n_agents: int | None = None, filename: str | None = None,
                 info_keywords: tuple[str, ...] = ()):
        super().__init__(venv)
        self.n_agents = int(n_agents if n_agents is not None else venv.n_agents)
        if self.num_envs % self.n_agents:
            raise ValueError(f"{self.num_envs} rows do not split into copies of n_agents = {self.n_agents}")
        self.n_copies = self.num_envs // self.n_agents
        self.info_keywords = tuple(info_keywords)
        self.t_start = time.time()
        self.results_writer = None
        if filename:
            self.results_writer = ResultsWriter(filename, header={"t_start": self.t_start, "env_id": "uavsearch"},
                                                extra_keys=self.info_keywords)
        self.episode_count = 0
        self._returns = np.zeros(self.n_copies)
        self._lengths = np.zeros(self.n_copies, dtype=np.int64)

    def reset(self) -> VecEnvObs:
        obs = self.venv.reset()
        self._returns[:] = 0
        self._lengths[:] = 0
        return obs

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        self._returns += np.asarray(rewards, dtype=np.float64).reshape(self.n_copies, self.n_agents).sum(axis=1)
        self._lengths += 1
        team_dones = np.asarray(dones).reshape(self.n_copies, self.n_agents)
        if (team_dones != team_dones[:, :1]).any():
            raise RuntimeError("the agents of one copy must finish their episode together")
        infos = list(infos)
        for c in np.flatnonzero(team_dones[:, 0]):
            row = c * self.n_agents
            final = infos[row].get("final_info", infos[row])
            episode = {"r": float(self._returns[c]), "l": int(self._lengths[c]), "t": round(time.time() - self.t_start, 6)}
            episode.update({k: final.get(k) for k in self.info_keywords})
            infos[row] = {**infos[row], "episode": episode}
            if "success" in final:
                infos[row]["is_success"] = bool(final["success"])
            if self.results_writer:
                self.results_writer.write_row(episode)
            self.episode_count += 1
            self._returns[c] = 0.0
            self._lengths[c] = 0
        return obs, rewards, dones, infos

    def close(self) -> None:
        if self.results_writer:
            self.results_writer.close()
        self.venv.close()


def vectorize(par_env: ParallelEnv, n_envs: int = 4, seed: int | None = 0, monitor_file: str | None = None,
              info_keywords: tuple[str, ...] = (), with_state: bool | str = False, seed_base: int = 0,
              seed_stride: int = 1) -> TeamMonitor:
    """Any ParallelEnv with the same Box spaces for every agent (and no agent death) as an SB3 VecEnv of rows.

    :param par_env: the env to copy ``n_envs`` times (not reset yet, or reset: each copy is reseeded)
    :param n_envs: number of copies; the VecEnv has ``n_envs * len(par_env.possible_agents)`` rows
    :param seed: seed of the first reset, copy ``c`` gets ``seed + c`` (an algorithm's ``seed`` replaces it)
    :param monitor_file: path of a team-episode monitor CSV, or None
    :param info_keywords: outcome keys for :class:`TeamMonitor`
    :param with_state: put each step's ``state()`` before and after it in the infos (:class:`EpisodeEndInfo`), for
        a replay buffer that keeps it (MADSAC's ``critic_observes="state"``); ``"privileged"`` puts the env's
        ``privileged_state()`` there instead (the hidden truth too, for a critic in training only)
    :param seed_base, seed_stride: see :class:`TeamVecEnv`
    """
    n_agents = len(par_env.possible_agents)
    markov = ss.pettingzoo_env_to_vec_env_v1(EpisodeEndInfo(par_env, with_state))
    rows = ss.concat_vec_envs_v1(markov, n_envs, num_cpus=0, base_class="stable_baselines3")
    return TeamMonitor(TeamVecEnv(rows, n_agents, seed, seed_base, seed_stride), filename=monitor_file,
                       info_keywords=info_keywords)


def make_vec_env(scenario="surveillance", level: int = 1, n_envs: int = 4, seed: int | None = 0, *,
                 monitor_file: str | None = None, with_state: bool | str = False, seed_base: int = 0,
                 seed_stride: int = 1, action_mode: str = "continuous", **overrides) -> TeamMonitor:
    """``n_envs`` copies of the game (shared spaces) as an SB3 VecEnv of agent rows.

    :param scenario: a shipped scenario name, a YAML path or a Scenario
    :param level: difficulty level
    :param n_envs: number of game copies; rows = ``n_envs * n_agents``, copy ``c`` in rows ``c*n .. c*n + n - 1``
    :param seed: seed of the first reset, copy ``c`` gets ``seed + c``
    :param monitor_file: path of a team-episode monitor CSV (logs :data:`TEAM_INFO_KEYS`), or None
    :param with_state: each step's ``state()`` (or ``"privileged"``: ``privileged_state()``) in the infos (see
        :func:`vectorize`)
    :param seed_base, seed_stride: where the episode seeds lie (see :class:`TeamVecEnv`)
    :param action_mode: ``continuous`` (Box: every learner) or ``discrete`` (MultiDiscrete: IPPO / MAPPO)
    :param overrides: Scenario fields, e.g. ``width_km=20, t_max_min=10``
    """
    par_env = uavsearch.parallel_env(scenario, level, action_mode=action_mode, shared_spaces=True, **overrides)
    return vectorize(par_env, n_envs, seed, monitor_file, TEAM_INFO_KEYS, with_state, seed_base, seed_stride)


class StateObservation(VecEnvWrapper):
    """Each row's observation followed by its copy's global state: ``[o_i | s]``, for a value function on the state
    (MAPPO; Yu et al. 2022) whose actor reads only the first ``actor_dim`` columns.

    The state is the one ``EpisodeEndInfo`` puts in the infos (``with_state``: ``state()`` or
    ``privileged_state()``); after an auto-reset the new episode's first state is read from the copy itself, and an
    episode's ``terminal_observation`` gets its last state (``final_info``), so SB3's bootstrap on truncation sees a
    consistent row.

    :param venv: a :class:`TeamMonitor` over a :class:`TeamVecEnv` built with ``with_state`` set
    """

    def __init__(self, venv: VecEnv):
        inner = venv
        while not isinstance(inner, TeamVecEnv):
            inner = inner.venv
        self.rows = inner
        envs = inner.copy_envs
        kind = envs[0].with_state if isinstance(envs[0], EpisodeEndInfo) else None
        self._copies = envs if kind else None
        if not self._copies:
            raise ValueError("StateObservation needs a VecEnv built with with_state set (make_vec_env(..., "
                             "with_state='state' or 'privileged'))")
        self.n_agents = inner.n_agents
        self.actor_dim = int(venv.observation_space.shape[0])
        space = envs[0].unwrapped.privileged_state_space if kind == "privileged" else envs[0].unwrapped.state_space
        self.state_dim = int(space.shape[0])
        low = np.full(self.actor_dim + self.state_dim, -1.0, dtype=np.float32)
        super().__init__(venv, observation_space=gym_box(low, -low))

    def _states(self) -> np.ndarray:
        """Each copy's current state, as its EpisodeEndInfo last computed it (on the step, or on the auto-reset that
        followed it): not computed a second time."""
        return np.stack([e._state for e in self._copies])

    def _with_states(self, obs: np.ndarray, states: np.ndarray) -> np.ndarray:
        return np.concatenate([obs, np.repeat(states, self.n_agents, axis=0)], axis=1).astype(np.float32)

    def reset(self) -> VecEnvObs:
        obs = self.venv.reset()
        return self._with_states(obs, self._states())

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        states = self._states()  # after an auto-reset: the new episode's first state
        for row in np.flatnonzero(dones):
            final = infos[row - row % self.n_agents].get("final_info", {})
            if "terminal_observation" in infos[row] and "state" in final:
                infos[row] = {**infos[row], "terminal_observation": np.concatenate(
                    [infos[row]["terminal_observation"], final["state"]]).astype(np.float32)}
        return self._with_states(obs, states), rewards, dones, infos
