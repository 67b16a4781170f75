"""An evaluation's rows played in blocks of episodes on an executor (``evaluate.py --workers N`` or ``--executor
ray``): one task per block of episodes per team or run, the episodes gathered here in seed order.

Episode k is played with seed SEED + k by every team, and every team forgets the last episode when a new one starts
(``episode_start``), so a block of episodes plays exactly as those episodes do in one call: the tables are the same
whatever the executor, the number of workers or the blocks.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from uavsearch.config import ConfigError
from uavsearch.evaluation.play import Episode, TrainedTeam, load_run, model_env, run_episode
from uavsearch.scenario import Scenario


@dataclass(frozen=True)
class Row:
    """Who plays a row's episodes, rebuilt in the worker: a non-learned team (``team``, its ``params`` as sorted
    (name, value) pairs) or a trained run (its folder ``run``, loaded as ``evaluate.py`` loads it).

    :param scenario: the game it plays, at ``level``
    :param action_mode: the env's action mode for a team (a run plays in its model's own)
    :param threads: torch CPU threads for a run, or a team that plays a trained actor (a rollout's ``base``)
    """

    scenario: Scenario
    level: int
    team: str | None = None
    params: tuple[tuple[str, object], ...] = ()
    run: str | None = None
    trust: bool = False
    action_mode: str = "continuous"
    threads: int = 1
    model: str = "model.zip"  # a run's weights: its final model, or a checkpoint (checkpoints/<name>.zip)


_MODELS: dict = {}  # (run folder, model file, its mtime, trust) -> model: a worker that plays several blocks loads it once


def _model(row: Row):
    key = (row.run, row.model, (Path(row.run) / row.model).stat().st_mtime_ns, row.trust)
    if key not in _MODELS:
        _MODELS.clear()  # one run's model at a time: a worker's memory stays one model's
        _MODELS[key] = load_run(Path(row.run), trust=row.trust, model=row.model)[2]
    return _MODELS[key]


def play_block(row: Row, seed: int, start: int, count: int) -> list[Episode]:
    """Episodes ``start .. start + count - 1`` of an evaluation from ``seed`` (seeds ``seed + start ..``), the team
    built with ``seed`` as in one call (:func:`uavsearch.evaluation.play.evaluate`)."""
    import uavsearch

    if row.run is not None:
        import torch

        torch.set_num_threads(row.threads)
        try:
            model = _model(row)
            env = model_env(model, row.scenario, row.level)
            policy = TrainedTeam(model, env)
        except (ValueError, ConfigError) as err:
            raise ConfigError(f"{row.run}: {err}") from None
    else:
        from uavsearch.teams import make_team
        from uavsearch.teams.rollout import plays_trained_actor

        if plays_trained_actor(dict(row.params)):
            import torch

            torch.set_num_threads(row.threads)
        env = uavsearch.parallel_env(row.scenario, row.level, row.action_mode)
        policy = make_team(row.team, env, seed, **dict(row.params))
    try:
        return [run_episode(env, policy, seed + k) for k in range(start, start + count)]
    finally:
        env.close()


def blocks(episodes: int, slots: int) -> list[tuple[int, int]]:
    """(start, count) of each block: ``episodes`` cut into at most ``slots`` blocks of one size (the last may be
    shorter)."""
    size = max(1, math.ceil(episodes / max(1, slots)))
    return [(s, min(size, episodes - s)) for s in range(0, episodes, size)]


def _whole(row: Row) -> bool:
    """Whether ``row``'s episodes must be played in one block, in order (its team's ``episodes_carry_over``)."""
    from uavsearch.teams import TEAMS

    return row.team is not None and TEAMS[row.team].episodes_carry_over


def play_rows(rows: Sequence[Row], seed: int, episodes: int, executor, progress=None) -> list[list[Episode]]:
    """Every row's ``episodes`` episodes from ``seed`` on ``executor``, in seed order: each row in
    ``executor.slots`` blocks (one, for a team whose episodes carry over from the last: the random team's);
    ``progress`` (a tqdm bar) advances by a block's episodes as it finishes."""
    from uavsearch.evaluation.executors import TaskLost

    cuts = blocks(episodes, executor.slots)
    tasks = [(r, cut) for r, row in enumerate(rows) for cut in ([(0, episodes)] if _whole(row) else cuts)]
    # the long blocks first: the one-block rows do not finish last, alone
    order = sorted(range(len(tasks)), key=lambda k: -tasks[k][1][1])
    got: dict[int, list[Episode]] = {}
    try:
        for k, eps in executor.run(play_block, [(rows[tasks[k][0]], seed, *tasks[k][1]) for k in order]):
            got[order[k]] = eps
            if progress is not None:
                progress.update(len(eps))
    except TaskLost as err:
        raise ConfigError(f"--executor: {err}") from None
    # merged in task order (row, then block), never in the order they finished
    return [[e for k, (r, _) in enumerate(tasks) if r == row for e in got[k]] for row in range(len(rows))]


__all__ = ["Row", "blocks", "play_block", "play_rows"]
