"""Non-learned Red teams with the ``predict(observation)`` interface of a trained policy."""

from __future__ import annotations

from uavsearch.teams.base import HelicopterRules, Team
from uavsearch.teams.greedy import GreedyTeam
from uavsearch.teams.random_team import RandomTeam
from uavsearch.teams.rule import RuleTeam

TEAMS = {"rule": RuleTeam, "greedy": GreedyTeam, "random": RandomTeam}


def make_team(name: str, env, seed: int | None = None) -> Team:
    """A team by name, bound to ``env``. Raises ValueError naming the allowed names."""
    if name not in TEAMS:
        raise ValueError(f"unknown team {name!r}; allowed: {', '.join(TEAMS)}")
    return TEAMS[name](env, seed=seed)


__all__ = ["TEAMS", "make_team", "Team", "HelicopterRules", "RuleTeam", "GreedyTeam", "RandomTeam"]
