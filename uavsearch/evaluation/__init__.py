"""Evaluation: play teams and trained runs on the same episodes (:mod:`~uavsearch.evaluation.play`), the paper's
table with its intervals (:mod:`~uavsearch.evaluation.table`, :mod:`~uavsearch.evaluation.stats`) and recorded
episodes (:mod:`~uavsearch.evaluation.recording`).

Above training (a run folder is loaded through :mod:`uavsearch.training.checkpoints`), the teams and the envs.
"""

from uavsearch.evaluation.play import (Episode, TrainedTeam, action_mode_of, evaluate, find_runs, load_run,
                                       model_env, observation_overrides, run_algorithm, run_config, run_episode,
                                       scenario_for_run, trained_scenario)
from uavsearch.evaluation.table import (COLUMNS, EPISODE_COLUMNS, REFERENCE_COLUMNS, SEED_COLUMNS,
                                        compare_to_reference, format_summary, outcome_matrix, paired_difference,
                                        seed_rows, summarize, write_episodes, write_table)

__all__ = ["Episode", "TrainedTeam", "action_mode_of", "evaluate", "find_runs", "load_run", "model_env",
           "observation_overrides", "run_algorithm", "run_config", "run_episode", "scenario_for_run",
           "trained_scenario", "COLUMNS", "EPISODE_COLUMNS", "REFERENCE_COLUMNS", "SEED_COLUMNS",
           "compare_to_reference", "format_summary", "outcome_matrix", "paired_difference", "seed_rows", "summarize",
           "write_episodes", "write_table"]
