"""Train a Red team on a scenario: MADSAC (the paper's), SAC, MADDPG, IPPO or MAPPO, parameter shared.

    python train.py --algo madsac --scenario surveillance --level 1 --episodes 2000 --seed 0 --log-dir runs
    python train.py --algo mappo --hparams hparams/recipes/mappo-plan4-advised.yml --seed 0 --log-dir runs

It ends with one line on what was trained (agent-steps, minutes, agent-steps/s, training success over the last 100
team episodes); ``--optimize`` runs an Optuna study instead (docs/tuning.md).
"""

from __future__ import annotations

import sys

from uavsearch.cli import train_main

if __name__ == "__main__":
    sys.exit(train_main(sys.argv[1:]))
