# MADSAC, as the paper specifies it: discrete actions (Tables 4-5), shared actor, twin centralized critic
# train.py --algo madsac --hparams hparams/recipes/madsac.yml --seed 0 (python -m uavsearch.reproduce reads this file too)
algo: madsac
about: "MADSAC, as the paper specifies it: discrete actions (Tables 4-5), shared actor, twin centralized critic"
default:
  action_mode: discrete
