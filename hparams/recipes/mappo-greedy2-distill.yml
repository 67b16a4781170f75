# MAPPO (privileged value), greedy (2 search buoys) distilled, then PPO
# train.py --algo mappo --hparams hparams/recipes/mappo-greedy2-distill.yml --seed 0 (python -m uavsearch.reproduce reads this file too)
algo: mappo
about: MAPPO (privileged value), greedy (2 search buoys) distilled, then PPO (2M agent-steps; 4M on countermeasures)
default:
  n_timesteps: 2000000
  critic_observes: privileged
  distill:
    teacher: greedy
    teacher_kwargs:
      search_buoys: 2
    rounds: 4
    episodes: 100
    value_timesteps: 150000
  learning_rate: 0.0001
  ent_coef: 0.0
  log_std_init: -1.0
  clip_range: 0.1
countermeasures:
  n_timesteps: 4000000
