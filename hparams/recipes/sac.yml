# SAC, parameter shared (continuous relaxation)
# train.py --algo sac --hparams hparams/recipes/sac.yml --seed 0 (python -m uavsearch.reproduce reads this file too)
algo: sac
about: SAC, parameter shared (continuous relaxation)
default:
  action_mode: continuous
