# MAPPO: SB3's PPO, the actor on each agent's own observation, the value on it plus the copy's state().
# (critic_observes: privileged adds the UUV's true state for the value, in training only). Keyed by scenario name; every entry merges into `default`. Timesteps count agent-steps.
default:
  n_timesteps: 3000000      # ~14 min alone on one core at ~4,000 agent-steps/s; ~17,000 team episodes
  n_envs: 8
  learning_rate: 0.0003
  n_steps: 256              # x 8 copies x 3 agents = 6,144 agent samples per rollout
  batch_size: 512
  n_epochs: 5
  gamma: 0.99               # a 60-step episode: 0.95 discounts the last detections ~20x
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.005
  vf_coef: 0.5
  max_grad_norm: 0.5
  action_mode: continuous   # or discrete: one categorical per action dimension (docs/training.md)
  mask_unused_actions: true # a UAV's a3 out of the log-probability and entropy
  normalize_reward: false
  critic_observes: state   # or privileged
  policy:
    net_arch: [256, 256]
    activation: tanh
surveillance: {}
interception: {}
countermeasures: {}
