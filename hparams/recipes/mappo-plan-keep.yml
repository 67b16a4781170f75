# MAPPO (privileged value, discrete), the open-loop plan distilled, then PPO held to it
# train.py --algo mappo --hparams hparams/recipes/mappo-plan-keep.yml --seed 0 (python -m uavsearch.reproduce reads this file too)
algo: mappo
about: MAPPO (privileged value, discrete), the open-loop plan distilled, then PPO held to it
default:
  n_timesteps: 2000000
  critic_observes: privileged
  distill:
    teacher: plan
    teacher_kwargs: {path: surveillance-1}  # the plan it was made with; a plan team with no path plays the best shipped since 2026-12-25
    rounds: 4
    episodes: 80
    value_timesteps: 150000
    keep: 1.0
  learning_rate: 0.0001
  ent_coef: 0.0
  clip_range: 0.1
  action_mode: discrete
