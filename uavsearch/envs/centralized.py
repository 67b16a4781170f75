"""A single-agent (centralized) gymnasium view of the game: one controller for the whole Red team.

Registered as ``uavsearch/Surveillance-v0``, ``uavsearch/Interception-v0`` and ``uavsearch/Countermeasures-v0``::

    env = gymnasium.make("uavsearch:uavsearch/Surveillance-v0", level=2, action_mode="discrete")
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces

from uavsearch.envs.parallel import SearchParallelEnv
from uavsearch.scenario import Scenario


class CentralizedSearchEnv(gymnasium.Env):
    """The Red team as one agent: the joint observation is every agent's observation concatenated, the joint action
    every agent's action concatenated, both in ``possible_agents`` order (UAVs, then helicopters).

    ## Joint layout (default force: 2 UAVs, 1 helicopter, 11 x 11 belief patch, 8 headings)
    | slice | observation (float32 Box in [-1, 1]) | continuous action (Box in [-1, 1]) | discrete action (MultiDiscrete) |
    |---|---|---|---|
    | ``uav_0`` | [0, 130): UAV obs | [0, 3): (dir east, dir north, MAD on > 0) | [0, 2): (heading, MAD) nvec (8, 2) |
    | ``uav_1`` | [130, 260) | [3, 6) | [2, 4) |
    | ``helicopter_0`` | [260, 396): helicopter obs | [6, 10): (east, north, release > 0, deploy > 0) | [4, 7): (heading, release, deploy) nvec (8, 2, 2) |

    In general agent k's observation occupies ``obs_slices[agent]`` and its action ``action_slices[agent]``; a UAV
    observation has ``3 + m^2 + 3 (n - 1)`` entries, a helicopter's ``2 n_uavs + 2`` more (see
    :class:`uavsearch.envs.parallel.SearchParallelEnv` for their meaning, ``uavsearch.game.actions`` for the actions).

    ## Reward, episode end, info
    The team reward is the sum of the agents' rewards. ``terminated`` / ``truncated`` are the agents' (all agents end
    together). ``info`` is the first agent's info dict (detected, localized, neutralized, success, failed,
    completion_min, first_detection_min, elapsed_min, avoidance_overrides, collisions of that agent);
    ``completion_min`` and ``first_detection_min`` are None until the event happens.

    :param scenario: a shipped scenario name, a YAML path or a :class:`uavsearch.scenario.Scenario`
    :param level: difficulty level
    :param action_mode: ``"continuous"`` or ``"discrete"``
    :param render_mode: None, ``"rgb_array"`` or ``"human"``
    :param overrides: Scenario fields, validated like the YAML
    """

    metadata = {"render_modes": list(SearchParallelEnv.metadata["render_modes"]),
                "render_fps": SearchParallelEnv.metadata["render_fps"]}

    def __init__(self, scenario: str | Scenario = "surveillance", level: int = 1, action_mode: str = "continuous",
                 render_mode: str | None = None, **overrides):
        import uavsearch  # its parallel_env gives the env its advisor (obs_advice)

        self.parallel_env = uavsearch.parallel_env(scenario, level, action_mode, render_mode, shared_spaces=False,
                                                   **overrides)
        pe = self.parallel_env
        self.render_mode = render_mode
        self.action_mode = action_mode
        self.possible_agents = list(pe.possible_agents)
        obs_sizes = [pe.observation_space(a).shape[0] for a in self.possible_agents]
        act_spaces = [pe.action_space(a) for a in self.possible_agents]
        if action_mode == "discrete":
            nvecs = [np.asarray(s.nvec, dtype=np.int64) for s in act_spaces]
            act_sizes = [len(v) for v in nvecs]
            self.action_space = spaces.MultiDiscrete(np.concatenate(nvecs))
        else:
            act_sizes = [s.shape[0] for s in act_spaces]
            self.action_space = spaces.Box(-1.0, 1.0, shape=(sum(act_sizes),), dtype=np.float32)
        self.observation_space = spaces.Box(
            np.concatenate([pe.observation_space(a).low for a in self.possible_agents]).astype(np.float32),
            np.concatenate([pe.observation_space(a).high for a in self.possible_agents]).astype(np.float32),
            dtype=np.float32)
        self.obs_slices = dict(zip(self.possible_agents, _slices(obs_sizes)))
        self.action_slices = dict(zip(self.possible_agents, _slices(act_sizes)))
        self._n_act = sum(act_sizes)

    @property
    def scenario(self) -> Scenario:
        return self.parallel_env.scenario

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        obs, infos = self.parallel_env.reset(seed=seed, options=options)
        # One generator for the whole game: the parallel env's (so that seeding either is the same).
        self._np_random = self.parallel_env.np_random
        self._np_random_seed = self.parallel_env.np_random_seed
        return self._joint(obs), dict(infos[self.possible_agents[0]])

    def step(self, action):
        arr = np.asarray(action)
        if arr.shape != (self._n_act,):
            kind = "MultiDiscrete" if self.action_mode == "discrete" else "Box"
            raise ValueError(f"joint action has shape {arr.shape}; expected ({self._n_act},) ({kind}, the "
                             f"concatenated actions of {', '.join(self.possible_agents)} in that order)")
        actions = {a: arr[s] for a, s in self.action_slices.items()}
        obs, rewards, terms, truncs, infos = self.parallel_env.step(actions)
        first = self.possible_agents[0]
        team_reward = float(sum(rewards[a] for a in self.possible_agents))
        return self._joint(obs), team_reward, bool(terms[first]), bool(truncs[first]), dict(infos[first])

    def render(self):
        return self.parallel_env.render()

    def close(self):
        self.parallel_env.close()

    def _joint(self, obs: dict) -> np.ndarray:
        return np.concatenate([obs[a] for a in self.possible_agents]).astype(np.float32, copy=False)

    def __repr__(self) -> str:
        sc = self.scenario
        return (f"CentralizedSearchEnv({sc.name!r}, level={sc.level}, mode={sc.mode!r}, "
                f"action_mode={self.action_mode!r})")


def _slices(sizes: list[int]) -> list[slice]:
    out, start = [], 0
    for s in sizes:
        out.append(slice(start, start + s))
        start += s
    return out
