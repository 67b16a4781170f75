# The recipe of models/exit-refit-mappo-surveillance-1: surveillance-scratch.yml's loop (the same operator, fit and
# student_0), with a row the operator keeps fitted to the student's own heading and the order's canonical switches
# (kept_labels: own_headings). Used with --refit on the labels of that loop's first iteration, made by
#   python -m uavsearch.experiments.expert_iteration --recipe hparams/exit/surveillance-scratch.yml --scenario \
#       surveillance --level 1 --iterations 1 --seed 0 --workers 2 --out out/exit/scratch-success-s0
# then
#   python -m uavsearch.experiments.expert_iteration --recipe hparams/exit/surveillance-scratch-refit.yml \
#       --refit out/exit/scratch-success-s0/iter_0 --seed 0 --out models/exit-refit-mappo-surveillance-1
# The loop run with this recipe from the start (its own DAgger round) did not gain: docs/rollout.md.
start: models/mappo-surveillance-1
operator:
  horizon: 40
  candidates: targets
  n_targets: 4
  macro_steps: 6
  samples: 8
  score: success
  departure: paired
  confidence: 0.9
  margin: 0.0
label_episodes: 40      # learner episodes per DAgger round, labelled by the operator
dagger_rounds: 2        # round 0: student_k plays; round 1: the student being fitted
epochs: 20
batch_size: 512
learning_rate: 0.0001
kept_labels: own_headings
fine_tune_timesteps: 0  # PPO agent-steps after the fit, held to the labels by keep
keep: 1.0
eval_episodes: 200      # tuning episodes 10,000..10,199: the operator, student_k and student_k+1, paired
eval_seed: 10000
min_gain: 0.0           # points: an iteration whose student gains no more stops the loop
