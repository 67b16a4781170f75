# Expert iteration on surveillance level 1 from a learner trained from scratch (python -m
# uavsearch.experiments.expert_iteration --recipe THIS ...; fields: uavsearch/experiments/expert_iteration.py
# ExItConfig). student_0 is MAPPO from scratch (models/mappo-surveillance-1: 3M agent-steps, no teacher, no advice
# columns). The operator is the rollout on the iteration's student with macro-action candidates (each UAV flies to
# one of 4 targets for 6 steps), scored on 8 sampled worlds by the mission's success within the horizon (a
# localization), the base playing on through the report and the buoys: scored by detection it detected more and
# localized less than its base, before the first report as well as after (docs/rollout.md). It leaves the
# student's order only where a one-sided paired t-test over the worlds says the gain is above 0 at 90%,
# Bonferroni over the 4 targets.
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
# kept_labels (how a row the operator keeps is fitted) stays at its default, the order's canonical action: own_headings
# gained +4.7 [+2.0, +7.4] over student_0 when refitted from this recipe's first loop's labels, but the loop run with
# it (its own DAgger round) gave -0.5 [-1.9, +0.9] on the same 1,000 tuning episodes (docs/rollout.md)
fine_tune_timesteps: 0  # PPO agent-steps after the fit, held to the labels by keep
keep: 1.0
eval_episodes: 200      # tuning episodes 10,000..10,199: the operator, student_k and student_k+1, paired
eval_seed: 10000
min_gain: 0.0           # points: an iteration whose student gains no more stops the loop
