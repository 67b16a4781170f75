# MAPPO (privileged value), the plan team (the plan shipped for the scenario) distilled, then PPO
# train.py --algo mappo --hparams hparams/recipes/mappo-plan-distill.yml --scenario interception --seed 0
# (the plan team is interception level 1's strongest non-learned team: docs/results.md, "A plan team per mode")
algo: mappo
about: MAPPO (privileged value), the plan team distilled, then PPO (2M agent-steps)
default:
  n_timesteps: 2000000
  critic_observes: privileged
  distill:
    teacher: plan
    teacher_kwargs: {path: surveillance-1}  # the plan it was made with; a plan team with no path plays the best shipped since 2026-12-25
    rounds: 4
    episodes: 100
    value_timesteps: 150000
  learning_rate: 0.0001
  ent_coef: 0.0
  log_std_init: -1.0
  clip_range: 0.1
