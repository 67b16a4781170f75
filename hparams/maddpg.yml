# MADDPG (Lowe et al. 2017): deterministic shared actor, one centralized critic; Table 7 defaults.
# Keyed by scenario name; every entry merges into `default`. Timesteps count agent-steps.
default:
  n_timesteps: 360000
  n_envs: 4
  learning_rate: 0.001
  buffer_size: 100000
  batch_size: 86            # joint transitions (x 3 agents = 258 agent transitions, as MADSAC)
  gamma: 0.95
  tau: 0.01                 # as SAC and MADSAC (Table 7's 0.001 is too slow for this budget)
  learning_starts: 3000
  train_freq: 1
  gradient_steps: 1
  action_mode: continuous   # or discrete: a Gumbel-softmax actor (uavsearch.algos.maddpg.DiscreteMADDPG)
  exploration_noise: 0.1    # continuous: Gaussian std on the actions while collecting (discrete samples its actor)
  uniform_exploration: 0.05 # discrete: 5% of an agent's steps at random, as madsac's
  policy_delay: 1
  policy:
    net_arch: [256, 256]
    activation: relu
surveillance: {}
interception: {}
countermeasures: {}
