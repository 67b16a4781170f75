"""Train a Red team (MADSAC, SAC or MADDPG) on a scenario.

    python train.py --algo madsac --scenario surveillance --level 1 --timesteps 100000 --seed 0 --log-dir runs
"""

from __future__ import annotations

import sys

from uavsearch.cli import train_main

if __name__ == "__main__":
    sys.exit(train_main(sys.argv[1:]))
