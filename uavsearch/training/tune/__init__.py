"""Optuna studies for ``train.py --optimize``: search spaces (:mod:`.space`), the trial objective (:mod:`.objective`)
and the study with its storage, sampler, pruner and workers (:mod:`.study`). The constants here are what the command
line's help needs, without importing torch or SB3."""

from __future__ import annotations

from uavsearch.evaluation.stats import wilson_interval

TUNE_SEED = 10_000  # first tuning episode; the final table uses 0..199
OBJECTIVES = {"success": "maximize", "completion": "minimize"}  # the paper's two metrics


def wilson_halfwidth(successes: int, episodes: int) -> float:
    """Half the width of the 95% Wilson interval of a success rate (its two sides differ away from 50%)."""
    low, high = wilson_interval(successes, episodes)
    return (high - low) / 2


def success_halfwidth(episodes: int) -> float:
    """The 95% half-width (Wilson) of one trial's success rate at 50% over ``episodes`` tuning episodes: the noise
    of one evaluation, at its largest."""
    return wilson_halfwidth(episodes // 2, episodes)


def worker_name(pid: int | None = None) -> str:
    """What a trial records of the process that runs it (its user attribute ``worker``): ``host:pid``, by which a
    study tells a dead worker's trials from those of live ones (:func:`uavsearch.training.tune.study.recover_trials`)."""
    import os
    import socket

    return f"{socket.gethostname()}:{os.getpid() if pid is None else pid}"
