# MAPPO (privileged value, discrete), the beam-searched plan (surveillance-1-beam) distilled with the reports and the advice of its own greedy in the observation, then PPO held to it
# train.py --algo mappo --hparams hparams/recipes/mappo-beam-advised.yml --seed 0
algo: mappo
about: MAPPO (privileged value, discrete), the beam-searched plan (surveillance-1-beam) distilled with the reports and
  the advice of its own greedy in the observation, then PPO held to it
default:
  n_timesteps: 2000000
  critic_observes: privileged
  distill:
    teacher: plan
    teacher_kwargs:
      path: surveillance-1-beam
      helicopter_waits: uav
      buoy_drop: cover
      late_buoys: [26, 28]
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
      search_buoys: 4
      helicopter_waits: uav
      buoy_drop: cover
      late_buoys: [26, 28]
