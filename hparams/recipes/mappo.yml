# MAPPO (value on the state)
# train.py --algo mappo --hparams hparams/recipes/mappo.yml --seed 0 (python -m uavsearch.reproduce reads this file too)
algo: mappo
about: MAPPO (value on the state)
default: {}
