# MADDPG (continuous relaxation)
# train.py --algo maddpg --hparams hparams/recipes/maddpg.yml --seed 0 (python -m uavsearch.reproduce reads this file too)
algo: maddpg
about: MADDPG (continuous relaxation)
default:
  action_mode: continuous
