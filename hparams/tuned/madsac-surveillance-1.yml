# best trial 4 of study 'madsac-s1': success 0.36 on tuning episodes 10000..10199
# params: {'target_entropy': -0.5748358021853259, 'env_kwargs.reward.target': 9.533886267453754, 'env_kwargs.reward.explore': 0.011531288953636358, 'env_kwargs.reward.execution': 2.1188277784090768, 'env_kwargs.reward.collision': 0.15883444938205615, 'env_kwargs.reward.stores': 1.9197630639825713, 'env_kwargs.reward.detect_bonus': 0.2867065748180928, 'env_kwargs.reward.localize_bonus': 4.7233445852479194, 'env_kwargs.reward.neutralize_bonus': 2.6092416087503585, 'env_kwargs.reward.team_share': 0.4146619399905236}
# retrain: python train.py --algo madsac --scenario surveillance --level 1 --hparams out/tune/optuna/madsac-s1/best.yml --episodes 600 --seed SEED
# study command: python train.py --algo madsac --scenario surveillance --level 1 --optimize --max-total-trials 60 --n-jobs 2 --pruner median --n-startup-trials 10 --n-evaluations 3 --episodes 600 --eval-episodes 200 --study-name madsac-s1 --log-dir out/tune --threads 1
default:
  n_timesteps: 360000
  n_envs: 4
  learning_rate: 0.001
  buffer_size: 100000
  batch_size: 86
  gamma: 0.95
  tau: 0.01
  learning_starts: 3000
  train_freq: 1
  gradient_steps: 1
  n_steps: 1
  mask_unused_actions: true
  policy:
    net_arch: [256, 256]
    activation: relu
    advice_gain: 0.0
  env_kwargs:
    reward: {target: 9.533886267453754, explore: 0.011531288953636358, execution: 2.1188277784090768,
      collision: 0.15883444938205615, stores: 1.9197630639825713, detect_bonus: 0.2867065748180928,
      localize_bonus: 4.7233445852479194, neutralize_bonus: 2.6092416087503585, team_share: 0.4146619399905236}
  ent_coef: auto_0.02
  target_entropy: -0.5748358021853259
  n_critics: 2
  policy_delay: 2
  policy_gradient: own
  critic_observes: joint
  actor_starts: 0
  advice_weight: 0.0
  advice_weight_per_agent: []
surveillance: {}
