# SAC-Discrete, parameter shared (the paper's discrete actions)
# train.py --algo sac --hparams hparams/recipes/sac-discrete.yml --seed 0 (python -m uavsearch.reproduce reads this file too)
algo: sac
about: SAC-Discrete, parameter shared (the paper's discrete actions)
default:
  action_mode: discrete
