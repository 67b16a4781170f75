# MADSAC as the paper specifies it (discrete actions), tuned: trial 58 of the Optuna study 'madsac-discrete-s1'
# (41 complete trials, docs/tuning.md), the best of its three retrained configurations on tuning episodes
# 20,000..20,199 (3 fresh seeds each). Every field as the study resolved it, at the paper's 2,000 episodes:
# python train.py --algo madsac --hparams hparams/recipes/madsac-tuned.yml --episodes 2000 --timesteps 1000000 --seed 0
# params: {'target_entropy_ratio': 0.4267137813472529, 'uniform_exploration': 0.04692013804265949, 'learning_rate': 0.0008796917192554915, 'tau': 0.008121587032677543, 'batch_size': 86, 'gamma': 0.9582755867590277, 'n_steps': 1, 'gradient_steps': 1, 'policy.net_arch': '[256, 256]', 'env_kwargs.reward.target': 9.247254534613244, 'env_kwargs.reward.explore': 0.014982981547372758, 'env_kwargs.reward.execution': 1.62561017447111, 'env_kwargs.reward.collision': 1.404094711952346, 'env_kwargs.reward.stores': 1.2693485487613585, 'env_kwargs.reward.detect_bonus': 0.04815211617430612, 'env_kwargs.reward.localize_bonus': 0.14484082019994993, 'env_kwargs.reward.neutralize_bonus': 0.32634794986984383, 'env_kwargs.reward.team_share': 0.12102468579745271}
algo: madsac
about: "MADSAC as the paper specifies it (discrete actions), tuned: trial 58 of the discrete study"
default:
  n_envs: 4
  learning_rate: 0.0008796917192554915
  buffer_size: 100000
  batch_size: 86
  gamma: 0.9582755867590277
  tau: 0.008121587032677543
  learning_starts: 3000
  train_freq: 1
  gradient_steps: 1
  n_steps: 1
  action_mode: discrete
  uniform_exploration: 0.04692013804265949
  mask_unused_actions: true
  policy:
    net_arch: [256, 256]
    activation: relu
    advice_gain: 0.0
  env_kwargs:
    reward: {target: 9.247254534613244, explore: 0.014982981547372758, execution: 1.62561017447111,
      collision: 1.404094711952346, stores: 1.2693485487613585, detect_bonus: 0.04815211617430612,
      localize_bonus: 0.14484082019994993, neutralize_bonus: 0.32634794986984383,
      team_share: 0.12102468579745271}
  ent_coef: auto_0.02
  target_entropy: -2.0
  target_entropy_ratio: 0.4267137813472529
  n_critics: 2
  policy_delay: 2
  policy_gradient: own
  critic_observes: joint
  actor_starts: 0
  advice_weight: 0.0
  advice_weight_per_agent: []
surveillance: {}
