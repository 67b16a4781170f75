"""uavsearch: multi-agent reinforcement learning on a maritime search-and-neutralize game.

``parallel_env(...)`` is the PettingZoo ParallelEnv, ``env(...)`` its AEC form; ``gymnasium.make("uavsearch:uavsearch/Surveillance-v0")``
(and ``Interception-v0``, ``Countermeasures-v0``) gives a centralized single-agent view.
"""

from __future__ import annotations

import dataclasses
import functools

from pettingzoo.utils.conversions import parallel_to_aec

from uavsearch.envs.parallel import SearchParallelEnv
from uavsearch.scenario import MODES, Scenario, available_scenarios, load_scenario

__version__ = "0.1.0"


def parallel_env(scenario="surveillance", level: int = 1, action_mode: str = "continuous", render_mode=None,
                 shared_spaces: bool = False, **overrides) -> SearchParallelEnv:
    """The game as a PettingZoo ParallelEnv; see :class:`SearchParallelEnv` for the arguments. With the scenario's
    ``obs_advice``, the greedy team's orders fill the advice columns (the env's ``advisor``), its helicopter set by
    the scenario's ``advisor`` (:class:`uavsearch.scenario.AdvisorSpec`)."""
    sc = load_scenario(scenario, level, **overrides)
    advisor = None
    if sc.obs_advice:
        from uavsearch.teams.greedy import GreedyTeam  # the teams sit above the env: imported here, not there

        advisor = functools.partial(GreedyTeam, **dataclasses.asdict(sc.advisor))
    return SearchParallelEnv(sc, level, action_mode, render_mode, shared_spaces=shared_spaces, advisor=advisor)


def env(scenario="surveillance", level: int = 1, action_mode: str = "continuous", render_mode=None, **overrides):
    """The game as a PettingZoo AEC env (the parallel env through ``parallel_to_aec``)."""
    return parallel_to_aec(parallel_env(scenario, level, action_mode, render_mode, **overrides))


def _register() -> None:
    import gymnasium

    for mode in MODES:
        env_id = f"uavsearch/{mode.capitalize()}-v0"
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="uavsearch.envs.centralized:CentralizedSearchEnv",
                               kwargs={"scenario": mode})


_register()

__all__ = ["parallel_env", "env", "SearchParallelEnv", "Scenario", "load_scenario", "available_scenarios", "MODES"]
