# SAC: SB3's SAC unchanged, parameter-shared independent learners (the paper's SAC row of Table 8).
# Table 7 defaults. Keyed by scenario name; every entry merges into `default`.
# Timesteps count agent-steps (rows of the VecEnv): one step of one game copy = n_agents timesteps.
default:
  n_timesteps: 360000       # ~2,000 team episodes of 60 steps with 3 agents (the paper trains 2,000 episodes)
  n_envs: 4
  learning_rate: 0.001      # Table 7: actor and critic
  buffer_size: 100000       # Table 7
  batch_size: 256           # Table 7
  gamma: 0.95               # Table 7
  tau: 0.01                 # Table 7 says 0.001: with ~30k gradient steps in 2,000 episodes the target nets
                            # then lag ~1,000 steps and values barely propagate (measured, see docs/training.md)
  learning_starts: 3000
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto_0.02       # start alpha at 0.02, not 1: rewards are ~0.05 per step, so alpha = 1 keeps the policy
                            # random for ~25k steps (measured: SAC 22% vs 11% success in its first 100 episodes)
  action_mode: continuous   # or discrete: SAC-Discrete (uavsearch.algos.madsac.DiscreteSAC), the paper's actions
  target_entropy_ratio: 0.7 # discrete: the entropy target, a fraction of log |A| (16 actions a UAV, 32 the
                            # helicopter), as madsac's
  uniform_exploration: 0.05 # discrete: 5% of an agent's steps at random, as madsac's
  target_entropy: -2.0      # continuous: -dim(A) / 2; at -dim(A) = -4 the policy turned near-deterministic within
                            # ~20k steps, before the critic knew anything (alpha fell to 0.001)
  n_critics: 2              # the twin critic (the min of the two is the target); 1 for the ablation
  policy:
    net_arch: [256, 256]
    activation: relu
surveillance: {}
interception: {}
countermeasures: {}
