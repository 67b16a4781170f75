# MAPPO (privileged value), greedy distilled, then PPO
# train.py --algo mappo --hparams hparams/recipes/mappo-distill.yml --seed 0 (python -m uavsearch.reproduce reads this file too)
algo: mappo
about: MAPPO (privileged value), greedy distilled, then PPO
default:
  critic_observes: privileged
  distill:
    teacher: greedy
    rounds: 4
    episodes: 100
    value_timesteps: 150000
  learning_rate: 0.0001
  ent_coef: 0.0
  log_std_init: -1.0
  clip_range: 0.1
