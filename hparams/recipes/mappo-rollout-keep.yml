# MAPPO (privileged value, discrete), rollout distilled, then PPO held to it
# train.py --algo mappo --hparams hparams/recipes/mappo-rollout-keep.yml --seed 0 (python -m uavsearch.reproduce reads this file too)
algo: mappo
about: MAPPO (privileged value, discrete), rollout distilled, then PPO held to it
default:
  n_timesteps: 2000000
  critic_observes: privileged
  distill:
    teacher: rollout
    teacher_kwargs:
      horizon: 40
      search_buoys: 2
    rounds: 4
    episodes: 80
    value_timesteps: 150000
    keep: 1.0
  learning_rate: 0.0001
  ent_coef: 0.0
  log_std_init: -1.0
  clip_range: 0.1
  action_mode: discrete
