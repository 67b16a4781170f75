# MADDPG with a Gumbel-softmax actor (discrete actions) with every setting it shares with the tuned MADSAC
# (hparams/recipes/madsac-tuned.yml, trial 58 of the discrete study: learning rate, tau, batch, gamma, exploration,
# net and reward weights): the paper's order on equal settings (issue 33). Not tuned for MADDPG itself.
# python train.py --algo maddpg --hparams hparams/recipes/maddpg-discrete-madsac-tuned.yml --episodes 2000 --timesteps 1000000 --seed 0
algo: maddpg
about: 'MADDPG (Gumbel-softmax actor) with the tuned MADSAC''s settings (trial 58): the paper''s order on equal settings'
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
    reward: {target: 9.247254534613244, explore: 0.014982981547372758, execution: 1.62561017447111, collision: 1.404094711952346,
      stores: 1.2693485487613585, detect_bonus: 0.04815211617430612, localize_bonus: 0.14484082019994993, neutralize_bonus: 0.32634794986984383,
      team_share: 0.12102468579745271}
surveillance: {}
