# SAC-Discrete, parameter shared (the paper's discrete actions), at PPO's budget, 3M agent-steps
# train.py --algo sac --hparams hparams/recipes/sac-discrete-3m.yml --seed 0 (python -m uavsearch.reproduce reads this file too)
# hparams/recipes/sac-discrete.yml's settings; only the budget differs: 3M agent-steps, no episode cap (that row: 2,000
# episodes). The replay buffer stays buffer_size transitions (a ring), whatever the budget.
algo: sac
about: "SAC-Discrete, parameter shared (the paper's discrete actions), at PPO's budget, 3M agent-steps"
default:
  action_mode: discrete
  n_timesteps: 3000000      # agent-steps; python -m uavsearch.reproduce runs it with no --episodes
