"""Play teams and trained runs on a scenario: episodes, the team of a trained SB3 model, and run folders.

Episode k of an evaluation is played with seed SEED + k for every team; a trained run plays deterministically, each
agent from its own observation (decentralized execution). :mod:`uavsearch.evaluation.table` turns the episodes into
the paper's table.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import uavsearch
from uavsearch.config import ConfigError, read_yaml
from uavsearch.algos.run_folder import _run_scenario, load_run, run_algorithm, run_config  # noqa: F401 (re-exported)
from uavsearch.envs.parallel import SearchParallelEnv


@dataclass
class Episode:
    seed: int
    success: bool
    detected: bool
    localized: bool
    neutralized: bool
    completion_min: float
    first_detection_min: float
    team_return: float
    steps: int


def action_mode_of(model) -> str:
    """The env's action mode a trained model acts in: ``discrete`` for a MultiDiscrete action space (IPPO / MAPPO
    with ``action_mode: discrete``), ``continuous`` otherwise."""
    from uavsearch.game.actions import mode_of

    return mode_of(model.action_space)


def model_env(model, scenario, level: int) -> SearchParallelEnv:
    """The parallel env a trained model plays in: shared spaces and the model's own action mode."""
    return uavsearch.parallel_env(scenario, level, action_mode_of(model), shared_spaces=True)


class TrainedTeam:
    """A trained SB3 model acting for the whole team, each agent from its own local observation only (the actor is
    applied row by row: decentralized execution). The env must have ``shared_spaces=True`` and the model's action
    mode (:func:`action_mode_of`), as in training.

    :param model: a loaded SB3 algorithm (SAC, MADSAC, MADDPG ...)
    :param env: the parallel env it acts in
    """

    def __init__(self, model, env: SearchParallelEnv):
        self.model, self.env = model, env
        # MAPPO's rows carry the state for its value function; its actor reads only the own observation in front
        self._pad = getattr(model.policy, "pad", None)
        want, got = model.observation_space.shape, env.observation_space(env.possible_agents[0]).shape
        if self._pad is not None:
            want = (model.policy.actor_obs_dim,)
        if want != got:
            raise ValueError(f"the model was trained on observations of shape {want}, but this scenario gives {got}: "
                             f"evaluate it on the scenario it was trained on (same force and patch size)")
        if env.action_mode != action_mode_of(model):
            raise ValueError(f"the model acts in {action_mode_of(model)} mode, the env in {env.action_mode} mode: "
                             f"build its env with evaluation.model_env")

    def predict(self, observation: dict, state=None, episode_start=None, deterministic: bool = True):
        agents = self.env.possible_agents
        rows = np.stack([observation[a] for a in agents])
        if self._pad is not None:
            rows = self._pad(rows)
        actions, _ = self.model.predict(rows, deterministic=deterministic)
        return {a: actions[k] for k, a in enumerate(agents)}, None


def find_runs(paths) -> list[Path]:
    """Run folders (holding ``model.zip`` and ``config.yml``) at or below each path, sorted."""
    out = []
    for p in map(Path, paths):
        if (p / "model.zip").exists():
            out.append(p)
        elif p.is_dir():
            out += sorted(q.parent for q in p.rglob("model.zip") if (q.parent / "config.yml").exists())
        else:
            raise FileNotFoundError(f"--runs {str(p)!r}: not a run folder (no model.zip there or below)")
    if not out:
        raise FileNotFoundError(f"--runs {[str(p) for p in paths]}: no run folder (model.zip + config.yml) found")
    return out


def observation_overrides(run_dir: Path) -> dict:
    """The scenario fields of a run's training that shape the observation (``scenario.OBSERVATION_FIELDS``, as
    resolved in its ``config.yml``): the run is evaluated with these on the evaluation scenario, whose other fields
    (force, UUV, levels ...) stay as asked."""
    from uavsearch.scenario import OBSERVATION_FIELDS

    trained = _run_scenario(run_dir)
    return {k: trained[k] for k in OBSERVATION_FIELDS if k in trained}


def scenario_for_run(run_dir: Path, scenario, level: int):
    """``scenario`` (a name, YAML path or Scenario) at ``level``, with the observation fields the run trained on
    (:func:`observation_overrides`): the game a trained policy is evaluated on."""
    from uavsearch.scenario import load_scenario

    return load_scenario(scenario, level, **observation_overrides(run_dir))


def trained_scenario(run_dir: Path, level: int | None = None):
    """The run's own scenario as it trained on it (every field of its ``config.yml``, reward weights included).
    ``level``, when given, must be the run's own (an error otherwise: its fields hold that level's values)."""
    from uavsearch.scenario import load_scenario

    trained = _run_scenario(run_dir)
    name, trained_level = trained.pop("name", None), trained.pop("level", None)
    if not isinstance(name, str) or isinstance(trained_level, bool) or not isinstance(trained_level, int):
        raise ConfigError(f"{run_dir}: config.yml's scenario has name = {name!r}, level = {trained_level!r}; allowed: "
                          "a scenario name and an integer level (as train.py writes them)")
    trained.pop("mode", None)  # the shipped scenario's name fixes it
    if level is not None and level != trained_level:
        raise ValueError(f"{run_dir}: trained on level {trained_level}; --on-trained-scenario plays the run's own "
                         f"scenario, so --level must be {trained_level}")
    return load_scenario(name, trained_level, **trained)


def run_episode(env: SearchParallelEnv, policy, seed: int) -> Episode:
    """One episode with ``policy.predict(obs, episode_start=...) -> (actions, state)``; the env is reset with
    ``seed``."""
    obs, infos = env.reset(seed=seed)
    start = True
    total, steps = 0.0, 0
    info = next(iter(infos.values()))
    while env.agents:
        actions, _ = policy.predict(obs, episode_start=np.array([start]), deterministic=True)
        start = False
        obs, rewards, _, _, infos = env.step(actions)
        total += sum(rewards.values())
        steps += 1
        info = next(iter(infos.values()))
    def minutes(v) -> float:
        return math.nan if v is None else float(v)

    return Episode(seed, bool(info["success"]), bool(info["detected"]), bool(info["localized"]),
                   bool(info["neutralized"]), minutes(info["completion_min"]), minutes(info["first_detection_min"]),
                   total, steps)


def evaluate(make_env: Callable[[], SearchParallelEnv], make_policy: Callable, episodes: int, seed: int,
             progress=None) -> list[Episode]:
    """``episodes`` episodes with seeds ``seed, seed + 1, ...``; ``make_policy(env, seed)`` builds the policy."""
    env = make_env()
    policy = make_policy(env, seed)
    out = []
    for k in range(episodes):
        out.append(run_episode(env, policy, seed + k))
        if progress is not None:
            progress.update(1)
    env.close()
    return out
