"""Play teams and trained runs on a scenario: episodes, the team of a trained SB3 model, and run folders.

Episode k of an evaluation is played with seed SEED + k for every team; a trained run plays deterministically, each
agent from its own observation (decentralized execution). :mod:`uavsearch.evaluation.table` turns the episodes into
the paper's table.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import uavsearch
from uavsearch.config import ConfigError, from_dict, merge
from uavsearch.algos.run_folder import _run_scenario, run_algorithm, run_config
from uavsearch.envs.parallel import SearchParallelEnv
from uavsearch.scenario import Scenario, available_scenarios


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
    if level is not None and level != trained_level:
        raise ValueError(f"{run_dir}: trained on level {trained_level}; --on-trained-scenario plays the run's own "
                         f"scenario, so --level must be {trained_level}")
    if name in available_scenarios():
        trained.pop("mode", None)  # the shipped scenario's name fixes it
        return load_scenario(name, trained_level, **trained)
    # a user's scenario file: config.yml holds every field as resolved (its file need not be at hand)
    return from_dict(Scenario, {**trained, "name": name, "level": trained_level}, f"{run_dir}: config.yml's scenario")


def load_run(run_dir: Path, device: str = "cpu", trust: bool = False, model: str = "model.zip"):
    """(algorithm name, seed, model) of a run folder written by ``train.py``: the model rebuilt from its
    ``config.yml`` on the scenario it trained on, its policy's weights read as tensors only, no pickle of the zip
    run (:mod:`uavsearch.training.rebuild`). ``trust``: SB3's full load instead, which unpickles the model's
    ``data`` and so runs any code put there (``evaluate.py --trust-model``: for a model one trained oneself).
    ``model``: the weights' file in the run folder, ``model.zip`` (the final model) or one of its checkpoints
    (``checkpoints/<name>.zip``, :mod:`uavsearch.evaluation.selection`)."""
    from uavsearch.algos.run_folder import load_run as unpickle_run
    from uavsearch.training.rebuild import rebuild_model

    if trust:
        return unpickle_run(run_dir, device, model)
    algo, seed = run_algorithm(run_dir)
    return algo, seed, rebuild_model(run_dir, trained_scenario(run_dir), device, model=model)


class DifferentGames(ConfigError):
    """Runs that trained on different games (:func:`evaluation_scenario`): no one game is theirs."""


def evaluation_scenario(runs: list[Path], level: int | None = None):
    """The game to play ``runs`` on when no scenario is asked: the one they trained on (at ``level``, by default
    theirs). Its observation fields are the shipped scenario's (a user's scenario: the first run's, without the
    advice columns, which only a policy reads): the non-learned teams play it so, and each run with its own
    observation fields (:func:`scenario_for_run`). ConfigError naming what differs when the runs trained on
    different games (the reward weights and the observation fields may differ)."""
    from uavsearch.scenario import OBSERVATION_FIELDS, load_scenario

    games = [trained_scenario(run) for run in runs]

    def game(sc) -> dict:
        return {k: v for k, v in dataclasses.asdict(sc).items() if k not in OBSERVATION_FIELDS + ("reward",)}

    first = game(games[0])
    for run, sc in zip(runs[1:], games[1:]):
        if (other := game(sc)) != first:
            keys = [k for k in first if first[k] != other.get(k)]
            raise DifferentGames(f"{runs[0]} and {run} trained on different games (they differ in {', '.join(keys[:5])}): "
                              "give --scenario (and --level) to play them all on one")
    sc = games[0]
    shipped = sc.name in available_scenarios()
    if level is not None and level != sc.level:
        if not shipped or first != game(load_scenario(sc.name, sc.level)):
            raise ConfigError(f"{runs[0]}: trained on a game of its own ({sc.name!r} level {sc.level}); give "
                              f"--scenario NAME|FILE to play it at level {level}")
        return load_scenario(sc.name, level)
    if shipped:
        view = load_scenario(sc.name, sc.level)
        return dataclasses.replace(sc, **{k: getattr(view, k) for k in OBSERVATION_FIELDS})
    return dataclasses.replace(sc, obs_advice=False)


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


# What differs between seeds of one recipe: the seed and the record of how this one run went
RUN_ONLY_KEYS = ("seed", "command", "args", "resumed_from", "start_timesteps", "resumes", "versions", "device")


def recipe_of(run_dir: Path) -> dict:
    """A run's recipe: its resolved ``config.yml`` (algorithm, scenario, hparams and env_kwargs, level, agents) less
    :data:`RUN_ONLY_KEYS`, a field its ``hparams`` or ``scenario`` predates read as its default (as resuming reads
    it: :func:`uavsearch.training.checkpoints.recorded_difference`), so that a field added since does not split the
    seeds of one recipe. Two runs are seeds of one recipe when their recipes are equal."""
    from uavsearch.training.checkpoints import recorded_defaults
    from uavsearch.training.hparams import CONFIGS

    recipe = {k: v for k, v in run_config(run_dir).items() if k not in RUN_ONLY_KEYS}
    if recipe.get("algo") in CONFIGS:  # an algorithm no longer known keeps its record as it is
        for section, default in recorded_defaults(recipe["algo"]).items():
            if isinstance(recipe.get(section), dict):
                recipe[section] = merge(default, recipe[section])
    return recipe


def _recipe_difference(a: dict, b: dict, prefix: str = "") -> list[str]:
    """The dotted keys where two recipes differ (the first few)."""
    out = []
    for k in sorted(set(a) | set(b), key=str):
        va, vb = a.get(k), b.get(k)
        if isinstance(va, dict) and isinstance(vb, dict):
            out += _recipe_difference(va, vb, f"{prefix}{k}.")
        elif va != vb:
            out.append(f"{prefix}{k}")
    return out[:5]


def _seedless_name(runs: list[Path]) -> str:
    """A row name for seeds of one recipe: their folder name without its ``_s<seed>`` (train.py's) if they share it,
    else the name of their common parent folder."""
    stems = {re.sub(r"_s\d+$", "", r.name) for r in runs}
    if len(stems) == 1:
        return stems.pop()
    return Path(os.path.commonpath([str(r.resolve()) for r in runs])).name


def row_names(runs: list[tuple[str | None, Path]]) -> list[str]:
    """The table row of each run (``runs``: (label or None, run folder) as ``--runs`` gives them).

    Runs share a row only when they are seeds of one recipe (:func:`recipe_of`), so that a row is one team trained
    several times, never several teams averaged. A ``LABEL=`` names its runs' row, and its runs must be seeds of one
    recipe (ConfigError naming the keys that differ otherwise). Unlabelled runs are grouped by recipe: when they are
    all of one recipe, their row takes the algorithm's name (``madsac``); otherwise each group is named after its
    folder (``models/mappo-plan4-advised`` -> ``mappo-plan4-advised``; seeds ``..._s0``, ``_s1`` -> the name without
    ``_s<seed>``), made unique with its parent folders where two would read the same."""
    recipes = [recipe_of(run) for _, run in runs]
    labelled: dict[str, int] = {}
    for k, (label, run) in enumerate(runs):
        if label is None:
            continue
        first = labelled.setdefault(label, k)
        if recipes[k] != recipes[first]:
            raise ConfigError(f"--runs {label}=: {runs[first][1]} and {run} are not seeds of one recipe (they differ "
                              f"in {', '.join(_recipe_difference(recipes[first], recipes[k]))}); one row is one "
                              f"recipe's seeds: give each its own LABEL=")
    groups: dict[str, list[int]] = {}  # the recipe (as text) of unlabelled runs -> their indices
    for k, (label, _) in enumerate(runs):
        if label is None:
            groups.setdefault(repr(sorted(recipes[k].items(), key=str)), []).append(k)
    names: list[str | None] = [label for label, _ in runs]
    recipe_groups = list(groups.values())
    if len(recipe_groups) == 1:  # one recipe in the call: its algorithm names it
        for k in recipe_groups[0]:
            names[k] = str(recipes[k].get("algo"))
    else:
        folder_names = {id(g): _seedless_name([runs[k][1] for k in g]) for g in recipe_groups}
        for g in recipe_groups:
            name = folder_names[id(g)]
            if list(folder_names.values()).count(name) > 1:  # two groups read the same: add the parent folders
                name = str(Path(os.path.commonpath([str(runs[k][1]) for k in g])))
            for k in g:
                names[k] = name
    return [str(n) for n in names]
