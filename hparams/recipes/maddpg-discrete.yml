# MADDPG with a Gumbel-softmax actor (the paper's discrete actions)
# train.py --algo maddpg --hparams hparams/recipes/maddpg-discrete.yml --seed 0 (python -m uavsearch.reproduce reads this file too)
algo: maddpg
about: MADDPG with a Gumbel-softmax actor (the paper's discrete actions)
default:
  action_mode: discrete
