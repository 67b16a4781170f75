# MADSAC (paper section 3.7, Algorithm 1, Table 7). Keyed by scenario name; every entry merges into `default`.
# Timesteps count agent-steps (rows of the VecEnv): one step of one game copy = n_agents timesteps.
default:
  n_timesteps: 360000       # ~2,000 team episodes of 60 steps with 3 agents (the paper trains 2,000 episodes)
  n_envs: 4
  learning_rate: 0.001      # Table 7: actor and critic
  buffer_size: 100000       # Table 7
  batch_size: 256           # Table 7 (joint transitions for MADSAC)
  gamma: 0.95               # Table 7
  tau: 0.001                # Table 7
  learning_starts: 3000
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto_0.02       # start alpha at 0.02, not 1: rewards are ~0.05 per step, so alpha = 1 keeps the policy
                            # random for ~25k steps (measured: SAC 22% vs 11% success in its first 100 episodes)
  target_entropy: auto      # -dim(A)
  policy_delay: 2           # delayed actor updates (section 3.7.1)
  policy_gradient: joint    # actor loss with every agent's action from the current actor (one critic pass)
  critic_observes: joint    # the twin critic sees every agent's observation (own: only the agent's; actions joint)
  policy:
    net_arch: [256, 256]
    activation: relu
surveillance: {}
interception: {}
countermeasures: {}
