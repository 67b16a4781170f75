# Expert iteration on surveillance level 1 from a learner trained from scratch, with the buoy reserve operator
# (python -m uavsearch.experiments.expert_iteration --recipe THIS ...; fields: uavsearch/experiments/expert_iteration.py
# ExItConfig). student_0 is MAPPO from scratch (models/mappo-surveillance-1: 3M agent-steps, no teacher, no advice
# columns). Its helicopter spends most of its buoys searching before any UAV has reported and has none left to
# localize what the UAVs find (docs/rollout.md). The operator plays student_k's orders and, where its helicopter
# deploys one of its last 2 buoys before the first UAV report, scores that deploy against keeping them until the
# report, on 32 worlds sampled from the team's belief, by the mission's success within 60 steps; it keeps them where
# a one-sided paired t-test over the worlds says the reserve is better at 75%. Departures are few (a helicopter row
# before the first report), so the fit weighs them 10 times a row the operator kept.
start: models/mappo-surveillance-1
operator:
  horizon: 60
  candidates: none
  buoy_reserve: 2
  samples: 32
  score: success
  departure: paired
  confidence: 0.75
  margin: 0.0
label_episodes: 80      # learner episodes per DAgger round, labelled by the operator
dagger_rounds: 2        # round 0: student_k plays; round 1: the student being fitted
epochs: 20
batch_size: 512
learning_rate: 0.0001
departure_weight: 10.0
fine_tune_timesteps: 0  # PPO agent-steps after the fit, held to the labels by keep
keep: 1.0
eval_episodes: 200      # tuning episodes 10,000..10,199: the operator, student_k and student_k+1, paired
eval_seed: 10000
min_gain: 0.0           # points: an iteration whose student gains no more stops the loop
