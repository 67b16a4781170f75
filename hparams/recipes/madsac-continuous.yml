# MADSAC, continuous relaxation (a tanh-Gaussian over (cos, sin) and the switches, decoded to the nearest heading)
# train.py --algo madsac --hparams hparams/recipes/madsac-continuous.yml --seed 0 (python -m uavsearch.reproduce reads this file too)
algo: madsac
about: MADSAC, continuous relaxation (a tanh-Gaussian over (cos, sin) and the switches, decoded to the nearest heading)
default:
  action_mode: continuous
