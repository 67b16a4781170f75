# Expert iteration over a plan on surveillance level 1 (python -m uavsearch.experiments.plan_iteration --recipe THIS
# ...; fields: uavsearch/experiments/plan_iteration.py PlanLoopConfig): the operator is a search over the plan the
# student copies (beam passes over each UAV's whole path, then openloop's polish), the student is trained on the
# searched plan with the mappo-beam-advised recipe. Iteration 0 from plan4l makes the beam plan and its student
# (what docs/rollout.md made by hand, "The student of the beam's plan"; models/mappo-beam-advised).
start_plan: surveillance-1-4buoys-late
start_student: models/mappo-plan4-advised
team: {helicopter_waits: uav, buoy_drop: cover, late_buoys: [26, 28]}
particles: 10000          # UUVs every search score averages over (seeds 300,000,000..; held out 300,100,000..)
beam: 2000
bin_km: 0.5
alpha: 0.5
beam_rounds: 3
score: detection          # the beam's passes keep a path that raises P(detected)
fresh: true               # iteration 0 plans the UAVs from nothing (plan4l's buoys kept)
rerank: 1                 # the beam's N best whole paths scored exactly, the best kept
polish_iterations: 3000   # openloop's changes, evasion exact (about 1 s each)
student_recipe: hparams/recipes/mappo-beam-advised.yml
student_set: []
eval_episodes: 1000       # tuning episodes 30,000..30,999, every row paired
eval_seed: 30000
min_gain: 0.0           # points: a round whose operator or student gains no more stops the loop
gain: interval          # judged by the paired 95% interval's lower end, not the point estimate
