# Expert iteration over a plan, from where hparams/exit/surveillance-plan.yml's iteration 0 ends (python -m
# uavsearch.experiments.plan_iteration --recipe THIS ...): plan_0 the beam plan, student_0 its shipped student. Its
# operator scores the beam's 64 best whole paths of each pass exactly (evasion included), where the round-2 passes of
# docs/rollout.md kept only the beam's own best, and keeps a pass that raises openloop's success score.
start_plan: surveillance-1-beam
start_student: models/mappo-beam-advised
team: {helicopter_waits: uav, buoy_drop: cover, late_buoys: [26, 28]}
particles: 10000
beam: 2000
bin_km: 0.5
alpha: 0.5
beam_rounds: 2
score: success
fresh: false
rerank: 64
polish_iterations: 3000
student_recipe: hparams/recipes/mappo-beam-advised.yml
student_set: []
eval_episodes: 2000       # tuning episodes 45,000..46,999 (after those the earlier rounds chose on)
eval_seed: 45000
min_gain: 0.0           # points: a round whose operator or student gains no more stops the loop
gain: interval          # judged by the paired 95% interval's lower end, not the point estimate
