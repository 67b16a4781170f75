# MAPPO (privileged value, discrete), interception level 1's plan team resuming its plan after a false alarm
# (resume_after 1), distilled with the reports and the advice of its own greedy in the observation, then PPO held to it
# train.py --algo mappo --hparams hparams/recipes/mappo-plan-resume-advised.yml --scenario interception --seed 0
# (the teacher: 99.2% on interception level 1's confirmation block; docs/results.md, "The plan after a false alarm")
algo: mappo
about: MAPPO (privileged value, discrete), interception's plan team with resume_after 1 distilled with the reports
  and the advice of its own greedy in the observation, then PPO held to it
default:
  n_timesteps: 2000000
  critic_observes: privileged
  distill:
    teacher: plan
    teacher_kwargs:
      path: interception-1  # the plan it was made with; a plan team with no path plays the best shipped since 2026-12-25
      resume_after: 1
    rounds: 4
    value_timesteps: 150000
    keep: 1.0
    episodes: 240
  learning_rate: 0.0001
  ent_coef: 0.0
  clip_range: 0.1
  action_mode: discrete
  env_kwargs:
    obs_reports: true
    buoy_reports_known_false: true
    obs_advice: true
    advisor:
      search_buoys: 3
