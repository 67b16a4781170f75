"""Non-learned Red teams with the ``predict(observation)`` interface of a trained policy."""

from __future__ import annotations

import inspect

from uavsearch.teams.base import HelicopterRules, Team
from uavsearch.teams.greedy import GreedyTeam
from uavsearch.teams.plan import PlanTeam
from uavsearch.teams.random_team import RandomTeam
from uavsearch.teams.rollout import RolloutTeam
from uavsearch.teams.rule import RuleTeam
from uavsearch.teams.sweep import SweepTeam

TEAMS = {"rule": RuleTeam, "greedy": GreedyTeam, "random": RandomTeam, "rollout": RolloutTeam, "sweep": SweepTeam,
         "plan": PlanTeam}


def team_parameters(name: str) -> list[str]:
    """The keyword parameters of team ``name``'s constructor (beyond ``env`` and ``seed``)."""
    sig = inspect.signature(TEAMS[name].__init__)
    return [p for p in sig.parameters if p not in ("self", "env", "seed")
            and sig.parameters[p].kind is inspect.Parameter.POSITIONAL_OR_KEYWORD]


def make_team(name: str, env, seed: int | None = None, **params) -> Team:
    """A team by name, bound to ``env``, with its constructor's ``params`` (e.g. ``horizon=20`` for ``rollout``).
    Raises ValueError naming the allowed names and parameters."""
    if name not in TEAMS:
        raise ValueError(f"unknown team {name!r}; allowed: {', '.join(TEAMS)}")
    allowed = team_parameters(name)
    if bad := sorted(set(params) - set(allowed)):
        raise ValueError(f"team {name!r} has no parameter(s) {bad}; allowed: {', '.join(allowed) or 'none'}")
    return TEAMS[name](env, seed=seed, **_typed(name, params))


def _typed(name: str, params: dict) -> dict:
    """``params`` checked against the constructor's annotations (an integer, a finite number, a string ...), as a
    config field is: a value from the command line (``--team-set``) or a YAML file (``distill.teacher_kwargs``) such
    as ``.inf`` or ``[1]`` is refused here, not found by the game half-way. The constructor checks the ranges."""
    import typing

    from uavsearch.config import ConfigError, _convert

    hints = typing.get_type_hints(TEAMS[name].__init__)
    try:
        return {k: _convert(v, hints[k], f"{name}.{k}", {}) if k in hints else v for k, v in params.items()}
    except ConfigError as err:
        raise ValueError(str(err)) from None


__all__ = ["TEAMS", "make_team", "team_parameters", "RolloutTeam", "Team", "HelicopterRules", "RuleTeam", "GreedyTeam", "RandomTeam", "SweepTeam", "PlanTeam"]
