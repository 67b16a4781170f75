"""Evaluation: play teams and trained runs on the same episodes (:mod:`~uavsearch.evaluation.play`), the paper's
table with its intervals (:mod:`~uavsearch.evaluation.table`, :mod:`~uavsearch.evaluation.stats`) and recorded
episodes (:mod:`~uavsearch.evaluation.recording`).

Above training (a run's model is rebuilt as training builds it, :mod:`uavsearch.training.rebuild`), the teams and the
envs.
"""

import importlib

# Names load lazily (PEP 562): the light submodules (blocks, stats) are imported by command lines that need no torch
_PLAY = ["Episode", "TrainedTeam", "action_mode_of", "evaluate", "evaluation_scenario", "find_runs", "load_run", "model_env",
         "observation_overrides", "recipe_of", "row_names", "run_algorithm", "run_config", "run_episode",
         "scenario_for_run", "trained_scenario"]
_TABLE = ["COLUMNS", "EPISODE_COLUMNS", "REFERENCE_COLUMNS", "SEED_COLUMNS", "compare_to_reference", "format_summary",
          "episodes_file", "outcome_matrix", "paired_difference", "seed_rows", "summarize", "table_files",
          "write_episodes", "write_table"]
_WHERE = dict.fromkeys(_PLAY, "play") | dict.fromkeys(_TABLE, "table")
__all__ = _PLAY + _TABLE


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f"uavsearch.evaluation.{_WHERE[name]}"), name)
    raise AttributeError(f"module 'uavsearch.evaluation' has no attribute {name!r}")


def __dir__():
    return sorted(list(globals()) + __all__)
