"""Record an episode of a team or a trained model as a GIF or a PNG strip (frames drawn by
:mod:`uavsearch.envs.render`). It sits above evaluation: a trained SB3 model is played through
:class:`uavsearch.evaluation.play.TrainedTeam`, as in evaluation."""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np

from uavsearch.envs.render import write_gif, write_strip
from uavsearch.evaluation.play import TrainedTeam


def as_policy(policy, env) -> Callable | None:
    """``policy`` as a callable obs -> actions for one episode of ``env``: a callable is returned as it is; anything
    with ``predict`` (a team of :mod:`uavsearch.teams`, an :class:`uavsearch.evaluation.TrainedTeam`, or a trained
    SB3 model, which a ParallelEnv wraps in a TrainedTeam) is called as in evaluation, deterministically, with
    ``episode_start`` true on the first step only (a team forgets its last episode there)."""
    if policy is None or not hasattr(policy, "predict"):
        return policy
    from stable_baselines3.common.base_class import BaseAlgorithm

    import gymnasium

    if isinstance(policy, BaseAlgorithm) and not isinstance(env, gymnasium.Env):
        policy = TrainedTeam(policy, env)  # the actor row by row on each agent's own observation
    first = [True]

    def act(obs):
        actions, _ = policy.predict(obs, episode_start=np.array([first[0]]), deterministic=True)
        first[0] = False
        return actions

    return act


def record_episode(env, policy: Callable | None = None, seed: int = 0, path="episode.gif", fps: float | None = None,
                   n_strip: int = 6) -> Path:
    """Run one episode and write its frames: a GIF when ``path`` ends in ``.gif``, a PNG strip for ``.png``.

    :param env: a ``SearchParallelEnv`` made with ``render_mode="rgb_array"`` (a ``CentralizedSearchEnv`` also works;
        its policy maps the joint observation to the joint action)
    :param policy: callable obs_dict -> action_dict, or anything with ``predict`` (a team, a trained model: see
        :func:`as_policy`); default: random actions, agent k's action space seeded with ``seed + k`` (so that units
        of the same type do not fly the same random course)
    :param seed: the reset seed (and the random policy's)
    :param path: where to write, ``.gif`` or ``.png``
    :param fps: GIF frame rate; default ``env.metadata["render_fps"]``
    :param n_strip: frames in a PNG strip
    :return: the path written
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".gif", ".png"):
        raise ValueError(f"path {str(path)!r} must end in .gif or .png")
    if getattr(env, "render_mode", None) != "rgb_array":
        raise ValueError(f"record_episode needs an env made with render_mode='rgb_array', "
                         f"got render_mode={getattr(env, 'render_mode', None)!r}")
    import gymnasium

    policy = as_policy(policy, env)
    frames = []
    if not isinstance(env, gymnasium.Env):  # a PettingZoo ParallelEnv
        if policy is None:
            for k, agent in enumerate(env.possible_agents):
                env.action_space(agent).seed(seed + k)
            policy = lambda obs: {a: env.action_space(a).sample() for a in obs}  # noqa: E731
        obs, _ = env.reset(seed=seed)
        frames.append(env.render())
        while env.agents:
            actions = policy({a: obs[a] for a in env.agents})
            obs, _, _, _, _ = env.step(actions)
            frames.append(env.render())
    else:  # gymnasium.Env
        if policy is None:
            env.action_space.seed(seed)
            policy = lambda obs: env.action_space.sample()  # noqa: E731
        obs, _ = env.reset(seed=seed)
        frames.append(env.render())
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(policy(obs))
            done = terminated or truncated
            frames.append(env.render())
    if suffix == ".gif":
        return write_gif(frames, path, fps=fps if fps is not None else env.metadata.get("render_fps", 4))
    return write_strip(frames, path, n=n_strip)
