"""Shared fixtures: small scenarios that keep the environment tests fast."""

from __future__ import annotations

import pytest

import uavsearch

# A 20 x 10 km sea area with the datum in the middle and the Red team 5 km west of it.
# TINY_LEARNING adds a 2 km prior and a 10-minute mission (20 steps): the learners' tests use it.
SMALL = {"width_km": 20.0, "height_km": 10.0, "datum_km": [10.0, 5.0], "red_start_km": [5.0, 5.0]}


TINY_LEARNING = dict(width_km=20.0, height_km=10.0, datum_km=[10.0, 5.0], red_start_km=[5.0, 5.0], prior_sigma_km=2.0,
                     intel_error_km=2.0, t_max_min=10.0)


@pytest.fixture
def one_torch_thread():
    """Small nets on a shared CPU: torch's intra-op threads cost more than they give (10x slower on a busy 2-core box).
    Use with ``pytestmark = pytest.mark.usefixtures("one_torch_thread")``."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


def small_overrides(mode: str = "surveillance", **extra) -> dict:
    """Overrides that shrink ``mode``'s scenario to the small sea area (interception needs its protected point in it)."""
    out = dict(SMALL)
    if mode == "interception":
        out["protected_point_km"] = [16.0, 5.0]
    out.update(extra)
    return out


@pytest.fixture
def small():
    """Factory: ``small(mode, level=1, action_mode="continuous", **overrides)`` -> a small ParallelEnv."""

    def make(mode: str = "surveillance", level: int = 1, action_mode: str = "continuous", **extra):
        return uavsearch.parallel_env(mode, level, action_mode, **small_overrides(mode, **extra))

    return make


def check_actor_uses_own_observation(model) -> None:
    """A shared actor's action for one agent row ignores the other rows (decentralized execution)."""
    import numpy as np

    obs = model.env.reset()
    before, _ = model.predict(obs, deterministic=True)
    changed = obs.copy()
    changed[1] = np.random.default_rng(0).uniform(-1, 1, size=obs.shape[1])  # agent 1 of copy 0
    after, _ = model.predict(changed, deterministic=True)
    np.testing.assert_array_equal(np.delete(after, 1, axis=0), np.delete(before, 1, axis=0))
    assert not np.allclose(after[1], before[1])
    single, _ = model.predict(obs[0], deterministic=True)  # one agent's local observation is enough
    np.testing.assert_allclose(single, before[0], atol=1e-6)


def exit_status(main, argv: list[str]) -> int:
    """An entry point's exit status for ``argv``, whether it returns it or argparse exits with it (a bad flag)."""
    try:
        return main(argv)
    except SystemExit as stop:
        return stop.code


def with_truth_moved(env):
    """A deep copy of ``env`` in play whose true UUV sits elsewhere, on another route: what a team decides on the copy
    must be what it decides on ``env`` if it never reads the truth."""
    import copy

    import numpy as np

    moved = copy.deepcopy(env)
    moved.game.uuv = moved.game.uuv._replace(x=3.0, y=47.0, heading=2.0)
    moved.game.route = np.array([[90.0, 5.0]])
    return moved


# 20 x 10 km, the datum 5 km east of the team, a tight prior and a 5-minute mission (10 steps): the learning tests' sea
TINY_SEA = dict(width_km=20.0, height_km=10.0, datum_km=[10.0, 5.0], red_start_km=[5.0, 5.0], prior_sigma_km=1.5,
                intel_error_km=1.5, t_max_min=5.0)


def tiny_sea_success(policy_factory, action_mode: str = "continuous", episodes: int = 60) -> float:
    """Success rate of ``policy_factory(env, seed)`` on the tiny sea, episodes 1000.. (the same for every team)."""
    import numpy as np

    from uavsearch.evaluation import evaluate

    eps = evaluate(lambda: uavsearch.parallel_env("surveillance", 1, action_mode, shared_spaces=True, **TINY_SEA),
                   policy_factory, episodes, seed=1000)
    return float(np.mean([e.success for e in eps]))


def team_return(venv, act, episodes: int = 20) -> float:
    """Mean team return of ``act`` (rows of observations -> rows of actions) over ``episodes`` team episodes of a
    VecEnv of agent rows (``uavsearch.envs.vec.vectorize``)."""
    import numpy as np

    obs, returns = venv.reset(), []
    while len(returns) < episodes:
        obs, _, _, infos = venv.step(act(obs))
        returns += [info["episode"]["r"] for info in infos if "episode" in info]
    return float(np.mean(returns[:episodes]))
