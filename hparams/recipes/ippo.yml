# IPPO
# train.py --algo ippo --hparams hparams/recipes/ippo.yml --seed 0 (python -m uavsearch.reproduce reads this file too)
algo: ippo
about: IPPO
default: {}
