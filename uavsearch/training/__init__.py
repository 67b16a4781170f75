"""Training: the typed hyperparameters (:mod:`~uavsearch.training.hparams`), one run from config to model
(:mod:`~uavsearch.training.experiment`), crash-safe checkpoints (:mod:`~uavsearch.training.checkpoints`), DAgger
distillation of a planner team (:mod:`~uavsearch.training.distill`) and Optuna tuning
(:mod:`~uavsearch.training.tune`).

Above the learners (:mod:`uavsearch.algos`), the teams and the envs; below evaluation and the command lines.
"""
